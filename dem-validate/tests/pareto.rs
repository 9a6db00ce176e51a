//! `dem-validate pareto --quick`: every point measured, the front what its
//! definition says, the impacts within the closed-form bound of velocity
//! Verlet, f32 and the GPU agreeing with f64 to rounding, the skins agreeing
//! within the packing spread. Reads the pareto.csv the command writes.

use dem_core::physics::contact_law::NormalModel;
use dem_core::verify::Impact;
use std::path::PathBuf;
use std::process::Command;

struct Row {
    question: String,
    series: String,
    dt: f64,
    engine: String,
    skin: f64,
    plotted: bool,
    cost: f64,
    value: f64,
    error: f64,
    on_front: bool,
}

fn rows(csv: &str) -> Vec<Row> {
    csv.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 13, "a row of 13 fields: {l}");
            let num = |k: usize| f[k].parse::<f64>().unwrap_or(f64::NAN);
            Row {
                question: f[0].into(),
                series: f[1].into(),
                dt: num(3),
                engine: f[4].into(),
                skin: num(5),
                plotted: f[8] == "true",
                cost: num(9),
                value: num(10),
                error: num(11),
                on_front: f[12] == "true",
            }
        })
        .collect()
}

/// f32 against f64 on one impact: the overlap is a difference of positions
/// of size r = 4 mm rounded to 2^-24 relative, against a deepest overlap of
/// v0 / w_d ~ 26 um: about 1e-5 of the force per step, over the 10 to 70
/// steps of a contact at most ~3e-4 of the rebound (measured: up to 6e-5).
const F32_BOUND: f64 = 3e-4;

#[test]
fn the_quick_speed_accuracy_chart_is_consistent() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = std::env::temp_dir().join(format!("dem-pareto-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = Command::new(env!("CARGO_BIN_EXE_dem-validate"))
        .current_dir(&root)
        .args(["pareto", "--quick", "--out"])
        .arg(&out)
        .output()
        .expect("dem-validate runs");
    assert!(
        run.status.success(),
        "pareto --quick failed ({:?}):\n{}",
        run.status,
        String::from_utf8_lossy(&run.stderr)
    );
    let md = std::fs::read_to_string(out.join("PARETO.md")).expect("PARETO.md");
    for part in [
        "# Speed against accuracy",
        "Machine: ",
        "pareto --quick",
        "**A flow rate to 2.00 %**",
        "**A flow pattern**",
        "**A force on a wall**",
        "| question | setting |",
    ] {
        assert!(md.contains(part), "PARETO.md lacks {part:?}:\n{md}");
    }
    for chart in ["pareto.svg", "pareto.png"] {
        let len = std::fs::metadata(out.join(chart)).map_or(0, |m| m.len());
        assert!(len > 1000, "{chart}: {len} bytes");
    }
    let rows = rows(&std::fs::read_to_string(out.join("pareto.csv")).expect("pareto.csv"));
    let gpu = rows.iter().any(|r| r.engine.starts_with("gpu"));
    if std::env::var_os("DEM_REQUIRE_GPU").is_some() {
        assert!(gpu, "DEM_REQUIRE_GPU is set but no GPU point was run");
    }

    // Every point measured.
    for r in &rows {
        assert!(
            r.cost.is_finite() && r.cost > 0.0 && r.error.is_finite() && r.value.is_finite(),
            "{} / {}: cost {}, value {}, error {}",
            r.question,
            r.series,
            r.cost,
            r.value,
            r.error
        );
    }

    // The front: non-empty per question; a front point is beaten by none, any
    // other point by some.
    let questions: Vec<&str> = {
        let mut q: Vec<&str> = rows.iter().map(|r| r.question.as_str()).collect();
        q.dedup();
        q
    };
    assert_eq!(questions.len(), 4, "{questions:?}");
    for q in &questions {
        let pts: Vec<&Row> = rows
            .iter()
            .filter(|r| r.question == *q && r.plotted)
            .collect();
        assert!(pts.iter().any(|r| r.on_front), "{q}: empty front");
        for a in &pts {
            let beaten = pts.iter().any(|b| {
                b.cost <= a.cost && b.error <= a.error && (b.cost < a.cost || b.error < a.error)
            });
            assert_eq!(
                a.on_front, !beaten,
                "{q}: {} at ({}, {})",
                a.series, a.cost, a.error
            );
        }
    }

    // The impacts: within the first-order bound of velocity Verlet with the
    // dashpot (dem_core::verify, docs/PHYSICS.md "Time step"), for the lab bead.
    let (rho, r, k, e) = (1600.0, 0.004, 3.2e5, 0.45);
    let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    for (q, m_eff) in [
        ("binary impact restitution", m / 2.0),
        ("wall impact restitution", m),
    ] {
        let closed = Impact::for_law(NormalModel::Linear, k, m_eff, e);
        let of = |engine: &str| -> Vec<&Row> {
            rows.iter()
                .filter(|row| row.question == q && row.engine == engine)
                .collect()
        };
        let f64s = of("cpu f64");
        assert!(f64s.len() >= 3, "{q}: {} f64 points", f64s.len());
        for p in &f64s {
            let bound = closed.restitution_bound(e, p.dt);
            assert!(
                p.error <= bound,
                "{q} at dt {}: error {} over the bound {bound}",
                p.dt,
                p.error
            );
            for other in ["cpu f32", "gpu f32"] {
                if let Some(o) = of(other).into_iter().find(|o| o.dt == p.dt) {
                    let gap = (o.value - p.value).abs() / p.value;
                    assert!(
                        gap <= F32_BOUND,
                        "{q} at dt {}: {other} is {gap} off f64",
                        p.dt
                    );
                }
            }
        }
        // Hence at the finest step f64 is no worse than f32 beyond rounding.
        let finest = f64s.iter().map(|p| p.dt).fold(f64::INFINITY, f64::min);
        let at = |engine: &str| {
            of(engine)
                .into_iter()
                .find(|p| p.dt == finest)
                .map(|p| p.error)
        };
        let (e64, e32) = (
            at("cpu f64").unwrap(),
            at("cpu f32").expect("f32 at the finest step"),
        );
        assert!(e64 <= e32 + F32_BOUND, "{q}: f64 {e64} against f32 {e32}");
    }

    // The skins: the lists hold the same contacts whatever the skin, so only
    // the order of the sums (rounding) differs; the chaotic flow grows that
    // into another realisation of the same flow, which the packing spread
    // bounds; three times it, as a spread from three packings is itself
    // uncertain by about half. The spread comes from the PARETO.md line.
    let floor = md
        .lines()
        .find(|l| l.starts_with("- **bead hopper flow rate**"))
        .and_then(|l| l.split("packing spread (sd / mean) ").nth(1))
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse::<f64>().ok())
        .expect("the bead hopper's packing spread")
        / 100.0;
    let skins: Vec<&Row> = rows
        .iter()
        .filter(|r| r.series == "neighbour skin")
        .collect();
    assert_eq!(skins.len(), 5);
    let base = skins
        .iter()
        .find(|r| r.skin == 0.1)
        .expect("the default skin")
        .value;
    for s in &skins {
        let gap = (s.value - base).abs() / base;
        assert!(
            gap <= 3.0 * floor,
            "skin {}: rate {} against {base} at skin 0.1 ({gap} > 3 x spread {floor})",
            s.skin,
            s.value
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
