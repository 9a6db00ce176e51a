//! The run-time guards' bounds, worked out once from the model for every
//! backend: the box particles must stay in, and the kinetic energy no single
//! particle can physically reach (docs/PHYSICS.md, "Run-time guards").

use super::{ModelWall, ParticleInit};
use crate::error::{Num, RunError};
use crate::physics::geometry::WallElement;
use crate::scene::{Limits, OnBreach, Region, Sink};
use nalgebra::Vector3;

/// The automatic box is widened on each closed side by this fraction of its
/// largest side ...
pub const DOMAIN_MARGIN_FRACTION: f64 = 0.1;
/// ... plus this many of the largest radii (room for a particle that rests
/// against a wall's edge, or bounces off it).
pub const DOMAIN_MARGIN_RADII: f64 = 4.0;

/// A particle may reach this many times the speed sqrt(2 E / m) that the
/// scene's whole energy E would give it alone (so 4 E of kinetic energy):
/// room for the rounding of f32 and the allowed energy growth, while a
/// blow-up passes it within a few steps.
pub const SPEED_MARGIN: f64 = 2.0;

/// One side of the box: its coordinate, and what bounds it (for messages).
#[derive(Clone, Debug, PartialEq)]
pub struct Side {
    /// +-infinity where the side is open.
    pub at: f64,
    /// "wall 'floor'", "limits.domain", "a sink", "the particles at the start".
    pub bounded_by: String,
}

/// The box particles must stay in: `sides[axis][0]` the low side, `[1]` the high.
#[derive(Clone, Debug, PartialEq)]
pub struct Domain {
    pub sides: [[Side; 2]; 3],
}

impl Domain {
    pub fn min(&self) -> [f64; 3] {
        [0, 1, 2].map(|k| self.sides[k][0].at)
    }

    pub fn max(&self) -> [f64; 3] {
        [0, 1, 2].map(|k| self.sides[k][1].at)
    }

    /// The side a point outside the box has crossed: (axis, high side), or
    /// `None` while it is inside.
    pub fn crossed(&self, p: &[f64; 3]) -> Option<(usize, bool)> {
        (0..3).find_map(|k| {
            if p[k] < self.sides[k][0].at {
                Some((k, false))
            } else if p[k] > self.sides[k][1].at {
                Some((k, true))
            } else {
                None
            }
        })
    }

    /// A box open on every side: nothing can leave it.
    pub fn open() -> Domain {
        let side = |at: f64| Side {
            at,
            bounded_by: "nothing".into(),
        };
        Domain {
            sides: [0, 1, 2].map(|_| [side(f64::NEG_INFINITY), side(f64::INFINITY)]),
        }
    }
}

/// The bounds the backends check every step.
#[derive(Clone, Debug, PartialEq)]
pub struct Guards {
    pub domain: Domain,
    /// Translational kinetic energy no particle may pass, J.
    pub max_kinetic_energy: f64,
    /// The scene's energy the bound comes from, J (for messages).
    pub energy: f64,
    pub on_breach: OnBreach,
}

/// The box from `limits.domain`, else from the walls' finite elements, the
/// sinks and the particles at the start, widened by the margin. A side is
/// closed where finite walls reach at least as far as the particles do: a
/// side bounded by an infinite plane only, or by nothing, stays open.
pub fn domain(
    limits: &Limits,
    walls: &[ModelWall],
    sinks: &[Sink],
    particles: &[ParticleInit],
    end_time: f64,
) -> Domain {
    if let Some(Region { min, max }) = limits.domain {
        let side = |at: f64| Side {
            at,
            bounded_by: "limits.domain".into(),
        };
        return Domain {
            sides: [0, 1, 2].map(|k| [side(min[k]), side(max[k])]),
        };
    }
    // The extreme finite-wall vertex of each side, with its wall.
    let mut wall_lo: [Option<(f64, &str)>; 3] = [None; 3];
    let mut wall_hi: [Option<(f64, &str)>; 3] = [None; 3];
    for w in walls {
        for e in &w.elements {
            let WallElement::Polygon { vertices, .. } = e else {
                continue;
            };
            for v in vertices {
                // A moving wall's vertex counts wherever it goes until the end.
                let (lo, hi) = match &w.motion {
                    None => (*v, *v),
                    Some(m) => m.sweep_box(v, end_time),
                };
                for k in 0..3 {
                    if wall_lo[k].is_none_or(|(at, _)| lo[k] < at) {
                        wall_lo[k] = Some((lo[k], &w.name));
                    }
                    if wall_hi[k].is_none_or(|(at, _)| hi[k] > at) {
                        wall_hi[k] = Some((hi[k], &w.name));
                    }
                }
            }
        }
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut rmax = 0.0f64;
    for p in particles {
        for k in 0..3 {
            lo[k] = lo[k].min(p.position[k] - p.radius);
            hi[k] = hi[k].max(p.position[k] + p.radius);
        }
        rmax = rmax.max(p.radius);
    }
    let mut size = 0.0f64;
    for k in 0..3 {
        let ends = [lo[k], hi[k]]
            .into_iter()
            .chain(wall_lo[k].map(|w| w.0))
            .chain(wall_hi[k].map(|w| w.0))
            .filter(|x| x.is_finite());
        let (a, b) = ends.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        if b > a {
            size = size.max(b - a);
        }
    }
    let margin = DOMAIN_MARGIN_FRACTION * size + DOMAIN_MARGIN_RADII * rmax;
    let mut domain = Domain::open();
    for k in 0..3 {
        if let Some((at, wall)) = wall_lo[k].filter(|(at, _)| *at <= lo[k]) {
            // A sink below the walls (a hopper's, under its outlet) takes
            // particles out there: the box reaches down to it.
            let sink = sinks
                .iter()
                .map(|s| s.point[k])
                .filter(|&x| x < at)
                .fold(at, f64::min);
            domain.sides[k][0] = Side {
                at: sink - margin,
                bounded_by: format!("wall {wall}"),
            };
        }
        if let Some((at, wall)) = wall_hi[k].filter(|(at, _)| *at >= hi[k]) {
            let sink = sinks
                .iter()
                .map(|s| s.point[k])
                .filter(|&x| x > at)
                .fold(at, f64::max);
            domain.sides[k][1] = Side {
                at: sink + margin,
                bounded_by: format!("wall {wall}"),
            };
        }
    }
    domain
}

/// The guards of a model: its domain, and the kinetic energy bound
/// `SPEED_MARGIN^2` times the scene's energy, that is the energy scale of
/// `energy_scale` with the potential energy counted down to the
/// lowest point a particle can reach (the domain's floor, or the lowest wall,
/// sink or particle where the box is open below).
pub fn guards(
    limits: &Limits,
    gravity: &Vector3<f64>,
    walls: &[ModelWall],
    sinks: &[Sink],
    particles: &[ParticleInit],
    end_time: f64,
) -> Guards {
    let domain = domain(limits, walls, sinks, particles, end_time);
    let g = gravity.norm();
    let energy = if particles.is_empty() {
        0.0
    } else {
        let down = if g > 0.0 {
            gravity / g
        } else {
            Vector3::zeros()
        };
        let depth = |x: &Vector3<f64>| x.dot(&down);
        // The lowest point reachable, along gravity: the domain's corner
        // furthest down where it is closed, else the lowest finite thing.
        let corner = Vector3::from_fn(|k, _| {
            let side = if down[k] > 0.0 { 1 } else { 0 };
            domain.sides[k][side].at
        });
        let mut deepest = particles
            .iter()
            .map(|p| depth(&p.position))
            .fold(f64::MIN, f64::max);
        let lowest_particle = deepest;
        let corner_depth: f64 = (0..3)
            .filter(|&k| down[k] != 0.0)
            .map(|k| corner[k] * down[k])
            .sum();
        if corner_depth.is_finite() {
            deepest = deepest.max(corner_depth);
        } else {
            for w in walls {
                for e in &w.elements {
                    match e {
                        WallElement::Polygon { vertices, .. } => {
                            for v in vertices {
                                deepest = deepest.max(depth(v));
                            }
                        }
                        WallElement::Plane { point, .. } => deepest = deepest.max(depth(point)),
                    }
                }
            }
            for s in sinks {
                deepest = deepest.max(depth(&Vector3::from(s.point)));
            }
        }
        let mass: f64 = particles.iter().map(|p| p.mass).sum();
        let scale = energy_scale(
            g,
            particles.iter().map(|p| {
                let spin = p.orientation.inverse() * p.angular_velocity;
                let ke = 0.5 * p.mass * p.velocity.norm_squared()
                    + 0.5 * p.inertia.component_mul(&spin.component_mul(&spin)).sum();
                (p.mass, -p.mass * gravity.dot(&p.position), ke, p.radius)
            }),
        );
        // A moving wall may give every particle its top speed (and a
        // collision with it twice that: the margin of SPEED_MARGIN covers it).
        let reach = particles
            .iter()
            .map(|p| p.position)
            .chain(walls.iter().flat_map(|w| {
                w.elements.iter().flat_map(|e| match e {
                    WallElement::Polygon { vertices, .. } => vertices.clone(),
                    WallElement::Plane { point, .. } => vec![*point],
                })
            }))
            .collect::<Vec<_>>();
        let wall_speed = walls
            .iter()
            .filter_map(|w| w.motion)
            .map(|m| {
                let r = reach.iter().map(|x| m.axis_distance(x)).fold(0.0, f64::max);
                m.top_speed(r)
            })
            .fold(0.0, f64::max);
        scale
            + mass * g * (deepest - lowest_particle).max(0.0)
            + 0.5 * mass * wall_speed * wall_speed
    };
    Guards {
        domain,
        max_kinetic_energy: SPEED_MARGIN * SPEED_MARGIN * energy,
        energy,
        on_breach: limits.on_breach,
    }
}

/// The energy scale of a scene, against which energy growth is judged:
/// kinetic energy plus the weight of the particles over their height span and
/// a few radii (so that a single resting particle still has a scale). Each
/// item is (mass, potential energy, kinetic energy, radius).
pub fn energy_scale(gravity: f64, particles: impl Iterator<Item = (f64, f64, f64, f64)>) -> f64 {
    let (mut lo, mut hi, mut mass, mut kinetic, mut rmax) =
        (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0, 0.0f64);
    for (m, potential, ke, r) in particles {
        let h = potential / m;
        lo = lo.min(h);
        hi = hi.max(h);
        mass += m;
        kinetic += ke;
        rmax = rmax.max(r);
    }
    kinetic + mass * ((hi - lo).max(0.0) + gravity * 4.0 * rmax) + 1e-300
}

/// The guards' messages, worded once for every backend.
impl RunError {
    /// Particle `id` at `position` is outside `model`'s domain.
    pub fn left_domain(
        model: &super::Model,
        time: f64,
        step: u64,
        id: u32,
        position: [f64; 3],
    ) -> Self {
        let domain = &model.guards.domain;
        let (axis, high) = domain.crossed(&position).unwrap_or((0, false));
        let side = &domain.sides[axis][high as usize];
        let name = ["x", "y", "z"][axis];
        let sign = if high { "+" } else { "-" };
        let cause = if side.bounded_by.starts_with("wall") {
            format!(
                "it tunnelled through {} (which bounds the domain there) or went past its edge: a step too coarse or a wall too soft lets a fast particle through, a gap lets it out",
                side.bounded_by
            )
        } else {
            format!("it passed {}", side.bounded_by)
        };
        RunError {
            time,
            step,
            problem: format!(
                "particle {id} left the domain on the {sign}{name} side ({name} {} {:.4} m) at ({:.4}, {:.4}, {:.4}): {cause}",
                if high { ">" } else { "<" },
                Num(side.at),
                Num(position[0]),
                Num(position[1]),
                Num(position[2])
            ),
            fix: format!(
                "lower time_step (now {:e} s) or stiffen the wall; close the gap or put a sink where particles may leave; or set limits.domain to the box they may use",
                model.time_step
            ),
        }
    }

    /// Particle `id` moves at `speed` (m/s) with mass `mass`, beyond what the
    /// scene's energy allows.
    pub fn too_fast(
        model: &super::Model,
        time: f64,
        step: u64,
        id: u32,
        speed: f64,
        mass: f64,
    ) -> Self {
        let g = &model.guards;
        let bound = (2.0 * g.max_kinetic_energy / mass).sqrt();
        let resolution = match &model.time_step_report {
            Some(r) => format!(
                "; the step resolves the contact of {} in {:.1} steps (t_c / {} = {:.2e} s is safe)",
                r.governing.pair,
                r.steps_per_contact,
                super::time_step::CHOSEN_STEPS_PER_CONTACT,
                r.governing.contact_time / super::time_step::CHOSEN_STEPS_PER_CONTACT
            ),
            None => String::new(),
        };
        RunError {
            time,
            step,
            problem: format!(
                "particle {id} moves at {speed:.3e} m/s, beyond {bound:.3e} m/s ({} sqrt(2 E / m) with the scene's energy E = {:.3e} J): the integration is creating energy, the step too coarse or a contact too stiff for it{resolution}",
                SPEED_MARGIN,
                g.energy
            ),
            fix: format!(
                "lower time_step (now {:e} s), or leave it out to have it chosen; or soften the stiffness",
                model.time_step
            ),
        }
    }
}
