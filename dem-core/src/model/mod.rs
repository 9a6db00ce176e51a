//! The checked, expanded model that backends run: every particle listed,
//! every wall broken into elements, every pair's coefficients known.
//! `Model::load` reads a scene file; every problem it finds is a
//! `SceneError` that names the place and the fix. `build.rs` expands the
//! scene, `checks.rs` checks what the expansion gives, `shapes.rs` resolves
//! the particle shapes.

mod build;
mod checks;
mod containment;
pub mod gate;
pub mod guards;
pub mod limits;
mod plan;
pub mod pour;
mod settings;
pub mod shapes;
pub mod sizes;
mod sources;
pub mod time_step;
pub mod units;
pub mod wall_bands;
pub mod wall_files;

pub use checks::START_OVERLAP_TOLERANCE;
pub use gate::{Gate, GateChoice};
pub use guards::Guards;
pub use limits::LoadOptions;
pub use plan::{plan, rotation_matters, Choice};
pub use time_step::{TimeStepReport, MIN_STEPS_PER_CONTACT};

use crate::error::SceneError;
use crate::physics::geometry::WallElement;
use crate::physics::integrator::Integrator;
use crate::physics::material::MaterialTable;
use crate::physics::shape::ParticleShape;
use crate::physics::wall_motion::{WallMotion, WallPose};
use crate::scene::{ContactModel, Limits, Output, Scene, Sink};
use nalgebra::{UnitQuaternion, Vector3};
use std::path::Path;

/// One particle at the start of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleInit {
    pub id: u32,
    /// Index into `Model::shapes`.
    pub shape: u32,
    pub material: usize,
    pub mass: f64,
    /// Principal moments of inertia about the centroid, kg m^2 (body frame).
    pub inertia: Vector3<f64>,
    /// Bounding radius of the shape, m.
    pub radius: f64,
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub angular_velocity: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
}

/// A particle a `Pour` brings in during the run: it enters at the start of
/// step `step` (the first step at or after its batch's `time`), unless its
/// place is still taken then; it then waits, and those after it with it
/// (docs/DESIGN.md, "Pouring").
#[derive(Clone, Debug, PartialEq)]
pub struct Poured {
    pub step: u64,
    /// s.
    pub time: f64,
    /// Its ids follow those of `Model::particles`, in the order of entry.
    pub particle: ParticleInit,
}

/// A wall as elements the contact code can test.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelWall {
    pub name: String,
    /// In the wall's own frame (its place at t = 0).
    pub elements: Vec<WallElement<f64>>,
    pub removed_at: Option<f64>,
    /// Index into `Model::materials`; `None`: the particles' wall coefficients.
    pub material: Option<usize>,
    pub motion: Option<WallMotion>,
}

impl ModelWall {
    /// The wall's pose at time `t`; `None` for a fixed wall (no transform).
    pub fn pose_at(&self, t: f64) -> Option<WallPose<f64>> {
        self.motion.map(|m| m.pose_at(t))
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    /// The file the scene came from (for messages).
    pub source: String,
    pub gravity: Vector3<f64>,
    /// The step the run takes, s: the scene's, or chosen (`time_step_report`).
    pub time_step: f64,
    pub integrator: Integrator,
    /// What the step rests on; `None` for a scene without particles.
    pub time_step_report: Option<TimeStepReport>,
    /// What a user should know before the run (a borderline time step):
    /// printed at the start and kept in summary.json by `dem-validate run`.
    pub warnings: Vec<String>,
    pub end_time: f64,
    pub output: Output,
    pub materials: MaterialTable,
    pub contact: ContactModel,
    /// The distinct particle shapes; particles refer to them by index.
    pub shapes: Vec<ParticleShape>,
    pub particles: Vec<ParticleInit>,
    /// The particles poured in during the run, in order of entry (empty
    /// without a `Pour` source; a backend keeps them until they enter).
    pub pour: Vec<Poured>,
    pub walls: Vec<ModelWall>,
    pub sinks: Vec<Sink>,
    pub limits: Limits,
    /// The run-time guards' bounds (domain, speed), from `limits` and the start.
    pub guards: Guards,
    /// The gate, if a wall is removed (`gate.rs`): the hopper's, the one the
    /// scene names, or the earliest removed wall.
    pub gate: Option<Gate>,
    /// The wall whose load is banded by height (`output.wall_loads.pressure`).
    pub wall_bands: Option<wall_bands::Bands>,
    /// When the run may end early because nothing moves (`ending.rs`).
    pub end_when_still: Option<StillRule>,
}

/// The scene's `end_when_still`, resolved: nothing moves once every particle
/// is slower than `speed` for `duration`, counted from `after` (the last wall
/// removal: until then something is still to happen).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StillRule {
    /// m/s.
    pub speed: f64,
    /// s.
    pub duration: f64,
    /// s.
    pub after: f64,
}

impl Model {
    /// Reads and checks a scene file (shape files must lie in its folder
    /// unless `DEM_ALLOW_OUTSIDE_PATHS=1`: [`LoadOptions::from_env`]).
    pub fn load(path: &Path) -> Result<Model, SceneError> {
        Self::load_with(path, &LoadOptions::from_env())
    }

    /// Reads and checks a scene file under `options`. The file must be a
    /// regular file of at most `limits::MAX_FILE_BYTES`, checked before it is read.
    pub fn load_with(path: &Path, options: &LoadOptions) -> Result<Model, SceneError> {
        let file = path.display().to_string();
        limits::check_regular_file(path, "scene file")
            .map_err(|(problem, fix)| SceneError::new("the file", problem, fix).in_file(&file))?;
        let text = std::fs::read_to_string(path).map_err(|e| {
            SceneError::new(
                "the file",
                format!("cannot be read as text: {e}"),
                "check the path and permissions, and that it is a UTF-8 text file",
            )
            .in_file(&file)
        })?;
        Self::parse_with(&text, &file, options)
    }

    /// Parses and checks scene text; `file` names it in messages (and its
    /// folder is where shape files are found).
    pub fn parse(text: &str, file: &str) -> Result<Model, SceneError> {
        Self::parse_with(text, file, &LoadOptions::from_env())
    }

    /// [`Model::parse`] under `options`.
    pub fn parse_with(text: &str, file: &str, options: &LoadOptions) -> Result<Model, SceneError> {
        let scene = Scene::from_ron(text, file)?;
        Self::from_scene_with(&scene, file, options)
    }

    pub fn from_scene(scene: &Scene, file: &str) -> Result<Model, SceneError> {
        Self::from_scene_with(scene, file, &LoadOptions::from_env())
    }

    /// [`Model::from_scene`] under `options`.
    pub fn from_scene_with(
        scene: &Scene,
        file: &str,
        options: &LoadOptions,
    ) -> Result<Model, SceneError> {
        build::build(scene, file, options).map_err(|e| e.in_file(file))
    }

    /// Everything but the particle list: what a backend keeps (the particles
    /// live in the backend's own layout, and a million of them in both forms
    /// would double the memory).
    pub fn without_particles(&self) -> Model {
        Model {
            name: self.name.clone(),
            source: self.source.clone(),
            gravity: self.gravity,
            time_step: self.time_step,
            integrator: self.integrator,
            time_step_report: self.time_step_report.clone(),
            warnings: self.warnings.clone(),
            end_time: self.end_time,
            output: self.output.clone(),
            materials: self.materials.clone(),
            contact: self.contact.clone(),
            shapes: self.shapes.clone(),
            particles: Vec::new(),
            pour: self.pour.clone(),
            walls: self.walls.clone(),
            sinks: self.sinks.clone(),
            limits: self.limits.clone(),
            guards: self.guards.clone(),
            gate: self.gate.clone(),
            wall_bands: self.wall_bands.clone(),
            end_when_still: self.end_when_still,
        }
    }

    /// When the gate opens, s, if there is one.
    pub fn gate_open_time(&self) -> Option<f64> {
        self.gate.as_ref().map(|g| g.time)
    }

    /// Total mass of all particles, those poured in later included, kg.
    pub fn total_mass(&self) -> f64 {
        self.all_particles().map(|p| p.mass).sum()
    }

    /// Largest bounding radius of any particle (poured ones included), m.
    pub fn max_radius(&self) -> f64 {
        self.all_particles().map(|p| p.radius).fold(0.0, f64::max)
    }

    /// The voxel of an f32 position (dem-core `position`): the largest power
    /// of two not above twice the smallest bounding diameter of any particle's
    /// shape, m. From the shapes, not the particles, so that a model without
    /// its particles (a backend's own copy, a resumed run's) has the voxel of
    /// the run.
    pub fn voxel_size(&self) -> f64 {
        let smallest = self
            .shapes
            .iter()
            .map(|s| s.bounding_radius())
            .fold(f64::INFINITY, f64::min);
        crate::position::voxel_size(2.0 * smallest)
    }

    /// The particles there at the start, then those poured in, in id order.
    pub fn all_particles(&self) -> impl Iterator<Item = &ParticleInit> {
        self.particles
            .iter()
            .chain(self.pour.iter().map(|p| &p.particle))
    }

    /// Every particle the run will have had: those at the start and those poured in.
    pub fn particle_count(&self) -> usize {
        self.particles.len() + self.pour.len()
    }

    /// The particle of id `id`, there at the start or poured in.
    pub fn init_of(&self, id: u32) -> Option<&ParticleInit> {
        let i = id as usize;
        match i.checked_sub(self.particles.len()) {
            None => self.particles.get(i),
            Some(j) => self.pour.get(j).map(|p| &p.particle),
        }
    }

    /// When the last poured particle is due, s.
    pub fn last_pour_time(&self) -> Option<f64> {
        self.pour.last().map(|p| p.time)
    }

    /// The shape of particle `p`.
    pub fn shape_of(&self, p: &ParticleInit) -> &ParticleShape {
        &self.shapes[p.shape as usize]
    }

    /// Whether any wall moves: the energy bound is then off (the walls work
    /// on the particles: docs/PHYSICS.md, "Moving walls").
    pub fn has_moving_walls(&self) -> bool {
        self.walls.iter().any(|w| w.motion.is_some())
    }

    /// Whether any particle is a polyhedron.
    pub fn has_polyhedra(&self) -> bool {
        self.shapes.iter().any(|s| s.polyhedron().is_some())
    }
}
