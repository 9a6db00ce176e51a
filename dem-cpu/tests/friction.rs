//! Friction and rotation against closed forms (docs/reference/closed-forms.md):
//! sliding then rolling (the 5/7 law), a sphere on an incline above and below
//! the friction angle, gross-sliding oblique impact, and rolling resistance.
//! Each runs with the paper's stick-slip law and with the Cundall-Strack spring,
//! except the gross-sliding impact: its closed form assumes Coulomb sliding from
//! the first instant, which the stick-slip law gives and a spring (which needs a
//! few steps to stretch to the Coulomb limit) does not.

mod common;
use common::*;
use dem_core::physics::contact_law::TangentialModel;
use dem_core::Backend;

const G: f64 = 9.81;
const MODELS: [TangentialModel; 2] = [
    TangentialModel::StickSlip,
    TangentialModel::CundallStrack {
        stiffness_ratio: 2.0 / 7.0,
        damping_ratio: 1.0,
    },
];

/// A bead resting on the floor at its static overlap.
fn resting_bead(s: &mut Setup, v: [f64; 3], w: [f64; 3]) {
    s.walls.push(floor());
    s.particles
        .push(sphere([0.0, 0.0, R - mass() * G / K + 1e-12], v, w));
}

#[test]
fn a_sliding_sphere_ends_rolling_at_five_sevenths_of_its_speed() {
    let (v0, mu) = (0.5, 0.3);
    for model in MODELS {
        let dt = 1e-5;
        let mut s = Setup::new(dt, material(0.3, mu));
        s.gravity = [0.0, 0.0, -G];
        s.tangential = model;
        resting_bead(&mut s, [v0, 0.0, 0.0], [0.0; 3]);
        let mut b = s.backend();
        let t_roll = 2.0 * v0 / (7.0 * mu * G);
        let (mut t_measured, mut t) = (None, 0.0);
        while t < 2.0 * t_roll {
            b.step(1).unwrap();
            t += dt;
            let st = motion(&b);
            let slip = st.velocities[0][0] - st.angular_velocities[0][1] * R;
            if t_measured.is_none() && slip.abs() < 1e-3 * v0 {
                t_measured = Some(t);
            }
        }
        let st = motion(&b);
        let v = st.velocities[0][0];
        // Rolling speed: the stick phase leaves a creep of order g dt / mu ~ 3e-4 m/s
        // (stick-slip) or a spring stretch of mu m g / K_t (Cundall-Strack); 1e-3 relative covers both.
        assert!(
            (v - 5.0 / 7.0 * v0).abs() < 1e-3 * v0,
            "{model:?}: rolls at {v}, expected {}",
            5.0 / 7.0 * v0
        );
        // Rolling without slip afterwards.
        assert!(
            (v - st.angular_velocities[0][1] * R).abs() < 2e-3 * v0,
            "{model:?}: still slipping"
        );
        // Time to roll: constant deceleration mu g, measured to within 1 %.
        let tm = t_measured.expect("started rolling");
        assert!(
            (tm - t_roll).abs() < 0.01 * t_roll,
            "{model:?}: rolls after {tm}, expected {t_roll}"
        );
    }
}

/// Acceleration along the slope of a bead released at rest on an incline of `theta` deg.
fn incline_acceleration(theta_deg: f64, mu: f64, model: TangentialModel) -> (f64, f64) {
    let th = theta_deg.to_radians();
    let dt = 1e-5;
    let mut s = Setup::new(dt, material(0.3, mu));
    // Tilt gravity rather than the floor: the same physics in the floor's frame.
    s.gravity = [G * th.sin(), 0.0, -G * th.cos()];
    s.tangential = model;
    s.walls.push(floor());
    s.particles.push(sphere(
        [0.0, 0.0, R - mass() * G * th.cos() / K],
        [0.0; 3],
        [0.0; 3],
    ));
    let mut b = s.backend();
    // Let the start-up transient (the normal spring meeting the exact load) pass, then fit.
    b.step(2000).unwrap();
    let a0 = motion(&b);
    let t = 0.1;
    b.step((t / dt) as u64).unwrap();
    let a1 = motion(&b);
    let accel = (a1.velocities[0][0] - a0.velocities[0][0]) / t;
    let slip = a1.velocities[0][0] - a1.angular_velocities[0][1] * R;
    (accel, slip)
}

#[test]
fn below_the_friction_angle_a_sphere_rolls_at_five_sevenths_g_sin_theta() {
    // Rolls without slip when mu >= 2/7 tan(theta): theta = 30 deg needs mu >= 0.165.
    for model in MODELS {
        let (a, slip) = incline_acceleration(30.0, 0.3, model);
        let expected = 5.0 / 7.0 * G * 30f64.to_radians().sin();
        // The stick-slip law holds the contact with a creep speed of order the static friction
        // over mu m / dt, far below 1e-3 m/s; the acceleration matches to 0.5 %.
        assert!(
            (a - expected).abs() < 5e-3 * expected,
            "{model:?}: a = {a}, expected {expected}"
        );
        assert!(slip.abs() < 1e-3, "{model:?}: slipping at {slip} m/s");
    }
}

#[test]
fn above_the_friction_angle_a_sphere_slides_at_g_sin_minus_mu_cos() {
    // mu = 0.1 < 2/7 tan(45 deg) = 0.286: slides.
    for model in MODELS {
        let th = 45f64.to_radians();
        let mu = 0.1;
        let (a, slip) = incline_acceleration(45.0, mu, model);
        let expected = G * (th.sin() - mu * th.cos());
        // Coulomb force exactly mu F_N while sliding: only the f64 rounding and the static
        // overlap's tiny oscillation remain, 1e-4 relative.
        assert!(
            (a - expected).abs() < 1e-4 * expected,
            "{model:?}: a = {a}, expected {expected}"
        );
        assert!(slip > 0.1, "{model:?}: should slide, slip {slip}");
    }
}

/// Rebound of a bead hitting the floor obliquely with no spin (no gravity).
fn oblique(e: f64, mu: f64, vn: f64, vt: f64) -> (f64, f64, Impact) {
    let dt = 1e-7;
    let mut s = Setup::new(dt, material(e, mu));
    s.walls.push(floor());
    s.particles
        .push(sphere([0.0, 0.0, R + 1e-7], [vt, 0.0, -vn], [0.0; 3]));
    let mut b = s.backend();
    let closed = Impact::new(K, mass(), e);
    b.step(((2.0 * closed.contact_time() + 2e-6) / dt) as u64)
        .unwrap();
    let st = motion(&b);
    (st.velocities[0][0], st.angular_velocities[0][1], closed)
}

#[test]
fn gross_sliding_oblique_impact_matches_the_closed_form() {
    let (mu, vn, vt) = (0.2, 0.5, 2.0);
    // Sliding throughout: vt / vn = 4 > 7/2 mu (1 + e) = 1.4 for e = 1.
    for e in [1.0, 0.5] {
        let (vt_out, w_out, c) = oblique(e, mu, vn, vt);
        // The friction impulse is mu times the integral of |F_N|. With e = 1 that is
        // mu (1 + e) m vn; with e < 1 the dashpot pulls at the end of the contact
        // (F_N < 0), which adds mu m (2 |min overlap rate| - (1 + e) vn) to it:
        // integral |F_N| dt = m (vn (1 - e) - 2 min_rate) (docs/PHYSICS.md).
        let impulse = mu * (vn * (1.0 - e) - 2.0 * c.min_overlap_rate(vn));
        let expected_vt = vt - impulse;
        // The lever is r - delta/2 rather than r (delta_max / r ~ 4e-3) and the rebound
        // angular impulse uses it: 5/2 J (r - delta/2) / r^2 ... within 0.5 %.
        let expected_w = 2.5 * impulse / R;
        assert!(
            (vt_out - expected_vt).abs() < 1e-3 * vt,
            "e = {e}: vt' = {vt_out}, expected {expected_vt}"
        );
        assert!(
            (w_out - expected_w).abs() < 5e-3 * expected_w,
            "e = {e}: w' = {w_out}, expected {expected_w}"
        );
        if e == 1.0 {
            assert!(
                (impulse - mu * 2.0 * vn).abs() < 1e-9,
                "e = 1 reduces to mu (1 + e) vn"
            );
        }
    }
}

#[test]
fn rolling_resistance_decelerates_a_rolling_sphere_at_five_sevenths_mu_r_g() {
    let mu_r = 0.01;
    for model in MODELS {
        let dt = 1e-5;
        let mut m = material(0.3, 0.5);
        m.rolling_friction = mu_r;
        let mut s = Setup::new(dt, m);
        s.gravity = [0.0, 0.0, -G];
        s.tangential = model;
        s.rolling = true;
        let v0 = 0.2;
        resting_bead(&mut s, [v0, 0.0, 0.0], [0.0, v0 / R, 0.0]);
        let mut b = s.backend();
        b.step(1000).unwrap();
        let a = motion(&b);
        let t = 0.2;
        b.step((t / dt) as u64).unwrap();
        let c = motion(&b);
        let decel = (a.velocities[0][0] - c.velocities[0][0]) / t;
        // Constant torque mu_r N r (lever r - delta/2, 1e-5 relative) on a rolling sphere.
        let expected = 5.0 / 7.0 * mu_r * G;
        assert!(
            (decel - expected).abs() < 0.01 * expected,
            "{model:?}: decel {decel}, expected {expected}"
        );
    }
}

#[test]
fn rolling_resistance_costs_nothing_when_off() {
    // Same scene with a rolling coefficient given but the model piece off: the
    // sphere rolls on without losing speed (bitwise the same as mu_r = 0).
    let run = |mu_r: f64| {
        let mut m = material(0.3, 0.5);
        m.rolling_friction = mu_r;
        let mut s = Setup::new(1e-5, m);
        s.gravity = [0.0, 0.0, -G];
        resting_bead(&mut s, [0.2, 0.0, 0.0], [0.0, 0.2 / R, 0.0]);
        let mut b = s.backend();
        b.step(5000).unwrap();
        motion(&b)
    };
    assert_eq!(run(0.0), run(0.01));
}
