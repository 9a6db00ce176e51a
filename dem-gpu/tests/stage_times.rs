//! Per-stage device times: timestamps change no result, and the times they
//! give add up; without them all the time is `unattributed`.

use dem_core::{Backend, Fields, Model, StageTimes};
use dem_gpu::device::Gpu;
use dem_gpu::GpuBackend;

fn hopper() -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/scenes/hopper-30-spheres.ron");
    Model::load(&path).expect("the hopper scene loads")
}

fn total(t: &StageTimes) -> f64 {
    t.named().iter().map(|(_, s)| s).sum()
}

#[test]
fn stage_times_change_no_result_and_add_up() {
    let Some(gpu) = Gpu::for_tests() else { return };
    let plain = Gpu::with_stage_times(false).expect("the same adapter again");
    let model = hopper();
    let mut timed = GpuBackend::new(&model, gpu).expect("GPU backend starts");
    let mut untimed = GpuBackend::new(&model, plain).expect("GPU backend starts");
    assert!(!untimed.times_stages());
    let steps = 400;
    let t0 = std::time::Instant::now();
    untimed.step(steps).expect("steps");
    let untimed_wall = t0.elapsed().as_secs_f64();
    let t0 = std::time::Instant::now();
    timed.step(steps).expect("steps");
    let timed_wall = t0.elapsed().as_secs_f64();
    // Bit for bit: the timestamps touch no buffer the kernels read.
    assert_eq!(timed.query(Fields::ALL), untimed.query(Fields::ALL));
    let u = untimed.stage_times();
    assert!(u.unattributed > 0.0, "{u:?}");
    assert_eq!(total(&u), u.unattributed, "{u:?}");
    let t = timed.stage_times();
    eprintln!(
        "adapter {}: timestamps {}; timed {t:?} (sum {:.3} s, wall {timed_wall:.3} s), \
         untimed {:.3} s (wall {untimed_wall:.3} s)",
        timed.gpu().describe(),
        timed.times_stages(),
        total(&t),
        total(&u)
    );
    if timed.times_stages() {
        // The hopper has sinks, contacts and walls: every stage of a step runs.
        for (name, s) in [
            ("integrate", t.integrate),
            ("sinks", t.sinks),
            ("neighbours", t.neighbours),
            ("forces", t.forces),
            ("checks", t.checks),
        ] {
            assert!(s > 0.0, "{name}: {t:?}");
        }
        assert!(t.unattributed >= 0.0, "{t:?}");
    } else {
        assert!(t.unattributed > 0.0 && total(&t) == t.unattributed, "{t:?}");
    }
}
