//! Closed forms of the linear spring-dashpot (docs/reference/closed-forms.md)
//! and the measurement of a normal impact through any backend: what the
//! analytical tests of dem-cpu and the verification study of dem-validate
//! both use. The closed forms are the textbook's, written from the
//! coefficients alone; nothing here reads a simulation's output except
//! [`record_impact`], which only measures.

use crate::backend::{Backend, Fields, State};
use crate::error::RunError;
use crate::physics::contact_law::NormalModel;
use crate::physics::material::{clamped_contact_time_w0, damping_ratio_for};
use std::f64::consts::PI;

/// The closed forms of one binary normal impact under a normal law.
#[derive(Clone, Copy, Debug)]
pub struct Impact {
    pub w0: f64,
    /// The damping ratio the law uses for the restitution (corrected when clamped).
    pub zeta: f64,
    pub wd: f64,
    pub normal: NormalModel,
}

impl Impact {
    /// The linear law.
    pub fn new(k: f64, m_eff: f64, e: f64) -> Self {
        Self::for_law(NormalModel::Linear, k, m_eff, e)
    }

    pub fn for_law(normal: NormalModel, k: f64, m_eff: f64, e: f64) -> Self {
        let zeta = damping_ratio_for(normal, e);
        let w0 = (k / m_eff).sqrt();
        Self {
            w0,
            zeta,
            wd: w0 * (1.0 - zeta * zeta).sqrt(),
            normal,
        }
    }

    /// pi / wd for the linear law; the force's zero t_e when clamped.
    pub fn contact_time(&self) -> f64 {
        match self.normal {
            NormalModel::Linear => PI / self.wd,
            NormalModel::ClampedLinear => clamped_contact_time_w0(self.zeta) / self.w0,
        }
    }

    /// delta(t_m), t_m = atan(sqrt(1 - z^2) / z) / wd (before the clamped law's end too).
    pub fn max_overlap(&self, v0: f64) -> f64 {
        // atan2: z = 0 (e = 1, where z is -0.0) gives t_m = pi / (2 wd).
        let tm = (1.0 - self.zeta * self.zeta).sqrt().atan2(self.zeta.abs()) / self.wd;
        v0 / self.wd * (-self.zeta * self.w0 * tm).exp() * (self.wd * tm).sin()
    }

    /// Most negative overlap rate during the contact of the linear law, where the
    /// dashpot pulls hardest.
    pub fn min_overlap_rate(&self, v0: f64) -> f64 {
        let (a, w) = (self.zeta * self.w0, self.wd);
        let mut t = (2.0 * a * w / (a * a - w * w)).atan() / w;
        if t < 0.0 {
            t += PI / w;
        }
        let rate = |t: f64| v0 * (-a * t).exp() * ((w * t).cos() - a / w * (w * t).sin());
        rate(t).min(rate(PI / w))
    }

    /// The integral of |F_N| over the contact of the linear law, over m_eff v0:
    /// (1 - e) - 2 min_rate / v0 (the pull adds |F_N| where the dashpot pulls).
    /// The clamped law has no pull: 1 + e.
    pub fn normal_impulse_abs(&self, e: f64, v0: f64) -> f64 {
        match self.normal {
            NormalModel::Linear => (1.0 - e) - 2.0 * self.min_overlap_rate(v0) / v0,
            NormalModel::ClampedLinear => 1.0 + e,
        }
    }

    /// First-order bound on the relative restitution error of velocity Verlet with
    /// the dashpot: the step in which the contact ends still feels the dashpot,
    /// up to C e v0 for one step (2 z w0 dt relative), and the half-step velocity
    /// lags the damping force by dt / 2 (z w0 dt (1 + e) / e). docs/PHYSICS.md,
    /// "Time step".
    pub fn restitution_bound(&self, e: f64, dt: f64) -> f64 {
        self.zeta * self.w0 * dt * (3.0 + 1.0 / e)
    }
}

/// What [`record_impact`] measured.
#[derive(Clone, Debug)]
pub struct ImpactRecord {
    /// Steps in which the normal speed changed, times dt (up to a step of error
    /// at each end).
    pub contact_time: f64,
    pub max_overlap: f64,
    /// The state after the run.
    pub end: State,
}

/// Steps `b` `steps` times, recording the largest `overlap` and the steps in
/// which `speed` (the relative normal speed; no other force may act) changed.
pub fn record_impact<B: Backend>(
    b: &mut B,
    dt: f64,
    steps: u64,
    overlap: impl Fn(&State) -> f64,
    speed: impl Fn(&State) -> f64,
) -> Result<ImpactRecord, RunError> {
    let (mut contact_steps, mut max_overlap) = (0u64, 0.0f64);
    let mut last = speed(&b.query(Fields::MOTION));
    for _ in 0..steps {
        b.step(1)?;
        let st = b.query(Fields::MOTION);
        let v = speed(&st);
        if v != last {
            contact_steps += 1;
        }
        last = v;
        max_overlap = max_overlap.max(overlap(&st));
    }
    Ok(ImpactRecord {
        contact_time: contact_steps as f64 * dt,
        max_overlap,
        end: b.query(Fields::MOTION),
    })
}

/// A head-on impact in the standard set-up of the verification scenes: two
/// spheres of radius `r` on the x axis (particle 0 on the left, 1 on the
/// right), or one sphere (particle 0) falling along z onto a floor at z = 0.
/// Returns the restitution (rebound over `approach`, the relative speed
/// before contact) and the record.
pub fn record_head_on<B: Backend>(
    b: &mut B,
    dt: f64,
    steps: u64,
    r: f64,
    on_wall: bool,
    approach: f64,
) -> Result<(f64, ImpactRecord), RunError> {
    let rec = if on_wall {
        record_impact(
            b,
            dt,
            steps,
            |st| r - st.positions[0][2],
            |st| st.velocities[0][2],
        )?
    } else {
        record_impact(
            b,
            dt,
            steps,
            |st| 2.0 * r - (st.positions[1][0] - st.positions[0][0]),
            |st| st.velocities[1][0] - st.velocities[0][0],
        )?
    };
    let rebound = if on_wall {
        rec.end.velocities[0][2]
    } else {
        rec.end.velocities[1][0] - rec.end.velocities[0][0]
    };
    Ok((rebound / approach, rec))
}
