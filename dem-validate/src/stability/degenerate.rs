//! Degenerate contacts of two dodecahedra: parallel faces, parallel edges,
//! vertex on vertex, each at an overlap of 1e-3 of the circumradius, one body
//! turned through the degenerate pose (0) in small steps. The separating-axis
//! rule (dem-core physics/polyhedron_contact) must give a contact at every
//! pose, finite, with an overlap that changes smoothly and a normal along the
//! line of centres (the force is K_n times the overlap along the normal).

use super::scenes::{Body, DODECA_R};
use dem_core::physics::polyhedron::ConvexPolyhedron;
use dem_core::physics::polyhedron_contact::{polyhedron_polyhedron, Pose};
use nalgebra::{UnitQuaternion, Vector3};

pub struct Degenerate {
    pub name: &'static str,
    /// Turned through +-`sweep_deg` about `axis` in `samples` poses.
    pub sweep_deg: f64,
    pub samples: usize,
    /// Poses without a contact, or with a non-finite overlap or normal.
    pub missing: usize,
    /// Overlap at the degenerate pose over the set overlap.
    pub overlap_at_zero: f64,
    /// Largest change of the overlap between neighbouring poses, over the set overlap.
    pub largest_step: f64,
    /// The same for a smooth change: the middle (median) step.
    pub median_step: f64,
    /// Largest angle of the normal from the line of centres, degrees.
    pub normal_off_deg: f64,
    /// Largest turn of the normal between neighbouring poses, degrees.
    pub normal_jump_deg: f64,
}

fn geometry() -> ConvexPolyhedron<f64> {
    let s = dem_core::model::shapes::resolve(
        &Body::Dodecahedron.shape(),
        "stability",
        std::path::Path::new("."),
    )
    .expect("the dodecahedron resolves");
    s.polyhedron().expect("a polyhedron").geometry.clone()
}

/// One configuration: `dir` the unit line of centres (b at `dist` along it
/// from a), a turned about `axis`.
fn sweep(
    name: &'static str,
    poly: &ConvexPolyhedron<f64>,
    dir: Vector3<f64>,
    dist: f64,
    axis: Vector3<f64>,
    overlap: f64,
    sweep_deg: f64,
) -> Degenerate {
    let samples = 81usize;
    let pb = Pose::new(dir * dist, &UnitQuaternion::identity());
    let mut overlaps = Vec::new();
    let mut normals: Vec<Vector3<f64>> = Vec::new();
    let mut missing = 0;
    for k in 0..samples {
        let theta = (k as f64 / (samples - 1) as f64 * 2.0 - 1.0) * sweep_deg.to_radians();
        let qa = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), theta);
        let pa = Pose::new(Vector3::zeros(), &qa);
        match polyhedron_polyhedron(poly, &pa, poly, &pb) {
            Some(m) if m.overlap.is_finite() && m.normal.iter().all(|c| c.is_finite()) => {
                overlaps.push(m.overlap);
                normals.push(m.normal);
            }
            _ => missing += 1,
        }
    }
    let mut steps: Vec<f64> = overlaps
        .windows(2)
        .map(|w| (w[1] - w[0]).abs() / overlap)
        .collect();
    let largest_step = steps.iter().copied().fold(0.0, f64::max);
    steps.sort_by(f64::total_cmp);
    let median_step = steps.get(steps.len() / 2).copied().unwrap_or(f64::NAN);
    // The normal points from b to a: along -dir.
    let normal_off_deg = normals
        .iter()
        .map(|n| n.angle(&-dir).to_degrees())
        .fold(0.0, f64::max);
    let normal_jump_deg = normals
        .windows(2)
        .map(|w| w[0].angle(&w[1]).to_degrees())
        .fold(0.0, f64::max);
    let mid = if missing == 0 {
        overlaps[samples / 2] / overlap
    } else {
        f64::NAN
    };
    Degenerate {
        name,
        sweep_deg,
        samples,
        missing,
        overlap_at_zero: mid,
        largest_step,
        median_step,
        normal_off_deg,
        normal_jump_deg,
    }
}

/// A unit vector perpendicular to `d`.
fn perpendicular(d: &Vector3<f64>) -> Vector3<f64> {
    let t = if d.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    d.cross(&t).normalize()
}

pub fn study() -> Vec<Degenerate> {
    let poly = geometry();
    let delta = 1e-3 * DODECA_R;
    let mut out = Vec::new();
    // Parallel faces: b the same body translated along a face normal by twice
    // the face distance; its opposite face (central symmetry) meets a's.
    let n = poly.faces[0].normal;
    let h = poly.faces[0].offset;
    out.push(sweep(
        "parallel faces",
        &poly,
        n,
        2.0 * h - delta,
        perpendicular(&n),
        delta,
        2.0,
    ));
    // Parallel edges: along an edge's midpoint; a turned about that line, so
    // that the edges cross.
    let e = &poly.edges[0];
    let mid = (poly.vertices[e.a as usize] + poly.vertices[e.b as usize]) / 2.0;
    let (m, d) = (mid.normalize(), mid.norm());
    out.push(sweep(
        "parallel edges",
        &poly,
        m,
        2.0 * d - delta,
        m,
        delta,
        2.0,
    ));
    // Vertex on vertex: along a vertex; a turned about a perpendicular axis,
    // by so little (0.05 deg: the vertex moves 4 um, about the overlap) that
    // the vertices still meet.
    let v = poly.vertices[0];
    let (u, d) = (v.normalize(), v.norm());
    out.push(sweep(
        "vertex on vertex",
        &poly,
        u,
        2.0 * d - delta,
        perpendicular(&u),
        delta,
        0.05,
    ));
    out
}
