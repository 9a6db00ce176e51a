//! Tunnelling through a thin wall: a sphere fired along x at a square
//! Polygon wall in the plane x = 0 (infinitely thin). The contact's normal
//! points from the closest point of the polygon to the centre, so once the
//! centre crosses the plane the force pushes it on through: the sphere is lost
//! when its centre reaches the wall within one contact. Two ways there: the
//! contact cannot stop it (its largest overlap reaches R: v > v*, the speed of
//! the closed form's max_overlap(v*) = R, whatever the step), or one step
//! carries it from outside the contact to beyond the plane (v dt > R + the
//! gap left before the step). The figure is the lowest speed that passes,
//! over v*, found by bisection at three phases of the step (the worst kept),
//! with the guards lifted (the overlap limit; the domain and speed guards
//! only warn); v_crit dt / R is in the table.

use super::scenes::{self, Body};
use super::{Job, Method, Outcome, Row};
use dem_core::scene::{OnBreach, WallShape};
use dem_core::verify::Impact;
use dem_core::Fields;

const E: f64 = 0.5;

pub fn jobs(ratios: &[f64], quick: bool) -> Vec<Job> {
    let methods: &[Method] = if quick {
        &Method::ALL[..2]
    } else {
        &Method::ALL
    };
    let mut jobs: Vec<Job> = Vec::new();
    for &method in methods {
        for &r in ratios {
            jobs.push(Box::new(move || vec![critical_speed(method, r)]));
        }
    }
    jobs
}

/// The speed v* whose closed-form largest overlap is the radius.
pub fn v_star() -> f64 {
    let (m, r) = Body::Sphere.mass_and_half_width();
    r / Impact::new(scenes::K, m, E).max_overlap(1.0)
}

/// Whether the sphere at `v` passes the wall; the gap before the wall is
/// `phase` of one step's travel.
fn passes(method: Method, dt: f64, tc: f64, v: f64, phase: f64) -> Result<bool, String> {
    let r = scenes::R;
    let a = 10.0 * r;
    let wall = scenes::wall(
        "thin wall",
        WallShape::Polygon {
            vertices: vec![[0.0, -a, -a], [0.0, a, -a], [0.0, a, a], [0.0, -a, a]],
        },
    );
    let x0 = -(r + phase * v * dt);
    let mut s = scenes::scene(
        dt,
        [0.0; 3],
        scenes::material(E, 0.0),
        vec![scenes::particle(
            Body::Sphere,
            [x0, 0.0, 0.0],
            [v, 0.0, 0.0],
            nalgebra::UnitQuaternion::identity(),
        )],
        vec![wall],
    );
    // The guards lifted: the overlap limit, and the domain and speed guards only
    // warn (a coarse step's contact may fling the sphere faster than the scene
    // allows; whether it passes the wall is the question).
    s.limits.max_overlap = 1e3;
    s.limits.on_breach = OnBreach::Warn;
    let model = scenes::model_at(&s, dt, tc, method.integrator)?;
    let mut b = method.open(&model)?;
    // Long enough to rebound or to be a radius beyond the wall.
    let steps = ((3.0 * tc + 4.0 * r / v) / dt).ceil() as u64 + 2;
    for _ in 0..steps {
        if b.step(1).is_err() {
            return Ok(false);
        }
        let st = b.query(Fields::MOTION);
        let (x, vx) = (st.positions[0][0], st.velocities[0][0]);
        if x > r {
            return Ok(true);
        }
        if vx < 0.0 && x < -r {
            return Ok(false);
        }
    }
    Ok(b.query(Fields::MOTION).positions[0][0] > 0.0)
}

fn critical_speed(method: Method, ratio: f64) -> Row {
    let (m, _) = Body::Sphere.mass_and_half_width();
    let tc = Impact::new(scenes::K, m, E).contact_time();
    let dt = ratio * tc;
    let vs = v_star();
    let mut row = Row::new("tunnelling speed", Body::Sphere, method, ratio);
    let mut worst = f64::INFINITY;
    for phase in [0.1, 0.5, 0.9] {
        // Bisection in log v between v* / 100 (held) and 4 v* (passes).
        let (mut lo, mut hi) = (0.01 * vs, 4.0 * vs);
        match (
            passes(method, dt, tc, lo, phase),
            passes(method, dt, tc, hi, phase),
        ) {
            (Ok(false), Ok(true)) => {}
            (Ok(true), _) => {
                worst = worst.min(lo);
                continue;
            }
            (Err(e), _) | (_, Err(e)) => {
                row.outcome = Outcome::BlowUp(e);
                return row;
            }
            (Ok(false), Ok(false)) => continue,
        }
        for _ in 0..12 {
            let mid = (lo * hi).sqrt();
            match passes(method, dt, tc, mid, phase) {
                Ok(true) => hi = mid,
                Ok(false) => lo = mid,
                Err(e) => {
                    row.outcome = Outcome::BlowUp(e);
                    return row;
                }
            }
        }
        worst = worst.min(hi);
    }
    row.value = worst / vs;
    if worst < 0.9 * vs {
        row.outcome = Outcome::Tunnelled;
    }
    row
}
