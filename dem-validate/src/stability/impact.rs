//! Impacts: the restitution of a binary impact (two bodies head-on, face to
//! face for the dodecahedra) against the material's e, and the peak overlap
//! of a fast impact on a floor (5 m/s) against the closed form
//! (dem_core::verify::Impact).

use super::scenes::{self, Body};
use super::{Job, Method, Outcome, Row};
use dem_core::verify::Impact;
use dem_core::Fields;

/// The binary impact's restitution and speeds.
const E: f64 = 0.5;
const V0: f64 = 0.5;
/// The fast impact on the floor (e = 0.9): m/s; its closed-form overlap is
/// 4.6 % of the sphere's radius, under half the default guard's 10 %.
const FAST: f64 = 5.0;
const E_FAST: f64 = 0.9;

pub fn jobs(ratios: &[f64], _quick: bool) -> Vec<Job> {
    let mut jobs: Vec<Job> = Vec::new();
    for body in Body::ALL {
        for method in Method::ALL {
            for &r in ratios {
                jobs.push(Box::new(move || vec![restitution(body, method, r)]));
                jobs.push(Box::new(move || vec![peak_overlap(body, method, r)]));
            }
        }
    }
    jobs
}

/// |e_measured - e| / e of two bodies meeting head-on at V0 each, starting touching.
fn restitution(body: Body, method: Method, ratio: f64) -> Row {
    let (m, half) = body.mass_and_half_width();
    let tc = scenes::contact_time(m / 2.0, E);
    let dt = ratio * tc;
    let (qa, qb) = body.face_to_x();
    let s = scenes::scene(
        dt,
        [0.0; 3],
        scenes::material(E, 0.0),
        vec![
            scenes::particle(body, [-half, 0.0, 0.0], [V0, 0.0, 0.0], qa),
            scenes::particle(body, [half, 0.0, 0.0], [-V0, 0.0, 0.0], qb),
        ],
        vec![],
    );
    let mut row = Row::new("restitution", body, method, ratio);
    let run = || -> Result<f64, Outcome> {
        let model = scenes::model_at(&s, dt, tc, method.integrator)
            .map_err(|e| Outcome::BlowUp(e.to_string()))?;
        let mut b = method.open(&model).map_err(Outcome::BlowUp)?;
        b.step((3.0 / ratio).ceil() as u64 + 3)
            .map_err(|e| Outcome::of_error(&e))?;
        let st = b.query(Fields::MOTION);
        let order = if st.ids[0] == 0 { [0, 1] } else { [1, 0] };
        // Approach v_a - v_b = 2 V0; rebound v_b - v_a.
        let rebound = st.velocities[order[1]][0] - st.velocities[order[0]][0];
        Ok(rebound / (2.0 * V0))
    };
    match run() {
        Ok(e) if !e.is_finite() => row.outcome = Outcome::BlowUp("non-finite".into()),
        Ok(e) => {
            row.value = (e - E).abs() / E;
            if e > 1.0 {
                row.outcome = Outcome::EnergyGain;
            }
        }
        Err(o) => row.outcome = o,
    }
    row
}

/// |peak overlap over the closed form's - 1|, of a body hitting the
/// floor at FAST (a dodecahedron face down). The overlap guard (10 % of the
/// radius) stops the run where the overshoot is too deep.
fn peak_overlap(body: Body, method: Method, ratio: f64) -> Row {
    let (m, half) = body.mass_and_half_width();
    let closed = Impact::new(scenes::K, m, E_FAST);
    let tc = closed.contact_time();
    let dt = ratio * tc;
    let q = body.face_down();
    let s = scenes::scene(
        dt,
        [0.0; 3],
        scenes::material(E_FAST, 0.0),
        vec![scenes::particle(
            body,
            [0.0, 0.0, half],
            [0.0, 0.0, -FAST],
            q,
        )],
        vec![scenes::floor()],
    );
    let mut row = Row::new("peak overlap", body, method, ratio);
    let run = || -> Result<f64, Outcome> {
        let model = scenes::model_at(&s, dt, tc, method.integrator)
            .map_err(|e| Outcome::BlowUp(e.to_string()))?;
        let mut b = method.open(&model).map_err(Outcome::BlowUp)?;
        let mut deepest = 0.0f64;
        for _ in 0..(2.0 / ratio).ceil() as u64 + 3 {
            b.step(1).map_err(|e| Outcome::of_error(&e))?;
            let z = b.query(Fields::MOTION).positions[0][2];
            deepest = deepest.max(half - z);
        }
        Ok((deepest / closed.max_overlap(FAST) - 1.0).abs())
    };
    match run() {
        Ok(v) if v.is_finite() => row.value = v,
        Ok(_) => row.outcome = Outcome::BlowUp("non-finite".into()),
        Err(o) => row.outcome = o,
    }
    row
}
