//! The exact reference for the fast polyhedron contact rule (the parent
//! module): the same point rule applied to parry3d's contact manifolds, to
//! test the fast code against and to run scenes with `contact: (polyhedra:
//! Exact)`. Vectors cross to parry through `parry_bridge`.

use crate::physics::parry_bridge::{from_parry, to_parry};
use nalgebra::Vector3;

use super::{patch_integrals, Manifold, Pose};
use crate::physics::geometry::WallElement;
use crate::physics::polyhedron::ConvexPolyhedron;
use parry3d_f64::math::{Matrix as PMat, Pose as PPose, Rotation as PRot};
use parry3d_f64::query::{ContactManifold, DefaultQueryDispatcher, PersistentQueryDispatcher};
use parry3d_f64::shape::{
    Ball, ConvexPolyhedron as ParryPolyhedron, HalfSpace, PackedFeatureId, Shape, Triangle,
};

/// A polyhedron as parry sees it, built once: its vertices and each face
/// fanned into triangles (parry merges the coplanar triangles back).
pub struct ExactShape {
    shape: ParryPolyhedron,
    bounding_radius: f64,
}

impl ExactShape {
    /// `None` if parry rejects the mesh (it is not a closed convex polyhedron).
    pub fn new(geometry: &ConvexPolyhedron<f64>) -> Option<Self> {
        let points = geometry.vertices.iter().map(to_parry).collect();
        let mut triangles = Vec::new();
        for f in 0..geometry.faces.len() {
            let ring = geometry.face_loop(f);
            for k in 1..ring.len() - 1 {
                triangles.push([ring[0], ring[k], ring[k + 1]]);
            }
        }
        Some(ExactShape {
            shape: ParryPolyhedron::from_convex_mesh(points, &triangles)?,
            bounding_radius: geometry.bounding_radius,
        })
    }
}

fn to_parry_pose(p: &Pose<f64>) -> PPose {
    let m = &p.rotation;
    let col = |j: usize| to_parry(&m.column(j).into_owned());
    PPose::from_parts(
        to_parry(&p.position),
        PRot::from_mat3(&PMat::from_cols(col(0), col(1), col(2))),
    )
}

/// parry's manifold in world coordinates under the contact rule: points with
/// distance < 0, d_i = -distance, p_i = the middle of the two surface points,
/// the normal from shape 2 to shape 1.
///
/// parry appends to each polyhedron manifold the GJK/EPA deepest point
/// (feature ids unknown), which its clipped points usually repeat; counting
/// it too would weigh one point twice (and, for a flat face contact, add an
/// arbitrary point of the face). It is kept only if it is deeper than every
/// clipped point, which happens when parry's clipping missed the deepest
/// vertex: its polygonal features hold at most 4 vertices, so a pentagon
/// loses one. `extra`, a deepest point from elsewhere, is treated the same.
fn rule_on_parry(
    m: &ContactManifold<(), ()>,
    pos1: &PPose,
    pos2: &PPose,
    extra: Option<(Vector3<f64>, f64)>,
    scale: f64,
) -> Option<Manifold<f64>> {
    let normal = -from_parry(pos1.rotation * m.local_n1);
    let mut sum = Manifold {
        normal,
        overlap: 0.0,
        weighted_sum: Vector3::zeros(),
        weight: 0.0,
        patch_moment: Vector3::zeros(),
        patch_weight: 0.0,
        patch_area: 0.0,
    };
    let mut deepest = extra;
    // The clipped points, penetrating or not, are the corners of parry's patch.
    let mut corners: Vec<(Vector3<f64>, f64)> = Vec::new();
    for pt in &m.points {
        let depth = -pt.dist;
        let point = from_parry((*pos1 * pt.local_p1 + *pos2 * pt.local_p2) * 0.5);
        let known = pt.fid1 != PackedFeatureId::UNKNOWN || pt.fid2 != PackedFeatureId::UNKNOWN;
        if known && depth.is_finite() {
            corners.push((point, depth));
        }
        if depth.is_nan() || depth <= 0.0 {
            continue;
        }
        if !known {
            if deepest.is_none_or(|(_, d)| depth > d) {
                deepest = Some((point, depth));
            }
            continue;
        }
        sum.overlap = sum.overlap.max(depth);
        sum.weighted_sum += point * depth;
        sum.weight += depth;
    }
    if let Some((point, depth)) = deepest {
        if depth > 0.0 && (sum.weight == 0.0 || depth > sum.overlap + 1e-9 * scale) {
            sum.overlap = sum.overlap.max(depth);
            sum.weighted_sum += point * depth;
            sum.weight += depth;
        }
    }
    if corners.len() >= 3 {
        // parry gives the corners unordered: order them round their centre.
        let centre = corners.iter().map(|c| c.0).sum::<Vector3<f64>>() / corners.len() as f64;
        let u = (corners[0].0 - centre).normalize();
        let v = normal.cross(&u);
        let angle = |p: &Vector3<f64>| (p - centre).dot(&v).atan2((p - centre).dot(&u));
        corners.sort_by(|x, y| angle(&x.0).total_cmp(&angle(&y.0)));
        let (moment, weight, area) = patch_integrals(&corners, &normal);
        if moment.iter().all(|c| c.is_finite()) {
            sum.patch_moment = moment;
            sum.patch_weight = weight;
            sum.patch_area = area;
        }
    }
    (sum.weight > 0.0).then_some(sum)
}

/// Contact of shape 1 (a polyhedron) with any convex shape 2, by parry's
/// contact manifolds with prediction 0.
fn exact_pair(
    s1: &ExactShape,
    pos1: &PPose,
    s2: &dyn Shape,
    pos2: &PPose,
    extra: Option<(Vector3<f64>, f64)>,
) -> Option<Manifold<f64>> {
    let mut manifolds: Vec<ContactManifold<(), ()>> = Vec::new();
    DefaultQueryDispatcher
        .contact_manifolds(
            &pos1.inv_mul(pos2),
            &s1.shape,
            s2,
            0.0,
            &mut manifolds,
            &mut None,
        )
        .expect("parry supports convex-convex manifolds");
    let mut result: Option<Manifold<f64>> = None;
    for m in &manifolds {
        if let Some(piece) = rule_on_parry(m, pos1, pos2, extra, s1.bounding_radius) {
            merge_or_deeper(&mut result, piece);
        }
    }
    result
}

/// Merges `piece` into `result` if their normals agree; otherwise keeps the deeper.
fn merge_or_deeper(result: &mut Option<Manifold<f64>>, piece: Manifold<f64>) {
    match result {
        None => *result = Some(piece),
        Some(r) if r.normal.dot(&piece.normal) > 1.0 - 1e-9 => r.merge(&piece),
        Some(r) if piece.overlap > r.overlap => *r = piece,
        Some(_) => {}
    }
}

/// [`crate::physics::polyhedron_contact::polyhedron_polyhedron`] computed by parry.
pub fn exact_polyhedron_polyhedron(
    a: &ExactShape,
    pa: &Pose<f64>,
    b: &ExactShape,
    pb: &Pose<f64>,
) -> Option<Manifold<f64>> {
    exact_pair(a, &to_parry_pose(pa), &b.shape, &to_parry_pose(pb), None)
}

/// [`crate::physics::polyhedron_contact::polyhedron_sphere`] computed by parry.
pub fn exact_polyhedron_sphere(
    a: &ExactShape,
    pa: &Pose<f64>,
    centre: &Vector3<f64>,
    radius: f64,
) -> Option<Manifold<f64>> {
    let ball = Ball::new(radius);
    exact_pair(
        a,
        &to_parry_pose(pa),
        &ball,
        &PPose::from_translation(to_parry(centre)),
        None,
    )
}

/// [`crate::physics::polyhedron_contact::polyhedron_wall`] computed by parry: a plane
/// as a `HalfSpace`, a polygon as a fan of triangles whose results are
/// merged when their normals agree (else the deeper is kept).
pub fn exact_polyhedron_wall(
    a: &ExactShape,
    pa: &Pose<f64>,
    wall: &WallElement<f64>,
) -> Option<Manifold<f64>> {
    let pos1 = to_parry_pose(pa);
    match wall {
        WallElement::Plane { point, normal } => {
            let half_space = HalfSpace::new(to_parry(&normal.normalize()));
            let pos2 = PPose::from_translation(to_parry(point));
            // parry's half-space manifold holds only the vertices of one
            // face (at most 4): add the exact deepest point. (Asked with the
            // half-space first: parry 0.31's `contact` with the polyhedron
            // first measures the wrong side.)
            let deepest = parry3d_f64::query::contact(&pos2, &half_space, &pos1, &a.shape, 0.0)
                .expect("parry supports half-space-polyhedron contact")
                .map(|c| (from_parry((c.point1 + c.point2) * 0.5), -c.dist));
            exact_pair(a, &pos1, &half_space, &pos2, deepest)
        }
        WallElement::Polygon { vertices, .. } => {
            let mut result = None;
            for k in 1..vertices.len() - 1 {
                let triangle = Triangle::new(
                    to_parry(&vertices[0]),
                    to_parry(&vertices[k]),
                    to_parry(&vertices[k + 1]),
                );
                if let Some(piece) = exact_pair(a, &pos1, &triangle, &PPose::IDENTITY, None) {
                    merge_or_deeper(&mut result, piece);
                }
            }
            result
        }
    }
}

/// The distance between two polyhedra (0 when they touch or overlap), by
/// parry's GJK: the judge of "apart" in the property tests.
pub fn exact_distance(a: &ExactShape, pa: &Pose<f64>, b: &ExactShape, pb: &Pose<f64>) -> f64 {
    parry3d_f64::query::distance(&to_parry_pose(pa), &a.shape, &to_parry_pose(pb), &b.shape)
        .expect("parry supports polyhedron distance")
        .distance
}
