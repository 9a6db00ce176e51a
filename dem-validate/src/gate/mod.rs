//! `dem-validate gate`: the instruction-count regression gate. Each workload
//! (`dem-validate workload`) runs under callgrind, its step loop's instruction
//! count is compared with the committed baseline (`data/perf/instructions.csv`),
//! and the gate fails (exit 1) when a count grows by more than 3 %. Instruction
//! counts do not depend on the load of a shared machine, as seconds do
//! (docs/DESIGN.md, docs/BENCHMARKS.md "Instruction-count gate").

mod baseline;
mod callgrind;

use crate::Failure;
use baseline::{Judgement, Measurement, Row};
use clap::Args;
use dem_workloads::Case;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct GateArgs {
    /// The committed counts.
    #[arg(long, default_value = "data/perf/instructions.csv")]
    pub baseline: PathBuf,
    /// Rewrite the baseline with this run's counts, for the reason given (the
    /// commit that changes the file says it too).
    #[arg(long, value_name = "REASON")]
    pub update: Option<String>,
    /// Run each case this many times and check that the counts agree.
    #[arg(long, default_value_t = 1)]
    pub repeat: u32,
    /// Only these cases [default: all].
    #[arg(long = "case", value_name = "NAME")]
    pub cases: Vec<String>,
    /// Read the counts from this file (the baseline's format; `measured.csv` of an
    /// earlier run) instead of running callgrind.
    #[arg(long, value_name = "CSV")]
    pub measured: Option<PathBuf>,
    /// The valgrind program.
    #[arg(long, default_value = "valgrind")]
    pub valgrind: String,
    /// Where callgrind's files and `measured.csv` go.
    #[arg(long, default_value = "out/gate")]
    pub out: PathBuf,
}

/// Runs that count differently by more than this (a fraction) make the gate
/// meaningless: something outside the code (time, thread timing) leaks in.
/// Measured spread: under 2e-6 (docs/BENCHMARKS.md).
const REPEAT_SPREAD: f64 = 1e-3;

pub fn gate(args: GateArgs) -> Result<(), Failure> {
    let cases = chosen_cases(&args.cases)?;
    let text = std::fs::read_to_string(&args.baseline);
    let rows = match (&text, &args.update) {
        (Ok(t), _) => {
            baseline::parse(t, &args.baseline.display().to_string()).map_err(Failure::BadInput)?
        }
        // A first baseline is written from nothing.
        (Err(e), None) => {
            return Err(Failure::BadInput(format!(
            "{}: {e}\n  fix: give the baseline with --baseline, or write one with --update \"why\"",
            args.baseline.display()
        )))
        }
        (Err(_), Some(_)) => Vec::new(),
    };
    let now = match &args.measured {
        Some(path) => read_measured(path, &cases)?,
        None => measure_all(&args, &cases)?,
    };
    if let Some(reason) = &args.update {
        return update(&args.baseline, &rows, &now, reason);
    }
    let known: Vec<&str> = Case::ALL.iter().map(|c| c.name()).collect();
    let judgement = baseline::judge(&rows, &now, &known);
    print!("{}", baseline::table(&judgement));
    per_particle_step(&now);
    verdict(&judgement)
}

fn verdict(j: &Judgement) -> Result<(), Failure> {
    if j.fails() {
        Err(Failure::Stopped(format!(
            "the instruction-count gate failed (limit +{}%): see the table above",
            100.0 * baseline::LIMIT
        )))
    } else {
        Ok(())
    }
}

fn chosen_cases(names: &[String]) -> Result<Vec<Case>, Failure> {
    if names.is_empty() {
        return Ok(Case::ALL.to_vec());
    }
    names
        .iter()
        .map(|n| {
            Case::by_name(n).ok_or_else(|| {
                let all: Vec<&str> = Case::ALL.iter().map(|c| c.name()).collect();
                Failure::BadInput(format!(
                    "--case {n}: no such case\n  fix: choose from {}",
                    all.join(", ")
                ))
            })
        })
        .collect()
}

fn measure_all(args: &GateArgs, cases: &[Case]) -> Result<Vec<Measurement>, Failure> {
    if args.repeat == 0 {
        return Err(Failure::BadInput("--repeat 0: give at least 1".into()));
    }
    std::fs::create_dir_all(&args.out).map_err(|e| crate::io_failure(&args.out, e))?;
    let mut now = Vec::new();
    for &case in cases {
        let runs = (1..=args.repeat)
            .map(|r| callgrind::measure(&args.valgrind, case, &args.out, &r.to_string()))
            .collect::<Result<Vec<_>, _>>()?;
        let first = runs[0].clone();
        if args.repeat > 1 {
            repeatable(&runs)?;
        }
        eprintln!(
            "{:<20} {} instructions in its step loop{}",
            case.name(),
            baseline::grouped(first.instructions),
            spread_note(&runs)
        );
        now.push(first);
    }
    let path = args.out.join("measured.csv");
    let rows = baseline::updated(
        &[],
        &now,
        &commit(),
        &today(),
        "measured by dem-validate gate",
    );
    std::fs::write(&path, baseline::render(&rows)).map_err(|e| crate::io_failure(&path, e))?;
    Ok(now)
}

/// The counts of repeated runs, largest minus smallest, as a fraction.
fn spread(runs: &[Measurement]) -> (u64, f64) {
    let max = runs.iter().map(|r| r.instructions).max().unwrap_or(0);
    let min = runs.iter().map(|r| r.instructions).min().unwrap_or(0);
    (max - min, (max - min) as f64 / min.max(1) as f64)
}

fn spread_note(runs: &[Measurement]) -> String {
    if runs.len() < 2 {
        return String::new();
    }
    let (d, f) = spread(runs);
    format!(
        " ({} runs: spread {d} instructions, {f:.1e} of the count)",
        runs.len()
    )
}

fn repeatable(runs: &[Measurement]) -> Result<(), Failure> {
    let (_, f) = spread(runs);
    let case = &runs[0].case;
    if runs.iter().any(|r| r.checksum != runs[0].checksum) {
        return Err(Failure::Stopped(format!(
            "{case}: repeated runs ended in different states: the workload is not deterministic"
        )));
    }
    if f > REPEAT_SPREAD {
        return Err(Failure::Stopped(format!(
            "{case}: repeated runs counted {f:.1e} apart (more than {REPEAT_SPREAD:.0e}): \
             something outside the code leaks into the count (threads, time, addresses)"
        )));
    }
    Ok(())
}

fn read_measured(path: &Path, cases: &[Case]) -> Result<Vec<Measurement>, Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Failure::BadInput(format!(
            "{}: {e}\n  fix: name a measured.csv",
            path.display()
        ))
    })?;
    let rows = baseline::parse(&text, &path.display().to_string()).map_err(Failure::BadInput)?;
    Ok(rows
        .into_iter()
        .map(|r| r.measured)
        .filter(|m| cases.iter().any(|c| c.name() == m.case))
        .collect())
}

fn update(path: &Path, old: &[Row], now: &[Measurement], reason: &str) -> Result<(), Failure> {
    if reason.trim().is_empty() {
        return Err(Failure::BadInput(
            "--update needs a reason: say why the counts move (it is kept in the file)".into(),
        ));
    }
    let rows = baseline::updated(old, now, &commit(), &today(), reason.trim());
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| crate::io_failure(dir, e))?;
    }
    std::fs::write(path, baseline::render(&rows)).map_err(|e| crate::io_failure(path, e))?;
    for m in now {
        println!("{:<20} {}", m.case, baseline::grouped(m.instructions));
    }
    per_particle_step(now);
    println!(
        "{} written: commit it with a message that says why ({reason})",
        path.display()
    );
    Ok(())
}

/// Instructions per particle-step of each case, for docs/BENCHMARKS.md.
fn per_particle_step(now: &[Measurement]) {
    for m in now {
        if let Some(case) = Case::by_name(&m.case) {
            let per = m.instructions as f64 / (case.particles() as f64 * case.steps() as f64);
            println!("{:<20} {per:.0} instructions per particle-step", m.case);
        }
    }
}

/// The commit measured, `-dirty` when the tree has changes.
fn commit() -> String {
    std::process::Command::new("git")
        .args(["describe", "--always", "--dirty"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// Today's UTC date, YYYY-MM-DD (days to a civil date: H. Hinnant's algorithm).
fn today() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    civil_date(secs / 86_400)
}

fn civil_date(days: u64) -> String {
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_are_civil() {
        assert_eq!(civil_date(0), "1970-01-01");
        // 2000-02-29 is day 11016; 2026-12-16 is day 20803.
        assert_eq!(civil_date(11_016), "2000-02-29");
        assert_eq!(civil_date(20_803), "2026-12-16");
    }

    fn m(n: u64) -> Measurement {
        Measurement {
            case: "a".into(),
            instructions: n,
            checksum: "0".into(),
        }
    }

    #[test]
    fn repeated_runs_must_agree() {
        assert!(repeatable(&[m(1_000_000), m(1_000_002)]).is_ok());
        assert!(repeatable(&[m(1_000_000), m(1_010_000)]).is_err());
    }

    /// The whole path from the files to the exit status: a baseline lower than
    /// the measurement by more than the limit fails the gate.
    #[test]
    fn a_measurement_above_the_baseline_fails_the_gate() {
        let dir = std::env::temp_dir().join(format!("dem-gate-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rows = |n: u64| {
            let now: Vec<_> = Case::ALL
                .iter()
                .map(|c| Measurement {
                    case: c.name().into(),
                    instructions: n,
                    checksum: "0".into(),
                })
                .collect();
            baseline::render(&baseline::updated(&[], &now, "c", "d", "test"))
        };
        let (base, measured) = (dir.join("base.csv"), dir.join("measured.csv"));
        std::fs::write(&base, rows(1_000_000)).unwrap();
        let args = |now: u64| {
            std::fs::write(&measured, rows(now)).unwrap();
            GateArgs {
                baseline: base.clone(),
                update: None,
                repeat: 1,
                cases: vec![],
                measured: Some(measured.clone()),
                valgrind: "valgrind".into(),
                out: dir.clone(),
            }
        };
        assert!(matches!(gate(args(1_040_000)), Err(Failure::Stopped(_))));
        assert!(gate(args(1_020_000)).is_ok());
        assert!(gate(args(900_000)).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
