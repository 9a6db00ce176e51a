//! The gate: the removed wall whose removal starts the discharge. The figures
//! of a discharge (t50, t90, the kinetic energy at the gate, the flow-pattern
//! tags) count from it. The lab hopper's gate is its own; in a scene of its
//! own walls the gate is the wall the scene names (`gate: "name"`), or else
//! the earliest removed wall, and the model's plan says which.

use super::ModelWall;
use crate::error::{Num, SceneError};
use crate::scene::Scene;

/// Which wall is the gate, when it opens, and how it was chosen.
#[derive(Clone, Debug, PartialEq)]
pub struct Gate {
    /// Index into `Model::walls`.
    pub wall: usize,
    /// s.
    pub time: f64,
    pub chosen: GateChoice,
}

/// How the gate was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GateChoice {
    /// The lab hopper's gate (`hopper.gate_open_time`).
    Hopper,
    /// The wall the scene names in `gate`.
    Named,
    /// The earliest removed wall (the scene names none).
    Earliest,
}

/// The scene's gate among the model's walls; `hopper_walls` is how many of
/// them the hopper builder made (they come first, its gate among them).
pub(super) fn gate_of(
    scene: &Scene,
    walls: &[ModelWall],
    hopper_walls: usize,
) -> Result<Option<Gate>, SceneError> {
    let removed = |i: usize| walls[i].removed_at.filter(|&t| t > 0.0);
    if let Some(name) = &scene.gate {
        let own = &scene.walls;
        let Some(k) = own.iter().position(|w| &w.name == name) else {
            return Err(SceneError::new(
                "gate",
                format!("names the wall '{name}', which the scene does not have"),
                format!(
                    "name one of the scene's walls ({}), or leave gate out to take the earliest removed wall",
                    own.iter()
                        .filter(|w| !w.name.is_empty())
                        .map(|w| format!("'{}'", w.name))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        };
        let i = hopper_walls + k;
        let Some(time) = removed(i) else {
            return Err(SceneError::new(
                format!("walls[{k}].removed_at"),
                format!("the gate '{name}' is never removed (it has no removed_at after 0)"),
                "give the time the gate opens, e.g. removed_at: Some(1.2)",
            ));
        };
        if scene.hopper.is_some() {
            return Err(SceneError::new(
                "gate",
                "names a gate of its own in a scene with the lab hopper, which has its gate",
                "leave gate out (the hopper's gate opens at hopper.gate_open_time)",
            ));
        }
        return Ok(Some(Gate {
            wall: i,
            time,
            chosen: GateChoice::Named,
        }));
    }
    if let Some(h) = &scene.hopper {
        let wall = (0..hopper_walls)
            .find(|&i| walls[i].removed_at == Some(h.gate_open_time))
            .expect("the hopper builds a gate");
        return Ok(Some(Gate {
            wall,
            time: h.gate_open_time,
            chosen: GateChoice::Hopper,
        }));
    }
    Ok((0..walls.len())
        .filter_map(|i| removed(i).map(|t| (i, t)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(wall, time)| Gate {
            wall,
            time,
            chosen: GateChoice::Earliest,
        }))
}

/// A warning when the gate opens at or after the run's end (`end_time`, or
/// the command line's end): nothing then flows through it.
pub fn late_gate_warning(
    walls: &[ModelWall],
    gate: Option<&Gate>,
    end: f64,
    end_name: &str,
) -> Option<String> {
    let g = gate?;
    (g.time >= end).then(|| {
        format!(
            "the gate {} opens at {} s, at or after the run's end ({end_name} {} s): nothing will \
             discharge through it; run longer or open it earlier",
            walls[g.wall].name,
            Num(g.time),
            Num(end)
        )
    })
}
