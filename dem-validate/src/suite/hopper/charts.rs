//! The study's charts: the discharge curves (one per kind, the packings'
//! spread as a band) and the flow-rate bars.

use super::*;

/// The discharge curves (one chart per kind, the packings' spread as a band)
/// and the flow-rate bars.
pub(super) fn charts(ctx: &Ctx, all: &[ConfigRuns]) -> Result<String, Failure> {
    use std::fmt::Write;
    let mut body = String::new();
    // Discharge curves with the packings' spread as a band, one chart per kind.
    let _ = writeln!(body, "\n### Discharge curves\n");
    let groups: [(&str, Kind, Values); 4] = [
        ("dodecahedra", Kind::Dodecahedra, Values::Paper),
        ("beads", Kind::Beads, Values::Paper),
        ("equal-spheres", Kind::EqualSpheres, Values::Paper),
        ("beads-bead-file", Kind::Beads, Values::BeadFile),
    ];
    for (slug, kind, values) in groups {
        let series: Vec<chart::Band> = ANGLES
            .iter()
            .filter_map(|&a| find(all, kind, a, values))
            .map(|c| chart::Band {
                label: format!("beta = {} ({} packings)", c.config.angle, c.packings.len()),
                points: band(&c.packings),
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        let file = format!("hopper-discharge-{slug}.svg");
        let label = find(all, kind, 60, values).map_or(slug.to_string(), |c| {
            c.config.label().replace(", beta = 60", "")
        });
        chart::band_chart(
            &ctx.report.join(&file),
            &format!("Lab hopper, {label}: discharged fraction (band: min to max over packings)"),
            (
                "time after the gate opens (s)",
                "discharged fraction of the fill mass",
            ),
            1.0,
            &series,
        )
        .map_err(|e| Failure::Stopped(format!("{file}: chart not written: {e}")))?;
        let _ = writeln!(body, "![{label}]({file})\n");
    }
    let bars: Vec<(String, usize, f64, f64, f64)> = all
        .iter()
        .map(|c| {
            let v = c.values(|p| p.rate);
            let (m, _) = mean_sd(&v);
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(0.0, f64::max);
            let group = match (c.config.kind, c.config.values) {
                (Kind::Dodecahedra, _) => 0,
                (Kind::Beads, Values::Paper) => 1,
                (Kind::EqualSpheres, _) => 2,
                (Kind::Beads, Values::BeadFile) => 3,
            };
            let short = match (c.config.kind, c.config.values) {
                (Kind::Dodecahedra, _) => "dodec",
                (Kind::Beads, Values::Paper) => "beads",
                (Kind::EqualSpheres, _) => "eq. sph",
                (Kind::Beads, Values::BeadFile) => "beads*",
            };
            (
                format!("{short} {}", c.config.angle),
                group,
                m,
                if lo.is_finite() { lo } else { m },
                hi.max(m),
            )
        })
        .collect();
    if !bars.is_empty() {
        let file = "hopper-rates.svg";
        chart::bar_chart(
            &ctx.report.join(file),
            "Steady mass flow rate (bar: mean; line: min to max over packings; * bead-file values)",
            "kg/s",
            &bars,
        )
        .map_err(|e| Failure::Stopped(format!("{file}: chart not written: {e}")))?;
        let _ = writeln!(body, "![flow rates]({file})\n");
    }

    Ok(body)
}
