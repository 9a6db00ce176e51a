//! The committed baseline of instruction counts (`data/perf/instructions.csv`)
//! and the verdict of a measurement against it. One row per case:
//! `case,instructions,checksum,commit,date,reason`; the reason is the last
//! field and may hold commas. The gate fails when a count grows by more than
//! `LIMIT`; a shrink by as much is a notice that the baseline should come down.

use std::fmt::Write;

/// Growth that fails the gate, as a fraction of the baseline.
pub const LIMIT: f64 = 0.03;

pub const HEADER: &str = "case,instructions,checksum,commit,date,reason";

/// One case's count and the state it ended in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Measurement {
    pub case: String,
    pub instructions: u64,
    /// The workload's checksum of its final state (hex).
    pub checksum: String,
}

/// A baseline row: a measurement and where it came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Row {
    pub measured: Measurement,
    /// The commit measured (`git describe --always --dirty`).
    pub commit: String,
    /// UTC date of the measurement, YYYY-MM-DD.
    pub date: String,
    pub reason: String,
}

/// Reads the rows; `file` names the file in errors.
pub fn parse(text: &str, file: &str) -> Result<Vec<Row>, String> {
    let mut rows: Vec<Row> = Vec::new();
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, h)) if h.trim() == HEADER => {}
        _ => {
            return Err(format!(
                "{file}: line 1 is not the header `{HEADER}`\n  fix: restore the header \
                 (or make the file anew: scripts/instruction-gate.sh --update \"why\")"
            ))
        }
    }
    for (i, line) in lines {
        let at = format!("{file}:{}", i + 1);
        let f: Vec<&str> = line.splitn(6, ',').map(str::trim).collect();
        if f.len() != 6 {
            return Err(format!(
                "{at}: {} fields, expected 6 ({HEADER})\n  fix: complete the row",
                f.len()
            ));
        }
        let instructions = f[1].parse::<u64>().map_err(|_| {
            format!(
                "{at}: instructions `{}` is not a whole number\n  fix: write the count in digits",
                f[1]
            )
        })?;
        if rows.iter().any(|r| r.measured.case == f[0]) {
            return Err(format!(
                "{at}: case {} is listed twice\n  fix: keep one row",
                f[0]
            ));
        }
        rows.push(Row {
            measured: Measurement {
                case: f[0].to_string(),
                instructions,
                checksum: f[2].to_string(),
            },
            commit: f[3].to_string(),
            date: f[4].to_string(),
            reason: f[5].to_string(),
        });
    }
    Ok(rows)
}

pub fn render(rows: &[Row]) -> String {
    let mut s = format!("{HEADER}\n");
    for r in rows {
        let m = &r.measured;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{}",
            m.case,
            m.instructions,
            m.checksum,
            r.commit,
            r.date,
            r.reason.replace('\n', " ")
        );
    }
    s
}

/// The baseline after `--update`: the measured cases replaced (in the
/// measurement's order), the others kept as they were.
pub fn updated(
    old: &[Row],
    now: &[Measurement],
    commit: &str,
    date: &str,
    reason: &str,
) -> Vec<Row> {
    let mut rows: Vec<Row> = now
        .iter()
        .map(|m| Row {
            measured: m.clone(),
            commit: commit.to_string(),
            date: date.to_string(),
            reason: reason.to_string(),
        })
        .collect();
    rows.extend(
        old.iter()
            .filter(|r| !now.iter().any(|m| m.case == r.measured.case))
            .cloned(),
    );
    rows
}

/// What the gate says of one case.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// Within the limit either way.
    Ok,
    /// Grew by more than the limit: the gate fails.
    Grew,
    /// Shrank by more than the limit: lower the baseline (not a failure).
    Shrank,
    /// No baseline row: the gate fails until one is written.
    New,
}

pub struct Line {
    pub case: String,
    pub baseline: Option<u64>,
    pub now: u64,
    /// (now - baseline) / baseline.
    pub change: Option<f64>,
    pub verdict: Verdict,
    /// The final state differs from the baseline's.
    pub results_changed: bool,
}

pub struct Judgement {
    pub lines: Vec<Line>,
    /// Baseline rows of cases this build does not have (a renamed or removed case).
    pub stale: Vec<String>,
}

impl Judgement {
    pub fn fails(&self) -> bool {
        !self.stale.is_empty()
            || self
                .lines
                .iter()
                .any(|l| matches!(l.verdict, Verdict::Grew | Verdict::New))
    }
}

/// `now` against `baseline`; `known` are the case names this build has.
pub fn judge(baseline: &[Row], now: &[Measurement], known: &[&str]) -> Judgement {
    let lines = now
        .iter()
        .map(|m| {
            let base = baseline.iter().find(|r| r.measured.case == m.case);
            let b = base.map(|r| r.measured.instructions);
            let change = b.map(|b| (m.instructions as f64 - b as f64) / b.max(1) as f64);
            let verdict = match change {
                None => Verdict::New,
                Some(c) if c > LIMIT => Verdict::Grew,
                Some(c) if c < -LIMIT => Verdict::Shrank,
                Some(_) => Verdict::Ok,
            };
            Line {
                case: m.case.clone(),
                baseline: b,
                now: m.instructions,
                change,
                verdict,
                results_changed: base.is_some_and(|r| r.measured.checksum != m.checksum),
            }
        })
        .collect();
    let stale = baseline
        .iter()
        .map(|r| r.measured.case.clone())
        .filter(|c| !known.contains(&c.as_str()))
        .collect();
    Judgement { lines, stale }
}

/// Digits in groups of three: 515,500,849.
pub fn grouped(n: u64) -> String {
    let digits = n.to_string();
    let mut s = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            s.push(',');
        }
        s.push(c);
    }
    s
}

/// The table the gate prints, with what to do under it.
pub fn table(j: &Judgement) -> String {
    let mut s = format!(
        "{:<20} {:>15} {:>15} {:>8}  verdict\n",
        "case", "baseline", "now", "change"
    );
    for l in &j.lines {
        let verdict = match l.verdict {
            Verdict::Ok => "ok",
            Verdict::Grew => "FAIL: grew",
            Verdict::Shrank => "ok, shrank: lower the baseline",
            Verdict::New => "FAIL: no baseline",
        };
        let _ = writeln!(
            s,
            "{:<20} {:>15} {:>15} {:>8}  {verdict}{}",
            l.case,
            l.baseline.map_or("-".into(), grouped),
            grouped(l.now),
            l.change
                .map_or("-".into(), |c| format!("{:+.2}%", 100.0 * c)),
            if l.results_changed {
                " (final state differs from the baseline's)"
            } else {
                ""
            }
        );
    }
    let pct = 100.0 * LIMIT;
    let update = "scripts/instruction-gate.sh --update \"why the count moved\"";
    if j.lines.iter().any(|l| l.verdict == Verdict::Grew) {
        let _ = writeln!(
            s,
            "a count grew by more than {pct}%: find the cause (callgrind_annotate on the files \
             kept in the output folder), or, if the growth is the price of a wanted change, \
             raise the baseline in a commit that says why: {update}"
        );
    }
    if j.lines.iter().any(|l| l.verdict == Verdict::New) {
        let _ = writeln!(s, "a case has no baseline row: write one with {update}");
    }
    if j.lines.iter().any(|l| l.verdict == Verdict::Shrank) {
        let _ = writeln!(
            s,
            "notice: a count shrank by more than {pct}%: lower the baseline so that the gain is \
             kept, {update}"
        );
    }
    if j.lines.iter().any(|l| l.results_changed) {
        let _ = writeln!(
            s,
            "notice: a final state differs from the baseline's (its checksum): expected after a \
             change of the physics or of the order of the sums, a surprise after a pure speed-up"
        );
    }
    for c in &j.stale {
        let _ = writeln!(
            s,
            "the baseline lists case {c}, which this build does not have: remove its row (or \
             rename it) in a commit that says why"
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(case: &str, instructions: u64) -> Measurement {
        Measurement {
            case: case.into(),
            instructions,
            checksum: "00ff".into(),
        }
    }

    fn baseline(cases: &[(&str, u64)]) -> Vec<Row> {
        let now: Vec<_> = cases.iter().map(|&(c, n)| m(c, n)).collect();
        updated(
            &[],
            &now,
            "abc1234",
            "2026-12-16",
            "first count, with a comma",
        )
    }

    const KNOWN: [&str; 2] = ["a", "b"];

    /// The limit is a strict bound: 3.1 % more fails, 2.9 % more passes.
    #[test]
    fn growth_beyond_the_limit_fails_and_within_it_passes() {
        let base = baseline(&[("a", 1_000_000), ("b", 1_000_000)]);
        let j = judge(&base, &[m("a", 1_031_000), m("b", 1_029_000)], &KNOWN);
        assert_eq!(j.lines[0].verdict, Verdict::Grew);
        assert_eq!(j.lines[1].verdict, Verdict::Ok);
        assert!(j.fails());
        assert!(table(&j).contains("FAIL: grew"));
        let j = judge(&base, &[m("a", 1_029_000), m("b", 1_000_000)], &KNOWN);
        assert!(!j.fails());
    }

    #[test]
    fn a_shrink_is_a_notice_not_a_failure() {
        let base = baseline(&[("a", 1_000_000)]);
        let j = judge(&base, &[m("a", 900_000)], &KNOWN);
        assert_eq!(j.lines[0].verdict, Verdict::Shrank);
        assert!(!j.fails());
        assert!(table(&j).contains("lower the baseline"));
    }

    #[test]
    fn a_case_without_a_row_fails_and_a_row_without_a_case_fails() {
        let base = baseline(&[("a", 10), ("gone", 10)]);
        let j = judge(&base, &[m("a", 10), m("b", 10)], &KNOWN);
        assert_eq!(j.lines[1].verdict, Verdict::New);
        assert_eq!(j.stale, vec!["gone".to_string()]);
        assert!(j.fails());
    }

    #[test]
    fn a_changed_checksum_is_shown() {
        let base = baseline(&[("a", 10)]);
        let mut now = m("a", 10);
        now.checksum = "0100".into();
        let j = judge(&base, &[now], &KNOWN);
        assert!(!j.fails());
        assert!(j.lines[0].results_changed);
        assert!(table(&j).contains("final state differs"));
    }

    #[test]
    fn the_file_round_trips_and_an_update_keeps_the_cases_not_measured() {
        let base = baseline(&[("a", 10), ("b", 20)]);
        let text = render(&base);
        assert_eq!(parse(&text, "f.csv").unwrap(), base);
        let new = updated(&base, &[m("b", 25)], "def5678", "2026-12-17", "faster");
        assert_eq!(new[0].measured.instructions, 25);
        assert_eq!(new[0].reason, "faster");
        assert_eq!(new[1], base[0]);
    }

    #[test]
    fn a_bad_file_names_its_line() {
        let e = parse("case,x\n", "f.csv").unwrap_err();
        assert!(e.contains("f.csv: line 1"), "{e}");
        let e = parse(&format!("{HEADER}\na,12x,0,c,d,r\n"), "f.csv").unwrap_err();
        assert!(e.contains("f.csv:2"), "{e}");
        let e = parse(&format!("{HEADER}\na,12,0\n"), "f.csv").unwrap_err();
        assert!(e.contains("3 fields"), "{e}");
    }

    #[test]
    fn counts_print_in_groups_of_three() {
        assert_eq!(grouped(515_500_849), "515,500,849");
        assert_eq!(grouped(12), "12");
        assert_eq!(grouped(1000), "1,000");
    }
}
