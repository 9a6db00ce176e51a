//! Check 2 of `compare`: the trajectories of a small scene, run from the scene
//! by both backends, against the worst-case accumulation of f32 rounding along
//! the reference trajectory (docs/COMPARE.md, "Check 2").

use super::tolerance::ulp32;
use dem_core::{Model, State};
use nalgebra::Vector3;

use super::drive::RunLog;
use super::report::TrajectoryCheck;
use super::{distance, norm};

/// Largest sqrt(K_n / m_eff) of the scene's contacts (pairs and walls).
fn max_omega0(model: &Model) -> f64 {
    let mut w: f64 = 0.0;
    for a in &model.particles {
        let wall = model.materials.wall(a.material);
        w = w.max((wall.normal_stiffness(a.mass) / a.mass).sqrt());
        for b in &model.particles {
            let m_eff = a.mass * b.mass / (a.mass + b.mass);
            let k = model
                .materials
                .pair(a.material, b.material)
                .normal_stiffness(m_eff);
            w = w.max((k / m_eff).sqrt());
        }
    }
    w
}

pub(super) fn check(
    model: &Model,
    reference: &RunLog,
    candidate: &RunLog,
    every: u64,
) -> TrajectoryCheck {
    let dt = model.time_step;
    let g = model.gravity.norm();
    let w0 = max_omega0(model);
    // Worst-case f32 drift along the reference trajectory (docs/COMPARE.md, "Check 2"):
    // every step's position and velocity increments rounded the same way (a constant
    // increment does exactly that), at the f32 spacing of the largest coordinate and
    // speed of the sample interval; the velocity error integrates into the position.
    let (mut ex, mut ev) = (0.0f64, 0.0f64);
    let mut bounds = Vec::with_capacity(reference.samples.len());
    let mut last_step = 0u64;
    for s in &reference.samples {
        let (mut x_max, mut v_max) = (0.0f64, 0.0f64);
        for (k, p) in s.positions.iter().enumerate() {
            x_max = x_max.max(p.iter().fold(0.0, |m, c| m.max(c.abs())));
            let r = model.particles[s.ids[k] as usize].radius;
            v_max = v_max.max(norm(s.velocities[k]) + r * norm(s.angular_velocities[k]));
        }
        let steps = (s.summary.steps - last_step) as f64;
        last_step = s.summary.steps;
        // The interval's largest speed is not known between samples: use the larger end.
        let (ux, uv) = (ulp32(x_max), ulp32(v_max.max(ev)));
        ex += steps * (0.5 * ux + dt * (ev + 0.25 * steps * uv));
        ev += steps * 0.5 * uv;
        // A contact maps an error on its way in to at most (1 + e) <= 2 times it.
        let bx = 2.0 * ex + ux;
        bounds.push((bx, 2.0 * ev + uv, ux));
    }
    let _ = every;
    let bound = |k: usize, r: &State, c: &State| {
        let (bx, bv, _) = bounds[k];
        // Velocities parted by a timing difference dt' <= bx / v (or sqrt(2 bx / g) near
        // the top of a flight): g dt' in free flight, w0 bx inside a contact.
        let v = r.velocities.iter().map(|v| norm(*v)).fold(0.0, f64::max);
        let timing = if r.summary.contacts > 0 || c.summary.contacts > 0 {
            w0 * bx
        } else if g > 0.0 {
            (g * bx / v.max(1e-300)).min((2.0 * g * bx).sqrt())
        } else {
            0.0
        };
        (bx, bv + timing)
    };
    let mut out = TrajectoryCheck {
        samples: reference.samples.len().min(candidate.samples.len()),
        sample_interval_s: every as f64 * dt,
        candidate_status: candidate
            .stopped
            .clone()
            .unwrap_or_else(|| "finished".into()),
        ..Default::default()
    };
    // The velocity change of a run's particles between samples k - 1 and k beyond
    // gravity's: the impulse of a contact there. Its timing differs between the
    // runs by up to bx / v, so at a sample just after it one run may have had it
    // and the other not yet: the velocities may then differ by the whole change.
    let impulse = |samples: &[State], k: usize| -> f64 {
        let (Some(now), Some(before)) = (
            samples.get(k),
            k.checked_sub(1).and_then(|j| samples.get(j)),
        ) else {
            return 0.0;
        };
        if now.ids != before.ids {
            return 0.0;
        }
        let dt_s = now.summary.time - before.summary.time;
        let gravity = Vector3::from(model.gravity) * dt_s;
        now.velocities
            .iter()
            .zip(&before.velocities)
            .map(|(a, b)| (Vector3::from(*a) - Vector3::from(*b) - gravity).norm())
            .fold(0.0, f64::max)
    };
    let mut failed_msg = None;
    for (k, (r, c)) in reference.samples.iter().zip(&candidate.samples).enumerate() {
        let (bx, bv) = bound(k, r, c);
        let bv = bv + impulse(&reference.samples, k).max(impulse(&candidate.samples, k));
        out.position_bound_at_end_m = bx;
        out.velocity_bound_at_end_m_s = bv;
        let mut ratio: f64 = 0.0;
        if r.ids != c.ids || r.summary.steps != c.summary.steps {
            failed_msg.get_or_insert(format!(
                "at t = {:.6} s the particles differ (reference {}, candidate {})",
                r.summary.time,
                r.ids.len(),
                c.ids.len()
            ));
            out.parted_at_s.get_or_insert(r.summary.time);
            continue;
        }
        for k in 0..r.ids.len() {
            let rad = model.particles[r.ids[k] as usize].radius;
            let dx = distance(c.positions[k], r.positions[k]);
            let dv = distance(c.velocities[k], r.velocities[k])
                + rad * distance(c.angular_velocities[k], r.angular_velocities[k]);
            out.max_position_deviation_m = out.max_position_deviation_m.max(dx);
            out.max_position_deviation_over_radius =
                out.max_position_deviation_over_radius.max(dx / rad);
            out.max_velocity_deviation_m_s = out.max_velocity_deviation_m_s.max(dv);
            ratio = ratio.max(dx / bx).max(dv / bv);
        }
        out.max_ratio = out.max_ratio.max(ratio);
        if ratio > 1.0 && out.parted_at_s.is_none() {
            out.parted_at_s = Some(r.summary.time);
        }
    }
    let short = candidate.samples.len() < reference.samples.len();
    out.status = if out.parted_at_s.is_none() && !short && candidate.stopped.is_none() {
        "passed".into()
    } else {
        "failed".into()
    };
    out.note = match (failed_msg, out.parted_at_s) {
        (Some(m), _) => m,
        (None, Some(t)) => format!("the trajectories part at t = {t:.6} s"),
        (None, None) if short => "the candidate stopped early".into(),
        _ => format!(
            "bound: twice the worst-case f32 drift of the position and velocity increments along the reference trajectory (w0 = {w0:.3e} 1/s)"
        ),
    };
    out
}
