//! `dem-validate stability --quick`: the map must find what the theory
//! predicts (docs/PHYSICS.md, "Integrators"; the reasons in each assertion).

use std::collections::HashMap;
use std::path::PathBuf;
use std::process::Command;

/// (question, shape, integrator, precision, ratio) -> (value, breakdown).
type Map = HashMap<(String, String, String, String, String), (f64, String)>;

fn run_quick() -> Map {
    let out = std::env::temp_dir().join(format!("dem-stability-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let status = Command::new(env!("CARGO_BIN_EXE_dem-validate"))
        .current_dir(&root)
        .args(["stability", "--quick", "--jobs", "2", "--out"])
        .arg(&out)
        .output()
        .expect("dem-validate runs");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let md = std::fs::read_to_string(out.join("STABILITY.md")).unwrap();
    for part in [
        "## Elastic bounce energy",
        "## Degenerate polyhedron contacts",
        "stability-bounce.png",
    ] {
        assert!(md.contains(part), "STABILITY.md lacks {part:?}");
    }
    assert!(out.join("stability-bounce.png").exists());
    dense_beds_break_where_their_highest_mode_says(&out);
    tangential_laws_break_where_the_spin_says(&out);
    let csv = std::fs::read_to_string(out.join("stability.csv")).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    csv.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                (
                    f[0].into(),
                    f[1].into(),
                    f[2].into(),
                    f[3].into(),
                    f[4].into(),
                ),
                (f[5].parse().unwrap_or(f64::NAN), f[6].into()),
            )
        })
        .collect()
}

/// Without a dashpot (e = 1) a bed of linear springs is stable under
/// leapfrog exactly while w_max dt < 2: the bisection's bracket (1.1 t_c /
/// 2^14 wide; the growth test's own shift is ~1e-8 relative) must hold the
/// formula to 1e-3, and the bed's limit lie below the single contact's by
/// w0 / w_max (0.71 for the lattices, 0.59 for the poured bed, whose w_max
/// is its network's top eigenvalue): the coordination, not the pair, sets
/// the step.
fn dense_beds_break_where_their_highest_mode_says(out: &std::path::Path) {
    let csv = std::fs::read_to_string(out.join("stability-beds.csv")).expect("stability-beds.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut seen = 0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let num = |name: &str| f[col(name)].parse::<f64>().unwrap_or(f64::NAN);
        if num("e") != 1.0 {
            continue;
        }
        seen += 1;
        let (lo, hi, formula) = (num("stable"), num("unstable"), num("formula"));
        let mid = 0.5 * (lo + hi);
        // The poured bed creeps at ~1e-5 m/s over a trial, so its network is
        // fixed only nearly: measured within 1e-4 of its formula, like the
        // lattices, which leaves the same 1e-3 room.
        assert!(
            (mid / formula - 1.0).abs() < 1e-3,
            "{l}: measured {lo}..{hi} against the formula {formula}"
        );
        assert!(
            num("contacts") > 0.0 && formula < 0.75 * num("single"),
            "{l}"
        );
    }
    assert!(seen >= 6, "{csv}");
}

/// The tangential laws' closed forms (dem-validate/src/stability/tangent.rs):
/// - the undamped Cundall-Strack spring of a bead on a floor is stable while
///   w_t dt < 2, w_t = sqrt(7 K_t / (2 m)): exact for leapfrog, so the
///   bracket (1.18 t_c / 2^14) holds the formula to 1e-3; with the dashpot
///   (C_t = C_n, e = 0.4) the central difference's limit with the damping on
///   the half-step velocity, 2 (sqrt(1 + z_t^2) - z_t) / w_t, which is what
///   the contact sees (docs/PHYSICS.md section 8), to the same 1e-3;
/// - the stick-slip law maps the slip to (1 - 7/2 min(mu, 1)) times itself
///   each step: to 1e-4 (the lever is R - delta / 2, not R: 3e-6 relative);
/// - past mu = 4/7 the friction chatters at Coulomb, +-mu m g to 1e-9
///   (F_N = m g to rounding), and symplectic Euler's reported slip swings
///   by +-7/4 mu g dt to 1e-3, while velocity Verlet's, reported half a
///   step after the force, stays put (below 1e-3 of it).
fn tangential_laws_break_where_the_spin_says(out: &std::path::Path) {
    let csv =
        std::fs::read_to_string(out.join("stability-tangent.csv")).expect("stability-tangent.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (mut springs, mut chatters) = (0, 0);
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let num = |name: &str| f[col(name)].parse::<f64>().unwrap_or(f64::NAN);
        if f[col("study")] == "spring limit" {
            springs += 1;
            let mid = 0.5 * (num("stable") + num("unstable"));
            assert!((mid / num("formula") - 1.0).abs() < 1e-3, "{l}");
            continue;
        }
        chatters += 1;
        let mu = num("mu");
        assert!((num("measured_factor") - num("factor")).abs() < 1e-4, "{l}");
        if mu < 4.0 / 7.0 {
            assert!(num("late_force") < 1e-9 && num("slip") == 0.0, "{l}");
            continue;
        }
        assert!((num("late_force") - 1.0).abs() < 1e-9, "{l}");
        let swing = num("measured_slip") / num("slip");
        if f[col("method")].starts_with("Verlet") {
            assert!(swing < 1e-3, "{l}");
        } else {
            assert!((swing - 1.0).abs() < 1e-3, "{l}");
        }
    }
    assert!(springs >= 6 && chatters >= 4, "{csv}");
}

fn get<'a>(
    m: &'a Map,
    q: &str,
    shape: &str,
    int: &str,
    prec: &str,
    ratio: &str,
) -> &'a (f64, String) {
    m.get(&(
        q.into(),
        shape.into(),
        int.into(),
        prec.into(),
        ratio.into(),
    ))
    .unwrap_or_else(|| panic!("no row {q} {shape} {int} {prec} {ratio}"))
}

const SCHEMES: [&str; 2] = ["VelocityVerlet", "SymplecticEuler"];

#[test]
fn the_quick_stability_map_finds_what_the_theory_predicts() {
    let m = run_quick();
    for int in SCHEMES {
        for prec in ["f64", "f32"] {
            for shape in ["sphere", "dodecahedron"] {
                // Elastic bounce, w0 dt = 0.03: bounded, the kink's (w0 dt)^2 ~ 1e-3
                // (and f32 rounding of the same order); no breakdown.
                let (v, b) = get(&m, "elastic bounce energy", shape, int, prec, "0.01");
                assert!(b.is_empty() && *v < 1e-2, "{int} {prec} {shape}: {v} {b}");
                // dt / t_c = 0.8: w0 dt = 2.5, beyond the leapfrog's limit of 2: the
                // contact oscillation grows and the run gains energy or blows up.
                let (_, b) = get(&m, "elastic bounce energy", shape, int, prec, "0.8");
                assert!(
                    b == "energy gain" || b == "blow-up",
                    "{int} {prec} {shape} at 0.8: {b:?}"
                );
            }
        }
        // The restitution error, averaged over the phase of first touch, is
        // first order (the dashpot's half-step lag): the slope of log error
        // between dt / t_c = 0.01 and 0.04 is 1; 0.85 .. 1.15 holds the 256
        // phases' sampling error (about 1 %) and the next order's share (the
        // 4096-phase slope is 0.95).
        let (fine, _) = get(&m, "restitution", "sphere", int, "f64", "0.01");
        let (coarse, _) = get(&m, "restitution", "sphere", int, "f64", "0.04");
        let slope = (coarse / fine).ln() / 4f64.ln();
        assert!((0.85..1.15).contains(&slope), "{int}: slope {slope}");
        // Tunnelling: at small steps a sphere passes the thin wall exactly when the
        // contact cannot stop it (v* to the bisection's 0.2 %, the step's few-%
        // error of the peak overlap); at dt / t_c = 0.8 one step carries it past
        // (v dt > R / (1 - 0.1) at the worst phase: v / v* ~ 0.32).
        let (v, _) = get(&m, "tunnelling speed", "sphere", int, "f64", "0.01");
        assert!((0.97..1.03).contains(v), "{int}: {v}");
        let (v, b) = get(&m, "tunnelling speed", "sphere", int, "f64", "0.8");
        assert!(b == "tunnelled" && *v < 0.5, "{int} at 0.8: {v} {b}");
    }
    // The same leapfrog: a binary impact rebounds alike under both schemes.
    for ratio in ["0.01", "0.04", "0.16"] {
        let (a, _) = get(&m, "restitution", "sphere", SCHEMES[0], "f64", ratio);
        let (b, _) = get(&m, "restitution", "sphere", SCHEMES[1], "f64", ratio);
        assert!((a - b).abs() < 1e-9, "{ratio}: {a} vs {b}");
    }
}
