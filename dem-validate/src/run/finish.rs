//! The end of a run: `summary.json`, the lines printed, the chart, and the
//! exit status the way the run ended.

use super::files;
use super::outputs::Outputs;
use super::summary::{print_summary, shares, ModelChoice, RunSummary};
use crate::discharge::figures;
use crate::{chart, Failure};
use dem_core::error::Secs;
use dem_core::model::{Choice, StillRule};
use dem_core::{Backend, Fields, Model, StageTimes};
use std::path::Path;

/// How the step loop ended.
pub enum Ending {
    /// At the scene's end_time.
    EndTime,
    /// At `--until`, before or after the scene's own end time.
    Until {
        until: f64,
        scene_end: f64,
    },
    AllDischarged,
    Still(StillRule),
    /// A run error: the numerics ran away, or a guard stopped it.
    Stopped(String),
    Interrupted {
        time: f64,
        step: u64,
    },
}

impl Ending {
    fn status(&self, end_time: f64, out: &Path) -> String {
        match self {
            Ending::EndTime => format!("finished at the scene's end_time, {} s", Secs(end_time)),
            Ending::Until { until, scene_end } => format!(
                "finished at --until {} s, {} the scene's end_time ({} s)",
                Secs(*until),
                if until < scene_end { "before" } else { "after" },
                Secs(*scene_end)
            ),
            Ending::AllDischarged => "finished: every particle discharged".into(),
            Ending::Still(r) => format!(
                "finished: nothing moves any more (every particle slower than {:.2e} m/s for {} s)",
                r.speed,
                Secs(r.duration)
            ),
            Ending::Stopped(e) => format!("stopped: {e}"),
            Ending::Interrupted { time, step } => format!(
                "interrupted at t = {} s (step {step}); resume with `dem-validate run --resume {}`",
                Secs(*time),
                out.display()
            ),
        }
    }
}

/// What the end needs of the run.
pub struct Finish<'a> {
    pub backend: &'a dyn Backend,
    pub model: &'a Model,
    pub plan: &'a [Choice],
    pub outputs: &'a Outputs,
    pub out: &'a Path,
    pub ending: Ending,
    /// Every particle the run will have had, and their mass.
    pub n0: usize,
    pub fill_mass: f64,
    pub ke_at_gate: Option<f64>,
    pub wall_time: f64,
    pub stages_before: StageTimes,
    pub print: bool,
    pub failed: &'a dyn Fn(&Path, std::io::Error) -> Failure,
}

pub fn finish(f: Finish) -> Result<(), Failure> {
    let (backend, model) = (f.backend, f.model);
    let status = f.ending.status(model.end_time, f.out);
    let events = backend.discharges();
    let end = backend.query(Fields::NONE).summary;
    let dt = model.time_step;
    // Every particle is stepped until the step a sink takes it out.
    let particle_steps = events.iter().map(|e| (e.time / dt).round()).sum::<f64>()
        + (end.particles as f64) * end.steps as f64;
    let gate = model.gate_open_time();
    let flow = figures(&events, f.fill_mass, gate.unwrap_or(0.0));
    let at_start = f.n0 - model.pour.len();
    let entered = (end.particles + end.discharged_count).saturating_sub(at_start);
    // The poured particles enter in order: those not in yet are the last.
    let waiting: f64 = model.pour[entered.min(model.pour.len())..]
        .iter()
        .map(|p| p.particle.mass)
        .sum();
    let mut warnings = model.warnings.clone();
    if let Some(early) = gate.map(|t| events.iter().filter(|e| e.time < t).count()) {
        if early > 0 {
            warnings.push(early_discharge(model, early));
        }
    }
    let short = model.pour.len() - entered.min(model.pour.len());
    if short > 0 && model.last_pour_time().is_some_and(|t| t < end.time) {
        warnings.push(format!(
            "the pour fell behind: {short} of its {} particles had not entered by the end \
             (their places were still taken); lower the rate or enlarge the region",
            model.pour.len()
        ));
    }
    let stages = backend.stage_times().plus(&f.stages_before);
    let summary = RunSummary {
        scene: &model.name,
        source: &model.source,
        backend: backend.describe(),
        status: status.clone(),
        particles_at_start: at_start,
        particles_poured: (!model.pour.is_empty()).then_some(entered),
        particles_left: end.particles,
        fill_mass_kg: f.fill_mass,
        mass_in_scene_kg: f.fill_mass - end.discharged_mass - waiting,
        discharged_count: end.discharged_count,
        discharged_mass_kg: end.discharged_mass,
        gate_open_time_s: gate,
        kinetic_energy_at_gate_j: f.ke_at_gate,
        peak_overlap: end.peak_overlap,
        time_step_s: dt,
        time_step_reason: model.time_step_report.as_ref().map(|r| r.reason()),
        warnings: &warnings,
        run_warnings: backend.warnings(),
        flow,
        simulated_time_s: end.time,
        steps: end.steps,
        wall_time_s: f.wall_time,
        particle_steps,
        particle_steps_per_s: particle_steps / f.wall_time.max(1e-9),
        stage_seconds: stages,
        stage_shares: shares(&stages),
        model: f
            .plan
            .iter()
            .map(|c| ModelChoice {
                what: c.what,
                chosen: c.chosen.clone(),
                why: c.why.clone(),
            })
            .collect(),
    };
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    let summary_path = f.out.join("summary.json");
    files::write_whole(&summary_path, json.as_bytes()).map_err(|e| (f.failed)(&summary_path, e))?;
    if f.print {
        for w in &warnings[model.warnings.len()..] {
            eprintln!("warning: {w}");
        }
        print_summary(&summary);
    }
    chart_of(f.out, model, backend, &events, f.fill_mass, end.time);
    if let Some(line) = f.outputs.vtk.as_ref().and_then(|v| v.report()) {
        eprintln!("{line}");
    }
    eprintln!("wrote {}", f.out.display());
    match f.ending {
        Ending::Stopped(_) => Err(Failure::Stopped(format!(
            "{status}\n  what was computed up to then is in {}",
            f.out.display()
        ))),
        Ending::Interrupted { .. } => Err(Failure::Interrupted(format!(
            "{status}\n  what was computed up to then is in {}",
            f.out.display()
        ))),
        _ => Ok(()),
    }
}

/// `discharge.svg`; a chart that fails is a warning, not a stop (the
/// figures are written already).
fn chart_of(
    out: &Path,
    model: &Model,
    backend: &dyn Backend,
    events: &[dem_core::Discharge],
    fill_mass: f64,
    end: f64,
) {
    let mut m = 0.0;
    let mut curve = vec![(0.0, 0.0)];
    for e in events {
        m += e.mass;
        curve.push((e.time, m / fill_mass.max(1e-300)));
    }
    curve.push((end, m / fill_mass.max(1e-300)));
    let svg = out.join("discharge.svg");
    let svg_beside = files::writing(&svg);
    chart::discharge_chart(
        &svg_beside,
        &format!("{}: discharge", model.name),
        &[(backend.describe(), curve)],
        model.gate_open_time(),
    )
    .and_then(|()| std::fs::rename(&svg_beside, &svg).map_err(|e| e.to_string()))
    .unwrap_or_else(|e| eprintln!("warning: {}: chart not written: {e}", svg.display()));
}

/// The warning of particles discharged before the gate opened.
pub fn early_discharge(model: &dem_core::Model, count: usize) -> String {
    let gate = model.gate.as_ref().expect("a gate");
    format!(
        "{count} particles discharged before the gate {} opened at {} s: they may have started \
         outside the walls, or fall past the gate (docs/SCENES.md, \"Start checks\")",
        model.walls[gate.wall].name,
        Secs(gate.time)
    )
}
