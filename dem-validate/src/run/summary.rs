//! What a finished (or stopped) run reports: summary.json and the lines
//! printed at the end.

use crate::discharge::FlowFigures;
use crate::Precision;
use dem_core::model::Choice;
use dem_core::{Backend, StageTimes};
use serde::Serialize;

#[derive(Serialize)]
pub struct RunSummary<'a> {
    pub scene: &'a str,
    pub source: &'a str,
    pub backend: String,
    pub status: String,
    pub particles_at_start: usize,
    /// Particles a `Pour` has let in so far (absent without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particles_poured: Option<usize>,
    pub particles_left: usize,
    pub fill_mass_kg: f64,
    /// The mass in the scene at the end: the fill, less what was discharged
    /// and what a pour had still to bring in (the weight wall loads carry).
    pub mass_in_scene_kg: f64,
    pub discharged_count: usize,
    pub discharged_mass_kg: f64,
    pub gate_open_time_s: Option<f64>,
    pub kinetic_energy_at_gate_j: Option<f64>,
    /// Deepest overlap of the run, as a fraction of the smaller radius.
    pub peak_overlap: f64,
    pub time_step_s: f64,
    /// Why this step: chosen or given, its steps per contact, the stability limit.
    pub time_step_reason: Option<String>,
    /// What the scene's load found worth a warning (a borderline time step),
    /// and the run (discharges before the gate, a pour that fell behind).
    pub warnings: &'a [String],
    /// Guards that tripped in a run told to go on (`limits.on_breach: Warn`), once per kind.
    pub run_warnings: Vec<dem_core::error::RunWarning>,
    pub flow: FlowFigures,
    pub simulated_time_s: f64,
    pub steps: u64,
    pub wall_time_s: f64,
    pub particle_steps: f64,
    pub particle_steps_per_s: f64,
    pub stage_seconds: StageTimes,
    /// Each stage's share of the step time.
    pub stage_shares: Vec<(&'static str, f64)>,
    /// The model the scene compiled into (`dem_core::model::plan`).
    pub model: Vec<ModelChoice>,
}

#[derive(Serialize)]
pub struct ModelChoice {
    pub what: &'static str,
    pub chosen: String,
    pub why: String,
}

pub fn print_summary(s: &RunSummary) {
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
    if let Some(n) = s.particles_poured {
        println!("poured in        {n} particles");
    }
    println!(
        "in the scene     {:.4e} kg at the end (weight {:.4e} N at 9.81 m/s^2)",
        s.mass_in_scene_kg,
        9.81 * s.mass_in_scene_kg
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
        "t50 / t90        {} / {} {}",
        t(s.flow.t50_s),
        t(s.flow.t90_s),
        if s.gate_open_time_s.is_some() {
            "after the gate"
        } else {
            "from the start"
        }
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
pub fn precision_choice(backend: &dyn Backend, asked: Option<Precision>) -> Choice {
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
pub fn shares(t: &StageTimes) -> Vec<(&'static str, f64)> {
    let total: f64 = t.named().iter().map(|(_, s)| s).sum();
    t.named()
        .iter()
        .filter(|(_, s)| *s > 0.0)
        .map(|&(name, s)| (name, s / total))
        .collect()
}
