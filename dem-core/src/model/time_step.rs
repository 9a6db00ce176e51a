//! The time step: the shortest binary contact of the scene, the explicit
//! scheme's stability limit for it, the step chosen when the scene leaves it
//! out, and what a step given in the scene is worth (refused below
//! [`MIN_STEPS_PER_CONTACT`], warned below [`WARN_STEPS_PER_CONTACT`]).
//! docs/PHYSICS.md, "Time step", has the equations and the numbers.

use super::ParticleInit;
use crate::error::SceneError;
use crate::physics::contact_law::{NormalModel, TangentialModel};
use crate::physics::material::{clamped_contact_time_w0, MaterialTable, PairCoefficients};
use crate::scene::ContactModel;
use std::f64::consts::PI;

/// Fewest time steps per binary contact accepted: below this the explicit
/// scheme misses the restitution badly (docs/PHYSICS.md, "Time step").
pub const MIN_STEPS_PER_CONTACT: f64 = 5.0;

/// Below this many steps per contact a run gets a warning: the restitution
/// error passes 7 % and depends on the phase at which a contact starts
/// (0.371 for e = 0.4 at 8.4 steps in the validation report; docs/PHYSICS.md).
pub const WARN_STEPS_PER_CONTACT: f64 = 10.0;

/// Steps per contact of a chosen step: the restitution error is about 3 %
/// (0.67 dt / t_c relative, docs/PHYSICS.md "Time step"), at a quarter of the
/// cost of the 80 steps that bring it under 1 %.
pub const CHOSEN_STEPS_PER_CONTACT: f64 = 20.0;

/// A chosen step is also at most this fraction of the stability limit, so
/// that a tangential spring stiffer than the normal one stays resolved (for
/// the normal spring, t_c / 20 is already 12.7 times below its limit).
pub const CHOSEN_FRACTION_OF_LIMIT: f64 = 0.25;

/// The critical step of velocity Verlet (central difference) for a linear
/// oscillator of natural frequency `omega` (rad/s) and damping ratio `zeta`:
/// dt_crit = (2 / omega) (sqrt(1 + zeta^2) - zeta) (Belytschko, Liu & Moran,
/// Nonlinear Finite Elements for Continua and Structures, 2000, section 6.2).
/// Beyond it the amplitude grows every step.
pub fn critical_step(omega: f64, zeta: f64) -> f64 {
    2.0 / omega * ((1.0 + zeta * zeta).sqrt() - zeta)
}

/// Which spring of a contact sets a stability limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spring {
    Normal,
    /// The Cundall-Strack spring, acting on the contact point's tangential
    /// motion (translation and spin of the bodies).
    Tangential,
}

/// The time scales of one kind of contact (a material pair, or a material on a wall).
#[derive(Clone, Debug, PartialEq)]
pub struct ContactScale {
    /// "'bead' on 'bead'", "'bead' on a wall".
    pub pair: String,
    /// Duration of a binary impact, s.
    pub contact_time: f64,
    /// The smaller of the normal and the tangential spring's critical step, s.
    pub stability_limit: f64,
    pub limited_by: Spring,
}

/// What the time step of a model rests on: the governing contact, its
/// duration, how many steps resolve it, and the stability limit.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeStepReport {
    pub time_step: f64,
    /// The step was chosen (the scene left `time_step` out).
    pub chosen: bool,
    /// A chosen step is rounded down to a whole number of steps per output
    /// interval, so that samples fall on the interval's multiples (0.3 s,
    /// not 0.299911 s): those steps, and the interval (s).
    pub per_interval: Option<(u64, f64)>,
    /// The contact of the shortest duration.
    pub governing: ContactScale,
    pub steps_per_contact: f64,
    /// The contact of the strictest stability limit (often the governing one).
    pub strictest: ContactScale,
}

impl TimeStepReport {
    /// One line for the start of a run: the step and why.
    pub fn reason(&self) -> String {
        let g = &self.governing;
        let how = if self.chosen {
            let by_limit = CHOSEN_FRACTION_OF_LIMIT * self.strictest.stability_limit;
            let rule = if by_limit < g.contact_time / CHOSEN_STEPS_PER_CONTACT {
                format!("chosen as {CHOSEN_FRACTION_OF_LIMIT} of the stability limit")
            } else {
                format!("chosen as t_c / {CHOSEN_STEPS_PER_CONTACT}")
            };
            match self.per_interval {
                Some((n, interval)) => format!(
                    "{rule}, rounded down to {n} steps per output interval of {} s",
                    crate::error::Secs(interval)
                ),
                None => rule,
            }
        } else {
            "from the scene".to_string()
        };
        format!(
            "time step {:.3e} s ({how}): {:.1} steps per contact of {} (t_c = {:.3e} s); stability limit {:.3e} s ({} spring of {})",
            self.time_step,
            self.steps_per_contact,
            g.pair,
            g.contact_time,
            self.strictest.stability_limit,
            match self.strictest.limited_by {
                Spring::Normal => "normal",
                Spring::Tangential => "tangential",
            },
            self.strictest.pair,
        )
    }

    /// The warning of a borderline step, if this one is.
    pub fn warning(&self) -> Option<String> {
        if self.steps_per_contact >= WARN_STEPS_PER_CONTACT {
            return None;
        }
        let g = &self.governing;
        Some(format!(
            "time_step {:e} s resolves the contact of {} (t_c = {:.3e} s) in only {:.1} steps (fewer than {WARN_STEPS_PER_CONTACT}): \
             the restitution is off by 7 % or more (0.371 for e = 0.4 at 8.4 steps, the seed paper's own parameters in \
             data/scenes/hopper-60-spheres.ron, kept to reproduce the paper); for accuracy use {:.2e} s (t_c / {CHOSEN_STEPS_PER_CONTACT}) or leave time_step out",
            self.time_step,
            g.pair,
            g.contact_time,
            self.steps_per_contact,
            g.contact_time / CHOSEN_STEPS_PER_CONTACT,
        ))
    }
}

/// The duration of a binary impact of the normal law `normal` with spring
/// `k`, effective mass `m_eff` and damping ratio `zeta` (docs/PHYSICS.md).
fn contact_time(normal: NormalModel, k: f64, m_eff: f64, zeta: f64) -> f64 {
    let omega = (k / m_eff).sqrt();
    match normal {
        NormalModel::Linear => PI / (omega * (1.0 - zeta * zeta).sqrt()),
        NormalModel::ClampedLinear => clamped_contact_time_w0(zeta) / omega,
    }
}

/// The lightest particle of a material: it has the shortest contacts.
#[derive(Clone, Copy)]
struct Lightest {
    mass: f64,
    /// 1 + m r^2 / I: how much lighter the contact point is to push
    /// sideways than the centre (7/2 for a solid sphere).
    spin_factor: f64,
}

/// The time scales of one contact of coefficients `pair` between bodies `a`
/// and `b` (`b` is `None` for a wall).
fn scale(
    pair_name: String,
    pair: &PairCoefficients,
    a: Lightest,
    b: Option<Lightest>,
    contact: &ContactModel,
) -> ContactScale {
    let m_eff = match b {
        Some(b) => a.mass * b.mass / (a.mass + b.mass),
        None => a.mass,
    };
    let k = pair.normal_stiffness(m_eff);
    let zeta = pair.damping_ratio;
    let tc = contact_time(contact.normal, k, m_eff, zeta);
    let normal_limit = critical_step((k / m_eff).sqrt(), zeta);
    let (mut limit, mut by) = (normal_limit, Spring::Normal);
    if let TangentialModel::CundallStrack {
        stiffness_ratio,
        damping_ratio,
    } = contact.tangential
    {
        // The contact point's tangential inverse mass: each body's 1/m + r^2/I.
        let inv_mass = a.spin_factor / a.mass + b.map_or(0.0, |b| b.spin_factor / b.mass);
        let kt = stiffness_ratio * k;
        let ct = damping_ratio * 2.0 * zeta * (k * m_eff).sqrt();
        let omega_t = (kt * inv_mass).sqrt();
        let zeta_t = ct / (2.0 * (kt / inv_mass).sqrt());
        let t = critical_step(omega_t, zeta_t);
        if omega_t > 0.0 && t < limit {
            (limit, by) = (t, Spring::Tangential);
        }
    }
    ContactScale {
        pair: pair_name,
        contact_time: tc,
        stability_limit: limit,
        limited_by: by,
    }
}

/// The time scales of every kind of contact the particles can make.
pub fn contact_scales(
    materials: &MaterialTable,
    particles: &[ParticleInit],
    contact: &ContactModel,
    wall_materials: &[usize],
) -> Vec<ContactScale> {
    let lightest: Vec<Option<Lightest>> = (0..materials.len())
        .map(|m| {
            particles
                .iter()
                .filter(|p| p.material == m)
                .min_by(|a, b| a.mass.total_cmp(&b.mass))
                .map(|p| Lightest {
                    mass: p.mass,
                    spin_factor: 1.0 + p.mass * p.radius * p.radius / p.inertia.min(),
                })
        })
        .collect();
    let name = |m: usize| &materials.materials[m].name;
    let mut scales = Vec::new();
    for a in 0..materials.len() {
        let Some(la) = lightest[a] else { continue };
        scales.push(scale(
            format!("'{}' on a wall", name(a)),
            materials.wall(a),
            la,
            None,
            contact,
        ));
        // A wall of material m meets a particle as a particle of m would,
        // with the particle's own mass as m_eff.
        for &m in wall_materials {
            scales.push(scale(
                format!("'{}' on a wall of '{}'", name(a), name(m)),
                materials.pair(a, m),
                la,
                None,
                contact,
            ));
        }
        for (b, lb) in lightest.iter().enumerate().skip(a) {
            let Some(lb) = *lb else { continue };
            scales.push(scale(
                format!("'{}' on '{}'", name(a), name(b)),
                materials.pair(a, b),
                la,
                Some(lb),
                contact,
            ));
        }
    }
    scales
}

/// The step of the scene (`given`) checked against its contacts, or chosen
/// when it is `None`. `None` back when there are no particles, and so no
/// contact to size a step from (the scene must then give one).
pub fn choose(
    given: Option<f64>,
    materials: &MaterialTable,
    particles: &[ParticleInit],
    contact: &ContactModel,
    wall_materials: &[usize],
    output_interval: f64,
) -> Result<Option<TimeStepReport>, SceneError> {
    let scales = contact_scales(materials, particles, contact, wall_materials);
    let shortest = |key: fn(&ContactScale) -> f64| {
        scales
            .iter()
            .min_by(|a, b| key(a).total_cmp(&key(b)))
            .cloned()
    };
    let (Some(governing), Some(strictest)) = (
        shortest(|s| s.contact_time),
        shortest(|s| s.stability_limit),
    ) else {
        return match given {
            Some(_) => Ok(None),
            None => Err(SceneError::new(
                "time_step",
                "is left out, and the scene has no particles whose contacts could size it",
                "give the time step in s, e.g. time_step: 1e-5",
            )),
        };
    };
    let tc = governing.contact_time;
    let limit = strictest.stability_limit;
    let (time_step, chosen, per_interval) = match given {
        Some(dt) => (dt, false, None),
        None => {
            let dt = (tc / CHOSEN_STEPS_PER_CONTACT).min(CHOSEN_FRACTION_OF_LIMIT * limit);
            let n = (output_interval / dt).ceil().max(1.0);
            (output_interval / n, true, Some((n as u64, output_interval)))
        }
    };
    let report = TimeStepReport {
        time_step,
        chosen,
        per_interval,
        steps_per_contact: tc / time_step,
        governing,
        strictest,
    };
    if report.steps_per_contact < MIN_STEPS_PER_CONTACT {
        return Err(SceneError::new(
            "time_step",
            format!(
                "{time_step:e} s resolves the contact of {} (t_c = {tc:.3e} s) in only {:.1} steps (at least {MIN_STEPS_PER_CONTACT} are needed)",
                report.governing.pair, report.steps_per_contact
            ),
            format!(
                "use a time step of at most {:.2e} s (t_c / {CHOSEN_STEPS_PER_CONTACT}), leave time_step out to have it chosen, or soften the stiffness",
                tc / CHOSEN_STEPS_PER_CONTACT
            ),
        ));
    }
    if time_step > limit {
        return Err(SceneError::new(
            "time_step",
            format!(
                "{time_step:e} s is beyond the stability limit {limit:.3e} s of the {} spring of {}: the explicit scheme blows up",
                match report.strictest.limited_by {
                    Spring::Normal => "normal",
                    Spring::Tangential => "tangential",
                },
                report.strictest.pair
            ),
            format!(
                "use a time step of at most {:.2e} s, leave time_step out, or lower contact.tangential's stiffness_ratio",
                CHOSEN_FRACTION_OF_LIMIT * limit
            ),
        ));
    }
    Ok(Some(report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn the_undamped_limit_is_two_over_omega() {
        // Central difference on x'' = -w^2 x: stable while w dt <= 2.
        for omega in [1.0, 1e3, 2.5e5] {
            assert_relative_eq!(critical_step(omega, 0.0), 2.0 / omega, max_relative = 1e-15);
        }
    }

    #[test]
    fn damping_shortens_the_limit_as_belytschko_gives() {
        // zeta = 1: (2/w)(sqrt 2 - 1) = 0.8284/w; zeta = 0.5: (2/w)(sqrt 1.25 - 0.5) = 1.2361/w.
        assert_relative_eq!(
            critical_step(1.0, 1.0),
            2.0 * (2f64.sqrt() - 1.0),
            max_relative = 1e-15
        );
        assert_relative_eq!(
            critical_step(1.0, 0.5),
            1.236_067_977_499_79,
            max_relative = 1e-12
        );
        assert!(critical_step(1.0, 0.2) < critical_step(1.0, 0.1));
    }

    #[test]
    fn the_limit_is_where_velocity_verlet_starts_to_grow() {
        // An undamped oscillator (w = 1) under velocity Verlet: just inside
        // the limit the energy stays bounded, just beyond it it grows without
        // bound. Checks the formula against the scheme itself, not our own output.
        let run = |dt: f64| {
            let (mut x, mut v) = (1.0f64, 0.0f64);
            for _ in 0..200 {
                v -= 0.5 * dt * x;
                x += dt * v;
                v -= 0.5 * dt * x;
            }
            x.abs().max(v.abs())
        };
        let limit = critical_step(1.0, 0.0);
        // Inside, |v| stays below |x|_max / sqrt(1 - (w dt / 2)^2) = 5 at 0.98.
        assert!(run(0.98 * limit) < 6.0, "bounded inside the limit");
        // Beyond, the amplification is |lambda| = 1.33 a step at 1.01: 1e24 in 200 steps.
        assert!(run(1.01 * limit) > 1e6, "growing beyond it");
    }
}
