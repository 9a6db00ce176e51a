//! Normal impacts against the closed forms of the linear spring-dashpot
//! (docs/reference/closed-forms.md): restitution, contact time, maximum
//! overlap, energy at e = 1, and the static overlap of a resting sphere.
//!
//! Tolerances: velocity Verlet evaluates the dashpot with the half-step
//! velocity (as LIGGGHTS does), a first-order error in dt/t_c in the
//! restitution and the peak overlap; `restitution_error_converges...` checks
//! that order, and the others bound the error by 2 dt/t_c relative (the
//! measured constant is about 1.2). The contact time is measured in whole
//! steps (up to one step of error at each end). Every impact starts exactly
//! touching so that the contact begins at the same phase of a step for any dt.

mod common;
use common::*;
use dem_core::physics::contact_law::NormalModel;
use dem_core::verify::record_head_on;
use dem_core::Backend;

struct Measured {
    restitution: f64,
    contact_time: f64,
    max_overlap: f64,
}

/// Two spheres approaching head-on at v0 each, or one on a floor at v0.
fn impact(e: f64, dt: f64, on_wall: bool) -> (Measured, Impact, f64) {
    impact_with(NormalModel::Linear, e, dt, on_wall)
}

fn impact_with(normal: NormalModel, e: f64, dt: f64, on_wall: bool) -> (Measured, Impact, f64) {
    let v0 = 0.5;
    let mut s = Setup::new(dt, material(e, 0.0));
    s.normal = normal;
    let rel_speed = if on_wall {
        s.walls.push(floor());
        s.particles
            .push(sphere([0.0, 0.0, R], [0.0, 0.0, -v0], [0.0; 3]));
        v0
    } else {
        s.particles
            .push(sphere([-R, 0.0, 0.0], [v0, 0.0, 0.0], [0.0; 3]));
        s.particles
            .push(sphere([R, 0.0, 0.0], [-v0, 0.0, 0.0], [0.0; 3]));
        2.0 * v0
    };
    let m_eff = if on_wall { mass() } else { mass() / 2.0 };
    let closed = Impact::for_law(normal, K, m_eff, e);
    let mut b = s.backend();
    let steps = (2.0 * closed.contact_time() / dt) as u64;
    let (restitution, rec) = record_head_on(&mut b, dt, steps, R, on_wall, rel_speed).unwrap();
    let m = Measured {
        restitution,
        contact_time: rec.contact_time,
        max_overlap: rec.max_overlap,
    };
    (m, closed, rel_speed)
}

fn check_impact(e: f64, on_wall: bool) {
    // About 400 to 560 steps per contact.
    let dt = 2e-7;
    let (m, c, v0) = impact(e, dt, on_wall);
    let tc = c.contact_time();
    let first_order = 2.0 * dt / tc;
    assert!(
        (m.restitution - e).abs() < first_order * e,
        "restitution {} vs {e}",
        m.restitution
    );
    // Contact time: whole steps, up to one step of error at each end.
    assert!(
        (m.contact_time - tc).abs() <= 2.0 * dt,
        "contact time {} vs {tc}",
        m.contact_time
    );
    let dmax = c.max_overlap(v0);
    assert!(
        (m.max_overlap - dmax).abs() < first_order * dmax,
        "max overlap {} vs {dmax}",
        m.max_overlap
    );
}

#[test]
fn binary_impact_of_two_spheres_matches_the_closed_form() {
    for e in [0.3, 0.45, 0.8] {
        check_impact(e, false);
    }
}

#[test]
fn impact_on_a_wall_matches_the_closed_form() {
    for e in [0.3, 0.45, 0.8] {
        check_impact(e, true);
    }
}

fn restitution_bound(e: f64, c: &Impact, dt: f64) -> f64 {
    c.restitution_bound(e, dt)
}

#[test]
fn the_clamped_normal_force_keeps_the_restitution_and_ends_at_t_e() {
    // F_N = max(0, K delta - C v) with the corrected damping: the material's e to the
    // first-order bound of the step, and the contact (the normal speed changing) ends at
    // the force's zero t_e of the closed form (whole steps: two steps of error),
    // earlier than the linear law's pi / wd.
    let dt = 2e-7;
    for on_wall in [false, true] {
        for e in [0.3, 0.5, 0.8] {
            let (m, c, v0) = impact_with(NormalModel::ClampedLinear, e, dt, on_wall);
            let bound = c.restitution_bound(e, dt);
            assert!(
                (m.restitution - e).abs() < bound * e,
                "e = {e}, wall {on_wall}: restitution {} (bound {bound:e})",
                m.restitution
            );
            let te = c.contact_time();
            assert!(
                (m.contact_time - te).abs() <= 2.0 * dt,
                "e = {e}: contact time {} vs t_e {te}",
                m.contact_time
            );
            let linear = Impact::for_law(NormalModel::Linear, K, mass(), e);
            assert!(te < linear.contact_time());
            let dmax = c.max_overlap(v0);
            assert!(
                (m.max_overlap - dmax).abs() < 2.0 * dt / te * dmax,
                "max overlap {} vs {dmax}",
                m.max_overlap
            );
        }
    }
}

#[test]
fn restitution_error_is_first_order_in_the_step() {
    let e = 0.45;
    let mut errors = vec![];
    for dt in [4e-6, 2e-6, 1e-6, 5e-7] {
        let (m, c, _) = impact(e, dt, true);
        let err = (m.restitution - e).abs() / e;
        let bound = restitution_bound(e, &c, dt);
        assert!(
            err < bound,
            "dt = {dt:e}: relative error {err:e} above the bound {bound:e}"
        );
        errors.push(err);
    }
    // The error vanishes with the step: the two finest steps do at least twice as well
    // as the coarsest (the end-of-contact phase makes single ratios irregular).
    assert!(
        errors[2].max(errors[3]) < errors[0].max(errors[1]) / 2.0,
        "errors {errors:?}"
    );
}

#[test]
fn the_lab_time_step_keeps_the_restitution_within_its_bound() {
    // The lab scenes run 1e-5 s steps: about 8 steps per particle contact.
    let e = 0.45;
    let (m, c, _) = impact(e, 1e-5, false);
    let steps = c.contact_time() / 1e-5;
    assert!(steps > 7.0 && steps < 10.0, "{steps} steps per contact");
    let err = (m.restitution - e).abs() / e;
    let bound = restitution_bound(e, &c, 1e-5);
    assert!(
        err < bound,
        "restitution {} at the lab step: relative error {err} above {bound}",
        m.restitution
    );
}

/// Largest relative error of the mechanical energy in flight over 10 bounces, e = 1.
fn bounce_energy_error(dt: f64) -> f64 {
    let mut s = Setup::new(dt, material(1.0, 0.0));
    s.gravity = [0.0, 0.0, -9.81];
    s.walls.push(floor());
    s.particles
        .push(sphere([0.0, 0.0, R + 0.002], [0.0; 3], [0.0; 3]));
    let mut b = s.backend();
    let energy = |b: &dem_cpu::CpuBackend| {
        let st = motion(b);
        st.summary.kinetic_energy + mass() * 9.81 * st.positions[0][2]
    };
    let e0 = energy(&b);
    let (mut bounces, mut was_touching, mut worst) = (0, false, 0.0f64);
    while bounces < 10 {
        b.step(20).unwrap();
        let touching = b.query(dem_core::Fields::NONE).summary.contacts > 0;
        if was_touching && !touching {
            bounces += 1;
        }
        if !touching {
            worst = worst.max((energy(&b) - e0).abs() / e0);
        }
        was_touching = touching;
    }
    worst
}

#[test]
fn energy_is_conserved_over_many_bounces_when_restitution_is_one() {
    // With e = 1 only the spring acts. Velocity Verlet is symplectic, but the force's kink
    // at first touch leaves an energy error of order (w0 dt)^2 per bounce (w0 dt = 0.027
    // at 1e-6 s), of either sign. The error must be below that and fall as dt^2.
    let w0 = (K / mass()).sqrt();
    let (coarse, fine) = (bounce_energy_error(1e-6), bounce_energy_error(5e-7));
    assert!(
        coarse < (w0 * 1e-6).powi(2),
        "energy error {coarse:e} at dt = 1e-6"
    );
    assert!(
        coarse / fine > 3.0,
        "second order: errors {coarse:e} and {fine:e}"
    );
}

#[test]
fn two_spheres_with_restitution_one_keep_their_energy() {
    let (m, _, _) = impact(1.0, 2e-7, false);
    // Elastic: rebound speed equals approach speed to O((w0 dt)^2) ~ 1e-4.
    assert!(
        (m.restitution - 1.0).abs() < 1e-4,
        "restitution {}",
        m.restitution
    );
}

#[test]
fn a_resting_sphere_settles_at_the_static_overlap_and_does_not_drift() {
    let dt = 1e-5;
    let mut s = Setup::new(dt, material(0.3, 0.3));
    s.gravity = [0.0, 0.0, -9.81];
    s.walls.push(floor());
    s.particles.push(sphere([0.0, 0.0, R], [0.0; 3], [0.0; 3]));
    let mut b = s.backend();
    // Damping ratio 0.36 at w0 = 2.7e4 rad/s: oscillation gone (e^-1000) well within 0.2 s.
    b.step(20_000).unwrap();
    let settled = motion(&b);
    let delta = R - settled.positions[0][2];
    let expected = mass() * 9.81 / K;
    // At rest the spring carries the weight exactly: K delta = m g to rounding.
    assert!(
        (delta - expected).abs() < 1e-9 * expected.max(1e-12) + 1e-15,
        "overlap {delta:e} vs {expected:e}"
    );
    b.step(100_000).unwrap();
    let later = motion(&b);
    for k in 0..3 {
        assert!(
            (later.positions[0][k] - settled.positions[0][k]).abs() < 1e-15,
            "drift on axis {k}"
        );
    }
    assert!(later.summary.kinetic_energy < 1e-20);
}
