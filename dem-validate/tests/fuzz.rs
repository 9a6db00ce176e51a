//! `dem-validate fuzz` in CI: 10,000 mutated scenes of data/scenes and
//! data/bad-scenes load without a panic, each error located, none past the
//! time bound (a generous one: a hang is what it catches, not a slow machine).
//! The long run of a million is recorded in docs/RELIABILITY.md.

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dem-validate"))
}

#[test]
fn ten_thousand_mutated_scenes_load_without_a_panic_or_an_unlocated_error() {
    let failures = std::env::temp_dir().join(format!("dem-validate-fuzz-{}", std::process::id()));
    let o = bin()
        .args([
            "fuzz",
            "--inputs",
            "10000",
            "--seed",
            "1",
            "--time-bound-ms",
            "60000",
        ])
        .arg("--failures")
        .arg(&failures)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("fuzz: 10000 inputs") && stdout.contains("; 0 failures"),
        "{stdout}"
    );
    // The mutations reach past the parser: some inputs load, some are refused by the checks.
    let count = |what: &str| -> u64 {
        let before = stdout.split(what).next().unwrap();
        before
            .rsplit(' ')
            .find(|w| !w.is_empty())
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!(count(" loaded as models") > 50, "{stdout}");
    assert!(count(" refused by the checks") > 500, "{stdout}");
    assert!(!failures.exists(), "a failing input was written");
}

#[test]
fn a_written_input_replays() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/bad-scenes/024-material-density-negative.ron");
    let o = bin()
        .arg("fuzz")
        .arg("--replay")
        .arg(&scene)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("refused: ") && stderr.contains("('bead').density"),
        "{stderr}"
    );
}
