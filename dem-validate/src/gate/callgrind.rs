//! One workload under valgrind's callgrind, counting only its step loop: the
//! costs are zeroed on entry to `dem_workloads::counted_steps` and dumped on
//! its exit (`--zero-before`, `--dump-after` with `dem_workloads::COUNTED`):
//! both act on every thread, so the rayon worker's instructions are in, and
//! the scene's setup, the load checks and the first neighbour list are out.

use super::baseline::Measurement;
use crate::Failure;
use dem_workloads::{Case, COUNTED};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `case` under callgrind (`valgrind`: the program), its files in `dir`
/// named by `tag`, and reads the count of the step loop.
pub fn measure(valgrind: &str, case: Case, dir: &Path, tag: &str) -> Result<Measurement, Failure> {
    let exe = std::env::current_exe()
        .map_err(|e| Failure::BadInput(format!("cannot find this program's own path: {e}")))?;
    let file = dir.join(format!("{}.{tag}.out", case.name()));
    // A dump from an earlier run must not pass for this one's.
    let dump = dumped(&file);
    for f in [&file, &dump] {
        let _ = std::fs::remove_file(f);
    }
    let counted = COUNTED;
    let output = Command::new(valgrind)
        .arg("--tool=callgrind")
        .arg(format!("--callgrind-out-file={}", file.display()))
        .arg(format!("--zero-before={counted}"))
        .arg(format!("--dump-after={counted}"))
        .arg(&exe)
        .args(["workload", "--case", case.name()])
        .output()
        .map_err(|e| {
            Failure::BadInput(format!(
                "cannot start {valgrind}: {e}\n  fix: install valgrind (apt-get install -y valgrind) \
                 or name it with --valgrind PATH"
            ))
        })?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    if !output.status.success() {
        return Err(Failure::Stopped(format!(
            "workload {} under callgrind exited with {}:\n{}{}",
            case.name(),
            output.status,
            stdout,
            String::from_utf8_lossy(&output.stderr)
        )));
    }
    let checksum = stdout
        .lines()
        .find_map(|l| l.strip_prefix("checksum"))
        .map(|s| s.trim().to_string())
        .ok_or_else(|| {
            Failure::Stopped(format!(
                "workload {} printed no checksum:\n{stdout}",
                case.name()
            ))
        })?;
    let text = std::fs::read_to_string(&dump).map_err(|e| {
        Failure::Stopped(format!(
            "{}: {e}: callgrind wrote no dump on leaving {counted}\n  fix: keep that function \
             #[inline(never)] and `dem_workloads::COUNTED` its name",
            dump.display()
        ))
    })?;
    let instructions = totals(&text)
        .ok_or_else(|| Failure::Stopped(format!("{}: no `totals:` line", dump.display())))?;
    Ok(Measurement {
        case: case.name().to_string(),
        instructions,
        checksum,
    })
}

/// Callgrind writes its first dump beside the out file with `.1` appended.
fn dumped(file: &Path) -> PathBuf {
    let mut name = file.as_os_str().to_owned();
    name.push(".1");
    PathBuf::from(name)
}

/// The first event (Ir, instructions executed) of the `totals:` line.
fn totals(text: &str) -> Option<u64> {
    text.lines()
        .find_map(|l| l.strip_prefix("totals:"))
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The name callgrind matches, as it demangles it (the hash left out).
    #[test]
    fn the_counted_function_is_named_as_callgrind_names_it() {
        assert_eq!(COUNTED, "dem_workloads::counted_steps");
    }

    #[test]
    fn totals_are_read_from_a_dump() {
        let dump = "version: 1\ncreator: callgrind-3.19.0\nevents: Ir\n\
                    summary: 522504912\ntotals: 515500849\n";
        assert_eq!(totals(dump), Some(515_500_849));
        assert_eq!(totals("events: Ir\n"), None);
    }
}
