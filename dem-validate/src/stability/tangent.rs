//! The tangential laws' own limits, on a bead at rest on a floor (at its
//! static overlap, K_n d = m g, so the normal mode is not excited):
//!
//! - **The Cundall-Strack spring's critical step.** The spring acts on the
//!   contact point's tangential motion, whose inverse mass is
//!   1/m (1 + m R^2 / I) = 7 / (2 m) for a solid sphere: the spin, not the
//!   mass alone, sets its frequency w_t = sqrt(7 K_t / (2 m)). A small
//!   tangential kick seeds the mode; the step is bisected as for the dense
//!   beds and compared with the loader's limit w_t dt = 2 (sqrt(1 + z_t^2) - z_t).
//! - **The stick-slip law at rest.** Below the Coulomb limit the law applies
//!   F_T = mu |V_T| m_eff / dt (docs/PHYSICS.md section 4), meant to stop the
//!   slip in a step; but the impulse changes the slip by 7/2 of what it would
//!   for the mass alone (the spin again), so each step maps the slip s to
//!   (1 - 7/2 min(mu, 1)) s. Past mu = 4/7 that factor is below -1: the slip
//!   grows until the Coulomb cap holds it, and then alternates between
//!   +-7/4 mu g dt with the friction force at +-mu m g every step: a bead at
//!   rest whose friction chatters at the Coulomb limit.

use super::scenes::{self, Body, K, R};
use super::Method;
use dem_core::model::time_step::critical_step;
use dem_core::physics::contact_law::TangentialModel;
use dem_core::physics::material::damping_ratio;
use dem_core::scene::Scene;
use dem_core::Fields;
use nalgebra::UnitQuaternion;

const G: f64 = 9.81;
/// 1 + m R^2 / I for a solid sphere.
const SPIN_FACTOR: f64 = 3.5;
/// The spring trials' seed speed, m/s, and friction: the spring force starts
/// some 2e3 times below Coulomb, so an unstable mode grows 100-fold before
/// any sliding caps it.
const SEED: f64 = 1e-6;
const STICKY: f64 = 10.0;
/// Steps of a trial, the window at its end whose peak friction force is
/// taken (several periods), and the growth over the stable amplitude that
/// calls it unstable.
const STEPS: u64 = 20_000;
const WINDOW: u64 = 200;
const GROWTH: f64 = 100.0;
pub const BISECTIONS: u32 = 14;
/// The stick-slip trials' first slip, m/s: far below g dt, so the
/// velocity term, not Coulomb, governs the first steps.
const SLIP: f64 = 1e-9;
/// The stick-slip trials' steps, and the first and last of those whose
/// friction forces give the per-step factor.
pub const CHATTER_STEPS: usize = 300;
pub const FACTOR_STEPS: (usize, usize) = (2, 8);
/// The lab's step, s.
pub const LAB_DT: f64 = 1e-5;

/// The spring's measured critical step beside the loader's formula.
#[derive(Clone, Debug)]
pub struct SpringLimit {
    pub method: Method,
    /// K_t / K_n.
    pub stiffness_ratio: f64,
    /// C_t / C_n.
    pub damping_ratio: f64,
    pub e: f64,
    /// dt / t_c (t_c: the bead's contact time on the floor at this e).
    pub formula: f64,
    /// The normal spring's own limit, dt / t_c.
    pub normal: f64,
    /// The largest stable and smallest unstable ratio found.
    pub measured: Option<(f64, f64)>,
}

/// The stick-slip law's response to a small slip at rest.
#[derive(Clone, Debug)]
pub struct Chatter {
    pub method: Method,
    pub mu: f64,
    pub dt: f64,
    /// dt / t_c on the floor (e = 0.4).
    pub ratio: f64,
    /// The closed form's per-step factor of the slip, 1 - 7/2 min(mu, 1).
    pub factor: f64,
    /// Measured: the friction force's ratio from step to step.
    pub measured_factor: f64,
    /// Measured: the largest |F_T| / (mu m g) over the last 100 steps (0 if
    /// the slip died out, 1 if it chatters at Coulomb).
    pub late_force: f64,
    /// The closed form's chattering slip, 7/4 mu g dt (0 where it decays), m/s.
    pub slip: f64,
    /// Measured: half the range of the slip over the last 100 steps, m/s,
    /// from the reported velocities (velocity Verlet reports the mid-point of
    /// the cycle, where the slip stays put).
    pub measured_slip: f64,
}

/// The bead's mass, and its contact time on the floor at restitution e.
fn bead(e: f64) -> (f64, f64) {
    let (m, _) = Body::Sphere.mass_and_half_width();
    (m, scenes::contact_time(m, e))
}

/// The bead at its static overlap with velocity `v` along x, no spin.
fn resting_bead(dt: f64, e: f64, mu: f64, v: f64, tangential: TangentialModel) -> Scene {
    let (m, _) = bead(e);
    let mut s = scenes::scene(
        dt,
        [0.0, 0.0, -G],
        scenes::material(e, mu),
        vec![scenes::particle(
            Body::Sphere,
            [0.0, 0.0, R - m * G / K],
            [v, 0.0, 0.0],
            UnitQuaternion::identity(),
        )],
        vec![scenes::floor()],
    );
    s.contact.tangential = tangential;
    s
}

pub fn springs(quick: bool) -> Vec<SpringLimit> {
    let methods: Vec<Method> = Method::ALL.into_iter().filter(|m| !m.f32).collect();
    // (K_t / K_n, C_t / C_n, e): LIGGGHTS' ratio 1 and a stiff 10, without
    // damping (exact for leapfrog) and with the dashpot at e = 0.4.
    let cases: &[(f64, f64, f64)] = if quick {
        &[(1.0, 0.0, 1.0), (10.0, 0.0, 1.0), (1.0, 1.0, 0.4)]
    } else {
        &[
            (1.0, 0.0, 1.0),
            (10.0, 0.0, 1.0),
            (1.0, 1.0, 0.4),
            (10.0, 1.0, 0.4),
        ]
    };
    let mut out = Vec::new();
    for &method in &methods {
        for &(kappa, d, e) in cases {
            out.push(spring_limit(method, kappa, d, e));
        }
    }
    out
}

/// Leapfrog's limit with the damping on the half-step velocity (the
/// loader's), dt / t_c.
fn limit(w: f64, z: f64, tc: f64) -> f64 {
    critical_step(w, z) / tc
}

fn spring_limit(method: Method, kappa: f64, d: f64, e: f64) -> SpringLimit {
    let (m, tc) = bead(e);
    let w0 = (K / m).sqrt();
    let w_t = (kappa * K * SPIN_FACTOR / m).sqrt();
    // C_t = d C_n = d 2 z sqrt(K m); z_t = C_t / (2 sqrt(K_t m / 3.5)).
    let z_t = d * damping_ratio(e) * (SPIN_FACTOR / kappa).sqrt();
    let mut c = SpringLimit {
        method,
        stiffness_ratio: kappa,
        damping_ratio: d,
        e,
        formula: limit(w_t, z_t, tc),
        normal: limit(w0, damping_ratio(e), tc),
        measured: None,
    };
    let (mut lo, mut hi) = (0.02, 1.2);
    if !(grows(method, kappa, d, e, hi * tc) == Some(true)
        && grows(method, kappa, d, e, lo * tc) == Some(false))
    {
        return c;
    }
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        match grows(method, kappa, d, e, mid * tc) {
            Some(true) => hi = mid,
            Some(false) => lo = mid,
            None => return c,
        }
    }
    c.measured = Some((lo, hi));
    c
}

/// Whether the kicked bead's friction force, at the end of the trial, is
/// 100 times the stable oscillation's amplitude K_t v / w_t (a stopped run
/// grows); `None` when the model cannot be built. The force, not the
/// energy: an unstable spring soon slides at the Coulomb cap and chatters
/// there, where velocity Verlet reports the cycle's mid-point velocity,
/// whose energy hardly grows. Near the limit the discrete oscillation's
/// amplitude rises as 1 / sqrt(1 - (w_t dt / 2)^2): a stable step judged
/// unstable lies within 1e-4 of the limit, inside the bisection's bracket.
fn grows(method: Method, kappa: f64, d: f64, e: f64, dt: f64) -> Option<bool> {
    let (m, tc) = bead(e);
    let law = TangentialModel::CundallStrack {
        stiffness_ratio: kappa,
        damping_ratio: d,
    };
    let scene = resting_bead(dt, e, STICKY, SEED, law);
    // Built at a twentieth of t_c: a stiff spring's pair limit (m_eff = m / 2,
    // a 1/sqrt(2) of the bead on the floor's) refuses the map's usual tenth.
    let model = scenes::model_at(&scene, dt, 0.5 * tc, method.integrator).ok()?;
    let mut b = method.open(&model).ok()?;
    let amplitude = kappa * K * SEED / (kappa * K * SPIN_FACTOR / m).sqrt();
    if b.step(STEPS - WINDOW).is_err() {
        return Some(true);
    }
    let fields = Fields {
        forces: true,
        ..Fields::NONE
    };
    let mut peak = 0.0f64;
    for _ in 0..WINDOW {
        if b.step(1).is_err() {
            return Some(true);
        }
        let f = b.query(fields).forces[0][0].abs();
        // A NaN force is a blow-up.
        peak = if f.is_finite() {
            peak.max(f)
        } else {
            f64::INFINITY
        };
    }
    Some(peak > GROWTH * amplitude)
}

/// The friction coefficients of the stick-slip study, at the lab's step,
/// and the steps of its dt series (at mu = 0.7).
pub fn chatter_cases(quick: bool) -> Vec<(f64, f64)> {
    let mus: &[f64] = if quick {
        &[0.35, 0.7]
    } else {
        &[0.2, 0.35, 0.5, 0.7, 1.0, 2.0]
    };
    let mut cases: Vec<(f64, f64)> = mus.iter().map(|&mu| (mu, LAB_DT)).collect();
    if !quick {
        cases.extend([(0.7, LAB_DT / 4.0), (0.7, LAB_DT / 2.0)]);
    }
    cases
}

pub fn chatters(quick: bool) -> Vec<Chatter> {
    let methods: Vec<Method> = Method::ALL.into_iter().filter(|m| !m.f32).collect();
    let mut out = Vec::new();
    for &method in &methods {
        for (mu, dt) in chatter_cases(quick) {
            if let Some(c) = chatter(method, mu, dt) {
                out.push(c);
            }
        }
    }
    out
}

/// The closed form's factor and chattering slip at friction mu, step dt.
pub fn chatter_theory(mu: f64, dt: f64) -> (f64, f64) {
    let factor = 1.0 - SPIN_FACTOR * mu.min(1.0);
    let slip = if factor < -1.0 {
        SPIN_FACTOR / 2.0 * mu * G * dt
    } else {
        0.0
    };
    (factor, slip)
}

fn chatter(method: Method, mu: f64, dt: f64) -> Option<Chatter> {
    let (m, tc) = bead(0.4);
    let scene = resting_bead(dt, 0.4, mu, SLIP, TangentialModel::StickSlip);
    let model = scenes::model_at(&scene, dt, tc, method.integrator).ok()?;
    let mut b = method.open(&model).ok()?;
    let fields = Fields {
        forces: true,
        ..Fields::MOTION
    };
    let (mut forces, mut slips) = (Vec::new(), Vec::new());
    for _ in 0..CHATTER_STEPS {
        b.step(1).ok()?;
        let s = b.query(fields);
        forces.push(s.forces[0][0]);
        // The contact point is R below the centre: slip = v_x - R w_y.
        slips.push(s.velocities[0][0] - R * s.angular_velocities[0][1]);
    }
    let (factor, slip) = chatter_theory(mu, dt);
    let (a, z) = FACTOR_STEPS;
    // The geometric mean of |F_n+1 / F_n|, with the sign of one step's ratio.
    let measured_factor = (forces[z] / forces[a]).abs().powf(1.0 / (z - a) as f64)
        * (forces[a + 1] / forces[a]).signum();
    let tail = |v: &[f64]| v[CHATTER_STEPS - 100..].to_vec();
    let late = |v: &[f64]| tail(v).iter().fold(0.0f64, |acc, x| acc.max(x.abs()));
    // The cycle is neutral: +-s* about any offset the growth left, so its half
    // range, not its peak, is the closed form's s*.
    let half_range = |v: &[f64]| {
        let t = tail(v);
        let (lo, hi) = t
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        0.5 * (hi - lo)
    };
    Some(Chatter {
        method,
        mu,
        dt,
        ratio: dt / tc,
        factor,
        measured_factor,
        late_force: late(&forces) / (mu * m * G),
        slip,
        measured_slip: half_range(&slips),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_closed_forms_threshold_is_four_sevenths() {
        // 1 - 7/2 mu = -1 at mu = 4/7: decays just below, chatters just above.
        assert_eq!(chatter_theory(0.57, 1e-5).1, 0.0);
        let (f, s) = chatter_theory(0.58, 1e-5);
        assert!(f < -1.0 && (s - 1.75 * 0.58 * G * 1e-5).abs() < 1e-15);
        // Past mu = 1 the body's own speed caps the term: -5/2 whatever mu.
        assert_eq!(chatter_theory(2.0, 1e-5).0, -2.5);
    }
}

/// The normal contact's own limit, measured the same way, as the spring's
/// baseline: a bead resting on the floor, kicked along z.
#[cfg(test)]
mod normal {
    use super::*;

    /// Whether the bead's contact force oscillation, at the end of the
    /// trial, is 100 times the stable amplitude K v / w0 (its total force
    /// is zero at rest: the contact carries the weight).
    fn grows(method: Method, e: f64, dt: f64) -> bool {
        let (m, tc) = bead(e);
        let scene = scenes::scene(
            dt,
            [0.0, 0.0, -G],
            scenes::material(e, 0.0),
            vec![scenes::particle(
                Body::Sphere,
                [0.0, 0.0, R - m * G / K],
                [0.0, 0.0, SEED],
                UnitQuaternion::identity(),
            )],
            vec![scenes::floor()],
        );
        let model = scenes::model_at(&scene, dt, 0.5 * tc, method.integrator).unwrap();
        let mut b = method.open(&model).unwrap();
        let fields = Fields {
            forces: true,
            ..Fields::NONE
        };
        if b.step(STEPS - WINDOW).is_err() {
            return true;
        }
        let mut peak = 0.0f64;
        for _ in 0..WINDOW {
            if b.step(1).is_err() {
                return true;
            }
            let f = b.query(fields).forces[0][2].abs();
            peak = if f.is_finite() {
                peak.max(f)
            } else {
                f64::INFINITY
            };
        }
        peak > GROWTH * K * SEED / (K / m).sqrt()
    }

    #[test]
    fn a_bead_on_the_floor_breaks_where_the_damped_leapfrog_says() {
        // w0 dt = 2 (sqrt(1 + z^2) - z) with the dashpot on the half-step
        // velocity (docs/PHYSICS.md section 9), both schemes: the bracket
        // (1.15 t_c / 2^16) holds it to 1e-3.
        for e in [1.0, 0.4] {
            let (m, tc) = bead(e);
            let formula = limit((K / m).sqrt(), damping_ratio(e), tc);
            for method in [Method::ALL[0], Method::ALL[1]] {
                let (mut lo, mut hi) = (0.05, 1.2);
                for _ in 0..16 {
                    let mid = 0.5 * (lo + hi);
                    if grows(method, e, mid * tc) {
                        hi = mid
                    } else {
                        lo = mid
                    }
                }
                let mid = 0.5 * (lo + hi);
                assert!(
                    (mid / formula - 1.0).abs() < 1e-3,
                    "e {e}, {}: {lo}..{hi} against {formula}",
                    method.label()
                );
            }
        }
    }
}
