//! STABILITY.md: one section per question (a chart against dt / t_c, one
//! curve per method and shape, breakdowns marked; a table), the convergence
//! orders, the breakdown of each method, the degenerate contacts.

mod tangent;

use super::{hopper, tunnel, Method, Outcome, Row, Studies};
use crate::chart::{self, MapSeries};
use std::fmt::Write as _;
use std::path::Path;

/// The questions in page order: (name, file slug, y axis, what the figure is).
const QUESTIONS: [(&str, &str, &str, &str); 5] = [
    (
        "elastic bounce energy",
        "bounce",
        "largest |E - E0| / E0 in flight",
        "An elastic (e = 1) body dropped 0.1 mm onto a floor, face down; the largest relative error of the mechanical energy in flight over the bounces (30; quick: 5). t_c = pi / w0 on the floor. Theory: both schemes are the same leapfrog, stable for w0 dt < 2, i.e. dt / t_c < 2 / pi = 0.64. The contact's kink (the force switches on within a step) costs an energy error of order (w0 dt)^2 per bounce whose size and sign depend on the phase of the step at touch: irregular in dt (the slopes below are not orders), and adding up over the bounces like a random walk rather than staying bounded. 'energy gain' marks a rise above 10 % of the drop's energy. Symplectic Euler's reported energy adds O(dt): its velocity is half a step late (v g dt / 2).",
    ),
    (
        "restitution",
        "restitution",
        "|e_measured - e| / e",
        "Two bodies meeting head-on at 0.5 m/s each (dodecahedra face to face), e = 0.5, no gravity, averaged over 1024 phases of first touch (quick: 256; they start a gap apart that closes (k + 1/2) / 1024 of the way into the first step): the figure is the size of the phase mean of the signed error, the table gives its sign and the single phases' range. t_c is the pair's. Theory: the dashpot sees the half-step velocity in both schemes (the same leapfrog), a first-order error in dt / t_c (dem_core::verify::Impact::restitution_bound); the two schemes give the same restitution.",
    ),
    (
        "peak overlap",
        "overlap",
        "|peak overlap / closed form - 1|",
        "A body hitting a floor at 5 m/s (e = 0.9, dodecahedron face down): the deepest overlap against the closed form's delta_max (4.6 % of R for the sphere), averaged over 1024 phases of first touch as above (the deepest point sampled at whole steps falls short of the true peak by a phase-dependent amount). The default overlap guard (10 % of the radius) stops runs that overshoot too deep (blow-up, overlap guard).",
    ),
    (
        "rest on a plane",
        "rest",
        "residual speed sqrt(2 KE / m) (m/s)",
        "A body placed face down on a plane, e = 0.4, mu = 0.35, g = 9.81: settled for 0.3 s (quick 0.1 s), then watched for 0.2 s (quick 0.05 s). 'rocks': it moved more than 1 um or turned more than 1e-4 rad while watched (in brackets: how far it moved and turned).",
    ),
    (
        "tunnelling speed",
        "tunnel",
        "lowest passing speed / v*",
        "A sphere fired at an infinitely thin square Polygon wall (e = 0.5), the overlap guard lifted. The normal of a polygon contact points from its closest point to the centre, so a sphere whose centre reaches the plane is pushed on through. v* is the speed whose closed-form largest overlap is R (the contact cannot stop a faster sphere, at any step). The figure: the lowest speed that passes at the worst of three phases of the step, over v*.",
    ),
];

fn value(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3e}")
    } else {
        "-".into()
    }
}

fn cell(r: &Row) -> String {
    let v = if r.note.is_empty() {
        value(r.value)
    } else {
        format!("{} ({})", value(r.value), r.note)
    };
    match &r.outcome {
        Outcome::Fine => v,
        Outcome::BlowUp(why) => format!("{v} **blow-up** ({why})"),
        o => format!("{v} **{}**", o.label()),
    }
}

fn curve_label(body: super::scenes::Body, m: Method) -> String {
    format!("{}, {}", m.label(), body.label())
}

/// The slope of log error against log step between the two finest steps that ran.
fn order(rows: &[&Row]) -> Option<f64> {
    let fine: Vec<&&Row> = rows
        .iter()
        .filter(|r| r.outcome == Outcome::Fine && r.value.is_finite() && r.value > 0.0)
        .collect();
    if fine.len() < 2 {
        return None;
    }
    let (a, b) = (fine[0], fine[1]);
    Some((b.value / a.value).ln() / (b.ratio / a.ratio).ln())
}

/// Where a curve first broke, and how.
fn breakdown(rows: &[&Row]) -> String {
    match rows.iter().find(|r| r.outcome != Outcome::Fine) {
        None => "none in the sweep".into(),
        Some(r) => {
            let why = match &r.outcome {
                Outcome::BlowUp(w) => format!("blow-up ({w})"),
                o => o.label().to_string(),
            };
            format!("dt / t_c = {:.3}: {why}", r.ratio)
        }
    }
}

pub fn write(
    out: &Path,
    rows: &[Row],
    studies: &Studies,
    quick: bool,
    seconds: f64,
) -> Result<(), String> {
    let mut md = String::new();
    let form = if quick { " --quick" } else { "" };
    writeln!(md, "# The stability map\n\n{}", crate::provenance::stamp()).unwrap();
    writeln!(
        md,
        "\nWritten by `dem-validate stability{form}` ({seconds:.0} s wall time); do not edit by hand. \
         Every case runs on `CpuBackend<f64>` and `CpuBackend<f32>` with velocity Verlet and symplectic \
         Euler (the scene's `integrator`), for spheres (R = 4 mm) and dodecahedra (circumradius 4.95 mm), \
         1600 kg/m^3, K_n = 3.2e5 N/m. The step is given as dt / t_c, t_c the contact's duration in the \
         closed form (dem_core::verify::Impact). **Rows with dt / t_c > 0.2 are outside what a user may \
         run**: the load check refuses fewer than 5 steps per contact; the map builds those models at a \
         legal step and sets `model.time_step` afterwards. Vertical lines: 0.2 (the load check) and 2 / pi \
         (w0 dt = 2 at e = 1, the leapfrog's limit)."
    )
    .unwrap();
    writeln!(
        md,
        "\nBreakdowns: **blow-up** (a non-finite state, the overlap guard or the speed guard stopped the \
         run), **energy gain** (the energy guard stopped it, or it gained a tenth of its energy), \
         **tunnelled** (through a wall, measured, or the domain guard stopped it: out of the walls' box), **rocks** (a body at rest that moves). In the charts a cross on a curve's row at the top \
         marks each breakdown, labelled by its first letter."
    )
    .unwrap();
    if quick {
        writeln!(
            md,
            "\nThe quick form: 5 steps, fewer bounces, shorter rests, no hopper."
        )
        .unwrap();
    }
    summary(&mut md, rows);
    let marks = [
        (0.2, "load check"),
        (2.0 / std::f64::consts::PI, "w0 dt = 2"),
    ];
    for (k, (q, slug, y_desc, what)) in QUESTIONS.iter().enumerate() {
        let these: Vec<&Row> = rows.iter().filter(|r| r.question == *q).collect();
        if these.is_empty() {
            continue;
        }
        writeln!(md, "\n## {}{}\n\n{what}\n", q[..1].to_uppercase(), &q[1..]).unwrap();
        let mut curves: Vec<(String, Vec<&Row>)> = Vec::new();
        for r in &these {
            let label = curve_label(r.body, r.method);
            match curves.iter_mut().find(|c| c.0 == label) {
                Some(c) => c.1.push(r),
                None => curves.push((label, vec![r])),
            }
        }
        let series: Vec<MapSeries> = curves
            .iter()
            .map(|(label, rs)| MapSeries {
                label: label.clone(),
                points: rs.iter().map(|r| (r.ratio, r.value)).collect(),
                breaks: rs
                    .iter()
                    .filter(|r| r.outcome != Outcome::Fine)
                    .map(|r| (r.ratio, r.outcome.label().to_string()))
                    .collect(),
            })
            .collect();
        let file = format!("stability-{slug}.svg");
        chart::log_map(&out.join(&file), q, ("dt / t_c", y_desc), &series, &marks)?;
        writeln!(md, "![{q}]({file})\n").unwrap();
        if k == 0 {
            let png = format!("stability-{slug}.png");
            chart::log_map_png(&out.join(&png), q, ("dt / t_c", y_desc), &series, &marks)?;
            writeln!(md, "(also as [PNG]({png}))\n").unwrap();
        }
        // The table: one row per step, one column per curve.
        let mut ratios: Vec<f64> = these.iter().map(|r| r.ratio).collect();
        ratios.sort_by(f64::total_cmp);
        ratios.dedup();
        write!(md, "| dt / t_c |").unwrap();
        for (label, _) in &curves {
            write!(md, " {label} |").unwrap();
        }
        write!(md, "\n|---|").unwrap();
        for _ in &curves {
            write!(md, "---|").unwrap();
        }
        writeln!(md).unwrap();
        for x in &ratios {
            write!(md, "| {x:.4} |").unwrap();
            for (_, rs) in &curves {
                match rs.iter().find(|r| r.ratio == *x) {
                    Some(r) => write!(md, " {} |", cell(r)).unwrap(),
                    None => write!(md, " |").unwrap(),
                }
            }
            writeln!(md).unwrap();
        }
        writeln!(
            md,
            "\n| curve | slope between the two finest steps | first breakdown |\n|---|---|---|"
        )
        .unwrap();
        for (label, rs) in &curves {
            let slope = order(rs).map_or("-".into(), |s| format!("{s:.2}"));
            writeln!(md, "| {label} | {slope} | {} |", breakdown(rs)).unwrap();
        }
        if *q == "tunnelling speed" {
            let vs = tunnel::v_star();
            writeln!(
                md,
                "\nv* = {vs:.1} m/s. At the finest steps the lowest passing speed is v* itself: the \
                 criterion is the contact's depth (v > v*, whatever dt), not the step. In step units \
                 v* dt / R = (v* / (w0 R)) w0 dt, far below 1 for any step a user may run; the one-step \
                 jump (v dt > R plus the gap left before the step) only wins where it is lower than v* dt / R, \
                 beyond the load check. Not measured here (the guard was lifted): a sphere that \
                 reaches the plane within its contact passes overlaps of 10 % of R on the way, where the \
                 default overlap guard stops a run, so only the one-step jump can tunnel unnoticed."
            )
            .unwrap();
            write!(
                md,
                "\n| curve | dt / t_c | v_crit dt / R |\n|---|---|---|\n"
            )
            .unwrap();
            for (label, rs) in &curves {
                for r in rs {
                    let (m, rad) = super::scenes::Body::Sphere.mass_and_half_width();
                    let tc = dem_core::verify::Impact::new(super::scenes::K, m, 0.5).contact_time();
                    let x = r.value * vs * r.ratio * tc / rad;
                    writeln!(md, "| {label} | {:.4} | {} |", r.ratio, value(x)).unwrap();
                }
            }
        }
    }
    // The hopper, against the finest step of each method.
    let flows: Vec<&Row> = rows
        .iter()
        .filter(|r| r.question == "hopper flow rate")
        .collect();
    if !flows.is_empty() {
        writeln!(
            md,
            "\n## Hopper flow rate\n\ndata/scenes/hopper-60-spheres.ron reduced to 300 spheres (gate at \
             0.35 s, 0.6 s of discharge): the rate between 20 % and 80 % of the fill discharged, over the \
             finest step's rate of the same method (dt / t_c = {}); t_c the bead pair's 84 us, the lab \
             step 1e-5 s is 0.12 of it. Swept up to blow-up, to set beside the dense lattices' \
             limits (\"Dense beds\" below: 0.30 to 0.35 t_c at e = 0.4, the most aligned packings) and \
             the single contact's 0.46. One packing: the spread of packings (several per cent, REPORT.md) is not removed.\n",
            hopper::RATIOS[0]
        )
        .unwrap();
        write!(md, "| method |").unwrap();
        for r in hopper::RATIOS {
            write!(md, " {r} |").unwrap();
        }
        write!(md, "\n|---|").unwrap();
        for _ in hopper::RATIOS {
            write!(md, "---|").unwrap();
        }
        writeln!(md).unwrap();
        for m in Method::ALL {
            let rs: Vec<&&Row> = flows.iter().filter(|r| r.method == m).collect();
            let finest = rs
                .iter()
                .find(|r| r.ratio == hopper::RATIOS[0])
                .map(|r| r.value);
            write!(md, "| {} |", m.label()).unwrap();
            for x in hopper::RATIOS {
                match (rs.iter().find(|r| r.ratio == x), finest) {
                    (Some(r), Some(f)) if r.outcome == Outcome::Fine => {
                        write!(md, " {:.3} ({:.3} kg/s) |", r.value / f, r.value).unwrap()
                    }
                    (Some(r), _) => write!(md, " {} |", cell(r)).unwrap(),
                    _ => write!(md, " |").unwrap(),
                }
            }
            writeln!(md).unwrap();
        }
    }
    writeln!(
        md,
        "\n## Degenerate polyhedron contacts\n\nTwo dodecahedra overlapping by 1e-3 of the circumradius \
         in a degenerate pose, one turned through it (0 degrees) in equal steps; the separating-axis rule \
         (dem-core physics/polyhedron_contact). The force is K_n times the overlap along the normal, so a \
         finite, smooth overlap and a steady normal along the line of centres mean a finite, continuous, \
         normal-directed force. 'Largest step' against 'median step' (both over the set overlap): a jump \
         shows as a largest step far above the median.\n\n\
         | pose | sweep | poses without a finite contact | overlap at 0 / set | largest step | median step | normal off the centre line (deg) | largest normal turn between poses (deg) |\n\
         |---|---|---|---|---|---|---|---|"
    )
    .unwrap();
    for c in &studies.contacts {
        writeln!(
            md,
            "| {} | +-{} deg, {} poses | {} | {:.3} | {:.2e} | {:.2e} | {:.2} | {:.2} |",
            c.name,
            c.sweep_deg,
            c.samples,
            c.missing,
            c.overlap_at_zero,
            c.largest_step,
            c.median_step,
            c.normal_off_deg,
            c.normal_jump_deg
        )
        .unwrap();
    }
    dense_beds(&mut md, &studies.beds);
    if !studies.softened.is_empty() {
        stiffness_series(&mut md, &studies.softened);
    }
    tangent::section(&mut md, &studies.springs, &studies.chatters);
    let write =
        |name: &str, text: String| std::fs::write(out.join(name), text).map_err(|e| e.to_string());
    write("STABILITY.md", md)?;
    write("stability-beds.csv", beds_csv(&studies.beds))?;
    write(
        "stability-tangent.csv",
        tangent::csv(&studies.springs, &studies.chatters),
    )?;
    write("stability.csv", csv(rows))
}

/// The stiffness series: rate and peak overlap at K_n / f.
fn stiffness_series(md: &mut String, series: &[super::stiffness::Softened]) {
    use crate::suite::stats::mean_sd;
    writeln!(
        md,
        "\n## Stiffness reduction\n\n\
         The small hopper of the flow-rate question (300 beads of data/scenes/hopper-60-spheres.ron, \
         gate at 0.35 s, 0.6 s after it; Verlet, f64; fill seeds 1 to 3) with K_n (and a wall \
         stiffness) divided by f and the step multiplied by sqrt(f): dt / t_c = 0.12 at every f, so \
         the step costs no accuracy per contact; what changes is the overlap, deeper by sqrt(f) in an \
         impact (v / w0) and by f under a static load. Rate: 20 to 80 % of the fill discharged. \
         docs/validation/PARETO.md tests the same series over 8 packings of a larger bed.\n\n\
         | K_n / f | dt (s) | steady rate (kg/s), mean ± sd | against f = 1 | peak overlap (largest of the packings) | within the paper's 5 % |\n\
         |---|---|---|---|---|---|"
    )
    .unwrap();
    let rates = |s: &super::stiffness::Softened| -> Vec<f64> {
        s.runs
            .iter()
            .filter_map(|r| r.as_ref().ok().map(|r| r.0))
            .collect()
    };
    let base = series
        .first()
        .map(|s| mean_sd(&rates(s)).0)
        .unwrap_or(f64::NAN);
    for s in series {
        let ok = rates(s);
        let stopped: Vec<&String> = s.runs.iter().filter_map(|r| r.as_ref().err()).collect();
        let peak = s
            .runs
            .iter()
            .filter_map(|r| r.as_ref().ok().map(|r| r.1))
            .fold(0.0f64, f64::max);
        let (m, sd) = mean_sd(&ok);
        let (rate, against) = if ok.is_empty() {
            (
                format!(
                    "stopped: {}",
                    stopped[0].split_whitespace().collect::<Vec<_>>().join(" ")
                ),
                "-".into(),
            )
        } else {
            (
                format!("{m:.4} ± {sd:.4} ({} of {})", ok.len(), s.runs.len()),
                format!("{:+.1} %", 100.0 * (m / base - 1.0)),
            )
        };
        writeln!(
            md,
            "| {} | {:.3e} | {rate} | {against} | {} | {} |",
            s.factor,
            s.dt,
            if ok.is_empty() {
                "beyond the 10 % guard".to_string()
            } else {
                format!("{:.2} %", 100.0 * peak)
            },
            if ok.is_empty() {
                "**no**"
            } else if peak <= 0.05 {
                "yes"
            } else {
                "**no**"
            }
        )
        .unwrap();
    }
}

/// A row of stability-beds.csv: what tests/stability.rs reads.
#[derive(Default, serde::Serialize)]
struct BedRow {
    bed: String,
    method: String,
    e: f64,
    contacts: usize,
    single: f64,
    formula: f64,
    stable: f64,
    unstable: f64,
}

fn beds_csv(beds: &[super::bed::Critical]) -> String {
    let rows: Vec<BedRow> = beds
        .iter()
        .map(|c| BedRow {
            bed: c.bed.label().into(),
            // No comma: a plain split reads the file.
            method: c.method.label().replace(", ", " "),
            e: c.e,
            contacts: c.contacts,
            single: c.single,
            formula: c.formula,
            stable: c.measured.map_or(f64::NAN, |m| m.0),
            unstable: c.measured.map_or(f64::NAN, |m| m.1),
        })
        .collect();
    crate::rows::file(&rows)
}

/// A bisected limit's cells: the bracket, and its middle over the formula.
fn bracket_cells(measured: Option<(f64, f64)>, formula: f64) -> (String, String) {
    match measured {
        Some((lo, hi)) => (
            format!("{lo:.4} to {hi:.4}"),
            format!("{:.4}", 0.5 * (lo + hi) / formula),
        ),
        None => ("not bracketed".into(), "-".into()),
    }
}

/// The dense beds' critical steps beside their formula and the single contact's.
fn dense_beds(md: &mut String, beds: &[super::bed::Critical]) {
    writeln!(
        md,
        "\n## Dense beds: the critical step\n\n\
         Where methods fail in many bodies: a bed's highest eigenfrequency, not one contact's, sets \
         the step. Frictionless beads (dem-validate/src/stability/bed.rs) at static equilibrium under \
         gravity, every contact pressed (K_n d = the weight above it; the cubic bed squeezed 1e-8 m \
         between side walls), seeded by alternating velocities of 1e-6 m/s; the step bisected {} times \
         between 0.1 and 1.2 t_c, a trial of 20000 steps unstable when the positions' second difference \
         from step to step, sum |x_n+1 - 2 x_n + x_n-1|^2, grows 1e4-fold (or a guard stops it): a \
         mode beyond the limit flips sign every step, and positions, not velocities, because once \
         it has grown until lightly pressed contacts open it flips with a steady amplitude that \
         velocity Verlet's whole-step velocity (the mean of two opposite half steps) hides. t_c is the pair's contact time at that e. Formula: w_max dt = \
         2 (sqrt(1 + z^2) - z), w_max the bed's highest mode (chains of n beads along each axis: \
         2 sqrt(K/m) sin((2n - 1) pi / (2 (2n + 1))) on one wall, 2 sqrt(K/m) sin(n pi / (2 (n + 1))) \
         between two), z its damping ratio (z of the pair times sqrt(lambda / 2)); the single contact's \
         with w0 = sqrt(2 K / m) and z. At e = 1 (no dashpot) the formula is exact for leapfrog; at \
         e = 0.4 it is the central-difference limit with the damping on the half-step velocity for \
         proportional damping, which the wall contacts' dashpots (m_eff = m, not m / 2) break: \
         compared, not asserted. f64 only: f32's rounding of a position (~2e-9 m here) is a tenth of the \
         top contact's static overlap, and the bed would not be the linear system the formula is of.\n\n\
         The random bed (dem-validate/src/stability/poured.rs): 216 beads on a jittered lattice \
         dropped into a box 15 R square, settled for 2 s frictionless at e = 0.05 (to speeds of about \
         1e-5 m/s), then restarted with random velocities of 1e-6 m/s per axis; its w_max is the \
         largest eigenvalue of the settled contact network's stiffness matrix (K n n^T per contact, \
         translations only). It creeps (its residual imbalance), which the second difference hardly \
         sees, and its trials are 4000 steps, over which its network stays put. The same matrix for the lattices gives their chains' formula to \
         1e-12 (a unit test).\n\n\
         | bed | contacts per bead | method | e | contacts at start | single contact dt / t_c | bed formula dt / t_c | measured dt / t_c | measured / formula |\n\
         |---|---|---|---|---|---|---|---|---|",
        super::bed::BISECTIONS
    )
    .unwrap();
    for c in beds {
        let (measured, ratio) = bracket_cells(c.measured, c.formula);
        writeln!(
            md,
            "| {} | {:.2} | {} | {} | {} | {:.4} | {:.4} | {measured} | {ratio} |",
            c.bed.label(),
            c.mean_contacts,
            c.method.label(),
            c.e,
            c.contacts,
            c.single,
            c.formula,
        )
        .unwrap();
    }
}

/// Per question, the smallest dt / t_c at which any curve broke down, and how.
fn summary(md: &mut String, rows: &[Row]) {
    writeln!(
        md,
        "\n## Summary\n\n| question | first breakdown of any curve | curves broken there |\n|---|---|---|"
    )
    .unwrap();
    for (q, ..) in QUESTIONS {
        let broken: Vec<&Row> = rows
            .iter()
            .filter(|r| r.question == q && r.outcome != Outcome::Fine)
            .collect();
        let Some(first) = broken.iter().map(|r| r.ratio).min_by(f64::total_cmp) else {
            writeln!(md, "| {q} | none | |").unwrap();
            continue;
        };
        let there: Vec<String> = broken
            .iter()
            .filter(|r| r.ratio == first)
            .map(|r| format!("{} ({})", curve_label(r.body, r.method), r.outcome.label()))
            .collect();
        writeln!(md, "| {q} | {first:.4} | {} |", there.join("; ")).unwrap();
    }
}

/// A row of `stability.csv`, for scripts and the quick form's test:
/// question, shape, integrator, precision, dt / t_c, figure, breakdown.
#[derive(Default, serde::Serialize)]
struct CsvRow {
    question: String,
    shape: String,
    integrator: String,
    precision: &'static str,
    ratio: f64,
    value: f64,
    breakdown: String,
}

fn csv(rows: &[Row]) -> String {
    let rows: Vec<CsvRow> = rows
        .iter()
        .map(|r| CsvRow {
            question: r.question.to_string(),
            shape: r.body.label().to_string(),
            integrator: format!("{:?}", r.method.integrator),
            precision: if r.method.f32 { "f32" } else { "f64" },
            ratio: r.ratio,
            value: r.value,
            breakdown: r.outcome.label().to_string(),
        })
        .collect();
    crate::rows::file(&rows)
}
