//! A `Pour` source pre-generated: every particle it will bring, with the
//! time its batch is due, so that a pour is a pure function of the scene
//! (docs/DESIGN.md, "Pouring"). The window [start, end) is cut into K equal
//! intervals of at most the scene's `interval`; batch k enters at
//! t_k = start + k (end - start) / K and brings the particles that raise the
//! poured amount to the share (k + 1) / K of the whole: with a mass rate the
//! poured mass after batch k is then within one particle's mass above
//! rate (t_k + (end - start) / K - start). Each batch's places are random
//! sequential addition in the region, clear of each other and of the walls.

use super::checks::check_region;
use super::limits;
use super::sizes::Classes;
use crate::error::{Num, SceneError};
use crate::physics::geometry::WallElement;
use crate::scene::{generate, PourRate, Region, Vec3};
use nalgebra::Vector3;

/// What a `Pour` says, as read from the scene.
pub struct PourSpec<'a> {
    pub region: &'a Region,
    pub rate: PourRate,
    pub start: f64,
    pub end: f64,
    pub velocity: &'a Vec3,
    pub interval: Option<f64>,
    pub seed: u64,
}

/// One batch: when it is due, and its particles (class, place).
pub struct Batch {
    pub time: f64,
    pub particles: Vec<(usize, Vector3<f64>)>,
}

/// More batches than this is a window cut finer than any run needs.
pub const MAX_BATCHES: usize = 1_000_000;

/// Mixed into a pour's seed with the batch index for each batch's places.
const BATCH_STREAM: u64 = 0x9E37_79B9_7F4A_7C15;

fn bad(place: &str, field: &str, problem: String, fix: &str) -> SceneError {
    SceneError::new(format!("{place}.{field}"), problem, fix)
}

/// The batches of a pour whose particles are of `classes`.
pub fn batches(
    place: &str,
    spec: &PourSpec,
    classes: &Classes,
    gravity: &Vector3<f64>,
    walls: &[WallElement<f64>],
    end_time: f64,
) -> Result<Vec<Batch>, SceneError> {
    check_region(place, spec.region)?;
    check_times(place, spec, end_time)?;
    let window = spec.end - spec.start;
    let (total, expected) = amount(place, spec, classes, window)?;
    let interval = interval_of(place, spec, gravity)?;
    let cuts = cuts_of(place, window, interval)?;
    check_room(place, spec, classes, expected, cuts)?;
    draw(place, spec, classes, walls, total, cuts)
}

/// The pour's start, end and velocity.
fn check_times(place: &str, spec: &PourSpec, end_time: f64) -> Result<(), SceneError> {
    if !(spec.start.is_finite() && spec.start >= 0.0 && spec.start < end_time) {
        return Err(bad(
            place,
            "start",
            format!(
                "{} is not a time within the run (end_time {})",
                Num(spec.start),
                Num(end_time)
            ),
            "give the time the pour begins, in s, from 0 to before end_time",
        ));
    }
    if !(spec.end.is_finite() && spec.end > spec.start) {
        return Err(bad(
            place,
            "end",
            format!("{} is not after start ({})", Num(spec.end), Num(spec.start)),
            "give the time the pour ends, in s, after start",
        ));
    }
    if !spec.velocity.iter().all(|v| v.is_finite()) {
        return Err(bad(
            place,
            "velocity",
            "has a non-finite component".into(),
            "give three finite numbers in m/s",
        ));
    }
    Ok(())
}

/// The mass (or count) poured over the window, and the particles expected.
fn amount(
    place: &str,
    spec: &PourSpec,
    classes: &Classes,
    window: f64,
) -> Result<(f64, f64), SceneError> {
    let total = match spec.rate {
        PourRate::MassRate(q) => {
            if !(q.is_finite() && q > 0.0) {
                return Err(bad(
                    place,
                    "rate",
                    format!("MassRate({}) must be positive", Num(q)),
                    "give the mass rate in kg/s, e.g. MassRate(0.2)",
                ));
            }
            q * window
        }
        PourRate::Count(n) => {
            if n == 0 {
                return Err(bad(
                    place,
                    "rate",
                    "Count(0) pours nothing".into(),
                    "give the number of particles, e.g. Count(1000), or leave the source out",
                ));
            }
            n as f64
        }
    };
    let expected = match spec.rate {
        PourRate::MassRate(_) => total / classes.mean_mass(),
        PourRate::Count(n) => n as f64,
    };
    if expected > limits::MAX_PARTICLES as f64 {
        return Err(bad(
            place,
            "rate",
            format!("pours about {expected:.3e} particles, more than ids (u32) can number"),
            "lower the rate or shorten the window",
        ));
    }
    Ok((total, expected))
}

/// The time between batches: the scene's, or the time a particle takes to
/// fall out of the region.
fn interval_of(place: &str, spec: &PourSpec, gravity: &Vector3<f64>) -> Result<f64, SceneError> {
    let interval = match spec.interval {
        Some(i) => {
            if !(i.is_finite() && i > 0.0) {
                return Err(bad(
                    place,
                    "interval",
                    format!("{} must be positive", Num(i)),
                    "give the time between batches in s, or leave it out",
                ));
            }
            i
        }
        None => fall_time(spec.region, spec.velocity, gravity).ok_or_else(|| {
            bad(
                place,
                "interval",
                "cannot be chosen: nothing carries a batch out of the region (no gravity and no velocity)".into(),
                "give the time between batches in s, e.g. interval: 0.05",
            )
        })?,
    };
    Ok(interval)
}

/// The number of batches the window is cut into.
fn cuts_of(place: &str, window: f64, interval: f64) -> Result<usize, SceneError> {
    let cuts = (window / interval - 1e-9).ceil().max(1.0);
    if cuts > MAX_BATCHES as f64 {
        return Err(bad(
            place,
            "interval",
            format!("cuts the window into {cuts:.3e} batches, more than {MAX_BATCHES}"),
            "give a longer interval",
        ));
    }
    Ok(cuts as usize)
}

/// Whether the expected particles fit the machine's memory, and a batch the
/// region, refused before any is drawn.
fn check_room(
    place: &str,
    spec: &PourSpec,
    classes: &Classes,
    expected: f64,
    cuts: usize,
) -> Result<(), SceneError> {
    if let Some(available) = limits::available_memory() {
        if expected * limits::BYTES_PER_PARTICLE as f64 > available as f64 {
            return Err(bad(
                place,
                "rate",
                format!(
                    "pours about {expected:.3e} particles, more than this machine's memory holds at {} bytes a particle",
                    limits::BYTES_PER_PARTICLE
                ),
                "lower the rate or shorten the window",
            ));
        }
    }
    // A batch's bounding spheres, expected: refused before any is drawn.
    let mean_volume: f64 = classes
        .number_fractions
        .iter()
        .zip(&classes.radii)
        .map(|(f, r)| f * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let region_volume: f64 = (0..3)
        .map(|k| spec.region.max[k] - spec.region.min[k])
        .product();
    let batch_solid = expected / cuts as f64 * mean_volume;
    if batch_solid > limits::RANDOM_JAMMING_FRACTION * region_volume {
        return Err(bad(
            place,
            "rate",
            format!(
                "a batch of about {} particles would fill {} % of the region, and random placement jams near 38 % solids{}",
                Num((expected / cuts as f64).round()),
                percent(batch_solid / region_volume),
                super::units::size_hint(classes.max_radius(), spec.region)
            ),
            "enlarge the region, lower the rate, or give a shorter interval",
        ));
    }
    limits::check_region_scale(
        place,
        &classes.places[0],
        classes.max_radius(),
        spec.region,
        None,
    )
}

/// The batches drawn: each batch's classes until the pour has reached its
/// share, then their places at random in the region.
fn draw(
    place: &str,
    spec: &PourSpec,
    classes: &Classes,
    walls: &[WallElement<f64>],
    total: f64,
    cuts: usize,
) -> Result<Vec<Batch>, SceneError> {
    let spacing = (spec.end - spec.start) / cuts as f64;
    let r_max = classes.max_radius();
    let volume: f64 = (0..3)
        .map(|k| spec.region.max[k] - spec.region.min[k])
        .product();
    let mut draws = Classes::stream(spec.seed);
    let mut next_class = classes.draw(&mut draws);
    let (mut poured_mass, mut poured_count) = (0.0, 0usize);
    let mut out = Vec::with_capacity(cuts);
    for k in 0..cuts {
        let share = (k + 1) as f64 / cuts as f64;
        let mut members = Vec::new();
        loop {
            let more = match spec.rate {
                PourRate::MassRate(_) => poured_mass < total * share,
                PourRate::Count(n) => poured_count < (n as f64 * share).round() as usize,
            };
            if !more {
                break;
            }
            members.push(next_class);
            poured_mass += classes.masses[next_class];
            poured_count += 1;
            next_class = classes.draw(&mut draws);
        }
        let radii: Vec<f64> = members.iter().map(|&c| classes.radii[c]).collect();
        let solid: f64 = radii
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
            .sum();
        if solid > limits::RANDOM_JAMMING_FRACTION * volume {
            return Err(bad(
                place,
                "rate",
                format!(
                    "a batch of {} particles would fill {} % of the region, and random placement jams near 38 % solids{}",
                    members.len(),
                    percent(solid / volume),
                    super::units::size_hint(r_max, spec.region)
                ),
                "enlarge the region, lower the rate, or give a shorter interval",
            ));
        }
        let seed = spec.seed ^ (k as u64 + 1).wrapping_mul(BATCH_STREAM);
        let placed = generate::random_sized(&radii, spec.region, seed, walls).map_err(|n| {
            bad(
                place,
                "rate",
                format!(
                    "batch {k} (at t = {} s): only {n} of {} particles found room in the region clear of the walls",
                    Num(spec.start + k as f64 * spacing),
                    members.len()
                ),
                "enlarge the region, move it away from the walls, lower the rate, or give a shorter interval",
            )
        })?;
        out.push(Batch {
            time: spec.start + k as f64 * spacing,
            particles: members
                .into_iter()
                .zip(placed)
                .map(|(c, (p, _))| (c, p))
                .collect(),
        });
    }
    Ok(out)
}

/// A fraction as a percentage, in exponent form once it is beyond reason.
fn percent(fraction: f64) -> String {
    let p = 100.0 * fraction;
    if p < 1e6 {
        format!("{p:.0}")
    } else {
        format!("{p:.1e}")
    }
}

/// The time a particle entering at `velocity` takes to fall through the
/// region's height along gravity (from rest: sqrt(2 h / g)); `None` where
/// nothing carries it down.
pub fn fall_time(region: &Region, velocity: &Vec3, gravity: &Vector3<f64>) -> Option<f64> {
    let g = gravity.norm();
    let v = Vector3::from(*velocity);
    let down = if g > 0.0 {
        gravity / g
    } else if v.norm() > 0.0 {
        v / v.norm()
    } else {
        return None;
    };
    // The region's extent along the fall direction.
    let h: f64 = (0..3)
        .map(|k| (region.max[k] - region.min[k]) * down[k].abs())
        .sum();
    let v0 = v.dot(&down);
    let t = if g > 0.0 {
        (-v0 + (v0 * v0 + 2.0 * g * h).sqrt()) / g
    } else if v0 > 0.0 {
        h / v0
    } else {
        return None;
    };
    (t.is_finite() && t > 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fall_time_from_rest_is_sqrt_2h_over_g() {
        let region = Region {
            min: [0.0, 0.0, 1.0],
            max: [0.1, 0.1, 1.2],
        };
        let g = Vector3::new(0.0, 0.0, -9.81);
        let t = fall_time(&region, &[0.0; 3], &g).unwrap();
        assert!((t - (2.0 * 0.2 / 9.81f64).sqrt()).abs() < 1e-15);
        // Thrown down at v0: h = v0 t + g t^2 / 2.
        let t = fall_time(&region, &[0.0, 0.0, -1.0], &g).unwrap();
        assert!((1.0 * t + 0.5 * 9.81 * t * t - 0.2).abs() < 1e-14);
        assert!(fall_time(&region, &[0.0; 3], &Vector3::zeros()).is_none());
    }
}
