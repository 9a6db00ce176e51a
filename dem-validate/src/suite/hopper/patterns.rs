//! The flow-pattern part of the section: mass or funnel flow by the mass
//! flow index (the literature's criterion, which the checks use) and by the
//! layers' order of discharge, and the pictures.

use super::*;

pub(super) fn flow_pattern_section(
    ctx: &Ctx,
    all: &[ConfigRuns],
    checks: &mut Vec<Check>,
    check: impl Fn(String, String, String, bool) -> Check,
) -> Result<String, Failure> {
    use flow_pattern::FlowClass;
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n### Flow pattern, arching and intermittency\n\n\
         At the gate opening every particle is tagged by its initial layer ({} layers of equal \
         count, 1 = bottom) and by its lateral place xi = |x - axis| / local half-width (axis: \
         xi < 1/3; wall: xi > 2/3; the local half-width narrows along the sloping floors). \
         Times are medians over the tagged particles, s after the gate; a particle that never \
         leaves counts as later than any (\"stays\" when more than half stay). **Layer order** (a \
         description; the mass flow index below decides): a run looks like *funnel flow* when the bottom layer's wall particles leave after the top layer's \
         axis particles, or never (last in, first out: a channel over the outlet drains the top \
         first while the sides stand); otherwise *mass flow* (first in, first out). Stagnant: \
         the fraction of the fill that never left and moved less than one diameter. \
         Intermittency: the discharge counted in {} s windows over the steady part (the 20th to the 80th percentile of the discharges), \
         its coefficient of variation (CV) beside that of a Poisson stream of the same mean \
         rate, and stoppages: pauses between discharges longer than {} s before 90 % of the \
         discharge (arches that form and break). v_wall / v_axis: the coarse-grained downward \
         velocity (a Gaussian kernel one diameter wide, as `run --fields` computes it) {} \
         diameters from the side walls over that on the axis, {} diameters above the top of the \
         sloping floors, over the trace frames between 20 and 60 % discharged: Ketterhagen et \
         al. (Powder Technol. 194, 2009) call a hopper mass flow where this mass flow index is \
         at least {}, and that criterion decides the checks; the layers' order is reported beside \
         it (it calls a flow funnel flow whenever one bottom-layer wall particle is late, \
         whatever the bed does meanwhile).\n",
        flow_pattern::LAYERS,
        flow_pattern::WINDOW,
        flow_pattern::STOPPAGE,
        flow_pattern::RATIO_WALL_D,
        flow_pattern::RATIO_HEIGHT_D,
        flow_pattern::MASS_FLOW_INDEX
    );
    let _ = writeln!(
        s,
        "| case | pattern (packings) | layer medians, bottom to top (packing 1), s | axis / wall medians per layer (packing 1), s | bottom-layer wall / top-layer axis (packing 1), s | stagnant, % | v_wall / v_axis | CV (Poisson) | stoppages (longest pause, s) |\n|---|---|---|---|---|---|---|---|---|"
    );
    let show = |t: Option<f64>| t.map_or("stays".to_string(), |t| format!("{t:.2}"));
    for c in all {
        let pats: Vec<&flow_pattern::Pattern> = c
            .packings
            .iter()
            .filter_map(|p| p.pattern.as_ref())
            .collect();
        let funnel = pats.iter().filter(|p| p.class == FlowClass::Funnel).count();
        let mass = pats.iter().filter(|p| p.class == FlowClass::Mass).count();
        let Some(first) = pats.first() else {
            continue;
        };
        let layers: Vec<String> = first.layers.iter().map(|l| show(l.all)).collect();
        let im: Vec<&flow_pattern::Intermittency> =
            c.packings.iter().map(|p| &p.intermittency).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} / {} | {} | {} | {} ({}) | {} ({:.3}) |",
            c.config.label(),
            if funnel * 2 > pats.len() {
                format!("funnel ({funnel} of {})", pats.len())
            } else if mass * 2 > pats.len() {
                format!("mass ({mass} of {})", pats.len())
            } else {
                format!(
                    "undetermined (mass {mass}, funnel {funnel} of {})",
                    pats.len()
                )
            },
            layers.join(", "),
            first
                .layers
                .iter()
                .map(|l| format!("{}/{}", show(l.axis), show(l.wall)))
                .collect::<Vec<_>>()
                .join(", "),
            show(first.layers.first().and_then(|l| l.wall)),
            show(first.layers.last().and_then(|l| l.axis)),
            fmt_opt(
                &pats
                    .iter()
                    .map(|p| 100.0 * p.stagnant_fraction)
                    .collect::<Vec<_>>(),
                1
            ),
            fmt_opt(
                &pats
                    .iter()
                    .filter_map(|p| p.wall_axis_ratio)
                    .collect::<Vec<_>>(),
                2
            ),
            fmt_opt(&im.iter().map(|i| i.cv).collect::<Vec<_>>(), 2),
            fmt_opt(&im.iter().map(|i| i.poisson_cv).collect::<Vec<_>>(), 2),
            im.iter().map(|i| i.stoppages).sum::<usize>(),
            im.iter().map(|i| i.longest_gap).fold(0.0f64, f64::max),
        );
        if c.config.kind == Kind::Dodecahedra && c.config.values == Values::Paper {
            let want = if c.config.angle == 90 {
                FlowClass::Funnel
            } else {
                FlowClass::Mass
            };
            // The literature's criterion decides: the mass flow index
            // (v_wall / v_axis, Ketterhagen et al. 2009) against its threshold.
            let by_index = |p: &&&flow_pattern::Pattern| {
                p.wall_axis_ratio.map(|r| {
                    if r >= flow_pattern::MASS_FLOW_INDEX {
                        FlowClass::Mass
                    } else {
                        FlowClass::Funnel
                    }
                }) == Some(want)
            };
            let got = pats.iter().filter(by_index).count();
            let layers = pats.iter().filter(|p| p.class == want).count();
            checks.push(check(
                format!(
                    "dodecahedra, beta = {}: {} (paper, Figure 5)",
                    c.config.angle,
                    want.label()
                ),
                format!(
                    "{} in most packings: v_wall / v_axis {} {} (Ketterhagen et al. 2009)",
                    want.label(),
                    if want == FlowClass::Mass { ">=" } else { "<" },
                    flow_pattern::MASS_FLOW_INDEX
                ),
                format!(
                    "{got} of {} by the index; {layers} of {} by the layers' order",
                    pats.len(),
                    pats.len()
                ),
                got * 2 > pats.len(),
            ));
        }
    }
    let _ = writeln!(
        s,
        "\nPictures: a front view through the depth (nearer particles drawn over farther ones, \
         which are darker), particles coloured by their layer at the gate opening; panels at the \
         gate opening and when 20, 40 and 60 % of the fill has left (packing 1; the trace is \
         written every {TRACE_INTERVAL} s, the nearest earlier frame is shown).\n"
    );
    for c in all {
        let (Some(frames), Some(pk)) = (&c.first, c.packings.first()) else {
            continue;
        };
        let Some(pattern) = &pk.pattern else { continue };
        let Some(h) = frames.scene.hopper.as_ref() else {
            continue;
        };
        let file = format!("pattern-{}.png", c.config.slug());
        let gate = h.gate_open_time;
        let time_at = |f: f64| pk.curve.iter().find(|c| c.1 >= f).map(|c| c.0 + gate);
        let frame = |t: f64| frames.snapshots.iter().rev().find(|s| s.time <= t + 1e-9);
        let wanted = [
            ("gate opening", Some(gate)),
            ("20 % discharged", time_at(0.2)),
            ("40 % discharged", time_at(0.4)),
            ("60 % discharged", time_at(0.6)),
        ];
        let panels: Vec<(String, &Snapshot)> = wanted
            .into_iter()
            .filter_map(|(what, t)| {
                let f = frame(t?)?;
                Some((format!("{what}, t = {:.2} s", f.time), f))
            })
            .collect();
        let Some((_, g)) = panels.first() else {
            continue;
        };
        let top = g
            .positions
            .iter()
            .map(|p| p[2])
            .fold(h.outlet_height, f64::max)
            + 0.015;
        let radius = frames.radius;
        flow_pattern::picture(
            &ctx.report.join(&file),
            &flow_pattern::Outline::of(h),
            &panels,
            &pattern.layer_of,
            radius,
            top,
        )
        .map_err(|e| Failure::Stopped(format!("{file}: picture not written: {e}")))?;
        let _ = writeln!(
            s,
            "**{}** ({}): ![{}]({file})\n",
            c.config.label(),
            pattern.class.label(),
            c.config.label()
        );
    }
    Ok(s)
}
