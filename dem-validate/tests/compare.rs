//! `dem-validate compare` from the command line: the CPU in f32 against the
//! reference (no GPU needed), self-tests that show the force check and the bulk
//! check can fail, bad input, and the GPU candidate where there is a GPU
//! (`dem_gpu::device::Gpu::for_tests`: skipped without one unless
//! DEM_REQUIRE_GPU is set). Kept small: the two reduced hoppers of check 3
//! (8 runs of 300 beads each) take about half a minute each on one core.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dem-validate"))
}

fn scene(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/scenes")
        .join(format!("{name}.ron"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "dem-validate-compare-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `compare` on a scene of data/scenes; returns the output and compare.json.
fn compare(name: &str, tag: &str, args: &[&str]) -> (Output, String) {
    let out = scratch(tag);
    let o = bin()
        .arg("compare")
        .arg(scene(name))
        .arg("--out")
        .arg(&out)
        .args(["--threads", "1"])
        .args(args)
        .output()
        .unwrap();
    let json = std::fs::read_to_string(out.join("compare.json")).unwrap_or_default();
    (o, json)
}

fn show(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("compare.json: {e}\n{text}"))
}

#[test]
fn cpu_f32_follows_the_reference_on_the_small_scenes() {
    for name in ["single-bounce", "binary-impact"] {
        let (o, text) = compare(name, name, &["--candidate", "cpu-f32"]);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", show(&o));
        let v = json(&text);
        assert_eq!(v["passed"], true, "{name}");
        assert_eq!(v["trajectories"]["status"], "passed", "{name}");
        assert!(v["trajectories"]["parted_at_s"].is_null(), "{name}");
        assert!(
            v["trajectories"]["samples"].as_u64().unwrap() > 10,
            "{name}"
        );
        assert_eq!(v["forces"]["passed"], true, "{name}");
        assert_eq!(v["bulk"]["status"], "skipped", "{name}");
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(out.contains("check 1") && out.contains("check 2"), "{out}");
    }
}

/// `dem-validate --compare SCENE ...` is the same command as `compare` (the
/// spelling of the user's design card): the same checks, the same result.
#[test]
fn the_compare_flag_spells_the_same_command() {
    let out = scratch("spelled");
    let o = bin()
        .arg("--compare")
        .arg(scene("binary-impact"))
        .args([
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "1",
            "--candidate",
            "cpu-f32",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let v = json(&std::fs::read_to_string(out.join("compare.json")).unwrap());
    assert_eq!(v["passed"], true);
    assert_eq!(v["trajectories"]["status"], "passed");
}

/// The reduced hopper of check 3's tests: 300 beads, the gate opens at 0.6 s and
/// all have left by 1.0 s; both backends at 4 packings (df = 6).
const REDUCED_HOPPER: [&str; 9] = [
    "--candidate",
    "cpu-f32",
    "--particles",
    "300",
    "--until",
    "1.0",
    "--quick",
    "--seeds",
    "4",
];

fn figure<'a>(v: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    v["bulk"]["figures"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == name)
        .unwrap_or_else(|| panic!("no figure {name}"))
}

#[test]
fn cpu_f32_discharges_a_reduced_hopper_like_the_reference() {
    // Measured (docs/COMPARE.md, "Check 3 measured"): differences of the means a
    // quarter of the allowed or less.
    let (o, text) = compare("hopper-60-spheres", "hopper", &REDUCED_HOPPER);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let v = json(&text);
    assert_eq!(v["particles"], 300);
    assert_eq!(v["trajectories"]["status"], "skipped");
    assert_eq!(v["bulk"]["status"], "passed");
    assert_eq!(v["bulk"]["reference"].as_array().unwrap().len(), 4);
    assert_eq!(v["bulk"]["candidate"].as_array().unwrap().len(), 4);
    let snaps = v["forces"]["snapshots"].as_array().unwrap();
    assert!(snaps.len() >= 2, "{snaps:?}");
    assert!(snaps
        .iter()
        .any(|s| s["contacts_reference"].as_u64().unwrap() > 300));
    for name in ["steady_rate_kg_s", "t50_s", "t90_s", "residual_fraction"] {
        let f = figure(&v, name);
        assert_eq!(f["status"], "passed", "{name}: {f}");
        assert_eq!(f["df"], 6, "{name}");
    }
    // The power is stated: delta_min = allowed + t_{6, 0.80} se, in % of the mean
    // (the residual is 0 in every run: no spread, no percentage).
    for name in ["steady_rate_kg_s", "t50_s", "t90_s"] {
        let f = figure(&v, name);
        let allowed = f["allowed"].as_f64().unwrap();
        let dmin = f["delta_min"].as_f64().unwrap();
        assert!(dmin > allowed, "{name}: {f}");
        assert!(
            f["delta_min_percent"].as_f64().unwrap() > 0.0,
            "{name}: {f}"
        );
    }
}

#[test]
fn a_friction_change_fails_the_bulk_check() {
    // Self-test of check 3: the candidate's particle and wall friction 0.30 -> 0.60.
    // Measured on this reduced hopper (f32 positions in voxels): the rate falls 7 %
    // (0.88 of the allowed difference: 4 packings resolve 9.8 %), t50 grows 1.6 times
    // the allowed and t90 1.9 times; before the voxels the rate fell 10 % (1.6 times).
    // The unperturbed candidate above stays within a quarter of the allowed.
    let (o, text) = compare(
        "hopper-60-spheres",
        "friction",
        &[&REDUCED_HOPPER[..], &["--perturb-friction", "2"]].concat(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{}", show(&o));
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("check 3 (bulk"), "{err}");
    let v = json(&text);
    assert_eq!(v["passed"], false);
    assert_eq!(v["perturb_friction"], 2.0);
    assert_eq!(v["bulk"]["status"], "failed");
    // The discharge times, whose spread is smallest, catch it (the rate is left to
    // the full main job's 13 packings: docs/COMPARE.md, "Check 3 measured").
    for name in ["t50_s", "t90_s"] {
        let f = figure(&v, name);
        assert_eq!(f["status"], "failed", "{name}: {f}");
    }
    // Slower, not faster: more friction holds the flow back.
    assert!(
        figure(&v, "steady_rate_kg_s")["difference"]
            .as_f64()
            .unwrap()
            < 0.0
    );
}

#[test]
fn a_perturbed_candidate_fails_the_force_check() {
    // Self-test of the checker: a candidate whose springs are 1.5 times too stiff. At
    // 240 us the beads are deep in their contact (overlap ~ 1e-5 m, far above f32's
    // resolution), so the force error is half the contact force.
    let (o, text) = compare(
        "binary-impact",
        "perturbed",
        &[
            "--candidate",
            "cpu-f32",
            "--until",
            "0.00048",
            "--perturb-stiffness",
            "1.5",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{}", show(&o));
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("check 1 (forces"), "{err}");
    assert!(err.contains("out of tolerance"), "{err}");
    let v = json(&text);
    assert_eq!(v["passed"], false);
    assert_eq!(v["forces"]["passed"], false);
    // The same run unperturbed passes: the failure is the perturbation's.
    let (o, _) = compare(
        "binary-impact",
        "unperturbed",
        &["--candidate", "cpu-f32", "--until", "0.00048"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
}

#[test]
fn bad_input_is_exit_code_2_with_the_place() {
    let o = bin()
        .args([
            "compare",
            "/nonexistent/scene.ron",
            "--candidate",
            "cpu-f32",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("/nonexistent/scene.ron") && err.contains("cannot be read"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    for (args, needle) in [
        (&["--seeds", "1"][..], "--seeds"),
        (
            &["--seeds", "2", "--candidate-seeds", "3"][..],
            "--candidate-seeds",
        ),
        (&["--perturb-friction", "0"][..], "--perturb-friction"),
        (&["--particles", "5"][..], "--particles"),
        (&["--until", "0"][..], "--until"),
    ] {
        let (o, _) = compare(
            "single-bounce",
            "bad-options",
            &[&["--candidate", "cpu-f32"][..], args].concat(),
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle) && err.contains("fix:"),
            "{args:?}: {err}"
        );
    }
}

// ---- GPU candidate. These need the GPU backend (dem-gpu) to be complete; until
// ---- it is they fail where a GPU is found (or DEM_REQUIRE_GPU is set). On lavapipe
// ---- (CI's software Vulkan) they are kept to tiny runs.

fn gpu_present() -> bool {
    // The device is dropped at once: the binary opens its own.
    dem_gpu::device::Gpu::for_tests().is_some()
}

#[test]
fn gpu_follows_the_reference_on_the_small_scenes() {
    if !gpu_present() {
        return;
    }
    for (name, until) in [("single-bounce", "0.15"), ("binary-impact", "0.0004")] {
        let (o, text) = compare(
            name,
            &format!("gpu-{name}"),
            &["--candidate", "gpu", "--until", until],
        );
        assert_eq!(o.status.code(), Some(0), "{name}: {}", show(&o));
        let v = json(&text);
        assert_eq!(v["trajectories"]["status"], "passed", "{name}");
        assert_eq!(v["forces"]["passed"], true, "{name}");
    }
}

#[test]
fn gpu_forces_and_discharge_of_a_reduced_sphere_hopper() {
    if !gpu_present() {
        return;
    }
    let (o, text) = compare(
        "hopper-60-spheres",
        "gpu-hopper-spheres",
        &[
            "--candidate",
            "gpu",
            "--particles",
            "200",
            "--until",
            "0.7",
            "--quick",
            // One GPU run, as before the two-sample test: lavapipe is slow, and
            // check 3's power is the CPU tests' business.
            "--candidate-seeds",
            "1",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let v = json(&text);
    assert_eq!(v["passed"], true);
    assert_eq!(v["bulk"]["candidate"].as_array().unwrap().len(), 1);
}

#[test]
fn gpu_forces_of_a_reduced_dodecahedron_hopper_fill() {
    if !gpu_present() {
        return;
    }
    // The dodecahedra's gate opens at 0.8 s, but the software Vulkan device of
    // CI runs polyhedra at ~2e4 particle-steps/s (docs/BENCHMARKS.md): a discharge
    // would take many minutes. So CI checks the forces of the fill (300
    // dodecahedra, to 0.3 s, the densest moment at its end); the discharge of
    // dodecahedra is compared on a real GPU (scripts/gpu-visit.sh).
    let (o, text) = compare(
        "hopper-60-dodecahedra",
        "gpu-hopper-dodecahedra",
        &[
            "--candidate",
            "gpu",
            "--particles",
            "300",
            "--until",
            "0.3",
            "--quick",
            "--forces-only",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    assert_eq!(json(&text)["passed"], true);
}
