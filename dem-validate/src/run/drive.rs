//! The step loop of `dem-validate run`: step to the next stop the schedule
//! gives, write what is due there, watch the gate, the discharges, the
//! stillness and Ctrl-C, checkpoint when due; then `finish` writes the
//! summary.

use super::checkpoints::{self, Progress, Settings};
use super::finish::{early_discharge, finish, Ending};
use super::record::{record, Due};
use super::schedule::Schedule;
use super::{cadence::Cadence, interrupt_flag, loads::LoadPlan, progress, write_failure};
use super::{Prepared, RunArgs, PARTICLE_STEPS_PER_CHUNK};
use crate::Failure;
use dem_core::ending::StillWatch;
use dem_core::error::Secs;
use dem_core::model::Choice;
use dem_core::{Backend, Fields, Model};
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::Instant;

pub(super) fn drive(p: Prepared, args: &RunArgs) -> Result<(), Failure> {
    let Prepared {
        mut backend,
        model,
        plan,
        mut watch,
        count: n0,
        fill_mass,
        scene_end,
        out,
        mut outputs,
        origin,
        settings,
        resumed,
    } = p;
    let backend = backend.as_mut();
    let dt = model.time_step;
    let total = (model.end_time / dt).round() as u64;
    let schedule = schedule_of(&model, &settings, total);
    let interrupted = interrupt_flag();

    announce(&model, n0, backend, &out, &plan, args.print_summary);

    let started = Instant::now();
    let (mut ke_at_gate, mut warned, mut warned_early, wall_before, stages_before) = match &resumed
    {
        Some(r) => (
            r.kinetic_energy_at_gate,
            r.warned,
            r.warned_early,
            r.wall_time_s,
            r.stage_seconds,
        ),
        None => (None, 0, false, 0.0, dem_core::StageTimes::default()),
    };
    let mut ending = Ending::EndTime;
    let mut step = backend.query(Fields::NONE).summary.steps;
    let checkpointing = settings.checkpoint_every.is_some().then_some(out.as_path());
    let failed = |path: &Path, e| write_failure(path, e, checkpointing);
    let write = |backend: &dyn Backend, outputs: &mut _, step, due| {
        record(backend, outputs, &schedule, &model, fill_mass, step, due)
            .map_err(|(p, e)| failed(&p, e))
    };
    let save = |backend: &dyn Backend,
                outputs: &super::outputs::Outputs,
                watch: &Option<StillWatch>,
                ke_at_gate: Option<f64>,
                warned: usize,
                warned_early: bool|
     -> Result<(), Failure> {
        let saved = backend.save().map_err(|e| {
            Failure::Stopped(format!(
                "the run cannot be saved: {e} (on the command line: --backend cpu)"
            ))
        })?;
        let progress = Progress {
            settings: settings.clone(),
            lengths: outputs.lengths(),
            kinetic_energy_at_gate: ke_at_gate,
            warned,
            still_since: watch.as_ref().and_then(StillWatch::since),
            wall_time_s: wall_before + started.elapsed().as_secs_f64(),
            stage_seconds: backend.stage_times().plus(&stages_before),
            vtk: outputs.vtk.as_ref().map(|v| v.progress()),
            warned_early,
        };
        checkpoints::write(&out, &origin, saved, progress).map(|_| ())
    };
    if resumed.is_none() {
        if let Some(v) = &mut outputs.vtk {
            v.tag(backend);
        }
        write(backend, &mut outputs, step, Due::Now)?;
        if schedule.gate == Some(0) {
            ke_at_gate = Some(backend.query(Fields::NONE).summary.kinetic_energy);
        }
    }
    let point = |s: &dem_core::Summary| progress::Point {
        time: s.time,
        step: s.steps,
        particles: s.particles,
        discharged: s.discharged_count,
    };
    let mut display = progress::Display::new(
        args.quiet,
        args.log_every,
        model.end_time,
        total,
        point(&backend.query(Fields::NONE).summary),
    );
    while step < total {
        let particles = backend.query(Fields::NONE).summary.particles.max(1);
        let chunk = ((PARTICLE_STEPS_PER_CHUNK / particles as f64) as u64).max(1);
        let next = schedule.next_stop(step, chunk);
        let result = backend.step(next - step);
        let after = backend.query(Fields::NONE).summary;
        step = after.steps;
        if schedule.gate == Some(step) {
            ke_at_gate = Some(after.kinetic_energy);
            // The flow-pattern tags are the gate's (flow_pattern.rs).
            if let Some(v) = &mut outputs.vtk {
                v.tag(backend);
            }
        }
        let run_warnings = backend.warnings();
        for w in &run_warnings[warned..] {
            display.println(&w.to_string());
        }
        warned = run_warnings.len();
        if !warned_early {
            if let Some(early) = early_discharges(&model, &schedule, backend, step) {
                warned_early = true;
                display.println(&format!("warning: {}", early_discharge(&model, early)));
            }
        }
        if let Err(e) = result {
            ending = Ending::Stopped(e.to_string());
            write(backend, &mut outputs, step, Due::All)?;
            break;
        }
        if after.particles == 0 && after.discharged_count >= n0 {
            // Nothing is left to simulate (nor to pour in).
            ending = Ending::AllDischarged;
            write(backend, &mut outputs, step, Due::All)?;
            break;
        }
        // The still-watch looks at output times only, so that chunking (and so
        // checkpoints) changes nothing it sees.
        let output_time = schedule.output.due(step);
        if let Some(r) = watch
            .as_mut()
            .filter(|_| output_time)
            .and_then(|w| w.still(backend).then(|| *w.rule()))
        {
            ending = Ending::Still(r);
            write(backend, &mut outputs, step, Due::All)?;
            break;
        }
        write(backend, &mut outputs, step, Due::Now)?;
        let due = schedule
            .checkpoint
            .is_some_and(|c| c.due(step) && step < total);
        let stop = interrupted.load(Ordering::SeqCst);
        if due || stop {
            save(backend, &outputs, &watch, ke_at_gate, warned, warned_early)?;
        }
        if stop {
            ending = Ending::Interrupted {
                time: after.time,
                step,
            };
            // A last row for whoever reads the files now; a resume cuts it off.
            write(backend, &mut outputs, step, Due::Rest)?;
            break;
        }
        display.update(point(&after));
    }
    display.finish();
    if matches!(ending, Ending::EndTime) && settings.until.is_some() {
        ending = Ending::Until {
            until: model.end_time,
            scene_end,
        };
    }
    finish(super::finish::Finish {
        backend,
        model: &model,
        plan: &plan,
        outputs: &outputs,
        out: &out,
        ending,
        n0,
        fill_mass,
        ke_at_gate,
        wall_time: wall_before + started.elapsed().as_secs_f64(),
        stages_before,
        print: args.print_summary,
        failed: &failed,
    })
}

/// When each output is due: every cadence in whole steps of the model's.
fn schedule_of(model: &Model, settings: &Settings, total: u64) -> Schedule {
    let dt = model.time_step;
    let cadence = |interval: f64| Cadence::new(interval, dt);
    Schedule {
        total,
        output: cadence(model.output.interval),
        trace: settings
            .trace
            .then(|| cadence(model.output.trace_interval.unwrap_or(model.output.interval))),
        vtk: settings.vtk.map(cadence),
        fields: settings.fields.as_ref().map(|f| cadence(f.interval)),
        loads: settings.wall_loads.as_ref().map(|w| LoadPlan::of(w, model)),
        checkpoint: settings.checkpoint_every.map(cadence),
        gate: model.gate_open_time().map(|t| (t / dt).round() as u64),
    }
}

/// The run's first lines: what runs where; with the summary, the model's
/// plan, the time step's reason and the warnings.
fn announce(
    model: &Model,
    n0: usize,
    backend: &dyn Backend,
    out: &Path,
    plan: &[Choice],
    print_summary: bool,
) {
    eprintln!(
        "running '{}' ({} particles, {} s) on {} into {}",
        model.name,
        n0,
        Secs(model.end_time),
        backend.describe(),
        out.display()
    );
    if print_summary {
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
}

/// The discharges before the gate's time, as the summary counts them, once
/// any have left while the gate is still due; `None` when there are none.
fn early_discharges(
    model: &Model,
    schedule: &Schedule,
    backend: &dyn Backend,
    step: u64,
) -> Option<usize> {
    let gate = model.gate_open_time()?;
    let before = schedule.gate.is_some_and(|g| step <= g);
    if !before || backend.query(Fields::NONE).summary.discharged_count == 0 {
        return None;
    }
    let early = backend
        .discharges()
        .iter()
        .filter(|e| e.time < gate)
        .count();
    (early > 0).then_some(early)
}
