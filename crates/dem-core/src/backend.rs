//! The `Backend` trait: the one interface every backend (CPU reference, GPU)
//! implements and every tool drives. Query types live here so that backends
//! depend on dem-core and never on each other.

use crate::error::{RunError, SceneError};
use crate::model::Model;

/// Which per-particle arrays a query reads back (a GPU backend copies only these).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Fields {
    pub positions: bool,
    pub velocities: bool,
    pub angular_velocities: bool,
    pub orientations: bool,
    pub forces: bool,
    pub torques: bool,
}

impl Fields {
    /// Only the summary.
    pub const NONE: Fields = Fields {
        positions: false,
        velocities: false,
        angular_velocities: false,
        orientations: false,
        forces: false,
        torques: false,
    };
    /// Every array.
    pub const ALL: Fields = Fields {
        positions: true,
        velocities: true,
        angular_velocities: true,
        orientations: true,
        forces: true,
        torques: true,
    };
    /// What a saved state needs to restart a run.
    pub const MOTION: Fields = Fields {
        positions: true,
        velocities: true,
        angular_velocities: true,
        orientations: true,
        forces: false,
        torques: false,
    };
}

/// Scalars that every query returns.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// Simulated time, s.
    pub time: f64,
    pub steps: u64,
    /// Particles still in the simulation.
    pub particles: usize,
    /// Contacts in force at the last force evaluation (pairs counted once,
    /// wall contacts included).
    pub contacts: usize,
    /// Translational plus rotational kinetic energy, J.
    pub kinetic_energy: f64,
    /// Particles removed by sinks so far, and their mass (kg).
    pub discharged_count: usize,
    pub discharged_mass: f64,
}

/// The state of a run as a backend reports it, in f64 whatever the backend
/// computes in. Arrays not asked for are empty; arrays are in the backend's
/// internal order, with `ids` giving each entry's particle id.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct State {
    pub summary: Summary,
    pub ids: Vec<u32>,
    pub positions: Vec<[f64; 3]>,
    pub velocities: Vec<[f64; 3]>,
    pub angular_velocities: Vec<[f64; 3]>,
    /// Unit quaternions (w, x, y, z).
    pub orientations: Vec<[f64; 4]>,
    /// Total force on each particle at the last force evaluation, gravity included, N.
    pub forces: Vec<[f64; 3]>,
    /// Total torque about each particle's centre, N m.
    pub torques: Vec<[f64; 3]>,
}

/// One particle taken out by a sink.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Discharge {
    pub time: f64,
    pub id: u32,
    pub mass: f64,
}

/// Where a reset starts from.
#[derive(Clone, Copy, Debug)]
pub enum Start<'a> {
    /// The model's own initial particles, at t = 0.
    Scene(&'a Model),
    /// A state saved by `query(Fields::MOTION)` of a run of the same model
    /// (which must still hold its particles: their sizes and materials come
    /// from it). Tangential spring history is not part of a `State` and starts
    /// at zero; the discharge log starts empty.
    Saved(&'a Model, &'a State),
}

/// A simulation engine.
///
/// A tool builds a backend from a [`Model`], then alternates `step` and
/// `query`. `step` stops with a [`RunError`] when the numerics run away
/// (overlap beyond the scene's bound, NaN, energy growth); the state then
/// stays as it was at the failing step so that it can still be queried.
pub trait Backend {
    /// Which backend this is, with its settings (for reports).
    fn describe(&self) -> String;
    /// Advances `n` time steps.
    fn step(&mut self, n: u64) -> Result<(), RunError>;
    /// Reads the summary and the arrays asked for.
    fn query(&self, fields: Fields) -> State;
    /// Every particle taken out by a sink so far, in order.
    fn discharges(&self) -> Vec<Discharge>;
    /// Starts again from a scene or a saved state.
    fn reset(&mut self, start: Start<'_>) -> Result<(), SceneError>;
    /// Wall-clock seconds spent in each stage of the step so far, for profiling.
    fn stage_seconds(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
}
