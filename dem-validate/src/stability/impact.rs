//! Impacts: the restitution of a binary impact (two bodies head-on, face to
//! face for the dodecahedra) against the material's e, and the peak overlap
//! of a fast impact on a floor (5 m/s) against the closed form
//! (dem_core::verify::Impact). Each is averaged over the phase of first
//! touch within a step (the bodies start a gap apart that closes that
//! fraction of the way into the first step): a single phase's error is as
//! much the phase as the method (docs/validation/PARETO.md).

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
/// Phases of first touch, (k + 1/2) / PHASES of a step. The error jumps
/// with the phase (a step more or less in contact), so an even grid's mean
/// converges as 1 / PHASES: 16 phases are off by up to 20 % (the sphere's
/// restitution, dt / t_c = 0.02), 256 and 1024 differ by up to 1.1 %, 1024
/// and 4096 by under 0.3 % (0.005 to 0.16). The quick form takes 256.
pub fn phase_count(quick: bool) -> u32 {
    if quick {
        256
    } else {
        1024
    }
}

fn phases(quick: bool) -> impl Iterator<Item = f64> {
    let n = phase_count(quick);
    (0..n).map(move |k| (f64::from(k) + 0.5) / f64::from(n))
}

/// The phase mean of signed errors as the row's figure (its size: the map's
/// axis is logarithmic) and their range as its note.
fn phase_mean(row: &mut Row, errors: &[f64]) {
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let (lo, hi) = errors
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    row.value = mean.abs();
    row.note = format!("mean {mean:+.2e}, phases {lo:+.2e} to {hi:+.2e}");
}

pub fn jobs(ratios: &[f64], quick: bool) -> Vec<Job> {
    let mut jobs: Vec<Job> = Vec::new();
    for body in Body::ALL {
        for method in Method::ALL {
            for &r in ratios {
                jobs.push(Box::new(move || vec![restitution(body, method, r, quick)]));
                jobs.push(Box::new(move || vec![peak_overlap(body, method, r, quick)]));
            }
        }
    }
    jobs
}

/// The row of `question`: `one(phase)`'s signed error averaged over the
/// phases of first touch, or the first breakdown of any phase.
fn over_phases(
    question: &'static str,
    (body, method, ratio): (Body, Method, f64),
    quick: bool,
    one: impl Fn(f64) -> Result<f64, Outcome>,
) -> Row {
    let mut row = Row::new(question, body, method, ratio);
    let mut errors = Vec::new();
    for phase in phases(quick) {
        match one(phase) {
            Ok(v) if v.is_finite() => errors.push(v),
            Ok(_) => row.outcome = Outcome::BlowUp("non-finite".into()),
            Err(o) => row.outcome = o,
        }
        if row.outcome != Outcome::Fine {
            return row;
        }
    }
    phase_mean(&mut row, &errors);
    row
}

/// (e_measured - e) / e of two bodies meeting head-on at V0 each, averaged
/// over the phase of first touch; a rebound above e = 1 gained energy.
fn restitution(body: Body, method: Method, ratio: f64, quick: bool) -> Row {
    over_phases(
        "restitution",
        (body, method, ratio),
        quick,
        |phase| match rebound(body, method, ratio, phase)? {
            e if e > 1.0 => Err(Outcome::EnergyGain),
            e => Ok((e - E) / E),
        },
    )
}

/// The restitution of one head-on impact whose first touch falls `phase`
/// into a step.
fn rebound(body: Body, method: Method, ratio: f64, phase: f64) -> Result<f64, Outcome> {
    let (m, half) = body.mass_and_half_width();
    let tc = scenes::contact_time(m / 2.0, E);
    let dt = ratio * tc;
    let (qa, qb) = body.face_to_x();
    let x = half + 0.5 * phase * 2.0 * V0 * dt;
    let s = scenes::scene(
        dt,
        [0.0; 3],
        scenes::material(E, 0.0),
        vec![
            scenes::particle(body, [-x, 0.0, 0.0], [V0, 0.0, 0.0], qa),
            scenes::particle(body, [x, 0.0, 0.0], [-V0, 0.0, 0.0], qb),
        ],
        vec![],
    );
    let model = scenes::model_at(&s, dt, tc, method.integrator)
        .map_err(|e| Outcome::BlowUp(e.to_string()))?;
    let mut b = method.open(&model).map_err(Outcome::BlowUp)?;
    b.step((3.0 / ratio).ceil() as u64 + 4)
        .map_err(|e| Outcome::of_error(&e))?;
    let st = b.query(Fields::MOTION);
    let order = if st.ids[0] == 0 { [0, 1] } else { [1, 0] };
    // Approach v_a - v_b = 2 V0; rebound v_b - v_a.
    let rebound = st.velocities[order[1]][0] - st.velocities[order[0]][0];
    Ok(rebound / (2.0 * V0))
}

/// (peak overlap / closed form - 1) of a body hitting the floor at FAST (a
/// dodecahedron face down), averaged over the phase of first touch. The
/// overlap guard (10 % of the radius) stops the run where the overshoot is
/// too deep.
fn peak_overlap(body: Body, method: Method, ratio: f64, quick: bool) -> Row {
    over_phases("peak overlap", (body, method, ratio), quick, |phase| {
        deepest(body, method, ratio, phase)
    })
}

fn deepest(body: Body, method: Method, ratio: f64, phase: f64) -> Result<f64, Outcome> {
    let (m, half) = body.mass_and_half_width();
    let closed = Impact::new(scenes::K, m, E_FAST);
    let tc = closed.contact_time();
    let dt = ratio * tc;
    let gap = phase * FAST * dt;
    let s = scenes::scene(
        dt,
        [0.0; 3],
        scenes::material(E_FAST, 0.0),
        vec![scenes::particle(
            body,
            [0.0, 0.0, half + gap],
            [0.0, 0.0, -FAST],
            body.face_down(),
        )],
        vec![scenes::floor()],
    );
    let model = scenes::model_at(&s, dt, tc, method.integrator)
        .map_err(|e| Outcome::BlowUp(e.to_string()))?;
    let mut b = method.open(&model).map_err(Outcome::BlowUp)?;
    let mut deepest = 0.0f64;
    for _ in 0..(2.0 / ratio).ceil() as u64 + 4 {
        b.step(1).map_err(|e| Outcome::of_error(&e))?;
        let z = b.query(Fields::MOTION).positions[0][2];
        deepest = deepest.max(half - z);
    }
    Ok(deepest / closed.max_overlap(FAST) - 1.0)
}
