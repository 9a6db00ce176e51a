//! What a study hands the report: its section (Markdown, the checks of an
//! expected value against the obtained one, the figures the quick baseline
//! guards) and the Markdown table of its checks.

use std::fmt::Write;

/// One part of the report, as a study wrote it.
pub struct Section {
    pub title: String,
    /// Markdown; figures are linked by file name (they sit beside REPORT.md).
    pub body: String,
    pub checks: Vec<Check>,
    /// Figures the quick suite compares with its baseline.
    pub metrics: Vec<Metric>,
}

/// An expected value against the obtained one.
#[derive(Clone, Debug)]
pub struct Check {
    pub name: String,
    pub expected: String,
    pub obtained: String,
    pub passed: bool,
    /// A failed asserted check fails the suite; the others are reported only.
    pub asserted: bool,
}

impl Check {
    pub fn assert(
        name: impl Into<String>,
        expected: String,
        obtained: String,
        passed: bool,
    ) -> Check {
        Check {
            name: name.into(),
            expected,
            obtained,
            passed,
            asserted: true,
        }
    }

    pub fn report(
        name: impl Into<String>,
        expected: String,
        obtained: String,
        passed: bool,
    ) -> Check {
        Check {
            asserted: false,
            ..Check::assert(name, expected, obtained, passed)
        }
    }

    pub fn verdict(&self) -> &'static str {
        match (self.passed, self.asserted) {
            (true, _) => "pass",
            (false, true) => "**FAIL**",
            (false, false) => "not reproduced",
        }
    }
}

/// A figure of one packing (fill seed) that the quick baseline guards.
#[derive(Clone, Debug)]
pub struct Metric {
    /// Stable across runs, e.g. "hopper/dodecahedra-60/rate_kg_s".
    pub key: String,
    pub packing: u32,
    pub value: f64,
    /// The smallest tolerance the baseline gives it (absolute): for figures
    /// without a spread over packings, or whose spread is too small to measure.
    pub floor: f64,
}

/// A markdown table of checks.
pub fn check_table(checks: &[Check]) -> String {
    let mut s = String::from("| check | expected | obtained | verdict |\n|---|---|---|---|\n");
    for c in checks {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            c.name,
            c.expected,
            c.obtained,
            c.verdict()
        );
    }
    s
}
