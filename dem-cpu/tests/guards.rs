//! The time step chosen from the contacts, and the run-time guards: a
//! particle leaving the domain, a particle faster than the scene's energy
//! allows. Each test trips the guard it is about, on a scene small enough to
//! run in a fraction of a second.

use dem_core::error::Guard;
use dem_core::model::time_step::CHOSEN_STEPS_PER_CONTACT;
use dem_core::physics::material::damping_ratio;
use dem_core::{Backend, Fields, Model, Start};
use dem_cpu::{CpuBackend, CpuOptions};
use std::f64::consts::PI;

const BEAD: &str = r#"Material(name: "bead", density: 1600.0, restitution: 0.4, friction: 0.3,
    wall_friction: 0.3, stiffness: Normal(3.2e5))"#;
const R: f64 = 0.004;

fn cpu(model: &Model) -> CpuBackend<f64> {
    CpuBackend::new(
        model,
        CpuOptions {
            threads: 1,
            ..CpuOptions::default()
        },
    )
    .expect("starts")
}

/// A frictionless bead thrown sideways at 1 m/s over a square floor polygon
/// 0.1 m wide: it leaves the floor at x = 0.05 m and the domain at x = 0.05 +
/// 0.026 m (the margin: a tenth of the box's 0.1 m side and four radii).
fn thrown(on_breach: &str) -> Model {
    let text = format!(
        r#"Scene(name: "thrown", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1,
        materials: [Material(name: "bead", density: 1600.0, restitution: 0.4, friction: 0.0,
            wall_friction: 0.0, stiffness: Normal(3.2e5))],
        particles: [Particle(shape: Sphere(radius: {R}), material: "bead",
            position: (0, 0, 0.00401), velocity: (1, 0, 0))],
        walls: [(name: "floor", shape: Polygon(vertices: [(-0.05, -0.05, 0), (0.05, -0.05, 0),
            (0.05, 0.05, 0), (-0.05, 0.05, 0)]))],
        limits: (on_breach: {on_breach}))"#
    );
    Model::parse(&text, "thrown").unwrap()
}

#[test]
fn a_step_left_out_is_t_c_over_20_of_the_shortest_contact() {
    let text = format!(
        r#"Scene(name: "auto", gravity: (0, 0, -9.81), end_time: 1, materials: [{BEAD}],
        particles: [Particle(shape: Sphere(radius: {R}), material: "bead", position: (0, 0, 0.01))])"#
    );
    let model = Model::parse(&text, "auto").unwrap();
    // Closed form: bead on bead (m_eff = m / 2, shorter than on a wall),
    // t_c = pi / (w0 sqrt(1 - z^2)), z = -ln e / sqrt(pi^2 + ln^2 e).
    let m = 4.0 / 3.0 * PI * R.powi(3) * 1600.0;
    let z = damping_ratio(0.4);
    let tc = PI / ((3.2e5 / (m / 2.0)).sqrt() * (1.0 - z * z).sqrt());
    // Rounded down to a whole number of steps per output interval (0.01 s).
    let want = per_interval(tc / 20.0);
    assert!(
        (model.time_step - want).abs() < 1e-12 * tc,
        "{} against {}",
        model.time_step,
        want
    );
    let report = model.time_step_report.as_ref().unwrap();
    assert!(report.chosen);
    let reason = report.reason();
    assert!(
        reason.contains("chosen as t_c / 20") && reason.contains("'bead' on 'bead'"),
        "{reason}"
    );
    assert!(model.warnings.is_empty(), "{:?}", model.warnings);
}

#[test]
fn the_chosen_step_gives_the_restitution_within_five_percent() {
    // Head-on at 0.5 m/s each: the measured restitution against e = 0.4. The
    // error is first order in dt / t_c (impact.rs), about 0.67 dt / t_c
    // relative here: 3.4 % at 20 steps, the reason for the choice
    // (docs/PHYSICS.md, "Time step"); 5 % leaves room for the phase at which
    // the contact starts.
    let text = format!(
        r#"Scene(name: "head-on", gravity: (0, 0, 0), end_time: 1, materials: [{BEAD}],
        particles: [
            Particle(shape: Sphere(radius: {R}), material: "bead", position: (-0.004, 0, 0), velocity: (0.5, 0, 0)),
            Particle(shape: Sphere(radius: {R}), material: "bead", position: (0.004, 0, 0), velocity: (-0.5, 0, 0))])"#
    );
    let model = Model::parse(&text, "head-on").unwrap();
    let mut b = cpu(&model);
    b.step(4 * CHOSEN_STEPS_PER_CONTACT as u64).unwrap();
    let s = b.query(Fields::MOTION);
    let e = (s.velocities[1][0] - s.velocities[0][0]) / 1.0;
    assert!((e - 0.4).abs() < 0.05 * 0.4, "restitution {e}");
}

#[test]
fn a_borderline_step_is_warned_and_a_coarse_one_refused() {
    let scene = |dt: f64| {
        format!(
            r#"Scene(name: "b", gravity: (0, 0, -9.81), time_step: {dt:e}, end_time: 1, materials: [{BEAD}],
            particles: [Particle(shape: Sphere(radius: {R}), material: "bead", position: (0, 0, 0.01))])"#
        )
    };
    let m = 4.0 / 3.0 * PI * R.powi(3) * 1600.0;
    let z = damping_ratio(0.4);
    let tc = PI / ((3.2e5 / (m / 2.0)).sqrt() * (1.0 - z * z).sqrt());
    // 8 steps per contact: accepted, with a warning that names them and the step to use.
    let model = Model::parse(&scene(tc / 8.0), "b").unwrap();
    assert_eq!(model.warnings.len(), 1);
    let w = &model.warnings[0];
    assert!(
        w.contains("8.0 steps") && w.contains(&format!("{:.2e} s (t_c / 20)", tc / 20.0)),
        "{w}"
    );
    assert!(w.contains("hopper-60-spheres.ron"), "{w}");
    // 12 steps: no warning.
    assert!(Model::parse(&scene(tc / 12.0), "b")
        .unwrap()
        .warnings
        .is_empty());
    // 4 steps: refused, naming the field and the fix.
    let e = Model::parse(&scene(tc / 4.0), "b").unwrap_err();
    assert_eq!(e.place, "time_step");
    assert!(
        e.problem.contains("4.0 steps") && e.fix.contains("at most"),
        "{e}"
    );
}

#[test]
fn the_seed_scene_is_warned_at_its_8_4_steps_per_contact() {
    let model = Model::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/scenes/hopper-60-spheres.ron"
    )))
    .unwrap();
    let r = model.time_step_report.as_ref().unwrap();
    assert!((r.steps_per_contact - 8.4).abs() < 0.05, "{}", r.reason());
    assert_eq!(model.warnings.len(), 1, "{:?}", model.warnings);
    assert!(model.warnings[0].contains("8.4 steps"));
}

#[test]
fn a_stiff_tangential_spring_sets_a_stricter_step() {
    // Cundall-Strack with K_t = 10 K_n: the contact point's tangential inverse
    // mass is 7/2 (1/m_a + 1/m_b) for solid spheres (r^2 / I = 5 / (2 m)), so
    // w_t = sqrt(10 K_n 7 / m) for two equal beads, and with C_t = 0 the limit
    // is 2 / w_t: the chosen step is a quarter of it.
    let text = format!(
        r#"Scene(name: "t", gravity: (0, 0, -9.81), end_time: 1, materials: [{BEAD}],
        contact: (tangential: CundallStrack(stiffness_ratio: 10.0, damping_ratio: 0.0)),
        particles: [Particle(shape: Sphere(radius: {R}), material: "bead", position: (0, 0, 0.01))])"#
    );
    let model = Model::parse(&text, "t").unwrap();
    let m = 4.0 / 3.0 * PI * R.powi(3) * 1600.0;
    let wt = (10.0 * 3.2e5 * 7.0 / m).sqrt();
    let r = model.time_step_report.as_ref().unwrap();
    assert!(r.reason().contains("tangential spring"), "{}", r.reason());
    let want = per_interval(0.25 * 2.0 / wt);
    assert!(
        (model.time_step - want).abs() < 1e-9 * model.time_step,
        "{} against {}",
        model.time_step,
        want
    );
}

/// A chosen step `dt` as the scene takes it: rounded down to a whole number
/// of steps per output interval (the default 0.01 s).
fn per_interval(dt: f64) -> f64 {
    0.01 / (0.01 / dt).ceil()
}

#[test]
fn a_particle_thrown_off_the_floor_stops_the_run_naming_it_and_the_wall() {
    let model = thrown("Stop");
    let dom = &model.guards.domain;
    // Closed on x and y and below by the polygon; open above (it lies below the bead).
    assert!((dom.max()[0] - (0.05 + 0.1 * 0.1 + 4.0 * R)).abs() < 1e-12);
    assert!(dom.max()[2].is_infinite());
    let mut b = cpu(&model);
    let e = b.step(20_000).unwrap_err();
    assert!(
        e.problem
            .contains("particle 0 left the domain on the +x side")
            && e.problem.contains("floor"),
        "{e}"
    );
    assert!(e.fix.contains("limits.domain"), "{e}");
    // At 1 m/s it crosses x = 0.076 m after 7600 steps of 1e-5 s (one step of rounding).
    assert!((e.step as i64 - 7600).abs() <= 1, "{e}");
}

#[test]
fn a_domain_given_in_the_scene_replaces_the_box() {
    let with = |domain: &str| {
        let text = format!(
            r#"Scene(name: "given", gravity: (0, 0, 0), time_step: 1e-5, end_time: 1, materials: [{BEAD}],
            particles: [Particle(shape: Sphere(radius: {R}), material: "bead", position: (0, 0, 0), velocity: (1, 0, 0))],
            limits: (domain: {domain}))"#
        );
        Model::parse(&text, "given")
    };
    // No walls: without a domain nothing bounds the bead.
    let mut b = cpu(&with("None").unwrap());
    b.step(5000).unwrap();
    // Given, the box is closed at x = 0.03 m: crossed after 3000 steps of 1 cm/ms.
    let mut b = cpu(&with("Some(Region(min: (-0.1, -0.1, -0.1), max: (0.03, 0.1, 0.1)))").unwrap());
    let e = b.step(5000).unwrap_err();
    assert!(
        e.problem.contains("on the +x side") && e.problem.contains("limits.domain"),
        "{e}"
    );
    assert!((e.step as i64 - 3000).abs() <= 1, "{e}");
    let bad = with("Some(Region(min: (0, 0, 0), max: (0.03, -0.1, 0.1)))").unwrap_err();
    assert_eq!(bad.place, "limits.domain");
}

#[test]
fn in_warn_mode_the_run_goes_on_with_one_warning() {
    let model = thrown("Warn");
    let mut b = cpu(&model);
    b.step(20_000).unwrap();
    let w = b.warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert_eq!(w[0].guard, Guard::LeftDomain);
    assert!((w[0].step as i64 - 7600).abs() <= 1, "{}", w[0]);
    b.step(1000).unwrap();
    assert_eq!(b.warnings().len(), 1, "recorded once, not every step");
}

#[test]
fn a_particle_a_sink_takes_out_below_the_walls_never_trips_the_box() {
    // A bead falls beside a floor polygon to a sink 0.1 m below it.
    let text = format!(
        r#"Scene(name: "sink", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1, materials: [{BEAD}],
        particles: [Particle(shape: Sphere(radius: {R}), material: "bead", position: (0, 0, 0.01))],
        outside_walls_allowed: true,
        walls: [(name: "ledge", shape: Polygon(vertices: [(0.01, -0.05, 0), (0.05, -0.05, 0),
            (0.05, 0.05, 0), (0.01, 0.05, 0)]))],
        sinks: [(point: (0, 0, -0.1), normal: (0, 0, 1))])"#
    );
    let model = Model::parse(&text, "sink").unwrap();
    let mut b = cpu(&model);
    b.step(20_000).unwrap();
    assert_eq!(b.query(Fields::NONE).summary.discharged_count, 1);
}

#[test]
fn a_restored_particle_faster_than_the_scene_allows_trips_the_speed_guard() {
    // A bead resting on a floor polygon: its energy scale is m g (4 r) plus
    // the drop to the domain's floor, so its bound is about 2 m/s; a saved
    // state that says 10 m/s is not a state this scene can reach.
    let text = format!(
        r#"Scene(name: "rest", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1, materials: [{BEAD}],
        particles: [Particle(shape: Sphere(radius: {R}), material: "bead", position: (0, 0, 0.004))],
        walls: [(name: "floor", shape: Polygon(vertices: [(-0.05, -0.05, 0), (0.05, -0.05, 0),
            (0.05, 0.05, 0), (-0.05, 0.05, 0)]))])"#
    );
    let model = Model::parse(&text, "rest").unwrap();
    let m = model.particles[0].mass;
    let bound = 2.0 * (2.0 * model.guards.energy / m).sqrt();
    assert!(bound > 1.0 && bound < 3.0, "bound {bound} m/s");
    let mut b = cpu(&model);
    let mut saved = b.query(Fields::MOTION);
    saved.velocities[0] = [0.0, 0.0, 10.0];
    b.reset(Start::Motion(&model, &saved)).unwrap();
    let e = b.step(1).unwrap_err();
    assert!(
        e.problem.contains("particle 0 moves at 1.0") && e.problem.contains("sqrt(2 E / m)"),
        "{e}"
    );
    // Just under the bound it runs.
    saved.velocities[0] = [0.0, 0.0, 0.9 * bound];
    b.reset(Start::Motion(&model, &saved)).unwrap();
    b.step(10).unwrap();
}
