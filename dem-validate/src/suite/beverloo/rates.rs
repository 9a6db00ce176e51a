//! What a finished case gives: its steady rate over a window of discharges
//! (and the rates of the window's halves) and the bed's bulk density.

use super::*;

/// The steady rate of a run: a line through the cumulative discharged mass
/// against time over the discharges numbered `lo..hi` (counted from the
/// gate), with the rates of the window's two halves (is it constant?).
#[derive(Clone, Copy, Debug)]
pub(super) struct Rate {
    pub(super) kg_s: f64,
    pub(super) first_half: f64,
    pub(super) second_half: f64,
    pub(super) window: (usize, usize),
}

pub(super) fn rate(events: &[Discharge], lo: usize, hi: usize) -> Option<Rate> {
    let hi = hi.min(events.len());
    if hi < lo + 20 {
        return None;
    }
    let mut m = 0.0;
    let cumulative: Vec<(f64, f64)> = events
        .iter()
        .map(|e| {
            m += e.mass;
            (e.time, m)
        })
        .collect();
    let slope = |a: usize, b: usize| line_fit(&cumulative[a..b]).map(|l| l.slope);
    let mid = (lo + hi) / 2;
    Some(Rate {
        kg_s: slope(lo, hi)?,
        first_half: slope(lo, mid)?,
        second_half: slope(mid, hi)?,
        window: (lo, hi),
    })
}

/// The volume of a sphere (centre height z, radius r) between two heights.
pub(super) fn sphere_slab_volume(z: f64, r: f64, lo: f64, hi: f64) -> f64 {
    // Volume of the part below height h: a cap integral.
    let below = |h: f64| {
        let t = (h - (z - r)).clamp(0.0, 2.0 * r);
        PI * t * t * (3.0 * r - t) / 3.0
    };
    below(hi) - below(lo)
}

/// Bulk density of the settled fill at the gate opening: the sphere volume
/// (cut exactly at the slab faces) in the slab from 2 d above the floor to
/// 3 d below the bed surface (the 99th percentile of the centre heights),
/// over the slab's volume (the whole cross-section `area`), times the
/// particle density.
pub(super) fn bulk_density(
    run: &Finished,
    gate: f64,
    area: f64,
) -> Result<(f64, f64, f64), Failure> {
    let snaps = run.snapshots()?;
    let snap = snaps
        .iter()
        .min_by(|a, b| (a.time - gate).abs().total_cmp(&(b.time - gate).abs()))
        .ok_or_else(|| {
            Failure::Stopped(format!(
                "{}: trace.csv has no snapshot\n  fix: delete {} and run the suite again",
                run.dir.display(),
                run.dir.display()
            ))
        })?;
    let mut z: Vec<f64> = snap.positions.iter().map(|p| p[2]).collect();
    z.sort_by(f64::total_cmp);
    let top = z[((z.len() as f64 * 0.99) as usize).min(z.len() - 1)] + 0.5 * D;
    let (lo, hi) = (2.0 * D, top - 3.0 * D);
    let zmax = z[z.len() - 1];
    if hi <= lo + D {
        return Ok((f64::NAN, top, zmax));
    }
    let solid: f64 = z
        .iter()
        .map(|&zc| sphere_slab_volume(zc, 0.5 * D, lo, hi))
        .sum();
    Ok((RHO * solid / (area * (hi - lo)), top, zmax))
}

/// What a finished case gives.
pub(super) struct Measured {
    pub(super) rate: Rate,
    pub(super) rho_b: f64,
    pub(super) bed_top: f64,
}

pub(super) fn finished<'a>(
    runs: &'a Runs,
    name: &str,
    checks: &mut Vec<Check>,
) -> Option<&'a Finished> {
    match runs.get(name) {
        Some(r) if r.status().starts_with("finished") => Some(r),
        Some(r) => {
            checks.push(Check::assert(
                format!("{} ran to its end", r.name),
                "finished".into(),
                format!(
                    "{} (scene: {}; see {}/summary.json)",
                    r.status(),
                    r.origin,
                    r.dir.display()
                ),
                false,
            ));
            None
        }
        None => {
            checks.push(Check::assert(
                format!("{name} ran"),
                "a run".into(),
                "missing".into(),
                false,
            ));
            None
        }
    }
}

/// Rate over discharges [lo, hi) of a box case, with its bulk density.
pub(super) fn measure(
    runs: &Runs,
    name: &str,
    b: &FlatBox,
    window: (usize, usize),
    checks: &mut Vec<Check>,
) -> Result<Option<Measured>, Failure> {
    let Some(run) = finished(runs, name, checks) else {
        return Ok(None);
    };
    let events = run.discharges()?;
    let Some(rate) = rate(&events, window.0, window.1) else {
        checks.push(Check::assert(
            format!("{name} discharged enough for a rate"),
            format!("at least {} discharges", window.0 + 20),
            format!("{}", events.len()),
            false,
        ));
        return Ok(None);
    };
    let (rho_b, bed_top, _) = bulk_density(run, b.settle, b.width * b.depth)?;
    Ok(Some(Measured {
        rate,
        rho_b,
        bed_top,
    }))
}

/// The window of a series case: from 5 % of the fill to half of it, or to
/// 95 % of what left in the run.
pub(super) fn series_window(count: usize, discharged: usize) -> (usize, usize) {
    let lo = (count / 20).max(20);
    (lo, (count / 2).min(discharged * 19 / 20))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slab_cuts_a_sphere_exactly() {
        let r = 0.5;
        let v = 4.0 / 3.0 * PI * r * r * r;
        assert!((sphere_slab_volume(0.0, r, -1.0, 1.0) - v).abs() < 1e-12);
        assert!((sphere_slab_volume(0.0, r, 0.0, 1.0) - 0.5 * v).abs() < 1e-12);
        assert_eq!(sphere_slab_volume(3.0, r, 0.0, 1.0), 0.0);
    }
}
