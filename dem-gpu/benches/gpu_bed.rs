//! Particle-steps per second of the GPU backend on the bed of dem_core::bench_bed
//! (2,000 and 20,000 spheres, 2,000 dodecahedra), settled on the CPU in f64
//! (the same states as dem-cpu's settled_bed bench) and timed on whatever
//! adapter `Gpu::new` picks. One iteration is 10 steps (one submission and
//! one status read, as `step(10)` does in a run).
//! Run: cargo bench -p dem-gpu --bench gpu_bed

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dem_core::bench_bed::{bed_of, BedParticles, DT};
use dem_core::{Backend, Fields, Model, Start};
use dem_cpu::{CpuBackend, CpuOptions};
use dem_gpu::device::Gpu;
use dem_gpu::GpuBackend;
use std::time::Duration;

const STEPS: u64 = 10;

fn beds(c: &mut Criterion) {
    let Ok(gpu) = Gpu::new() else {
        eprintln!("no GPU adapter: nothing to time");
        return;
    };
    let mut group = c.benchmark_group(format!("gpu_bed/{}", gpu.info.name));
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10))
        .warm_up_time(Duration::from_secs(2));
    for (name, n, particles) in [
        ("spheres", 2_000, BedParticles::Spheres),
        ("spheres", 20_000, BedParticles::Spheres),
        ("dodecahedra", 2_000, BedParticles::Dodecahedra),
    ] {
        let settle = Model::from_scene(&bed_of(n, 0.1, particles), "bench bed").unwrap();
        let mut cpu = CpuBackend::<f64>::new(&settle, CpuOptions::default()).unwrap();
        cpu.step((0.4 / DT) as u64).unwrap();
        let state = cpu.query(Fields::MOTION);
        let model = Model::from_scene(&bed_of(n, 0.45, particles), "bench bed").unwrap();
        let mut sim = GpuBackend::new(&model, gpu.clone()).unwrap();
        sim.reset(Start::Motion(&model, &state)).unwrap();
        sim.step(STEPS).unwrap();
        group.throughput(Throughput::Elements(n as u64 * STEPS));
        group.bench_function(BenchmarkId::new(name, n), |b| {
            b.iter(|| sim.step(STEPS).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, beds);
criterion_main!(benches);
