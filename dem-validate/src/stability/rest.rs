//! The rest state of a body placed face down on a plane under gravity
//! (e = 0.4, mu = 0.35): after settling, does it stay put? The figure is the
//! residual speed sqrt(2 KE / m) at the end; a body that moves (creeps more
//! than 1 um or turns more than 1e-4 rad over the watched time) rocks.

use super::scenes::{self, Body};
use super::{Job, Method, Outcome, Row};
use dem_core::Fields;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

const G: f64 = 9.81;

pub fn jobs(ratios: &[f64], quick: bool) -> Vec<Job> {
    let (settle, watch) = if quick { (0.1, 0.05) } else { (0.3, 0.2) };
    let mut jobs: Vec<Job> = Vec::new();
    for body in Body::ALL {
        for method in Method::ALL {
            for &r in ratios {
                jobs.push(Box::new(move || vec![rest(body, method, r, settle, watch)]));
            }
        }
    }
    jobs
}

fn orientation(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

fn rest(body: Body, method: Method, ratio: f64, settle: f64, watch: f64) -> Row {
    let (m, half) = body.mass_and_half_width();
    let e = 0.4;
    let tc = scenes::contact_time(m, e);
    let dt = ratio * tc;
    let s = scenes::scene(
        dt,
        [0.0, 0.0, -G],
        scenes::material(e, 0.35),
        vec![scenes::particle(
            body,
            [0.0, 0.0, half],
            [0.0; 3],
            body.face_down(),
        )],
        vec![scenes::floor()],
    );
    let mut row = Row::new("rest on a plane", body, method, ratio);
    let run = || -> Result<(f64, f64, f64), Outcome> {
        let model = scenes::model_at(&s, dt, tc, method.integrator).map_err(Outcome::BlowUp)?;
        let mut b = method.open(&model).map_err(Outcome::BlowUp)?;
        b.step((settle / dt) as u64)
            .map_err(|e| Outcome::of_error(&e))?;
        let a = b.query(Fields::MOTION);
        b.step((watch / dt) as u64)
            .map_err(|e| Outcome::of_error(&e))?;
        let z = b.query(Fields::MOTION);
        let moved = (Vector3::from(z.positions[0]) - Vector3::from(a.positions[0])).norm();
        let turned = orientation(a.orientations[0]).angle_to(&orientation(z.orientations[0]));
        let speed = (2.0 * z.summary.kinetic_energy / m).sqrt();
        Ok((speed, moved, turned))
    };
    match run() {
        Ok((speed, moved, turned)) if speed.is_finite() => {
            row.value = speed;
            row.note = format!("{:.1e} m, {turned:.1e} rad", moved);
            if moved > 1e-6 || turned > 1e-4 {
                row.outcome = Outcome::Rocking;
            }
        }
        Ok(_) => row.outcome = Outcome::BlowUp("non-finite".into()),
        Err(o) => row.outcome = o,
    }
    row
}
