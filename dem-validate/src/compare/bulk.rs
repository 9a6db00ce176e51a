//! Check 3 of `compare`: the bulk behaviour of a scene with a sink. The
//! candidate's discharge figures must lie in the 99 % prediction interval of the
//! reference's over several packings, widened by the figures' counting noise
//! (docs/COMPARE.md, "Check 3").

use dem_core::tolerance::{t995, Z995};
use dem_core::Model;

use super::drive::RunLog;
use super::report::{BulkCheck, FigureCheck, RunFigures};
use crate::discharge::figures;

pub(super) fn run_figures(seed: u64, log: &RunLog, model: &Model) -> RunFigures {
    let fill = model.total_mass();
    RunFigures {
        seed,
        status: log.stopped.clone().unwrap_or_else(|| "finished".into()),
        fill_mass_kg: fill,
        discharged_count: log.discharges.len(),
        flow: figures(&log.discharges, fill, model.gate_open_time.unwrap_or(0.0)),
        wall_time_s: log.wall_time_s,
    }
}

/// Check 3: each figure of the candidate's runs against the reference's packings.
pub(super) fn check(refs: Vec<RunFigures>, cands: Vec<RunFigures>, n: usize) -> BulkCheck {
    let figs = bulk_figures(&refs, &cands, n);
    let stopped = cands.iter().any(|c| c.status != "finished");
    let failed = stopped || figs.iter().any(|f| f.status == "failed");
    let comparable = figs.iter().filter(|f| f.status != "not comparable").count();
    BulkCheck {
        status: if failed { "failed" } else { "passed" }.into(),
        note: format!(
            "{} reference packings, candidate at {}; {comparable} of {} figures comparable{}",
            refs.len(),
            cands.len(),
            figs.len(),
            if stopped { "; the candidate run stopped" } else { "" }
        ),
        rule: "each candidate figure in mean +- (t_{K-1, 0.995} sd sqrt(1 + 1/K) + 2.576 sd_count) of the K reference packings: the 99 % prediction interval of one more packing, plus the 99 % range of the figure's counting (Poisson) noise, which 2 or 3 packings may by chance not show",
        reference: refs,
        candidate: cands,
        figures: figs,
    }
}

/// Reads one figure of a run.
type FigureOf = fn(&RunFigures) -> Option<f64>;

fn bulk_figures(reference: &[RunFigures], candidate: &[RunFigures], n: usize) -> Vec<FigureCheck> {
    let mean_mass = reference[0].fill_mass_kg / n.max(1) as f64;
    let pick: [(&'static str, FigureOf); 4] = [
        ("steady_rate_kg_s", |r| r.flow.steady_rate_kg_s),
        ("t50_s", |r| r.flow.t50_s),
        ("t90_s", |r| r.flow.t90_s),
        ("residual_fraction", |r| Some(r.flow.residual_fraction)),
    ];
    let k = reference.len();
    let mut out = Vec::new();
    for (name, f) in pick {
        let refs: Vec<Option<f64>> = reference.iter().map(f).collect();
        let cands: Vec<Option<f64>> = candidate.iter().map(f).collect();
        // Counting (Poisson) noise of the figure, the floor of the spread that 2 or 3
        // packings may by chance not show: a discharge count c has sd sqrt(c) particles;
        // the time of the k-th discharge of a stream of lambda particles/s has sd
        // sqrt(k) / lambda; a rate fitted over n discharges has sd rate / sqrt(n).
        let rates: Vec<f64> = reference
            .iter()
            .filter_map(|r| r.flow.steady_rate_particles_s)
            .collect();
        let lambda = (!rates.is_empty()).then(|| rates.iter().sum::<f64>() / rates.len() as f64);
        let mean_count = reference
            .iter()
            .map(|r| r.discharged_count as f64)
            .sum::<f64>()
            / k as f64;
        let resolution = match name {
            "steady_rate_kg_s" => reference
                .iter()
                .filter_map(|r| r.flow.steady_rate_kg_s)
                .next()
                .map(|r| r / (0.6 * mean_count).max(1.0).sqrt()),
            "t50_s" => lambda.map(|l| (0.5 * n as f64).sqrt() / l),
            "t90_s" => lambda.map(|l| (0.9 * n as f64).sqrt() / l),
            _ => {
                Some(mean_count.max(1.0).sqrt() * mean_mass / reference[0].fill_mass_kg.max(1e-300))
            }
        }
        .map(|sd| Z995 * sd);
        let t = t995(k.saturating_sub(1));
        let mut fc = FigureCheck {
            name,
            reference: refs.clone(),
            mean: None,
            sd: None,
            t,
            resolution,
            low: None,
            high: None,
            candidate: cands.clone(),
            status: "not comparable".into(),
        };
        let all: Option<Vec<f64>> = refs.iter().copied().collect();
        match all {
            Some(v) if k >= 2 => {
                let mean = v.iter().sum::<f64>() / k as f64;
                let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (k - 1) as f64;
                let sd = var.sqrt();
                let w = t * sd * (1.0 + 1.0 / k as f64).sqrt() + resolution.unwrap_or(0.0);
                fc.mean = Some(mean);
                fc.sd = Some(sd);
                fc.low = Some(mean - w);
                fc.high = Some(mean + w);
                let inside = cands
                    .iter()
                    .all(|c| c.is_some_and(|c| c >= mean - w && c <= mean + w));
                fc.status = if inside { "passed" } else { "failed" }.into();
            }
            _ => {
                // Some reference run did not reach the figure: it cannot be compared.
                if refs.iter().all(|r| r.is_none()) && cands.iter().any(|c| c.is_some()) {
                    fc.status = "failed".into();
                }
            }
        }
        out.push(fc);
    }
    out
}
