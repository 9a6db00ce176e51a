//! Impacts against their closed forms: head-on (the restitution and the
//! contact time of each normal law), oblique (the rebound angle and spin of
//! stick and slip), and the rolling resistance's deceleration.

use super::*;

pub(super) struct ImpactRun {
    pub(super) restitution: f64,
    pub(super) contact_time: f64,
    pub(super) max_overlap: f64,
}

/// Two spheres head-on at +-v0, or one on the floor at v0, starting exactly touching.
pub(super) fn normal_impact(
    normal: NormalModel,
    e: f64,
    dt: f64,
    on_wall: bool,
) -> Result<(ImpactRun, Impact, f64), Failure> {
    let v0 = 0.5;
    let mut bed = Bed::new(dt, e, 0.0);
    bed.normal = normal;
    let (bed, rel_speed, m_eff) = if on_wall {
        (
            bed.floor().sphere([0.0, 0.0, R], [0.0, 0.0, -v0]),
            v0,
            sphere_mass(),
        )
    } else {
        (
            bed.sphere([-R, 0.0, 0.0], [v0, 0.0, 0.0])
                .sphere([R, 0.0, 0.0], [-v0, 0.0, 0.0]),
            2.0 * v0,
            sphere_mass() / 2.0,
        )
    };
    let closed = Impact::for_law(normal, K, m_eff, e);
    let mut b = bed.backend()?;
    let steps = (2.0 * closed.contact_time() / dt) as u64;
    let (restitution, rec) =
        record_head_on(&mut b, dt, steps, R, on_wall, rel_speed).map_err(stopped)?;
    Ok((
        ImpactRun {
            restitution,
            contact_time: rec.contact_time,
            max_overlap: rec.max_overlap,
        },
        closed,
        rel_speed,
    ))
}

pub(super) fn normal_impacts(t: &mut Table, metrics: &mut Vec<Metric>) -> Result<(), Failure> {
    let dt = 2e-7;
    let mut worst_steps = f64::INFINITY;
    for normal in LAWS {
        for on_wall in [false, true] {
            for e in [0.3, 0.5, 0.7, 0.9, 1.0] {
                let (m, c, v0) = normal_impact(normal, e, dt, on_wall)?;
                let case = format!(
                    "impact {} {} e={e}",
                    if on_wall {
                        "sphere-wall"
                    } else {
                        "sphere-sphere"
                    },
                    law_name(normal)
                );
                let tc = c.contact_time();
                worst_steps = worst_steps.min(tc / dt);
                // First order in dt (the dashpot), and the elastic case's O((w0 dt)^2).
                let rb = c.restitution_bound(e, dt).max((c.w0 * dt).powi(2));
                t.add(&case, "restitution", e, m.restitution, Tol::Rel(rb), true);
                t.add(
                    &case,
                    "contact time",
                    tc,
                    m.contact_time,
                    Tol::Rel(2.0 * dt / tc),
                    true,
                );
                t.add(
                    &case,
                    "max overlap",
                    c.max_overlap(v0),
                    m.max_overlap,
                    Tol::Rel(2.0 * dt / tc),
                    true,
                );
                if e == 0.5 && on_wall {
                    metrics.push(Metric {
                        key: format!(
                            "verification/impact-wall-{}-e0.5/restitution",
                            law_name(normal)
                        ),
                        packing: 1,
                        value: m.restitution,
                        floor: 1e-3 * (m.restitution).abs(),
                    });
                }
            }
        }
    }
    let z5 = Impact::new(K, sphere_mass(), 0.5).zeta;
    let zc5 = Impact::for_law(NormalModel::ClampedLinear, K, sphere_mass(), 0.5).zeta;
    t.note(
        "Normal impacts",
        format!(
            "K_n = {K:.1e} N/m, 4 mm beads of {RHO} kg/m^3, impact at 0.5 m/s (relative speed 1 m/s \
             for two spheres), dt = {dt:.0e} s: at least {worst_steps:.0} steps per contact. \
             Velocity Verlet evaluates the dashpot with the half-step velocity, a first-order \
             error in the restitution: the tolerance is the bound z w0 dt (3 + 1/e) relative \
             (the step in which the contact ends still feels the dashpot, 2 z w0 dt, and the \
             half-step lag, z w0 dt (1 + e)/e); with e = 1 there is no dashpot and the error \
             is the O((w0 dt)^2) of the force's kink at first touch. The contact time is \
             counted in whole steps in which the normal speed changes (one step of error at \
             each end: 2 dt), the peak overlap is sampled once a step (2 dt / t_c relative). \
             f64 rounding (1e-16 a step, ~1e-13 over a contact) is negligible against all of \
             these. For `ClampedLinear` the textbook values are those of the clamped law: the \
             contact ends where the force vanishes, t_e = (pi - atan(2 beta w/(w^2 - beta^2)))/w, \
             earlier than pi/w, and the damping ratio is the corrected one (z = {zc5:.4} \
             against the linear {z5:.4} at e = 0.5; the uncorrected damping clamped would \
             rebound with e = {:.4}); the peak overlap comes before t_e and keeps the linear \
             formula with the corrected z.",
            dem_core::physics::material::clamped_restitution(z5)
        ),
    );
    Ok(())
}

/// A sphere hitting the floor at 1 m/s, `angle` degrees from the normal, no spin.
pub(super) fn oblique(
    normal: NormalModel,
    e: f64,
    mu: f64,
    angle: f64,
) -> Result<(f64, f64), Failure> {
    let dt = 2e-7;
    let (vn, vt) = (angle.to_radians().cos(), angle.to_radians().sin());
    let mut bed = Bed::new(dt, e, mu);
    bed.normal = normal;
    let bed = bed.floor().sphere([0.0, 0.0, R], [vt, 0.0, -vn]);
    let closed = Impact::for_law(normal, K, sphere_mass(), e);
    let mut b = bed.backend()?;
    step(&mut b, (2.0 * closed.contact_time() / dt) as u64)?;
    let st = motion(&b);
    Ok((st.velocities[0][0], st.angular_velocities[0][1] * R))
}

pub(super) fn oblique_impacts(
    t: &mut Table,
    ctx: &Ctx,
    metrics: &mut Vec<Metric>,
) -> Result<(), Failure> {
    let (e, mu, dt) = (0.5, 0.3, 2e-7);
    let threshold = 3.5 * mu * (1.0 + e);
    let angles: Vec<f64> = if ctx.quick {
        vec![5.0, 25.0, 45.0, 65.0, 85.0]
    } else {
        (0..9).map(|k| 5.0 + 10.0 * k as f64).collect()
    };
    let mut pull_excess = 0.0f64;
    for normal in LAWS {
        let c = Impact::for_law(normal, K, sphere_mass(), e);
        for &angle in &angles {
            let (vn, vt) = (angle.to_radians().cos(), angle.to_radians().sin());
            let (vt_out, wr_out) = oblique(normal, e, mu, angle)?;
            let case = format!("oblique {} {angle:.0}deg", law_name(normal));
            let dmax = c.max_overlap(vn);
            // The normal impulse is first order in dt (as the restitution); the lever of
            // the friction force is r - delta/2, not r.
            let impulse_err = mu * e * c.restitution_bound(e, dt);
            let lever = dmax / R;
            if vt / vn > threshold {
                // Gross sliding: the textbook impulse mu (1 + e) m vn.
                let j = mu * (1.0 + e) * vn;
                let clamped = normal == NormalModel::ClampedLinear;
                let tol_v = Tol::Rel(impulse_err * vn / (vt - j) + 1e-6);
                let tol_w = Tol::Rel(impulse_err / (1.0 + e) / mu + lever);
                t.add(&case, "v_t' (sliding)", vt - j, vt_out, tol_v, clamped);
                t.add(&case, "w' r (sliding)", 2.5 * j, wr_out, tol_w, clamped);
                if !clamped {
                    // The same against the linear law's own impulse: mu times the
                    // integral of |F_N|, which counts the pull at the end.
                    let jp = mu * c.normal_impulse_abs(e, vn) * vn;
                    pull_excess = pull_excess.max(jp / j - 1.0);
                    t.add(&case, "v_t' (with the pull)", vt - jp, vt_out, tol_v, true);
                    t.add(&case, "w' r (with the pull)", 2.5 * jp, wr_out, tol_w, true);
                    if angle == 75.0 || (ctx.quick && angle == 65.0) {
                        metrics.push(Metric {
                            key: "verification/oblique-linear/pull_excess".into(),
                            packing: 1,
                            value: (vt - vt_out) / j - 1.0,
                            floor: 1e-3,
                        });
                    }
                }
            } else {
                // The contact point stops slipping: angular momentum about it is kept,
                // the sphere leaves rolling at 5/7 v_t (lever r - delta/2: delta/r).
                let tol = Tol::Rel(lever + 1e-4);
                t.add(&case, "v_t' (rolling)", 5.0 / 7.0 * vt, vt_out, tol, true);
                t.add(&case, "w' r (rolling)", 5.0 / 7.0 * vt, wr_out, tol, true);
            }
        }
    }
    let c = Impact::new(K, sphere_mass(), e);
    t.note(
        "Oblique impacts",
        format!(
            "A sphere hits the floor at 1 m/s, the angle measured from the normal, e = {e}, \
             mu = {mu}, no spin, the stick-slip tangential law, dt = {dt:.0e} s. The textbook \
             rigid-body result: gross sliding when v_t/v_n > 7/2 mu (1 + e) = {threshold:.3} \
             (angles above {:.1} deg), else the contact point stops slipping and the sphere \
             leaves rolling. Tolerances: the tangential impulse is mu times the normal one, \
             whose step error is that of the restitution (mu e v_n z w0 dt (3 + 1/e)); the \
             friction acts at r - delta/2, which changes the spin by up to delta_max/r \
             (delta_max/r = {:.1e} at 1 m/s). With the linear (unclamped) law the dashpot \
             pulls at the end of the contact and the Coulomb bound mu |F_N| keeps acting on \
             that pull: the tangential impulse is mu m times the integral of |F_N|, \
             v_n ((1 - e) - 2 min(delta')/v_n) instead of (1 + e) v_n, up to {:.1} % more at \
             e = {e}. Those rows are reported against the textbook, not asserted, and \
             asserted against the impulse with the pull (the closed form of the linear ODE); \
             `ClampedLinear` has no pull and is asserted against the textbook. In the rolling \
             regime the pull does not matter (once rolling the friction only holds the \
             contact point).",
            threshold.atan().to_degrees(),
            c.max_overlap(1.0) / R,
            100.0 * pull_excess
        ),
    );
    Ok(())
}

pub(super) fn rolling_law(t: &mut Table, metrics: &mut Vec<Metric>) -> Result<(), Failure> {
    let (v0, mu, dt) = (0.5, 0.3, 1e-5);
    let mut bed = Bed::new(dt, 0.3, mu);
    bed.gravity = [0.0, 0.0, -G];
    let bed = bed.floor().sphere(
        [0.0, 0.0, R - sphere_mass() * G / K + 1e-12],
        [v0, 0.0, 0.0],
    );
    let mut b = bed.backend()?;
    let t_roll = 2.0 * v0 / (7.0 * mu * G);
    let threshold = 1e-3 * v0;
    let (mut t_measured, mut time) = (None, 0.0);
    while time < 2.0 * t_roll {
        step(&mut b, 1)?;
        time += dt;
        let st = motion(&b);
        let slip = st.velocities[0][0] - st.angular_velocities[0][1] * R;
        if t_measured.is_none() && slip.abs() < threshold {
            t_measured = Some(time);
        }
    }
    let st = motion(&b);
    let case = "sliding sphere on a plane";
    t.add(
        case,
        "final v / v0",
        5.0 / 7.0,
        st.velocities[0][0] / v0,
        Tol::Rel(1e-3),
        true,
    );
    // The slip falls at 7/2 mu g: the threshold is reached that much early, plus a step.
    let tol_t = (threshold / (3.5 * mu * G) + 2.0 * dt) / t_roll;
    t.add(
        case,
        "time to roll",
        t_roll,
        t_measured.unwrap_or(f64::NAN),
        Tol::Rel(tol_t),
        true,
    );
    metrics.push(Metric {
        key: "verification/rolling-5-7/final_ratio".into(),
        packing: 1,
        value: st.velocities[0][0] / v0,
        floor: 1e-4,
    });
    t.note(
        "Friction on a plane",
        format!(
            "dt = {dt:.0e} s. The 5/7 law: launched at {v0} m/s with no spin, mu = {mu}. The \
             stick-slip law holds a rolling contact with a creep of order g dt / mu ~ 3e-4 m/s: \
             1e-3 relative on the rolling speed. The time to roll is when the slip falls below \
             1e-3 v0; the slip falls at 7/2 mu g, so that is {:.1e} s early, plus a step. \
             Inclines: a sphere at 30 deg with mu = 0.3 >= 2/7 tan 30 = 0.165 rolls at \
             5/7 g sin(theta), to 5e-3 relative (the stick-slip creep, far below 1e-3 m/s); \
             at 45 deg with mu = 0.1 < 0.286 it slides at g (sin - mu cos), where the friction \
             is exactly mu F_N and only the start-up oscillation of the normal spring remains \
             (1e-4). Gravity is tilted rather than the floor (the same physics in the floor's \
             frame).",
            threshold / (3.5 * mu * G)
        ),
    );
    Ok(())
}
