//! The GPU backend against the CPU reference in f32 (`CpuBackend<f32>`, which
//! computes what the shaders compute): the same scene stepped on both, and the
//! same state loaded into both. Differences come only from the order of
//! floating-point operations (the gather's partner order, quaternion formulas,
//! fused multiply-adds on real GPUs), so the tolerances are multiples of f32
//! rounding, grown by the steps taken; each test says how.

use dem_core::{Backend, Fields, Model, Start, State};
use dem_cpu::{CpuBackend, CpuOptions};
use dem_gpu::device::Gpu;
use dem_gpu::GpuBackend;

const EPS: f64 = f32::EPSILON as f64;

fn both(scene: &str) -> Option<(Model, GpuBackend, CpuBackend<f32>)> {
    let gpu = Gpu::for_tests()?;
    let model = Model::parse(scene, "test scene").expect("test scene parses");
    let g = GpuBackend::new(&model, gpu).expect("GPU backend starts");
    let c = CpuBackend::<f32>::new(&model, CpuOptions::default()).expect("CPU backend starts");
    Some((model, g, c))
}

fn by_id(s: &State) -> Vec<usize> {
    let mut order: Vec<usize> = (0..s.ids.len()).collect();
    order.sort_by_key(|&k| s.ids[k]);
    order
}

/// Largest |a - b| over matching particles of one array of two states.
fn max_diff(a: &State, b: &State, pick: fn(&State) -> &Vec<[f64; 3]>) -> f64 {
    let (oa, ob) = (by_id(a), by_id(b));
    assert_eq!(oa.len(), ob.len(), "particle counts differ");
    oa.iter()
        .zip(&ob)
        .map(|(&i, &j)| {
            assert_eq!(a.ids[i], b.ids[j]);
            let (u, v) = (pick(a)[i], pick(b)[j]);
            (0..3).map(|c| (u[c] - v[c]).abs()).fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

const BEADS: &str = r#"
    materials: [Material(name: "bead", density: 1600, restitution: 0.45, friction: 0.3,
        wall_friction: 0.3, stiffness: Normal(3.2e5), rolling_friction: 0.01)],"#;

#[test]
fn a_head_on_impact_matches_the_cpu_and_the_restitution() {
    // Two beads at 0.5 m/s each, e = 0.45, no gravity: 2000 steps of 2e-7 s
    // cover the 84 us contact. Velocities before and after are O(1 m/s) and the
    // contact spans ~420 steps, so the two backends agree to ~1e-5 m/s
    // (rounding of the overlap, ~eps |x| / delta ~ 1e-4 relative at the
    // smallest overlaps, integrated over the contact).
    let scene = format!(
        r#"Scene(name: "impact", gravity: (0, 0, 0), time_step: 2e-7, end_time: 1, {BEADS}
        particles: [
            Particle(shape: Sphere(radius: 0.004), material: "bead", position: (-0.0041, 0, 0), velocity: (0.5, 0, 0)),
            Particle(shape: Sphere(radius: 0.004), material: "bead", position: (0.0041, 0, 0), velocity: (-0.5, 0, 0)),
        ])"#
    );
    let Some((_, mut g, mut c)) = both(&scene) else {
        return;
    };
    g.step(2000).unwrap();
    c.step(2000).unwrap();
    let f = Fields::ALL;
    let (sg, sc) = (g.query(f), c.query(f));
    let dv = max_diff(&sg, &sc, |s| &s.velocities);
    let dx = max_diff(&sg, &sc, |s| &s.positions);
    assert!(dv < 1e-5, "velocities differ by {dv:e} m/s");
    assert!(dx < 1e-9, "positions differ by {dx:e} m");
    let v = sg.velocities[by_id(&sg)[0]][0];
    assert!(
        (v + 0.45 * 0.5).abs() < 0.01 * 0.5,
        "rebound {v} m/s, e = 0.45 expects -0.225"
    );
    assert_eq!(sg.summary.contacts, 0, "the beads have parted");
}

#[test]
fn a_spinning_bead_on_walls_and_a_gate_matches_the_cpu() {
    // A bead thrown with spin onto a square polygon floor, sliding into a
    // plane side wall; rolling resistance on. 20,000 steps of 1e-5 s = 0.2 s.
    // Chaos is absent (one particle), so differences stay at rounding grown
    // linearly: ~1e4 steps x eps x |v| ~ 1e-3 x 1 m/s: asserted below 2e-4 m/s
    // for velocities and 2e-5 m for positions (measured: far less).
    let scene = format!(
        r#"Scene(name: "bead", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1, {BEADS}
        contact: (tangential: StickSlip, rolling_resistance: true),
        particles: [
            Particle(shape: Sphere(radius: 0.004), material: "bead", position: (0, 0, 0.006),
                velocity: (0.3, 0.1, 0), angular_velocity: (0, 0, 40)),
        ],
        walls: [
            (name: "floor", shape: Polygon(vertices: [(-0.1, -0.1, 0), (0.1, -0.1, 0), (0.1, 0.1, 0), (-0.1, 0.1, 0)])),
            (name: "side", shape: Plane(point: (0.03, 0, 0), normal: (-1, 0, 0))),
            (name: "gate", shape: Plane(point: (0, 0.1, 0), normal: (0, -1, 0)), removed_at: Some(0.05)),
        ])"#
    );
    let Some((_, mut g, mut c)) = both(&scene) else {
        return;
    };
    for _ in 0..10 {
        g.step(2000).unwrap();
        c.step(2000).unwrap();
        let (sg, sc) = (g.query(Fields::ALL), c.query(Fields::ALL));
        let dv = max_diff(&sg, &sc, |s| &s.velocities);
        let dx = max_diff(&sg, &sc, |s| &s.positions);
        let dw = max_diff(&sg, &sc, |s| &s.angular_velocities);
        assert!(
            dv < 2e-4 && dx < 2e-5 && dw < 0.1,
            "at t = {}: dv {dv:e}, dx {dx:e}, dw {dw:e}",
            sg.summary.time
        );
        assert_eq!(
            sg.summary.contacts, sc.summary.contacts,
            "at t = {}",
            sg.summary.time
        );
    }
}

/// A box of `n` beads poured at random, with a gate and a sink below.
fn pile(n: usize, tangential: &str) -> String {
    format!(
        r#"Scene(name: "pile", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1, {BEADS}
        contact: (tangential: {tangential}, rolling_resistance: true),
        particles: [Random(count: {n}, shape: Sphere(radius: 0.004), material: "bead",
            region: (min: (-0.05, -0.05, 0.005), max: (0.05, 0.05, 0.15)), seed: 3)],
        walls: [
            (name: "left", shape: Plane(point: (-0.055, 0, 0), normal: (1, 0, 0))),
            (name: "right", shape: Plane(point: (0.055, 0, 0), normal: (-1, 0, 0))),
            (name: "front", shape: Polygon(vertices: [(-0.06, -0.055, -0.1), (0.06, -0.055, -0.1), (0.06, -0.055, 0.2), (-0.06, -0.055, 0.2)])),
            (name: "back", shape: Polygon(vertices: [(-0.06, 0.055, 0.2), (0.06, 0.055, 0.2), (0.06, 0.055, -0.1), (-0.06, 0.055, -0.1)])),
            (name: "floor", shape: Polygon(vertices: [(-0.06, -0.06, 0), (0, -0.06, 0), (0, 0.06, 0), (-0.06, 0.06, 0)])),
            (name: "gate", shape: Polygon(vertices: [(0, -0.06, 0), (0.06, -0.06, 0), (0.06, 0.06, 0), (0, 0.06, 0)]), removed_at: Some(0.1)),
        ],
        sinks: [(point: (0, 0, -0.05), normal: (0, 0, 1))])"#
    )
}

/// Per-particle force error on identical states, relative to the particle's weight.
fn force_errors(
    model: &Model,
    state: &State,
    g: &mut GpuBackend,
    c: &mut CpuBackend<f32>,
) -> (f64, f64) {
    g.reset(Start::Motion(model, state)).unwrap();
    c.reset(Start::Motion(model, state)).unwrap();
    let f = Fields::ALL;
    let (sg, sc) = (g.query(f), c.query(f));
    assert_eq!(
        sg.summary.contacts, sc.summary.contacts,
        "contact counts differ"
    );
    let weight = model.particles[0].mass * 9.81;
    let df = max_diff(&sg, &sc, |s| &s.forces) / weight;
    let dt = max_diff(&sg, &sc, |s| &s.torques) / (weight * 0.004);
    (df, dt)
}

/// The force error one contact may have, relative to the weight `weight`: the
/// two backends transform vertices with different formulas (nalgebra's
/// rotation matrix, WGSL's quaternion), so a depth differs by about 2 eps |x|
/// from the world coordinates (|x| up to `extent`) plus the rule's own few eps L
/// (tests/polyhedron_kernels.rs measured up to 9 eps L; 8 taken), and the
/// force by K_n times that. This is f32's resolution of a contact, not a
/// tolerance chosen to pass: at |x| = 0.1 m it is 2.4e-8 m, more than a
/// resting dodecahedron's overlap m g / K_n = 1.6e-8 m.
fn contact_bound(extent: f64, size: f64, weight: f64) -> f64 {
    3.2e5 * (2.0 * EPS * extent + 8.0 * EPS * size) / weight
}

/// The median over particles of the force error, relative to the weight.
fn median_force_error(model: &Model, g: &GpuBackend, c: &CpuBackend<f32>) -> f64 {
    let (sg, sc) = (g.query(Fields::ALL), c.query(Fields::ALL));
    let (og, oc) = (by_id(&sg), by_id(&sc));
    let mut e: Vec<f64> = og
        .iter()
        .zip(&oc)
        .map(|(&i, &j)| {
            let (u, v) = (sg.forces[i], sc.forces[j]);
            (0..3).map(|k| (u[k] - v[k]).abs()).fold(0.0, f64::max)
        })
        .collect();
    e.sort_by(f64::total_cmp);
    e[e.len() / 2] / (model.particles[0].mass * 9.81)
}

#[test]
fn a_poured_pile_gives_the_cpus_forces_and_discharges() {
    // 1500 beads (the grid's prefix sum spans several blocks). Forces on the
    // same state: a bead in a pile carries contact forces up to ~30 m g with
    // overlaps down to ~1e-6 m, whose f32 rounding (eps x 0.1 m / 1e-6 m ~ 1e-2
    // relative for the smallest, less for the load-bearing ones) sets the
    // bound: 0.05 m g on forces, 0.05 m g r on torques.
    let Some((model, mut g, mut c)) = both(&pile(1500, "StickSlip")) else {
        return;
    };
    // Through the fill (0.1 s) and the opening of the gate to the first discharges.
    c.step(15_000).unwrap();
    let mid = c.query(Fields::MOTION);
    let (df, dt) = force_errors(&model, &mid, &mut g, &mut c);
    assert!(
        df < 0.05 && dt < 0.05,
        "forces differ by {df:e} m g, torques by {dt:e} m g r"
    );
    // From that state both run on and discharge through the gate (chaotic, so
    // compared in bulk: the count after 0.1 s more within 15 % of each other).
    g.step(10_000).unwrap();
    c.step(10_000).unwrap();
    let (ng, nc) = (g.discharges().len(), c.discharges().len());
    assert!(nc > 50, "the CPU discharged {nc}");
    let rel = (ng as f64 - nc as f64).abs() / nc as f64;
    assert!(rel < 0.15, "discharged: gpu {ng}, cpu {nc}");
    let s = g.query(Fields::NONE).summary;
    assert_eq!(s.particles + s.discharged_count, 1500);
    let times: Vec<f64> = g.discharges().iter().map(|d| d.time).collect();
    assert!(
        times.windows(2).all(|w| w[0] <= w[1]) && times[0] >= 0.1,
        "log in time order after the gate"
    );
}

#[test]
fn springs_with_history_match_the_cpu() {
    // Cundall-Strack: each particle keeps its contacts' springs on the device.
    // Same bound as the stick-slip pile (the spring adds v_t dt per step, rounded alike).
    let Some((model, mut g, mut c)) = both(&pile(
        300,
        "CundallStrack(stiffness_ratio: 0.2857, damping_ratio: 0.5)",
    )) else {
        return;
    };
    c.step(8_000).unwrap();
    let state = c.query(Fields::MOTION);
    let (df, dt) = force_errors(&model, &state, &mut g, &mut c);
    assert!(
        df < 0.05 && dt < 0.05,
        "forces differ by {df:e} m g, torques by {dt:e} m g r"
    );
    // Springs build up over steps from the same state: 200 steps later both
    // still agree to the same bound (the pile is near rest, so not chaotic yet).
    g.step(200).unwrap();
    c.step(200).unwrap();
    let (sg, sc) = (g.query(Fields::ALL), c.query(Fields::ALL));
    let dv = max_diff(&sg, &sc, |s| &s.velocities);
    assert!(dv < 1e-3, "velocities parted by {dv:e} m/s in 200 steps");
}

#[test]
fn runaway_overlap_stops_the_run_with_the_cpus_message() {
    // Stiffness so low that a falling bead sinks past 10 % of its radius.
    let scene = r#"Scene(name: "soft", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1,
        materials: [Material(name: "bead", density: 1600, restitution: 0.5, friction: 0.3,
            wall_friction: 0.3, stiffness: Normal(20))],
        limits: (max_overlap: 0.1),
        particles: [Particle(shape: Sphere(radius: 0.004), material: "bead", position: (0, 0, 0.0041), velocity: (0, 0, -0.5))],
        walls: [(name: "floor", shape: Plane(point: (0, 0, 0), normal: (0, 0, 1)))])"#;
    let Some((_, mut g, mut c)) = both(scene) else {
        return;
    };
    let eg = g.step(20_000).unwrap_err();
    let ec = c.step(20_000).unwrap_err();
    assert_eq!(eg.step, ec.step, "stopped at different steps: {eg} / {ec}");
    assert!(
        eg.problem.contains("particle 0 and wall") && eg.problem.contains("floor"),
        "{eg}"
    );
    assert_eq!(eg.fix, ec.fix);
    // The state is kept as it was at the failing step.
    let s = g.query(Fields::MOTION);
    assert_eq!(s.summary.steps, eg.step);
    assert!(s.positions[0][2].is_finite());
}

#[test]
fn an_empty_scene_and_a_saved_state_round_trip() {
    let scene = format!(
        r#"Scene(name: "drop", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1, {BEADS}
        particles: [Particle(shape: Sphere(radius: 0.004), material: "bead", position: (0, 0, 0.1))])"#
    );
    let Some((model, mut g, _)) = both(&scene) else {
        return;
    };
    g.step(1000).unwrap();
    let saved = g.query(Fields::MOTION);
    g.step(1000).unwrap();
    let later = g.query(Fields::MOTION);
    g.reset(Start::Motion(&model, &saved)).unwrap();
    assert_eq!(g.query(Fields::NONE).summary.steps, 1000);
    g.step(1000).unwrap();
    let again = g.query(Fields::MOTION);
    assert_eq!(
        again.positions, later.positions,
        "a restart repeats the run to the bit"
    );
    // Free fall: z = 0.1 - g t^2 / 2 at t = 0.02 s, to f32 rounding of 0.1 m over 2000 steps.
    let z = later.positions[0][2];
    assert!(
        (z - (0.1 - 0.5 * 9.81 * 0.02f64.powi(2))).abs() < 2000.0 * EPS * 0.1,
        "z = {z}"
    );
}

const DODECAHEDRON: &str = "Platonic(solid: Dodecahedron, size: Circumradius(0.00495))";

#[test]
fn a_tumbling_cube_and_a_dodecahedron_land_as_on_the_cpu() {
    // One body each, thrown spinning onto a floor polygon and a plane wall:
    // face, edge and vertex contacts, the patch torque and the anisotropic-free
    // rotation path. Not chaotic (no collisions between them), but an impact
    // on a vertex amplifies rounding: an overlap differing by eps |x| ~ 1e-9 m
    // changes the force by K_n 1e-9 = 3e-4 N over a ~1e-4 s impact, ~3e-5 m/s
    // per impact on a 1 g body, and the impacts repeat as the body rocks from
    // vertex to vertex. Bounds 5e-4 m/s, 1e-5 m, 0.2 rad/s (of ~50); measured
    // after the first landing: 1.0e-4 m/s, 6e-8 m, 0.035 rad/s.
    let scene = format!(
        r#"Scene(name: "land", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1, {BEADS}
        particles: [
            Particle(shape: Platonic(solid: Cube, size: Circumradius(0.005)), material: "bead",
                position: (-0.02, 0, 0.008), velocity: (0.2, 0, -0.3), angular_velocity: (30, 50, 10),
                orientation: (0.9, 0.3, 0.2, 0.1)),
            Particle(shape: {DODECAHEDRON}, material: "bead",
                position: (0.02, 0, 0.007), velocity: (-0.1, 0.1, -0.2), angular_velocity: (-20, 10, 40),
                orientation: (0.8, -0.2, 0.5, 0.26)),
        ],
        walls: [
            (name: "floor", shape: Polygon(vertices: [(-0.1, -0.1, 0), (0.1, -0.1, 0), (0.1, 0.1, 0), (-0.1, 0.1, 0)])),
            (name: "side", shape: Plane(point: (0.05, 0, 0), normal: (-1, 0, 0))),
        ])"#
    );
    let Some((model, mut g, mut c)) = both(&scene) else {
        return;
    };
    // The first landing, stepped on both.
    g.step(1000).unwrap();
    c.step(1000).unwrap();
    let (sg, sc) = (g.query(Fields::ALL), c.query(Fields::ALL));
    let dv = max_diff(&sg, &sc, |s| &s.velocities);
    let dx = max_diff(&sg, &sc, |s| &s.positions);
    let dw = max_diff(&sg, &sc, |s| &s.angular_velocities);
    assert!(
        dv < 5e-4 && dx < 1e-5 && dw < 0.2,
        "dv {dv:e}, dx {dx:e}, dw {dw:e}"
    );
    // Then the rocking from vertex to edge to face, where rounding differences
    // compound from impact to impact: the forces on the CPU's states instead.
    // Snapshots taken while a body touches (the bodies bounce: most of the time
    // they fly), for 0.1 s.
    let mut touching = 0;
    for _ in 0..180 {
        c.step(50).unwrap();
        if c.query(Fields::NONE).summary.contacts == 0 {
            continue;
        }
        let state = c.query(Fields::MOTION);
        let (df, dt) = force_errors(&model, &state, &mut g, &mut c);
        // Two contacts at most (floor and side), on the cube (the first particle);
        // torque levers are within the circumradius, taken as the 4 mm of the unit.
        let bound = 2.0 * contact_bound(0.06, 0.005, model.particles[0].mass * 9.81);
        assert!(
            df < bound && dt < 1.25 * bound,
            "at t = {}: forces differ by {df:e} m g, torques by {dt:e} m g r (bound {bound:e})",
            state.summary.time
        );
        touching += 1;
        if touching == 6 {
            break;
        }
    }
    assert!(touching == 6, "only {touching} snapshots in contact");
}

#[test]
fn a_pile_of_dodecahedra_and_spheres_gives_the_cpus_forces() {
    // 60 dodecahedra and 60 spheres poured into a box: polyhedron-polyhedron,
    // polyhedron-sphere and sphere-sphere pairs and both wall paths. Forces on
    // the same state, bounded by `contact_bound` per contact: the worst
    // particle has up to ~6 contacts; the median particle's error stays within
    // one contact's bound.
    let scene = format!(
        r#"Scene(name: "mixed", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1, {BEADS}
        particles: [
            Random(count: 60, shape: {DODECAHEDRON}, material: "bead",
                region: (min: (-0.02, -0.02, 0.006), max: (0.02, 0.02, 0.1)), seed: 5),
            Random(count: 60, shape: Sphere(radius: 0.004), material: "bead",
                region: (min: (-0.02, -0.02, 0.11), max: (0.02, 0.02, 0.16)), seed: 6),
        ],
        walls: [
            (name: "floor", shape: Polygon(vertices: [(-0.03, -0.03, 0), (0.03, -0.03, 0), (0.03, 0.03, 0), (-0.03, 0.03, 0)])),
            (name: "left", shape: Plane(point: (-0.025, 0, 0), normal: (1, 0, 0))),
            (name: "right", shape: Plane(point: (0.025, 0, 0), normal: (-1, 0, 0))),
            (name: "front", shape: Plane(point: (0, -0.025, 0), normal: (0, 1, 0))),
            (name: "back", shape: Plane(point: (0, 0.025, 0), normal: (0, -1, 0))),
        ])"#
    );
    let Some((model, mut g, mut c)) = both(&scene) else {
        return;
    };
    c.step(20_000).unwrap();
    let state = c.query(Fields::MOTION);
    let contacts = c.query(Fields::NONE).summary.contacts;
    assert!(contacts > 60, "the pile has formed: {contacts} contacts");
    let (df, dt) = force_errors(&model, &state, &mut g, &mut c);
    let median = median_force_error(&model, &g, &c);
    let bound = contact_bound(0.16, 0.0099, model.particles[0].mass * 9.81);
    eprintln!("pile: max {df:e}, median {median:e} m g; one contact's bound {bound:e} m g");
    assert!(
        df < 6.0 * bound && dt < 6.0 * bound,
        "forces differ by {df:e} m g, torques by {dt:e} m g r"
    );
    assert!(median < bound, "median force error {median:e} m g");
    // And the GPU steps it on without failing, its energy bounded.
    g.step(400).unwrap();
}

#[test]
fn symplectic_euler_runs_on_the_gpu_as_on_the_cpu() {
    // The head-on impact of the first test under symplectic Euler, then a fall
    // onto a floor: the same leapfrog on both backends, so the same tolerances
    // (rounding of the overlap integrated over the ~420-step contact).
    let scene = format!(
        r#"Scene(name: "impact", gravity: (0, 0, -9.81), time_step: 2e-7, end_time: 1,
        integrator: SymplecticEuler, {BEADS}
        particles: [
            Particle(shape: Sphere(radius: 0.004), material: "bead", position: (-0.0041, 0, 0.01), velocity: (0.5, 0, 0)),
            Particle(shape: Sphere(radius: 0.004), material: "bead", position: (0.0041, 0, 0.01), velocity: (-0.5, 0, 0)),
        ],
        walls: [(shape: Plane(point: (0, 0, 0), normal: (0, 0, 1)))])"#
    );
    let Some((model, mut g, mut c)) = both(&scene) else {
        return;
    };
    assert_eq!(
        model.integrator,
        dem_core::scene::Integrator::SymplecticEuler
    );
    // The same scene under Verlet: mid-contact its reported velocities differ
    // from Euler's by a dt / 2, ~2e4 m/s^2 x 1e-7 s = 2e-3 m/s (the test fails
    // if the GPU ignored the field).
    let verlet_model = Model {
        integrator: dem_core::scene::Integrator::VelocityVerlet,
        ..model.clone()
    };
    let mut verlet = CpuBackend::<f32>::new(&verlet_model, CpuOptions::default()).unwrap();
    let f = Fields::ALL;
    // 1200 steps: the beads touch after ~1000 and are in the middle of their contact.
    for (steps, in_contact) in [(1200, true), (800, false)] {
        g.step(steps).unwrap();
        c.step(steps).unwrap();
        verlet.step(steps).unwrap();
        let (sg, sc) = (g.query(f), c.query(f));
        assert_eq!(sg.summary.contacts > 0, in_contact);
        let dv = max_diff(&sg, &sc, |s| &s.velocities);
        let dx = max_diff(&sg, &sc, |s| &s.positions);
        assert!(dv < 1e-5, "velocities differ by {dv:e} m/s");
        assert!(dx < 1e-9, "positions differ by {dx:e} m");
        if in_contact {
            let dv_verlet = max_diff(&sg, &verlet.query(f), |s| &s.velocities);
            assert!(
                dv_verlet > 5e-4,
                "Euler and Verlet differ by {dv_verlet:e} m/s only"
            );
        }
    }
    let sg = g.query(f);
    let v = sg.velocities[by_id(&sg)[0]][0];
    assert!(
        (v + 0.45 * 0.5).abs() < 0.01 * 0.5,
        "rebound {v} m/s, e = 0.45 expects -0.225"
    );
}

/// A frictionless bead thrown at 1 m/s off a floor polygon 0.1 m wide
/// (dem-cpu/tests/guards.rs): it leaves the domain at x = 0.076 m.
fn thrown(on_breach: &str) -> String {
    format!(
        r#"Scene(name: "thrown", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1,
        materials: [Material(name: "bead", density: 1600, restitution: 0.4, friction: 0,
            wall_friction: 0, stiffness: Normal(3.2e5))],
        particles: [Particle(shape: Sphere(radius: 0.004), material: "bead",
            position: (0, 0, 0.00401), velocity: (1, 0, 0))],
        walls: [(name: "floor", shape: Polygon(vertices: [(-0.05, -0.05, 0), (0.05, -0.05, 0),
            (0.05, 0.05, 0), (-0.05, 0.05, 0)]))],
        limits: (on_breach: {on_breach}))"#
    )
}

#[test]
fn a_particle_leaving_the_domain_stops_both_backends_at_the_same_step() {
    let Some((_, mut g, mut c)) = both(&thrown("Stop")) else {
        return;
    };
    let eg = g.step(20_000).unwrap_err();
    let ec = c.step(20_000).unwrap_err();
    // Free flight in f32 on both: the same crossing step.
    assert_eq!(eg.step, ec.step, "{eg} / {ec}");
    let head = "particle 0 left the domain on the +x side";
    assert!(
        eg.problem.starts_with(head) && ec.problem.starts_with(head),
        "{eg} / {ec}"
    );
    assert_eq!(eg.fix, ec.fix);
}

#[test]
fn in_warn_mode_both_backends_go_on_with_one_warning() {
    let Some((_, mut g, mut c)) = both(&thrown("Warn")) else {
        return;
    };
    g.step(20_000).unwrap();
    c.step(20_000).unwrap();
    let (wg, wc) = (g.warnings(), c.warnings());
    assert_eq!(wg.len(), 1, "{wg:?}");
    assert_eq!(wc.len(), 1, "{wc:?}");
    assert_eq!((wg[0].guard, wg[0].step), (wc[0].guard, wc[0].step));
}

#[test]
fn a_restored_particle_too_fast_trips_the_speed_guard_on_both() {
    // A bead at rest on a floor polygon: its bound is about 2 m/s
    // (dem-cpu/tests/guards.rs); a saved state says 10 m/s upwards.
    let scene = format!(
        r#"Scene(name: "rest", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1, {BEADS}
        particles: [Particle(shape: Sphere(radius: 0.004), material: "bead", position: (0, 0, 0.004))],
        walls: [(name: "floor", shape: Polygon(vertices: [(-0.05, -0.05, 0), (0.05, -0.05, 0),
            (0.05, 0.05, 0), (-0.05, 0.05, 0)]))])"#
    );
    let Some((model, mut g, mut c)) = both(&scene) else {
        return;
    };
    let mut saved = c.query(Fields::MOTION);
    saved.velocities[0] = [0.0, 0.0, 10.0];
    g.reset(Start::Motion(&model, &saved)).unwrap();
    c.reset(Start::Motion(&model, &saved)).unwrap();
    let (eg, ec) = (g.step(5).unwrap_err(), c.step(5).unwrap_err());
    assert_eq!(eg.step, 1, "{eg}");
    assert_eq!(ec.step, 1, "{ec}");
    assert!(eg.problem.starts_with("particle 0 moves at"), "{eg}");
    assert_eq!(eg.fix, ec.fix);
}

/// `n` points on a sphere of radius `radius` about the origin (a Fibonacci
/// lattice: evenly spread, none twice).
fn around(n: usize, radius: f64) -> Vec<[f64; 3]> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|k| {
            let z = 1.0 - (2.0 * k as f64 + 1.0) / n as f64;
            let s = (1.0 - z * z).sqrt();
            let phi = golden * k as f64;
            [radius * s * phi.cos(), radius * s * phi.sin(), radius * z]
        })
        .collect()
}

#[test]
fn a_particle_with_more_partners_than_one_batch_gathers_them_all() {
    // The force gather collects the partners within reach in batches of 16
    // (forces.wgsl, GATHER_BATCH) before evaluating them: 40 beads of radius
    // 2 mm pressed 0.1 mm into a large bead (two batches and a half), and 24
    // of 1.5 mm into a dodecahedron (all within its bounding sphere, only some
    // touching). The
    // contact counts must be the CPU's exactly (a dropped or doubled partner
    // changes them), the forces agree to f32 rounding: each contact force is
    // K_n 1e-4 m ~ 32 N, rounded like its overlap, eps |x| / 1e-4 m with
    // |x| ~ 0.03 m (4e-5 relative, 1.3e-3 N), at most n of them on the
    // centre, against the weight of particle 0 (a bead, 5.3e-4 N for 2 mm):
    // about n x 2.5 m g. A missing contact is 32 N, 6e4 m g.
    for (centre, reach, n, r) in [
        ("Sphere(radius: 0.02)", 0.02, 40, 0.002),
        (DODECAHEDRON, 0.00495, 24, 0.0015),
    ] {
        let press = 1e-4;
        let beads: Vec<String> = around(n, reach + r + 1e-4)
            .iter()
            .map(|p| {
                format!(
                    r#"Particle(shape: Sphere(radius: {r}), material: "bead", position: ({}, {}, {}))"#,
                    p[0], p[1], p[2]
                )
            })
            .collect();
        let scene = format!(
            r#"Scene(name: "crowd", gravity: (0, 0, 0), time_step: 1e-6, end_time: 1, {BEADS}
            particles: [{}, Particle(shape: {centre}, material: "bead", position: (0, 0, 0))])"#,
            beads.join(", ")
        );
        let Some((model, mut g, mut c)) = both(&scene) else {
            return;
        };
        let mut state = c.query(Fields::MOTION);
        let inward = around(n, reach + r - press);
        for (k, &id) in state.ids.iter().enumerate() {
            if (id as usize) < n {
                state.positions[k] = inward[id as usize];
            }
        }
        let (df, dt) = force_errors(&model, &state, &mut g, &mut c);
        let contacts = c.query(Fields::NONE).summary.contacts;
        let bound = n as f64 * 1.3e-3 / (model.particles[0].mass * 9.81);
        eprintln!(
            "{centre}: {contacts} contacts, forces {df:e} m g, torques {dt:e} (bound {bound:e})"
        );
        // Every bead touches the large bead; on the dodecahedron only those
        // near its vertices do (its faces are 1 mm inside the bounding sphere).
        if reach > 0.01 {
            assert_eq!(contacts, n, "{centre}: {contacts} contacts");
        } else {
            assert!(contacts > 0, "{centre}: no contact");
        }
        // Each particle's count (State::contact_counts), the GPU's from its
        // gather, the CPU's found again at the query: the same numbers; the
        // centre (id n) is in every contact, each bead in one or none.
        let counts = |b: &dyn Backend| {
            let s = b.query(Fields {
                contacts: true,
                ..Fields::NONE
            });
            by_id(&s)
                .iter()
                .map(|&k| s.contact_counts[k])
                .collect::<Vec<u32>>()
        };
        let (on_gpu, on_cpu) = (counts(&g), counts(&c));
        assert_eq!(on_gpu, on_cpu, "{centre}: contact counts");
        assert_eq!(on_cpu[n] as usize, contacts, "{centre}: the centre's count");
        assert!(on_cpu[..n].iter().all(|&k| k <= 1), "{centre}: {on_cpu:?}");
        assert_eq!(on_cpu[..n].iter().sum::<u32>() as usize, contacts);
        assert!(
            df < bound && dt < bound,
            "{centre}: forces differ by {df:e} m g, torques by {dt:e} m g r"
        );
    }
}

/// Two beads of different materials fall on a steel floor (a wall material):
/// each meets it with its own mixed law (wall_law in walls.wgsl, the twin of
/// dem-core's wall_law_index), as on the CPU, and leaves at the mixed
/// restitution, (0.9 + 0.5)/2 = 0.7 for the first and (0.3 + 0.5)/2 = 0.4 for
/// the second. The beads start 0.1 mm above the floor at 1 m/s, gravity off;
/// the contact (about 80 us) spans 400 steps, so the backends agree to 1e-5
/// m/s as in the head-on impact above, and e is met within 1e-3 (the f64
/// reference's own rebounds, 0.69994 and 0.40019 m/s, are off by the 400-step
/// contact's discretisation, 2e-4 at most; the beads lie within V/2 of the
/// origin, where a voxel position is a plain f32).
#[test]
fn a_wall_material_mixes_with_each_particle_material_as_on_the_cpu() {
    let scene = r#"Scene(name: "wall-material", gravity: (0, 0, 0), time_step: 2e-7, end_time: 1,
        materials: [
            Material(name: "bead", density: 1600, restitution: 0.9, friction: 0.3,
                wall_friction: 0.3, stiffness: Normal(3.2e5)),
            Material(name: "glass", density: 2500, restitution: 0.3, friction: 0.3,
                wall_friction: 0.3, stiffness: Normal(5e5)),
            Material(name: "steel", density: 7800, restitution: 0.5, friction: 0.3,
                wall_friction: 0.3, stiffness: Normal(1e6)),
        ],
        particles: [
            Particle(shape: Sphere(radius: 0.004), material: "bead", position: (-0.01, 0, 0.0041), velocity: (0, 0, -1)),
            Particle(shape: Sphere(radius: 0.004), material: "glass", position: (0.01, 0, 0.0041), velocity: (0, 0, -1)),
        ],
        walls: [(shape: Plane(point: (0, 0, 0), normal: (0, 0, 1)), material: Some("steel"))])"#;
    let Some((_, mut g, mut c)) = both(scene) else {
        return;
    };
    g.step(2000).unwrap();
    c.step(2000).unwrap();
    let (sg, sc) = (g.query(Fields::ALL), c.query(Fields::ALL));
    let dv = max_diff(&sg, &sc, |s| &s.velocities);
    assert!(dv < 1e-5, "velocities differ by {dv:e} m/s");
    let order = by_id(&sg);
    for (k, e) in [(0, 0.7), (1, 0.4)] {
        let v = sg.velocities[order[k]][2];
        assert!((v - e).abs() < 1e-3, "bead {k} leaves at {v} m/s, e = {e}");
    }
}

/// A moving wall runs on the GPU (it was refused at start before): a bead
/// dropped on a belt at 0.5 m/s is dragged along +x by the belt's friction,
/// as on the CPU (the closed forms are in tests/wall_motion.rs).
#[test]
fn a_moving_wall_runs_on_the_gpu_as_on_the_cpu() {
    let scene = format!(
        r#"Scene(name: "belt", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1, {BEADS}
        particles: [Particle(shape: Sphere(radius: 0.004), material: "bead", position: (0, 0, 0.004))],
        walls: [(name: "belt", shape: Plane(point: (0, 0, 0), normal: (0, 0, 1)),
            motion: Some(Translate(velocity: (0.5, 0, 0))))])"#
    );
    let Some((_, mut g, mut c)) = both(&scene) else {
        return;
    };
    g.step(2000).unwrap();
    c.step(2000).unwrap();
    let (sg, sc) = (g.query(Fields::ALL), c.query(Fields::ALL));
    assert!(
        sg.velocities[0][0] > 0.05,
        "dragged by the belt: {:?}",
        sg.velocities[0]
    );
    // One bead, no chaos: rounding grown over 2000 steps, as the spinning bead above.
    let dv = max_diff(&sg, &sc, |s| &s.velocities);
    assert!(dv < 2e-4, "velocities differ by {dv:e} m/s");
}

/// A floor polygon of 40 vertices (beyond the 16 a device element holds) is
/// split at upload into convex pieces (upload/walls.rs, `split_polygon`: the
/// polygon of every third vertex and the rim pieces between): beads resting
/// on it, over the inner piece, exactly over the chord between two pieces,
/// 4.5 mm from a vertex three pieces share, and near the rim, each feel one contact with the
/// force the CPU gives for the whole polygon. The pieces' touches at one
/// point are de-duplicated as a mesh's are. Dropped from 0.1 mm and
/// settled for 0.05 s: one contact each, forces within 0.05 of the weight
/// (the piles' f32 bound) and velocities within the spinning bead's 2e-4 m/s.
#[test]
fn a_polygon_larger_than_a_device_element_touches_as_one() {
    let n = 40;
    let vertices: Vec<String> = (0..n)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            format!("({}, {}, 0)", 0.05 * a.cos(), 0.05 * a.sin())
        })
        .collect();
    // Vertex 0 and vertex 3 (the inner polygon's first edge): their chord.
    let (v0, v3) = (
        [0.05, 0.0],
        [
            0.05 * (6.0 * std::f64::consts::PI / 40.0).cos(),
            0.05 * (6.0 * std::f64::consts::PI / 40.0).sin(),
        ],
    );
    let chord = [(v0[0] + v3[0]) / 2.0, (v0[1] + v3[1]) / 2.0];
    let at = [[0.0, 0.0], chord, [v3[0] - 0.0045, v3[1]], [-0.044, 0.0]];
    let particles: Vec<String> = at
        .iter()
        .map(|p| {
            format!(
                "Particle(shape: Sphere(radius: 0.004), material: \"bead\", position: ({}, {}, 0.0041))",
                p[0], p[1]
            )
        })
        .collect();
    let scene = format!(
        r#"Scene(name: "disc", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1, {BEADS}
        particles: [{}],
        walls: [(name: "disc", shape: Polygon(vertices: [{}]))])"#,
        particles.join(", "),
        vertices.join(", ")
    );
    let Some((model, mut g, mut c)) = both(&scene) else {
        return;
    };
    g.step(5000).unwrap();
    c.step(5000).unwrap();
    let (sg, sc) = (g.query(Fields::ALL), c.query(Fields::ALL));
    assert_eq!(sc.summary.contacts, 4, "one contact per bead on the CPU");
    assert_eq!(sg.summary.contacts, 4, "one contact per bead on the GPU");
    let weight = model.particles[0].mass * 9.81;
    let df = max_diff(&sg, &sc, |s| &s.forces);
    let dv = max_diff(&sg, &sc, |s| &s.velocities);
    assert!(
        df < 0.05 * weight && dv < 2e-4,
        "forces differ by {df:e} N (weight {weight:e} N), velocities by {dv:e} m/s"
    );
}

/// Cubes and dodecahedra in a turning drum (16 sides, radius 30 mm, 2 rad/s
/// about +y): a polyhedron meets a moving wall with its orientation taken into
/// the wall's frame (turn^-1 q) and its contact pieces brought back, and the
/// wall's surface velocity in the law. The CPU's state at 0.15 s (the drum
/// turned 0.3 rad, the bodies resting on it and carried up) loaded into both:
/// contact counts equal, forces within the mixed pile's bound (6 contacts'
/// `contact_bound`; measured 0.22 m g against 18). Without the orientation's
/// turn a body lying on a triangle of the turned wall is tested 0.3 rad off
/// its pose and the contact counts differ (tried).
#[test]
fn polyhedra_in_a_turning_drum_feel_the_cpus_wall_forces() {
    const CUBE: &str = "Platonic(solid: Cube, size: Circumradius(0.004))";
    let text = format!(
        r#"Scene(name: "poly-drum", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1, {BEADS}
        particles: [
            Particle(shape: {CUBE}, material: "bead", position: (-0.012, 0.006, -0.02)),
            Particle(shape: {CUBE}, material: "bead", position: (0, 0.006, -0.02), orientation: (0.9, 0.1, 0.3, 0.2)),
            Particle(shape: {CUBE}, material: "bead", position: (0.012, 0.006, -0.02)),
            Particle(shape: {DODECAHEDRON}, material: "bead", position: (-0.006, 0.006, -0.011)),
            Particle(shape: {DODECAHEDRON}, material: "bead", position: (0.006, 0.006, -0.011)),
        ],
        end_when_still: None)"#
    );
    let Some(gpu) = Gpu::for_tests() else {
        return;
    };
    let mut scene = dem_core::scene::Scene::from_ron(&text, "poly-drum").unwrap();
    scene.walls = dem_core::drum::walls(0.03, 0.012, 16, 2.0, "bead");
    let model = Model::from_scene(&scene, "poly-drum").expect("the drum loads");
    let mut g = GpuBackend::new(&model, gpu).unwrap();
    let mut c = CpuBackend::<f32>::new(&model, CpuOptions::default()).unwrap();
    c.step(15_000).unwrap();
    let state = c.query(Fields::MOTION);
    let contacts = c.query(Fields::NONE).summary.contacts;
    assert!(
        contacts >= 5,
        "the bodies lie on the drum: {contacts} contacts"
    );
    let (df, dt) = force_errors(&model, &state, &mut g, &mut c);
    let bound = contact_bound(0.03, 0.008, model.particles[0].mass * 9.81);
    eprintln!("polyhedra in a drum: {df:e} m g, {dt:e} m g r; one contact's bound {bound:e}");
    assert!(
        df < 6.0 * bound && dt < 6.0 * bound,
        "forces differ by {df:e} m g, torques by {dt:e} m g r (bound {bound:e})"
    );
    g.step(400).unwrap();
}
