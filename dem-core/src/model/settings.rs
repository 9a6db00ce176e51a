//! The scene's numbers checked before anything is built from them: the
//! time step and the output intervals, gravity, the limits, the tangential
//! law's ratios, and every material.

use super::checks::{finite3, positive};
use crate::error::{Num, SceneError};
use crate::physics::contact_law::TangentialModel;
use crate::physics::material::{MaterialTable, Stiffness};
use crate::scene::Scene;

/// The steps, intervals, gravity, limits and the tangential law.
pub(super) fn check(scene: &Scene) -> Result<(), SceneError> {
    if let Some(dt) = scene.time_step {
        positive(
            "time_step",
            dt,
            "give the time step in s, e.g. 1e-5, or leave it out to have it chosen",
        )?;
    }
    positive("end_time", scene.end_time, "give the simulated time in s")?;
    positive(
        "output.interval",
        scene.output.interval,
        "give the output interval in s, e.g. 0.01",
    )?;
    if let Some(t) = scene.output.trace_interval {
        positive(
            "output.trace_interval",
            t,
            "give the trace interval in s, or leave it out",
        )?;
    }
    if let Some(t) = scene.output.vtk {
        positive(
            "output.vtk",
            t,
            "give the interval of the ParaView frames in s, e.g. 0.05, or leave it out",
        )?;
    }
    if let Some(w) = &scene.output.wall_loads {
        positive(
            "output.wall_loads.interval",
            w.interval,
            "give the interval of the wall-load samples in s, e.g. 0.01, or leave wall_loads out",
        )?;
        if let Some(a) = w.average {
            if !(a.is_finite() && a >= 0.0) {
                return Err(SceneError::new(
                    "output.wall_loads.average",
                    format!("{} is not a time", Num(a)),
                    "give the time each sample averages over in s (0: none), or leave it out for one contact time",
                ));
            }
        }
    }
    if !finite3(&scene.gravity) {
        return Err(SceneError::new(
            "gravity",
            "has a non-finite component",
            "give gravity in m/s^2, e.g. (0, 0, -9.81)",
        ));
    }
    positive(
        "limits.max_overlap",
        scene.limits.max_overlap,
        "give the largest overlap as a fraction of the radius, e.g. 0.1",
    )?;
    positive(
        "limits.max_energy_growth",
        scene.limits.max_energy_growth,
        "give a fraction, e.g. 0.05",
    )?;
    if let TangentialModel::CundallStrack {
        stiffness_ratio,
        damping_ratio,
    } = scene.contact.tangential
    {
        positive(
            "contact.tangential.stiffness_ratio",
            stiffness_ratio,
            "K_t / K_n, e.g. 1.0 as in LIGGGHTS hooke, or 2/7",
        )?;
        if !(damping_ratio.is_finite() && damping_ratio >= 0.0) {
            return Err(SceneError::new(
                "contact.tangential.damping_ratio",
                format!("{} must be zero or positive", Num(damping_ratio)),
                "C_t / C_n, e.g. 1.0",
            ));
        }
    }
    Ok(())
}

/// Every material checked, and their table of pair coefficients.
pub(super) fn materials(scene: &Scene) -> Result<MaterialTable, SceneError> {
    if scene.materials.is_empty() {
        return Err(SceneError::new(
            "materials",
            "no material is given",
            "add at least one Material(...)",
        ));
    }
    for (i, m) in scene.materials.iter().enumerate() {
        let at = |field: &str| format!("materials[{i}] ('{}').{field}", m.name);
        positive(
            &at("density"),
            m.density,
            "give the density in kg/m^3, e.g. 1600",
        )?;
        if !(m.restitution > 0.0 && m.restitution <= 1.0) {
            return Err(SceneError::new(
                at("restitution"),
                format!("{} is outside (0, 1]", Num(m.restitution)),
                "give a coefficient of restitution between 0 (exclusive) and 1, e.g. 0.4",
            ));
        }
        for (field, v) in [
            ("friction", m.friction),
            ("wall_friction", m.wall_friction),
            ("rolling_friction", m.rolling_friction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SceneError::new(
                    at(field),
                    format!("{} must be zero or positive", Num(v)),
                    "give a friction coefficient, e.g. 0.3",
                ));
            }
        }
        match m.stiffness {
            Stiffness::Normal(k) => positive(
                &at("stiffness"),
                k,
                "give Normal(K_n) in N/m, e.g. Normal(3.2e5)",
            )?,
            Stiffness::ContactTime(t) => positive(
                &at("stiffness"),
                t,
                "give ContactTime(t_c) in s, e.g. ContactTime(1e-4)",
            )?,
        }
        if let Some(kw) = m.wall_stiffness {
            if !matches!(m.stiffness, Stiffness::Normal(_)) {
                return Err(SceneError::new(
                    at("wall_stiffness"),
                    "is given with ContactTime stiffness",
                    "use Normal(K_n) stiffness with a wall_stiffness, or leave wall_stiffness out",
                ));
            }
            positive(
                &at("wall_stiffness"),
                kw,
                "give K_n against walls in N/m, e.g. 4.466e4, or leave it out",
            )?;
        }
        if scene.materials[..i].iter().any(|o| o.name == m.name) {
            return Err(SceneError::new(
                at("name"),
                "is used twice",
                "give each material its own name",
            ));
        }
    }
    MaterialTable::with_normal(scene.materials.clone(), scene.contact.normal)
        .map_err(|e| SceneError::new("materials", e.0, "see docs/PHYSICS.md, Coefficients"))
}
