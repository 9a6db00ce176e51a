//! Soak, reduced for CI (scripts/soak.sh is the full one): the same run ten
//! times in one process, each through a save and a restore, gives the same
//! bits every time, and the process's resident memory stays flat: after the
//! first six runs have warmed the allocator, ten more grow it by less than
//! three of the backends they built (a leak of a third of a backend and its
//! saved record per run would add more; measured: 0.2 MiB, with 1.8 MiB
//! per backend and record). Alone in its file: other tests in the process would move
//! its memory.

use dem_core::{Backend, Fields, Model, Start};
use dem_cpu::{CpuBackend, CpuOptions};

fn resident_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

/// 4000 beads poured into a box: a busy neighbour list and many contacts.
fn scene() -> Model {
    Model::parse(
        r#"Scene(
    name: "soak", gravity: (0.0, 0.0, -9.8), time_step: 1e-5, end_time: 1.0,
    materials: [Material(name: "bead", density: 1600.0, restitution: 0.45, friction: 0.3,
        wall_friction: 0.3, stiffness: Normal(4e4))],
    particles: [Random(count: 4000, shape: Sphere(radius: 0.002), material: "bead",
        region: (min: (0.0, 0.0, 0.0), max: (0.08, 0.08, 0.08)), seed: 9)],
    walls: [
        (shape: Plane(point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0))),
        (shape: Plane(point: (0.0, 0.0, 0.0), normal: (1.0, 0.0, 0.0))),
        (shape: Plane(point: (0.08, 0.0, 0.0), normal: (-1.0, 0.0, 0.0))),
        (shape: Plane(point: (0.0, 0.0, 0.0), normal: (0.0, 1.0, 0.0))),
        (shape: Plane(point: (0.0, 0.08, 0.0), normal: (0.0, -1.0, 0.0))),
    ],
)"#,
        "soak",
    )
    .expect("valid scene")
}

#[test]
fn ten_runs_in_one_process_give_the_same_bits_and_flat_memory() {
    let model = scene();
    let options = CpuOptions {
        threads: 2,
        ..CpuOptions::default()
    };
    let one_run = || {
        let mut b = CpuBackend::<f64>::new(&model, options).unwrap();
        b.step(150).unwrap();
        let saved = b.save().unwrap();
        let mut c = CpuBackend::<f64>::new(&model, options).unwrap();
        c.reset(Start::Saved(&model, &saved)).unwrap();
        c.step(150).unwrap();
        (c.query(Fields::ALL), c.state_bytes() + saved.exact.len())
    };
    let (first, footprint) = one_run();
    for _ in 0..5 {
        assert_eq!(one_run().0, first);
    }
    let Some(warm) = resident_bytes() else {
        eprintln!("no /proc/self/statm: memory not measured");
        return;
    };
    for k in 0..10 {
        assert_eq!(one_run().0, first, "run {k} gave other bits");
    }
    let grown = resident_bytes().unwrap().saturating_sub(warm);
    eprintln!(
        "resident memory grew {:.2} MiB over ten runs; one run's backend and record: {:.2} MiB",
        grown as f64 / 1048576.0,
        footprint as f64 / 1048576.0
    );
    assert!(
        grown < 3 * footprint as u64,
        "resident memory grew {grown} bytes over ten runs (one run holds {footprint})"
    );
}
