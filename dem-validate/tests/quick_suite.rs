//! The validation suite's reduced form, as CI runs it: verification against
//! closed forms, short hopper and Beverloo runs, every figure compared with the
//! stored baseline (data/validation/quick-baseline.json, whose tolerances come
//! from the spread of three packings). A change of the physics that moves a
//! figure by more than packing noise fails here.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn the_quick_validation_suite_passes_against_its_baseline() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let scratch = std::env::temp_dir().join(format!("dem-quick-suite-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    let out = Command::new(env!("CARGO_BIN_EXE_dem-validate"))
        .current_dir(&root)
        .args(["suite", "--quick", "--work"])
        .arg(scratch.join("work"))
        .arg("--report")
        .arg(scratch.join("report"))
        .output()
        .expect("dem-validate runs");
    let report = std::fs::read_to_string(scratch.join("report/REPORT.md")).unwrap_or_default();
    assert!(
        out.status.success(),
        "quick suite failed ({:?}):\n{}\n--- report ---\n{report}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    for part in [
        "## Quick baseline",
        "within tolerance",
        "## The lab hopper study",
    ] {
        assert!(
            report.contains(part),
            "the report lacks {part:?}:\n{report}"
        );
    }
    let _ = std::fs::remove_dir_all(&scratch);
}
