//! The ParaView output (`run --vtk`) read back by real clients: a small
//! hopper of spheres and one of dodecahedra run with `--vtk` (the spheres with
//! `--fields` too), then
//! scripts/vtk_check.py reads every file with VTK's own readers and checks
//! it against the run's discharge log and summary, and pvbatch opens the
//! .pvd off-screen and renders the last frame to a PNG, whose size and
//! colours show that something was drawn. Without VTK's python or pvbatch
//! the test fails where CI or DEM_REQUIRE_PARAVIEW is set, and otherwise
//! says that it skipped.

use std::path::{Path, PathBuf};
use std::process::Command;

const PYTHON: &str = "/usr/bin/python3";

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dem-paraview-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A slot hopper whose gate opens at 0.02 s, 0.1 s long (a second or two of CPU).
fn hopper(shape: &str, count: usize) -> String {
    format!(
        r#"Scene(
    name: "vtk-hopper", gravity: (0.0, 0.0, -9.8), time_step: 1e-5, end_time: 0.1,
    output: (interval: 0.002, vtk: Some(0.05)),
    materials: [Material(name: "bead", density: 1600.0, restitution: 0.45, friction: 0.3,
        wall_friction: 0.3, stiffness: Normal(4e4), rolling_friction: 0.01)],
    contact: (tangential: StickSlip, rolling_resistance: true),
    hopper: Some((half_angle_deg: 60.0, width: 0.06, depth: 0.02, outlet_width: 0.025,
        outlet_height: 0.05, gate_open_time: 0.02, sink_below: 0.01,
        fill: (count: {count}, shape: {shape}, material: "bead", seed: 3, gap: 0.2,
            random_speed: 0.1))),
)"#
    )
}

/// Whether the clients are here; when not, whether that fails the test.
fn clients() -> bool {
    let vtk = Command::new(PYTHON)
        .args(["-c", "import vtk"])
        .output()
        .is_ok_and(|o| o.status.success());
    let pvbatch = Command::new("pvbatch")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    // Without a display pvbatch needs Xvfb's.
    let display = std::env::var_os("DISPLAY").is_some()
        || std::env::var_os("PATH")
            .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("Xvfb").is_file()));
    if vtk && pvbatch && display {
        return true;
    }
    let missing = format!(
        "{}{}{}",
        if vtk { "" } else { "python3's vtk module " },
        if pvbatch { "" } else { "pvbatch " },
        if display { "" } else { "Xvfb (no DISPLAY) " }
    );
    if std::env::var_os("CI").is_some() || std::env::var_os("DEM_REQUIRE_PARAVIEW").is_some() {
        panic!("{missing}missing: apt-get install -y paraview python3-paraview xvfb");
    }
    eprintln!("SKIPPED: {missing}missing (apt-get install -y paraview python3-paraview xvfb)");
    false
}

fn run_scene(dir: &Path, scene: &str, extra: &[&str]) -> PathBuf {
    let path = dir.join("scene.ron");
    std::fs::write(&path, scene).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_dem-validate"))
        .arg("run")
        .arg(&path)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .args(extra)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "run failed: {err}");
    assert!(err.contains("VTK frames into"), "{err}");
    out
}

fn check(out: &Path) -> String {
    let o = Command::new(PYTHON)
        .arg(repo().join("scripts/vtk_check.py"))
        .arg(out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success() && text.contains("vtk_check: OK"),
        "vtk_check.py: {text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    text
}

/// pvbatch renders the last frame; the PNG is decoded and must hold more
/// than the background: many pixels neither white nor the walls' grey.
fn render(out: &Path) {
    // One render at a time: one virtual display and one pvbatch at once.
    static ONE: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one = ONE.lock().unwrap_or_else(|e| e.into_inner());
    let png = out.join("last.png");
    // Debian's pvbatch draws through X even off-screen: a virtual display of
    // our own where there is none (xvfb-run -a races with its own cleanup).
    // Under load Xlib now and then fails to open a display whose server runs
    // and printed nothing (CI, 2026-12-17: about one render in six with two
    // other jobs on the two cores): that failure, and only that one, is tried
    // again on a fresh server, three times in all.
    let mut attempt = 0;
    loop {
        attempt += 1;
        let mut display = std::env::var_os("DISPLAY")
            .is_none()
            .then(VirtualDisplay::start);
        let mut c = Command::new("pvbatch");
        if let Some(d) = &display {
            c.env("DISPLAY", &d.name);
        }
        let o = c
            .arg("--force-offscreen-rendering")
            .arg(repo().join("scripts/vtk_render.py"))
            .arg(out)
            .arg(&png)
            .output()
            .expect("pvbatch runs");
        let server = display.as_mut().map(VirtualDisplay::report);
        drop(display);
        let text = format!(
            "{}{}\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
            server.unwrap_or_default()
        );
        if o.status.success() {
            break;
        }
        let no_connection = text.contains("bad X server connection");
        assert!(
            no_connection && attempt < 3,
            "pvbatch (attempt {attempt}): {text}"
        );
    }
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png).expect("the PNG was written"),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (900, 1200));
    let px = info.color_type.samples();
    let coloured = buf[..info.buffer_size()]
        .chunks(px)
        .filter(|p| {
            let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
            // Not grey: a particle coloured by its layer.
            (r - g).abs().max((g - b).abs()).max((r - b).abs()) > 40
        })
        .count();
    assert!(
        coloured > 500,
        "{}: only {coloured} coloured pixels",
        png.display()
    );
}

/// An Xvfb server of our own, stopped on drop. It picks a free display itself
/// and reports it on `-displayfd` once it accepts connections: a display chosen
/// by a scan of lock files, waited for by its socket, could be dialled in the
/// moment between the socket's creation and the server's listening, or be
/// taken by a server started at the same time (seen in CI under load: "bad X
/// server connection"). It is stopped with SIGTERM, so that it removes its
/// lock and socket (SIGKILL left them behind in /tmp).
struct VirtualDisplay {
    name: String,
    server: std::process::Child,
    log: PathBuf,
}

impl VirtualDisplay {
    fn start() -> VirtualDisplay {
        use std::io::BufRead;
        let log = std::env::temp_dir().join(format!("dem-xvfb-{}.log", std::process::id()));
        let mut server = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1280x1280x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(std::process::Stdio::piped())
            .stderr(std::fs::File::create(&log).expect("a log file for Xvfb"))
            .spawn()
            .expect("Xvfb runs (apt-get install -y xvfb)");
        let mut line = String::new();
        let stdout = server.stdout.take().expect("Xvfb's stdout is piped");
        let _ = std::io::BufReader::new(stdout).read_line(&mut line);
        let Ok(n) = line.trim().parse::<u32>() else {
            let _ = server.kill();
            let _ = server.wait();
            panic!(
                "Xvfb reported no display ({line:?}): {}",
                std::fs::read_to_string(&log).unwrap_or_default()
            );
        };
        VirtualDisplay {
            name: format!(":{n}"),
            server,
            log,
        }
    }

    /// Whether the server still runs, and what it printed (for a failure).
    fn report(&mut self) -> String {
        let state = match self.server.try_wait() {
            Ok(None) => "running".to_string(),
            Ok(Some(status)) => format!("exited: {status}"),
            Err(e) => format!("unknown: {e}"),
        };
        let printed = std::fs::read_to_string(&self.log).unwrap_or_default();
        format!("Xvfb {} {state}; it printed: {printed}", self.name)
    }
}

impl Drop for VirtualDisplay {
    fn drop(&mut self) {
        let stopped = Command::new("kill")
            .arg(self.server.id().to_string())
            .status()
            .is_ok_and(|s| s.success());
        if !stopped {
            let _ = self.server.kill();
        }
        let _ = self.server.wait();
        let _ = std::fs::remove_file(&self.log);
    }
}

#[test]
fn spheres_and_their_walls_read_back_with_vtk_and_render_in_paraview() {
    if !clients() {
        return;
    }
    let dir = scratch("spheres");
    // --vtk overrides the scene's 0.05 s: 11 frames, the gate there in three.
    let out = run_scene(
        &dir,
        &hopper("Sphere(radius: 0.002)", 150),
        &["--vtk", "0.01", "--fields", "0.02"],
    );
    let text = check(&out);
    assert!(text.contains("index: 11 frames"), "{text}");
    assert!(
        text.contains("fields: 6 frames, density integrates"),
        "{text}"
    );
    assert!(text.contains("gate present then gone"), "{text}");
    render(&out);
}

#[test]
fn polyhedra_read_back_as_polyhedron_cells_and_render_in_paraview() {
    if !clients() {
        return;
    }
    let dir = scratch("dodecahedra");
    let shape = "Platonic(solid: Dodecahedron, size: Circumradius(0.0025))";
    let out = run_scene(&dir, &hopper(shape, 40), &[]);
    let text = check(&out);
    // The scene's own interval: frames at 0, 0.05 and 0.1 s, 40 dodecahedra
    // in the first (fewer later, as they leave).
    assert!(text.contains("index: 3 frames"), "{text}");
    let cells: usize = text
        .split("frames read, counts and ids as the discharge log, ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .expect("the check counts the polyhedron cells");
    assert!(cells >= 40, "{text}");
    render(&out);
}
