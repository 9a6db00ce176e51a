//! Energy drift of an elastic (e = 1) body bouncing on a floor: the largest
//! relative error of the mechanical energy in flight over many bounces.
//! Symplectic schemes keep it bounded below w0 dt = 2 (dt / t_c = 2 / pi);
//! beyond, the contact itself is unstable and the bounce gains energy.

use super::scenes::{self, Body};
use super::{Job, Method, Outcome, Row};
use dem_core::{Fields, RunError};

/// Dropped from this height above the floor (m): about 9 ms a bounce.
const DROP: f64 = 1e-4;
const G: f64 = 9.81;

pub fn jobs(ratios: &[f64], quick: bool) -> Vec<Job> {
    let bounces = if quick { 5 } else { 30 };
    let mut jobs: Vec<Job> = Vec::new();
    for body in Body::ALL {
        for method in Method::ALL {
            for &r in ratios {
                jobs.push(Box::new(move || vec![energy(body, method, r, bounces)]));
            }
        }
    }
    jobs
}

fn energy(body: Body, method: Method, ratio: f64, bounces: usize) -> Row {
    let (m, half) = body.mass_and_half_width();
    // e = 1: t_c = pi / w0 on the floor.
    let tc = scenes::contact_time(m, 1.0);
    let dt = ratio * tc;
    let s = scenes::scene(
        dt,
        [0.0, 0.0, -G],
        scenes::material(1.0, 0.0),
        vec![scenes::particle(
            body,
            [0.0, 0.0, half + DROP],
            [0.0; 3],
            body.face_down(),
        )],
        vec![scenes::floor()],
    );
    let mut row = Row::new("elastic bounce energy", body, method, ratio);
    let run = || -> Result<(f64, f64), RunError> {
        let model = scenes::model_at(&s, dt, tc, method.integrator).map_err(|e| RunError {
            time: 0.0,
            step: 0,
            problem: e,
            fix: String::new(),
        })?;
        let mut b = method.open(&model).map_err(|e| RunError {
            time: 0.0,
            step: 0,
            problem: e,
            fix: String::new(),
        })?;
        let energy =
            |st: &dem_core::State| st.summary.kinetic_energy + m * G * (st.positions[0][2] - half);
        let e0 = m * G * DROP;
        let (mut count, mut was, mut worst, mut rise) = (0, false, 0.0f64, 0.0f64);
        // Check every ~1/20 of a contact time, and give up after 3 x the bounces' time.
        let chunk = ((0.05 / ratio).ceil() as u64).max(1);
        let flight = 2.0 * (2.0 * DROP / G).sqrt();
        let limit = (3.0 * bounces as f64 * flight / dt) as u64;
        let mut steps = 0;
        while count < bounces && steps < limit {
            b.step(chunk)?;
            steps += chunk;
            let st = b.query(Fields::MOTION);
            let touching = st.summary.contacts > 0;
            if was && !touching {
                count += 1;
            }
            if !touching {
                let change = (energy(&st) - e0) / e0;
                worst = worst.max(change.abs());
                rise = rise.max(change);
            }
            was = touching;
        }
        Ok((worst, rise))
    };
    match run() {
        Ok((v, rise)) if v.is_finite() => {
            row.value = v;
            // Gained a tenth of the drop's energy: far beyond the flight's own
            // error, the bounce pumps energy in.
            if rise > 0.1 {
                row.outcome = Outcome::EnergyGain;
            }
        }
        Ok(_) => row.outcome = Outcome::BlowUp("non-finite".into()),
        Err(e) => row.outcome = Outcome::of_error(&e),
    }
    row
}
