//! Case 4: the LIGGGHTS silo with several packings against the LIGGGHTS
//! figures and its discharge curve.

use super::*;

/// The LIGGGHTS curve: (t, per-seed fractions).
pub(super) fn read_curve() -> Result<Vec<(f64, Vec<f64>)>, Failure> {
    let text = std::fs::read_to_string(SILO_CURVE).map_err(|e| {
        Failure::BadInput(format!(
            "{SILO_CURVE}: cannot read the LIGGGHTS discharge curve: {e}\n  fix: run the suite \
             from the repository root"
        ))
    })?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.starts_with('#') || line.starts_with("t_s") || line.trim().is_empty() {
            continue;
        }
        let v: Result<Vec<f64>, _> = line.split(',').map(|f| f.trim().parse::<f64>()).collect();
        match v {
            Ok(v) if v.len() >= 4 => out.push((v[0], v[1..4].to_vec())),
            _ => {
                return Err(Failure::BadInput(format!(
                    "{SILO_CURVE}: line {} is not t, three fractions, ...\n  fix: restore it from \
                     the repository (git checkout -- {SILO_CURVE}): LIGGGHTS' curve of \
                     docs/reference/peer-codes.md section 1",
                    k + 1
                )))
            }
        }
    }
    Ok(out)
}

/// A time in s, or "not reached".
pub(super) fn time_text(t: f64) -> String {
    if t.is_finite() {
        format!("{t:.2}")
    } else {
        "not reached".into()
    }
}

/// One packing of the silo: its rate (particles/s), t50 and t90 after the
/// plug's removal, the spheres left at the horizon, the bulk density, the
/// highest centre at the removal, and its discharged fraction against time.
pub(super) struct SiloRow {
    pub(super) packing: u32,
    pub(super) name: String,
    /// Rate, t50, t90, left.
    pub(super) row: [f64; 4],
    pub(super) rho_b: f64,
    pub(super) zmax: f64,
    pub(super) curve: Vec<(f64, f64)>,
}

/// Our packings' means and spreads (rate, t50, t90, left) and the rate's margin.
pub(super) struct SiloMeans {
    pub(super) mean: [f64; 4],
    pub(super) sd: [f64; 4],
    pub(super) tol: f64,
}

/// What the silo gives, before any of it is written.
pub(super) struct SiloFigures {
    pub(super) rows: Vec<SiloRow>,
    pub(super) means: Option<SiloMeans>,
    /// The fractions discharged between which the rate is fitted.
    pub(super) window: (f64, f64),
    pub(super) horizon: f64,
    pub(super) checks: Vec<Check>,
    pub(super) metrics: Vec<Metric>,
}

/// Case 4: the LIGGGHTS silo, measured and written.
pub(super) fn silo(ctx: &Ctx, p: &Plan, runs: &Runs) -> Result<SeriesOut, Failure> {
    let curve = read_curve()?;
    let figures = silo_figures(ctx, p, runs)?;
    write_silo(ctx, p, figures, &curve)
}

/// Each packing's figures, their means, and the checks against LIGGGHTS.
pub(super) fn silo_figures(ctx: &Ctx, p: &Plan, runs: &Runs) -> Result<SiloFigures, Failure> {
    let mut checks = Vec::new();
    let mut metrics = Vec::new();
    let (n0, gate, horizon) = match p.silo {
        Some((n, _, settle, discharge)) => (n, settle, discharge),
        None => (2000, 0.6, 5.0),
    };
    let (lo_f, hi_f) = if ctx.quick { (0.1, 0.3) } else { (0.1, 0.7) };
    let mut rows = Vec::new();
    for packing in 1..=ctx.packings {
        let name = format!("beverloo/silo-p{packing}");
        let Some(run) = finished(runs, &name, &mut checks) else {
            continue;
        };
        let events = run.discharges()?;
        let counts: Vec<(f64, f64)> = events
            .iter()
            .enumerate()
            .map(|(k, e)| (e.time - gate, (k + 1) as f64))
            .collect();
        let lo = (lo_f * n0 as f64) as usize;
        let hi = ((hi_f * n0 as f64) as usize).min(counts.len());
        let Some(line) = (hi > lo + 20).then(|| line_fit(&counts[lo..hi])).flatten() else {
            checks.push(Check::assert(
                format!("{name} discharged enough for a rate"),
                format!("{hi_f} of {n0}"),
                format!("{}", counts.len()),
                false,
            ));
            continue;
        };
        let time_at = |f: f64| {
            counts
                .iter()
                .find(|c| c.1 >= f * n0 as f64)
                .map_or(f64::NAN, |c| c.0)
        };
        let left = n0 as f64 - counts.iter().filter(|c| c.0 <= horizon).count() as f64;
        let (rho_b, _, zmax) = bulk_density(run, gate, 0.01)?;
        metrics.push(Metric {
            key: "beverloo/silo/rate_particles_s".into(),
            packing,
            value: line.slope,
            floor: RUN_TO_RUN_FLOOR * line.slope.abs(),
        });
        let mut curve = vec![(0.0, 0.0)];
        curve.extend(counts.iter().map(|c| (c.0, c.1 / n0 as f64)));
        rows.push(SiloRow {
            packing,
            name,
            row: [line.slope, time_at(0.5), time_at(0.9), left],
            rho_b,
            zmax,
            curve,
        });
    }
    let means = (!rows.is_empty()).then(|| silo_checks(ctx, &rows, &mut checks));
    Ok(SiloFigures {
        rows,
        means,
        window: (lo_f, hi_f),
        horizon,
        checks,
        metrics,
    })
}

/// Our means against LIGGGHTS': the rate asserted in the full form (reported
/// in the quick one), t50, t90 and the spheres left reported, each with
/// 3 combined standard errors and the 5 % model allowance.
fn silo_checks(ctx: &Ctx, rows: &[SiloRow], checks: &mut Vec<Check>) -> SiloMeans {
    let n = rows.len() as f64;
    let stats: Vec<(f64, f64)> = (0..4)
        .map(|k| mean_sd(&rows.iter().map(|r| r.row[k]).collect::<Vec<_>>()))
        .collect();
    let (rm, rsd) = stats[0];
    let (tm, tsd) = stats[1];
    let (t9, t9sd) = stats[2];
    let (lf, lfsd) = stats[3];
    let (lm, lsd) = mean_sd(&LIGGGHTS_RATES);
    let se = (rsd * rsd / n + lsd * lsd / 3.0).sqrt();
    let tol = 3.0 * se + MODEL_ALLOWANCE * lm;
    let comparable = !ctx.quick;
    let verdict = (rm - lm).abs() <= tol;
    checks.push(if comparable {
        Check::assert(
            "LIGGGHTS silo: flow rate over 10-70 % discharged",
            format!("{lm:.0} +- {tol:.0} p/s (3 combined standard errors + 5 % model allowance)"),
            format!("{rm:.1} +- {rsd:.1} p/s"),
            verdict,
        )
    } else {
        Check::report(
            "LIGGGHTS silo, quick form (half the spheres, 10-30 %): flow rate",
            format!("{lm:.0} p/s for the full silo"),
            format!("{rm:.1} p/s"),
            verdict,
        )
    });
    if comparable {
        let (l50, l50sd) = mean_sd(&LIGGGHTS_T50);
        let tol50 = 3.0 * (tsd * tsd / n + l50sd * l50sd / 3.0).sqrt() + MODEL_ALLOWANCE * l50;
        checks.push(Check::report(
            "LIGGGHTS silo: t50",
            format!("{l50:.2} +- {tol50:.2} s"),
            format!("{tm:.2} s"),
            (tm - l50).abs() <= tol50,
        ));
        let (l90, l90sd) = mean_sd(&LIGGGHTS_T90);
        let tol90 = 3.0 * (t9sd * t9sd / n + l90sd * l90sd / 3.0).sqrt() + MODEL_ALLOWANCE * l90;
        checks.push(Check::report(
            "LIGGGHTS silo: t90",
            format!("{l90:.2} +- {tol90:.2} s"),
            format!("{t9:.2} s"),
            (t9 - l90).abs() <= tol90,
        ));
        let (ll, llsd) = mean_sd(&LIGGGHTS_LEFT);
        let tol_left = 3.0 * (lfsd * lfsd / n + llsd * llsd / 3.0).sqrt() + MODEL_ALLOWANCE * ll;
        checks.push(Check::report(
            "LIGGGHTS silo: left at 5 s",
            format!("{ll:.0} +- {tol_left:.0} spheres"),
            format!("{lf:.0} +- {lfsd:.0}"),
            (lf - ll).abs() <= tol_left,
        ));
    }
    SiloMeans {
        mean: [rm, tm, t9, lf],
        sd: [rsd, tsd, t9sd, lfsd],
        tol,
    }
}

/// The silo's part of the section: the table of packings beside LIGGGHTS,
/// the margin, the scene and the two models' differences, and the chart.
pub(super) fn write_silo(
    ctx: &Ctx,
    p: &Plan,
    f: SiloFigures,
    curve: &[(f64, Vec<f64>)],
) -> Result<SeriesOut, Failure> {
    let mut body = String::new();
    let ((lo_f, hi_f), horizon) = (f.window, f.horizon);
    let _ = writeln!(
        body,
        "| packing (seed) | rate over {:.0}-{:.0} % discharged (p/s) | t50 (s) | t90 (s) | left at \
         {horizon} s | bulk density (kg/m^3) | highest centre at the plug's removal (m) | run |\n|---|---|---|---|---|---|---|---|",
        100.0 * lo_f,
        100.0 * hi_f
    );
    for r in &f.rows {
        let row = r.row;
        let _ = writeln!(
            body,
            "| {} ({}) | {:.1} | {} | {} | {:.0} | {:.0} | {:.3} | `{}` |",
            r.packing,
            silo_seed(r.packing),
            row[0],
            time_text(row[1]),
            time_text(row[2]),
            row[3],
            r.rho_b,
            r.zmax,
            r.name
        );
    }
    let (lm, lsd) = mean_sd(&LIGGGHTS_RATES);
    let range = |v: &[f64]| {
        format!(
            "{:.2}-{:.2}",
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        )
    };
    let _ = writeln!(
        body,
        "| **LIGGGHTS 3.8** (3 seeds) | **{lm:.0} +- {lsd:.0}** | {} | {} | {} | | 0.189-0.192 | \
         docs/reference/peer-codes.md section 1 |",
        range(&LIGGGHTS_T50),
        range(&LIGGGHTS_T90),
        range(&LIGGGHTS_LEFT).replace(".00", "")
    );
    if let Some(SiloMeans { mean, sd, tol }) = &f.means {
        let comparable = !ctx.quick;
        let _ = writeln!(
            body,
            "| **ours** (mean +- sd of {}) | **{:.0} +- {:.0}** | {} +- {:.2} | \
             {} +- {:.2} | {:.0} +- {:.0} | | | |\n",
            f.rows.len(),
            mean[0],
            sd[0],
            time_text(mean[1]),
            sd[1],
            time_text(mean[2]),
            sd[2],
            mean[3],
            sd[3]
        );
        let _ = writeln!(
            body,
            "Margin{}: |mean(ours) - mean(LIGGGHTS)| <= 3 sqrt(sd_ours^2 / n_ours + sd_LIGGGHTS^2 / 3) \
             + 5 % of the LIGGGHTS mean = {tol:.0} p/s; the 5 % covers the model differences below. \
             t50, t90 and the residual are reported with the same rule.\n",
            if comparable { " (asserted)" } else { " (reported only: the quick silo is half as deep and runs 0.5 s)" }
        );
    }
    let _ = writeln!(
        body,
        "Scene: `{SILO_FILE}` ({}), command {COMMAND}{}. The rate is the least-squares slope of \
         the discharged count against time, as `analyze_discharge.py` does with LIGGGHTS' samples \
         every 0.01 s; t50 and t90 are the times after the plug's removal when 50 % and 90 % of \
         the spheres have left. Bulk density as in case 1.\n\n\
         The two models: same spheres, Hooke constants (kn_pp = 2.946e4, kn_pw = 4.466e4 N/m, \
         via the material's `wall_stiffness`), damping from e = 0.4, kt = kn and gamma_t = gamma_n \
         (`CundallStrack(stiffness_ratio: 1, damping_ratio: 1)`), dt = 1e-5 s, flat planes for the \
         sides and the 16-triangle floor mesh. Differences: our random fill starts at rest \
         (LIGGGHTS inserts at -0.5 m/s); our sink removes a sphere 5 mm below the floor, when it \
         is wholly below it (LIGGGHTS counts it when its centre passes z = 0, about 0.02 s \
         earlier at the outlet's speed: t50 and t90 shift, the rate does not); our tangential \
         spring restarts when a sphere passes onto another triangle of the floor mesh; LIGGGHTS \
         builds its neighbour list with a 0.2 d skin, ours 0.1 d (no effect on forces).\n",
        LIGGGHTS_SEEDS
            .iter()
            .take(ctx.packings as usize)
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        if ctx.quick { " --quick" } else { "" }
    );
    let mut all = Vec::new();
    for k in 0..3 {
        all.push((
            format!("LIGGGHTS s{}", k + 1),
            curve.iter().map(|(t, f)| (*t, f[k])).collect::<Vec<_>>(),
        ));
    }
    all.extend(
        f.rows
            .iter()
            .map(|r| (format!("ours, packing {}", r.packing), r.curve.clone())),
    );
    let file = "beverloo-liggghts-silo.svg";
    let path = ctx.report.join(file);
    chart::discharge_chart(
        &path,
        &format!(
            "LIGGGHTS silo (ours: {} spheres; LIGGGHTS: 2000; 5 d square orifice): discharged fraction",
            p.silo.map_or(2000, |s| s.0)
        ),
        &all,
        None,
    )
    .map_err(|e| Failure::Stopped(format!("{}: chart not written: {e}", path.display())))?;
    let _ = writeln!(
        body,
        "Chart: [{file}]({file}): our discharged fraction against time after the plug's \
         removal, and LIGGGHTS' three seeds (`{SILO_CURVE}`, copied from the LIGGGHTS runs of docs/reference/peer-codes.md section 1).\n"
    );
    Ok(SeriesOut {
        body,
        checks: f.checks,
        metrics: f.metrics,
    })
}
