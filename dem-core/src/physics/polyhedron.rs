//! Convex polyhedral particle shapes: the geometry the contact code reads
//! (vertices, faces with their planes, edges with their two faces), in the
//! body frame, i.e. centroid at the origin and axes along the principal axes
//! of inertia.

use crate::real::{vec_of, Real};
use nalgebra::Vector3;

/// One face: its outward unit normal, its plane offset (`normal . x = offset`
/// for points on it; positive, since the centroid is inside) and its vertex
/// loop, counter-clockwise seen from outside, as a range of `face_vertices`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Face<R: Real> {
    pub normal: Vector3<R>,
    pub offset: R,
    pub first: u32,
    pub count: u32,
}

/// One edge: its two vertices and the two faces that meet at it. Going from
/// `a` to `b`, `faces[0]` is on the left seen from outside (its loop runs a -> b).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Edge {
    pub a: u32,
    pub b: u32,
    pub faces: [u32; 2],
}

/// A convex polyhedron in its body frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexPolyhedron<R: Real> {
    pub vertices: Vec<Vector3<R>>,
    pub faces: Vec<Face<R>>,
    /// Vertex indices of all face loops, one after another.
    pub face_vertices: Vec<u32>,
    pub edges: Vec<Edge>,
    /// Largest |vertex|: the bounding sphere about the centroid.
    pub bounding_radius: R,
    /// Smallest face offset: the largest sphere about the centroid inside.
    pub inscribed_radius: R,
}

impl<R: Real> ConvexPolyhedron<R> {
    /// The vertex indices of face `f`, in loop order.
    #[inline(always)]
    pub fn face_loop(&self, f: usize) -> &[u32] {
        let face = &self.faces[f];
        &self.face_vertices[face.first as usize..(face.first + face.count) as usize]
    }

    /// The same polyhedron in another real type.
    pub fn cast<S: Real>(&self) -> ConvexPolyhedron<S> {
        let v = |x: &Vector3<R>| vec_of::<S>(crate::real::vec_to_f64(x));
        ConvexPolyhedron {
            vertices: self.vertices.iter().map(v).collect(),
            faces: self
                .faces
                .iter()
                .map(|f| Face {
                    normal: v(&f.normal),
                    offset: S::of(f.offset.to_f64()),
                    first: f.first,
                    count: f.count,
                })
                .collect(),
            face_vertices: self.face_vertices.clone(),
            edges: self.edges.clone(),
            bounding_radius: S::of(self.bounding_radius.to_f64()),
            inscribed_radius: S::of(self.inscribed_radius.to_f64()),
        }
    }
}

// ---------------------------------------------------------------------------
// Building a shape from points: hull, polygon faces, mass properties.
// ---------------------------------------------------------------------------

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, UnitQuaternion};
use std::collections::{HashMap, HashSet};
use std::fmt;

/// Relative tolerance (of the shape's size) for "on the same plane" and "on
/// the same line". STL stores `f32` coordinates (relative precision 6e-8), so
/// 1e-7 would leave the faces of a flat STL facet unmerged; 1e-6 merges them
/// and is still far below any real facet angle or edge.
const GEOMETRY_TOLERANCE: f64 = 1e-6;

/// Below this fraction of size³ a hull counts as having no volume: such a
/// "particle" is a sheet, which neither the contact code nor the integrator
/// can handle.
const MIN_RELATIVE_VOLUME: f64 = 1e-9;

/// Principal moments closer than this (relative) count as equal: the body
/// frame then keeps the input axes instead of arbitrary eigenvectors.
const ISOTROPY_TOLERANCE: f64 = 1e-9;

/// A shape that cannot be built, with what to change. The model code adds the
/// place in the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeError {
    pub problem: String,
    pub fix: String,
}

impl ShapeError {
    pub fn new(problem: impl Into<String>, fix: impl Into<String>) -> Self {
        Self {
            problem: problem.into(),
            fix: fix.into(),
        }
    }
}

impl fmt::Display for ShapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}\n  fix: {}", self.problem, self.fix)
    }
}

impl std::error::Error for ShapeError {}

/// The five regular convex polyhedra, the usual test and lab particle shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum PlatonicSolid {
    Tetrahedron,
    Cube,
    Octahedron,
    Dodecahedron,
    Icosahedron,
}

/// The golden ratio, which sets the dodecahedron's and icosahedron's vertices.
const PHI: f64 = 1.618_033_988_749_895;

impl PlatonicSolid {
    pub const ALL: [PlatonicSolid; 5] = [
        PlatonicSolid::Tetrahedron,
        PlatonicSolid::Cube,
        PlatonicSolid::Octahedron,
        PlatonicSolid::Dodecahedron,
        PlatonicSolid::Icosahedron,
    ];

    /// Volume / circumradius³, in closed form (from the edge-length formulas
    /// V(a) and R(a) of each solid), so that sizes need no hull.
    pub fn volume_per_circumradius_cubed(self) -> f64 {
        let s3 = 3f64.sqrt();
        let s5 = 5f64.sqrt();
        match self {
            // V = a³/(6√2), R = a√6/4.
            PlatonicSolid::Tetrahedron => 8.0 / (9.0 * s3),
            // V = a³, R = a√3/2.
            PlatonicSolid::Cube => 8.0 / (3.0 * s3),
            // V = a³√2/3, R = a/√2.
            PlatonicSolid::Octahedron => 4.0 / 3.0,
            // V = a³(15 + 7√5)/4, R = a√3 φ/2.
            PlatonicSolid::Dodecahedron => 2.0 * (15.0 + 7.0 * s5) / (3.0 * s3 * PHI.powi(3)),
            // V = 5(3 + √5)a³/12, R = a√(10 + 2√5)/4.
            PlatonicSolid::Icosahedron => {
                5.0 * (3.0 + s5) / 12.0 * 64.0 / (10.0 + 2.0 * s5).powf(1.5)
            }
        }
    }

    /// The vertices before scaling: the coordinates listed in the doc of
    /// `platonic_points`, on a sphere of radius `unit_circumradius()`.
    fn unit_points(self) -> Vec<Vector3<f64>> {
        let signs = [1.0, -1.0];
        let mut p = Vec::new();
        match self {
            PlatonicSolid::Tetrahedron => {
                p = vec![[1., 1., 1.], [1., -1., -1.], [-1., 1., -1.], [-1., -1., 1.]];
            }
            PlatonicSolid::Cube | PlatonicSolid::Dodecahedron => {
                for x in signs {
                    for y in signs {
                        for z in signs {
                            p.push([x, y, z]);
                        }
                    }
                }
            }
            PlatonicSolid::Octahedron => {
                for s in signs {
                    p.extend([[s, 0., 0.], [0., s, 0.], [0., 0., s]]);
                }
            }
            PlatonicSolid::Icosahedron => {}
        }
        // Cyclic permutations of (0, ±u, ±v).
        let (u, v) = match self {
            PlatonicSolid::Dodecahedron => (1.0 / PHI, PHI),
            PlatonicSolid::Icosahedron => (1.0, PHI),
            _ => return p.iter().map(|c| Vector3::from(*c)).collect(),
        };
        for a in signs {
            for b in signs {
                let (u, v) = (a * u, b * v);
                p.extend([[0., u, v], [u, v, 0.], [v, 0., u]]);
            }
        }
        p.iter().map(|c| Vector3::from(*c)).collect()
    }

    /// The circumradius of `unit_points`.
    fn unit_circumradius(self) -> f64 {
        match self {
            PlatonicSolid::Octahedron => 1.0,
            PlatonicSolid::Icosahedron => (1.0 + PHI * PHI).sqrt(),
            _ => 3f64.sqrt(),
        }
    }
}

/// The vertices of `solid`, centred at the origin, on a sphere of radius
/// `circumradius`: scaled from the tetrahedron (1,1,1), (1,-1,-1), (-1,1,-1),
/// (-1,-1,1); the cube (±1,±1,±1); the octahedron (±1,0,0) and permutations;
/// the dodecahedron (±1,±1,±1), (0,±1/φ,±φ), (±1/φ,±φ,0), (±φ,0,±1/φ); the
/// icosahedron (0,±1,±φ), (±1,±φ,0), (±φ,0,±1).
pub fn platonic_points(solid: PlatonicSolid, circumradius: f64) -> Vec<Vector3<f64>> {
    let scale = circumradius / solid.unit_circumradius();
    solid.unit_points().iter().map(|p| p * scale).collect()
}

/// The circumradius that gives `solid` the volume of a sphere of diameter
/// `d`, so that a polyhedral particle can be sized like a sphere by mass.
pub fn circumradius_for_equivalent_diameter(solid: PlatonicSolid, d: f64) -> f64 {
    let sphere_volume = std::f64::consts::PI * d.powi(3) / 6.0;
    (sphere_volume / solid.volume_per_circumradius_cubed()).cbrt()
}

/// A particle shape ready for the simulation: the geometry in the body frame
/// (centroid at the origin, axes along the principal axes of inertia) and the
/// mass properties per unit density or mass.
#[derive(Clone, Debug, PartialEq)]
pub struct PolyhedronShape {
    pub geometry: ConvexPolyhedron<f64>,
    pub volume: f64,
    /// Principal moments of inertia / mass, ascending.
    pub inertia_per_mass: Vector3<f64>,
    /// The centroid in the frame of the input points.
    pub centroid: Vector3<f64>,
    /// `x_input = centroid + body_to_input * x_body`.
    pub body_to_input: UnitQuaternion<f64>,
    /// The radius of the sphere of equal volume.
    pub equivalent_radius: f64,
}

impl PolyhedronShape {
    /// Whether the principal moments are equal (to the isotropy tolerance): such
    /// a body, every platonic solid among them, rotates like a sphere on every
    /// backend.
    pub fn is_isotropic(&self) -> bool {
        let i = self.inertia_per_mass;
        (i.max() - i.min()) <= ISOTROPY_TOLERANCE * i.max()
    }

    /// The convex hull of `points` as a particle shape. With `require_convex`,
    /// every point must be a corner of the hull (so a typo in a vertex list
    /// is caught instead of silently hulled away); without it, points inside
    /// the hull, on its faces or edges, and duplicates are simply dropped.
    pub fn from_points(
        points: &[Vector3<f64>],
        require_convex: bool,
    ) -> Result<PolyhedronShape, ShapeError> {
        check_input(points)?;
        let (hull_vertices, triangles) =
            crate::physics::parry_bridge::convex_hull(points).ok_or_else(no_volume)?;
        let tol = GEOMETRY_TOLERANCE * size_of(&hull_vertices);
        let polygons = merge_coplanar(&hull_vertices, &triangles, tol)?;
        let (vertices, loops) = compact(&hull_vertices, &polygons);
        if require_convex {
            check_all_corners(points, &vertices, tol)?;
        }
        let mass = mass_properties(&vertices, &loops);
        let size = size_of(&vertices);
        if !mass.volume.is_finite() || mass.volume <= MIN_RELATIVE_VOLUME * size.powi(3) {
            return Err(no_volume());
        }
        let (inertia_per_mass, body_to_input) = principal_axes(&mass.inertia_per_mass);
        let body: Vec<Vector3<f64>> = vertices
            .iter()
            .map(|x| body_to_input.inverse_transform_vector(&(x - mass.centroid)))
            .collect();
        let geometry = body_geometry(body, &loops)?;
        Ok(PolyhedronShape {
            geometry,
            volume: mass.volume,
            inertia_per_mass,
            centroid: mass.centroid,
            body_to_input,
            equivalent_radius: (3.0 * mass.volume / (4.0 * std::f64::consts::PI)).cbrt(),
        })
    }

    /// A platonic solid of the given circumradius (an error only if the
    /// radius is not a positive finite number).
    pub fn platonic(
        solid: PlatonicSolid,
        circumradius: f64,
    ) -> Result<PolyhedronShape, ShapeError> {
        if !(circumradius > 0.0 && circumradius.is_finite()) {
            return Err(ShapeError::new(
                format!("the circumradius of a {solid:?} is {circumradius}"),
                "give a positive circumradius in m",
            ));
        }
        Self::from_points(&platonic_points(solid, circumradius), true)
    }

    /// A body-frame point in the frame of the input points.
    pub fn to_input(&self, x_body: &Vector3<f64>) -> Vector3<f64> {
        self.centroid + self.body_to_input * x_body
    }
}

fn no_volume() -> ShapeError {
    ShapeError::new(
        "the points span no volume: they all lie on one plane or one line (or nearly so)",
        "give the corners of a solid polyhedron, at least 4 points not on one plane",
    )
}

/// The checks that need no geometry: enough points, all finite.
fn check_input(points: &[Vector3<f64>]) -> Result<(), ShapeError> {
    if points.len() < 4 {
        return Err(ShapeError::new(
            format!(
                "a polyhedron needs at least 4 vertices, got {}",
                points.len()
            ),
            "give at least 4 points not on one plane (a tetrahedron)",
        ));
    }
    if let Some(i) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        let p = points[i];
        return Err(ShapeError::new(
            format!(
                // Debug, not Display: 1e-300 as 1e-300, not 300 digits.
                "vertex {i} is ({:?}, {:?}, {:?}), not a finite point",
                p.x, p.y, p.z
            ),
            format!("give vertex {i} three finite coordinates"),
        ));
    }
    Ok(())
}

/// The diagonal of the axis-aligned bounding box: the length the tolerances
/// are relative to.
fn size_of(points: &[Vector3<f64>]) -> f64 {
    let mut lo = points[0];
    let mut hi = points[0];
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (hi - lo).norm()
}

/// Groups the hull's triangles by plane and returns each group's boundary as
/// one CCW loop (hull vertex indices), with vertices on the loop's straight
/// runs removed.
fn merge_coplanar(
    vertices: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    tol: f64,
) -> Result<Vec<Vec<u32>>, ShapeError> {
    let groups = group_by_plane(vertices, triangles, tol)?;
    groups
        .iter()
        .map(|g| {
            let tris: Vec<[u32; 3]> = g.iter().map(|&t| triangles[t]).collect();
            let ring = boundary_loop(&tris)?;
            Ok(drop_collinear(ring, vertices, tol))
        })
        .collect()
}

/// Twice the triangle's area along its outward normal.
fn triangle_cross(vertices: &[Vector3<f64>], t: &[u32; 3]) -> Vector3<f64> {
    let [a, b, c] = t.map(|i| vertices[i as usize]);
    (b - a).cross(&(c - a))
}

fn longest_side(vertices: &[Vector3<f64>], t: &[u32; 3]) -> f64 {
    let [a, b, c] = t.map(|i| vertices[i as usize]);
    (b - a).norm().max((c - b).norm()).max((a - c).norm())
}

/// Assigns every triangle to a plane. Seeds are taken largest first (their
/// normals are the best determined); a triangle joins a seed's plane if its
/// corners lie within `tol` of it and it faces the same way. Slivers (no
/// usable normal) join whichever plane holds their corners.
fn group_by_plane(
    vertices: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    tol: f64,
) -> Result<Vec<Vec<usize>>, ShapeError> {
    let crosses: Vec<Vector3<f64>> = triangles
        .iter()
        .map(|t| triangle_cross(vertices, t))
        .collect();
    // Height over the longest side <= tol: no usable normal.
    let sliver = |t: usize| crosses[t].norm() <= tol * longest_side(vertices, &triangles[t]);
    let mut order: Vec<usize> = (0..triangles.len()).collect();
    order.sort_by(|&a, &b| crosses[b].norm().total_cmp(&crosses[a].norm()));
    let mut group_of = vec![usize::MAX; triangles.len()];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for &seed in order.iter().filter(|&&t| !sliver(t)) {
        if group_of[seed] != usize::MAX {
            continue;
        }
        let n = crosses[seed].normalize();
        let d = n.dot(&vertices[triangles[seed][0] as usize]);
        let members: Vec<usize> = (0..triangles.len())
            .filter(|&t| group_of[t] == usize::MAX)
            .filter(|&t| sliver(t) || crosses[t].dot(&n) > 0.0)
            .filter(|&t| {
                triangles[t]
                    .iter()
                    .all(|&i| (n.dot(&vertices[i as usize]) - d).abs() <= tol)
            })
            .collect();
        for &t in &members {
            group_of[t] = groups.len();
        }
        groups.push(members);
    }
    if group_of.contains(&usize::MAX) {
        return Err(hull_error("a degenerate hull triangle lies on no face"));
    }
    Ok(groups)
}

fn hull_error(what: &str) -> ShapeError {
    ShapeError::new(
        format!("the convex hull of the points is not a clean polyhedron ({what})"),
        "remove points that nearly coincide or nearly lie on a face of the others",
    )
}

/// The boundary of a set of outward triangles on one plane: the directed
/// edges whose reverse is not in the set, chained into one loop (CCW seen
/// from outside, since each triangle is).
fn boundary_loop(triangles: &[[u32; 3]]) -> Result<Vec<u32>, ShapeError> {
    let directed: HashSet<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .collect();
    let mut next: HashMap<u32, u32> = HashMap::new();
    for &(a, b) in &directed {
        if !directed.contains(&(b, a)) && next.insert(a, b).is_some() {
            return Err(hull_error("a face boundary passes a vertex twice"));
        }
    }
    let start = *next
        .keys()
        .min()
        .ok_or_else(|| hull_error("a face has no boundary"))?;
    let mut ring = vec![start];
    let mut at = next[&start];
    while at != start {
        if ring.len() > next.len() {
            return Err(hull_error("a face boundary does not close"));
        }
        ring.push(at);
        at = *next
            .get(&at)
            .ok_or_else(|| hull_error("a face boundary does not close"))?;
    }
    if ring.len() != next.len() {
        return Err(hull_error("a face has more than one boundary"));
    }
    Ok(ring)
}

/// Removes loop vertices that lie (within `tol`) on the segment between
/// their neighbours: they are points on an edge, not corners.
fn drop_collinear(mut ring: Vec<u32>, vertices: &[Vector3<f64>], tol: f64) -> Vec<u32> {
    let mut k = 0;
    let mut unchanged = 0;
    while ring.len() > 3 && unchanged < ring.len() {
        let n = ring.len();
        let [p, v, q] =
            [ring[(k + n - 1) % n], ring[k % n], ring[(k + 1) % n]].map(|i| vertices[i as usize]);
        let chord = q - p;
        let off_line = (v - p).cross(&chord).norm() / chord.norm();
        if off_line <= tol {
            ring.remove(k % n);
            unchanged = 0;
        } else {
            k += 1;
            unchanged += 1;
        }
        k %= ring.len();
    }
    ring
}

/// Keeps only the hull vertices some loop uses (true corners), renumbered in
/// their hull order, and the loops in the new numbering.
fn compact(hull: &[Vector3<f64>], loops: &[Vec<u32>]) -> (Vec<Vector3<f64>>, Vec<Vec<u32>>) {
    let mut used = vec![false; hull.len()];
    for &i in loops.iter().flatten() {
        used[i as usize] = true;
    }
    let mut new_index = vec![u32::MAX; hull.len()];
    let mut vertices = Vec::new();
    for (i, _) in used.iter().enumerate().filter(|(_, &u)| u) {
        new_index[i] = vertices.len() as u32;
        vertices.push(hull[i]);
    }
    let loops = loops
        .iter()
        .map(|l| l.iter().map(|&i| new_index[i as usize]).collect())
        .collect();
    (vertices, loops)
}

/// With `require_convex`: each input point must be a distinct corner.
fn check_all_corners(
    points: &[Vector3<f64>],
    corners: &[Vector3<f64>],
    tol: f64,
) -> Result<(), ShapeError> {
    let mut owner: Vec<Option<usize>> = vec![None; corners.len()];
    for (i, p) in points.iter().enumerate() {
        let Some(c) = corners.iter().position(|c| (c - p).norm() <= tol) else {
            return Err(ShapeError::new(
                format!(
                    "vertex {i} ({:?}, {:?}, {:?}) is not a corner of the convex hull: it lies inside it, or on one of its faces or edges",
                    p.x, p.y, p.z
                ),
                format!("remove vertex {i} or move it outwards, or set `convex: false` to take the convex hull of the points"),
            ));
        };
        if let Some(j) = owner[c] {
            return Err(ShapeError::new(
                format!("vertex {i} repeats vertex {j}"),
                format!("remove vertex {i}, or set `convex: false` (duplicates are then dropped)"),
            ));
        }
        owner[c] = Some(i);
    }
    Ok(())
}

/// Uniform-density mass properties of a closed polyhedron.
struct MassProperties {
    volume: f64,
    centroid: Vector3<f64>,
    /// Inertia tensor about the centroid / mass, in the input frame.
    inertia_per_mass: Matrix3<f64>,
}

/// The faces as triangles (fans from each loop's first vertex), outward.
fn fan_triangles<'a>(
    vertices: &'a [Vector3<f64>],
    loops: &'a [Vec<u32>],
) -> impl Iterator<Item = [Vector3<f64>; 3]> + 'a {
    loops.iter().flat_map(move |l| {
        (1..l.len() - 1).map(move |k| [l[0], l[k], l[k + 1]].map(|i| vertices[i as usize]))
    })
}

/// Volume, centroid and inertia by signed tetrahedra: each face triangle and
/// an apex inside make one tetrahedron; their sums are exact for any closed
/// polyhedron (Tonon 2004). The inertia pass uses the centroid as apex, so
/// the tensor comes out about the centroid directly.
fn mass_properties(vertices: &[Vector3<f64>], loops: &[Vec<u32>]) -> MassProperties {
    let apex = vertices.iter().sum::<Vector3<f64>>() / vertices.len() as f64;
    let mut det_sum = 0.0;
    let mut moment = Vector3::zeros();
    for [a, b, c] in fan_triangles(vertices, loops) {
        let (a, b, c) = (a - apex, b - apex, c - apex);
        let det = a.dot(&b.cross(&c));
        det_sum += det;
        // A tetrahedron's centroid is the mean of its corners (one is 0 here).
        moment += det * (a + b + c) / 4.0;
    }
    let volume = det_sum / 6.0;
    let centroid = apex + moment / det_sum;
    let covariance = covariance_about(vertices, loops, &centroid);
    let inertia = Matrix3::identity() * covariance.trace() - covariance;
    MassProperties {
        volume,
        centroid,
        inertia_per_mass: inertia / volume,
    }
}

/// ∫ x xᵀ dV over the polyhedron, x measured from `origin`. For the
/// tetrahedron (0, a, b, c): det[a b c]/120 · (a aᵀ + b bᵀ + c cᵀ + s sᵀ),
/// s = a + b + c.
fn covariance_about(
    vertices: &[Vector3<f64>],
    loops: &[Vec<u32>],
    origin: &Vector3<f64>,
) -> Matrix3<f64> {
    let mut c = Matrix3::zeros();
    for [a, b, d] in fan_triangles(vertices, loops) {
        let (a, b, d) = (a - origin, b - origin, d - origin);
        let det = a.dot(&b.cross(&d));
        let s = a + b + d;
        c += (a * a.transpose() + b * b.transpose() + d * d.transpose() + s * s.transpose())
            * (det / 120.0);
    }
    c
}

/// Principal moments (ascending) and the rotation whose columns are the
/// matching principal axes, right-handed. An isotropic tensor keeps the
/// identity, so symmetric shapes keep the axes they were given in.
fn principal_axes(inertia: &Matrix3<f64>) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let eigen = SymmetricEigen::new(*inertia);
    let mut order = [0, 1, 2];
    order.sort_by(|&i, &j| eigen.eigenvalues[i].total_cmp(&eigen.eigenvalues[j]));
    let moments = Vector3::from_fn(|k, _| eigen.eigenvalues[order[k]]);
    if moments[2] - moments[0] <= ISOTROPY_TOLERANCE * moments[2].abs() {
        return (moments, UnitQuaternion::identity());
    }
    let mut axes = Matrix3::from_fn(|r, k| eigen.eigenvectors[(r, order[k])]);
    if axes.determinant() < 0.0 {
        axes.set_column(2, &(-axes.column(2)));
    }
    let rotation = Rotation3::from_matrix_unchecked(axes);
    (moments, UnitQuaternion::from_rotation_matrix(&rotation))
}

/// The contact geometry from body-frame vertices and CCW loops: face planes
/// (Newell normals, outermost offsets), unique edges and the two radii.
fn body_geometry(
    vertices: Vec<Vector3<f64>>,
    loops: &[Vec<u32>],
) -> Result<ConvexPolyhedron<f64>, ShapeError> {
    let mut faces = Vec::with_capacity(loops.len());
    let mut face_vertices = Vec::new();
    for l in loops {
        let (normal, offset) = face_plane(&vertices, l);
        faces.push(Face {
            normal,
            offset,
            first: face_vertices.len() as u32,
            count: l.len() as u32,
        });
        face_vertices.extend_from_slice(l);
    }
    let edges = build_edges(loops)?;
    let bounding_radius = vertices.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let inscribed_radius = faces.iter().map(|f| f.offset).fold(f64::INFINITY, f64::min);
    Ok(ConvexPolyhedron {
        vertices,
        faces,
        face_vertices,
        edges,
        bounding_radius,
        inscribed_radius,
    })
}

/// A loop's outward unit normal (Newell's method: robust for slightly
/// non-planar loops) and its plane offset: the largest over the loop's
/// vertices, so that a face merged within the tolerance (e.g. from `f32`
/// STL coordinates) never has a vertex outside its plane.
fn face_plane(vertices: &[Vector3<f64>], ring: &[u32]) -> (Vector3<f64>, f64) {
    let n = ring.len();
    let normal = (0..n)
        .map(|k| vertices[ring[k] as usize].cross(&vertices[ring[(k + 1) % n] as usize]))
        .sum::<Vector3<f64>>()
        .normalize();
    let offset = ring
        .iter()
        .map(|&i| normal.dot(&vertices[i as usize]))
        .fold(f64::NEG_INFINITY, f64::max);
    (normal, offset)
}

/// Every edge once, `faces[0]` the face whose loop runs a -> b. Fails unless
/// each edge has exactly two faces running it in opposite directions.
fn build_edges(loops: &[Vec<u32>]) -> Result<Vec<Edge>, ShapeError> {
    let mut edges: Vec<Edge> = Vec::new();
    let mut index: HashMap<(u32, u32), usize> = HashMap::new();
    for (f, l) in loops.iter().enumerate() {
        for k in 0..l.len() {
            let (a, b) = (l[k], l[(k + 1) % l.len()]);
            match index.get(&(a.min(b), a.max(b))) {
                None => {
                    index.insert((a.min(b), a.max(b)), edges.len());
                    edges.push(Edge {
                        a,
                        b,
                        faces: [f as u32, u32::MAX],
                    });
                }
                Some(&e) if edges[e].a == b && edges[e].faces[1] == u32::MAX => {
                    edges[e].faces[1] = f as u32;
                }
                Some(_) => return Err(hull_error("an edge is shared wrongly by its faces")),
            }
        }
    }
    if edges.iter().any(|e| e.faces[1] == u32::MAX) {
        return Err(hull_error("an edge has only one face"));
    }
    Ok(edges)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    fn shape(solid: PlatonicSolid, r: f64) -> PolyhedronShape {
        PolyhedronShape::platonic(solid, r).unwrap()
    }

    /// Edge length of a shape whose edges are all equal (platonic solids).
    fn edge_length(s: &PolyhedronShape) -> f64 {
        let g = &s.geometry;
        let e = g.edges[0];
        (g.vertices[e.a as usize] - g.vertices[e.b as usize]).norm()
    }

    pub(crate) fn face_sizes(s: &PolyhedronShape) -> Vec<u32> {
        s.geometry.faces.iter().map(|f| f.count).collect()
    }

    /// The invariants the contact code relies on, with face vertices on
    /// their plane within `planarity` (relative to the size).
    fn check_topology_within(s: &PolyhedronShape, planarity: f64) {
        let g = &s.geometry;
        let (v, e, f) = (g.vertices.len(), g.edges.len(), g.faces.len());
        assert_eq!(v + f, e + 2, "Euler characteristic");
        let eps = planarity * g.bounding_radius;
        for (fi, face) in g.faces.iter().enumerate() {
            assert_relative_eq!(face.normal.norm(), 1.0, epsilon = 1e-12);
            assert!(face.offset > 0.0);
            for &i in g.face_loop(fi) {
                assert_relative_eq!(
                    face.normal.dot(&g.vertices[i as usize]),
                    face.offset,
                    epsilon = eps
                );
            }
            // Outward: no vertex beyond any face plane.
            for x in &g.vertices {
                assert!(face.normal.dot(x) <= face.offset + 1e-12 * g.bounding_radius);
            }
            // CCW seen from outside: the loop's own normal agrees.
            let l = g.face_loop(fi);
            let [a, b, c] = [l[0], l[1], l[2]].map(|i| g.vertices[i as usize]);
            assert!((b - a).cross(&(c - b)).dot(&face.normal) > 0.0);
        }
        let mut seen = std::collections::HashSet::new();
        for edge in &g.edges {
            assert!(
                seen.insert((edge.a.min(edge.b), edge.a.max(edge.b))),
                "edge twice"
            );
            let runs = |f: u32, x: u32, y: u32| {
                let l = g.face_loop(f as usize);
                (0..l.len()).any(|k| l[k] == x && l[(k + 1) % l.len()] == y)
            };
            assert!(runs(edge.faces[0], edge.a, edge.b));
            assert!(runs(edge.faces[1], edge.b, edge.a));
        }
        let max_r = g.vertices.iter().map(|x| x.norm()).fold(0.0, f64::max);
        assert_eq!(g.bounding_radius, max_r);
        let min_offset = g
            .faces
            .iter()
            .map(|f| f.offset)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(g.inscribed_radius, min_offset);
        assert!(g.inscribed_radius < g.bounding_radius);
    }

    pub(crate) fn check_topology(s: &PolyhedronShape) {
        check_topology_within(s, 1e-9);
    }

    #[test]
    fn platonic_volumes_match_closed_forms() {
        let r = 0.7;
        for solid in PlatonicSolid::ALL {
            let s = shape(solid, r);
            let a = edge_length(&s);
            let s5 = 5f64.sqrt();
            let closed = match solid {
                PlatonicSolid::Tetrahedron => a.powi(3) / (6.0 * 2f64.sqrt()),
                PlatonicSolid::Cube => a.powi(3),
                PlatonicSolid::Octahedron => a.powi(3) * 2f64.sqrt() / 3.0,
                PlatonicSolid::Dodecahedron => a.powi(3) * (15.0 + 7.0 * s5) / 4.0,
                PlatonicSolid::Icosahedron => a.powi(3) * 5.0 * (3.0 + s5) / 12.0,
            };
            assert_relative_eq!(s.volume, closed, max_relative = 1e-12);
            assert_relative_eq!(
                s.volume,
                solid.volume_per_circumradius_cubed() * r.powi(3),
                max_relative = 1e-12
            );
            assert_relative_eq!(s.geometry.bounding_radius, r, max_relative = 1e-12);
            assert_relative_eq!(s.centroid.norm(), 0.0, epsilon = 1e-12);
            assert_relative_eq!(
                4.0 / 3.0 * PI * s.equivalent_radius.powi(3),
                s.volume,
                max_relative = 1e-12
            );
        }
    }

    #[test]
    fn platonic_solids_are_isotropic_with_closed_form_moments() {
        for solid in PlatonicSolid::ALL {
            let s = shape(solid, 1.3);
            let a = edge_length(&s);
            // I/m in units of a² (e.g. Wikipedia "List of moments of inertia";
            // the cube's a²/6 follows from (a² + a²)/12).
            let per_a2 = match solid {
                PlatonicSolid::Tetrahedron => 1.0 / 20.0,
                PlatonicSolid::Cube => 1.0 / 6.0,
                PlatonicSolid::Octahedron => 1.0 / 10.0,
                PlatonicSolid::Dodecahedron => (95.0 + 39.0 * 5f64.sqrt()) / 300.0,
                PlatonicSolid::Icosahedron => PHI * PHI / 10.0,
            };
            for k in 0..3 {
                assert_relative_eq!(s.inertia_per_mass[k], per_a2 * a * a, max_relative = 1e-12);
            }
            // Isotropic: the body frame is the input frame.
            assert_eq!(s.body_to_input, UnitQuaternion::identity());
            let input = platonic_points(solid, 1.3);
            for x in &s.geometry.vertices {
                assert!(input.iter().any(|p| (p - x).norm() < 1e-12));
            }
        }
    }

    #[test]
    fn cube_of_edge_a_has_a_squared_over_six() {
        let a: f64 = 0.02;
        let s = shape(PlatonicSolid::Cube, a * 3f64.sqrt() / 2.0);
        assert_relative_eq!(edge_length(&s), a, max_relative = 1e-12);
        assert_relative_eq!(s.volume, a.powi(3), max_relative = 1e-12);
        for k in 0..3 {
            assert_relative_eq!(s.inertia_per_mass[k], a * a / 6.0, max_relative = 1e-12);
        }
        assert_relative_eq!(s.geometry.inscribed_radius, a / 2.0, max_relative = 1e-12);
    }

    fn box_points(sides: [f64; 3]) -> Vec<Vector3<f64>> {
        let mut p = Vec::new();
        for i in 0..8 {
            let corner = |k: usize| if i >> k & 1 == 1 { 0.5 } else { -0.5 } * sides[k];
            p.push(Vector3::new(corner(0), corner(1), corner(2)));
        }
        p
    }

    #[test]
    fn rotated_shifted_box_recovers_its_frame() {
        let rotation = UnitQuaternion::from_euler_angles(0.37, -1.21, 2.03);
        let shift = Vector3::new(4.0, -2.5, 0.75);
        let input: Vec<Vector3<f64>> = box_points([1.0, 2.0, 3.0])
            .iter()
            .map(|p| shift + rotation * p)
            .collect();
        let s = PolyhedronShape::from_points(&input, true).unwrap();
        check_topology(&s);
        assert_relative_eq!(s.volume, 6.0, max_relative = 1e-12);
        let (a2, b2, c2) = (1.0, 4.0, 9.0);
        let expected = Vector3::new((a2 + b2) / 12.0, (a2 + c2) / 12.0, (b2 + c2) / 12.0);
        assert_relative_eq!(s.inertia_per_mass, expected, max_relative = 1e-10);
        assert_relative_eq!(s.centroid, shift, epsilon = 1e-12);
        // Ascending moments put the longest side (3) on body x.
        let half = Vector3::new(1.5, 1.0, 0.5);
        for x in &s.geometry.vertices {
            assert_relative_eq!(x.abs(), half, epsilon = 1e-10);
            let back = s.to_input(x);
            assert!(input.iter().any(|p| (p - back).norm() < 1e-10));
        }
        assert_eq!(s.geometry.vertices.len(), 8);
        let r = s.body_to_input.to_rotation_matrix();
        assert_relative_eq!(r.matrix().determinant(), 1.0, epsilon = 1e-12);
    }

    #[test]
    fn topology_and_face_counts() {
        let cases = [
            (PlatonicSolid::Tetrahedron, 4, 3),
            (PlatonicSolid::Cube, 6, 4),
            (PlatonicSolid::Octahedron, 8, 3),
            (PlatonicSolid::Dodecahedron, 12, 5),
            (PlatonicSolid::Icosahedron, 20, 3),
        ];
        for (solid, faces, sides) in cases {
            let s = shape(solid, 1.0);
            check_topology(&s);
            assert_eq!(face_sizes(&s), vec![sides; faces], "{solid:?}");
        }
    }

    #[test]
    fn equivalent_diameter_gives_the_sphere_volume() {
        let d = 0.0081;
        for solid in PlatonicSolid::ALL {
            let r = circumradius_for_equivalent_diameter(solid, d);
            let s = shape(solid, r);
            assert_relative_eq!(s.volume, PI * d.powi(3) / 6.0, max_relative = 1e-12);
            assert_relative_eq!(s.equivalent_radius, d / 2.0, max_relative = 1e-12);
        }
    }

    #[test]
    fn lab_dodecahedron_volume() {
        let s = shape(PlatonicSolid::Dodecahedron, 4.95e-3);
        assert_relative_eq!(s.volume, 3.38e-7, max_relative = 2e-3);
    }

    /// A cube with points that are no corners: a face centre, an edge
    /// midpoint and a face point pushed out by 1e-9 (within the tolerance;
    /// the hull keeps them, so the merging must remove them), then exact
    /// face centres, edge midpoints, the centre and a repeated corner.
    fn cube_with_extras() -> Vec<Vector3<f64>> {
        let mut p = box_points([2.0, 2.0, 2.0]);
        p.push(Vector3::new(0.0, 0.0, 1.0 + 1e-9));
        p.push(Vector3::new(1.0 + 1e-9, 1.0 + 1e-9, 0.0));
        p.push(Vector3::new(0.3, -1.0 - 1e-9, 0.2));
        for k in 0..3 {
            for s in [-1.0, 1.0] {
                let mut c = Vector3::zeros();
                c[k] = s;
                p.push(c); // face centre
                for t in [-1.0, 1.0] {
                    let mut m = Vector3::zeros();
                    m[k] = s;
                    m[(k + 1) % 3] = t;
                    p.push(m); // edge midpoint
                }
            }
        }
        p.push(Vector3::zeros());
        p.push(p[3]);
        p
    }

    #[test]
    fn points_on_faces_and_edges_are_dropped() {
        let s = PolyhedronShape::from_points(&cube_with_extras(), false).unwrap();
        check_topology(&s);
        assert_eq!(s.geometry.vertices.len(), 8);
        assert_eq!(face_sizes(&s), vec![4; 6]);
        assert_relative_eq!(s.volume, 8.0, max_relative = 1e-12);
    }

    /// Deterministic pseudo-random numbers in [-1, 1) for the tests.
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    #[test]
    fn random_clouds_give_valid_polyhedra() {
        let mut state = 7;
        for n in [4, 5, 10, 50, 300] {
            let points: Vec<Vector3<f64>> = (0..n)
                .map(|_| Vector3::new(lcg(&mut state), lcg(&mut state), lcg(&mut state)))
                .collect();
            let s = PolyhedronShape::from_points(&points, false).unwrap();
            check_topology(&s);
            assert!(s.volume > 0.0 && s.volume < 8.0);
            let m = s.inertia_per_mass;
            assert!(m[0] <= m[1] && m[1] <= m[2]);
            for x in &s.geometry.vertices {
                let back = s.to_input(x);
                assert!(points.iter().any(|p| (p - back).norm() < 1e-12));
            }
        }
    }

    #[test]
    fn f32_rounded_rotated_dodecahedron_keeps_its_pentagons() {
        // What an STL export of a lab particle gives: f32 coordinates.
        let rotation = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let points: Vec<Vector3<f64>> = platonic_points(PlatonicSolid::Dodecahedron, 4.95e-3)
            .iter()
            .map(|p| (rotation * p).map(|c| c as f32 as f64))
            .collect();
        let s = PolyhedronShape::from_points(&points, true).unwrap();
        check_topology_within(&s, 1e-6);
        assert_eq!(face_sizes(&s), vec![5; 12]);
        assert_relative_eq!(s.volume, 3.378e-7, max_relative = 1e-3);
    }

    #[test]
    fn require_convex_names_the_first_non_corner() {
        let e = PolyhedronShape::from_points(&cube_with_extras(), true).unwrap_err();
        assert!(e.problem.contains("vertex 8 "), "{e}");
        let mut p = box_points([1.0, 1.0, 1.0]);
        p.push(p[2]);
        let e = PolyhedronShape::from_points(&p, true).unwrap_err();
        assert!(e.problem.contains("vertex 8 repeats vertex 2"), "{e}");
        assert!(PolyhedronShape::from_points(&p, false).is_ok());
    }

    #[test]
    fn bad_point_sets_are_errors() {
        let three = [Vector3::zeros(), Vector3::x(), Vector3::y()];
        assert!(PolyhedronShape::from_points(&three, false).is_err());
        let mut nan = box_points([1.0; 3]);
        nan[5].y = f64::NAN;
        let e = PolyhedronShape::from_points(&nan, false).unwrap_err();
        assert!(e.problem.contains("vertex 5"), "{e}");
        let mut inf = box_points([1.0; 3]);
        inf[0].z = f64::INFINITY;
        assert!(PolyhedronShape::from_points(&inf, false).is_err());
        let flat: Vec<Vector3<f64>> = (0..6)
            .map(|i| Vector3::new((i % 3) as f64, (i / 3) as f64, 0.0))
            .collect();
        assert!(PolyhedronShape::from_points(&flat, false).is_err());
        let line: Vec<Vector3<f64>> = (0..5).map(|i| Vector3::x() * i as f64).collect();
        assert!(PolyhedronShape::from_points(&line, false).is_err());
        let same = vec![Vector3::new(1.0, 2.0, 3.0); 5];
        assert!(PolyhedronShape::from_points(&same, false).is_err());
        assert!(PolyhedronShape::platonic(PlatonicSolid::Cube, 0.0).is_err());
        assert!(PolyhedronShape::platonic(PlatonicSolid::Cube, f64::NAN).is_err());
    }

    #[test]
    fn cast_to_f32_keeps_the_topology() {
        let s = shape(PlatonicSolid::Dodecahedron, 1.0);
        let g = s.geometry.cast::<f32>();
        assert_eq!(g.edges, s.geometry.edges);
        assert_eq!(g.face_vertices, s.geometry.face_vertices);
    }
}
