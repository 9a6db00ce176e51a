//! The boundary with parry3d. parry3d 0.26 and later use glam vectors; the
//! rest of the code uses nalgebra. Every vector conversion between the two is
//! here, with the convex hull that shape building needs; the exact contact
//! reference (`polyhedron_contact::exact`) is the only other module that sees
//! parry's types (docs/DESIGN.md, "parry3d").

use nalgebra::Vector3;
use parry3d_f64::math::Vector as PVec;

#[inline]
pub(crate) fn to_parry(v: &Vector3<f64>) -> PVec {
    PVec::new(v.x, v.y, v.z)
}

#[inline]
pub(crate) fn from_parry(v: PVec) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// A triangle mesh: vertices and triangles as index triples.
pub type TriangleMesh = (Vec<Vector3<f64>>, Vec<[u32; 3]>);

/// The convex hull of `points`: its vertices and outward triangles (indices into
/// the returned vertices). `None` if the points span no volume.
pub fn convex_hull(points: &[Vector3<f64>]) -> Option<TriangleMesh> {
    let pts: Vec<PVec> = points.iter().map(to_parry).collect();
    let (vertices, triangles) = parry3d_f64::transformation::try_convex_hull(&pts).ok()?;
    if triangles.len() < 4 {
        return None;
    }
    Some((vertices.into_iter().map(from_parry).collect(), triangles))
}
