//! Contact of convex polyhedra with polyhedra, spheres and walls: the fast
//! path that the CPU backend runs in `f64` and that the GPU shader mirrors in
//! `f32`. No allocation, no recursion, fixed-size stack buffers and plain
//! loops, so that each function translates line by line to WGSL.
//!
//! # The contact rule
//!
//! This is the specification both backends follow.
//!
//! **Normal: the separating-axis test (SAT).** The candidate axes are the face
//! normals of `a`, the face normals of `b`, and the normalised cross products
//! of an edge of `a` with an edge of `b`. The depth along an axis is the
//! overlap of the two bodies' projections on it; an axis with depth <= 0
//! separates them and there is no contact. Otherwise the contact normal is the
//! axis of least depth (for convex polyhedra that is the exact penetration
//! depth, the shortest translation that separates them), oriented from `b`
//! to `a`. Ties, so that the normal does not flicker between equivalent axes
//! under rounding: with `tol = TIE_TOLERANCE * (r_a + r_b)` (the bounding
//! radii; 1e-6 of their sum, ten times f32 rounding of a coordinate), an
//! edge-edge axis is taken only if its depth is below the best face axis's by
//! more than `tol`, and a face of `b` only if its depth is below the best face
//! of `a` by more than `tol` (a's faces first).
//!
//! **Which edge pairs.** Only pairs whose arcs on the Gauss map cross (the
//! pair forms a face of the Minkowski difference, Gregorius, GDC 2013: any
//! other pair gives an axis along which the two edges do not support the
//! bodies), and only edges that may cross into the other body: an edge whose
//! two ends are both outside one face plane of the other body (by more than
//! `tol`) lies wholly outside it and is skipped. The outside flags come free
//! from the vertex-to-plane distances the face axes compute. This pruning
//! assumes the least deep edge pair crosses into the other body, which holds
//! when the bodies overlap with the closest points of the two edges inside
//! the edges (the case of the penetration depth's pair), but it can hide a
//! *separating* edge pair, one more than `tol` apart. So a contact found with
//! pruned edges is accepted only with a witness, a point of one body's
//! surface inside the other (within `tol`): for a face axis the deepest
//! clipped point inside the reference body, for an edge axis the closest
//! point on a's edge inside b. Without one, the edge axes are searched again
//! without pruning. For polyhedra whose dihedral angles are all >= 90 degrees
//! (the platonic solids but the tetrahedron) a true contact always has its
//! witness, so the second search runs only for separated pairs the first one
//! missed. (Near-)parallel edges (sine of their angle below 1e-4) are
//! skipped: their axis is covered by a face axis.
//!
//! **Force point.** A face axis picks a reference face (the one giving the
//! axis) and an incident face (the other body's face most anti-parallel to
//! it). The incident polygon is clipped against the reference face's side
//! planes (Sutherland-Hodgman); each clipped point `p` below the reference
//! plane, at depth `d_i = offset - n.p > 0`, contributes the point
//! `p + n d_i / 2`, halfway between the two surfaces. An edge-edge axis gives
//! one point, the midpoint of the closest points of the two edge segments,
//! with the SAT depth. The overlap is `max d_i` and the force point the
//! depth-weighted centroid `sum d_i p_i / sum d_i`. Why: a dodecahedron lying
//! flat on a face gets its force at the face's centre, so no spurious torque
//! and it rests without creeping or rocking; a tilted face gets a restoring
//! torque, continuous in the pose, because a point entering or leaving the
//! contact does so with weight -> 0. If clipping leaves no penetrating point
//! (degenerate), the deepest vertex of the incident body is used with the
//! SAT depth.
//!
//! **Sphere.** The closest point of the polyhedron to the centre: outside,
//! over the faces whose plane the centre is in front of, the closest point of
//! that face polygon; inside (or on the surface), the face of largest signed
//! distance. Depth = radius - signed distance, normal from the centre towards
//! the polyhedron (inside: minus that face's normal, so a centre on the
//! surface gives no NaN), point halfway between the two surfaces.
//!
//! **Walls.** A plane: every vertex below it with `d_i` = minus its signed
//! distance, points `v_i + n d_i / 2`, the plane's normal. A polygon: the SAT
//! and clipping above with the polygon as a zero-thickness body (faces `+n`
//! and `-n`, its edges). A polygon edge's two face normals are opposite, so
//! its Gauss map is not the arc between them but the half circle from `+n`
//! through the edge's outward direction in the plane to `-n`: the Gauss-map
//! test runs on its two quarter arcs. The pruning of edges that cross into
//! the other body does not apply either (an edge of the polyhedron wholly
//! behind the polygon's plane can meet a polygon edge that dips into the
//! polyhedron), so every edge of the polyhedron is tried against every
//! polygon edge. The normal points from the wall towards the polyhedron.
//!
//! **Early outs.** Bounding spheres (one dot product), then the SAT, which
//! stops at the first separating axis. Its face search visits first the
//! face that most faces the other body (least `offset - n.c`, `c` the other
//! centroid) and skips each face whose depth provably exceeds the least one
//! found (depth >= `offset - n.c`): for a near miss the first face usually
//! separates, so a trial axis along the line of centres (40 more dot
//! products) was measured to cost more than it saves and is not used.
//! Everything is computed in `a`'s body frame; `b`'s face normals are
//! rotated into the frame of the body they are tested against, so that no
//! array of transformed vertices is needed.
//!
//! Capacity: at most [`MAX_VERTICES`] vertices per polyhedron and
//! [`MAX_FACE_VERTICES`] per face or wall polygon (see [`fits`]). Faces
//! beyond the 32nd only lose the edge pruning, not correctness.

use crate::physics::contact_law::ContactGeometry;
use crate::physics::geometry::WallElement;
use crate::physics::polyhedron::{ConvexPolyhedron, Edge};
use crate::real::Real;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

pub mod exact;

/// Most vertices of one polyhedron (the per-vertex outside flags live in
/// stack arrays of this size).
pub const MAX_VERTICES: usize = 64;
/// Most vertices of one face or of one wall polygon.
pub const MAX_FACE_VERTICES: usize = 16;
/// Most edges of one polyhedron (Euler: E <= 3V - 6), for u8 edge lists.
const MAX_EDGES: usize = 3 * MAX_VERTICES - 6;
/// A convex k-gon clipped by m planes has at most k + m corners.
const CLIP_CAPACITY: usize = 2 * MAX_FACE_VERTICES;
/// The tie tolerance, relative to the summed bounding radii.
pub const TIE_TOLERANCE: f64 = 1e-6;
/// Gauss-map arcs cross only if their ends are off each other's plane by more
/// than this many machine epsilons (sin^2 of the angle, both ends together):
/// ten times the rounding of the dot products.
const ARC_EPSILONS: f64 = 64.0;
/// Edge pairs with sin^2 of their angle below this are treated as parallel.
const PARALLEL_SIN2: f64 = 1e-8;

/// Whether a polyhedron fits the fixed-size buffers of this module.
pub fn fits<R: Real>(p: &ConvexPolyhedron<R>) -> bool {
    p.vertices.len() <= MAX_VERTICES
        && p.faces
            .iter()
            .all(|f| f.count as usize <= MAX_FACE_VERTICES)
}

/// Where a body is: `x_world = position + rotation * x_body`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose<R: Real> {
    pub position: Vector3<R>,
    pub rotation: Matrix3<R>,
}

impl<R: Real> Pose<R> {
    pub fn new(position: Vector3<R>, orientation: &UnitQuaternion<R>) -> Self {
        Pose {
            position,
            rotation: orientation.to_rotation_matrix().into_inner(),
        }
    }

    #[inline(always)]
    pub fn to_world(&self, x_body: &Vector3<R>) -> Vector3<R> {
        self.position + self.rotation * x_body
    }

    #[inline(always)]
    pub fn to_body(&self, x_world: &Vector3<R>) -> Vector3<R> {
        self.rotation.tr_mul(&(x_world - self.position))
    }
}

/// A contact as the force law needs it, kept as sums so that the pieces of
/// one contact met on several coplanar wall elements can be merged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Manifold<R: Real> {
    /// Unit normal from b to a.
    pub normal: Vector3<R>,
    /// The largest depth of the contact's points.
    pub overlap: R,
    /// sum d_i p_i over the contact's points.
    pub weighted_sum: Vector3<R>,
    /// sum d_i.
    pub weight: R,
    /// The integral of d p over the contact patch (the incident face inside the
    /// reference face and below its plane, d the local depth, p the point
    /// halfway between the surfaces).
    pub patch_moment: Vector3<R>,
    /// The integral of d over the patch.
    pub patch_weight: R,
    /// The patch's area (projected on the reference plane).
    pub patch_area: R,
}

impl<R: Real> Manifold<R> {
    /// Normal, overlap and force point: the depth-weighted centroid of the
    /// patch, or of the points for a contact without one (a vertex or an edge).
    pub fn geometry(&self) -> ContactGeometry<R> {
        let point = if self.patch_weight > R::zero() {
            self.patch_moment / self.patch_weight
        } else {
            self.weighted_sum / self.weight
        };
        ContactGeometry {
            normal: self.normal,
            overlap: self.overlap,
            point,
            patch_area: self.patch_area,
        }
    }

    /// The same contact in a frame whose origin is at `-by` in this one (its
    /// points moved by `by`).
    pub fn shifted(&self, by: &Vector3<R>) -> Manifold<R> {
        Manifold {
            weighted_sum: self.weighted_sum + by * self.weight,
            patch_moment: self.patch_moment + by * self.patch_weight,
            ..*self
        }
    }

    /// Adds the points of another piece of the same contact (same normal).
    /// The patch integrals add exactly, so a face split over two triangles
    /// gives the force point of the whole face.
    pub fn merge(&mut self, other: &Manifold<R>) {
        self.overlap = self.overlap.max(other.overlap);
        self.weighted_sum += other.weighted_sum;
        self.weight += other.weight;
        self.patch_moment += other.patch_moment;
        self.patch_weight += other.patch_weight;
        self.patch_area += other.patch_area;
    }
}

/// Larger than any depth or distance in a scene; starts a minimum search.
#[inline(always)]
fn huge<R: Real>() -> R {
    R::of(1e30)
}

/// A rigid map from one body frame to another: `x -> rot * x + shift`.
#[derive(Clone, Copy, Debug)]
struct RigidMap<R: Real> {
    rot: Matrix3<R>,
    shift: Vector3<R>,
}

impl<R: Real> RigidMap<R> {
    /// From b's body frame to a's.
    fn between(pa: &Pose<R>, pb: &Pose<R>) -> Self {
        RigidMap {
            rot: pa.rotation.tr_mul(&pb.rotation),
            shift: pa.rotation.tr_mul(&(pb.position - pa.position)),
        }
    }

    fn identity() -> Self {
        RigidMap {
            rot: Matrix3::identity(),
            shift: Vector3::zeros(),
        }
    }

    fn inverse(&self) -> Self {
        let rot = self.rot.transpose();
        RigidMap {
            shift: -(rot * self.shift),
            rot,
        }
    }

    #[inline(always)]
    fn point(&self, x: &Vector3<R>) -> Vector3<R> {
        self.rot * x + self.shift
    }

    #[inline(always)]
    fn vector(&self, v: &Vector3<R>) -> Vector3<R> {
        self.rot * v
    }
}

/// The sums of a contact's points in a's body frame, before the normal is known.
#[derive(Clone, Copy, Debug)]
struct PointSum<R: Real> {
    overlap: R,
    weighted_sum: Vector3<R>,
    weight: R,
    patch_moment: Vector3<R>,
    patch_weight: R,
    patch_area: R,
}

impl<R: Real> PointSum<R> {
    fn empty() -> Self {
        PointSum {
            overlap: R::zero(),
            weighted_sum: Vector3::zeros(),
            weight: R::zero(),
            patch_moment: Vector3::zeros(),
            patch_weight: R::zero(),
            patch_area: R::zero(),
        }
    }

    /// Adds the patch of `polygon` (a convex loop of the incident face) below
    /// the reference plane `n.x = offset`: depth d = offset - n.x, halfway
    /// point m = x + n d/2.
    fn add_patch(&mut self, polygon: &ClipLoop<R>, n: &Vector3<R>, offset: R) {
        let mut points = [(Vector3::zeros(), R::zero()); CLIP_CAPACITY];
        for (i, x) in polygon.points[..polygon.len].iter().enumerate() {
            let d = offset - n.dot(x);
            points[i] = (x + n * (d * R::of(0.5)), d);
        }
        let (moment, weight, area) = patch_integrals(&points[..polygon.len], n);
        self.patch_moment += moment;
        self.patch_weight += weight;
        self.patch_area += area;
    }

    /// Adds a point at depth `depth`; points that do not penetrate weigh nothing.
    #[inline(always)]
    fn add(&mut self, point: &Vector3<R>, depth: R) {
        if depth > R::zero() {
            self.overlap = self.overlap.max(depth);
            self.weighted_sum += point * depth;
            self.weight += depth;
        }
    }

    /// The world-frame manifold, given the normal (b to a) in a's frame.
    fn into_world(self, normal: &Vector3<R>, pa: &Pose<R>) -> Manifold<R> {
        Manifold {
            normal: pa.rotation * normal,
            overlap: self.overlap,
            weighted_sum: pa.rotation * self.weighted_sum + pa.position * self.weight,
            weight: self.weight,
            patch_moment: pa.rotation * self.patch_moment + pa.position * self.patch_weight,
            patch_weight: self.patch_weight,
            patch_area: self.patch_area,
        }
    }
}

/// The patch integrals of a convex polygon given as its corners' halfway
/// points m_i and depths d_i (both linear over it): the part with d >= 0 is
/// fanned into triangles, over each of which (A its area projected on the
/// plane normal to `n`)
///   int d dA   = A (d0 + d1 + d2) / 3,
///   int d m dA = A / 12 ((d0 + d1 + d2)(m0 + m1 + m2) + d0 m0 + d1 m1 + d2 m2),
/// exactly. Returns (int d m dA, int d dA, area). Additive: a polygon cut in
/// two gives the sums of the whole.
pub(crate) fn patch_integrals<R: Real>(
    corners: &[(Vector3<R>, R)],
    n: &Vector3<R>,
) -> (Vector3<R>, R, R) {
    // Clip to d >= 0 (Sutherland-Hodgman on the depth).
    let mut below = [(Vector3::zeros(), R::zero()); CLIP_CAPACITY];
    let mut len = 0;
    for i in 0..corners.len() {
        let (mp, dp) = corners[i];
        let (mq, dq) = corners[if i + 1 == corners.len() { 0 } else { i + 1 }];
        if dp >= R::zero() && len < CLIP_CAPACITY {
            below[len] = (mp, dp);
            len += 1;
        }
        if (dp >= R::zero()) != (dq >= R::zero()) && len < CLIP_CAPACITY {
            let t = dp / (dp - dq);
            below[len] = (mp + (mq - mp) * t, R::zero());
            len += 1;
        }
    }
    let (mut moment, mut weight, mut area) = (Vector3::zeros(), R::zero(), R::zero());
    if len < 3 {
        return (moment, weight, area);
    }
    let third = R::one() / R::of(3.0);
    let twelfth = R::one() / R::of(12.0);
    let (m0, d0) = below[0];
    for i in 1..len - 1 {
        let ((m1, d1), (m2, d2)) = (below[i], below[i + 1]);
        let a = n.dot(&(m1 - m0).cross(&(m2 - m0))).abs() * R::of(0.5);
        let sum_d = d0 + d1 + d2;
        area += a;
        weight += a * sum_d * third;
        moment += ((m0 + m1 + m2) * sum_d + m0 * d0 + m1 * d1 + m2 * d2) * (a * twelfth);
    }
    (moment, weight, area)
}

/// A small polygon on the stack, of at most `N` points.
#[derive(Clone, Copy, Debug)]
struct Loop<R: Real, const N: usize> {
    points: [Vector3<R>; N],
    len: usize,
}

/// A face or wall polygon.
type FaceLoop<R> = Loop<R, MAX_FACE_VERTICES>;
/// A polygon being clipped.
type ClipLoop<R> = Loop<R, CLIP_CAPACITY>;

impl<R: Real, const N: usize> Loop<R, N> {
    fn empty() -> Self {
        Loop {
            points: [Vector3::zeros(); N],
            len: 0,
        }
    }

    #[inline(always)]
    fn push(&mut self, p: Vector3<R>) {
        if self.len < N {
            self.points[self.len] = p;
            self.len += 1;
        }
    }

    /// Face `f` of `body`, mapped by `map` into the working frame.
    fn of_face(body: &ConvexPolyhedron<R>, f: usize, map: &RigidMap<R>) -> Self {
        let mut l = Loop::empty();
        for &v in body.face_loop(f) {
            l.push(map.point(&body.vertices[v as usize]));
        }
        l
    }

    fn centroid(&self) -> Vector3<R> {
        let mut c = Vector3::zeros();
        for i in 0..self.len {
            c += self.points[i];
        }
        c / R::of(self.len as f64)
    }
}

/// The best (least deep) axis of one kind found so far.
#[derive(Clone, Copy, Debug)]
struct FaceAxis<R: Real> {
    depth: R,
    face: usize,
}

#[derive(Clone, Copy, Debug)]
struct EdgeAxis<R: Real> {
    depth: R,
    /// Unit, from b to a, in a's frame.
    normal: Vector3<R>,
    edge_a: usize,
    edge_b: usize,
}

impl<R: Real> EdgeAxis<R> {
    fn none() -> Self {
        EdgeAxis {
            depth: huge(),
            normal: Vector3::zeros(),
            edge_a: 0,
            edge_b: 0,
        }
    }
}

/// The outside flag of face `f` (faces past the 32nd get none: no pruning).
#[inline(always)]
fn face_bit(f: usize) -> u32 {
    if f < 32 {
        1u32 << f
    } else {
        0
    }
}

/// An edge may cross into the other body unless both its ends are outside
/// one of that body's face planes.
#[inline(always)]
fn may_cross(outside: &[u32; MAX_VERTICES], e: &Edge) -> bool {
    outside[e.a as usize] & outside[e.b as usize] == 0
}

/// The SAT over the faces of `p` against the vertices of `q`: the least
/// depth and its face, or `Err(face)` at the first separating face. `p_to_q` maps
/// p's frame to q's (p's normals are rotated, q's vertices used as they are).
/// Sets in `q_outside` the bits of the faces each vertex of q is outside of.
fn query_faces<R: Real>(
    p: &ConvexPolyhedron<R>,
    q: &ConvexPolyhedron<R>,
    p_to_q: &RigidMap<R>,
    tol: R,
    q_outside: &mut [u32; MAX_VERTICES],
) -> Result<FaceAxis<R>, usize> {
    // With c q's centroid (in p's frame), a face's depth is at least
    // h = offset - n.c (some vertex of q lies at or below c), found without
    // visiting q's vertices. A face with h above the least depth found so
    // far (by tol) can neither be the least deep nor separate: skip it.
    // Visiting first the face of least h, usually the contact face of
    // touching bodies, makes that skip most faces. (A skipped face sets no
    // outside bits, which only weakens the edge pruning.)
    assert!(q.vertices.len() <= MAX_VERTICES, "too many vertices");
    let c = -p_to_q.rot.tr_mul(&p_to_q.shift);
    let mut first = 0;
    let mut least_h = huge::<R>();
    for (f, face) in p.faces.iter().enumerate() {
        let h = face.offset - face.normal.dot(&c);
        if h < least_h {
            least_h = h;
            first = f;
        }
    }
    let mut best = FaceAxis {
        depth: huge(),
        face: 0,
    };
    for k in 0..p.faces.len() {
        // `first`, then the others in order.
        let f = if k == 0 {
            first
        } else if k <= first {
            k - 1
        } else {
            k
        };
        let face = &p.faces[f];
        if face.offset - face.normal.dot(&c) >= best.depth + tol {
            continue;
        }
        let n = p_to_q.vector(&face.normal);
        let offset = face.offset + n.dot(&p_to_q.shift);
        let depth = -lowest_height(&q.vertices, &n, offset, tol, face_bit(f), q_outside);
        if depth <= R::zero() {
            return Err(f);
        }
        if depth < best.depth {
            best = FaceAxis { depth, face: f };
        }
    }
    Ok(best)
}

/// The least height of `vertices` above the plane `n.x = offset`, setting
/// `bit` in `outside` for each vertex more than `tol` above it. Two vertices
/// a step, with a minimum each: one running minimum would chain every step
/// on the latency of the one before.
#[inline(always)]
fn lowest_height<R: Real>(
    vertices: &[Vector3<R>],
    n: &Vector3<R>,
    offset: R,
    tol: R,
    bit: u32,
    outside: &mut [u32; MAX_VERTICES],
) -> R {
    let (mut low_even, mut low_odd) = (huge::<R>(), huge::<R>());
    let mut pairs = vertices.chunks_exact(2);
    for (v, out) in (&mut pairs).zip(outside.chunks_exact_mut(2)) {
        let h0 = n.dot(&v[0]) - offset;
        let h1 = n.dot(&v[1]) - offset;
        low_even = min_of(low_even, h0);
        low_odd = min_of(low_odd, h1);
        // Branch-free: whether a vertex is outside is a coin toss.
        out[0] |= bit * ((h0 > tol) as u32);
        out[1] |= bit * ((h1 > tol) as u32);
    }
    if let [v] = pairs.remainder() {
        let h = n.dot(v) - offset;
        low_even = min_of(low_even, h);
        outside[vertices.len() - 1] |= bit * ((h > tol) as u32);
    }
    min_of(low_even, low_odd)
}

/// The larger of two numbers, as one compare and select.
#[inline(always)]
fn max_of<R: Real>(x: R, y: R) -> R {
    if y > x {
        y
    } else {
        x
    }
}

/// The smaller of two numbers, as one compare and select (`R::min` also
/// handles NaN, which costs a dependent select in the hot loops).
#[inline(always)]
fn min_of<R: Real>(x: R, y: R) -> R {
    if y < x {
        y
    } else {
        x
    }
}

/// Whether the Gauss-map arcs a1-a2 and b1-b2 cross (Gregorius, GDC 2013):
/// each arc straddles the other's plane, on the same hemisphere. `a2xa1`
/// is the first arc's plane normal, passed in since it is reused.
#[inline(always)]
fn arcs_cross<R: Real>(
    a1: &Vector3<R>,
    a2: &Vector3<R>,
    a2xa1: &Vector3<R>,
    b1: &Vector3<R>,
    b2: &Vector3<R>,
) -> bool {
    // Strictly: an arc whose end only touches the other's plane gives the
    // axis of a face, which the face axes cover; counting it would let
    // rounding decide for exactly parallel faces.
    let eps = R::of(ARC_EPSILONS) * R::default_epsilon();
    let b1_side = b1.dot(a2xa1);
    let b2_side = b2.dot(a2xa1);
    if b1_side * b2_side >= -eps * a2xa1.norm_squared() {
        return false;
    }
    let b2xb1 = b2.cross(b1);
    let a1_side = a1.dot(&b2xb1);
    let a2_side = a2.dot(&b2xb1);
    a1_side * a2_side < -eps * b2xb1.norm_squared() && b1_side * a2_side > R::zero()
}

/// The unit axis of two edge directions, or `None` when (nearly) parallel.
#[inline(always)]
fn edge_axis<R: Real>(da: &Vector3<R>, db: &Vector3<R>) -> Option<Vector3<R>> {
    let axis = da.cross(db);
    let len2 = axis.norm_squared();
    if len2 <= R::of(PARALLEL_SIN2) * da.norm_squared() * db.norm_squared() {
        return None;
    }
    Some(axis / len2.sqrt())
}

/// The SAT over the edge pairs that pass the pruning: the least deep axis
/// (depth `huge` if none), or `Err((edge of a, edge of b))` at the first
/// separating one.
fn query_edges<R: Real>(
    a: &ConvexPolyhedron<R>,
    b: &ConvexPolyhedron<R>,
    b_to_a: &RigidMap<R>,
    a_outside: &[u32; MAX_VERTICES],
    b_outside: &[u32; MAX_VERTICES],
) -> Result<EdgeAxis<R>, (usize, usize)> {
    // b's candidate edges, listed once.
    let mut b_edges = [0u8; MAX_EDGES];
    let mut b_count = 0;
    assert!(b.edges.len() <= MAX_EDGES, "too many edges");
    for (ib, eb) in b.edges.iter().enumerate() {
        b_edges[b_count] = ib as u8;
        b_count += may_cross(b_outside, eb) as usize;
    }
    let mut best = EdgeAxis::none();
    for (ia, ea) in a.edges.iter().enumerate() {
        if !may_cross(a_outside, ea) {
            continue;
        }
        // The Gauss-map test runs in b's frame, so that b's normals are used
        // as stored and most pairs are rejected with two dot products.
        let u1 = b_to_a.rot.tr_mul(&a.faces[ea.faces[0] as usize].normal);
        let u2 = b_to_a.rot.tr_mul(&a.faces[ea.faces[1] as usize].normal);
        let u2xu1 = u2.cross(&u1);
        for &ib in &b_edges[..b_count] {
            let ib = ib as usize;
            let eb = &b.edges[ib];
            // The Minkowski difference a - b has b's Gauss map negated.
            let v1 = -b.faces[eb.faces[0] as usize].normal;
            let v2 = -b.faces[eb.faces[1] as usize].normal;
            if !arcs_cross(&u1, &u2, &u2xu1, &v1, &v2) {
                continue;
            }
            let p0 = a.vertices[ea.a as usize];
            let da = a.vertices[ea.b as usize] - p0;
            let q0 = b_to_a.point(&b.vertices[eb.a as usize]);
            let db = b_to_a.point(&b.vertices[eb.b as usize]) - q0;
            let Some((depth, normal)) = edge_pair_depth(&p0, &da, &q0, &db) else {
                continue;
            };
            if depth <= R::zero() {
                return Err((ia, ib));
            }
            if depth < best.depth {
                best = EdgeAxis {
                    depth,
                    normal,
                    edge_a: ia,
                    edge_b: ib,
                };
            }
        }
    }
    Ok(best)
}

/// Along the axis of the edge a: p0 + s da and the edge b: q0 + t db, turned
/// outward from a (whose centroid is the frame's origin): the depth of b's edge
/// behind a's (<= 0: the axis separates) and the normal from b to a. `None` for
/// (near-)parallel edges.
#[inline(always)]
fn edge_pair_depth<R: Real>(
    p0: &Vector3<R>,
    da: &Vector3<R>,
    q0: &Vector3<R>,
    db: &Vector3<R>,
) -> Option<(R, Vector3<R>)> {
    let mut axis = edge_axis(da, db)?;
    if axis.dot(p0) < R::zero() {
        axis = -axis;
    }
    Some((-axis.dot(&(q0 - p0)), -axis))
}

/// The face of `body` whose normal (rotated by `map`) is most anti-parallel to `n`.
fn most_antiparallel_face<R: Real>(
    body: &ConvexPolyhedron<R>,
    map: &RigidMap<R>,
    n: &Vector3<R>,
) -> usize {
    let n_body = map.rot.tr_mul(n);
    let mut best = (huge::<R>(), 0);
    for (f, face) in body.faces.iter().enumerate() {
        let c = face.normal.dot(&n_body);
        if c < best.0 {
            best = (c, f);
        }
    }
    best.1
}

/// Sutherland-Hodgman: the part of `input` on the inner side of the plane
/// `side . x <= limit`.
fn clip_by_plane<R: Real>(input: &ClipLoop<R>, side: &Vector3<R>, limit: R, out: &mut ClipLoop<R>) {
    out.len = 0;
    for i in 0..input.len {
        let p = input.points[i];
        let q = input.points[if i + 1 == input.len { 0 } else { i + 1 }];
        let dp = side.dot(&p) - limit;
        let dq = side.dot(&q) - limit;
        if dp <= R::zero() {
            out.push(p);
        }
        if (dp <= R::zero()) != (dq <= R::zero()) {
            out.push(p + (q - p) * (dp / (dp - dq)));
        }
    }
}

/// Clips `incident` against the side planes of `reference` (a face of
/// normal `n`, plane `n.x = offset`) and sums the clipped points below the
/// plane, each moved halfway to the reference surface. Also returns the
/// deepest clipped point, which lies on the incident body's surface.
fn clip_and_sum<R: Real>(
    reference: &FaceLoop<R>,
    n: &Vector3<R>,
    offset: R,
    incident: &FaceLoop<R>,
) -> (PointSum<R>, Vector3<R>) {
    // The side planes are turned outward with the centroid, so the winding
    // of the reference loop does not matter (wall polygons have either).
    let inside = reference.centroid();
    let mut buffers = [ClipLoop::empty(), ClipLoop::empty()];
    buffers[0].points[..incident.len].copy_from_slice(&incident.points[..incident.len]);
    buffers[0].len = incident.len;
    let mut current = 0;
    for k in 0..reference.len {
        let v = reference.points[k];
        let w = reference.points[if k + 1 == reference.len { 0 } else { k + 1 }];
        let mut side = (w - v).cross(n);
        if side.dot(&(inside - v)) > R::zero() {
            side = -side;
        }
        let (first, second) = buffers.split_at_mut(1);
        let (src, dst) = if current == 0 {
            (&first[0], &mut second[0])
        } else {
            (&second[0], &mut first[0])
        };
        clip_by_plane(src, &side, side.dot(&v), dst);
        current = 1 - current;
        if buffers[current].len == 0 {
            break;
        }
    }
    let clipped = &buffers[current];
    let mut sum = PointSum::empty();
    let mut deepest = Vector3::zeros();
    for i in 0..clipped.len {
        let p = clipped.points[i];
        let depth = offset - n.dot(&p);
        if depth > sum.overlap {
            deepest = p;
        }
        sum.add(&(p + n * (depth * R::of(0.5))), depth);
    }
    sum.add_patch(clipped, n, offset);
    (sum, deepest)
}

/// The fallback of a degenerate clip: the deepest vertex of `body` (mapped
/// by `map`) below the plane `n.x = offset`, with depth `depth`.
fn deepest_vertex<R: Real>(
    body: &ConvexPolyhedron<R>,
    map: &RigidMap<R>,
    n: &Vector3<R>,
    depth: R,
) -> PointSum<R> {
    let mut lowest = (huge::<R>(), Vector3::zeros());
    for v in &body.vertices {
        let p = map.point(v);
        let h = n.dot(&p);
        if h < lowest.0 {
            lowest = (h, p);
        }
    }
    let mut sum = PointSum::empty();
    sum.add(&(lowest.1 + n * (depth * R::of(0.5))), depth);
    sum
}

/// Closest points of the segments p0-p1 and q0-q1 (Ericson, Real-Time
/// Collision Detection 5.1.9); the segments must not be degenerate.
fn closest_points_of_segments<R: Real>(
    p0: &Vector3<R>,
    p1: &Vector3<R>,
    q0: &Vector3<R>,
    q1: &Vector3<R>,
) -> (Vector3<R>, Vector3<R>) {
    let (zero, one) = (R::zero(), R::one());
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let c = d1.dot(&r);
    let b = d1.dot(&d2);
    let denom = a * e - b * b;
    let mut s = if denom > zero {
        ((b * f - c * e) / denom).clamp(zero, one)
    } else {
        zero
    };
    let mut t = (b * s + f) / e;
    if t < zero {
        t = zero;
        s = (-c / a).clamp(zero, one);
    } else if t > one {
        t = one;
        s = ((b - c) / a).clamp(zero, one);
    }
    (p0 + d1 * s, q0 + d2 * t)
}

/// One point at the middle of the closest points of two edges.
fn edge_point<R: Real>(
    p0: &Vector3<R>,
    p1: &Vector3<R>,
    q0: &Vector3<R>,
    q1: &Vector3<R>,
    depth: R,
) -> PointSum<R> {
    let (x, y) = closest_points_of_segments(p0, p1, q0, q1);
    let mut sum = PointSum::empty();
    sum.add(&((x + y) * R::of(0.5)), depth);
    sum
}

/// Contact of two convex polyhedra; the normal points from `b` to `a`.
pub fn polyhedron_polyhedron<R: Real>(
    a: &ConvexPolyhedron<R>,
    pa: &Pose<R>,
    b: &ConvexPolyhedron<R>,
    pb: &Pose<R>,
) -> Option<Manifold<R>> {
    polyhedron_polyhedron_hinted(a, pa, b, pb, SatHint::None).0
}

/// What one pair's separating-axis test found, for the caller to keep until
/// the next step and pass back (BLAZE-DEM's cached separating axis): the axis
/// that separated the pair, or `None` (touching, never tested, or shapes
/// that cannot be indexed in a byte). Three bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SatHint {
    #[default]
    None,
    /// Face `f` of a separated the bodies.
    FaceA(u8),
    /// Face `f` of b separated the bodies.
    FaceB(u8),
    /// The axis of edge `ea` of a and edge `eb` of b separated the bodies.
    Edges(u8, u8),
}

impl SatHint {
    fn face_a(f: usize) -> Self {
        u8::try_from(f).map_or(SatHint::None, SatHint::FaceA)
    }

    fn face_b(f: usize) -> Self {
        u8::try_from(f).map_or(SatHint::None, SatHint::FaceB)
    }

    fn edges((ea, eb): (usize, usize)) -> Self {
        match (u8::try_from(ea), u8::try_from(eb)) {
            (Ok(ea), Ok(eb)) => SatHint::Edges(ea, eb),
            _ => SatHint::None,
        }
    }
}

/// [`polyhedron_polyhedron`] with the axis that separated the pair last
/// step: if it still separates (and the full test is sure to visit it, see
/// [`hint_separates`]) the pair is a miss for the cost of one projection;
/// otherwise the full test runs. The result is bitwise that of the full
/// test in every case; the returned hint is the one to pass next step.
pub fn polyhedron_polyhedron_hinted<R: Real>(
    a: &ConvexPolyhedron<R>,
    pa: &Pose<R>,
    b: &ConvexPolyhedron<R>,
    pb: &Pose<R>,
    hint: SatHint,
) -> (Option<Manifold<R>>, SatHint) {
    let b_to_a = RigidMap::between(pa, pb);
    let reach = a.bounding_radius + b.bounding_radius;
    if b_to_a.shift.norm_squared() >= reach * reach {
        return (None, hint);
    }
    let tol = R::of(TIE_TOLERANCE) * reach;
    let a_to_b = b_to_a.inverse();
    if hint_separates(a, b, &b_to_a, &a_to_b, tol, hint) {
        return (None, hint);
    }
    let mut a_outside = [0u32; MAX_VERTICES];
    let mut b_outside = [0u32; MAX_VERTICES];
    let face_a = match query_faces(a, b, &a_to_b, tol, &mut b_outside) {
        Ok(axis) => axis,
        Err(f) => return (None, SatHint::face_a(f)),
    };
    let face_b = match query_faces(b, a, &b_to_a, tol, &mut a_outside) {
        Ok(axis) => axis,
        Err(f) => return (None, SatHint::face_b(f)),
    };
    let pair = Pair {
        a,
        b,
        b_to_a,
        a_to_b,
        tol,
    };
    let edge = match query_edges(a, b, &b_to_a, &a_outside, &b_outside) {
        Ok(axis) => axis,
        Err(edges) => return (None, SatHint::edges(edges)),
    };
    if let Some((sum, normal)) = pair.contact(&face_a, &face_b, &edge, true) {
        return (Some(sum.into_world(&normal, pa)), SatHint::None);
    }
    // No witness: the pruning of edges may have hidden a separating axis
    // (it can only hide separating ones). Redo the edge axes without it.
    let keep_all = [0u32; MAX_VERTICES];
    let edge = match query_edges(a, b, &b_to_a, &keep_all, &keep_all) {
        Ok(axis) => axis,
        Err(edges) => return (None, SatHint::edges(edges)),
    };
    match pair.contact(&face_a, &face_b, &edge, false) {
        Some((sum, normal)) => (Some(sum.into_world(&normal, pa)), SatHint::None),
        None => (None, SatHint::None),
    }
}

/// Whether last step's separating axis `hint` still separates the pair in
/// a way the full test is certain to find, so that it would return no
/// contact too (bitwise: the same expressions on the same numbers decide).
/// - A face: the face query visits every face whose depth bound
///   `h = offset - n.c` is below `best + tol`, and `best > 0`, so a face
///   with `h < tol` is visited; it then separates there, or an earlier
///   axis does. A face with `h >= tol` is not trusted (it cannot separate
///   in exact arithmetic: depth >= h).
/// - An edge pair: the first edge search visits a pair whose Gauss arcs
///   cross unless an outside bit prunes one of its edges. The bits are set
///   by the face queries for visited faces among the first 32 only, so if
///   neither edge has both ends more than `tol` above any such face plane
///   of the other body, the pair is visited. A pruned pair is not trusted:
///   the full test may then accept a contact with a witness within `tol`.
fn hint_separates<R: Real>(
    a: &ConvexPolyhedron<R>,
    b: &ConvexPolyhedron<R>,
    b_to_a: &RigidMap<R>,
    a_to_b: &RigidMap<R>,
    tol: R,
    hint: SatHint,
) -> bool {
    match hint {
        SatHint::None => false,
        SatHint::FaceA(f) => face_separates(a, b, a_to_b, tol, f as usize),
        SatHint::FaceB(f) => face_separates(b, a, b_to_a, tol, f as usize),
        SatHint::Edges(ea, eb) => edges_separate(a, b, b_to_a, a_to_b, tol, ea, eb),
    }
}

/// Whether face `f` of `p` separates `q` and `query_faces(p, q, p_to_q)`
/// would visit it: the same expressions as there.
fn face_separates<R: Real>(
    p: &ConvexPolyhedron<R>,
    q: &ConvexPolyhedron<R>,
    p_to_q: &RigidMap<R>,
    tol: R,
    f: usize,
) -> bool {
    let Some(face) = p.faces.get(f) else {
        return false;
    };
    let c = -p_to_q.rot.tr_mul(&p_to_q.shift);
    // (Written so that a NaN bound is not trusted either.)
    let visited = face.offset - face.normal.dot(&c) < tol;
    if !visited {
        return false;
    }
    let n = p_to_q.vector(&face.normal);
    let offset = face.offset + n.dot(&p_to_q.shift);
    // depth = -lowest <= 0; the minimum is exact, so its order does not matter.
    let (mut low_even, mut low_odd) = (huge::<R>(), huge::<R>());
    let mut pairs = q.vertices.chunks_exact(2);
    for v in &mut pairs {
        low_even = min_of(low_even, n.dot(&v[0]) - offset);
        low_odd = min_of(low_odd, n.dot(&v[1]) - offset);
    }
    if let [v] = pairs.remainder() {
        low_even = min_of(low_even, n.dot(v) - offset);
    }
    -min_of(low_even, low_odd) <= R::zero()
}

/// Whether the axis of edge `ea` of a and `eb` of b separates the bodies and
/// the first edge search of `query_edges` would visit the pair: the same
/// Gauss test and depth as there, and no outside bit on either edge.
fn edges_separate<R: Real>(
    a: &ConvexPolyhedron<R>,
    b: &ConvexPolyhedron<R>,
    b_to_a: &RigidMap<R>,
    a_to_b: &RigidMap<R>,
    tol: R,
    ea: u8,
    eb: u8,
) -> bool {
    let (Some(edge_a), Some(edge_b)) = (a.edges.get(ea as usize), b.edges.get(eb as usize)) else {
        return false;
    };
    let u1 = b_to_a.rot.tr_mul(&a.faces[edge_a.faces[0] as usize].normal);
    let u2 = b_to_a.rot.tr_mul(&a.faces[edge_a.faces[1] as usize].normal);
    let u2xu1 = u2.cross(&u1);
    let v1 = -b.faces[edge_b.faces[0] as usize].normal;
    let v2 = -b.faces[edge_b.faces[1] as usize].normal;
    if !arcs_cross(&u1, &u2, &u2xu1, &v1, &v2) {
        return false;
    }
    let p0 = a.vertices[edge_a.a as usize];
    let da = a.vertices[edge_a.b as usize] - p0;
    let q0 = b_to_a.point(&b.vertices[edge_b.a as usize]);
    let db = b_to_a.point(&b.vertices[edge_b.b as usize]) - q0;
    let Some((depth, _)) = edge_pair_depth(&p0, &da, &q0, &db) else {
        return false;
    };
    depth <= R::zero()
        && !may_be_pruned(a, edge_a, b, b_to_a, tol)
        && !may_be_pruned(b, edge_b, a, a_to_b, tol)
}

/// Whether both ends of edge `e` of `q` lie more than `tol` above one face
/// plane of `p` that sets outside bits (the first 32): the test of
/// `query_faces(p, q, p_to_q)` and `lowest_height`, face by face.
fn may_be_pruned<R: Real>(
    q: &ConvexPolyhedron<R>,
    e: &Edge,
    p: &ConvexPolyhedron<R>,
    p_to_q: &RigidMap<R>,
    tol: R,
) -> bool {
    let (x, y) = (q.vertices[e.a as usize], q.vertices[e.b as usize]);
    for face in p.faces.iter().take(32) {
        let n = p_to_q.vector(&face.normal);
        let offset = face.offset + n.dot(&p_to_q.shift);
        if n.dot(&x) - offset > tol && n.dot(&y) - offset > tol {
            return true;
        }
    }
    false
}

/// Two polyhedra in a's frame, for choosing the axis and building the contact.
struct Pair<'s, R: Real> {
    a: &'s ConvexPolyhedron<R>,
    b: &'s ConvexPolyhedron<R>,
    b_to_a: RigidMap<R>,
    a_to_b: RigidMap<R>,
    tol: R,
}

impl<R: Real> Pair<'_, R> {
    /// The contact of the least deep axis (with the tie rule): its point sums
    /// and normal (b to a), both in a's frame. With `witnessed`, `None` unless
    /// a point of one body's surface is found inside the other: the proof
    /// that the bodies do overlap, which the pruned edge search needs.
    fn contact(
        &self,
        face_a: &FaceAxis<R>,
        face_b: &FaceAxis<R>,
        edge: &EdgeAxis<R>,
        witnessed: bool,
    ) -> Option<(PointSum<R>, Vector3<R>)> {
        let (a, b, tol) = (self.a, self.b, self.tol);
        let best_face_depth = face_a.depth.min(face_b.depth);
        if edge.depth < best_face_depth - tol {
            let ea = &a.edges[edge.edge_a];
            let eb = &b.edges[edge.edge_b];
            let (p, q) = closest_points_of_segments(
                &a.vertices[ea.a as usize],
                &a.vertices[ea.b as usize],
                &self.b_to_a.point(&b.vertices[eb.a as usize]),
                &self.b_to_a.point(&b.vertices[eb.b as usize]),
            );
            if witnessed && height_above(b, &self.a_to_b, &p) > tol {
                return None;
            }
            let mut sum = PointSum::empty();
            sum.add(&((p + q) * R::of(0.5)), edge.depth);
            return Some((sum, edge.normal));
        }
        // The reference face, and the other body as the incident one; the
        // maps take each body's frame to a's (and back, for the witness).
        let identity = RigidMap::identity();
        let ref_is_b = face_b.depth < face_a.depth - tol;
        let (ref_body, ref_face, ref_map, to_ref, inc_body, inc_map) = if ref_is_b {
            (b, face_b.face, self.b_to_a, self.a_to_b, a, identity)
        } else {
            (a, face_a.face, identity, identity, b, self.b_to_a)
        };
        let n = ref_map.vector(&ref_body.faces[ref_face].normal);
        let offset = ref_body.faces[ref_face].offset + n.dot(&ref_map.shift);
        let reference = FaceLoop::of_face(ref_body, ref_face, &ref_map);
        let normal = if ref_is_b { n } else { -n };
        let incident_face = most_antiparallel_face(inc_body, &inc_map, &n);
        let incident = FaceLoop::of_face(inc_body, incident_face, &inc_map);
        let (mut sum, deepest) = clip_and_sum(&reference, &n, offset, &incident);
        if witnessed && (sum.weight <= R::zero() || height_above(ref_body, &to_ref, &deepest) > tol)
        {
            return None;
        }
        if sum.weight <= R::zero() {
            sum = deepest_vertex(inc_body, &inc_map, &n, best_face_depth);
        }
        Some((sum, normal))
    }
}

/// How far `x` (in a's frame) is outside `body`, whose frame `to_body` maps
/// to: the largest height above its face planes (<= 0 inside).
fn height_above<R: Real>(body: &ConvexPolyhedron<R>, to_body: &RigidMap<R>, x: &Vector3<R>) -> R {
    let y = to_body.point(x);
    let mut h = -huge::<R>();
    for face in &body.faces {
        h = max_of(h, face.normal.dot(&y) - face.offset);
    }
    h
}

/// The closest point of face `f` of `body` to `c`, which is at height `h`
/// above the face's plane.
fn closest_point_on_face<R: Real>(
    body: &ConvexPolyhedron<R>,
    f: usize,
    c: &Vector3<R>,
    h: R,
) -> Vector3<R> {
    let n = body.faces[f].normal;
    let ring = body.face_loop(f);
    let projected = c - n * h;
    let mut inside = true;
    for k in 0..ring.len() {
        let v = body.vertices[ring[k] as usize];
        let w = body.vertices[ring[(k + 1) % ring.len()] as usize];
        // The loop is counter-clockwise about n: (w - v) x n points out.
        if (projected - v).dot(&(w - v).cross(&n)) > R::zero() {
            inside = false;
            break;
        }
    }
    if inside {
        return projected;
    }
    let mut best = (huge::<R>(), projected);
    for k in 0..ring.len() {
        let v = body.vertices[ring[k] as usize];
        let w = body.vertices[ring[(k + 1) % ring.len()] as usize];
        let e = w - v;
        let t = ((c - v).dot(&e) / e.norm_squared()).clamp(R::zero(), R::one());
        let q = v + e * t;
        let d2 = (c - q).norm_squared();
        if d2 < best.0 {
            best = (d2, q);
        }
    }
    best.1
}

/// Contact of a polyhedron (a) with a sphere (b); the normal points from
/// the sphere to the polyhedron.
pub fn polyhedron_sphere<R: Real>(
    a: &ConvexPolyhedron<R>,
    pa: &Pose<R>,
    centre: &Vector3<R>,
    radius: R,
) -> Option<Manifold<R>> {
    let c = pa.to_body(centre);
    let reach = a.bounding_radius + radius;
    if c.norm_squared() >= reach * reach {
        return None;
    }
    // The face plane the centre is highest above (or least deep below).
    let mut top = (-huge::<R>(), 0);
    for (f, face) in a.faces.iter().enumerate() {
        let h = face.normal.dot(&c) - face.offset;
        if h > top.0 {
            top = (h, f);
        }
    }
    let (normal, distance) = if top.0 <= R::zero() {
        (-a.faces[top.1].normal, top.0)
    } else {
        let mut closest = (huge::<R>(), c);
        for (f, face) in a.faces.iter().enumerate() {
            let h = face.normal.dot(&c) - face.offset;
            if h > R::zero() {
                let q = closest_point_on_face(a, f, &c, h);
                let d2 = (q - c).norm_squared();
                if d2 < closest.0 {
                    closest = (d2, q);
                }
            }
        }
        let d = closest.0.sqrt();
        if d >= radius {
            return None;
        }
        // d >= top.0 > 0 in exact arithmetic; the guard is for underflow.
        let n = if d > R::zero() {
            (closest.1 - c) / d
        } else {
            -a.faces[top.1].normal
        };
        (n, d)
    };
    let overlap = radius - distance;
    let mut sum = PointSum::empty();
    sum.add(&(c + normal * ((radius + distance) * R::of(0.5))), overlap);
    Some(sum.into_world(&normal, pa))
}

/// Contact of a polyhedron (a) with a wall element; the normal points from
/// the wall to the polyhedron.
pub fn polyhedron_wall<R: Real>(
    a: &ConvexPolyhedron<R>,
    pa: &Pose<R>,
    wall: &WallElement<R>,
) -> Option<Manifold<R>> {
    match wall {
        WallElement::Plane { point, normal } => polyhedron_plane(a, pa, point, normal),
        WallElement::Polygon { vertices, normal } => polyhedron_polygon(a, pa, vertices, normal),
    }
}

fn polyhedron_plane<R: Real>(
    a: &ConvexPolyhedron<R>,
    pa: &Pose<R>,
    point: &Vector3<R>,
    normal: &Vector3<R>,
) -> Option<Manifold<R>> {
    let centre_height = (pa.position - point).dot(normal);
    if centre_height >= a.bounding_radius {
        return None;
    }
    let n = pa.rotation.tr_mul(normal);
    let mut sum = PointSum::empty();
    for v in &a.vertices {
        let depth = -(n.dot(v) + centre_height);
        sum.add(&(v + n * (depth * R::of(0.5))), depth);
    }
    if sum.weight <= R::zero() {
        return None;
    }
    // The patch: the face most facing the plane, below it (the plane is the
    // reference face, of unbounded extent).
    let identity = RigidMap::identity();
    let incident = most_antiparallel_face(a, &identity, &n);
    let face = FaceLoop::of_face(a, incident, &identity);
    let mut polygon = ClipLoop::empty();
    for i in 0..face.len {
        polygon.push(face.points[i]);
    }
    sum.add_patch(&polygon, &n, -centre_height);
    // The wall's own normal, not rotated there and back.
    let mut m = sum.into_world(&n, pa);
    m.normal = *normal;
    Some(m)
}

/// The extent `[min, max]` of `points` along `axis`.
#[inline(always)]
fn extent<R: Real>(points: &[Vector3<R>], axis: &Vector3<R>) -> (R, R) {
    let mut lo = huge::<R>();
    let mut hi = -huge::<R>();
    for p in points {
        let s = axis.dot(p);
        lo = min_of(lo, s);
        hi = max_of(hi, s);
    }
    (lo, hi)
}

/// The SAT over the edge pairs of a and a polygon (in a's frame, plane
/// normal `m`). A polygon edge's Gauss map is the half circle from `m`
/// through its outward side direction `s` to `-m`, so an edge of a is tried
/// when its arc crosses one of the two quarter arcs (negated: a - polygon).
// Index loops over the polygon, as the shader will have them.
#[allow(clippy::needless_range_loop)]
fn query_polygon_edges<R: Real>(
    a: &ConvexPolyhedron<R>,
    polygon: &FaceLoop<R>,
    m: &Vector3<R>,
) -> Option<EdgeAxis<R>> {
    let inside = polygon.centroid();
    let mut sides = [Vector3::zeros(); MAX_FACE_VERTICES];
    for k in 0..polygon.len {
        let q0 = polygon.points[k];
        let q1 = polygon.points[if k + 1 == polygon.len { 0 } else { k + 1 }];
        let side = (q1 - q0).cross(m);
        sides[k] = if side.dot(&(inside - q0)) > R::zero() {
            -side
        } else {
            side
        };
    }
    let mut best = EdgeAxis::none();
    for (ia, ea) in a.edges.iter().enumerate() {
        let p0 = a.vertices[ea.a as usize];
        let da = a.vertices[ea.b as usize] - p0;
        let u1 = a.faces[ea.faces[0] as usize].normal;
        let u2 = a.faces[ea.faces[1] as usize].normal;
        let u2xu1 = u2.cross(&u1);
        for k in 0..polygon.len {
            let s = sides[k];
            if !(arcs_cross(&u1, &u2, &u2xu1, &-m, &-s) || arcs_cross(&u1, &u2, &u2xu1, &-s, m)) {
                continue;
            }
            let q0 = polygon.points[k];
            let dp = polygon.points[if k + 1 == polygon.len { 0 } else { k + 1 }] - q0;
            let Some((depth, normal)) = edge_pair_depth(&p0, &da, &q0, &dp) else {
                continue;
            };
            if depth <= R::zero() {
                return None;
            }
            if depth < best.depth {
                best = EdgeAxis {
                    depth,
                    normal,
                    edge_a: ia,
                    edge_b: k,
                };
            }
        }
    }
    Some(best)
}

/// A polygon wall as a zero-thickness body: the same SAT and clipping as
/// two polyhedra, with faces `+m` and `-m` and its edges.
fn polyhedron_polygon<R: Real>(
    a: &ConvexPolyhedron<R>,
    pa: &Pose<R>,
    vertices: &[Vector3<R>],
    normal: &Vector3<R>,
) -> Option<Manifold<R>> {
    debug_assert!(vertices.len() <= MAX_FACE_VERTICES);
    let m = pa.rotation.tr_mul(normal);
    let height = (vertices[0] - pa.position).dot(normal);
    if height.abs() >= a.bounding_radius {
        return None;
    }
    let mut polygon = FaceLoop::empty();
    for v in vertices {
        polygon.push(pa.to_body(v));
    }
    let corners = &polygon.points[..polygon.len];
    let tol = R::of(TIE_TOLERANCE) * a.bounding_radius;

    // a's faces against the polygon's corners.
    let mut face_a = FaceAxis {
        depth: huge(),
        face: 0,
    };
    for (f, face) in a.faces.iter().enumerate() {
        let (lowest, _) = extent(corners, &face.normal);
        let depth = face.offset - lowest;
        if depth <= R::zero() {
            return None;
        }
        if depth < face_a.depth {
            face_a = FaceAxis { depth, face: f };
        }
    }

    // The polygon's two faces against a's vertices.
    let (mut lowest, mut highest) = (huge::<R>(), -huge::<R>());
    for v in &a.vertices {
        let s = m.dot(v) - height;
        lowest = min_of(lowest, s);
        highest = max_of(highest, s);
    }
    if -lowest <= R::zero() || highest <= R::zero() {
        return None;
    }
    // Polygon face: normal n_wall from the wall to a, depth along it.
    let (wall_depth, n_wall) = if -lowest <= highest {
        (-lowest, m)
    } else {
        (highest, -m)
    };

    let edge = query_polygon_edges(a, &polygon, &m)?;
    let best_face_depth = face_a.depth.min(wall_depth);
    let identity = RigidMap::identity();
    if edge.depth < best_face_depth - tol {
        let ea = &a.edges[edge.edge_a];
        let k = edge.edge_b;
        let sum = edge_point(
            &a.vertices[ea.a as usize],
            &a.vertices[ea.b as usize],
            &polygon.points[k],
            &polygon.points[(k + 1) % polygon.len],
            edge.depth,
        );
        return Some(sum.into_world(&edge.normal, pa));
    }
    if wall_depth < face_a.depth - tol {
        // The polygon is the reference face, a's face the incident one.
        let offset = n_wall.dot(&polygon.points[0]);
        let incident_face = most_antiparallel_face(a, &identity, &n_wall);
        let incident = FaceLoop::of_face(a, incident_face, &identity);
        let (mut sum, _) = clip_and_sum(&polygon, &n_wall, offset, &incident);
        if sum.weight <= R::zero() {
            sum = deepest_vertex(a, &identity, &n_wall, wall_depth);
        }
        return Some(sum.into_world(&n_wall, pa));
    }
    // a's face is the reference, the polygon the incident face.
    let face = &a.faces[face_a.face];
    let reference = FaceLoop::of_face(a, face_a.face, &identity);
    let (mut sum, _) = clip_and_sum(&reference, &face.normal, face.offset, &polygon);
    if sum.weight <= R::zero() {
        sum = deepest_corner(corners, &face.normal, face_a.depth);
    }
    Some(sum.into_world(&-face.normal, pa))
}

/// The fallback of a degenerate clip against a wall: the polygon corner
/// lowest along `n`, with depth `depth`.
fn deepest_corner<R: Real>(corners: &[Vector3<R>], n: &Vector3<R>, depth: R) -> PointSum<R> {
    let mut lowest = (huge::<R>(), corners[0]);
    for p in corners {
        let h = n.dot(p);
        if h < lowest.0 {
            lowest = (h, *p);
        }
    }
    let mut sum = PointSum::empty();
    sum.add(&(lowest.1 + n * (depth * R::of(0.5))), depth);
    sum
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod hint_tests;
