//! Frictionless spheres without rolling resistance feel no torque (a sphere's
//! normal force points through its centre), so the backend gives their
//! contacts the normal force alone (`dem_core::model::rotation_matters`, the
//! model plan's "rotation: no torque"). These tests hold that shortcut to the
//! full contact law it replaces, and to the closed form of a spinning impact.

mod common;
use common::*;
use dem_core::model::rotation_matters;
use dem_core::Backend;

/// Fourteen spheres dropped in a loose column onto a floor and onto each
/// other, some spinning, for 0.3 s: hundreds of contacts, walls included.
fn pile(friction: f64) -> Setup {
    let mut s = Setup::new(1e-5, material(0.5, friction));
    s.gravity = [0.0, 0.0, -9.81];
    s.walls.push(floor());
    for k in 0..14 {
        let x = 0.3 * R * ((k % 3) as f64 - 1.0);
        let y = 0.2 * R * ((k % 2) as f64);
        let z = R * (1.5 + 2.3 * k as f64);
        s.particles.push(sphere(
            [x, y, z],
            [0.0, 0.0, -0.2],
            [0.0, 30.0 * (k % 4) as f64, 5.0],
        ));
    }
    s
}

#[test]
fn the_normal_force_alone_gives_the_full_laws_motion() {
    // A friction coefficient of 1e-30 turns the full law on (rotation matters)
    // and changes no force by more than 1e-30 of itself: the two runs differ only
    // by the rounding of the spin's contribution to the normal speed, which is zero
    // in exact arithmetic. Over 3 10^4 steps of a pile the rounding may grow, but
    // stays far below a micrometre (1e-4 of R).
    let free = pile(0.0);
    let nearly = pile(1e-30);
    assert!(!rotation_matters(&free.model()));
    assert!(rotation_matters(&nearly.model()));
    let (mut a, mut b) = (free.backend(), nearly.backend());
    a.step(30_000).unwrap();
    b.step(30_000).unwrap();
    let (sa, sb) = (motion(&a), motion(&b));
    assert!(
        sa.summary.contacts > 5,
        "the pile is in contact: {}",
        sa.summary.contacts
    );
    let mut worst: f64 = 0.0;
    for (pa, pb) in sa.positions.iter().zip(&sb.positions) {
        worst = worst.max((0..3).map(|k| (pa[k] - pb[k]).abs()).fold(0.0, f64::max));
    }
    assert!(worst < 1e-4 * R, "positions differ by {worst:e} m");
    // No torque: every spin is what it was at the start.
    for (k, w) in sa.angular_velocities.iter().enumerate() {
        let id = sa.ids[k] as usize;
        assert_eq!(*w, [0.0, 30.0 * (id % 4) as f64, 5.0], "particle {id}");
    }
}

#[test]
fn a_spinning_frictionless_sphere_rebounds_with_e_and_keeps_its_spin() {
    // Closed form: a frictionless impact changes only the normal velocity,
    // v_n' = -e v_n, and no torque acts. Velocity Verlet's dashpot error is
    // first order in dt/t_c (tests/impact.rs): at t_c/dt ~ 400, 2 dt/t_c = 0.5 %.
    let e = 0.5;
    let mut s = Setup::new(2e-7, material(e, 0.0));
    s.walls.push(floor());
    s.particles
        .push(sphere([0.0, 0.0, R], [0.3, 0.0, -0.5], [0.0, 200.0, 0.0]));
    let mut b = s.backend();
    b.step(2_000).unwrap(); // 0.4 ms: the contact (t_c ~ 87 us) is over
    let m = motion(&b);
    let v = m.velocities[0];
    assert!((v[2] / 0.5 - e).abs() < 0.005 * e, "rebound {}", v[2]);
    assert_eq!(v[0], 0.3, "the tangential velocity is untouched");
    assert_eq!(m.angular_velocities[0], [0.0, 200.0, 0.0]);
}
