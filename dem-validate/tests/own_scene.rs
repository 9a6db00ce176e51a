//! A user's own scene, start to finish, as a hopper engineer writes one: walls
//! from an STL file, a gate of their own, a size distribution. Each test is a
//! mistake a newcomer made (docs/SCENES.md, "Start checks"; docs/OUTPUT.md):
//! the gate is any removed wall and the figures count from it; particles that
//! would fall out of the scene are refused, and discharges before the gate are
//! warned of; unit slips are warned of with the likely cause; the discharge
//! is split by size class and adds up to discharge.csv.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dem-own-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let stl = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/scenes/meshes/conical-silo.stl");
    std::fs::copy(stl, dir.join("silo.stl")).unwrap();
    dir
}

/// The conical silo of data/scenes (r = 0.06 m, outlet r = 0.02 m at z = 0)
/// from its STL, with `particles`, a gate removed at 0.15 s and `extra` fields.
fn silo(particles: &str, extra: &str) -> String {
    format!(
        r#"Scene(
    name: "own", gravity: (0.0, 0.0, -9.81), end_time: 0.6,
    output: (interval: 0.01),
    materials: [Material(name: "bead", density: 2500.0, restitution: 0.5, friction: 0.4,
        wall_friction: 0.4, stiffness: Normal(2.0e4))],
    particles: [{particles}],
    walls: [
        Wall(name: "silo", shape: File(path: "silo.stl")),
        Wall(name: "gate", shape: Polygon(vertices: [(-0.021, -0.021, 0.0), (0.021, -0.021, 0.0),
            (0.021, 0.021, 0.0), (-0.021, 0.021, 0.0)]), removed_at: Some(0.15)),
    ],
    sinks: [Sink(point: (0.0, 0.0, -0.02), normal: (0.0, 0.0, 1.0))],
    {extra}
)"#
    )
}

/// 200 beads of two sizes at random in the cylinder, clear of its sides.
const FILL: &str = r#"Random(count: 200, sizes: (classes: [(shape: Sphere(radius: 0.003), fraction: 0.5),
    (shape: Sphere(radius: 0.0045), fraction: 0.5)]), material: "bead",
    region: (min: (-0.035, -0.035, 0.09), max: (0.035, 0.035, 0.2)), seed: 5)"#;

fn run(name: &str, text: &str, args: &[&str]) -> (Output, PathBuf) {
    let dir = scratch(name);
    std::fs::write(dir.join("scene.ron"), text).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_dem-validate"))
        .arg("run")
        .arg(dir.join("scene.ron"))
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .args(args)
        .output()
        .unwrap();
    (o, out)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// Columns 0 and 2 of a CSV file's rows: (time, mass) in the discharge files.
fn time_and_mass(path: &Path) -> Vec<(f64, f64)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().unwrap(), f[2].parse().unwrap())
        })
        .collect()
}

fn events(out: &Path) -> Vec<(f64, f64)> {
    time_and_mass(&out.join("discharge_events.csv"))
}

/// The earliest removed wall is the gate, the plan says so, and t50, the
/// kinetic energy at the gate and the flow-pattern tags count from it.
#[test]
fn a_removed_wall_of_ones_own_is_the_gate() {
    let (o, out) = run("gate", &silo(FILL, ""), &["--vtk", "0.05"]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("gate                 walls[1] 'gate' at 0.15 s (the earliest removed wall"),
        "{err}"
    );
    let s = summary(&out);
    assert_eq!(s["gate_open_time_s"], 0.15);
    assert!(s["kinetic_energy_at_gate_j"].as_f64().is_some(), "{s}");
    // t50 is the time from the gate to the event that takes half the fill mass.
    let fill = s["fill_mass_kg"].as_f64().unwrap();
    let mut m = 0.0;
    let half = events(&out)
        .into_iter()
        .find(|(_, dm)| {
            m += dm;
            m >= 0.5 * fill
        })
        .expect("half the fill leaves")
        .0;
    let t50 = s["flow"]["t50_s"].as_f64().unwrap();
    // (to a tenth of the mean time between discharges: the file's masses are rounded)
    assert!(
        (t50 - (half - 0.15)).abs() < 1e-4,
        "t50 {t50}, half out at {half}"
    );
    // The frames' tags were taken at the gate.
    let frame = std::fs::read(out.join("vtk/particles_00004.vtu")).unwrap();
    let tag = br#"Name="tags_taken_at" NumberOfTuples="1" format="ascii">0.15<"#;
    assert!(
        frame.windows(tag.len()).any(|w| w == tag),
        "the tags are the gate's"
    );
}

/// With two removed walls the scene may name its gate; a wrong name is refused.
#[test]
fn a_scene_names_its_gate_among_several_removed_walls() {
    let lid = r#"Wall(name: "lid", shape: Polygon(vertices: [(-0.07, -0.07, 0.31), (0.07, -0.07, 0.31),
        (0.07, 0.07, 0.31), (-0.07, 0.07, 0.31)]), removed_at: Some(0.05)),"#;
    let text = silo(FILL, r#"gate: "gate","#)
        .replace("    walls: [\n", &format!("    walls: [\n        {lid}\n"));
    let (o, out) = run("named", &text, &["--until", "0.2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the scene names it (gate)"),
        "{}",
        stderr(&o)
    );
    assert_eq!(summary(&out)["gate_open_time_s"], 0.15);
    let (o, _) = run(
        "named-wrong",
        &text.replace(r#"gate: "gate""#, r#"gate: "door""#),
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("gate: names the wall 'door'"),
        "{}",
        stderr(&o)
    );
}

/// A lattice reaching outside the STL silo is refused where its particles
/// have no wall below or around them; told it is meant, the run goes on and
/// warns of the particles that left before the gate, in its output and in
/// summary.json.
#[test]
fn particles_outside_the_mesh_are_refused_or_warned_of() {
    let outside = r#"Lattice(count: 600, shape: Sphere(radius: 0.003), material: "bead",
        region: (min: (-0.06, -0.06, 0.09), max: (0.06, 0.06, 0.29)), seed: 7)"#;
    let (o, _) = run("outside", &silo(outside, ""), &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("particles[0] (its particle") && err.contains("no wall below it or around it"),
        "{err}"
    );
    // The gate at 0.4 s: the beads outside fall 0.11 m or more to the sink first.
    let allowed = silo(outside, "outside_walls_allowed: true,").replace("Some(0.15)", "Some(0.4)");
    let (o, out) = run("outside-allowed", &allowed, &["--until", "0.45"]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("discharged before the gate walls[1] 'gate' opened at 0.4 s"),
        "{err}"
    );
    let warnings = summary(&out)["warnings"].to_string();
    assert!(
        warnings.contains("discharged before the gate"),
        "{warnings}"
    );
}

/// Unit slips that still run are warned of with the likely cause: an STL in
/// millimetres, a density in g/cm^3; a gate that opens after the run's end.
#[test]
fn unit_slips_and_a_late_gate_are_warned_of() {
    let text = silo(FILL, "")
        .replace(
            r#"File(path: "silo.stl")"#,
            r#"File(path: "silo.stl", scale: 1.5)"#,
        )
        .replace("density: 2500.0", "density: 2.5");
    let (o, _) = run(
        "units",
        &text.replace("removed_at: Some(0.15)", "removed_at: Some(0.9)"),
        &["--until", "0.01"],
    );
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("density of 2.5 kg/m^3: if that was meant in g/cm^3 write 2500"),
        "{err}"
    );
    assert!(
        err.contains("opens at 0.9 s, at or after the run's end (--until 0.01 s)"),
        "{err}"
    );
    // The same silo read as millimetres would be 60 m across.
    let text = silo(FILL, "").replace(
        r#"File(path: "silo.stl")"#,
        r#"File(path: "silo.stl", scale: 1000.0)"#,
    );
    let (o, _) = run("mm", &text, &[]);
    let err = stderr(&o);
    assert!(
        err.contains("is it in millimetres? Scenes are in metres: scale: 1"),
        "{err}"
    );
}

/// discharge_classes.csv: at every row time the classes' discharged masses
/// add up to discharge.csv's, each class's fraction of itself rises to 1 when
/// the silo has emptied, and the normalised shares average to 1 over the
/// classes weighted by their fill fractions.
#[test]
fn the_discharge_is_split_by_size_class() {
    let (o, out) = run("classes", &silo(FILL, ""), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let curve = time_and_mass(&out.join("discharge.csv"));
    let text = std::fs::read_to_string(out.join("discharge_classes.csv")).unwrap();
    let rows: Vec<Vec<String>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(
        rows.len(),
        2 * curve.len(),
        "two classes at each curve time"
    );
    for (k, (t, mass)) in curve.iter().enumerate() {
        let pair = &rows[2 * k..2 * k + 2];
        let time: f64 = pair[0][0].parse().unwrap();
        assert!((time - t).abs() < 1e-9);
        let sum: f64 = pair.iter().map(|r| r[4].parse::<f64>().unwrap()).sum();
        assert!(
            (sum - mass).abs() <= 1e-9 * mass.max(1e-12),
            "{t}: {sum} against {mass}"
        );
    }
    let s = summary(&out);
    if s["particles_left"] == 0 {
        let last = &rows[rows.len() - 2..];
        for r in last {
            assert_eq!(r[5], "1.000000", "{r:?}");
        }
    }
    assert!(
        rows[0][2].starts_with("sphere d 6.000 mm") && rows[1][2].starts_with("sphere d 9.000 mm")
    );
}

/// The loads of a settled poured bed add up to its weight within 1 % under
/// both tangential laws (docs/OUTPUT.md, "Wall loads"): each sample is the
/// mean over one contact time, which cancels the stick-slip law's
/// step-to-step ring (+-5 % of the weight in this bed). The bed: 300 beads of
/// two sizes poured into the closed silo in 0.15 s, settled by 0.5 s; the
/// samples of 0.5 to 0.7 s are averaged (the bed's slow ring, a few tenths of
/// a percent, averages out over them).
#[test]
fn a_settled_poured_beds_loads_add_up_to_its_weight() {
    let pour = r#"Pour(sizes: (fractions_by: Mass, classes: [(shape: Sphere(radius: 0.0025), fraction: 0.5),
        (shape: Sphere(radius: 0.0035), fraction: 0.5)]), material: "bead",
        region: Region(min: (-0.035, -0.035, 0.12), max: (0.035, 0.035, 0.2)),
        rate: Count(300), end: 0.15, seed: 2)"#;
    for (law, contact) in [
        ("stick-slip", ""),
        (
            "cundall-strack",
            "contact: (tangential: CundallStrack(stiffness_ratio: 0.8, damping_ratio: 0.5)),",
        ),
    ] {
        let text = silo(pour, &format!("{contact} end_when_still: None,"))
            .replace("removed_at: Some(0.15)", "removed_at: Some(5.0)")
            .replace("end_time: 0.6", "end_time: 0.7");
        let (o, out) = run(&format!("loads-{law}"), &text, &["--wall-loads", "0.01"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let s = summary(&out);
        let weight = 9.81 * s["mass_in_scene_kg"].as_f64().unwrap();
        assert_eq!(s["particles_poured"], 300);
        let text = std::fs::read_to_string(out.join("wall_loads.csv")).unwrap();
        let mut by_time = std::collections::BTreeMap::<String, f64>::new();
        for l in text.lines().skip(1) {
            let f: Vec<&str> = l.split(',').collect();
            *by_time.entry(f[0].to_string()).or_default() -= f[4].parse::<f64>().unwrap();
        }
        let late: Vec<f64> = by_time
            .iter()
            .filter(|(t, _)| (0.5..=0.7).contains(&t.parse::<f64>().unwrap()))
            .map(|(_, f)| f / weight)
            .collect();
        let mean = late.iter().sum::<f64>() / late.len() as f64;
        eprintln!(
            "{law}: cone and gate carry {mean:.4} of the weight ({} samples)",
            late.len()
        );
        assert!((mean - 1.0).abs() < 0.01, "{law}: {mean}");
    }
}
