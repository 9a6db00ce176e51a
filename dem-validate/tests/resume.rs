//! Checkpoints as a user meets them: a run killed with SIGKILL at random
//! moments (during a step or a checkpoint write), resumed each time, ends
//! with the same files and summary as the run that was never stopped, bit for
//! bit; Ctrl-C stops with a checkpoint that resumes; a damaged, truncated,
//! foreign-version or other-scene checkpoint is refused with exit 2 and
//! changes nothing; a full disk stops the run with exit 1 and a checkpoint
//! that still resumes.

use dem_core::rng::SplitMix64;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dem-validate"));
    c.stdout(Stdio::null());
    c
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dem-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A small slot hopper whose gate opens at 0.02 s and which discharges before
/// its end: about a second of CPU time.
fn hopper(shape: &str) -> String {
    format!(
        r#"Scene(
    name: "resume-hopper", gravity: (0.0, 0.0, -9.8), time_step: 1e-5, end_time: 0.1,
    output: (interval: 0.002, trace_interval: Some(0.01)),
    materials: [Material(name: "bead", density: 1600.0, restitution: 0.45, friction: 0.3,
        wall_friction: 0.3, stiffness: Normal(4e4), rolling_friction: 0.01)],
    contact: (tangential: StickSlip, rolling_resistance: true),
    hopper: Some((half_angle_deg: 60.0, width: 0.06, depth: 0.02, outlet_width: 0.025,
        outlet_height: 0.05, gate_open_time: 0.02, sink_below: 0.01,
        fill: (count: 150, shape: {shape}, material: "bead", seed: 3, gap: 0.2,
            random_speed: 0.1))),
)"#
    )
}

const SPHERES: &str = "Sphere(radius: 0.002)";

fn write_scene(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("scene.ron");
    std::fs::write(&path, text).unwrap();
    path
}

fn run(args: &[&str]) -> Output {
    bin().arg("run").arg("--quiet").args(args).output().unwrap()
}

fn spawn(args: &[&str]) -> Child {
    bin()
        .arg("run")
        .arg("--quiet")
        .args(args)
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

fn text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// summary.json without what depends on the wall clock or the threads.
fn physics(out: &Path) -> serde_json::Value {
    let s = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&s).unwrap();
    let m = v.as_object_mut().unwrap();
    for k in [
        "wall_time_s",
        "particle_steps_per_s",
        "stage_seconds",
        "stage_shares",
        "backend",
    ] {
        m.remove(k);
    }
    v
}

fn assert_same_run(straight: &Path, resumed: &Path, what: &str) {
    for f in [
        "discharge.csv",
        "discharge_events.csv",
        "trace.csv",
        "wall_loads.csv",
        "element_loads.csv",
    ] {
        let (a, b) = (
            std::fs::read(straight.join(f)),
            std::fs::read(resumed.join(f)),
        );
        assert_eq!(a.is_ok(), b.is_ok(), "{what}: {f} in one run only");
        if let (Ok(a), Ok(b)) = (a, b) {
            assert!(
                a == b,
                "{what}: {f} differs ({} and {} bytes)",
                a.len(),
                b.len()
            );
        }
    }
    assert_eq!(physics(straight), physics(resumed), "{what}: summary.json");
    // The ParaView frames (--vtk): the same files, byte for byte, the index too.
    let listing = |out: &Path| -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(out.join("vtk"))
            .map(|d| {
                d.flatten()
                    .map(|f| f.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        names.sort();
        names
    };
    let (a, b) = (listing(straight), listing(resumed));
    assert_eq!(a, b, "{what}: the vtk folders hold different files");
    for f in &a {
        let (x, y) = (
            std::fs::read(straight.join("vtk").join(f)).unwrap(),
            std::fs::read(resumed.join("vtk").join(f)).unwrap(),
        );
        assert!(x == y, "{what}: vtk/{f} differs");
    }
}

/// `wall_loads.csv` of a run of the hopper: its header, one row per wall at
/// each sample time `every` s apart (the last at the run's end), and the
/// bed on the walls: loaded (downwards) at a quarter of the samples or more,
/// and no load without a contact.
fn assert_wall_loads_written(out: &Path, every: f64) {
    let text = std::fs::read_to_string(out.join("wall_loads.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("time_s,wall,fx_n,fy_n,fz_n,tx_n_m,ty_n_m,tz_n_m,contacts,averaged_over_s")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let times: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    let walls = rows.iter().take_while(|r| r[0] == rows[0][0]).count();
    assert!(walls >= 3, "{walls} walls");
    assert_eq!(rows.len() % walls, 0);
    let mut loaded = 0;
    for (k, sample) in rows.chunks(walls).enumerate() {
        assert!((times[k * walls] - k as f64 * every).abs() < 1e-9 || k == rows.len() / walls - 1);
        assert!(sample.iter().zip(&rows[..walls]).all(|(a, b)| a[1] == b[1]));
        let contacts: u32 = sample.iter().map(|r| r[8].parse::<u32>().unwrap()).sum();
        let fz: f64 = sample.iter().map(|r| r[4].parse::<f64>().unwrap()).sum();
        loaded += (contacts > 0 && fz < 0.0) as usize;
        if contacts == 0 {
            assert_eq!(fz, 0.0, "sample {k}: no contact but a load");
        }
    }
    assert!(
        loaded > rows.len() / walls / 4,
        "the bed loads the walls at {loaded} samples"
    );
}

/// Kills the run with SIGKILL at random moments and resumes it each time,
/// until it finishes; returns how many kills fell while it ran. Each kill
/// comes between a twentieth and a quarter of `whole` (the uninterrupted
/// run's wall time) after its start, so that at least three fall before the
/// run can finish, on a slow machine or a fast one.
fn kill_and_resume(scene: &Path, out: &Path, extra: &[&str], seed: u64, whole: Duration) -> usize {
    let whole = whole.as_millis() as u64;
    let delay = (
        30 + whole / 20,
        (whole / 4).saturating_sub(whole / 20).max(1),
    );
    let mut rng = SplitMix64::new(seed);
    let (scene, out_s) = (scene.to_str().unwrap(), out.to_str().unwrap());
    let mut fresh: Vec<&str> = vec![
        scene,
        "--out",
        out_s,
        "--checkpoint-every",
        "0.003",
        "--trace",
    ];
    fresh.extend(extra);
    let resume = ["--resume", out_s];
    let (mut kills, mut mid_write) = (0, 0);
    for attempt in 0..40 {
        let has_checkpoint =
            out.join("checkpoint.dem").exists() || out.join("checkpoint.prev.dem").exists();
        let args: &[&str] = if has_checkpoint { &resume } else { &fresh };
        if attempt >= 10 {
            // Enough kills: let it finish.
            assert!(run(args).status.success(), "the last resume failed");
            eprintln!(
                "{}: {kills} kills in {attempt} starts, {mid_write} with a checkpoint file half-written",
                out.display()
            );
            return kills;
        }
        let mut child = spawn(args);
        std::thread::sleep(Duration::from_millis(delay.0 + rng.next_u64() % delay.1));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            kills += 1;
        }
        let status = child.wait().unwrap();
        if out.join("checkpoint.dem.writing").exists() {
            // This kill fell while a checkpoint was being written (or between
            // its renames): the next start must still resume.
            mid_write += 1;
        }
        if status.success() {
            eprintln!(
                "{}: {kills} kills in {} starts, {mid_write} with a checkpoint file half-written",
                out.display(),
                attempt + 1
            );
            return kills;
        }
    }
    unreachable!("the loop returns by attempt 10")
}

/// The run never stopped, and its wall time (which sizes the kills' delays).
fn straight_run(dir: &Path, scene: &Path, extra: &[&str]) -> (PathBuf, Duration) {
    let out = dir.join("straight");
    let mut args = vec![
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--trace",
    ];
    args.extend(extra);
    let t0 = Instant::now();
    let o = run(&args);
    assert!(o.status.success(), "{}", text(&o));
    (out, t0.elapsed())
}

#[test]
fn a_run_killed_at_random_moments_resumes_to_the_same_bits_in_f64_and_f32() {
    for (k, precision) in ["f64", "f32"].iter().enumerate() {
        let dir = scratch(&format!("kill-{precision}"));
        let scene = write_scene(
            &dir,
            &hopper(SPHERES).replace("end_time: 0.1", "end_time: 0.2"),
        );
        let extra = [
            "--precision",
            precision,
            "--vtk",
            "0.02",
            "--wall-loads",
            "0.004",
        ];
        let (straight, whole) = straight_run(&dir, &scene, &extra);
        assert_wall_loads_written(&straight, 0.004);
        let killed = dir.join("killed");
        let kills = kill_and_resume(&scene, &killed, &extra, 11 + k as u64, whole);
        assert!(
            kills >= 3,
            "{precision}: only {kills} kills fell during the run"
        );
        assert_same_run(&straight, &killed, &format!("{precision}, {kills} kills"));
    }
}

/// The GPU backend against its own uninterrupted run (lavapipe in CI: the
/// kills come later, its runs being slower). Skipped without an adapter
/// unless DEM_REQUIRE_GPU is set.
#[test]
fn a_gpu_run_killed_at_random_moments_resumes_to_the_same_bits() {
    if dem_gpu::device::Gpu::for_tests().is_none() {
        return;
    }
    let dir = scratch("kill-gpu");
    let scene = write_scene(
        &dir,
        &hopper(SPHERES).replace("end_time: 0.1", "end_time: 0.06"),
    );
    let extra = ["--backend", "gpu"];
    let (straight, whole) = straight_run(&dir, &scene, &extra);
    let killed = dir.join("killed");
    let kills = kill_and_resume(&scene, &killed, &extra, 21, whole);
    assert!(kills >= 3, "only {kills} kills fell during the GPU run");
    assert_same_run(&straight, &killed, &format!("gpu, {kills} kills"));
}

#[test]
fn polyhedra_resume_to_the_same_bits() {
    let dir = scratch("kill-poly");
    let scene = write_scene(
        &dir,
        &hopper("Platonic(solid: Dodecahedron, size: Circumradius(0.0025))")
            .replace("count: 150", "count: 40")
            .replace("end_time: 0.1", "end_time: 0.12")
            .replace(
                "trace_interval: Some(0.01)",
                "trace_interval: Some(0.01), wall_loads: Some((interval: 0.004, elements: true))",
            ),
    );
    let extra = ["--vtk", "0.01"];
    let (straight, whole) = straight_run(&dir, &scene, &extra);
    assert_wall_loads_written(&straight, 0.004);
    assert!(
        std::fs::read_to_string(straight.join("element_loads.csv"))
            .unwrap()
            .lines()
            .count()
            > 10
    );
    let killed = dir.join("killed");
    let kills = kill_and_resume(&scene, &killed, &extra, 5, whole);
    assert!(kills >= 3, "only {kills} kills fell during the run");
    assert_same_run(&straight, &killed, &format!("dodecahedra, {kills} kills"));
}

#[test]
fn ctrl_c_writes_a_checkpoint_and_the_summary_and_the_run_resumes() {
    let dir = scratch("sigint");
    let scene = write_scene(&dir, &hopper(SPHERES));
    let (straight, _) = straight_run(&dir, &scene, &[]);
    let out = dir.join("out");
    let child = bin()
        .args(["run", "--quiet", scene.to_str().unwrap(), "--out"])
        .arg(&out)
        .arg("--trace")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The handler is in place before the first file is written.
    let t0 = Instant::now();
    while !out.join("discharge.csv").exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "the run never started"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(100));
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let o = child.wait_with_output().unwrap();
    let err = text(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted at t = ") && err.contains("--resume"),
        "{err}"
    );
    assert!(out.join("checkpoint.dem").is_file(), "no checkpoint: {err}");
    let s = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(s.contains("\"status\": \"interrupted"), "{s}");
    let o = run(&["--resume", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert_same_run(&straight, &out, "after Ctrl-C");
}

/// A finished run with checkpoints, and the bytes of its newest checkpoint.
fn checkpointed(name: &str, scene_text: &str) -> (PathBuf, PathBuf, Vec<u8>) {
    let dir = scratch(name);
    let scene = write_scene(&dir, scene_text);
    let out = dir.join("out");
    let o = run(&[
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--checkpoint-every",
        "0.01",
        "--until",
        "0.03",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let bytes = std::fs::read(out.join("checkpoint.dem")).unwrap();
    (dir, out, bytes)
}

fn assert_refused(out: &Path, needles: &[&str]) {
    let before = std::fs::read(out.join("discharge.csv")).unwrap();
    let o = run(&["--resume", out.to_str().unwrap()]);
    let err = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "expected '{n}' in: {err}");
    }
    assert_eq!(
        std::fs::read(out.join("discharge.csv")).unwrap(),
        before,
        "a refused resume changed the outputs"
    );
}

#[test]
fn a_truncated_damaged_foreign_or_other_scene_checkpoint_is_refused() {
    let (_, out, good) = checkpointed("refused", &hopper(SPHERES));
    let newest = out.join("checkpoint.dem");

    std::fs::write(&newest, &good[..good.len() - 100]).unwrap();
    assert_refused(
        &out,
        &["checkpoint.dem", "truncated", "checkpoint.prev.dem"],
    );

    let mut flipped = good.clone();
    flipped[good.len() / 2] ^= 1;
    std::fs::write(&newest, &flipped).unwrap();
    assert_refused(&out, &["damaged", "checksum"]);

    let mut other_version = good.clone();
    other_version[8] = 99;
    std::fs::write(&newest, &other_version).unwrap();
    let this_build = format!(
        "this build reads format {}",
        dem_core::checkpoint::FORMAT_VERSION
    );
    assert_refused(&out, &["format 99", &this_build]);

    std::fs::write(&newest, "Scene(name: \"not a checkpoint\")").unwrap();
    assert_refused(&out, &["is not a checkpoint file"]);

    // A scene whose shape file changed after the run started.
    let cube = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/shapes/cube.obj"),
    )
    .unwrap();
    let scene = hopper("File(path: \"cube.obj\", scale: 0.003)")
        .replace("count: 150", "count: 30")
        .replace("end_time: 0.1", "end_time: 0.04");
    let dir = scratch("other-scene");
    std::fs::write(dir.join("cube.obj"), &cube).unwrap();
    let scene_path = write_scene(&dir, &scene);
    let out = dir.join("out");
    let o = run(&[
        scene_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--checkpoint-every",
        "0.01",
        "--until",
        "0.02",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::write(dir.join("cube.obj"), cube.replace("v 1 1 1", "v 1 1 1.2")).unwrap();
    assert_refused(&out, &["belongs to another model", "shape or mesh"]);
}

#[test]
fn resume_takes_its_settings_from_the_checkpoint() {
    let o = run(&["--resume", "somewhere", "--until", "1.0"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--until"), "{}", text(&o));
    let o = run(&["--resume", "/nonexistent/run"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(!text(&o).contains("panicked"), "{}", text(&o));
}

#[test]
fn an_unwritable_output_folder_stops_with_exit_1() {
    let dir = scratch("unwritable");
    let scene = write_scene(&dir, &hopper(SPHERES));
    std::fs::write(dir.join("file"), "").unwrap();
    let o = run(&[
        scene.to_str().unwrap(),
        "--out",
        dir.join("file/out").to_str().unwrap(),
    ]);
    let err = text(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot write") && err.contains("fix:"),
        "{err}"
    );
}

/// A disk that fills during the run (a small tmpfs, where this may mount
/// one: as root on Linux, as in CI): exit 1, the rows written kept whole, and
/// the last checkpoint resumes elsewhere to the bits of the run that never
/// stopped.
#[test]
fn a_full_disk_stops_the_run_and_its_checkpoint_resumes() {
    let dir = scratch("full-disk");
    let scene = write_scene(&dir, &hopper(SPHERES));
    let small = dir.join("small");
    std::fs::create_dir_all(&small).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=160k", "tmpfs"])
        .arg(&small)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        // Without a tmpfs, /dev/full stands for a disk that is full from the start.
        let out = dir.join("devfull");
        std::fs::create_dir_all(&out).unwrap();
        std::os::unix::fs::symlink("/dev/full", out.join("discharge_events.csv")).unwrap();
        let o = run(&[scene.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let err = text(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("No space left"), "{err}");
        eprintln!("note: no tmpfs could be mounted (not root?): tested /dev/full only");
        return;
    }
    let out = small.join("out");
    let o = run(&[
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--trace",
        "--checkpoint-every",
        "0.01",
    ]);
    let err = text(&o);
    let copy = dir.join("copy");
    std::fs::create_dir_all(&copy).unwrap();
    for f in std::fs::read_dir(&out).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, copy.join(f.file_name().unwrap())).unwrap();
    }
    let _ = Command::new("umount").arg(&small).status();
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("No space left") && err.contains("--resume"),
        "{err}"
    );
    for f in ["discharge.csv", "discharge_events.csv", "trace.csv"] {
        let t = std::fs::read_to_string(copy.join(f)).unwrap();
        assert!(t.ends_with('\n'), "{f} ends in a partial row");
    }
    let o = run(&["--resume", copy.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let (straight, _) = straight_run(&dir, &scene, &[]);
    assert_same_run(&straight, &copy, "after a full disk");
}
