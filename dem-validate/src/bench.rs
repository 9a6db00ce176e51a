//! `dem-validate bench`: particle-steps per second on a settled bed of N
//! spheres of the lab hopper's bead material (or of its dodecahedra,
//! `--shape dodecahedra`), in a box whose footprint grows
//! with N so that the bed is always about 18 diameters deep (like the
//! LIGGGHTS anchor's bed: docs/reference/peer-codes.md, section 2).

use crate::{Failure, Precision};
use clap::Args;
use dem_core::bench_bed::{bed_of, BedParticles, DT};
use dem_core::scene::{PolyhedronContact, Scene};
use dem_core::{Backend, Fields, Model, Real, Start, State};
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
    #[command(flatten)]
    pub force_pass: crate::ForcePass,
    /// Keep the settled bed in this folder and start from it when it is there
    /// (a bed depends only on --n, --shape, --rule and --settle): timing runs then
    /// skip the settling, which takes minutes for large beds.
    #[arg(long)]
    pub bed_cache: Option<std::path::PathBuf>,
    /// Time K x K copies of the settled bed side by side in one box K times as
    /// wide (N K^2 particles, the same depth): beds of millions of particles
    /// without settling millions.
    #[arg(long, default_value_t = 1)]
    pub tile: usize,
    /// Steps run before the timing starts (the restart's first steps rebuild
    /// lists and touch all memory).
    #[arg(long, default_value_t = 100)]
    pub warmup: u64,
    /// After the timed steps, time a checkpoint of the bed written into DIR
    /// (save, encode and write) and its restore (CPU).
    #[arg(long, value_name = "DIR")]
    pub checkpoint: Option<std::path::PathBuf>,
}

impl BenchArgs {
    /// Particles timed: the settled bed's N times the tiles.
    fn timed_n(&self) -> usize {
        self.n * self.tile * self.tile
    }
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

/// The bench bed of `n` particles with restitution `e` (a low one settles it faster).
fn bed(args: &BenchArgs, n: usize, e: f64) -> Scene {
    let particles = match args.shape {
        BedShape::Spheres => BedParticles::Spheres,
        BedShape::Dodecahedra => BedParticles::Dodecahedra,
    };
    let mut scene = bed_of(n, e, particles);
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
    if args.n == 0 || args.steps == 0 || args.tile == 0 {
        return Err(Failure::BadInput(
            "--n, --steps and --tile must be at least 1".into(),
        ));
    }
    if args.tile > 1 && args.settle == 0.0 {
        return Err(Failure::BadInput(
            "--tile copies a settled bed: give --settle above 0".into(),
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
    let timed_model = Model::from_scene(&bed(args, args.timed_n(), 0.45), "bench bed")?;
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
    sim.step(args.warmup).map_err(stop)?;
    let t1 = Instant::now();
    sim.step(args.steps).map_err(stop)?;
    let wall = t1.elapsed().as_secs_f64();
    let after = sim.query(Fields::NONE).summary;
    let rate = args.timed_n() as f64 * args.steps as f64 / wall;
    println!("n                      {}", args.timed_n());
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
        after.contacts as f64 / args.timed_n() as f64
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
    let cached = args.bed_cache.as_ref().map(|dir| {
        dir.join(format!(
            "{:?}-{}-{:?}-{}.bed",
            args.shape, args.n, args.rule, args.settle
        ))
    });
    if let Some(state) = cached.as_deref().and_then(bed_file::read) {
        let mut sim = open(timed_model, false)?;
        sim.reset(Start::Motion(timed_model, &tiled(args, &state)))?;
        return Ok(sim);
    }
    let steps = (args.settle / DT).round() as u64;
    eprintln!(
        "settling {} {:?} for {} s ({steps} steps, e = 0.1)...",
        args.n, args.shape, args.settle
    );
    let settle_model = Model::from_scene(&bed(args, args.n, 0.1), "bench bed")?;
    let mut settling = open(&settle_model, true)?;
    settling
        .step(steps)
        .map_err(|e| Failure::Stopped(e.to_string()))?;
    let state = settling.query(Fields::MOTION);
    drop(settling);
    if let Some(path) = &cached {
        bed_file::write(path, &state).map_err(|e| {
            Failure::BadInput(format!(
                "cannot keep the settled bed in {}: {e}; give --bed-cache a folder that exists and can be written",
                path.display()
            ))
        })?;
    }
    let mut sim = open(timed_model, false)?;
    sim.reset(Start::Motion(timed_model, &tiled(args, &state)))?;
    Ok(sim)
}

/// `--tile` copies of a settled bed, copy (a, b) moved by (a, b) times the
/// bed's side, ids numbered copy after copy (as the timed model's lattice).
fn tiled(args: &BenchArgs, settled_bed: &State) -> State {
    if args.tile == 1 {
        return settled_bed.clone();
    }
    let side = match &bed(args, args.n, 0.1).walls[2].shape {
        dem_core::scene::WallShape::Plane { point, .. } => point[0],
        _ => unreachable!("the bench bed's third wall is the plane x = side"),
    };
    let bed = settled_bed;
    let mut out = State::default();
    for copy in 0..args.tile * args.tile {
        let shift = [
            (copy % args.tile) as f64 * side,
            (copy / args.tile) as f64 * side,
        ];
        let first = (copy * args.n) as u32;
        out.ids.extend(bed.ids.iter().map(|id| first + id));
        out.positions.extend(
            bed.positions
                .iter()
                .map(|p| [p[0] + shift[0], p[1] + shift[1], p[2]]),
        );
        out.velocities.extend(&bed.velocities);
        out.angular_velocities.extend(&bed.angular_velocities);
        out.orientations.extend(&bed.orientations);
    }
    out
}

fn bench_in<R: Real>(args: &BenchArgs) -> Result<(), Failure> {
    let options = CpuOptions {
        threads: args.threads,
        skin: args.skin,
        pairs_once: args.force_pass.pairs_once(),
    };
    let rss_start = peak_rss().unwrap_or(0);
    let timed_model = Model::from_scene(&bed(args, args.timed_n(), 0.45), "bench bed")?;
    // Settle on every core; only the timed steps run on --threads.
    let t0 = Instant::now();
    let mut kept_model = None;
    let mut sim = if args.settle > 0.0 {
        // Only a checkpoint's restore needs it (a copy would count in the peak memory).
        if args.checkpoint.is_some() {
            kept_model = Some(timed_model.clone());
        }
        settled(args, &timed_model, |m, settling| {
            let threads = if settling { 0 } else { options.threads };
            Ok(CpuBackend::<R>::new(m, CpuOptions { threads, ..options })?)
        })?
    } else {
        // Memory runs: the backend takes the model's particles (one copy at the peak).
        CpuBackend::<R>::from_model(timed_model, options)?
    };
    let settle_wall = t0.elapsed().as_secs_f64();
    sim.step(args.warmup)
        .map_err(|e| Failure::Stopped(e.to_string()))?;
    let before = sim.query(Fields::NONE).summary;
    let builds_before = sim.list_builds();
    let stages_before = sim.stage_times();
    let state_before = sim.state_bytes();
    let t1 = Instant::now();
    sim.step(args.steps)
        .map_err(|e| Failure::Stopped(e.to_string()))?;
    let wall = t1.elapsed().as_secs_f64();
    let after = sim.query(Fields::NONE).summary;
    let rate = args.timed_n() as f64 * args.steps as f64 / wall;
    let threads = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map(|p| p.current_num_threads())
        .unwrap_or(1);
    let rss = peak_rss().unwrap_or(0);
    println!("n                      {}", args.timed_n());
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
        after.contacts as f64 / args.timed_n() as f64,
        2.0 * after.contacts as f64 / args.timed_n() as f64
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
        "state_bytes_per_particle {:.0} ({:.0} before the timed steps: lists grow with the contacts)",
        sim.state_bytes() as f64 / args.timed_n() as f64,
        state_before as f64 / args.timed_n() as f64
    );
    println!(
        "peak_rss_bytes_per_particle {:.0} (peak {:.1} MiB, {:.1} MiB before building)",
        (rss.saturating_sub(rss_start)) as f64 / args.timed_n() as f64,
        rss as f64 / 1048576.0,
        rss_start as f64 / 1048576.0
    );
    if let Some(dir) = &args.checkpoint {
        time_checkpoint(&mut sim, kept_model.as_ref(), dir, args.timed_n())?;
    }
    Ok(())
}

/// The cost of a checkpoint of this run: save, write (encode, checksum,
/// sync, rename), read back and restore; and that the restore is the same bits.
fn time_checkpoint<R: Real>(
    sim: &mut CpuBackend<R>,
    model: Option<&Model>,
    dir: &std::path::Path,
    n: usize,
) -> Result<(), Failure> {
    use dem_core::checkpoint::{self, Checkpoint};
    std::fs::create_dir_all(dir).map_err(|e| crate::io_failure(dir, e))?;
    let t0 = Instant::now();
    let saved = sim.save().map_err(|e| Failure::Stopped(e.to_string()))?;
    let t1 = Instant::now();
    let file = Checkpoint {
        scene_text: String::new(),
        scene_file: "bench bed".into(),
        fingerprint: 0,
        saved,
        driver: (),
    };
    let bytes = checkpoint::write(dir, &file).map_err(|e| crate::io_failure(dir, e))?;
    let t2 = Instant::now();
    println!(
        "checkpoint             {:.0} bytes per particle, save {:.3} s, write {:.3} s",
        bytes as f64 / n as f64,
        (t1 - t0).as_secs_f64(),
        (t2 - t1).as_secs_f64()
    );
    if let Some(model) = model {
        let before = sim.query(Fields::ALL);
        let t3 = Instant::now();
        let back: Checkpoint<()> = checkpoint::read(&dir.join(checkpoint::NEWEST))?;
        sim.reset(Start::Saved(model, &back.saved))?;
        println!(
            "restore                read and restore {:.3} s, same bits: {}",
            t3.elapsed().as_secs_f64(),
            sim.query(Fields::ALL) == before
        );
    }
    Ok(())
}

/// A settled bed kept between bench runs: the motion fields of a `State`
/// as little-endian numbers behind a one-line header. A file that does not
/// read back whole is ignored (the bed is settled again and rewritten).
mod bed_file {
    use dem_core::State;
    use std::path::Path;

    const HEADER: &[u8] = b"dem-validate bench bed v1\n";

    pub fn write(path: &Path, s: &State) -> std::io::Result<()> {
        let mut out = HEADER.to_vec();
        out.extend((s.ids.len() as u64).to_le_bytes());
        for (k, id) in s.ids.iter().enumerate() {
            out.extend(id.to_le_bytes());
            let numbers = s.positions[k]
                .iter()
                .chain(&s.velocities[k])
                .chain(&s.angular_velocities[k])
                .chain(&s.orientations[k]);
            for x in numbers {
                out.extend(x.to_le_bytes());
            }
        }
        std::fs::write(path, out)
    }

    pub fn read(path: &Path) -> Option<State> {
        let bytes = std::fs::read(path).ok()?;
        let mut rest = bytes.strip_prefix(HEADER)?;
        let mut take = |k: usize| -> Option<&[u8]> {
            let (head, tail) = rest.split_at_checked(k)?;
            rest = tail;
            Some(head)
        };
        let n = u64::from_le_bytes(take(8)?.try_into().ok()?) as usize;
        let mut s = State::default();
        for _ in 0..n {
            s.ids.push(u32::from_le_bytes(take(4)?.try_into().ok()?));
            let mut x = [0.0; 13];
            for v in &mut x {
                *v = f64::from_le_bytes(take(8)?.try_into().ok()?);
            }
            s.positions.push([x[0], x[1], x[2]]);
            s.velocities.push([x[3], x[4], x[5]]);
            s.angular_velocities.push([x[6], x[7], x[8]]);
            s.orientations.push([x[9], x[10], x[11], x[12]]);
        }
        take(1).is_none().then_some(s)
    }
}
