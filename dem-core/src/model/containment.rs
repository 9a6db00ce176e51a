//! The start check against every wall kind: a particle must start with a wall
//! below it, one it would land on when it falls along gravity, or inside a
//! wall that surrounds it (a silo whose outlet is open from the start). A
//! particle that has neither falls out of the scene: past a sink it is
//! counted as discharged before any gate opens, which is how a lattice box
//! reaching outside a mesh silo, or a pour region half outside it, shows
//! (docs/SCENES.md, "Start checks").
//!
//! - Below: the line down from the particle's centre, taken as thick as the
//!   particle, meets a polygon or mesh triangle that passes within the
//!   particle's radius of it, or a plane that faces it.
//! - Surrounded: every one of 8 level lines from the centre (perpendicular to
//!   gravity, at angles that no axis-aligned mesh lines up with) crosses one
//!   wall's elements an odd number of times, as a line from inside a closed
//!   outline does (a line grazing an edge is left out of the count).
//!
//! A scene whose particles are meant to fall free says
//! `outside_walls_allowed: true`; a scene without gravity or without walls
//! has no "below" to check. Particles outside a plane's half-space are
//! refused by `checks.rs` already.

use super::ParticleInit;
use crate::error::{Num, SceneError};
use crate::physics::geometry::WallElement;
use nalgebra::Vector3;

/// The particles of one source, for messages: its place in the scene and
/// the range of its particles (in the order generated).
pub(super) struct SourceRange {
    pub place: String,
    pub first: usize,
    pub count: usize,
    /// The source pours (its particles enter later).
    pub poured: bool,
}

/// Every particle (those there at the start, then the poured ones in the
/// order their sources made them) must have a wall below it or around it;
/// `walls` holds each wall's elements present at the start.
pub(super) fn check_held(
    particles: &[ParticleInit],
    poured: &[&ParticleInit],
    sources: &[SourceRange],
    walls: &[Vec<&WallElement<f64>>],
    gravity: &Vector3<f64>,
) -> Result<(), SceneError> {
    let Some(down) = gravity.try_normalize(0.0) else {
        return Ok(());
    };
    if walls.iter().all(|w| w.is_empty()) {
        return Ok(());
    }
    let level = level_lines(&down);
    let r_max = particles
        .iter()
        .chain(poured.iter().copied())
        .map(|p| p.radius)
        .fold(0.0, f64::max);
    let below = Below::new(walls, &down, r_max);
    let all: Vec<&WallElement<f64>> = walls.iter().flatten().copied().collect();
    for s in sources.iter().filter(|s| !s.place.starts_with("hopper.")) {
        let list: Box<dyn Iterator<Item = &ParticleInit>> = if s.poured {
            Box::new(poured[s.first..s.first + s.count].iter().copied())
        } else {
            Box::new(particles[s.first..s.first + s.count].iter())
        };
        for (k, p) in list.enumerate() {
            let around = || {
                walls.iter().any(|w| surrounds(w, &p.position, &level))
                    || surrounds(&all, &p.position, &level)
            };
            if below.holds(&p.position, p.radius) || around() {
                continue;
            }
            let x = p.position;
            let what = if s.poured { "enters" } else { "starts" };
            return Err(SceneError::new(
                format!("{} (its particle {k} of {})", s.place, s.count),
                format!(
                    "{what} at ({:.4}, {:.4}, {:.4}) with no wall below it or around it: it \
                     falls out of the scene (past a sink it counts as discharged before any gate \
                     opens)",
                    Num(x.x),
                    Num(x.y),
                    Num(x.z)
                ),
                "move the source's region inside the walls (a lattice or pour box inside the silo, \
                 clear of its sides), or, if particles are meant to fall free, set \
                 outside_walls_allowed: true",
            ));
        }
    }
    Ok(())
}

/// The elements below a point, found through a grid over the plane
/// perpendicular to gravity: each polygon is listed in the cells its outline
/// (widened by the largest radius) covers, so that a particle tests only the
/// few that can be below it (a million particles over a 50,000-triangle
/// mesh); planes are tested always.
struct Below<'a> {
    planes: Vec<&'a WallElement<f64>>,
    axes: (Vector3<f64>, Vector3<f64>),
    down: Vector3<f64>,
    origin: (f64, f64),
    cell: f64,
    dims: (usize, usize),
    cells: Vec<Vec<&'a WallElement<f64>>>,
}

impl<'a> Below<'a> {
    fn new(walls: &[Vec<&'a WallElement<f64>>], down: &Vector3<f64>, reach: f64) -> Below<'a> {
        let (u, v) = level_axes(down);
        let mut planes = Vec::new();
        let mut boxes = Vec::new();
        for e in walls.iter().flatten() {
            match e {
                WallElement::Plane { .. } => planes.push(*e),
                WallElement::Polygon { vertices, .. } => {
                    let (mut lo, mut hi) = (
                        (f64::INFINITY, f64::INFINITY),
                        (f64::NEG_INFINITY, f64::NEG_INFINITY),
                    );
                    for x in vertices {
                        let (a, b) = (x.dot(&u), x.dot(&v));
                        lo = (lo.0.min(a), lo.1.min(b));
                        hi = (hi.0.max(a), hi.1.max(b));
                    }
                    boxes.push((
                        *e,
                        (lo.0 - reach, lo.1 - reach),
                        (hi.0 + reach, hi.1 + reach),
                    ));
                }
            }
        }
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for (_, a, b) in &boxes {
            lo = (lo.0.min(a.0), lo.1.min(a.1));
            hi = (hi.0.max(b.0), hi.1.max(b.1));
        }
        // About as many cells as elements, none smaller than a particle.
        let span = (hi.0 - lo.0).max(hi.1 - lo.1).max(1e-12);
        let n = (boxes.len() as f64).sqrt().ceil().clamp(1.0, 1024.0);
        let cell = (span / n).max(reach).max(1e-12);
        let dims = (
            (((hi.0 - lo.0) / cell).floor() as usize + 1).min(4096),
            (((hi.1 - lo.1) / cell).floor() as usize + 1).min(4096),
        );
        let mut cells = vec![Vec::new(); if boxes.is_empty() { 0 } else { dims.0 * dims.1 }];
        let index =
            |x: f64, o: f64, n: usize| (((x - o) / cell).floor().max(0.0) as usize).min(n - 1);
        for (e, a, b) in boxes {
            for i in index(a.0, lo.0, dims.0)..=index(b.0, lo.0, dims.0) {
                for j in index(a.1, lo.1, dims.1)..=index(b.1, lo.1, dims.1) {
                    cells[i * dims.1 + j].push(e);
                }
            }
        }
        Below {
            planes,
            axes: (u, v),
            down: *down,
            origin: lo,
            cell,
            dims,
            cells,
        }
    }

    /// Whether a wall lies below `p` within `radius` of its line.
    fn holds(&self, p: &Vector3<f64>, radius: f64) -> bool {
        if self.planes.iter().any(|e| meets(e, p, &self.down, radius)) {
            return true;
        }
        if self.cells.is_empty() {
            return false;
        }
        let (a, b) = (p.dot(&self.axes.0), p.dot(&self.axes.1));
        let (i, j) = (
            (a - self.origin.0) / self.cell,
            (b - self.origin.1) / self.cell,
        );
        if i < 0.0 || j < 0.0 || i >= self.dims.0 as f64 || j >= self.dims.1 as f64 {
            return false;
        }
        self.cells[i as usize * self.dims.1 + j as usize]
            .iter()
            .any(|e| meets(e, p, &self.down, radius))
    }
}

/// Two unit vectors perpendicular to `down` and to each other.
fn level_axes(down: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let any = if down.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = down.cross(&any).normalize();
    (u, down.cross(&u))
}

/// Eight directions perpendicular to `down`, the first at an angle to any
/// axis (a box's edges would otherwise line up with them).
fn level_lines(down: &Vector3<f64>) -> Vec<Vector3<f64>> {
    let (u, v) = level_axes(down);
    (0..8)
        .map(|k| {
            let a = std::f64::consts::FRAC_PI_8 * (2 * k + 1) as f64 + 0.1234;
            u * a.cos() + v * a.sin()
        })
        .collect()
}

/// Whether every level line from `p` that crosses no edge crosses the wall's
/// polygons an odd number of times (at least 4 such lines).
fn surrounds(wall: &[&WallElement<f64>], p: &Vector3<f64>, lines: &[Vector3<f64>]) -> bool {
    let mut clear = 0;
    for d in lines {
        let mut crossings = 0;
        let mut grazed = false;
        for e in wall {
            match crossing(e, p, d) {
                Crossing::No => {}
                Crossing::Yes => crossings += 1,
                Crossing::Grazing => grazed = true,
            }
        }
        if grazed {
            continue;
        }
        if crossings % 2 == 0 {
            return false;
        }
        clear += 1;
    }
    clear >= 4
}

enum Crossing {
    No,
    Yes,
    /// Too near an edge, or along the element, to count.
    Grazing,
}

/// Whether the half-line from `p` along `d` crosses polygon `e` (planes, being
/// half-spaces, never count).
fn crossing(e: &WallElement<f64>, p: &Vector3<f64>, d: &Vector3<f64>) -> Crossing {
    let WallElement::Polygon { vertices, normal } = e else {
        return Crossing::No;
    };
    let facing = d.dot(normal);
    let t = (vertices[0] - p).dot(normal);
    let scale = vertices
        .iter()
        .map(|v| (v - vertices[0]).norm())
        .fold(0.0, f64::max);
    if facing.abs() < 1e-9 {
        return if t.abs() < 1e-9 * scale {
            Crossing::Grazing
        } else {
            Crossing::No
        };
    }
    let t = t / facing;
    if t <= 0.0 {
        return Crossing::No;
    }
    let q = p + d * t;
    let mut nearest = f64::INFINITY;
    for i in 0..vertices.len() {
        let (a, b) = (vertices[i], vertices[(i + 1) % vertices.len()]);
        let edge = b - a;
        let side = edge.cross(&(q - a)).dot(normal) / edge.norm();
        if side < 0.0 {
            return if -side < 1e-7 * scale {
                Crossing::Grazing
            } else {
                Crossing::No
            };
        }
        nearest = nearest.min(side);
    }
    if nearest < 1e-7 * scale {
        Crossing::Grazing
    } else {
        Crossing::Yes
    }
}

/// Whether the line from `p` along `down`, as thick as `radius`, meets `e`
/// below `p`.
fn meets(e: &WallElement<f64>, p: &Vector3<f64>, down: &Vector3<f64>, radius: f64) -> bool {
    match e {
        // Outside a plane is refused by checks.rs; inside, the plane is below
        // whenever the line runs towards it.
        WallElement::Plane { normal, .. } => down.dot(normal) < 0.0,
        WallElement::Polygon { vertices, normal } => {
            let facing = down.dot(normal);
            if facing.abs() < 1e-9 {
                // A wall along the line (a vertical side): the line meets it
                // only by grazing, which the walls below it decide.
                return false;
            }
            let t = (vertices[0] - p).dot(normal) / facing;
            if t <= -radius {
                return false;
            }
            let q = p + down * t.max(0.0);
            let (c, _) = crate::physics::geometry::closest_point_on_polygon(&q, vertices, normal);
            (q - c).norm() <= radius
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floor(half: f64) -> WallElement<f64> {
        WallElement::polygon(vec![
            Vector3::new(-half, -half, 0.0),
            Vector3::new(half, -half, 0.0),
            Vector3::new(half, half, 0.0),
            Vector3::new(-half, half, 0.0),
        ])
        .unwrap()
    }

    const DOWN: Vector3<f64> = Vector3::new(0.0, 0.0, -1.0);

    #[test]
    fn a_floor_holds_what_is_above_it_within_a_radius() {
        let f = floor(0.1);
        assert!(meets(&f, &Vector3::new(0.0, 0.0, 0.5), &DOWN, 0.01));
        // Beyond the edge by less than the radius: it lands on the edge.
        assert!(meets(&f, &Vector3::new(0.105, 0.0, 0.5), &DOWN, 0.01));
        // Beyond the edge by more: it falls past.
        assert!(!meets(&f, &Vector3::new(0.12, 0.0, 0.5), &DOWN, 0.01));
        // Below the floor: nothing holds it.
        assert!(!meets(&f, &Vector3::new(0.0, 0.0, -0.5), &DOWN, 0.01));
    }

    #[test]
    fn a_vertical_side_holds_nothing_and_a_facing_plane_everything() {
        let side = WallElement::polygon(vec![
            Vector3::new(0.0, -1.0, -1.0),
            Vector3::new(0.0, 1.0, -1.0),
            Vector3::new(0.0, 1.0, 1.0),
            Vector3::new(0.0, -1.0, 1.0),
        ])
        .unwrap();
        assert!(!meets(&side, &Vector3::new(0.001, 0.0, 0.5), &DOWN, 0.01));
        let plane = WallElement::Plane {
            point: Vector3::zeros(),
            normal: Vector3::z(),
        };
        assert!(meets(&plane, &Vector3::new(5.0, 3.0, 0.5), &DOWN, 0.01));
        let ceiling = WallElement::Plane {
            point: Vector3::new(0.0, 0.0, 1.0),
            normal: -Vector3::z(),
        };
        assert!(!meets(&ceiling, &Vector3::new(0.0, 0.0, 0.5), &DOWN, 0.01));
    }
}

#[cfg(test)]
mod around_tests {
    use super::*;

    /// A square tube of side 1 about the z axis, as 8 triangles (open at
    /// both ends): a point inside is surrounded, one outside or above is not.
    #[test]
    fn a_tube_surrounds_what_is_inside_it() {
        let c = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)];
        let mut tube = Vec::new();
        for i in 0..4 {
            let (a, b) = (c[i], c[(i + 1) % 4]);
            let v = |(x, y): (f64, f64), z: f64| Vector3::new(x, y, z);
            tube.push(WallElement::polygon(vec![v(a, 0.0), v(b, 0.0), v(b, 1.0)]).unwrap());
            tube.push(WallElement::polygon(vec![v(a, 0.0), v(b, 1.0), v(a, 1.0)]).unwrap());
        }
        let wall: Vec<&WallElement<f64>> = tube.iter().collect();
        let lines = level_lines(&Vector3::new(0.0, 0.0, -1.0));
        assert!(surrounds(&wall, &Vector3::new(0.1, -0.2, 0.5), &lines));
        assert!(!surrounds(&wall, &Vector3::new(0.9, 0.0, 0.5), &lines));
        assert!(!surrounds(&wall, &Vector3::new(0.0, 0.0, 1.5), &lines));
    }
}
