//! Symplectic Euler against velocity Verlet through the CPU backend.
//!
//! In this step loop the two schemes move the particles along the same
//! leapfrog: Verlet's second half kick of one step and first half kick of the
//! next add up to symplectic Euler's whole kick, and the force pass sees the
//! same position and the same (half-step) velocity in both. They differ in
//! two places only, which is what these tests check against closed forms:
//! the first kick (dt instead of dt/2: under a steady force symplectic Euler
//! runs g dt t / 2 ahead), and the velocity reported at the end of a step
//! (symplectic Euler's is half a step behind the position wherever a force
//! acts). So a binary impact that starts touching, free of other forces,
//! rebounds with the same restitution in both, whose error is the dashpot's
//! first-order lag (dem_core::verify::Impact::restitution_bound).

mod common;
use common::*;
use dem_core::scene::Integrator;
use dem_core::verify::record_head_on;
use dem_core::Backend;

fn scheme(s: &mut Setup, integrator: Integrator) -> &mut Setup {
    s.integrator = integrator;
    s
}

/// Restitution of two spheres meeting head-on at 0.5 m/s each, starting touching.
fn binary_restitution(integrator: Integrator, e: f64, dt: f64) -> (f64, Impact) {
    let v0 = 0.5;
    let mut s = Setup::new(dt, material(e, 0.0));
    scheme(&mut s, integrator);
    s.particles
        .push(sphere([-R, 0.0, 0.0], [v0, 0.0, 0.0], [0.0; 3]));
    s.particles
        .push(sphere([R, 0.0, 0.0], [-v0, 0.0, 0.0], [0.0; 3]));
    let closed = Impact::new(K, mass() / 2.0, e);
    let mut b = s.backend();
    let steps = (2.0 * closed.contact_time() / dt) as u64;
    let (rest, _) = record_head_on(&mut b, dt, steps, R, false, 2.0 * v0).unwrap();
    (rest, closed)
}

#[test]
fn both_schemes_rebound_a_binary_impact_with_the_same_restitution() {
    let e = 0.45;
    for dt in [2e-6, 1e-6] {
        let (verlet, c) = binary_restitution(Integrator::VelocityVerlet, e, dt);
        let (euler, _) = binary_restitution(Integrator::SymplecticEuler, e, dt);
        // The same positions and contact velocities; only the rounding of one
        // kick of dt against two of dt/2 differs (~1e-16 a step, a few hundred steps).
        assert!(
            (verlet - euler).abs() < 1e-12,
            "dt = {dt:e}: Verlet {verlet}, Euler {euler}"
        );
        let bound = c.restitution_bound(e, dt);
        assert!(
            (euler - e).abs() / e < bound,
            "dt = {dt:e}: restitution {euler} beyond the first-order bound {bound:e}"
        );
    }
}

#[test]
fn symplectic_euler_falls_g_dt_t_over_2_ahead_and_verlet_exactly() {
    // A sphere falling freely for 0.01 s (far above the floor, no contact).
    let dt = 1e-5;
    let g = -9.81;
    let steps = 1000;
    let t = steps as f64 * dt;
    let z0 = 0.5;
    for (integrator, offset) in [
        (Integrator::VelocityVerlet, 0.0),
        (Integrator::SymplecticEuler, g * dt * t / 2.0),
    ] {
        let mut s = Setup::new(dt, material(0.5, 0.0));
        s.gravity = [0.0, 0.0, g];
        s.walls.push(floor());
        s.particles.push(sphere([0.0, 0.0, z0], [0.0; 3], [0.0; 3]));
        scheme(&mut s, integrator);
        let mut b = s.backend();
        b.step(steps).unwrap();
        let st = motion(&b);
        let exact = z0 + g * t * t / 2.0;
        // Rounding: 1000 additions to a position of 0.5 m, ~1e-16 each.
        assert!(
            (st.positions[0][2] - exact - offset).abs() < 1e-12,
            "{integrator:?}: z - exact = {:e}, expected {offset:e}",
            st.positions[0][2] - exact
        );
        // Both report the exact velocity at whole steps in free flight.
        assert!((st.velocities[0][2] - g * t).abs() < 1e-12);
    }
}

/// Largest relative error of the reported mechanical energy in flight over 10
/// bounces of an elastic sphere dropped from 2 mm onto the floor.
fn bounce_energy_error(integrator: Integrator, dt: f64) -> f64 {
    let mut s = Setup::new(dt, material(1.0, 0.0));
    s.gravity = [0.0, 0.0, -9.81];
    s.walls.push(floor());
    s.particles
        .push(sphere([0.0, 0.0, R + 0.002], [0.0; 3], [0.0; 3]));
    scheme(&mut s, integrator);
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
fn symplectic_euler_keeps_an_elastic_bounce_bounded_at_first_order() {
    // Symplectic Euler's reported energy in flight is off by m v g dt / 2 (the
    // velocity half a step late; the position, run ahead by g dt t / 2, adds the
    // same order): relative to m g z0 at most v_max dt / z0, with v_max =
    // sqrt(2 g h). On top, both schemes carry the bounce's kink error of order
    // (w0 dt)^2 (dem-cpu/tests/impact.rs). Bounded, no drift: the bound holds
    // after 10 bounces at both steps.
    let w0 = (K / mass()).sqrt();
    let z0 = R + 0.002;
    let v_max = (2.0 * 9.81 * 0.002f64).sqrt();
    for dt in [1e-6, 5e-7] {
        let euler = bounce_energy_error(Integrator::SymplecticEuler, dt);
        let bound = v_max * dt / z0 + (w0 * dt).powi(2);
        assert!(
            euler < bound,
            "dt = {dt:e}: error {euler:e}, bound {bound:e}"
        );
    }
    // The first-order part is there: at 5e-7 s Euler's error is above the
    // Verlet one, whose kink part falls as dt^2 (0.7e-4 / 4 at most).
    let (euler, verlet) = (
        bounce_energy_error(Integrator::SymplecticEuler, 5e-7),
        bounce_energy_error(Integrator::VelocityVerlet, 5e-7),
    );
    assert!(euler > verlet, "Euler {euler:e}, Verlet {verlet:e}");
}

/// A 4 x 8 x 12 mm box (anisotropic: the NO_SQUISH path) thrown spinning
/// onto a floor without gravity, after `steps` steps of `integrator`.
fn box_on_floor(integrator: Integrator, steps: u64) -> dem_core::State {
    use dem_core::scene::{ParticleSource, Shape};
    let (a, b, c) = (0.002, 0.004, 0.006);
    let corners: Vec<[f64; 3]> = (0..8)
        .map(|k| {
            let s = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
            [s(1) * a, s(2) * b, s(4) * c]
        })
        .collect();
    let mut s = Setup::new(1e-6, material(0.5, 0.3));
    scheme(&mut s, integrator);
    s.walls.push(floor());
    s.particles.push(ParticleSource::Particle {
        shape: Shape::Hull {
            vertices: corners,
            convex: true,
        },
        material: "bead".into(),
        position: [0.0, 0.0, 0.0075],
        velocity: [0.1, 0.0, -0.5],
        angular_velocity: [3.0, 10.0, -2.0],
        orientation: [0.9, 0.3, -0.2, 0.25],
    });
    let mut b = s.backend();
    b.step(steps).unwrap();
    motion(&b)
}

#[test]
fn an_anisotropic_body_turns_alike_under_both_schemes() {
    // No gravity and no contact at the start: both schemes start on the same
    // leapfrog, and Verlet's two half spin kicks between drifts (the orientation
    // held) add up to Euler's one whole kick, so the tumbling box lands on its
    // corner and rebounds along the same path: positions and orientations agree
    // to rounding (~1e-16 a step over 4000 steps, amplified by the chaotic
    // corner contact at most a little). Velocities differ mid-contact only.
    let steps = 4000; // 4 ms: the corner meets the floor after about 1 ms
    let (v, e) = (
        box_on_floor(Integrator::VelocityVerlet, steps),
        box_on_floor(Integrator::SymplecticEuler, steps),
    );
    assert!(v.summary.contacts == 0, "the box has left the floor");
    for k in 0..3 {
        assert!(
            (v.positions[0][k] - e.positions[0][k]).abs() < 1e-12,
            "position {k}: {:e} vs {:e}",
            v.positions[0][k],
            e.positions[0][k]
        );
        assert!((v.velocities[0][k] - e.velocities[0][k]).abs() < 1e-9);
        assert!((v.angular_velocities[0][k] - e.angular_velocities[0][k]).abs() < 1e-7);
    }
    for k in 0..4 {
        assert!((v.orientations[0][k] - e.orientations[0][k]).abs() < 1e-12);
    }
    // The box did turn and bounce (the test is not of a body at rest).
    assert!(
        v.velocities[0][2] > 0.0,
        "rebounding: vz = {}",
        v.velocities[0][2]
    );
}
