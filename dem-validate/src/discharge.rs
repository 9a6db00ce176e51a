//! What a discharge curve says: the steady mass flow rate (a least-squares
//! line through the discharged mass between 20 % and 80 % of its final
//! value), the times at which 50 % and 90 % of the fill has left, and the
//! residual mass.

use dem_core::Discharge;
use serde::Serialize;

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FlowFigures {
    /// kg/s, over the window below; `None` with fewer than 10 discharges.
    pub steady_rate_kg_s: Option<f64>,
    pub steady_rate_particles_s: Option<f64>,
    /// Coefficient of determination of the line.
    pub r_squared: Option<f64>,
    /// Times (s after the first discharge's gate opening) bounding the fit.
    pub window: Option<(f64, f64)>,
    pub t50_s: Option<f64>,
    pub t90_s: Option<f64>,
    pub residual_mass_kg: f64,
    pub residual_fraction: f64,
}

/// `start` is when the flow could begin (the gate opening, or 0).
pub fn figures(events: &[Discharge], total_mass: f64, start: f64) -> FlowFigures {
    let mut cumulative = Vec::with_capacity(events.len());
    let mut m = 0.0;
    for e in events {
        m += e.mass;
        cumulative.push((e.time, m));
    }
    let final_mass = m;
    let time_at = |fraction: f64| -> Option<f64> {
        cumulative
            .iter()
            .find(|(_, m)| *m >= fraction * total_mass)
            .map(|(t, _)| t - start)
    };
    let mut out = FlowFigures {
        t50_s: time_at(0.5),
        t90_s: time_at(0.9),
        residual_mass_kg: total_mass - final_mass,
        residual_fraction: if total_mass > 0.0 {
            (total_mass - final_mass) / total_mass
        } else {
            0.0
        },
        ..Default::default()
    };
    let window: Vec<(f64, f64)> = cumulative
        .iter()
        .copied()
        .filter(|(_, m)| *m >= 0.2 * final_mass && *m <= 0.8 * final_mass)
        .collect();
    if window.len() < 10 {
        return out;
    }
    let n = window.len() as f64;
    let (st, sm) = window
        .iter()
        .fold((0.0, 0.0), |(a, b), (t, m)| (a + t, b + m));
    let (mt, mm) = (st / n, sm / n);
    let (mut stt, mut stm, mut smm) = (0.0, 0.0, 0.0);
    for (t, m) in &window {
        stt += (t - mt) * (t - mt);
        stm += (t - mt) * (m - mm);
        smm += (m - mm) * (m - mm);
    }
    if stt > 0.0 && smm > 0.0 {
        let slope = stm / stt;
        out.steady_rate_kg_s = Some(slope);
        let mean_mass = final_mass / events.len() as f64;
        out.steady_rate_particles_s = Some(slope / mean_mass);
        out.r_squared = Some(stm * stm / (stt * smm));
        out.window = Some((window[0].0 - start, window[window.len() - 1].0 - start));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_steady_stream_gives_its_rate() {
        // 1000 particles of 1 g leaving at 500 per second from t = 1 s.
        let events: Vec<Discharge> = (0..1000)
            .map(|i| Discharge {
                time: 1.0 + i as f64 / 500.0,
                id: i,
                mass: 1e-3,
            })
            .collect();
        let f = figures(&events, 1.2, 1.0);
        assert!((f.steady_rate_kg_s.unwrap() - 0.5).abs() < 1e-9);
        assert!((f.r_squared.unwrap() - 1.0).abs() < 1e-12);
        assert!((f.t50_s.unwrap() - 599.0 / 500.0).abs() < 1e-9);
        assert!(f.t90_s.is_none(), "only 1.0 of 1.2 kg left");
        assert!((f.residual_mass_kg - 0.2).abs() < 1e-9);
    }

    #[test]
    fn too_few_discharges_give_no_rate() {
        let events = vec![Discharge {
            time: 1.0,
            id: 0,
            mass: 1e-3,
        }];
        assert!(figures(&events, 1.0, 0.0).steady_rate_kg_s.is_none());
    }
}
