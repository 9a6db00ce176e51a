//! The page's section on the tangential laws' limits, and its CSV
//! (stability-tangent.csv, which tests/stability.rs reads).

use crate::stability::tangent::{self, Chatter, SpringLimit};
use std::fmt::Write as _;

pub fn section(md: &mut String, springs: &[SpringLimit], chatters: &[Chatter]) {
    writeln!(
        md,
        "\n## Tangential laws: the spin's share\n\n\
         A bead (R = 4 mm) at rest on a floor at its static overlap (K_n d = m g: the normal mode is \
         not excited), its contact point set slipping along the floor (dem-validate/src/stability/tangent.rs). \
         A tangential impulse J there changes the slip by J (1/m + R^2/I) = 7/2 J/m: the spin, not the \
         mass alone, sets what the tangential laws do. Spheres only: a dodecahedron at rest rocks \
         (\"Rest on a plane\" above, docs/PHYSICS.md \"Polyhedra at rest\"), which would hide the law's \
         own behaviour.\n\n\
         **The Cundall-Strack spring's critical step.** Kicked at 1e-6 m/s with mu = 10 (the spring \
         force starts some 2e3 times below Coulomb), the step bisected {} times between 0.02 and \
         1.2 t_c (t_c: the bead's contact time on the floor at that e), a trial of 20000 steps \
         unstable when the peak friction force of its last 200 steps is 100 times the stable \
         oscillation's amplitude K_t v / w_t (the force, not the energy: an unstable spring soon slides and chatters at the Coulomb \
         cap, where velocity Verlet reports the cycle's mid-point velocity). Formula (docs/PHYSICS.md section 9, the loader's \
         `stability_limit`): w_t dt = 2 (sqrt(1 + z_t^2) - z_t), w_t = sqrt(7 K_t / (2 m)), \
         z_t = (C_t/C_n) z sqrt(7 K_n / (2 K_t)); exact for leapfrog without damping, the central \
         difference's limit with the dashpot on the half-step velocity otherwise.\n\n\
         | method | K_t / K_n | C_t / C_n | e | normal spring's limit dt / t_c | formula dt / t_c | measured dt / t_c | measured / formula |\n\
         |---|---|---|---|---|---|---|---|",
        tangent::BISECTIONS
    )
    .unwrap();
    for c in springs {
        let (measured, ratio) = super::bracket_cells(c.measured, c.formula);
        writeln!(
            md,
            "| {} | {} | {} | {} | {:.4} | {:.4} | {measured} | {ratio} |",
            c.method.label(),
            c.stiffness_ratio,
            c.damping_ratio,
            c.e,
            c.normal,
            c.formula,
        )
        .unwrap();
    }
    writeln!(
        md,
        "\nK_t = K_n is LIGGGHTS' choice and the shipped scenes'; at K_t = 10 K_n the spring, not \
         the normal contact, sets the step. The loader refuses a step beyond the formula's limit \
         (taken for the lightest pair, m_eff = m / 2, a 1 / sqrt(2) of the bead on the floor's)."
    )
    .unwrap();
    chatter_table(md, chatters);
}

fn chatter_table(md: &mut String, chatters: &[Chatter]) {
    writeln!(
        md,
        "\n**The stick-slip law at rest.** The default law (BLAZE-DEM's, docs/PHYSICS.md section 4) \
         below the Coulomb limit applies mu |V_T| m_eff / dt, meant to stop the slip within a step; \
         with the spin's 7/2 each step maps the slip to (1 - 7/2 min(mu, 1)) times itself. Past \
         mu = 4/7 that factor is below -1: the slip grows until Coulomb caps the force and then \
         alternates between +-7/4 mu g dt, the friction force +-mu m g every step: a bead at rest \
         whose friction chatters at the Coulomb limit (its energy is tiny, ~m (mu g dt)^2, but a \
         resting bed's tangential forces are then noise at their limit, not the static forces). \
         Started slipping at 1e-9 m/s, e = 0.4, {} steps; the measured factor is the friction \
         force's from step to step over steps {} to {}; over the last 100 steps, the late force is the \
         largest and the late slip half the range (the cycle is neutral: +-7/4 mu g dt about whatever \
         offset the growth left). Velocity Verlet reports the velocity half a step after the force, at the \
         mid-point of the cycle, so its slip column reads near zero while its force chatters alike.\n\n\
         | method | mu | dt (s) | dt / t_c | factor, closed form | factor, measured | late \\|F_T\\| / (mu m g) | chattering slip, closed form (m/s) | late slip's half range, measured (m/s) |\n\
         |---|---|---|---|---|---|---|---|---|",
        tangent::CHATTER_STEPS,
        tangent::FACTOR_STEPS.0,
        tangent::FACTOR_STEPS.1,
    )
    .unwrap();
    for c in chatters {
        writeln!(
            md,
            "| {} | {} | {:.2e} | {:.4} | {:.3} | {:.3} | {:.3e} | {:.3e} | {:.3e} |",
            c.method.label(),
            c.mu,
            c.dt,
            c.ratio,
            c.factor,
            c.measured_factor,
            c.late_force,
            c.slip,
            c.measured_slip,
        )
        .unwrap();
    }
    writeln!(
        md,
        "\nThe lab bead's mu = 0.35 (factor -0.225) settles in a few steps, mu = 0.5 (-0.75) slowly; \
         above 4/7 (0.6 to 1 is common for rough grains) a resting contact chatters. The Cundall-Strack spring (above) holds a resting contact instead, \
         which is why the Janssen column and the LIGGGHTS silo use it."
    )
    .unwrap();
}

/// A row of stability-tangent.csv: one spring limit or one stick-slip case.
#[derive(Default, serde::Serialize)]
struct TangentRow {
    study: &'static str,
    method: String,
    stiffness_ratio: f64,
    damping_ratio: f64,
    e: f64,
    mu: f64,
    dt: f64,
    formula: f64,
    stable: f64,
    unstable: f64,
    factor: f64,
    measured_factor: f64,
    late_force: f64,
    slip: f64,
    measured_slip: f64,
}

pub fn csv(springs: &[SpringLimit], chatters: &[Chatter]) -> String {
    let nan = f64::NAN;
    // No comma in a label: a plain split reads the file.
    let label = |m: crate::stability::Method| m.label().replace(", ", " ");
    let mut rows: Vec<TangentRow> = springs
        .iter()
        .map(|c| TangentRow {
            study: "spring limit",
            method: label(c.method),
            stiffness_ratio: c.stiffness_ratio,
            damping_ratio: c.damping_ratio,
            e: c.e,
            formula: c.formula,
            stable: c.measured.map_or(nan, |m| m.0),
            unstable: c.measured.map_or(nan, |m| m.1),
            ..Default::default()
        })
        .collect();
    rows.extend(chatters.iter().map(|c| TangentRow {
        study: "stick-slip at rest",
        method: label(c.method),
        e: 0.4,
        mu: c.mu,
        dt: c.dt,
        factor: c.factor,
        measured_factor: c.measured_factor,
        late_force: c.late_force,
        slip: c.slip,
        measured_slip: c.measured_slip,
        ..Default::default()
    }));
    crate::rows::file(&rows)
}
