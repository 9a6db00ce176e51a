//! The quick suite's guard: its figures against a stored baseline. The
//! baseline is made by the quick suite itself over several packings
//! (`suite --quick --packings 3 --write-baseline`): it keeps each figure of
//! packing 1 (the one CI runs) and the spread over the packings, and the
//! tolerance is 3 standard deviations of that spread (a change of the physics
//! that moves a figure by more than packing noise fails CI; a harmless change
//! of the order of evaluation does not), and never less than the floor the
//! study gives the figure (for figures without a spread of their own: the
//! verification headlines, Beverloo series of one packing each).

use super::section::{check_table, Check, Section};
use crate::Failure;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

#[derive(Serialize, Deserialize)]
struct Baseline {
    how_made: String,
    figures: BTreeMap<String, Figure>,
}

#[derive(Serialize, Deserialize)]
struct Figure {
    value: f64,
    spread_sd: f64,
    packings: usize,
    tolerance: f64,
}

/// The comparison, for the report.
pub struct BaselineResult {
    pub checks: Vec<Check>,
    pub markdown: String,
}

fn grouped(sections: &[Section]) -> BTreeMap<String, Vec<(u32, f64, f64)>> {
    let mut m: BTreeMap<String, Vec<(u32, f64, f64)>> = BTreeMap::new();
    for s in sections {
        for x in &s.metrics {
            m.entry(x.key.clone())
                .or_default()
                .push((x.packing, x.value, x.floor));
        }
    }
    m
}

/// Whether a baseline key belongs to one of the studies run.
fn chosen(key: &str, studies: &[&str]) -> bool {
    studies.iter().any(|s| key.starts_with(&format!("{s}/")))
}

pub fn write(path: &Path, sections: &[Section], packings: u32) -> Result<BaselineResult, Failure> {
    if packings < 3 {
        return Err(Failure::BadInput(format!(
            "--write-baseline with {packings} packing(s): the tolerances come from the spread \
             of the packings\n  fix: add --packings 3"
        )));
    }
    let mut figures = BTreeMap::new();
    for (key, values) in grouped(sections) {
        let Some(&(_, first, floor)) = values.iter().find(|(p, _, _)| *p == 1) else {
            continue;
        };
        let n = values.len();
        let (_, sd) = super::stats::mean_sd(&values.iter().map(|v| v.1).collect::<Vec<_>>());
        let tolerance = (3.0 * sd).max(floor).max(1e-9 * first.abs());
        figures.insert(
            key,
            Figure {
                value: first,
                spread_sd: sd,
                packings: n,
                tolerance,
            },
        );
    }
    let b = Baseline {
        how_made: format!(
            "dem-validate suite --quick --packings {packings} --write-baseline: value = packing 1 \
             (what CI runs), spread_sd = standard deviation over the packings that have the \
             figure, tolerance = max(3 spread_sd, the study's floor for the figure)"
        ),
        figures,
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| crate::io_failure(dir, e))?;
    }
    let text = serde_json::to_string_pretty(&b).expect("baseline serialises");
    std::fs::write(path, text).map_err(|e| crate::io_failure(path, e))?;
    Ok(BaselineResult {
        checks: Vec::new(),
        markdown: format!(
            "## Quick baseline\n\nWritten to `{}` ({} figures).",
            path.display(),
            b.figures.len()
        ),
    })
}

pub fn check(
    path: &Path,
    sections: &[Section],
    studies: &[&str],
) -> Result<BaselineResult, Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Failure::BadInput(format!(
            "{}: cannot read the quick baseline: {e}\n  fix: run from the repository root, or \
             make one with `dem-validate suite --quick --packings 3 --write-baseline`",
            path.display()
        ))
    })?;
    let b: Baseline = serde_json::from_str(&text).map_err(|e| {
        Failure::BadInput(format!(
            "{}: line {}, column {}: not a baseline: {e}\n  fix: make it again with \
             `dem-validate suite --quick --packings 3 --write-baseline`",
            path.display(),
            e.line(),
            e.column()
        ))
    })?;
    let now = grouped(sections);
    let mut checks = Vec::new();
    for (key, f) in b.figures.iter().filter(|(k, _)| chosen(k, studies)) {
        let got = now
            .get(key)
            .and_then(|v| v.iter().find(|(p, _, _)| *p == 1))
            .map(|v| v.1);
        checks.push(match got {
            Some(v) => Check::assert(
                format!("baseline {key}"),
                format!("{:.6e} ± {:.2e}", f.value, f.tolerance),
                format!("{v:.6e}"),
                (v - f.value).abs() <= f.tolerance,
            ),
            None => Check::assert(
                format!("baseline {key}"),
                format!("{:.6e}", f.value),
                "not produced".into(),
                false,
            ),
        });
    }
    for key in now.keys().filter(|k| !b.figures.contains_key(*k)) {
        checks.push(Check::report(
            format!("baseline {key}"),
            "in the baseline".into(),
            "not in the baseline: write it again".into(),
            false,
        ));
    }
    let mut md = format!(
        "## Quick baseline\n\nAgainst `{}` ({}).\n\n",
        path.display(),
        b.how_made
    );
    let failed: Vec<&Check> = checks.iter().filter(|c| !c.passed).collect();
    let _ = writeln!(
        md,
        "{} of {} figures within tolerance.",
        checks.len() - failed.len(),
        checks.len()
    );
    if !failed.is_empty() {
        md.push('\n');
        md.push_str(&check_table(
            &failed.into_iter().cloned().collect::<Vec<_>>(),
        ));
    }
    Ok(BaselineResult {
        checks,
        markdown: md,
    })
}
