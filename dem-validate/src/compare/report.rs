//! The report of `compare`: its types (what compare.json holds, field for
//! field), the table printed on the terminal, compare.json itself and the
//! message of a failed check.

use serde::Serialize;
use std::path::{Path, PathBuf};

use crate::discharge::FlowFigures;
use crate::{io_failure, Failure};

#[derive(Serialize, Default, Clone)]
pub(super) struct ErrorStats {
    /// Particles compared.
    pub(super) count: usize,
    /// max and median of |candidate - reference| / tolerance (pass: max <= 1).
    pub(super) max_ratio: f64,
    pub(super) median_ratio: f64,
    /// max and median of |candidate - reference| / scale, scale = max(|reference|, m g)
    /// for forces and that times the radius for torques.
    pub(super) max_relative: f64,
    pub(super) median_relative: f64,
    /// The particle with the largest ratio, its error and tolerance.
    pub(super) worst_id: Option<u32>,
    pub(super) worst_error: f64,
    pub(super) worst_tolerance: f64,
    pub(super) worst_reference: f64,
    pub(super) out_of_tolerance: usize,
}

#[derive(Serialize)]
pub(super) struct SnapshotResult {
    pub(super) label: String,
    pub(super) time_s: f64,
    pub(super) particles_reference: usize,
    pub(super) particles_candidate: usize,
    pub(super) same_ids: bool,
    pub(super) contacts_reference: usize,
    pub(super) contacts_candidate: usize,
    /// Pairs (and particle-wall element contacts) within 2 delta_d of touching: the
    /// most by which the two contact counts may differ.
    pub(super) marginal_contacts: usize,
    /// The contacts the geometric pass of the tolerance found (a cross-check).
    pub(super) contacts_geometric: usize,
    pub(super) force: ErrorStats,
    pub(super) torque: ErrorStats,
    pub(super) passed: bool,
    pub(super) problems: Vec<String>,
}

#[derive(Serialize)]
pub(super) struct ForceCheck {
    pub(super) passed: bool,
    pub(super) rule: &'static str,
    pub(super) snapshots: Vec<SnapshotResult>,
}

#[derive(Serialize, Default)]
pub(super) struct TrajectoryCheck {
    /// "passed", "failed" or "skipped".
    pub(super) status: String,
    pub(super) note: String,
    pub(super) samples: usize,
    pub(super) sample_interval_s: f64,
    /// Largest |x_c - x_r| / r over particles and samples.
    pub(super) max_position_deviation_over_radius: f64,
    pub(super) max_position_deviation_m: f64,
    /// Largest |v_c - v_r| + r |w_c - w_r|, m/s.
    pub(super) max_velocity_deviation_m_s: f64,
    /// Largest deviation / bound (position and velocity); pass: <= 1 throughout.
    pub(super) max_ratio: f64,
    /// First sample time at which they parted by more than the bound.
    pub(super) parted_at_s: Option<f64>,
    pub(super) position_bound_at_end_m: f64,
    pub(super) velocity_bound_at_end_m_s: f64,
    pub(super) candidate_status: String,
}

#[derive(Serialize, Clone)]
pub(super) struct RunFigures {
    pub(super) seed: u64,
    pub(super) status: String,
    pub(super) fill_mass_kg: f64,
    pub(super) discharged_count: usize,
    pub(super) flow: FlowFigures,
    pub(super) wall_time_s: f64,
}

#[derive(Serialize, Default)]
pub(super) struct FigureCheck {
    pub(super) name: &'static str,
    pub(super) reference: Vec<Option<f64>>,
    pub(super) candidate: Vec<Option<f64>>,
    /// Mean and sd of the reference's packings.
    pub(super) mean: Option<f64>,
    pub(super) sd: Option<f64>,
    pub(super) candidate_mean: Option<f64>,
    /// candidate_mean - mean.
    pub(super) difference: Option<f64>,
    /// Pooled sd of both backends' packings, its degrees of freedom K_r + K_c - 2.
    pub(super) sd_pooled: Option<f64>,
    pub(super) df: Option<usize>,
    /// Student t quantiles: two-sided 99 % (the test) and one-sided 80 % (the power).
    pub(super) t: Option<f64>,
    pub(super) t_power: Option<f64>,
    /// One discharge's resolution of the figure, added to the allowed difference.
    pub(super) floor: Option<f64>,
    /// The largest |difference| that passes, and mean -+ that.
    pub(super) allowed: Option<f64>,
    pub(super) low: Option<f64>,
    pub(super) high: Option<f64>,
    /// The smallest shift of the candidate's mean detected with 80 % power, in the
    /// figure's units and in % of the reference's mean.
    pub(super) delta_min: Option<f64>,
    pub(super) delta_min_percent: Option<f64>,
    /// "passed", "failed" or "not comparable" (some run did not reach the figure).
    pub(super) status: String,
}

#[derive(Serialize, Default)]
pub(super) struct BulkCheck {
    pub(super) status: String,
    pub(super) note: String,
    pub(super) rule: &'static str,
    /// Of the test, and its power at delta_min.
    pub(super) confidence: f64,
    pub(super) power: f64,
    pub(super) reference: Vec<RunFigures>,
    pub(super) candidate: Vec<RunFigures>,
    pub(super) figures: Vec<FigureCheck>,
}

#[derive(Serialize)]
pub(super) struct Report {
    pub(super) scene: String,
    pub(super) source: String,
    pub(super) reference: String,
    pub(super) candidate: String,
    pub(super) particles: usize,
    pub(super) end_time_s: f64,
    pub(super) time_step_s: f64,
    pub(super) perturb_stiffness: Option<f64>,
    pub(super) perturb_friction: Option<f64>,
    pub(super) forces: ForceCheck,
    pub(super) trajectories: TrajectoryCheck,
    pub(super) bulk: BulkCheck,
    pub(super) passed: bool,
    pub(super) failed: Vec<String>,
    pub(super) wall_time_s: f64,
}

/// Writes compare.json into `out`; returns its path.
pub(super) fn write(report: &Report, out: &Path) -> Result<PathBuf, Failure> {
    let path = out.join("compare.json");
    let json = serde_json::to_string_pretty(report).expect("the report serialises");
    std::fs::write(&path, json).map_err(|e| io_failure(&path, e))?;
    Ok(path)
}

/// The message of a failed compare: the checks out of tolerance, each problem,
/// and where the details are.
pub(super) fn failure_message(report: &Report, path: &Path) -> String {
    let mut msg = format!("out of tolerance: {}", report.failed.join(", "));
    for s in &report.forces.snapshots {
        for p in &s.problems {
            msg.push_str(&format!(
                "\n  check 1 at {} (t = {:.4} s): {p}",
                s.label, s.time_s
            ));
        }
    }
    if report.trajectories.status == "failed" {
        msg.push_str(&format!("\n  check 2: {}", report.trajectories.note));
    }
    for f in &report.bulk.figures {
        if f.status == "failed" {
            msg.push_str(&format!(
                "\n  check 3: {} of the candidate {} against the reference's {}: difference {} beyond the allowed {} ({} reference packings, {} of the candidate)",
                f.name,
                fmt_opt(f.candidate_mean),
                fmt_opt(f.mean),
                fmt_opt(f.difference),
                fmt_opt(f.allowed),
                f.reference.len(),
                f.candidate.len()
            ));
        }
    }
    msg.push_str(&format!("\n  details in {}", path.display()));
    msg
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.4e}"))
}

pub(super) fn print(r: &Report, path: &Path) {
    println!(
        "scene      {} ({}), {} particles, {} s",
        r.scene, r.source, r.particles, r.end_time_s
    );
    println!("reference  {}", r.reference);
    println!("candidate  {}", r.candidate);
    if let Some(f) = r.perturb_stiffness {
        println!("self-test  candidate stiffness x {f}: check 1 should fail");
    }
    if let Some(f) = r.perturb_friction {
        println!("self-test  candidate friction x {f}: check 3 should fail");
    }
    println!();
    println!("check 1: forces and torques on identical states");
    println!(
        "  {:<22} {:>8} {:>6} {:>15} {:>9} {:>10} {:>10} {:>10} {:>10}  result",
        "snapshot",
        "t (s)",
        "parts",
        "contacts r/c",
        "marginal",
        "F max/tol",
        "F med/tol",
        "T max/tol",
        "F max rel"
    );
    for s in &r.forces.snapshots {
        println!(
            "  {:<22} {:>8.4} {:>6} {:>15} {:>9} {:>10.3e} {:>10.3e} {:>10.3e} {:>10.3e}  {}",
            s.label,
            s.time_s,
            s.particles_reference,
            format!("{}/{}", s.contacts_reference, s.contacts_candidate),
            s.marginal_contacts,
            s.force.max_ratio,
            s.force.median_ratio,
            s.torque.max_ratio,
            s.force.max_relative,
            if s.passed { "pass" } else { "FAIL" }
        );
        for p in &s.problems {
            println!("      {p}");
        }
    }
    let t = &r.trajectories;
    println!();
    println!("check 2: trajectories   {}", t.status);
    if t.status != "skipped" {
        println!(
            "  {} samples every {:.3e} s; max |dx| = {:.3e} m ({:.3e} r), max |dv| = {:.3e} m/s; max deviation/bound {:.3e}",
            t.samples,
            t.sample_interval_s,
            t.max_position_deviation_m,
            t.max_position_deviation_over_radius,
            t.max_velocity_deviation_m_s,
            t.max_ratio
        );
        println!(
            "  bound at the end: {:.3e} m, {:.3e} m/s; parted: {}",
            t.position_bound_at_end_m,
            t.velocity_bound_at_end_m_s,
            t.parted_at_s
                .map_or("no".into(), |t| format!("at {t:.6} s"))
        );
    }
    println!("  {}", t.note);
    let b = &r.bulk;
    println!();
    println!("check 3: bulk discharge   {}", b.status);
    println!("  {}", b.note);
    if !b.figures.is_empty() {
        println!(
            "  {:<18} {:>24} {:>11} {:>11} {:>10} {:>21}  result",
            "figure",
            "reference mean +- sd",
            "candidate",
            "difference",
            "allowed",
            "delta_min (80 %)"
        );
        let num = |v: Option<f64>| v.map_or("-".into(), |x| format!("{x:.4}"));
        for f in &b.figures {
            println!(
                "  {:<18} {:>24} {:>11} {:>11} {:>10} {:>21}  {}",
                f.name,
                match (f.mean, f.sd) {
                    (Some(m), Some(s)) => format!("{m:.4} +- {s:.4}"),
                    _ => "-".into(),
                },
                num(f.candidate_mean),
                f.difference.map_or("-".into(), |x| format!("{x:+.4}")),
                f.allowed.map_or("-".into(), |x| format!("+-{x:.4}")),
                match (f.delta_min, f.delta_min_percent) {
                    (Some(d), Some(p)) => format!("{d:.4} ({p:.1} %)"),
                    (Some(d), None) => format!("{d:.4}"),
                    _ => "-".into(),
                },
                f.status
            );
        }
        println!(
            "  pooled two-sample t at {:.0} %, power {:.0} % at delta_min; per-packing figures in compare.json",
            100.0 * b.confidence,
            100.0 * b.power
        );
    }
    println!();
    println!(
        "{} in {:.1} s; wrote {}",
        if r.passed {
            "all checks passed"
        } else {
            "FAILED"
        },
        r.wall_time_s,
        path.display()
    );
}
