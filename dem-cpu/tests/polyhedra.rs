//! Polyhedra against closed forms: restitution of a cube dropped flat, a cube
//! on an incline (sticking below the friction angle, sliding at
//! g (sin - mu cos) above), a dodecahedron settling to rest, a cube landing on
//! an edge, symmetric head-on face-face impacts, sphere-polyhedron impacts,
//! and free tumbling of an asymmetric body through the backend.
//!
//! Each runs with the separating-axis rule; the impacts also with parry3d
//! (the exact reference), which must give the same physics.

mod common;
use common::*;
use dem_core::physics::contact_law::TangentialModel;
use dem_core::scene::{ParticleSource, PlatonicSolid, PolyhedronContact, Shape};
use dem_core::Backend;
use nalgebra::{UnitQuaternion, Vector3};

const RULES: [PolyhedronContact; 2] = [PolyhedronContact::SeparatingAxis, PolyhedronContact::Exact];
/// Cube of edge 8 mm: circumradius a sqrt(3) / 2.
const EDGE: f64 = 0.008;
const G: f64 = 9.81;

fn cube_circumradius() -> f64 {
    EDGE * 3f64.sqrt() / 2.0
}

fn cube_mass() -> f64 {
    RHO * EDGE.powi(3)
}

fn quat(q: UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

fn identity() -> [f64; 4] {
    [1.0, 0.0, 0.0, 0.0]
}

fn cube(p: [f64; 3], v: [f64; 3], q: [f64; 4]) -> ParticleSource {
    platonic(PlatonicSolid::Cube, cube_circumradius(), p, v, q)
}

fn vec(a: [f64; 3]) -> Vector3<f64> {
    Vector3::from(a)
}

/// A state's orientation, (w, x, y, z).
fn orientation(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
}

#[test]
fn a_cube_dropped_flat_rebounds_with_the_restitution() {
    // As the sphere impacts (tests/impact.rs): ~500 steps per contact, no gravity, the
    // bottom face starting exactly on the floor. All four corners touch at once, so the
    // force acts at the face's centre: a one-degree-of-freedom spring-dashpot, restitution
    // e to the first-order bound 2 dt / t_c, and no spin at all.
    for rule in RULES {
        let (e, v0, dt) = (0.5, 0.5, 2e-7);
        let mut s = Setup::new(dt, material(e, 0.3));
        s.polyhedra = rule;
        s.walls.push(floor());
        s.particles
            .push(cube([0.0, 0.0, EDGE / 2.0], [0.0, 0.0, -v0], identity()));
        let closed = Impact::new(K, cube_mass(), e);
        let mut b = s.backend();
        b.step((2.0 * closed.contact_time() / dt) as u64).unwrap();
        let st = motion(&b);
        let restitution = st.velocities[0][2] / v0;
        let bound = 2.0 * dt / closed.contact_time();
        assert!(
            (restitution - e).abs() < bound * e,
            "{rule:?}: restitution {restitution} vs {e}"
        );
        let spin = vec(st.angular_velocities[0]).norm();
        let lateral = st.velocities[0][0].hypot(st.velocities[0][1]);
        assert!(
            spin < 1e-9 && lateral < 1e-12,
            "{rule:?}: spin {spin}, lateral {lateral}"
        );
    }
}

/// The cube's displacement along the slope and its final speed after `t` s on an
/// incline of `theta_deg`, released at rest at its static overlap.
fn cube_on_incline(theta_deg: f64, mu: f64, tangential: TangentialModel, t: f64) -> (f64, f64) {
    let th = theta_deg.to_radians();
    let dt = 1e-5;
    let mut s = Setup::new(dt, material(0.3, mu));
    s.gravity = [G * th.sin(), 0.0, -G * th.cos()];
    s.tangential = tangential;
    s.walls.push(floor());
    let static_overlap = cube_mass() * G * th.cos() / K;
    s.particles.push(cube(
        [0.0, 0.0, EDGE / 2.0 - static_overlap],
        [0.0; 3],
        identity(),
    ));
    let mut b = s.backend();
    b.step((t / dt) as u64).unwrap();
    let st = motion(&b);
    (st.positions[0][0], st.velocities[0][0])
}

#[test]
fn below_the_friction_angle_a_cube_on_an_incline_sticks() {
    // tan 10 deg = 0.18 < mu = 0.3. With a tangential spring (Cundall-Strack) the cube
    // holds: the spring stretches by m g sin(theta) / K_t ~ 4e-9 m and stays there. The
    // memoryless stick-slip law can only stop the contact's velocity each step, so it
    // creeps at about the velocity gravity adds in a step, g sin(theta) dt ~ 2e-5 m/s, a
    // known property of that law (docs/PHYSICS.md): bounded here at 1e-4 m/s.
    let spring = TangentialModel::CundallStrack {
        stiffness_ratio: 1.0,
        damping_ratio: 1.0,
    };
    let (x, v) = cube_on_incline(10.0, 0.3, spring, 0.5);
    assert!(
        x.abs() < 1e-7 && v.abs() < 1e-5,
        "Cundall-Strack: moved {x} m, speed {v}"
    );
    let (x, v) = cube_on_incline(10.0, 0.3, TangentialModel::StickSlip, 0.5);
    assert!(
        v.abs() < 1e-4 && x.abs() < 5e-5,
        "stick-slip: moved {x} m, speed {v}"
    );
}

#[test]
fn above_the_friction_angle_a_cube_slides_at_g_sin_minus_mu_cos() {
    // tan 30 deg = 0.58 > mu = 0.3: x = a t^2 / 2 with a = g (sin - mu cos). While
    // sliding the friction is exactly mu F_N; the start-up transient of the normal
    // spring (a few contact times, ~1e-3 s) shifts x by ~1e-3 relative.
    let th = 30f64.to_radians();
    let mu = 0.3;
    let a = G * (th.sin() - mu * th.cos());
    for tangential in [
        TangentialModel::StickSlip,
        TangentialModel::CundallStrack {
            stiffness_ratio: 1.0,
            damping_ratio: 1.0,
        },
    ] {
        let t = 0.2;
        let (x, v) = cube_on_incline(30.0, mu, tangential, t);
        assert!(
            (v - a * t).abs() < 2e-3 * a * t,
            "{tangential:?}: v = {v}, expected {}",
            a * t
        );
        assert!(
            (x - a * t * t / 2.0).abs() < 5e-3 * a * t * t / 2.0,
            "{tangential:?}: x = {x}, expected {}",
            a * t * t / 2.0
        );
    }
}

#[test]
fn a_dodecahedron_released_on_a_plane_settles_and_stays_at_rest() {
    // The lab particle (circumradius 4.95 mm, 1250 kg/m^3) dropped from 5 mm with a
    // random orientation onto the floor: it lands on a corner or an edge, tips onto a
    // face and must come to rest there. Energy bound: 1e-12 J is a speed of 7e-5 m/s,
    // far below anything a resting particle could have from a force point that wanders
    // (a force at one arbitrary corner of the face makes it rock and walk).
    let r = 4.95e-3;
    let dt = 1e-5;
    let mut m = material(0.4, 0.35);
    m.density = 1250.0;
    let mut s = Setup::new(dt, m);
    s.gravity = [0.0, 0.0, -G];
    s.walls.push(floor());
    let q = UnitQuaternion::from_euler_angles(0.4, 1.1, -0.3);
    s.particles.push(platonic(
        PlatonicSolid::Dodecahedron,
        r,
        [0.0, 0.0, r + 5e-3],
        [0.0; 3],
        quat(q),
    ));
    let mut b = s.backend();
    b.step(100_000).unwrap(); // 1 s
    let settled = motion(&b);
    assert!(
        settled.summary.kinetic_energy < 1e-12,
        "kinetic energy {} J after 1 s",
        settled.summary.kinetic_energy
    );
    b.step(100_000).unwrap();
    let later = motion(&b);
    let drift = (vec(later.positions[0]) - vec(settled.positions[0])).norm();
    let q0 = orientation(settled.orientations[0]);
    let q1 = orientation(later.orientations[0]);
    // One more second at rest: no creep, rocking or spin-up.
    assert!(drift < 1e-7, "moved {drift} m while at rest");
    assert!(
        q0.angle_to(&q1) < 1e-5,
        "turned {} rad while at rest",
        q0.angle_to(&q1)
    );
    // At rest on a face: the centroid at the inscribed radius (the static overlap aside).
    let inradius = r * 0.794_654_472_291_766; // r_in / r_c of the dodecahedron
    assert!(
        (later.positions[0][2] - inradius).abs() < 1e-6,
        "resting height {} vs inradius {inradius}",
        later.positions[0][2]
    );
}

#[test]
fn a_cube_landing_on_an_edge_turns_towards_its_centre_of_mass() {
    // The cube turned 35 deg about y (10 deg short of edge-down), falling onto one edge:
    // the floor pushes up at the edge, which lies at x > 0 of the centre
    // (turning +35 deg about y lowers the corner at +x), so the torque (r x F)_y =
    // -x_c F is negative: the cube rotates with w_y < 0, falling onto its nearer face.
    for rule in RULES {
        let dt = 1e-6;
        let mut s = Setup::new(dt, material(0.5, 0.3));
        s.polyhedra = rule;
        s.walls.push(floor());
        let q = UnitQuaternion::from_euler_angles(0.0, 35f64.to_radians(), 0.0);
        // Height of the lowest corner above the centre: the largest -z of the corners.
        let h = [-1.0, 1.0]
            .iter()
            .flat_map(|&x| [-1.0, 1.0].map(move |z| q * Vector3::new(x, 0.0, z) * EDGE / 2.0))
            .map(|c| -c.z)
            .fold(0.0, f64::max);
        s.particles
            .push(cube([0.0, 0.0, h], [0.0, 0.0, -0.3], quat(q)));
        let mut b = s.backend();
        b.step(2000).unwrap();
        let st = motion(&b);
        let w = vec(st.angular_velocities[0]);
        assert!(w.y < -1.0, "{rule:?}: w = {w}");
        assert!(w.x.abs() < 1e-9 * w.y.abs() && w.z.abs() < 1e-9 * w.y.abs());
    }
}

/// Two identical bodies, mirror images of each other through x = 0, moving at
/// +-v0 face to face; returns both states after the impact.
fn head_on(solid: PlatonicSolid, r: f64, rule: PolyhedronContact) -> (dem_core::State, f64) {
    let (e, v0, dt) = (0.5, 0.5, 2e-7);
    let mut s = Setup::new(dt, material(e, 0.3));
    s.polyhedra = rule;
    let shape = dem_core::model::shapes::resolve(
        &Shape::Platonic {
            solid,
            size: dem_core::scene::PolyhedronSize::Circumradius(r),
        },
        "test",
        std::path::Path::new("."),
    )
    .unwrap();
    let poly = &shape.polyhedron().unwrap().geometry;
    // Body a's first face turned to face +x, towards b.
    let q = UnitQuaternion::rotation_between(&poly.faces[0].normal, &Vector3::x()).unwrap();
    // The mirror of a centrally symmetric body through x = 0 is the body turned by pi about x.
    let mirror = UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0) * q;
    // Start touching: the face's distance from the centre along x.
    let half = poly.vertices.iter().map(|v| (q * v).x).fold(0.0, f64::max);
    s.particles.push(platonic(
        solid,
        r,
        [-half, 0.0, 0.0],
        [v0, 0.0, 0.0],
        quat(q),
    ));
    s.particles.push(platonic(
        solid,
        r,
        [half, 0.0, 0.0],
        [-v0, 0.0, 0.0],
        quat(mirror),
    ));
    let mass = RHO * shape.volume();
    let closed = Impact::new(K, mass / 2.0, e);
    let mut b = s.backend();
    b.step((2.0 * closed.contact_time() / dt) as u64).unwrap();
    (motion(&b), 2.0 * dt / closed.contact_time())
}

#[test]
fn head_on_face_face_impacts_of_identical_polyhedra_are_symmetric() {
    let cases = [
        (PlatonicSolid::Cube, cube_circumradius()),
        (PlatonicSolid::Dodecahedron, 4.95e-3),
    ];
    for (solid, r) in cases {
        // parry's manifolds hold at most 4 vertices of a face, so a pentagon loses a
        // corner and its patch is lopsided: the exact rule is checked on the cube only.
        let rules: &[PolyhedronContact] = if solid == PlatonicSolid::Cube {
            &RULES
        } else {
            &RULES[..1]
        };
        for &rule in rules {
            let (st, bound) = head_on(solid, r, rule);
            let (va, vb) = (vec(st.velocities[0]), vec(st.velocities[1]));
            let (wa, wb) = (vec(st.angular_velocities[0]), vec(st.angular_velocities[1]));
            // Mirror symmetry: equal and opposite x velocities, nothing sideways, no spin.
            assert!((va.x + vb.x).abs() < 1e-12, "{solid:?} {rule:?}: {va} {vb}");
            assert!(
                va.yz().norm() < 1e-10 && vb.yz().norm() < 1e-10,
                "{solid:?} {rule:?}: {va} {vb}"
            );
            assert!(
                wa.norm() < 1e-7 && wb.norm() < 1e-7,
                "{solid:?} {rule:?}: spin {wa} {wb}"
            );
            let restitution = (vb.x - va.x) / 1.0;
            assert!(
                (restitution - 0.5).abs() < bound * 0.5,
                "{solid:?} {rule:?}: restitution {restitution}"
            );
        }
    }
}

#[test]
fn a_sphere_hitting_a_cube_face_rebounds_as_two_spheres_would() {
    // Head-on, through the cube's centre: the same spring-dashpot with the pair's
    // effective mass, whichever of the two is body a (listed first).
    for sphere_first in [true, false] {
        for rule in RULES {
            let (e, v0, dt) = (0.5, 0.5, 2e-7);
            let mut s = Setup::new(dt, material(e, 0.3));
            s.polyhedra = rule;
            let ball = sphere([-R, 0.0, 0.0], [v0, 0.0, 0.0], [0.0; 3]);
            let block = cube([EDGE / 2.0, 0.0, 0.0], [0.0; 3], identity());
            s.particles = if sphere_first {
                vec![ball, block]
            } else {
                vec![block, ball]
            };
            let (ib, ic) = if sphere_first { (0, 1) } else { (1, 0) };
            let m_eff = mass() * cube_mass() / (mass() + cube_mass());
            let closed = Impact::new(K, m_eff, e);
            let mut b = s.backend();
            b.step((2.0 * closed.contact_time() / dt) as u64).unwrap();
            let st = motion(&b);
            let (vb, vc) = (st.velocities[ib][0], st.velocities[ic][0]);
            let momentum = mass() * vb + cube_mass() * vc;
            assert!((momentum - mass() * v0).abs() < 1e-12 * mass() * v0);
            let restitution = (vc - vb) / v0;
            let bound = 2.0 * dt / closed.contact_time();
            assert!(
                (restitution - e).abs() < bound * e,
                "{rule:?}, sphere first {sphere_first}: restitution {restitution}"
            );
        }
    }
}

#[test]
fn an_asymmetric_body_tumbles_freely_keeping_energy_and_angular_momentum() {
    // A 4 x 8 x 12 mm box as a hull, spun off its axes with no gravity and no walls:
    // the backend's kicks and drifts must conserve what free rotation conserves
    // (integrator.rs tests the splitting itself).
    let (a, b, c) = (0.002, 0.004, 0.006);
    let corners: Vec<[f64; 3]> = (0..8)
        .map(|k| {
            let s = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
            [s(1) * a, s(2) * b, s(4) * c]
        })
        .collect();
    let mut s = Setup::new(1e-5, material(0.5, 0.3));
    s.particles.push(ParticleSource::Particle {
        shape: Shape::Hull {
            vertices: corners,
            convex: true,
        },
        material: "bead".into(),
        position: [0.0; 3],
        velocity: [0.0; 3],
        angular_velocity: [3.0, 10.0, -2.0],
        orientation: quat(UnitQuaternion::from_euler_angles(0.2, 0.5, 0.9)),
    });
    let model = s.model();
    let inertia = model.particles[0].inertia;
    let mut backend = s.backend();
    let momentum = |st: &dem_core::State| {
        let q = orientation(st.orientations[0]);
        let w = q.inverse_transform_vector(&vec(st.angular_velocities[0]));
        q * w.component_mul(&inertia)
    };
    let st0 = motion(&backend);
    let (e0, l0) = (st0.summary.kinetic_energy, momentum(&st0));
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        backend.step(10_000).unwrap(); // 10 s in all, ~20 tumbling periods
        let st = motion(&backend);
        worst = worst.max((st.summary.kinetic_energy - e0).abs() / e0);
        // Kept to rounding: ~1e-16 a step, at worst linearly over 1e6 steps.
        let drift = (momentum(&st) - l0).norm() / l0.norm();
        assert!(drift < 1e-9, "angular momentum drifted by {drift}");
    }
    // Splitting error O((w dt)^2) = 1e-8, bounded.
    assert!(worst < 1e-5, "energy error {worst}");
}

#[test]
fn the_f32_path_follows_the_f64_reference_for_a_tumbling_cube_landing() {
    // The cube of the edge-landing test, in f32 and f64: the same rule in either
    // type (what the GPU shader will compute). The overlap is formed with
    // cancellation (positions ~6e-3 m carry f32 rounding ~4e-10 m against overlaps
    // ~1e-6 m: 4e-4 relative in each step's force), which over the ~150 steps of
    // the landing accumulates to a few 1e-3: bounded at 5e-3 of the spin and of the
    // impact speed.
    let dt = 1e-6;
    let mut s = Setup::new(dt, material(0.5, 0.3));
    s.walls.push(floor());
    let q = UnitQuaternion::from_euler_angles(0.1, 35f64.to_radians(), 0.0);
    s.particles
        .push(cube([0.0, 0.0, 0.0062], [0.0, 0.0, -0.3], quat(q)));
    let model = s.model();
    let options = dem_cpu::CpuOptions {
        threads: 1,
        ..Default::default()
    };
    let mut f64_run = dem_cpu::CpuBackend::<f64>::new(&model, options).unwrap();
    let mut f32_run = dem_cpu::CpuBackend::<f32>::new(&model, options).unwrap();
    f64_run.step(3000).unwrap();
    f32_run.step(3000).unwrap();
    let (a, b) = (motion(&f64_run), motion(&f32_run));
    assert!(
        a.summary.contacts > 0 || vec(a.angular_velocities[0]).norm() > 1.0,
        "it landed"
    );
    let dv = (vec(a.velocities[0]) - vec(b.velocities[0])).norm();
    let dw = (vec(a.angular_velocities[0]) - vec(b.angular_velocities[0])).norm();
    let w = vec(a.angular_velocities[0]).norm();
    assert!(dv < 5e-3 * 0.3, "velocity differs by {dv}");
    assert!(dw < 5e-3 * w, "spin differs by {dw} of {w}");
}
