//! `dem-validate run`: one scene on one backend, with a progress bar; writes
//! the discharge curve, the discharge events, trajectories on request, a
//! summary and a chart into the output folder. Files grow by whole rows as
//! the run goes (outputs.rs), so a run that stops early or is killed keeps
//! everything up to that point. With `--checkpoint-every` it also writes
//! checkpoints, and `--resume` continues one to the same bits as the run that
//! never stopped (checkpoints.rs). Ctrl-C (SIGINT, SIGTERM) stops cleanly
//! with a final checkpoint.

mod cadence;
mod checkpoints;
mod classes;
mod drive;
pub mod fields;
mod files;
mod finish;
mod loads;
mod outputs;
mod progress;
mod record;
mod schedule;
mod summary;
pub mod vtk;

use crate::{backends, default_out, BackendChoice, Failure, Precision};
use checkpoints::{Progress, SceneOrigin, Settings};
use clap::Args;
use dem_core::ending::StillWatch;
use dem_core::error::Secs;
use dem_core::model::{plan, Choice};
use dem_core::scene::{FieldOutput, WallLoadOutput};
use dem_core::{Backend, Model, Start};
use dem_cpu::{CpuOptions, DEFAULT_SKIN};
use outputs::Outputs;
pub(crate) use outputs::{EventRow, TraceRow};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use summary::precision_choice;

/// The embedded default scene: the lab hopper at beta = 60 deg with 2000 spheres.
pub const DEFAULT_SCENE: &str = include_str!("../../../data/scenes/hopper-60-spheres.ron");
const DEFAULT_SCENE_NAME: &str = "embedded scene data/scenes/hopper-60-spheres.ron";

/// Exit code of a run stopped by Ctrl-C or SIGTERM (128 + SIGINT, as shells do).
pub const INTERRUPTED_EXIT: u8 = 130;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Scene file (.ron); leave out to run the embedded default hopper.
    pub scene: Option<PathBuf>,
    /// Output folder [default: out/<scene name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Stop at this simulated time, s (overrides the scene's end time).
    #[arg(long)]
    pub until: Option<f64>,
    /// Worker threads [default: one per core].
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Which backend runs the scene.
    #[arg(long, value_enum, default_value_t = BackendChoice::Cpu)]
    pub backend: BackendChoice,
    /// Floating-point type [default: f64 on the CPU, f32 on the GPU, which has no f64].
    #[arg(long, value_enum)]
    pub precision: Option<Precision>,
    #[command(flatten)]
    pub force_pass: crate::ForcePass,
    /// Also write particle trajectories (trace.csv) at the scene's trace interval.
    #[arg(long)]
    pub trace: bool,
    /// Write ParaView frames (VTK files and a .pvd index in <out>/vtk) every S
    /// seconds of simulated time (overrides the scene's output.vtk).
    #[arg(long, value_name = "S")]
    pub vtk: Option<f64>,
    /// Write what each wall takes from the particles (force and torque,
    /// wall_loads.csv) every S seconds of simulated time (overrides the
    /// interval of the scene's output.wall_loads, which can also ask for each
    /// element's load).
    #[arg(long, value_name = "S")]
    pub wall_loads: Option<f64>,
    /// Write coarse-grained fields (solid fraction, velocity, stress: VTK
    /// image data in <out>/fields) every S seconds of simulated time
    /// (overrides the interval of the scene's output.fields, which can also
    /// set the grid's cell and the kernel's width).
    #[arg(long, value_name = "S")]
    pub fields: Option<f64>,
    /// Verlet skin as a fraction of the largest diameter.
    #[arg(long, default_value_t = DEFAULT_SKIN)]
    pub skin: f64,
    /// Write a checkpoint into the output folder every S seconds of simulated
    /// time (checkpoint.dem, the one before kept as checkpoint.prev.dem).
    #[arg(long, value_name = "S")]
    pub checkpoint_every: Option<f64>,
    /// Continue the run whose output folder (or checkpoint file) this is, to the
    /// same bits as if it had never stopped; its scene and settings come from the
    /// checkpoint (only --threads, --quiet and --log-every may be given).
    #[arg(long, value_name = "DIR", conflicts_with_all = [
        "scene", "out", "until", "backend", "precision", "pairs_once", "gather", "trace",
        "skin", "checkpoint_every", "vtk", "wall_loads", "fields"])]
    pub resume: Option<PathBuf>,
    /// No progress bar, no progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// Print a plain progress line every S seconds of wall time (simulated time,
    /// particles left, discharged, particle-steps per second, time left) instead
    /// of the bar [default: the bar on a terminal, a line every 5 s elsewhere].
    #[arg(long, value_name = "S")]
    pub log_every: Option<f64>,
    /// Print the model plan and the summary (the validation suite runs cases silently).
    #[arg(skip = true)]
    pub print_summary: bool,
}

pub fn run(args: RunArgs) -> Result<(), Failure> {
    // Before any file is written: from then on Ctrl-C stops with a checkpoint.
    interrupt_flag();
    positive(
        args.log_every,
        "--log-every",
        "a positive number of seconds, e.g. 10",
    )?;
    let prepared = match &args.resume {
        Some(from) => resume(from, &args)?,
        None => start(&args)?,
    };
    drive::drive(prepared, &args)
}

/// A run ready to step: fresh or resumed.
struct Prepared {
    backend: Box<dyn Backend>,
    /// The scene without its particles (the backend holds them).
    model: Model,
    plan: Vec<Choice>,
    watch: Option<StillWatch>,
    /// Particles and their mass at the start.
    count: usize,
    fill_mass: f64,
    /// The scene's own end time (`--until` may end the run before or after it), s.
    scene_end: f64,
    out: PathBuf,
    outputs: Outputs,
    origin: SceneOrigin,
    settings: Settings,
    /// Where a resumed run's command state stood.
    resumed: Option<Progress>,
}

fn positive(value: Option<f64>, flag: &str, fix: &str) -> Result<(), Failure> {
    match value {
        Some(t) if !(t.is_finite() && t > 0.0) => {
            Err(Failure::BadInput(format!("{flag} {t}: give {fix}")))
        }
        _ => Ok(()),
    }
}

/// The scene, read and checked, with what a checkpoint keeps of it.
fn load_scene(scene: Option<&Path>) -> Result<(Model, SceneOrigin), Failure> {
    let (model, text, file, source) = match scene {
        Some(path) => {
            let model = Model::load(path)?;
            let text = std::fs::read_to_string(path).map_err(|e| {
                Failure::BadInput(format!("{}: cannot be read: {e}", path.display()))
            })?;
            // An absolute path finds the scene's shape files from any folder a
            // resume runs in.
            let file = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
            let shown = path.display().to_string();
            (model, text, file.display().to_string(), shown)
        }
        None => (
            Model::parse(DEFAULT_SCENE, DEFAULT_SCENE_NAME)?,
            DEFAULT_SCENE.to_string(),
            DEFAULT_SCENE_NAME.to_string(),
            "embedded default".to_string(),
        ),
    };
    let fingerprint = dem_core::checkpoint::fingerprint(&model);
    Ok((
        model,
        SceneOrigin {
            text,
            file,
            source,
            fingerprint,
        },
    ))
}

/// The command line's intervals, checked before any file is touched.
fn check_flags(args: &RunArgs) -> Result<(), Failure> {
    let interval = "a positive interval of simulated time in s";
    positive(args.until, "--until", "a positive simulated time in s")?;
    positive(
        args.checkpoint_every,
        "--checkpoint-every",
        &format!("{interval}, e.g. 0.1"),
    )?;
    positive(
        args.vtk,
        "--vtk",
        &format!("{interval} between frames, e.g. 0.05"),
    )?;
    positive(
        args.wall_loads,
        "--wall-loads",
        &format!("{interval} between samples, e.g. 0.01"),
    )?;
    positive(
        args.fields,
        "--fields",
        &format!("{interval} between frames, e.g. 0.05"),
    )?;
    if !(args.skin.is_finite() && args.skin >= 0.0) {
        return Err(Failure::BadInput(format!(
            "--skin {}: give a fraction of the diameter, e.g. 0.1",
            args.skin
        )));
    }
    Ok(())
}

/// The scene's outputs with the command line's intervals in place: the
/// backend records wall contacts and contact forces only when the model asks.
fn apply_flags(model: &mut Model, args: &RunArgs) {
    if let Some(interval) = args.wall_loads {
        let asked = model.output.wall_loads.take();
        model.output.wall_loads = Some(match asked {
            Some(w) => WallLoadOutput { interval, ..w },
            None => WallLoadOutput {
                interval,
                elements: false,
                average: None,
                pressure: None,
            },
        });
    }
    if let Some(interval) = args.fields {
        let asked = model.output.fields.take();
        model.output.fields = Some(match asked {
            Some(f) => FieldOutput { interval, ..f },
            None => FieldOutput {
                interval,
                cell: None,
                width: None,
                region: None,
            },
        });
    }
    if let Some(t) = args.until {
        model.end_time = t;
        if let Some(w) = dem_core::model::gate::late_gate_warning(
            &model.walls,
            model.gate.as_ref(),
            t,
            "--until",
        ) {
            model.warnings.retain(|x| !x.starts_with("the gate "));
            model.warnings.push(w);
        }
    }
}

/// What the outputs need of the particles, taken before the backend takes them.
struct Layouts {
    vtk: Option<vtk::Layout>,
    classes: Option<classes::Classes>,
    fields: Option<fields::FieldLayout>,
}

impl Layouts {
    fn of(model: &Model, vtk_interval: Option<f64>) -> Result<Layouts, Failure> {
        Ok(Layouts {
            vtk: vtk_interval.map(|_| vtk::Layout::of(model)),
            classes: classes::Classes::of(model),
            fields: match &model.output.fields {
                Some(f) => Some(fields::FieldLayout::of(model, f)?),
                None => None,
            },
        })
    }
}

fn start(args: &RunArgs) -> Result<Prepared, Failure> {
    let (mut model, origin) = load_scene(args.scene.as_deref())?;
    model.source = origin.source.clone();
    check_flags(args)?;
    let vtk_interval = args.vtk.or(model.output.vtk);
    let scene_end = model.end_time;
    apply_flags(&mut model, args);
    // The load refused an endless end_time; --until is checked here, before any
    // file is touched. A long run says so.
    let until = ["end_time", "--until"][args.until.is_some() as usize];
    let length = dem_core::model::limits::check_run_length(
        until,
        model.end_time,
        model.time_step,
        model.particle_count(),
    )
    .map_err(|e| e.in_file(&model.source))?;
    if let Some(note) = dem_core::model::limits::long_run_note(&length) {
        eprintln!("{note}");
    }
    let options = CpuOptions {
        threads: args.threads,
        skin: args.skin,
        pairs_once: args.force_pass.pairs_once(),
    };
    // The backend takes the particles; keep what the report needs.
    let (count, fill_mass) = (model.particle_count(), model.total_mass());
    let watch = StillWatch::new(&model);
    let mut plan = plan(&model);
    let scene = model.without_particles();
    let layouts = Layouts::of(&model, vtk_interval)?;
    let backend = backends::open(args.backend, args.precision, model, options)?;
    plan.push(precision_choice(backend.as_ref(), args.precision));
    let out = args.out.clone().unwrap_or_else(|| default_out(&scene.name));
    std::fs::create_dir_all(&out).map_err(|e| write_failure(&out, e, None))?;
    // Files of an earlier run in this folder would mix with this one's.
    for stale in [
        "summary.json",
        "discharge.svg",
        outputs::TRACE,
        loads::WALL_LOADS,
        loads::ELEMENT_LOADS,
        loads::WALL_PRESSURE,
        classes::CLASSES,
        dem_core::checkpoint::NEWEST,
        dem_core::checkpoint::PREVIOUS,
    ] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    for stale in [vtk::FOLDER, fields::FOLDER] {
        let _ = std::fs::remove_dir_all(out.join(stale));
    }
    let wall_loads = scene.output.wall_loads.clone();
    let mut outputs = Outputs::create(
        &out,
        args.trace,
        wall_loads.as_ref(),
        layouts.classes,
        &scene,
    )
    .map_err(|e| write_failure(&out, e, None))?;
    if let Some(layout) = layouts.vtk {
        outputs.vtk =
            Some(vtk::Vtk::create(&out, layout).map_err(|e| write_failure(&out, e, None))?);
    }
    if let Some(layout) = layouts.fields {
        outputs.fields = Some(
            fields::FieldFiles::create(&out, layout).map_err(|e| write_failure(&out, e, None))?,
        );
    }
    let settings = Settings {
        kind: backend.kind(),
        precision: args.precision,
        skin: args.skin,
        pairs_once: args.force_pass.pairs_once(),
        trace: args.trace,
        until: args.until,
        checkpoint_every: args.checkpoint_every,
        vtk: vtk_interval,
        wall_loads,
        fields: scene.output.fields.clone(),
    };
    Ok(Prepared {
        backend,
        model: scene,
        plan,
        watch,
        count,
        fill_mass,
        scene_end,
        out,
        outputs,
        origin,
        settings,
        resumed: None,
    })
}

fn resume(from: &Path, args: &RunArgs) -> Result<Prepared, Failure> {
    let r = checkpoints::load(from)?;
    let mut model = r.model;
    model.source = r.origin.source.clone();
    let settings = r.progress.settings.clone();
    let scene_end = model.end_time;
    if let Some(t) = settings.until {
        model.end_time = t;
    }
    model.output.wall_loads = settings.wall_loads.clone();
    model.output.fields = settings.fields.clone();
    let (count, fill_mass) = (model.particle_count(), model.total_mass());
    let mut watch = StillWatch::new(&model);
    if let Some(w) = &mut watch {
        w.resume(r.progress.still_since);
    }
    let mut plan = plan(&model);
    let (choice, precision) = settings.backend().expect("checked on load");
    let options = CpuOptions {
        threads: args.threads,
        skin: settings.skin,
        pairs_once: settings.pairs_once,
    };
    let scene = model.without_particles();
    let layouts = Layouts::of(&model, settings.vtk)?;
    let mut backend = backends::open(choice, precision, model.clone(), options)?;
    if backend.kind() != settings.kind {
        return Err(Failure::BadInput(format!(
            "{}: was written by the {} backend; {} opened instead\n  fix: resume on a machine with that backend",
            r.from.display(),
            settings.kind,
            backend.kind()
        )));
    }
    backend
        .reset(Start::Saved(&model, &r.saved))
        .map_err(|e| match Failure::from(e) {
            Failure::BadInput(m) => Failure::BadInput(format!("{}: {m}", r.from.display())),
            other => other,
        })?;
    drop(model);
    plan.push(precision_choice(backend.as_ref(), settings.precision));
    for stale in ["summary.json", "discharge.svg"] {
        let _ = std::fs::remove_file(r.out.join(stale));
    }
    let again = |what: &str, e: String| {
        Failure::BadInput(format!(
            "{what}{e}\n  fix: resume with the output folder as the run left it"
        ))
    };
    let mut outputs = Outputs::reopen(
        &r.out,
        &r.progress.lengths,
        settings.wall_loads.as_ref(),
        layouts.classes,
        &scene,
    )
    .map_err(|e| again("", e))?;
    if let Some(layout) = layouts.vtk {
        let Some(progress) = r.progress.vtk.clone() else {
            return Err(Failure::BadInput(format!(
                "{}: its settings ask for VTK frames but it holds no record of them\n  fix: resume with the checkpoint the run wrote",
                r.from.display()
            )));
        };
        let v = vtk::Vtk::reopen(&r.out, layout, progress).map_err(|e| {
            again(
                &format!(
                    "{}: the VTK frames cannot be reopened: ",
                    r.out.join(vtk::FOLDER).display()
                ),
                e.to_string(),
            )
        })?;
        outputs.vtk = Some(v);
    }
    if let Some(layout) = layouts.fields {
        let progress = r.progress.lengths.fields.clone().unwrap_or_default();
        let f = fields::FieldFiles::reopen(&r.out, layout, progress).map_err(|e| {
            again(
                &format!(
                    "{}: the field frames cannot be reopened: ",
                    r.out.join(fields::FOLDER).display()
                ),
                e.to_string(),
            )
        })?;
        outputs.fields = Some(f);
    }
    eprintln!(
        "resuming from {} at t = {} s (step {})",
        r.from.display(),
        Secs(r.saved.summary.time),
        r.saved.summary.steps
    );
    Ok(Prepared {
        backend,
        model: scene,
        plan,
        watch,
        count,
        fill_mass,
        scene_end,
        out: r.out,
        outputs,
        origin: r.origin,
        settings,
        resumed: Some(r.progress),
    })
}

/// A write that failed while the run went on: the run stops (exit 1), what was
/// written stays, and a checkpoint (if any) resumes it.
fn write_failure(path: &Path, e: std::io::Error, resume_from: Option<&Path>) -> Failure {
    let resume = match resume_from {
        Some(out) => format!(
            "; the last checkpoint is kept: resume with `dem-validate run --resume {}` once there is room",
            out.display()
        ),
        None => String::new(),
    };
    Failure::Stopped(format!(
        "{}: cannot write: {e}\n  what was written before is kept{resume}\n  fix: free disk space or choose another --out folder",
        path.display()
    ))
}

/// Ctrl-C and SIGTERM set this flag; the run stops at the end of its chunk.
/// One handler for the process (the suite runs many runs in one).
fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let set = flag.clone();
        // The first Ctrl-C stops the run at the end of its chunk, with a
        // checkpoint; a second one (a scene still loading, a user in a hurry)
        // ends the process at once. Without a handler (one already set by an
        // embedding program) Ctrl-C simply ends the process.
        let _ = ctrlc::set_handler(move || {
            if set.swap(true, Ordering::SeqCst) {
                eprintln!("\nstopped at once: nothing more was written");
                std::process::exit(INTERRUPTED_EXIT as i32);
            }
            eprintln!("\nstopping after this chunk of steps with a checkpoint (Ctrl-C again: stop at once)");
        });
        flag
    })
    .clone()
}

/// Whether Ctrl-C or SIGTERM has asked the process to stop.
pub fn interrupted() -> bool {
    interrupt_flag().load(Ordering::SeqCst)
}

/// Steps per chunk at most, so that Ctrl-C is answered within about a second
/// or two of CPU time whatever the scene's size.
const PARTICLE_STEPS_PER_CHUNK: f64 = 2e7;
