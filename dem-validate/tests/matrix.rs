//! Every shipped scene with every output option, on both backends where they
//! run: a few steps each, ending with exit 0 and complete files. On the CPU
//! each option alone (`--vtk`, `--wall-loads`, `--trace`, `--checkpoint-every`,
//! `--fields`), then all of them together; that run, resumed from its middle
//! checkpoint in a copy of its folder, must end with the same files byte for
//! byte. The GPU (lavapipe in CI) runs the all-options run and its resume.
//! The intervals are a few steps of each scene's own time step, so that every
//! file is written several times (and the wall loads average over a window).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scenes() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/scenes");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    v.sort();
    assert!(v.len() >= 20, "the shipped scenes: {v:?}");
    v
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dem-matrix-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[String]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dem-validate"))
        .arg("run")
        .arg("--quiet")
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: exit {:?}\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A CSV file ends with a whole row and every row has the header's fields
/// (at least one row unless `may_be_empty`).
fn complete_csv(path: &Path) {
    complete_rows(path, false)
}

fn complete_rows(path: &Path, may_be_empty: bool) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(text.ends_with('\n'), "{}: ends mid-row", path.display());
    let mut lines = text.lines();
    let fields = lines.next().expect("a header").split(',').count();
    let mut rows = 0;
    for (k, l) in lines.enumerate() {
        // Quoted wall names hold no commas in the shipped scenes.
        assert_eq!(
            l.split(',').count(),
            fields,
            "{}:{}: {l}",
            path.display(),
            k + 2
        );
        rows += 1;
    }
    assert!(rows > 0 || may_be_empty, "{}: no rows", path.display());
}

/// A VTK index lists files that all exist and end as VTK files end.
fn complete_index(index: &Path) {
    let text =
        std::fs::read_to_string(index).unwrap_or_else(|e| panic!("{}: {e}", index.display()));
    let dir = index.parent().unwrap();
    let mut listed = 0;
    for part in text.split("file=\"").skip(1) {
        let name = &part[..part.find('"').unwrap()];
        let bytes = std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            bytes.ends_with(b"</VTKFile>\n"),
            "{name}: not a whole VTK file"
        );
        listed += 1;
    }
    assert!(listed > 1, "{}: lists {listed} frames", index.display());
}

/// The files a run of `scene` with `flags` must have written into `out`.
fn check_files(scene: &Path, out: &Path, flags: &[&str]) {
    for f in ["discharge.csv", "discharge_events.csv"] {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(text.ends_with('\n'), "{f}");
    }
    complete_csv(&out.join("discharge.csv"));
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"status\": \"finished"), "{summary}");
    assert!(out.join("discharge.svg").exists());
    if flags.contains(&"--trace") {
        complete_csv(&out.join("trace.csv"));
    }
    if flags.contains(&"--wall-loads") {
        // One row per wall: none in a scene without walls.
        let walls = dem_core::Model::load(scene).unwrap().walls.len();
        complete_rows(&out.join("wall_loads.csv"), walls == 0);
    }
    if flags.contains(&"--vtk") {
        complete_index(&out.join("vtk/run.pvd"));
    }
    if flags.contains(&"--fields") {
        complete_index(&out.join("fields/fields.pvd"));
    }
    if flags.contains(&"--checkpoint-every") {
        assert!(out.join("checkpoint.dem").exists());
    }
    if out.join("discharge_classes.csv").exists() {
        complete_csv(&out.join("discharge_classes.csv"));
    }
}

/// The scene's step, s.
fn time_step(scene: &Path) -> f64 {
    dem_core::Model::load(scene)
        .unwrap_or_else(|e| panic!("{}: {e}", scene.display()))
        .time_step
}

/// The flags of one option at `dt` s a step.
fn option(name: &str, dt: f64) -> Vec<String> {
    let every = |k: f64| format!("{:e}", k * dt);
    match name {
        "--trace" => vec![name.into()],
        "--checkpoint-every" | "--fields" => vec![name.into(), every(4.0)],
        _ => vec![name.into(), every(2.0)],
    }
}

const OPTIONS: [&str; 5] = [
    "--vtk",
    "--wall-loads",
    "--trace",
    "--checkpoint-every",
    "--fields",
];

/// Every file in `a` but the summary (its wall times) and the checkpoints
/// is in `b` with the same bytes.
fn same_files(a: &Path, b: &Path) {
    for e in walk(a) {
        let rel = e.strip_prefix(a).unwrap();
        let name = rel.to_string_lossy();
        if name == "summary.json" || name.starts_with("checkpoint") {
            continue;
        }
        let (x, y) = (
            std::fs::read(&e).unwrap(),
            std::fs::read(b.join(rel)).unwrap_or_default(),
        );
        assert!(
            x == y,
            "{name} differs after the resume ({} and {} bytes)",
            x.len(),
            y.len()
        );
    }
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

fn copy_dir(a: &Path, b: &Path) {
    for e in walk(a) {
        let to = b.join(e.strip_prefix(a).unwrap());
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(&e, &to).unwrap();
    }
}

/// All options at once, then its resume from the checkpoint at 4 steps in.
fn all_options_and_resume(scene: &Path, backend: &str, dir: &Path) {
    let dt = time_step(scene);
    let a = dir.join("all");
    let mut args = vec![
        scene.display().to_string(),
        "--out".into(),
        a.display().to_string(),
        "--until".into(),
        format!("{:e}", 8.0 * dt),
        "--backend".into(),
        backend.into(),
    ];
    for o in OPTIONS {
        args.extend(option(o, dt));
    }
    let what = format!("{} on {backend} with every option", scene.display());
    ok(&run(&args), &what);
    check_files(scene, &a, &OPTIONS);
    // The checkpoint of step 4 (the last one before the end at step 8) in a copy.
    let b = dir.join("resumed");
    copy_dir(&a, &b);
    let o = run(&["--resume".into(), b.display().to_string()]);
    ok(&o, &format!("{what}, resumed"));
    same_files(&a, &b);
}

#[test]
fn every_shipped_scene_with_every_output_option_on_the_cpu() {
    for scene in scenes() {
        let name = scene.file_stem().unwrap().to_string_lossy().into_owned();
        let dir = scratch(&name);
        let dt = time_step(&scene);
        for o in OPTIONS {
            let out = dir.join(o.trim_start_matches('-'));
            let mut args = vec![
                scene.display().to_string(),
                "--out".into(),
                out.display().to_string(),
                "--until".into(),
                format!("{:e}", 8.0 * dt),
            ];
            args.extend(option(o, dt));
            ok(&run(&args), &format!("{name} with {o}"));
            check_files(&scene, &out, &[o]);
        }
        all_options_and_resume(&scene, "cpu", &dir);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn every_shipped_scene_with_every_output_option_on_the_gpu() {
    if dem_gpu::device::Gpu::for_tests().is_none() {
        eprintln!("skipped, no GPU");
        return;
    }
    for scene in scenes() {
        let name = scene.file_stem().unwrap().to_string_lossy().into_owned();
        let dir = scratch(&format!("gpu-{name}"));
        all_options_and_resume(&scene, "gpu", &dir);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
