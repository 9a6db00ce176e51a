//! `dem-validate bench`: particle-steps per second on a settled bed of N
//! spheres of the lab hopper's bead material (or of its dodecahedra,
//! `--shape dodecahedra`), in a box whose footprint grows
//! with N so that the bed is always about 18 diameters deep (like the
//! LIGGGHTS anchor's bed: shared/anchors/liggghts/RESULTS.md).

use crate::{Failure, Precision};
use clap::Args;
use dem_core::bench_bed::{bed_of, BedParticles, DT};
use dem_core::scene::{PolyhedronContact, Scene};
use dem_core::{Backend, Fields, Model, Real, Start};
use dem_cpu::{CpuBackend, CpuOptions, DEFAULT_SKIN};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Number of particles.
    #[arg(long, default_value_t = 2000)]
    pub n: usize,
    /// What the bed is made of.
    #[arg(long, value_enum, default_value_t = BedShape::Spheres)]
    pub shape: BedShape,
    /// Polyhedron contact: the separating-axis rule or parry3d (exact, slow).
    #[arg(long, value_enum, default_value_t = Rule::SeparatingAxis)]
    pub rule: Rule,
    /// Timed steps.
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// Worker threads [default: one per core].
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Verlet skin as a fraction of the diameter.
    #[arg(long, default_value_t = DEFAULT_SKIN)]
    pub skin: f64,
    /// Simulated settling time before timing, s (0: time the loose lattice, for memory runs).
    #[arg(long, default_value_t = 0.4)]
    pub settle: f64,
    #[arg(long, value_enum, default_value_t = Precision::F64)]
    pub precision: Precision,
    /// Which backend is timed (the GPU computes in f32 and settles the bed itself).
    #[arg(long, value_enum, default_value_t = crate::BackendChoice::Cpu)]
    pub backend: crate::BackendChoice,
    /// Evaluate each contact once into a buffer instead of from both sides: the same
    /// results to the bit, about 20 % faster, 2 to 3 times the memory (stick-slip scenes only;
    /// always on for scenes with polyhedra).
    #[arg(long)]
    pub pairs_once: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BedShape {
    Spheres,
    Dodecahedra,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    SeparatingAxis,
    Exact,
}

/// The bench bed with restitution `e` (a low one settles it faster).
fn bed(args: &BenchArgs, e: f64) -> Scene {
    let particles = match args.shape {
        BedShape::Spheres => BedParticles::Spheres,
        BedShape::Dodecahedra => BedParticles::Dodecahedra,
    };
    let mut scene = bed_of(args.n, e, particles);
    scene.contact.polyhedra = match args.rule {
        Rule::SeparatingAxis => PolyhedronContact::SeparatingAxis,
        Rule::Exact => PolyhedronContact::Exact,
    };
    scene
}

/// Peak resident memory of this process so far, bytes (Linux).
pub fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

pub fn bench(args: BenchArgs) -> Result<(), Failure> {
    if args.n == 0 || args.steps == 0 {
        return Err(Failure::BadInput(
            "--n and --steps must be at least 1".into(),
        ));
    }
    if args.backend != crate::BackendChoice::Cpu {
        return bench_gpu(&args);
    }
    match args.precision {
        Precision::F64 => bench_in::<f64>(&args),
        Precision::F32 => bench_in::<f32>(&args),
    }
}

/// The same bed on the GPU backend: settled and timed on the device.
fn bench_gpu(args: &BenchArgs) -> Result<(), Failure> {
    let gpu = crate::backends::gpu()?;
    let adapter = gpu.describe();
    let stop = |e: dem_core::RunError| Failure::Stopped(e.to_string());
    let timed_model = Model::from_scene(&bed(args, 0.45), "bench bed")?;
    let t0 = Instant::now();
    let mut sim = if args.settle > 0.0 {
        settled(args, &timed_model, |m, _| {
            Ok(dem_gpu::GpuBackend::new(m, gpu.clone())?)
        })?
    } else {
        dem_gpu::GpuBackend::new(&timed_model, gpu)?
    };
    let settle_wall = t0.elapsed().as_secs_f64();
    // Warm-up: the first submissions compile pipelines and touch all memory.
    sim.step(100).map_err(stop)?;
    let t1 = Instant::now();
    sim.step(args.steps).map_err(stop)?;
    let wall = t1.elapsed().as_secs_f64();
    let after = sim.query(Fields::NONE).summary;
    let rate = args.n as f64 * args.steps as f64 / wall;
    println!("n                      {}", args.n);
    println!(
        "shape                  {:?} (separating-axis contact, f32)",
        args.shape
    );
    println!("backend                gpu: {adapter}");
    println!(
        "settle                 {} s simulated, {settle_wall:.1} s wall",
        args.settle
    );
    println!("steps                  {}", args.steps);
    println!("wall_s                 {wall:.3}");
    println!("particle_steps_per_s   {rate:.4e}");
    println!(
        "contacts_per_particle  {:.3} counted once",
        after.contacts as f64 / args.n as f64
    );
    Ok(())
}

/// The timed bed restarted from the bench bed settled with e = 0.1 (it comes
/// to rest sooner) for `--settle` s. `open(model, settling)` builds a backend.
fn settled<B: Backend>(
    args: &BenchArgs,
    timed_model: &Model,
    mut open: impl FnMut(&Model, bool) -> Result<B, Failure>,
) -> Result<B, Failure> {
    let steps = (args.settle / DT).round() as u64;
    eprintln!(
        "settling {} {:?} for {} s ({steps} steps, e = 0.1)...",
        args.n, args.shape, args.settle
    );
    let settle_model = Model::from_scene(&bed(args, 0.1), "bench bed")?;
    let mut settling = open(&settle_model, true)?;
    settling
        .step(steps)
        .map_err(|e| Failure::Stopped(e.to_string()))?;
    let state = settling.query(Fields::MOTION);
    drop(settling);
    let mut sim = open(timed_model, false)?;
    sim.reset(Start::Saved(timed_model, &state))?;
    Ok(sim)
}

fn bench_in<R: Real>(args: &BenchArgs) -> Result<(), Failure> {
    let options = CpuOptions {
        threads: args.threads,
        skin: args.skin,
        pairs_once: args.pairs_once.then_some(true),
    };
    let rss_start = peak_rss().unwrap_or(0);
    let timed_model = Model::from_scene(&bed(args, 0.45), "bench bed")?;
    // Settle on every core; only the timed steps run on --threads.
    let t0 = Instant::now();
    let mut sim = if args.settle > 0.0 {
        settled(args, &timed_model, |m, settling| {
            let threads = if settling { 0 } else { options.threads };
            Ok(CpuBackend::<R>::new(m, CpuOptions { threads, ..options })?)
        })?
    } else {
        // Memory runs: the backend takes the model's particles (one copy at the peak).
        CpuBackend::<R>::from_model(timed_model, options)?
    };
    let settle_wall = t0.elapsed().as_secs_f64();
    // Warm-up: the restart's first steps rebuild lists and touch all memory.
    sim.step(100).map_err(|e| Failure::Stopped(e.to_string()))?;
    let before = sim.query(Fields::NONE).summary;
    let builds_before = sim.list_builds();
    let stages_before = sim.stage_times();
    let t1 = Instant::now();
    sim.step(args.steps)
        .map_err(|e| Failure::Stopped(e.to_string()))?;
    let wall = t1.elapsed().as_secs_f64();
    let after = sim.query(Fields::NONE).summary;
    let rate = args.n as f64 * args.steps as f64 / wall;
    let threads = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map(|p| p.current_num_threads())
        .unwrap_or(1);
    let rss = peak_rss().unwrap_or(0);
    println!("n                      {}", args.n);
    println!(
        "shape                  {:?} ({:?} contact)",
        args.shape, args.rule
    );
    println!("precision              {}", std::any::type_name::<R>());
    println!("threads                {threads}");
    println!("skin                   {} d", args.skin);
    println!(
        "settle                 {} s simulated, {settle_wall:.1} s wall",
        args.settle
    );
    println!("steps                  {}", args.steps);
    println!("wall_s                 {wall:.3}");
    println!("particle_steps_per_s   {rate:.4e}");
    println!("per_thread             {:.4e}", rate / threads as f64);
    // Contacts are counted once (a pair once, a wall touch once); LIGGGHTS'
    // contact/atom counts a pair at each of its particles, about twice this.
    println!(
        "contacts_per_particle  {:.3} counted once ({:.2} seen from each particle)",
        after.contacts as f64 / args.n as f64,
        2.0 * after.contacts as f64 / args.n as f64
    );
    println!(
        "kinetic_energy_j       {:.3e} -> {:.3e}",
        before.kinetic_energy, after.kinetic_energy
    );
    println!(
        "list_builds            {}",
        sim.list_builds() - builds_before
    );
    println!(
        "stages                 {}",
        sim.stage_times()
            .since(&stages_before)
            .report(|t| format!("{:.0}%", 100.0 * t / wall))
    );
    println!(
        "state_bytes_per_particle {:.0}",
        sim.state_bytes() as f64 / args.n as f64
    );
    println!(
        "peak_rss_bytes_per_particle {:.0} (peak {:.1} MiB, {:.1} MiB before building)",
        (rss.saturating_sub(rss_start)) as f64 / args.n as f64,
        rss as f64 / 1048576.0,
        rss_start as f64 / 1048576.0
    );
    Ok(())
}
