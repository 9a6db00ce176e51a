//! The `Backend` trait: the one interface every backend (CPU reference, GPU)
//! implements and every tool drives. Query types live here so that backends
//! depend on dem-core and never on each other.

use crate::error::{MachineError, RunError, RunWarning, SceneError, StartError};
pub use crate::model::guards::energy_scale;
use crate::model::{Model, ParticleInit};
use crate::wall_loads::WallLoads;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Which per-particle arrays a query reads back (a GPU backend copies only these).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Fields {
    pub positions: bool,
    pub velocities: bool,
    pub angular_velocities: bool,
    pub orientations: bool,
    pub forces: bool,
    pub torques: bool,
    /// Each particle's contact count at the last force evaluation
    /// (`State::contact_counts`; the CPU backend finds the contacts again
    /// when asked, about the cost of one force pass).
    pub contacts: bool,
    /// What each wall takes from the particles at the last force evaluation
    /// (`State::wall_loads`): recorded only when the scene asks
    /// (`output.wall_loads`), empty otherwise.
    pub wall_loads: bool,
    /// Every contact's force at the last force evaluation
    /// (`State::contact_forces`): recorded only when the scene asks for
    /// coarse-grained fields (`output.fields`), and not part of `ALL`.
    pub contact_forces: bool,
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
        contacts: false,
        wall_loads: false,
        contact_forces: false,
    };
    /// Every array but the contact list.
    pub const ALL: Fields = Fields {
        positions: true,
        velocities: true,
        angular_velocities: true,
        orientations: true,
        forces: true,
        torques: true,
        contacts: true,
        wall_loads: true,
        contact_forces: false,
    };
    /// What a saved state needs to restart a run.
    pub const MOTION: Fields = Fields {
        positions: true,
        velocities: true,
        angular_velocities: true,
        orientations: true,
        forces: false,
        torques: false,
        contacts: false,
        wall_loads: false,
        contact_forces: false,
    };
}

/// Scalars that every query returns.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// The deepest overlap of any contact since the run started (a saved state
    /// restarts it), as a fraction of the smaller radius: the figure the seed
    /// paper keeps under 5 %.
    pub peak_overlap: f64,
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
    /// The contacts each particle is in at the last force evaluation: its
    /// particle contacts (a pair counts at both of its particles) plus its
    /// wall contacts (after the mesh de-duplication), so the sum over the
    /// particles is twice the pair contacts plus the wall contacts.
    pub contact_counts: Vec<u32>,
    /// Each wall's load, and each touched element's, at the last force
    /// evaluation (`crate::wall_loads`); empty unless asked for and recorded.
    pub wall_loads: WallLoads,
    /// Every contact's force at the last force evaluation; empty unless
    /// asked for, and `recorded: false` where the backend keeps none.
    pub contact_forces: ContactForces,
}

/// The contacts of the last force evaluation, for coarse graining
/// (`Fields::contact_forces`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactForces {
    /// Whether the backend recorded them: the CPU backend does when the
    /// scene asks for fields (`output.fields`); the GPU backend does not.
    pub recorded: bool,
    /// Each touching pair once, in the order of `a`'s id: the ids (`a < b`)
    /// and the force on `a`, N.
    pub pairs: Vec<PairForce>,
    /// Each wall contact, in the order of the particles' ids: the particle's
    /// id and what the wall does to it.
    pub walls: Vec<(u32, crate::wall_loads::WallHit)>,
}

/// One pair's contact force.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairForce {
    pub a: u32,
    pub b: u32,
    /// On `a`, N (on `b` it is the opposite).
    pub force_on_a: [f64; 3],
}

/// One particle taken out by a sink.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// The motion read by `query(Fields::MOTION)` of a run of the same model
    /// (which must still hold its particles: their sizes and materials come
    /// from it), on any backend. Tangential spring history is not part of a
    /// `State` and starts at zero; the discharge log starts empty. To continue
    /// a run exactly, use `Saved`.
    Motion(&'a Model, &'a State),
    /// A run saved by [`Backend::save`] of the same kind of backend (and the
    /// same settings, such as the CPU's skin), with the model it ran (which
    /// must still hold its particles, as for `Motion`): the run continues to
    /// the same bits as if it had never stopped.
    Saved(&'a Model, &'a Saved),
}

/// Everything a backend needs to continue a run to the same bits: motion,
/// tangential springs, the discharge log, the guards' and checks' memory, in
/// the backend's own layout and real type. `Backend::save` makes it; a
/// checkpoint file (`checkpoint`) carries it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Saved {
    /// Which backend and real type wrote it (`Backend::kind`); only the same
    /// kind can continue it.
    pub kind: String,
    pub summary: Summary,
    pub discharges: Vec<Discharge>,
    pub warnings: Vec<RunWarning>,
    /// The backend's own record of its state, encoded by the backend.
    pub exact: Vec<u8>,
}

impl Saved {
    /// A saved run of the backend `kind` now at `summary`, its own record
    /// encoded (postcard: floats as their exact bytes).
    pub fn new(
        kind: &str,
        summary: Summary,
        discharges: Vec<Discharge>,
        warnings: Vec<RunWarning>,
        record: &impl serde::Serialize,
    ) -> Result<Saved, MachineError> {
        let exact = postcard::to_stdvec(record).map_err(|e| MachineError {
            resource: "memory for the saved state".into(),
            problem: format!("the state cannot be encoded: {e}"),
            fix: "free memory and save again".into(),
        })?;
        Ok(Saved {
            kind: kind.into(),
            summary,
            discharges,
            warnings,
            exact,
        })
    }

    /// The backend's record, for a backend of `kind`: refused if another kind
    /// saved it or it does not decode.
    pub fn record<T: serde::de::DeserializeOwned>(&self, kind: &str) -> Result<T, SceneError> {
        if self.kind != kind {
            return Err(self.wrong_kind(kind));
        }
        postcard::from_bytes(&self.exact).map_err(|e| self.unreadable(e))
    }

    /// The error for a saved run that `kind` cannot continue.
    pub fn wrong_kind(&self, kind: &str) -> SceneError {
        SceneError::new(
            "saved run",
            format!("was saved by the {} backend; this is {kind}", self.kind),
            format!(
                "resume it on the {} backend (a run continues to the same bits only where it ran), \
                 or start this backend from its motion with Start::Motion",
                self.kind
            ),
        )
    }

    /// The error for a record this backend cannot decode (a damaged one).
    pub fn unreadable(&self, why: impl std::fmt::Display) -> SceneError {
        SceneError::new(
            "saved run",
            format!("the {} backend's record cannot be read: {why}", self.kind),
            "resume from an undamaged checkpoint (the one before it is kept)",
        )
    }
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
    /// Starts again from a scene, a motion or a saved run.
    fn reset(&mut self, start: Start<'_>) -> Result<(), StartError>;
    /// Which backend and real type this is, as `Saved::kind` records it:
    /// "cpu-f64", "cpu-f32", "gpu-f32".
    fn kind(&self) -> String;
    /// The whole state of the run, for `reset(Start::Saved)` to continue it
    /// to the same bits.
    fn save(&self) -> Result<Saved, MachineError>;
    /// Seconds spent in each stage of the step so far, for profiling.
    fn stage_times(&self) -> StageTimes {
        StageTimes::default()
    }
    /// The guards that tripped in a run told to go on (`limits.on_breach:
    /// Warn`), each kind once, in the order they first tripped.
    fn warnings(&self) -> Vec<RunWarning> {
        Vec::new()
    }
}

/// How often, in steps, a backend checks that mechanical energy has not grown
/// (an O(N) sum, too dear for every step).
pub const ENERGY_CHECK_EVERY: u64 = 200;

/// The energy check of every backend at step `step`: mechanical energy
/// `energy` may rise above `ceiling` (the start's, less what sinks took out)
/// by at most `limits.max_energy_growth` times the scene's energy `scale`.
pub fn check_energy(
    energy: f64,
    ceiling: f64,
    scale: f64,
    model: &Model,
    step: u64,
) -> Result<(), RunError> {
    let rise = energy - ceiling;
    // Moving walls work on the particles (a drum lifts its charge, a plate
    // shakes it): the bound does not hold, and a non-finite energy stops the
    // run anyway (docs/PHYSICS.md, "Moving walls").
    let bounded = !model.has_moving_walls();
    if rise.is_finite() && (rise <= model.limits.max_energy_growth * scale || !bounded) {
        return Ok(());
    }
    Err(RunError::energy_growth(
        step as f64 * model.time_step,
        step,
        rise,
        scale,
        model.time_step,
    ))
}

/// Seconds spent in each stage of the step, the stages of every backend's
/// step loop (docs/ARCHITECTURE.md). Wall-contact forces are gathered in the
/// force pass, so their time is in `forces`. Time a backend cannot put on one
/// stage (a GPU without timestamp queries) is in `unattributed`.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageTimes {
    pub integrate: f64,
    pub sinks: f64,
    pub neighbours: f64,
    pub forces: f64,
    pub checks: f64,
    pub unattributed: f64,
}

impl StageTimes {
    /// The stages by name, in step order.
    pub fn named(&self) -> [(&'static str, f64); 6] {
        [
            ("integrate", self.integrate),
            ("sinks", self.sinks),
            ("neighbours", self.neighbours),
            ("forces", self.forces),
            ("checks", self.checks),
            ("unattributed", self.unattributed),
        ]
    }

    /// The sum of two, stage by stage (a resumed run's and its earlier part's).
    pub fn plus(&self, earlier: &StageTimes) -> StageTimes {
        StageTimes {
            integrate: self.integrate + earlier.integrate,
            sinks: self.sinks + earlier.sinks,
            neighbours: self.neighbours + earlier.neighbours,
            forces: self.forces + earlier.forces,
            checks: self.checks + earlier.checks,
            unattributed: self.unattributed + earlier.unattributed,
        }
    }

    /// The time spent since `earlier`, stage by stage.
    pub fn since(&self, earlier: &StageTimes) -> StageTimes {
        StageTimes {
            integrate: self.integrate - earlier.integrate,
            sinks: self.sinks - earlier.sinks,
            neighbours: self.neighbours - earlier.neighbours,
            forces: self.forces - earlier.forces,
            checks: self.checks - earlier.checks,
            unattributed: self.unattributed - earlier.unattributed,
        }
    }

    /// The stages that took any time, for a report line: "integrate 1.2 s, ...".
    pub fn report(&self, unit: impl Fn(f64) -> String) -> String {
        self.named()
            .iter()
            .filter(|(_, t)| *t > 0.0)
            .map(|(name, t)| format!("{name} {}", unit(*t)))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The particles of a saved state of `model`, checked, as the model's
/// particles with the state's motion, in the state's order; and the step the
/// state was saved at. Every backend restarts from this.
pub fn restore(model: &Model, s: &State) -> Result<(Vec<ParticleInit>, u64), SceneError> {
    let n = s.ids.len();
    if [
        s.positions.len(),
        s.velocities.len(),
        s.angular_velocities.len(),
        s.orientations.len(),
    ]
    .iter()
    .any(|&l| l != n)
    {
        return Err(SceneError::new(
            "saved state",
            "lacks positions, velocities, angular velocities or orientations",
            "save it with query(Fields::MOTION)",
        ));
    }
    let mut restored = Vec::with_capacity(n);
    let mut seen = vec![false; model.particle_count()];
    for k in 0..n {
        let id = s.ids[k] as usize;
        let q = s.orientations[k];
        let finite = s.positions[k]
            .iter()
            .chain(&s.velocities[k])
            .chain(&s.angular_velocities[k])
            .chain(&q)
            .all(|c| c.is_finite());
        let q_norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        if !finite || q_norm < 1e-6 {
            return Err(SceneError::new(
                format!("saved state, entry {k} (particle {id})"),
                "has a non-finite value or a zero orientation",
                "restart from a state saved before the run went wrong",
            ));
        }
        if seen.get(id).copied().unwrap_or(false) {
            return Err(SceneError::new(
                format!("saved state, entry {k}"),
                format!("particle id {id} appears twice"),
                "save the state with query(Fields::MOTION) of one run",
            ));
        }
        if let Some(flag) = seen.get_mut(id) {
            *flag = true;
        }
        let Some(base) = model.init_of(id as u32) else {
            return Err(SceneError::new(
                format!("saved state, entry {k}"),
                format!("particle id {id} is not in the scene"),
                "restart with the scene the state was saved from",
            ));
        };
        let mut p = base.clone();
        p.position = Vector3::from(s.positions[k]);
        p.velocity = Vector3::from(s.velocities[k]);
        p.angular_velocity = Vector3::from(s.angular_velocities[k]);
        p.orientation = UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3]));
        restored.push(p);
    }
    let steps = (s.summary.time / model.time_step).round() as u64;
    Ok((restored, steps))
}
