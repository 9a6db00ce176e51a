//! # dem-cpu: the reference backend
//!
//! Runs a [`Model`] on the CPU with rayon, one task per particle, each
//! particle gathering the forces of its own contacts. The result is the same
//! bits for any number of threads. `CpuBackend<f64>` is the accuracy
//! reference; `CpuBackend<f32>` computes what the GPU backend computes.
//!
//! ```
//! use dem_core::{Backend, Fields, Model};
//! use dem_cpu::{CpuBackend, CpuOptions};
//!
//! let scene = r#"Scene(
//!     name: "drop", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 0.2,
//!     materials: [Material(name: "bead", density: 1600, restitution: 0.5,
//!         friction: 0.3, wall_friction: 0.3, stiffness: Normal(3.2e5))],
//!     particles: [Particle(shape: Sphere(radius: 0.004), material: "bead",
//!         position: (0, 0, 0.05))],
//!     walls: [(shape: Plane(point: (0, 0, 0), normal: (0, 0, 1)))],
//! )"#;
//! let model = Model::parse(scene, "example").unwrap();
//! let mut sim = CpuBackend::<f64>::new(&model, CpuOptions::default()).unwrap();
//! sim.step(50_000).unwrap(); // 0.5 s: the bounces have died out
//! let state = sim.query(Fields { positions: true, ..Fields::NONE });
//! let z = state.positions[0][2];
//! assert!((z - 0.004).abs() < 1e-4, "the bead has come to rest on the floor: z = {z}");
//! ```

// The step's stages, in step order (docs/ARCHITECTURE.md); each file has the
// stage's method on `CpuBackend` and what only that stage uses.
mod checks;
mod contact_counts;
mod contact_forces;
mod contact_state;
mod forces;
mod integrate;
mod moving_walls;
mod neighbours;
mod order;
mod pairs_once;
mod pour;
mod sinks;
mod walls;
// The particle record and the scene's polyhedra in the backend's real type.
mod particles;
mod shapes;
// Save and restore of the whole state.
mod saved;

use checks::Deepest;
use contact_state::{Laws, Springs};
use dem_core::backend::{
    energy_scale, restore, Backend, Discharge, Fields, StageTimes, Start, State, Summary,
    ENERGY_CHECK_EVERY,
};
use dem_core::error::{MachineError, RunError, RunWarning, SceneError, StartError};
use dem_core::model::Model;
use dem_core::position::Position;
use dem_core::real::{vec_of, vec_to_f64, Real};
use dem_core::wall_loads::{self, WallHit, WallLoads};
use integrate::GuardBounds;
use nalgebra::Vector3;
use neighbours::NeighbourList;
use pairs_once::PairBuffer;
use particles::Particle;
use shapes::Shapes;
use std::time::Instant;
use walls::Walls;

/// Settings of the CPU backend that do not change the physics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpuOptions {
    /// Worker threads; 0 takes one per core.
    pub threads: usize,
    /// Verlet skin as a fraction of the largest particle diameter.
    pub skin: f64,
    /// Evaluate each pair once into a buffer (about 90 bytes per listed pair:
    /// 3 times the memory) instead of from both sides; the same results to the
    /// bit. Stick-slip scenes only: a Cundall-Strack scene ignores it. `None`
    /// chooses: on when the scene has polyhedra or at most `PAIRS_ONCE_UP_TO`
    /// particles (1.5 to 1.8 times faster, docs/BENCHMARKS.md), off above, where
    /// memory comes first (about 250 bytes per sphere instead of 740).
    pub pairs_once: Option<bool>,
}

impl Default for CpuOptions {
    fn default() -> Self {
        Self {
            threads: 0,
            skin: DEFAULT_SKIN,
            pairs_once: None,
        }
    }
}

/// Skin chosen by measurement (docs/BENCHMARKS.md, "Broad phase").
pub const DEFAULT_SKIN: f64 = 0.1;

/// Sphere scenes of up to this many particles evaluate each pair once by
/// default: its buffer (about 0.5 kB per sphere) is then at most half a
/// gigabyte; larger runs keep the gather's 250 bytes per sphere.
pub const PAIRS_ONCE_UP_TO: usize = 1_000_000;

pub struct CpuBackend<R: Real = f64> {
    model: Model,
    options: CpuOptions,
    pool: std::sync::Arc<rayon::ThreadPool>,
    laws: Laws<R>,
    shapes: Shapes<R>,
    walls: Walls<R>,
    particles: Vec<Particle<R>>,
    force: Vec<Vector3<R>>,
    torque: Vec<Vector3<R>>,
    springs: Option<Vec<Springs<R>>>,
    lists: NeighbourList<R>,
    /// Present in pair-once mode.
    pairs: Option<PairBuffer<R>>,
    steps: u64,
    contacts: usize,
    deepest: Deepest,
    /// The largest `deepest.ratio` since the start.
    peak_overlap: f64,
    discharges: Vec<Discharge>,
    /// Mechanical energy may not rise above this (J); lowered as sinks take energy out.
    energy_ceiling: f64,
    energy_scale: f64,
    guard_bounds: GuardBounds<R>,
    /// The next of the model's poured particles to enter (those before it have).
    pour_next: usize,
    /// The largest bounding radius of any particle the run will have, m.
    max_radius: f64,
    /// The voxel of f32 positions (dem-core `position`; unused in f64), m.
    voxel: R,
    /// Guards that tripped in a run told to go on, once per kind.
    warnings: Vec<RunWarning>,
    times: StageTimes,
    /// Each particle's wall contacts at the last force evaluation, in the
    /// particles' order, when the scene asks for wall loads (forces.rs).
    wall_hits: Option<Vec<Vec<WallHit>>>,
    /// Each particle's pair contacts where it is body a (the partner's index
    /// and the force on it), when the scene asks for fields and the gather
    /// runs (pair-once mode keeps them in its buffer): forces.rs.
    pair_hits: Option<contact_state::PairHits<R>>,
}

impl<R: Real> CpuBackend<R> {
    /// A backend over a copy of the model's particles.
    pub fn new(model: &Model, options: CpuOptions) -> Result<Self, StartError> {
        let mut backend = Self::without_particles(
            model,
            options,
            model.max_radius(),
            model.particle_count(),
            model.voxel_size(),
        )?;
        backend.reset(Start::Scene(model))?;
        Ok(backend)
    }

    /// A backend that takes the model's particles instead of copying them: the
    /// list is converted from its end in chunks, each chunk's memory released as
    /// it goes, so that a large run never holds both forms of its particles
    /// (docs/BENCHMARKS.md, "Memory per sphere"). A later `reset` needs a model
    /// that still has its particles (`model()` of this backend has none).
    pub fn from_model(mut model: Model, options: CpuOptions) -> Result<Self, StartError> {
        let (max_radius, voxel) = (model.max_radius(), model.voxel_size());
        let mut inits = std::mem::take(&mut model.particles);
        let count = inits.len() + model.pour.len();
        let mut backend = Self::without_particles(&model, options, max_radius, count, voxel)?;
        let mut particles = Vec::with_capacity(inits.len());
        const CHUNK: usize = 1 << 16;
        let shapes = &backend.shapes;
        let voxel = backend.voxel.to_f64();
        while !inits.is_empty() {
            let from = inits.len().saturating_sub(CHUNK);
            particles.extend(
                inits[from..]
                    .iter()
                    .rev()
                    .map(|p| Particle::from_init(p, shapes, voxel)),
            );
            inits.truncate(from);
            inits.shrink_to_fit();
        }
        particles.reverse();
        backend.set_particles(particles, 0);
        Ok(backend)
    }

    /// `max_radius` sizes the Verlet skin, `count` chooses the force pass and
    /// `voxel` is the voxel of f32 positions (the model may no longer hold its
    /// particles).
    fn without_particles(
        model: &Model,
        options: CpuOptions,
        max_radius: f64,
        count: usize,
        voxel: f64,
    ) -> Result<Self, StartError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(options.threads)
            .build()
            .map(std::sync::Arc::new)
            .map_err(|e| {
                StartError::Machine(MachineError {
                    resource: format!("a pool of {} threads", options.threads),
                    problem: format!("cannot be started: {e}"),
                    fix: "ask for fewer threads (CpuOptions::threads; 0 takes one per core)".into(),
                })
            })?;
        if model.materials.len() > u16::MAX as usize {
            return Err(StartError::Scene(SceneError::new(
                "materials",
                format!(
                    "{} materials; the CPU backend takes at most {}",
                    model.materials.len(),
                    u16::MAX
                ),
                "use fewer materials",
            )));
        }
        let gravity = vec_of(model.gravity.into());
        let mut laws = Laws::new(
            &model.materials,
            model.contact.tangential,
            model.contact.rolling_resistance,
            model.time_step,
            gravity,
        );
        laws.torque_free = !dem_core::model::rotation_matters(model);
        if !(options.skin.is_finite() && options.skin >= 0.0) {
            return Err(StartError::Scene(SceneError::new(
                "CpuOptions::skin",
                format!("{} is not a fraction of the diameter", options.skin),
                "give a skin of zero or more, e.g. 0.1",
            )));
        }
        let skin = R::of(options.skin * 2.0 * max_radius);
        let pairs = (options
            .pairs_once
            .unwrap_or(model.has_polyhedra() || count <= PAIRS_ONCE_UP_TO)
            && !model.contact.tangential.has_history())
        .then(PairBuffer::default);
        Ok(Self {
            model: model.without_particles(),
            options,
            pool,
            laws,
            shapes: Shapes::new(&model.shapes, model.contact.polyhedra)?,
            walls: Walls::new(
                &model.walls,
                max_radius * (1.0 + 2.0 * options.skin),
                model.output.wall_loads.is_some() || model.output.fields.is_some(),
                voxel,
            ),
            particles: Vec::new(),
            force: Vec::new(),
            torque: Vec::new(),
            springs: None,
            lists: NeighbourList::new(skin),
            pair_hits: (model.output.fields.is_some() && pairs.is_none()).then(Vec::new),
            pairs,
            steps: 0,
            contacts: 0,
            deepest: Deepest::NONE,
            peak_overlap: 0.0,
            discharges: Vec::new(),
            energy_ceiling: 0.0,
            energy_scale: 0.0,
            guard_bounds: GuardBounds::of(model),
            pour_next: 0,
            max_radius,
            voxel: R::of(voxel),
            warnings: Vec::new(),
            times: StageTimes::default(),
            wall_hits: (model.output.wall_loads.is_some() || model.output.fields.is_some())
                .then(Vec::new),
        })
    }

    pub fn time(&self) -> f64 {
        self.steps as f64 * self.model.time_step
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Neighbour-list rebuilds so far.
    pub fn list_builds(&self) -> u64 {
        self.lists.builds
    }

    /// Bytes of particle state, lists and springs held now (for the memory report).
    pub fn state_bytes(&self) -> usize {
        let n = self.particles.len();
        n * (std::mem::size_of::<Particle<R>>() + 2 * std::mem::size_of::<Vector3<R>>())
            + self.lists.bytes()
            + self.pairs.as_ref().map_or(0, |p| p.bytes())
            + self.springs.as_ref().map_or(0, |s| {
                s.iter()
                    .map(|v| 24 + v.capacity() * std::mem::size_of::<(u64, Vector3<R>)>())
                    .sum()
            })
    }

    fn set_particles(&mut self, particles: Vec<Particle<R>>, steps: u64) {
        let n = particles.len();
        self.particles = particles;
        self.force = vec![Vector3::zeros(); n];
        self.torque = vec![Vector3::zeros(); n];
        self.springs = self.laws.has_springs().then(|| vec![Vec::new(); n]);
        self.steps = steps;
        self.discharges.clear();
        self.warnings.clear();
        self.times = StageTimes::default();
        self.lists.builds = 0;
        self.rebuild_lists();
        self.compute_forces();
        self.peak_overlap = self.deepest.ratio;
        // A run resumed from a motion alone is taken to have let its pour in on time.
        self.pour_next = self.model.pour.partition_point(|p| p.step < steps);
        let g = self.model.gravity.norm();
        // The scale of the energies the run will hold: the poured particles' too.
        let poured: Vec<Particle<R>> = self.model.pour[self.pour_next..]
            .iter()
            .map(|p| Particle::from_init(&p.particle, &self.shapes, self.voxel.to_f64()))
            .collect();
        self.energy_scale = energy_scale(
            g,
            self.particles.iter().chain(&poured).map(|p| {
                (
                    p.mass.to_f64(),
                    self.potential_energy(p),
                    p.kinetic_energy(&self.shapes),
                    p.radius.to_f64(),
                )
            }),
        );
        self.energy_ceiling = self.mechanical_energy();
    }

    /// One step (velocity Verlet or symplectic Euler): the step loop, stage by stage.
    fn step_once(&mut self) -> Result<(), RunError> {
        let (before, after) = self.model.integrator.kick_fractions();
        let t0 = Instant::now();
        if !self.model.pour.is_empty() {
            // Entering particles make the lists stale (built for fewer).
            self.pour_due();
        }
        // The first kick uses forces already checked finite (Verlet: the second
        // kick's check); symplectic Euler's drift check catches a non-finite one.
        let drifted = self.kick_drift(before);
        self.steps += 1;
        let t1 = Instant::now();
        self.times.integrate += (t1 - t0).as_secs_f64();
        if drifted.non_finite != u32::MAX {
            return Err(self.non_finite(drifted.non_finite));
        }
        let removed = self.apply_sinks();
        let t2 = Instant::now();
        self.times.sinks += (t2 - t1).as_secs_f64();
        if removed || drifted.stale || self.walls_moved_beyond_skin() {
            self.rebuild_lists();
        }
        let t3 = Instant::now();
        self.times.neighbours += (t3 - t2).as_secs_f64();
        self.compute_forces();
        let t4 = Instant::now();
        self.times.forces += (t4 - t3).as_secs_f64();
        // Symplectic Euler has no kick after the forces: the pass only checks.
        let breaches = self.kick(after);
        self.times.integrate += t4.elapsed().as_secs_f64();
        if breaches.non_finite != u32::MAX {
            return Err(self.non_finite(breaches.non_finite));
        }
        let t5 = Instant::now();
        self.check_guards(&breaches)?;
        self.check_overlap()?;
        if self.steps.is_multiple_of(ENERGY_CHECK_EVERY) {
            self.check_energy()?;
        }
        self.times.checks += t5.elapsed().as_secs_f64();
        Ok(())
    }
}

impl<R: Real> Backend for CpuBackend<R> {
    fn describe(&self) -> String {
        format!(
            "cpu ({}, {}, skin {} d{})",
            std::any::type_name::<R>(),
            match self.pool.current_num_threads() {
                1 => "1 thread".to_string(),
                n => format!("{n} threads"),
            },
            self.options.skin,
            if self.pairs.is_some() {
                ", pairs once"
            } else {
                ""
            }
        )
    }

    fn step(&mut self, n: u64) -> Result<(), RunError> {
        // One entry into the pool for the whole loop: the stages' own `install`
        // calls then run inline instead of hopping threads several times a step.
        let pool = self.pool.clone();
        pool.install(|| {
            for _ in 0..n {
                self.step_once()?;
            }
            Ok(())
        })
    }

    fn query(&self, fields: Fields) -> State {
        let ps = &self.particles;
        // The arrays in id order, whatever order the particles are kept in (order.rs).
        let by_id = indices_by_id(ps);
        let pick = |on: bool, f: &dyn Fn(usize) -> [f64; 3]| {
            if on {
                by_id.iter().map(|&i| f(i)).collect()
            } else {
                Vec::new()
            }
        };
        State {
            summary: Summary {
                time: self.time(),
                steps: self.steps,
                particles: ps.len(),
                contacts: self.contacts,
                kinetic_energy: ps.iter().map(|p| p.kinetic_energy(&self.shapes)).sum(),
                discharged_count: self.discharges.len(),
                discharged_mass: self.discharges.iter().fold(0.0, |m, d| m + d.mass),
                peak_overlap: self.peak_overlap,
            },
            ids: by_id.iter().map(|&i| ps[i].id).collect(),
            positions: pick(fields.positions, &|i| ps[i].pos.to_f64()),
            velocities: pick(fields.velocities, &|i| vec_to_f64(&ps[i].vel)),
            angular_velocities: pick(fields.angular_velocities, &|i| vec_to_f64(&ps[i].omega)),
            orientations: if fields.orientations {
                by_id
                    .iter()
                    .map(|&i| {
                        let q = ps[i].orient.quaternion();
                        [q.w.to_f64(), q.i.to_f64(), q.j.to_f64(), q.k.to_f64()]
                    })
                    .collect()
            } else {
                Vec::new()
            },
            forces: pick(fields.forces, &|i| vec_to_f64(&self.force[i])),
            torques: pick(fields.torques, &|i| vec_to_f64(&self.torque[i])),
            contact_counts: if fields.contacts {
                let counts = self.contact_counts();
                by_id.iter().map(|&i| counts[i]).collect()
            } else {
                Vec::new()
            },
            wall_loads: match (&self.wall_hits, fields.wall_loads) {
                (Some(hits), true) => wall_loads::sum(
                    &self.model.walls,
                    self.model.wall_bands.as_ref(),
                    by_id
                        .iter()
                        .map(|&i| (ps[i].pos.to_f64(), hits[i].as_slice())),
                ),
                _ => WallLoads::default(),
            },
            contact_forces: if fields.contact_forces {
                self.contact_forces(&by_id)
            } else {
                Default::default()
            },
        }
    }

    fn discharges(&self) -> Vec<Discharge> {
        self.discharges.clone()
    }

    fn stage_times(&self) -> StageTimes {
        self.times
    }

    fn warnings(&self) -> Vec<RunWarning> {
        self.warnings.clone()
    }

    fn kind(&self) -> String {
        Self::kind_name()
    }

    fn save(&self) -> Result<dem_core::Saved, MachineError> {
        self.save_record()
    }

    fn reset(&mut self, start: Start<'_>) -> Result<(), StartError> {
        let (model, saved) = match start {
            Start::Scene(m) => (m, None),
            Start::Motion(m, s) => (m, Some(s)),
            Start::Saved(m, saved) => {
                if m.without_particles() != self.model {
                    *self = Self::without_particles(
                        m,
                        self.options,
                        m.max_radius(),
                        m.particle_count(),
                        m.voxel_size(),
                    )?;
                }
                return Ok(self.restore_record(m, saved)?);
            }
        };
        if model.without_particles() != self.model {
            *self = Self::new(model, self.options)?;
        }
        self.voxel = R::of(model.voxel_size());
        let (particles, steps) = match saved {
            None => (
                model
                    .particles
                    .iter()
                    .map(|p| Particle::from_init(p, &self.shapes, self.voxel.to_f64()))
                    .collect(),
                0,
            ),
            Some(s) => {
                let (inits, steps) = restore(model, s)?;
                let (shapes, voxel) = (&self.shapes, self.voxel.to_f64());
                (
                    inits
                        .iter()
                        .map(|p| Particle::from_init(p, shapes, voxel))
                        .collect(),
                    steps,
                )
            }
        };
        self.set_particles(particles, steps);
        Ok(())
    }
}

/// The particles' indices in ascending id order, by placing each at its id:
/// linear in the number of ids (unique, below the scene's particle count).
fn indices_by_id<R: Real>(ps: &[Particle<R>]) -> Vec<usize> {
    let ids = ps.iter().map(|p| p.id as usize + 1).max().unwrap_or(0);
    let mut at = vec![u32::MAX; ids];
    for (i, p) in ps.iter().enumerate() {
        at[p.id as usize] = i as u32;
    }
    at.into_iter()
        .filter(|&i| i != u32::MAX)
        .map(|i| i as usize)
        .collect()
}
