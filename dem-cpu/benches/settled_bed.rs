//! Particle-steps per second of the CPU backend on a settled bed of 2,000 and
//! 20,000 spheres and of as many dodecahedra (dem_core::bench_bed), 1 and 2
//! threads. One criterion iteration is 10 steps; the throughput is reported
//! per particle-step.
//! Run: cargo bench -p dem-cpu --bench settled_bed [-- spheres | dodecahedra]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dem_core::bench_bed::{bed_of, BedParticles, DT};
use dem_core::{Backend, Fields, Model, Start};
use dem_cpu::{CpuBackend, CpuOptions};
use std::time::Duration;

const STEPS: u64 = 10;

fn settled(n: usize, particles: BedParticles) -> (Model, dem_core::State) {
    let settle = Model::from_scene(&bed_of(n, 0.1, particles), "bench bed").unwrap();
    let mut sim = CpuBackend::<f64>::new(&settle, CpuOptions::default()).unwrap();
    sim.step((0.4 / DT) as u64).unwrap();
    let state = sim.query(Fields::MOTION);
    (
        Model::from_scene(&bed_of(n, 0.45, particles), "bench bed").unwrap(),
        state,
    )
}

fn spheres(c: &mut Criterion) {
    beds(c, "spheres", BedParticles::Spheres);
}

fn dodecahedra(c: &mut Criterion) {
    beds(c, "dodecahedra", BedParticles::Dodecahedra);
}

fn beds(c: &mut Criterion, name: &str, particles: BedParticles) {
    let mut group = c.benchmark_group(format!("settled_bed/{name}"));
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10))
        .warm_up_time(Duration::from_secs(2));
    for n in [2_000, 20_000] {
        let (model, state) = settled(n, particles);
        for threads in [1, 2] {
            let mut sim = CpuBackend::<f64>::new(
                &model,
                CpuOptions {
                    threads,
                    ..Default::default()
                },
            )
            .unwrap();
            sim.reset(Start::Motion(&model, &state)).unwrap();
            group.throughput(Throughput::Elements(n as u64 * STEPS));
            group.bench_with_input(
                BenchmarkId::new(format!("{threads}-thread"), n),
                &n,
                |b, _| b.iter(|| sim.step(STEPS).unwrap()),
            );
        }
    }
    group.finish();
}

criterion_group!(benches, spheres, dodecahedra);
criterion_main!(benches);
