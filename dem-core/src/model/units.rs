//! Likely unit slips that still run: a scene is in SI units (m, kg, s), and
//! a number written in millimetres or g/cm^3 loads as a valid but absurd
//! scene. Each is a warning that names the likely cause and the fix; the
//! run goes on (a boulder of a metre or a 50 m silo are possible, only rare).

use super::ModelWall;
use crate::error::Num;
use crate::physics::geometry::WallElement;
use crate::physics::material::MaterialTable;
use crate::physics::shape::ParticleShape;
use crate::scene::{Scene, WallShape};

/// A particle this large (radius, m) is more often a size in millimetres.
pub const LARGE_RADIUS: f64 = 0.5;
/// A mesh wall spanning more particle diameters than this is more often a
/// file in millimetres (the lab silo spans 50 of its beads).
pub const MESH_DIAMETERS_WARN: f64 = 2000.0;
/// Densities outside this range (kg/m^3) are more often in g/cm^3 (or t/m^3).
pub const DENSITY_RANGE: (f64, f64) = (100.0, 30_000.0);

/// The warnings of a built model's particle shapes, materials and mesh walls;
/// `hopper_walls` of the walls come from the hopper builder (not the scene's list).
pub(super) fn warnings(
    scene: &Scene,
    materials: &MaterialTable,
    shapes: &[ParticleShape],
    walls: &[ModelWall],
    hopper_walls: usize,
) -> Vec<String> {
    let mut out = Vec::new();
    let radii = || shapes.iter().map(|s| s.bounding_radius());
    let r_max = radii().fold(0.0, f64::max);
    let r_min = radii().fold(f64::INFINITY, f64::min);
    if r_max >= LARGE_RADIUS {
        out.push(format!(
            "a particle shape has a radius of {} m: scenes are in metres, so if that was meant in \
             millimetres write {}",
            Num(round4(r_max)),
            Num(round4(r_max / 1000.0))
        ));
    }
    for m in &materials.materials {
        let rho = m.density;
        if rho < DENSITY_RANGE.0 || rho > DENSITY_RANGE.1 {
            out.push(format!(
                "material '{}' has a density of {} kg/m^3: if that was meant in g/cm^3 write {}",
                m.name,
                Num(rho),
                Num(rho * 1000.0)
            ));
        }
    }
    if shapes.is_empty() {
        return out;
    }
    let d = 2.0 * r_max;
    for (i, w) in walls.iter().enumerate() {
        let Some(span) = span(w) else { continue };
        let own = i.checked_sub(hopper_walls).and_then(|k| scene.walls.get(k));
        let file_scale = own.and_then(|w| match &w.shape {
            WallShape::File { scale, .. } => Some(*scale),
            _ => None,
        });
        let fix = |factor: f64| match file_scale {
            Some(s) => format!("scale: {}", Num(s * factor)),
            None => format!("the vertices multiplied by {}", Num(factor)),
        };
        if span > MESH_DIAMETERS_WARN * d {
            out.push(format!(
                "{}: the mesh spans {} m, {:.0} particle diameters (d = {} m): is it in \
                 millimetres? Scenes are in metres: {}",
                w.name,
                Num(round4(span)),
                span / d,
                Num(round4(d)),
                fix(0.001)
            ));
        } else if span < 2.0 * r_min {
            out.push(format!(
                "{}: the mesh spans {} m, less than the smallest particle (d = {} m): is it in \
                 metres already, or scaled twice? {}",
                w.name,
                Num(round4(span)),
                Num(round4(2.0 * r_min)),
                fix(1000.0)
            ));
        }
    }
    out
}

/// The largest side of a wall's bounding box, m; `None` for planes alone.
fn span(w: &ModelWall) -> Option<f64> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for e in &w.elements {
        if let WallElement::Polygon { vertices, .. } = e {
            for v in vertices {
                for k in 0..3 {
                    lo[k] = lo[k].min(v[k]);
                    hi[k] = hi[k].max(v[k]);
                }
            }
        }
    }
    (lo[0] <= hi[0]).then(|| (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max))
}

/// What to add to a message about particles that do not fit their region,
/// when they are larger than it: the likeliest cause is a size in millimetres.
pub fn size_hint(radius: f64, region: &crate::scene::Region) -> String {
    let smallest = (0..3)
        .map(|k| region.max[k] - region.min[k])
        .fold(f64::INFINITY, f64::min);
    if 2.0 * radius <= smallest {
        return String::new();
    }
    format!(
        " (each particle, radius {} m, is larger than the region, {} m across at its narrowest: \
         scenes are in metres, so a radius of {} mm is {})",
        Num(radius),
        Num(smallest),
        Num(radius),
        Num(radius / 1000.0)
    )
}

/// `v` to four significant digits (a mesh read in f32 spans 300.00001192 m).
fn round4(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let scale = 10f64.powi(3 - v.abs().log10().floor() as i32);
    (v * scale).round() / scale
}
