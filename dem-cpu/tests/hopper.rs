//! The hopper's physics in a form that fits CI: the lab hopper scenes with
//! 1000 spheres instead of 2000 (a fill about 9 cm deep, still deeper than
//! the outlet is wide) with the scenes' own gate time (0.6 s). The paper's findings for
//! spheres must hold: beta = 30 deg empties faster than beta = 60 deg, both
//! empty completely, and the flat floor (beta = 90 deg) leaves a heap.
//! At full size (2000 spheres) the same scenes give t50 = 0.57, 0.76 and
//! 0.80 s and residuals 0, 0 and 3.5 % (docs/BENCHMARKS.md).

use dem_core::scene::Scene;
use dem_core::{Backend, Fields, Model};
use dem_cpu::{CpuBackend, CpuOptions};

struct Outcome {
    t50: f64,
    residual: f64,
}

fn discharge(beta: u32, after_gate: f64) -> Outcome {
    let path = format!(
        "{}/../data/scenes/hopper-{beta}-spheres.ron",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut scene = Scene::from_ron(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
    let gate = 0.6;
    let hopper = scene.hopper.as_mut().unwrap();
    hopper.fill.count = 1000;
    scene.end_time = gate + after_gate;
    let model = Model::from_scene(&scene, &path).unwrap();
    let fill = model.total_mass();
    let mut sim = CpuBackend::<f64>::new(&model, CpuOptions::default()).unwrap();
    sim.step((gate / model.time_step) as u64).unwrap();
    let at_gate = sim.query(Fields::NONE).summary;
    assert_eq!(
        at_gate.discharged_count, 0,
        "beta = {beta}: nothing may leave before the gate opens"
    );
    // Settled: under 1e-8 J per particle (2 mm/s), far below the 4e-4 J of a 10 cm fall.
    assert!(
        at_gate.kinetic_energy < 1e-8 * 1000.0,
        "beta = {beta}: fill not settled: {} J",
        at_gate.kinetic_energy
    );
    sim.step((after_gate / model.time_step) as u64).unwrap();
    let events = sim.discharges();
    let mut m = 0.0;
    let t50 = events
        .iter()
        .find(|e| {
            m += e.mass;
            m >= 0.5 * fill
        })
        .map_or(f64::INFINITY, |e| e.time - gate);
    let left: f64 = fill - events.iter().map(|e| e.mass).sum::<f64>();
    Outcome {
        t50,
        residual: left / fill,
    }
}

#[test]
fn steeper_hoppers_empty_faster_and_a_flat_floor_leaves_a_heap() {
    let (h30, h60, h90) = (discharge(30, 1.0), discharge(60, 1.2), discharge(90, 1.6));
    eprintln!(
        "t50: {:.3} / {:.3} / {:.3} s, residual {:.3} / {:.3} / {:.3}",
        h30.t50, h60.t50, h90.t50, h30.residual, h60.residual, h90.residual
    );
    // Beverloo-type flow is steady; a 25 % faster median time is far outside the spread
    // between packings (a few per cent, docs/BENCHMARKS.md).
    assert!(
        h30.t50 < 0.85 * h60.t50,
        "beta 30 ({}) must empty faster than beta 60 ({})",
        h30.t50,
        h60.t50
    );
    assert!(
        h30.residual == 0.0 && h60.residual == 0.0,
        "sloped hoppers empty completely"
    );
    // A heap at the angle of repose stays on each 5 cm floor wing: a few per cent of the fill.
    assert!(
        h90.residual > 0.02,
        "the flat floor keeps a heap: residual {}",
        h90.residual
    );
}
