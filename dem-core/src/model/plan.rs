//! The model a scene compiles into, said in words: which shape paths, laws
//! and options run, and why each (the scene asked for it, or nothing in the
//! scene needs more). A run prints this at its start (`dem-validate run`);
//! every choice that is "off" costs nothing in the step.

use super::GateChoice;
use super::Model;
use crate::physics::contact_law::{NormalModel, TangentialModel};
use crate::physics::integrator::Integrator;
use crate::physics::shape::ParticleShape;
use crate::scene::PolyhedronContact;
use std::fmt;

/// One choice of the model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Choice {
    /// What is chosen: "shapes", "normal force", ...
    pub what: &'static str,
    pub chosen: String,
    pub why: String,
}

impl fmt::Display for Choice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:<20} {} ({})", self.what, self.chosen, self.why)
    }
}

/// The choices of `model` (with its particles), in step order.
pub fn plan(model: &Model) -> Vec<Choice> {
    let mut out = vec![shapes(model)];
    out.extend(laws(model));
    out.extend(walls(model));
    out.extend(flows(model));
    out.push(end(model));
    out
}

fn choice(what: &'static str, chosen: String, why: &str) -> Choice {
    Choice {
        what,
        chosen,
        why: why.to_string(),
    }
}

/// The contact laws, the rotation and the integrator.
fn laws(model: &Model) -> Vec<Choice> {
    let mut out = Vec::new();
    out.push(match model.contact.normal {
        NormalModel::Linear => choice(
            "normal force",
            "linear spring-dashpot".into(),
            "the default; the dashpot may pull at the end of a contact",
        ),
        NormalModel::ClampedLinear => choice(
            "normal force",
            "clamped linear spring-dashpot (F_N >= 0)".into(),
            "the scene asks for it; damping corrected to keep e",
        ),
    });
    out.push(match model.contact.tangential {
        TangentialModel::StickSlip => choice(
            "tangential force",
            "Coulomb stick-slip".into(),
            "the default; no history: nothing is stored per contact",
        ),
        TangentialModel::CundallStrack { .. } => choice(
            "tangential force",
            "Cundall-Strack spring".into(),
            "the scene asks for it; one spring is kept per contact",
        ),
    });
    let rolling = model.contact.rolling_resistance
        && model
            .materials
            .materials
            .iter()
            .any(|m| m.rolling_friction > 0.0);
    out.push(if rolling {
        choice(
            "rolling resistance",
            "on".into(),
            "the scene turns it on and a material has rolling_friction > 0",
        )
    } else if model.contact.rolling_resistance {
        choice(
            "rolling resistance",
            "off".into(),
            "turned on, but every rolling_friction is 0",
        )
    } else {
        choice(
            "rolling resistance",
            "off".into(),
            "the scene leaves it off",
        )
    });
    out.push(if rotation_matters(model) {
        choice(
            "rotation",
            "integrated".into(),
            "friction, rolling resistance or a polyhedron can exert a torque",
        )
    } else {
        choice(
            "rotation",
            "no torque".into(),
            "frictionless spheres: no contact can turn a particle",
        )
    });
    out.push(match model.integrator {
        Integrator::VelocityVerlet => choice(
            "integrator",
            "velocity Verlet".into(),
            "the default: positions and velocities at the same instant",
        ),
        Integrator::SymplecticEuler => choice(
            "integrator",
            "symplectic Euler".into(),
            "the scene asks for it; velocities half a step behind",
        ),
    });
    out
}

/// The walls, and the gate the discharge figures count from.
fn walls(model: &Model) -> Vec<Choice> {
    let mut out = Vec::new();
    let gates: Vec<String> = model
        .walls
        .iter()
        .filter_map(|w| {
            w.removed_at
                .map(|t| format!("{} at {} s", w.name, crate::error::Secs(t)))
        })
        .collect();
    let elements: usize = model.walls.iter().map(|w| w.elements.len()).sum();
    out.push(choice(
        "walls",
        format!("{} walls, {elements} elements", model.walls.len()),
        &if gates.is_empty() {
            "as the scene gives them".to_string()
        } else {
            format!(
                "removed walls leave the contact search: {}",
                gates.join(", ")
            )
        },
    ));
    if let Some(g) = &model.gate {
        let w = &model.walls[g.wall].name;
        let t = crate::error::Secs(g.time);
        let (chosen, why) = match g.chosen {
            GateChoice::Hopper => (
                format!("the hopper's gate, at {t} s"),
                "hopper.gate_open_time".to_string(),
            ),
            GateChoice::Named => (
                format!("{w} at {t} s"),
                "the scene names it (gate)".to_string(),
            ),
            GateChoice::Earliest => (
                format!("{w} at {t} s"),
                "the earliest removed wall; name another with gate: \"<wall name>\"".to_string(),
            ),
        };
        out.push(choice(
            "gate",
            chosen,
            &format!("{why}: t50, t90, the kinetic energy at the gate and the flow-pattern tags count from it"),
        ));
    }
    out
}

/// What leaves (sinks) and what enters (a pour).
fn flows(model: &Model) -> Vec<Choice> {
    let mut out = Vec::new();
    out.push(choice(
        "sinks",
        format!("{}", model.sinks.len()),
        if model.sinks.is_empty() {
            "the scene has none"
        } else {
            "particles past a sink leave the simulation"
        },
    ));
    if let (Some(first), Some(last)) = (model.pour.first(), model.pour.last()) {
        let mut batches = model.pour.iter().map(|p| p.step).collect::<Vec<_>>();
        batches.dedup();
        let mass: f64 = model.pour.iter().map(|p| p.particle.mass).sum();
        out.push(choice(
            "pour",
            format!(
                "{} particles ({mass:.3e} kg) in {} batches from {} s to {} s",
                model.pour.len(),
                batches.len(),
                crate::error::Secs(first.time),
                crate::error::Secs(last.time)
            ),
            "each enters when due and its place is clear, else waits with those after it",
        ));
    }
    out
}

/// When the run ends.
fn end(model: &Model) -> Choice {
    let still = match &model.end_when_still {
        Some(r) => format!(
            ", or once every particle is slower than {:.2e} m/s for {} s{}",
            r.speed,
            crate::error::Secs(r.duration),
            if r.after > 0.0 {
                format!(" after {} s", crate::error::Secs(r.after))
            } else {
                String::new()
            }
        ),
        None => String::new(),
    };
    choice(
        "end",
        format!("at {} s", crate::error::Secs(model.end_time)),
        &format!("or when every particle has left{still}"),
    )
}

fn shapes(model: &Model) -> Choice {
    let polyhedra = model
        .shapes
        .iter()
        .filter(|s| s.polyhedron().is_some())
        .count();
    let spheres = model.shapes.len() - polyhedra;
    let rule = match model.contact.polyhedra {
        PolyhedronContact::SeparatingAxis => "the separating-axis rule",
        PolyhedronContact::Exact => "parry3d's exact manifolds",
    };
    let (chosen, why) = match (spheres, polyhedra) {
        (_, 0) => (
            match spheres {
                1 => "spheres only (one size)".to_string(),
                n => format!("spheres only ({n} sizes)"),
            },
            "the sphere rule; no polyhedron code runs".to_string(),
        ),
        (0, p) => (
            format!("polyhedra only ({p} shapes)"),
            format!("{rule} for every contact"),
        ),
        (s, p) => (
            format!("{s} sphere sizes and {p} polyhedra"),
            format!("the sphere rule between spheres, {rule} otherwise"),
        ),
    };
    Choice {
        what: "shapes",
        chosen,
        why,
    }
}

/// Whether any contact can exert a torque: friction (against particles or
/// walls), rolling resistance, or a polyhedron (a normal force off its centre).
/// A sphere's normal force always points through its centre.
pub fn rotation_matters(model: &Model) -> bool {
    let polyhedra = model
        .shapes
        .iter()
        .any(|s| !matches!(s, ParticleShape::Sphere { .. }));
    let friction = model
        .materials
        .materials
        .iter()
        .any(|m| m.friction != 0.0 || m.wall_friction != 0.0);
    let rolling = model.contact.rolling_resistance
        && model
            .materials
            .materials
            .iter()
            .any(|m| m.rolling_friction != 0.0);
    polyhedra || friction || rolling
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(extra: &str, material: &str) -> Model {
        let text = format!(
            r#"Scene(name: "t", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1.0,
            materials: [Material(name: "m", density: 1000, restitution: 0.5, {material}
                stiffness: Normal(1e5))],
            particles: [Particle(shape: Sphere(radius: 0.01), material: "m", position: (0, 0, 0.1))],
            walls: [(name: "floor", shape: Plane(point: (0, 0, 0), normal: (0, 0, 1))),
                    (name: "gate", shape: Plane(point: (0, 0, 0.05), normal: (0, 0, 1)), removed_at: Some(0.5))],
            {extra})"#
        );
        Model::parse(&text, "plan test").unwrap()
    }

    fn chosen(plan: &[Choice], what: &str) -> String {
        let c = plan.iter().find(|c| c.what == what).unwrap();
        format!("{} ({})", c.chosen, c.why)
    }

    #[test]
    fn frictionless_spheres_need_no_rotation_and_friction_does() {
        let free = model("", "friction: 0, wall_friction: 0,");
        assert!(!rotation_matters(&free));
        assert!(chosen(&plan(&free), "rotation").starts_with("no torque"));
        let rough = model("", "friction: 0, wall_friction: 0.3,");
        assert!(rotation_matters(&rough));
        // Rolling resistance only matters when turned on with a coefficient.
        let rolling_off = model("", "friction: 0, wall_friction: 0, rolling_friction: 0.1,");
        assert!(!rotation_matters(&rolling_off));
        let rolling_on = model(
            "contact: (rolling_resistance: true)",
            "friction: 0, wall_friction: 0, rolling_friction: 0.1,",
        );
        assert!(rotation_matters(&rolling_on));
        assert_eq!(
            chosen(&plan(&rolling_on), "rolling resistance"),
            "on (the scene turns it on and a material has rolling_friction > 0)"
        );
    }

    #[test]
    fn the_plan_names_the_shape_path_the_laws_the_gates_and_the_end() {
        let m = model("", "friction: 0.3, wall_friction: 0.3,");
        let p = plan(&m);
        assert!(chosen(&p, "shapes").contains("no polyhedron code runs"));
        assert!(chosen(&p, "tangential force").starts_with("Coulomb stick-slip"));
        assert!(
            chosen(&p, "walls").contains("'gate' at 0.5 s"),
            "{}",
            chosen(&p, "walls")
        );
        // g = 9.81, d = 0.02 m: 1 % of sqrt(g d) = 4.43e-3 m/s.
        assert!(
            chosen(&p, "end").contains("4.43e-3 m/s for 0.1 s after 0.5 s"),
            "{}",
            chosen(&p, "end")
        );
        let off = model("end_when_still: None", "friction: 0.3, wall_friction: 0.3,");
        assert_eq!(
            chosen(&plan(&off), "end"),
            "at 1 s (or when every particle has left)"
        );
    }
}
