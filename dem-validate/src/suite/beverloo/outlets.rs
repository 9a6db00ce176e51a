//! Cases 1 to 3: a series over outlet sizes (slot or square orifice) and the
//! fill heights: their figures, then their part of the section.

use super::*;

pub(super) struct SeriesOut {
    pub(super) body: String,
    pub(super) checks: Vec<Check>,
    pub(super) metrics: Vec<Metric>,
}

/// One finished case of a series: its outlet size (D / d), packing and run.
pub(super) struct Row {
    pub(super) size: f64,
    pub(super) packing: u32,
    pub(super) name: String,
    pub(super) m: Measured,
}

/// What a series over outlet sizes gives, before any of it is written.
pub(super) struct SeriesFigures {
    pub(super) slot: bool,
    pub(super) kind: &'static str,
    /// The textbook exponent: 3/2 for a slot, 5/2 for an orifice.
    pub(super) n0: f64,
    pub(super) rows: Vec<Row>,
    /// (D in m, the mean rate over the packings in kg/s), one per size.
    pub(super) pts: Vec<(f64, f64)>,
    pub(super) rho_b: f64,
    pub(super) rho_sd: f64,
    /// A case's box, for the scenes' description.
    pub(super) example: FlatBox,
    pub(super) fit: Option<BeverlooFit>,
    /// The exponent with k from the fit, and with k free (n, se, k).
    pub(super) free: Option<(f64, f64)>,
    pub(super) joint: Option<(f64, f64, f64)>,
    pub(super) checks: Vec<Check>,
    pub(super) metrics: Vec<Metric>,
}

/// Cases 1 and 2: one outlet kind over several sizes, measured and written.
pub(super) fn series(ctx: &Ctx, p: &Plan, runs: &Runs, slot: bool) -> Result<SeriesOut, Failure> {
    let figures = series_figures(ctx, p, runs, slot)?;
    write_series(ctx, p, figures)
}

/// The figures of a series: each case's rate and bulk density, the mean rate
/// per size, the fits, and the checks on them (in the report's order).
pub(super) fn series_figures(
    ctx: &Ctx,
    p: &Plan,
    runs: &Runs,
    slot: bool,
) -> Result<SeriesFigures, Failure> {
    let (kind, sizes, n0) = if slot {
        ("slot", &p.slot_sizes, 1.5)
    } else {
        ("square", &p.square_sizes, 2.5)
    };
    let mut checks = Vec::new();
    let mut metrics = Vec::new();
    let mut rows = Vec::new();
    let mut pts = Vec::new();
    let mut rho_all = Vec::new();
    let mut example = None;
    for &s in sizes {
        let mut rates = Vec::new();
        for packing in 1..=p.series_packings {
            let (name, b) = if slot {
                slot_case(p, s, packing)
            } else {
                square_case(p, s, packing)
            };
            example.get_or_insert_with(|| b.clone());
            let discharged = runs
                .get(&name)
                .and_then(|r| r.number(&["discharged_count"]))
                .unwrap_or(0.0) as usize;
            let window = series_window(b.count, discharged);
            let Some(m) = measure(runs, &name, &b, window, &mut checks)? else {
                continue;
            };
            metrics.push(Metric {
                key: format!("beverloo/{kind}-D{s:.1}/rate_kg_s"),
                packing,
                value: m.rate.kg_s,
                floor: RUN_TO_RUN_FLOOR * m.rate.kg_s.abs(),
            });
            let drift = (m.rate.second_half - m.rate.first_half) / m.rate.kg_s;
            // The quick beds are too small for halves of a window to agree
            // better than their noise: the check is the full form's.
            if !ctx.quick {
                checks.push(Check::report(
                    format!("{kind} D = {s:.1} d, p{packing}: the rate is steady over its window"),
                    "halves within 10 %".into(),
                    format!("{:+.1} %", 100.0 * drift),
                    drift.abs() <= 0.10,
                ));
            }
            rates.push(m.rate.kg_s);
            if m.rho_b.is_finite() {
                rho_all.push(m.rho_b);
            }
            rows.push(Row {
                size: s,
                packing,
                name,
                m,
            });
        }
        if !rates.is_empty() {
            pts.push((s * D, mean_sd(&rates).0));
        }
    }
    let (rho_b, rho_sd) = if rho_all.is_empty() {
        (SIZING_SOLID_FRACTION * RHO, 0.0)
    } else {
        mean_sd(&rho_all)
    };
    let scale = if slot {
        rho_b * p.slot_box.1 * G.sqrt()
    } else {
        rho_b * G.sqrt()
    };
    let grows = pts.windows(2).all(|w| w[1].1 > w[0].1);
    checks.push(Check::assert(
        format!("{kind}: the rate grows with the outlet size"),
        "increasing in D".into(),
        pts.iter()
            .map(|p| format!("{:.3}", p.1))
            .collect::<Vec<_>>()
            .join(" < "),
        grows && pts.len() == sizes.len(),
    ));
    let fit = beverloo_fit(&pts, n0, scale, D);
    let (mut free, mut joint) = (None, None);
    match &fit {
        None => checks.push(Check::assert(
            format!("{kind}: Beverloo fit"),
            "a fit over the outlet sizes".into(),
            format!("{} usable sizes", pts.len()),
            false,
        )),
        Some(fit) => {
            let said = format!(
                "{} = {:.3} +- {:.3}, k = {:.2} +- {:.2}",
                if slot { "C'" } else { "C" },
                fit.constant,
                fit.se_constant,
                fit.k,
                fit.se_k
            );
            checks.push(if slot {
                // Reported: the planar law's C' has no band as settled as the
                // orifice's C (published C' and k trade off with the D/d range).
                Check::report(
                    format!("{kind}: Beverloo C', k"),
                    "C' of order 1 (no settled literature band for slots: reported)".into(),
                    said,
                    fit.k > 0.0 && fit.k < 3.0,
                )
            } else {
                let name = format!("{kind}: Beverloo C");
                let expected =
                    format!("{C_BAND:?} (Nedderman et al. 1982, hydraulic diameter), within 2 se");
                let within = fit.constant + 2.0 * fit.se_constant >= C_BAND.0
                    && fit.constant - 2.0 * fit.se_constant <= C_BAND.1;
                if ctx.quick {
                    // Reported: the quick boxes are 10 d wide, under 3 orifice widths,
                    // and their 3 sizes (4 to 6 d) reach below D/d = 5: walls and
                    // small orifices raise C there; the full suite's series asserts it.
                    Check::report(name, expected + " (quick: reported)", said, within)
                } else {
                    Check::assert(name, expected, said, within)
                }
            });
            free = free_exponent(&pts, fit.k, fit.se_k, D);
            joint = joint_exponent(&pts, D);
            if let Some((n, se_n, k)) = joint {
                let margin = joint_margin(se_n, n0);
                checks.push(Check::assert(
                    format!("{kind}: Beverloo exponent (n and k fitted together)"),
                    format!("{n0} within 10 % = {margin:.2} (fixed)"),
                    format!("{n:.2} +- {se_n:.2}, k = {k:.2} ({} sizes)", pts.len()),
                    (n - n0).abs() <= margin,
                ));
            }
        }
    }
    Ok(SeriesFigures {
        slot,
        kind,
        n0,
        rows,
        pts,
        rho_b,
        rho_sd,
        example: example.expect("a series has sizes"),
        fit,
        free,
        joint,
        checks,
        metrics,
    })
}

/// How far the fitted exponent may lie from the textbook's: a fixed 10 %,
/// so that a noisier fit does not widen its own test (its se is reported).
fn joint_margin(_se_n: f64, n0: f64) -> f64 {
    0.1 * n0
}

/// Beverloo's C for spheres through a circular orifice (or a square one by
/// its hydraulic diameter, as Beverloo et al. 1961 did): 0.55 to 0.65,
/// Nedderman, Tuzun, Savage and Houlsby, Chem. Eng. Sci. 37 (1982) 1597.
const C_BAND: (f64, f64) = (0.55, 0.65);

/// A series' part of the section: its table, how it was measured, the fits
/// and their chart.
pub(super) fn write_series(ctx: &Ctx, p: &Plan, f: SeriesFigures) -> Result<SeriesOut, Failure> {
    let SeriesFigures { slot, kind, n0, .. } = f;
    let mut body = String::new();
    let _ = writeln!(
        body,
        "| D/d | packing | window (discharges) | rate W (kg/s) | first / second half (kg/s) | \
         bulk density (kg/m^3) | bed top (m) | run |\n|---|---|---|---|---|---|---|---|"
    );
    for Row {
        size: s,
        packing,
        name,
        m,
    } in &f.rows
    {
        let _ = writeln!(
            body,
            "| {s:.1} | {packing} | {}..{} | {:.4} | {:.4} / {:.4} | {:.0} | {:.3} | `{name}` |",
            m.rate.window.0,
            m.rate.window.1,
            m.rate.kg_s,
            m.rate.first_half,
            m.rate.second_half,
            m.rho_b,
            m.bed_top
        );
    }
    let (rho_b, rho_sd) = (f.rho_b, f.rho_sd);
    let _ = writeln!(
        body,
        "\nScenes: {} (D varied; run lengths: about half the fill at a rate guessed from Beverloo \
         with C' = 1 or C = 0.58 and k = 1.5, clamped to {}..{} s; the guess only sizes the runs). \
         Command: {COMMAND}{}.\n",
        f.example.describe(),
        0.3,
        p.max_discharge,
        if ctx.quick { " --quick" } else { "" }
    );
    let _ = writeln!(
        body,
        "Rate: least-squares slope of the discharged mass against time over the discharges \
         numbered from 5 % of the fill to half of it (or to 95 % of what left in the run): the \
         start transient is skipped and the bed stays deeper than half its height. The two \
         halves of the window test that the rate is constant there. Bulk density rho_b: the \
         sphere volume, cut exactly at the faces, of the slab from 2 d above the floor to 3 d \
         below the bed surface (the 99th percentile of the sphere tops) at the gate opening, \
         over the slab's volume (the whole cross-section, wall layers included), times 1150 \
         kg/m^3; mean over the runs: {rho_b:.0} +- {rho_sd:.0} kg/m^3 (solid fraction {:.3}).\n",
        rho_b / RHO
    );
    let pts = &f.pts;
    let Some(fit) = &f.fit else {
        return Ok(SeriesOut {
            body,
            checks: f.checks,
            metrics: f.metrics,
        });
    };
    let (cname, law, published) = if slot {
        (
            "C'",
            "W = C' rho_b L sqrt(g) (D - k d)^(3/2), L = the slot length = the box depth",
            "for quasi-2D silos and slots the published C' is of order 1 (roughly 0.6 to 1.1 \
             by author, with the same rho_b convention) and k of order 1 to 2.5: reported, not \
             asserted, as no band is settled enough to test",
        )
    } else {
        (
            "C",
            "W = C rho_b sqrt(g) (D_h - k d)^(5/2), D_h = 4 A / P = D, Beverloo's hydraulic \
             diameter of the square hole (an area-equivalent circle, D_A = 2 D / sqrt(pi) = 1.128 D, \
             would give another C and k)",
            "Nedderman, Tuzun, Savage and Houlsby (Chem. Eng. Sci. 37, 1982, 1597) give 0.55 < C < \
             0.65 for spheres (C about 0.58) and k about 1.5: C is asserted in that band within \
             two standard errors; k is reported, not asserted, its published values running from \
             about 1 to 3 with the material and the range of D/d",
        )
    };
    let _ = writeln!(
        body,
        "Fit of {law}: least squares of W^(1/{n0}) against D (a line a (D - k d)); \
         {cname} = a^{n0} / ({}), standard errors propagated from the line's covariance: \
         **{cname} = {:.3} +- {:.3}, k = {:.2} +- {:.2}** ({} sizes, one mean rate each). \
         For comparison, {published}.\n",
        if slot {
            "rho_b L sqrt(g)"
        } else {
            "rho_b sqrt(g)"
        },
        fit.constant,
        fit.se_constant,
        fit.k,
        fit.se_k,
        pts.len()
    );
    if let Some((n, se_n)) = f.free {
        let _ = writeln!(
            body,
            "Exponent with k from the fit above: least squares of ln W against ln(D - k d); \
             its uncertainty adds the fit's standard error and the change of n over k +- se_k: \
             n = {n:.2} +- {se_n:.2} against {n0} (reported: this k came from a fit that fixed \
             the exponent at {n0}, so it leans towards it).\n"
        );
    }
    match f.joint {
        Some((n, se_n, k)) => {
            let margin = joint_margin(se_n, n0);
            let _ = writeln!(
                body,
                "Exponent and k fitted together (k minimises the residual of the log-log line; \
                 the uncertainty adds the line's standard error of n and the range of n over \
                 the k within one standard error of the best residual): **n = {n:.2} +- \
                 {se_n:.2}** (k = {k:.2}) against {n0}. Asserted: |n - {n0}| <= 10 % of {n0} = \
                 {margin:.2}, a fixed tolerance (its se is reported, not added).\n"
            );
        }
        None => {
            let _ = writeln!(
                body,
                "The exponent is not fitted with k free: {} sizes, and a free k needs at least \
                 4 (the full suite has them).\n",
                pts.len()
            );
        }
    }
    let file = format!("beverloo-{kind}.svg");
    let lin: Vec<(f64, f64)> = pts
        .iter()
        .map(|&(x, w)| (x / D, w.powf(1.0 / n0)))
        .collect();
    let x_end = pts.iter().map(|p| p.0).fold(0.0, f64::max) * 1.05;
    let x_start = fit.k * D;
    let line = vec![
        (x_start / D, 0.0),
        (x_end / D, fit.line.slope * x_end + fit.line.intercept),
    ];
    let chart_path = ctx.report.join(&file);
    chart::fit_chart(
        &chart_path,
        &format!("Beverloo, {kind} outlet: W^(1/{n0}) against D"),
        (
            "outlet size D / d",
            &format!("W^(1/{n0}) ((kg/s)^(1/{n0}))"),
        ),
        &[("runs".into(), lin)],
        &[(
            format!("fit: {cname} = {:.3}, k = {:.2}", fit.constant, fit.k),
            line,
        )],
    )
    .map_err(|e| Failure::Stopped(format!("{}: chart not written: {e}", chart_path.display())))?;
    let _ = writeln!(body, "Chart: [{file}]({file}).\n");
    Ok(SeriesOut {
        body,
        checks: f.checks,
        metrics: f.metrics,
    })
}

/// Case 3: one slot, several fill heights.
pub(super) fn heights(ctx: &Ctx, p: &Plan, runs: &Runs) -> Result<SeriesOut, Failure> {
    let mut checks = Vec::new();
    let mut metrics = Vec::new();
    let mut body = String::new();
    let shallow = height_count(p, p.heights[0]);
    // The same discharges of every fill: while the shallowest still holds
    // more than half of its spheres.
    let window = ((shallow / 20).max(10), shallow / 2);
    let _ = writeln!(
        body,
        "| fill height / box width | spheres | packing | rate W over discharges {}..{} (kg/s) | \
         bed top (m) | run |\n|---|---|---|---|---|---|",
        window.0, window.1
    );
    let mut per_height = Vec::new();
    let mut example = None;
    for &h in &p.heights {
        let mut rates = Vec::new();
        for packing in 1..=ctx.packings {
            let (name, b) = height_case(p, h, packing);
            example.get_or_insert_with(|| b.clone());
            let Some(m) = measure(runs, &name, &b, window, &mut checks)? else {
                continue;
            };
            let _ = writeln!(
                body,
                "| {h:.1} | {} | {packing} | {:.4} | {:.3} | `{name}` |",
                b.count, m.rate.kg_s, m.bed_top
            );
            metrics.push(Metric {
                key: format!("beverloo/height-H{h:.1}/rate_kg_s"),
                packing,
                value: m.rate.kg_s,
                floor: RUN_TO_RUN_FLOOR * m.rate.kg_s.abs(),
            });
            rates.push(m.rate.kg_s);
        }
        if !rates.is_empty() {
            let (m, _) = mean_sd(&rates);
            per_height.push((h, m, rates));
        }
    }
    let b = example.expect("heights are given");
    let _ = writeln!(
        body,
        "\nScenes: {} (the sphere count sets the height; heights {:?} box widths at solid \
         fraction 0.6). Command: {COMMAND}{}. The rate is measured over the same discharges in \
         every fill, while the shallowest still holds more than half of its spheres.\n",
        b.describe(),
        p.heights,
        if ctx.quick { " --quick" } else { "" }
    );
    let deep: Vec<&(f64, f64, Vec<f64>)> = per_height.iter().filter(|x| x.0 >= 1.0).collect();
    for pair in deep.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let name = format!(
            "fill height: the rate is the same at {:.1} and {:.1} box widths",
            a.0, b.0
        );
        // The same packings' seeds at both heights: the pooled two-sample
        // t at 99 % (docs/COMPARE.md check 3), with the shift it would find.
        match crate::compare::bulk::two_sample(&a.2, &b.2, 0.0) {
            Some(t) => checks.push(Check::assert(
                name,
                format!(
                    "difference within the 99 % allowance +-{:.4} kg/s (pooled t, {} df; detects \
                     {:.4} kg/s, {:.1} %, with 80 % power)",
                    t.allowed,
                    t.df,
                    t.delta_min,
                    100.0 * t.delta_min / t.mean_r
                ),
                format!("{:.4} vs {:.4} kg/s", a.1, b.1),
                (t.mean_c - t.mean_r).abs() <= t.allowed,
            )),
            None => {
                // One packing each (the quick form): no spread of its own, so
                // one run's spread from the LIGGGHTS seeds, 3 standard errors.
                let tol = 3.0 * PACKING_SPREAD * a.1.hypot(b.1);
                checks.push(Check::assert(
                    name,
                    format!(
                        "one packing each: difference within 3 combined standard errors of one \
                         run (the LIGGGHTS seeds' 3.7 %) = {tol:.4} kg/s"
                    ),
                    format!("{:.4} vs {:.4} kg/s", a.1, b.1),
                    (a.1 - b.1).abs() <= tol,
                ))
            }
        }
    }
    if let (Some(s), Some(d)) = (per_height.first(), per_height.last()) {
        let _ = writeln!(
            body,
            "Shallowest ({:.1} widths) against deepest ({:.1} widths): {:.4} against {:.4} kg/s \
             ({:+.1} %), reported. The deep fills are compared by the pooled two-sample t at 99 % \
             over their packings (docs/COMPARE.md check 3), each with the shift it would detect \
             with 80 % power: a pass below that shift is no evidence of equality (one packing \
             each: within 3 combined standard errors of one run, the LIGGGHTS seeds' 3.7 %, \
             docs/reference/peer-codes.md section 1).\n",
            s.0,
            d.0,
            s.1,
            d.1,
            100.0 * (s.1 / d.1 - 1.0)
        );
    }
    Ok(SeriesOut {
        body,
        checks,
        metrics,
    })
}
