//! A saved GPU run continues to the same bits as the GPU run that never
//! stopped (issue 13: "on the GPU backend against its own uninterrupted
//! run"): spheres with stick-slip and with Cundall-Strack springs, and
//! polyhedra, through a gate opening and discharges, and a guard's warning
//! in a run told to go on. First, that the GPU is deterministic against
//! itself on this adapter (two uninterrupted runs equal), without which the
//! comparison would mean nothing. And a record that does not fit is refused
//! whole.

use dem_core::{Backend, Fields, Model, Saved, Start, StartError};
use dem_cpu::{CpuBackend, CpuOptions};
use dem_gpu::device::Gpu;
use dem_gpu::GpuBackend;

/// A small slot hopper (dem-cpu/tests/saved.rs's, narrower, with the sink
/// closer under the outlet and a gate at `gate` s): the fill falls into the
/// wedge, the gate opens, and particles leave through the sink from about
/// step 3100 (checked below).
fn hopper(shape: &str, tangential: &str, count: usize, gate: f64) -> Model {
    let text = format!(
        r#"Scene(
    name: "saved-hopper", gravity: (0.0, 0.0, -9.8), time_step: 1e-5, end_time: 1.0,
    materials: [Material(name: "bead", density: 1600.0, restitution: 0.45, friction: 0.3,
        wall_friction: 0.3, stiffness: Normal(4e4), rolling_friction: 0.01)],
    contact: (tangential: {tangential}, rolling_resistance: true),
    hopper: Some((half_angle_deg: 60.0, width: 0.035, depth: 0.02, outlet_width: 0.025,
        outlet_height: 0.05, gate_open_time: {gate:?}, sink_below: 0.002,
        fill: (count: {count}, shape: {shape}, material: "bead", seed: 3, gap: 0.2,
            random_speed: 0.1))),
)"#
    );
    Model::parse(&text, "saved-hopper").expect("valid scene")
}

const SPHERE: &str = "Sphere(radius: 0.002)";
const CUNDALL_STRACK: &str = "CundallStrack(stiffness_ratio: 0.2857, damping_ratio: 0.0)";

/// The run uninterrupted (twice: the GPU must repeat itself for the test to
/// mean anything), and the same run saved and restored into a new backend
/// at each of `stops`: their final states, logs and summaries, to the bit.
fn both(gpu: &Gpu, model: &Model, stops: &[u64], end: u64) {
    let straight = |model: &Model| {
        let mut b = GpuBackend::new(model, gpu.clone()).unwrap();
        b.step(end).unwrap();
        b
    };
    let first = straight(model);
    let again = straight(model);
    let what = format!("{} on {}", model.name, gpu.describe());
    assert_eq!(
        again.query(Fields::ALL),
        first.query(Fields::ALL),
        "{what}: two uninterrupted runs differ: the GPU does not repeat itself"
    );
    assert_eq!(again.discharges(), first.discharges(), "{what}: discharges");
    assert!(
        !first.discharges().is_empty(),
        "{what}: the run must reach its discharge for the test to cover the sinks"
    );

    let empty = model.without_particles();
    let mut run = GpuBackend::new(model, gpu.clone()).unwrap();
    let mut at = 0;
    for (k, &stop) in stops.iter().enumerate() {
        run.step(stop - at).unwrap();
        at = stop;
        let saved: Saved = run.save().unwrap();
        assert_eq!(saved.kind, "gpu-f32");
        // A fresh backend, on the scene or on its model without particles
        // (which a saved run allows): nothing carried over but the record.
        let on = if k % 2 == 0 { model } else { &empty };
        run = GpuBackend::new(on, gpu.clone()).unwrap();
        run.step(7).unwrap(); // state to be overwritten
        run.reset(Start::Saved(on, &saved)).unwrap();
        assert_eq!(
            run.save().unwrap(),
            saved,
            "{what}: a restore at step {stop} saves back the same record"
        );
    }
    run.step(end - at).unwrap();
    assert_eq!(
        run.query(Fields::ALL),
        first.query(Fields::ALL),
        "{what}: final state"
    );
    assert_eq!(run.discharges(), first.discharges(), "{what}: discharges");
    assert_eq!(run.warnings(), first.warnings(), "{what}: warnings");
}

// The gate opens at step 1000 (0.01 s); stops at the first step, just before
// and at the opening, and at odd steps in the middle of the 200-step
// batches and energy checks, the last while particles leave.
const GATE: f64 = 0.01;
const STOPS: [u64; 6] = [1, 999, 1_000, 2_345, 3_007, 3_333];
const END: u64 = 4_000;

#[test]
fn spheres_resume_to_the_same_bits() {
    let Some(gpu) = Gpu::for_tests() else { return };
    both(&gpu, &hopper(SPHERE, "StickSlip", 80, GATE), &STOPS, END);
}

#[test]
fn cundall_strack_springs_are_saved() {
    let Some(gpu) = Gpu::for_tests() else { return };
    both(&gpu, &hopper(SPHERE, CUNDALL_STRACK, 80, GATE), &STOPS, END);
}

#[test]
fn polyhedra_resume_to_the_same_bits() {
    let Some(gpu) = Gpu::for_tests() else { return };
    let model = hopper(
        "Platonic(solid: Dodecahedron, size: Circumradius(0.0025))",
        "StickSlip",
        30,
        GATE,
    );
    both(&gpu, &model, &[1, 1_000, 3_457], END);
}

/// A frictionless bead thrown at 1 m/s off a floor polygon 0.1 m wide, the
/// guards told to warn (tests/backend.rs's `thrown`): it leaves the domain
/// and the run goes on with one warning.
const THROWN: &str = r#"Scene(name: "thrown", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1,
    materials: [Material(name: "bead", density: 1600, restitution: 0.4, friction: 0,
        wall_friction: 0, stiffness: Normal(3.2e5))],
    particles: [Particle(shape: Sphere(radius: 0.004), material: "bead",
        position: (0, 0, 0.00401), velocity: (1, 0, 0))],
    walls: [(name: "floor", shape: Polygon(vertices: [(-0.05, -0.05, 0), (0.05, -0.05, 0),
        (0.05, 0.05, 0), (-0.05, 0.05, 0)]))],
    limits: (on_breach: Warn))"#;

#[test]
fn a_warning_is_saved_with_the_run() {
    let Some(gpu) = Gpu::for_tests() else { return };
    let model = Model::parse(THROWN, "thrown").unwrap();
    // Until the guard trips (in the steps of a submission: 200), and on.
    let mut straight = GpuBackend::new(&model, gpu.clone()).unwrap();
    while straight.warnings().is_empty() {
        straight.step(200).unwrap();
    }
    straight.step(1_000).unwrap();
    let end = straight.query(Fields::NONE).summary.steps;
    assert_eq!(straight.warnings().len(), 1, "{:?}", straight.warnings());
    let tripped = straight.warnings()[0].step;
    // Stops before and after the guard trips, at the ends of the straight
    // run's submissions: a warning describes the particle as it is at the
    // end of the submission in which it tripped.
    let stops = [tripped / 400 * 200, (tripped / 200 + 3) * 200];
    let mut run = GpuBackend::new(&model, gpu.clone()).unwrap();
    let mut at = 0;
    for stop in stops {
        run.step(stop - at).unwrap();
        at = stop;
        let saved = run.save().unwrap();
        run = GpuBackend::new(&model, gpu.clone()).unwrap();
        run.reset(Start::Saved(&model, &saved)).unwrap();
    }
    run.step(end - at).unwrap();
    assert_eq!(run.warnings(), straight.warnings());
    assert_eq!(run.query(Fields::ALL), straight.query(Fields::ALL));
}

fn scene_error(e: StartError) -> String {
    match e {
        StartError::Scene(e) => e.to_string(),
        other => panic!("expected a scene error, got {other:?}"),
    }
}

#[test]
fn a_record_that_does_not_fit_is_refused_and_changes_nothing() {
    let Some(gpu) = Gpu::for_tests() else { return };
    let model = hopper(SPHERE, CUNDALL_STRACK, 60, GATE);
    let mut b = GpuBackend::new(&model, gpu.clone()).unwrap();
    b.step(3_600).unwrap();
    let saved = b.save().unwrap();
    assert!(
        !saved.discharges.is_empty(),
        "the record must hold discharges"
    );
    let before = b.query(Fields::ALL);
    let unchanged = |b: &GpuBackend, why: &str| {
        assert_eq!(b.query(Fields::ALL), before, "{why} changed the run");
        assert_eq!(b.save().unwrap(), saved, "{why} changed the run");
    };

    // A CPU record into the GPU backend, and the GPU's into the CPU backend.
    let mut cpu = CpuBackend::<f64>::new(&model, CpuOptions::default()).unwrap();
    cpu.step(10).unwrap();
    let e = scene_error(
        b.reset(Start::Saved(&model, &cpu.save().unwrap()))
            .unwrap_err(),
    );
    assert!(e.contains("cpu-f64") && e.contains("gpu-f32"), "{e}");
    unchanged(&b, "a CPU record");
    let e = scene_error(cpu.reset(Start::Saved(&model, &saved)).unwrap_err());
    assert!(e.contains("gpu-f32") && e.contains("cpu-f64"), "{e}");

    // Damaged: cut short, and whole but with a buffer of the wrong length.
    let mut damaged = saved.clone();
    damaged.exact.truncate(damaged.exact.len() / 2);
    let e = scene_error(b.reset(Start::Saved(&model, &damaged)).unwrap_err());
    assert!(e.contains("cannot be read"), "{e}");
    unchanged(&b, "a damaged record");
    let mut lost_log = saved.clone();
    lost_log.discharges.pop();
    let e = scene_error(b.reset(Start::Saved(&model, &lost_log)).unwrap_err());
    assert!(e.contains("do not match"), "{e}");
    unchanged(&b, "a record with a discharge missing");

    // Another scene: the same constants with fewer particles (ids it does
    // not have), a fill of another count, the same particles with stick-slip
    // contacts (other constants, no springs), a gate at another time.
    let mut fewer = model.clone();
    fewer.particles.truncate(30);
    let e = scene_error(b.reset(Start::Saved(&fewer, &saved)).unwrap_err());
    assert!(e.contains("particle id"), "{e}");
    unchanged(&b, "a record of a scene with fewer particles");
    let other_fill = hopper(SPHERE, CUNDALL_STRACK, 30, GATE);
    let e = scene_error(b.reset(Start::Saved(&other_fill, &saved)).unwrap_err());
    assert!(
        e.contains("another scene") || e.contains("particle id"),
        "{e}"
    );
    unchanged(&b, "a record of a scene with another fill");
    let stick_slip = hopper(SPHERE, "StickSlip", 60, GATE);
    let e = scene_error(b.reset(Start::Saved(&stick_slip, &saved)).unwrap_err());
    assert!(e.contains("another scene"), "{e}");
    unchanged(&b, "a record of a scene with other contacts");
    let later_gate = hopper(SPHERE, CUNDALL_STRACK, 60, 0.02);
    let e = scene_error(b.reset(Start::Saved(&later_gate, &saved)).unwrap_err());
    assert!(e.contains("another scene"), "{e}");
    unchanged(&b, "a record of a scene with another gate");

    // And the record itself still restores.
    b.reset(Start::Saved(&model, &saved)).unwrap();
    unchanged(&b, "a good record");
}
