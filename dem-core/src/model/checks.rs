//! The checks of a model that no single field shows: numbers that must be
//! positive, walls that must be planar, particles that must start apart and
//! inside the walls, and shapes that must fit the contact rule's buffers
//! (the time step has its own module, `time_step.rs`).

use super::{ModelWall, ParticleInit};
use crate::error::{Num, SceneError};
use crate::physics::geometry::{polygon_normal, WallElement};
use crate::physics::narrow_phase::{contact, wall_contact};
use crate::physics::shape::ParticleShape;
use crate::scene::{ContactModel, PolyhedronContact, Vec3};
use nalgebra::Vector3;

pub(super) fn finite3(v: &Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}

pub(super) fn positive(place: &str, v: f64, what: &str) -> Result<(), SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SceneError::new(
            place,
            format!("{} must be positive", Num(v)),
            what,
        ))
    }
}

/// A polygon must be finite, planar and convex, with at least 3 vertices.
pub(super) fn check_polygon(place: &str, vs: &[Vector3<f64>]) -> Result<(), SceneError> {
    if vs.len() < 3 || vs.iter().any(|v| !v.iter().all(|c| c.is_finite())) {
        return Err(SceneError::new(
            place,
            "a polygon needs at least 3 finite vertices",
            "list the corners in order",
        ));
    }
    let n = polygon_normal(vs).ok_or_else(|| {
        SceneError::new(
            place,
            "the vertices span no area (they lie on a line or coincide)",
            "give corners that enclose an area",
        )
    })?;
    let scale = vs.iter().map(|v| (v - vs[0]).norm()).fold(0.0, f64::max);
    for (k, v) in vs.iter().enumerate() {
        if ((v - vs[0]).dot(&n)).abs() > 1e-9 * scale.max(1.0) {
            return Err(SceneError::new(
                format!("{place}[{k}]"),
                "is off the plane of the other vertices",
                "a polygon wall must be flat: split it into triangles (a Mesh) if it is not",
            ));
        }
    }
    for i in 0..vs.len() {
        let (a, b, c) = (vs[i], vs[(i + 1) % vs.len()], vs[(i + 2) % vs.len()]);
        if (b - a).cross(&(c - b)).dot(&n) < -1e-12 * scale * scale {
            return Err(SceneError::new(
                format!("{place}[{}]", (i + 1) % vs.len()),
                "the polygon is not convex here",
                "list the corners of a convex polygon in order, or use a Mesh",
            ));
        }
    }
    Ok(())
}

pub(super) fn check_region(place: &str, region: &crate::scene::Region) -> Result<(), SceneError> {
    if !finite3(&region.min)
        || !finite3(&region.max)
        || (0..3).any(|k| region.max[k] <= region.min[k])
    {
        return Err(SceneError::new(
            format!("{place}.region"),
            "min must be below max on every axis",
            "e.g. Region(min: (0, 0, 0), max: (0.1, 0.1, 0.2))",
        ));
    }
    Ok(())
}

/// Overlap accepted at the start, as a fraction of the radius: resting
/// contacts (a bed saved settled) are fine, anything larger is a mistake.
pub const START_OVERLAP_TOLERANCE: f64 = 1e-3;

/// Particles must start apart and inside the walls.
pub(super) fn check_no_overlaps(
    particles: &[ParticleInit],
    shapes: &[ParticleShape],
    walls: &[ModelWall],
) -> Result<(), SceneError> {
    let rmax = particles.iter().map(|p| p.radius).fold(0.0, f64::max);
    if particles.is_empty() {
        return Ok(());
    }
    // Cells of the largest diameter, as (cell key, index) sorted by key: 16 bytes a
    // particle, so that checking a million particles costs little memory.
    let cell = 2.0 * rmax;
    let key = |p: &Vector3<f64>, d: [i64; 3]| -> u64 {
        let c = [p.x, p.y, p.z].map(|x| (x / cell).floor() as i64);
        // 21 bits per axis (wrapping): a collision only adds candidates, never misses one.
        let k = |a: usize| ((c[a] + d[a]) as u64) & 0x1F_FFFF;
        (k(0) << 42) | (k(1) << 21) | k(2)
    };
    let mut cells: Vec<(u64, u32)> = particles
        .iter()
        .enumerate()
        .map(|(i, p)| (key(&p.position, [0; 3]), i as u32))
        .collect();
    cells.sort_unstable();
    for (i, p) in particles.iter().enumerate() {
        for d in 0..27i64 {
            let k = key(&p.position, [d % 3 - 1, (d / 3) % 3 - 1, d / 9 - 1]);
            let from = cells.partition_point(|c| c.0 < k);
            for &(ck, j) in &cells[from..] {
                if ck != k {
                    break;
                }
                let j = j as usize;
                if j <= i {
                    continue;
                }
                let q = &particles[j];
                if (p.position - q.position).norm() >= p.radius + q.radius {
                    continue;
                }
                let overlap = start_overlap(p, q, shapes);
                let tolerance = START_OVERLAP_TOLERANCE * p.radius.min(q.radius);
                if overlap > tolerance {
                    return Err(SceneError::new(
                        format!(
                            "particles {i} and {j} (in the order listed, generated ones included)"
                        ),
                        format!(
                            "start overlapping by {:.3e} m at ({:.4}, {:.4}, {:.4})",
                            overlap,
                            Num(p.position.x),
                            Num(p.position.y),
                            Num(p.position.z)
                        ),
                        "move them apart: particles must not touch at the start",
                    ));
                }
            }
        }
    }
    drop(cells);
    for (i, p) in particles.iter().enumerate() {
        let shape = &shapes[p.shape as usize];
        let tolerance = START_OVERLAP_TOLERANCE * p.radius;
        for w in walls.iter().filter(|w| w.removed_at != Some(0.0)) {
            for e in &w.elements {
                let d = e.distance(&p.position);
                if d < 0.0 || (d < p.radius && wall_overlap(p, shape, e) > tolerance) {
                    let what = if d < 0.0 {
                        "starts outside"
                    } else {
                        "starts overlapping"
                    };
                    return Err(SceneError::new(
                        format!("particle {i} (in the order listed, generated ones included)"),
                        format!(
                            "{what} wall {} at ({:.4}, {:.4}, {:.4})",
                            w.name,
                            Num(p.position.x),
                            Num(p.position.y),
                            Num(p.position.z)
                        ),
                        "move the particle inside the walls, clear of them by its radius",
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The separating-axis rule works in fixed-size buffers (as the GPU shader will).
pub(super) fn check_shape_capacity(
    shapes: &[ParticleShape],
    contact: &ContactModel,
) -> Result<(), SceneError> {
    if contact.polyhedra != PolyhedronContact::SeparatingAxis {
        return Ok(());
    }
    for (k, s) in shapes.iter().enumerate() {
        if let Some(p) = s.polyhedron() {
            if !crate::physics::polyhedron_contact::fits(&p.geometry) {
                return Err(SceneError::new(
                    format!("particle shape {k} (in the order the sources first use them)"),
                    format!(
                        "has {} corners (or a face of more than {} corners): the separating-axis rule takes at most {}",
                        p.geometry.vertices.len(),
                        crate::physics::polyhedron_contact::MAX_FACE_VERTICES,
                        crate::physics::polyhedron_contact::MAX_VERTICES
                    ),
                    "simplify the shape, or set contact: (polyhedra: Exact)",
                ));
            }
        }
    }
    Ok(())
}

/// How deep two particles overlap at the start (0 if apart), by the fast
/// contact rule of docs/PHYSICS.md. Coincident centres always overlap (the
/// rule has no normal for them, so it would call them apart).
fn start_overlap(p: &ParticleInit, q: &ParticleInit, shapes: &[ParticleShape]) -> f64 {
    if p.position == q.position {
        return p.radius + q.radius;
    }
    let (a, b) = (
        shapes[p.shape as usize].solid(),
        shapes[q.shape as usize].solid(),
    );
    contact(
        a,
        (&p.position, &p.orientation),
        b,
        (&q.position, &q.orientation),
    )
    .map_or(0.0, |m| m.overlap.max(0.0))
}

/// How deep a particle overlaps a wall element at the start (0 if apart).
fn wall_overlap(p: &ParticleInit, shape: &ParticleShape, e: &WallElement<f64>) -> f64 {
    wall_contact(shape.solid(), (&p.position, &p.orientation), e).map_or(0.0, |m| m.overlap)
}
