//! `dem-validate run`: one scene on one backend, with a progress bar; writes
//! the discharge curve, the discharge events, trajectories on request, a
//! summary and a chart into the output folder. Files are written as the run
//! goes, so a run that stops early keeps everything up to that point.

use crate::discharge::{figures, FlowFigures};
use crate::{backends, chart, default_out, io_failure, BackendChoice, Failure, Precision};
use clap::Args;
use dem_core::ending::StillWatch;
use dem_core::model::{plan, Choice};
use dem_core::{Backend, Fields, Model, StageTimes};
use dem_cpu::{CpuOptions, DEFAULT_SKIN};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The embedded default scene: the lab hopper at beta = 60 deg with 2000 spheres.
pub const DEFAULT_SCENE: &str = include_str!("../../data/scenes/hopper-60-spheres.ron");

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
    /// Verlet skin as a fraction of the largest diameter.
    #[arg(long, default_value_t = DEFAULT_SKIN)]
    pub skin: f64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Print the model plan and the summary (the validation suite runs cases silently).
    #[arg(skip = true)]
    pub print_summary: bool,
}

#[derive(Serialize)]
struct RunSummary<'a> {
    scene: &'a str,
    source: &'a str,
    backend: String,
    status: String,
    particles_at_start: usize,
    particles_left: usize,
    fill_mass_kg: f64,
    discharged_count: usize,
    discharged_mass_kg: f64,
    gate_open_time_s: Option<f64>,
    kinetic_energy_at_gate_j: Option<f64>,
    /// Deepest overlap of the run, as a fraction of the smaller radius.
    peak_overlap: f64,
    time_step_s: f64,
    /// Why this step: chosen or given, its steps per contact, the stability limit.
    time_step_reason: Option<String>,
    /// What the scene's load found worth a warning (a borderline time step).
    warnings: &'a [String],
    /// Guards that tripped in a run told to go on (`limits.on_breach: Warn`), once per kind.
    run_warnings: Vec<dem_core::error::RunWarning>,
    flow: FlowFigures,
    simulated_time_s: f64,
    steps: u64,
    wall_time_s: f64,
    particle_steps: f64,
    particle_steps_per_s: f64,
    stage_seconds: StageTimes,
    /// Each stage's share of the step time.
    stage_shares: Vec<(&'static str, f64)>,
    /// The model the scene compiled into (`dem_core::model::plan`).
    model: Vec<ModelChoice>,
}

#[derive(Serialize)]
struct ModelChoice {
    what: &'static str,
    chosen: String,
    why: String,
}

pub fn run(args: RunArgs) -> Result<(), Failure> {
    let mut model = match &args.scene {
        Some(path) => Model::load(path)?,
        None => Model::parse(
            DEFAULT_SCENE,
            "embedded scene data/scenes/hopper-60-spheres.ron",
        )?,
    };
    model.source = args
        .scene
        .as_ref()
        .map_or("embedded default".into(), |p| p.display().to_string());
    if let Some(t) = args.until {
        if !(t.is_finite() && t > 0.0) {
            return Err(Failure::BadInput(format!(
                "--until {t}: give a positive simulated time in s"
            )));
        }
        model.end_time = t;
    }
    if !(args.skin.is_finite() && args.skin >= 0.0) {
        return Err(Failure::BadInput(format!(
            "--skin {}: give a fraction of the diameter, e.g. 0.1",
            args.skin
        )));
    }
    let options = CpuOptions {
        threads: args.threads,
        skin: args.skin,
        pairs_once: args.force_pass.pairs_once(),
    };
    // The backend takes the particles; keep what the report needs.
    let (count, mass) = (model.particles.len(), model.total_mass());
    let watch = StillWatch::new(&model);
    let plan = plan(&model);
    let scene = model.without_particles();
    let mut backend = backends::open(args.backend, args.precision, model, options)?;
    let mut plan = plan;
    plan.push(precision_choice(backend.as_ref(), args.precision));
    let model = scene;
    let out = args.out.clone().unwrap_or_else(|| default_out(&model.name));
    std::fs::create_dir_all(&out).map_err(|e| io_failure(&out, e))?;
    drive(
        backend.as_mut(),
        &model,
        &plan,
        watch,
        (count, mass),
        &out,
        &args,
    )
}

struct Writers {
    curve: BufWriter<File>,
    events: BufWriter<File>,
    events_written: usize,
    trace: Option<BufWriter<File>>,
}

fn create(path: &Path) -> Result<BufWriter<File>, Failure> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|e| io_failure(path, e))
}

fn drive(
    backend: &mut dyn Backend,
    model: &Model,
    plan: &[Choice],
    mut watch: Option<StillWatch>,
    (n0, fill_mass): (usize, f64),
    out: &Path,
    args: &RunArgs,
) -> Result<(), Failure> {
    let dt = model.time_step;
    let total_steps = (model.end_time / dt).round() as u64;
    let every = |interval: f64| ((interval / dt).round() as u64).max(1);
    let output_every = every(model.output.interval);
    let trace_every = every(model.output.trace_interval.unwrap_or(model.output.interval));
    let gate_step = model.gate_open_time.map(|t| (t / dt).round() as u64);

    // Files of an earlier run in this folder would mix with this one's.
    for stale in ["summary.json", "discharge.svg", "trace.csv"] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    let mut w = Writers {
        curve: create(&out.join("discharge.csv"))?,
        events: create(&out.join("discharge_events.csv"))?,
        events_written: 0,
        trace: if args.trace {
            Some(create(&out.join("trace.csv"))?)
        } else {
            None
        },
    };
    let write_err = |e: std::io::Error| io_failure(out, e);
    writeln!(
        w.curve,
        "time_s,discharged_count,discharged_mass_kg,fraction_of_fill_mass"
    )
    .map_err(write_err)?;
    writeln!(w.events, "time_s,id,mass_kg").map_err(write_err)?;
    if let Some(t) = &mut w.trace {
        writeln!(t, "time_s,id,x,y,z,vx,vy,vz,wx,wy,wz,qw,qx,qy,qz").map_err(write_err)?;
    }

    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total_steps)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {percent:>3}% t = {msg} (eta {eta})",
        )
        .expect("valid template"),
    );
    // The load refused an endless end_time; --until is checked here. A long run says so.
    let until = ["end_time", "--until"][args.until.is_some() as usize];
    let length = dem_core::model::limits::check_run_length(until, model.end_time, dt, n0)
        .map_err(|e| e.in_file(&model.source))?;
    if let Some(note) = dem_core::model::limits::long_run_note(&length) {
        eprintln!("{note}");
    }
    eprintln!(
        "running '{}' ({} particles, {} s) on {} into {}",
        model.name,
        n0,
        model.end_time,
        backend.describe(),
        out.display()
    );
    if args.print_summary {
        // The suite's cases keep these in summary.json only.
        for c in plan {
            eprintln!("  {c}");
        }
        if let Some(r) = &model.time_step_report {
            eprintln!("{}", r.reason());
        }
        for warning in &model.warnings {
            eprintln!("warning: {warning}");
        }
    }

    let started = Instant::now();
    let mut warned = 0;
    let mut particle_steps = 0.0;
    let mut ke_at_gate = None;
    let mut status = "finished".to_string();
    let mut step = 0u64;
    // Writes what is due at `step` (everything when `last`) and flushes, so that
    // a run that stops or is killed keeps all it has computed.
    let record = |backend: &dyn Backend,
                  w: &mut Writers,
                  step: u64,
                  last: bool|
     -> Result<(), std::io::Error> {
        let s = backend.query(Fields::NONE).summary;
        let events = backend.discharges();
        for e in &events[w.events_written..] {
            writeln!(w.events, "{:.6},{},{:.9e}", e.time, e.id, e.mass)?;
        }
        w.events_written = events.len();
        if step.is_multiple_of(output_every) || step == total_steps || last {
            let frac = if fill_mass > 0.0 {
                s.discharged_mass / fill_mass
            } else {
                0.0
            };
            writeln!(
                w.curve,
                "{:.6},{},{:.9e},{:.6}",
                s.time, s.discharged_count, s.discharged_mass, frac
            )?;
        }
        if let Some(t) = &mut w.trace {
            if step.is_multiple_of(trace_every) || step == total_steps || last {
                let st = backend.query(Fields::MOTION);
                for k in 0..st.ids.len() {
                    let (p, v, o, q) = (
                        st.positions[k],
                        st.velocities[k],
                        st.angular_velocities[k],
                        st.orientations[k],
                    );
                    writeln!(
                        t,
                        "{:.6},{},{:.9e},{:.9e},{:.9e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.8},{:.8},{:.8},{:.8}",
                        s.time, st.ids[k], p[0], p[1], p[2], v[0], v[1], v[2], o[0], o[1], o[2], q[0], q[1], q[2], q[3]
                    )?;
                }
            }
            t.flush()?;
        }
        w.curve.flush()?;
        w.events.flush()
    };
    record(backend, &mut w, 0, false).map_err(write_err)?;
    if gate_step == Some(0) {
        ke_at_gate = Some(backend.query(Fields::NONE).summary.kinetic_energy);
    }
    while step < total_steps {
        let next_output = (step / output_every + 1) * output_every;
        let next_trace = (step / trace_every + 1) * trace_every;
        let mut next = next_output.min(total_steps);
        if args.trace {
            next = next.min(next_trace);
        }
        if let Some(g) = gate_step {
            if step < g && g < next {
                next = g;
            }
        }
        let before = backend.query(Fields::NONE).summary.particles;
        let result = backend.step(next - step);
        let after = backend.query(Fields::NONE).summary;
        particle_steps += 0.5 * (before + after.particles) as f64 * (after.steps - step) as f64;
        step = after.steps;
        if gate_step == Some(step) {
            ke_at_gate = Some(after.kinetic_energy);
        }
        let run_warnings = backend.warnings();
        for w in &run_warnings[warned..] {
            bar.suspend(|| eprintln!("{w}"));
        }
        warned = run_warnings.len();
        if let Err(e) = result {
            status = format!("stopped: {e}");
            record(backend, &mut w, step, true).map_err(write_err)?;
            break;
        }
        if after.particles == 0 {
            // Nothing is left to simulate.
            status = "finished: every particle discharged".into();
            record(backend, &mut w, step, true).map_err(write_err)?;
            break;
        }
        if let Some(r) = watch
            .as_mut()
            .and_then(|w| w.still(backend).then(|| *w.rule()))
        {
            status = format!(
                "finished: nothing moves any more (every particle slower than {:.2e} m/s for {} s)",
                r.speed, r.duration
            );
            record(backend, &mut w, step, true).map_err(write_err)?;
            break;
        }
        record(backend, &mut w, step, false).map_err(write_err)?;
        bar.set_position(step);
        bar.set_message(format!(
            "{:.3} s, {} discharged",
            after.time, after.discharged_count
        ));
    }
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let events = backend.discharges();

    let end = backend.query(Fields::NONE).summary;
    let flow = figures(&events, fill_mass, model.gate_open_time.unwrap_or(0.0));
    let summary = RunSummary {
        scene: &model.name,
        source: &model.source,
        backend: backend.describe(),
        status: status.clone(),
        particles_at_start: n0,
        particles_left: end.particles,
        fill_mass_kg: fill_mass,
        discharged_count: end.discharged_count,
        discharged_mass_kg: end.discharged_mass,
        gate_open_time_s: model.gate_open_time,
        kinetic_energy_at_gate_j: ke_at_gate,
        peak_overlap: end.peak_overlap,
        time_step_s: model.time_step,
        time_step_reason: model.time_step_report.as_ref().map(|r| r.reason()),
        warnings: &model.warnings,
        run_warnings: backend.warnings(),
        flow,
        simulated_time_s: end.time,
        steps: end.steps,
        wall_time_s: wall,
        particle_steps,
        particle_steps_per_s: particle_steps / wall.max(1e-9),
        stage_seconds: backend.stage_times(),
        stage_shares: shares(&backend.stage_times()),
        model: plan
            .iter()
            .map(|c| ModelChoice {
                what: c.what,
                chosen: c.chosen.clone(),
                why: c.why.clone(),
            })
            .collect(),
    };
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    std::fs::write(out.join("summary.json"), &json)
        .map_err(|e| io_failure(&out.join("summary.json"), e))?;
    if args.print_summary {
        print_summary(&summary);
    }

    let curve: Vec<(f64, f64)> = {
        let mut m = 0.0;
        let mut pts = vec![(0.0, 0.0)];
        for e in &events {
            m += e.mass;
            pts.push((e.time, m / fill_mass.max(1e-300)));
        }
        pts.push((end.time, m / fill_mass.max(1e-300)));
        pts
    };
    let svg = out.join("discharge.svg");
    chart::discharge_chart(
        &svg,
        &format!("{}: discharge", model.name),
        &[(backend.describe(), curve)],
    )
    // The figures are written already: a chart that fails is a warning, not a stop.
    .unwrap_or_else(|e| eprintln!("warning: {}: chart not written: {e}", svg.display()));
    eprintln!("wrote {}", out.display());
    if status.starts_with("finished") {
        Ok(())
    } else {
        Err(Failure::Stopped(format!(
            "{status}\n  what was computed up to then is in {}",
            out.display()
        )))
    }
}

fn print_summary(s: &RunSummary) {
    println!("scene            {} ({})", s.scene, s.source);
    println!("backend          {}", s.backend);
    println!("status           {}", s.status);
    println!(
        "simulated        {:.4} s in {} steps, wall {:.1} s",
        s.simulated_time_s, s.steps, s.wall_time_s
    );
    println!(
        "speed            {:.3e} particle-steps/s",
        s.particle_steps_per_s
    );
    println!(
        "particles        {} at start, {} left",
        s.particles_at_start, s.particles_left
    );
    if let Some(ke) = s.kinetic_energy_at_gate_j {
        println!(
            "gate             opened at {:.3} s, kinetic energy then {:.3e} J",
            s.gate_open_time_s.unwrap_or(0.0),
            ke
        );
    }
    println!(
        "peak overlap     {:.2} % of the smaller radius",
        100.0 * s.peak_overlap
    );
    println!(
        "discharged       {} particles, {:.4e} kg of {:.4e} kg",
        s.discharged_count, s.discharged_mass_kg, s.fill_mass_kg
    );
    match (s.flow.steady_rate_kg_s, s.flow.r_squared) {
        (Some(r), Some(r2)) => println!(
            "steady flow      {:.4e} kg/s ({:.1} particles/s, R^2 {:.4})",
            r,
            s.flow.steady_rate_particles_s.unwrap_or(0.0),
            r2
        ),
        _ => println!("steady flow      (too few discharges to fit)"),
    }
    let t = |v: Option<f64>| v.map_or("-".into(), |t| format!("{t:.3} s"));
    println!(
        "t50 / t90        {} / {} after the gate",
        t(s.flow.t50_s),
        t(s.flow.t90_s)
    );
    println!(
        "residual         {:.1} % of the fill mass",
        100.0 * s.flow.residual_fraction
    );
    println!(
        "stages           {}",
        s.stage_seconds.report(|t| format!("{t:.1} s"))
    );
    let shares: Vec<String> = s
        .stage_shares
        .iter()
        .map(|(name, f)| format!("{name} {:.0} %", 100.0 * f))
        .collect();
    println!("step time        {}", shares.join(", "));
}

/// The floating-point type the backend computes in, and why.
fn precision_choice(backend: &dyn Backend, asked: Option<Precision>) -> Choice {
    let gpu = backend.describe().starts_with("gpu");
    let (chosen, why) = match (asked, gpu) {
        (Some(Precision::F32), false) => ("f32", "asked for: what the GPU computes, on the CPU"),
        (Some(Precision::F32), true) => ("f32", "asked for; the GPU backend computes in f32"),
        (Some(Precision::F64), _) => ("f64", "asked for: the accuracy reference"),
        (None, true) => ("f32", "the GPU backend computes in f32"),
        (None, false) => ("f64", "the CPU's default: the accuracy reference"),
    };
    Choice {
        what: "precision",
        chosen: chosen.into(),
        why: why.into(),
    }
}

/// Each stage's share of the step time, the stages that took any.
fn shares(t: &StageTimes) -> Vec<(&'static str, f64)> {
    let total: f64 = t.named().iter().map(|(_, s)| s).sum();
    t.named()
        .iter()
        .filter(|(_, s)| *s > 0.0)
        .map(|&(name, s)| (name, s / total))
        .collect()
}
