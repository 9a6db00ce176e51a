//! The GPU backend: the model's particles, walls and coefficients in device
//! buffers (upload/), and the step loop as a table of compute dispatches
//! (encode.rs) that never leaves the device. The host reads back only a
//! 32-byte status between batches of steps (to stop on runaway numerics, as
//! the CPU backend does), the energy sums every `ENERGY_CHECK_EVERY` steps,
//! and what `query` asks for (readback.rs); `save` reads every state buffer
//! (saved.rs). This module is the orchestration.

use crate::device::Gpu;
use crate::encode::{Plan, Step};
use crate::pipelines::{bind_group_layouts, Kernels};
use crate::readback::{self, EnergyBudget};
use crate::stages::STEPS_PER_SUBMIT;
use crate::timing::StageTimer;
use crate::upload::{self, check_model, Polyhedra, Run};
use dem_core::backend::{
    restore, Backend, Discharge, Fields, StageTimes, Start, State, Summary, ENERGY_CHECK_EVERY,
};
use dem_core::error::{RunError, RunWarning, StartError};
use dem_core::model::{Model, ParticleInit};
use dem_core::scene::OnBreach;
use std::time::{Duration, Instant};

/// What `Backend::kind` and `Saved::kind` call this backend.
pub(crate) const KIND: &str = "gpu-f32";

pub use crate::pipelines::step_source;
pub use crate::upload::{MAX_POLYGON_VERTICES, SPRING_SLOTS};

pub struct GpuBackend {
    pub(crate) gpu: Gpu,
    pub(crate) model: Model,
    pub(crate) layouts: [wgpu::BindGroupLayout; 2],
    kernels: Kernels,
    /// The polyhedron tables (group 1), for scenes with polyhedra.
    polyhedra: Polyhedra,
    /// Per-shape index into the polyhedron table, or NONE (spheres).
    shape_index: Vec<u32>,
    pub(crate) run: Option<Run>,
    pub(crate) steps: u64,
    pub(crate) discharges: Vec<Discharge>,
    pub(crate) energy: EnergyBudget,
    /// How many of the model's poured particles have entered (the device's
    /// `status.pour_next` at the last look).
    pub(crate) poured: usize,
    /// Guards that tripped in a run told to go on, once per kind.
    pub(crate) warnings: Vec<RunWarning>,
    /// Device time per stage, where the device has timestamp queries.
    timer: Option<StageTimer>,
    /// Wall-clock time of the steps' submissions, status read included.
    device_time: Duration,
}

impl GpuBackend {
    /// A backend on `gpu` over a copy of the model's particles.
    pub fn new(model: &Model, gpu: Gpu) -> Result<Self, StartError> {
        let mut backend = Self::bare(model, gpu)?;
        backend.reset(Start::Scene(model))?;
        Ok(backend)
    }

    /// A backend on `gpu` for the model, its pipelines and tables made,
    /// with no run loaded yet (a reset loads one).
    pub(crate) fn bare(model: &Model, gpu: Gpu) -> Result<Self, StartError> {
        check_model(model, &gpu)?;
        let polyhedra = model.has_polyhedra();
        let layouts = bind_group_layouts(&gpu);
        let kernels = Kernels::new(&gpu, &layouts, polyhedra, model.output.wall_loads.is_some());
        let (polyhedra, shape_index) = upload::polyhedra(&gpu, model, &layouts[1])?;
        let timer = StageTimer::new(&gpu);
        Ok(GpuBackend {
            gpu,
            model: model.without_particles(),
            layouts,
            kernels,
            polyhedra,
            shape_index,
            run: None,
            steps: 0,
            discharges: Vec::new(),
            energy: EnergyBudget::default(),
            poured: 0,
            warnings: Vec::new(),
            timer,
            device_time: Duration::ZERO,
        })
    }

    /// The adapter this backend runs on.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// Whether [`stage_times`](Backend::stage_times) splits the device time
    /// by stage (the device has timestamp queries), or puts it all in
    /// `unattributed`.
    pub fn times_stages(&self) -> bool {
        self.timer.is_some()
    }

    fn time(&self) -> f64 {
        self.steps as f64 * self.model.time_step
    }

    fn stepper(&self) -> Step<'_> {
        Step {
            gpu: &self.gpu,
            kernels: &self.kernels,
            polyhedra: self.polyhedra.as_ref().map(|(_, g)| g),
            has_sinks: !self.model.sinks.is_empty(),
            has_pour: !self.model.pour.is_empty(),
        }
    }

    /// Encodes and submits `plan`; with `timed`, stage timestamps too.
    fn submit(&mut self, plan: Plan, timed: bool) {
        // The fields one by one (not `stepper`): the run and timer are borrowed mutably.
        let step = Step {
            gpu: &self.gpu,
            kernels: &self.kernels,
            polyhedra: self.polyhedra.as_ref().map(|(_, g)| g),
            has_sinks: !self.model.sinks.is_empty(),
            has_pour: !self.model.pour.is_empty(),
        };
        let timer = if timed { self.timer.as_mut() } else { None };
        let run = self.run.as_mut().expect("loaded");
        // The poses of the submission's steps, from the host's step count (the
        // device's clock at its start).
        upload::write_wall_poses(&self.gpu, run, &self.model, self.steps, plan.steps);
        step.submit(run, plan, timer);
    }

    /// Uploads `particles` (ids are their positions in the model's list) and
    /// evaluates their forces, as the CPU backend does at a reset.
    fn load(&mut self, particles: &[ParticleInit], steps: u64) {
        self.run = Some(upload::upload(
            &self.gpu,
            &self.model,
            &self.layouts[0],
            &self.shape_index,
            particles,
            steps,
        ));
        self.steps = steps;
        self.discharges.clear();
        self.warnings.clear();
        self.clear_times();
        // Forces of the loaded state, so that a query right after a reset has them.
        self.submit(
            Plan {
                forces_first: true,
                steps: 0,
                energy_sums: false,
            },
            false,
        );
        // The energy sums of the loaded state: the check's reference.
        self.submit(
            Plan {
                forces_first: false,
                steps: 0,
                energy_sums: true,
            },
            false,
        );
        let sums = readback::sums(&self.gpu, self.run.as_ref().expect("loaded"));
        // The scale of the energies the run will hold: the poured particles' too.
        let (poured, pending) = upload::pour_pending(&self.model, steps);
        let all: Vec<ParticleInit> = particles.iter().chain(&pending).cloned().collect();
        self.energy = EnergyBudget::new(&self.model, &all, sums);
        self.poured = poured;
    }

    /// Takes in the poured particles that entered since the last look: their
    /// energy raises the ceiling.
    pub(crate) fn collect_poured(&mut self, status: &crate::layout::Status) {
        let now = status.pour_next as usize;
        for p in &self.model.pour[self.poured.min(now)..now] {
            self.energy.enter(&self.model, &p.particle);
        }
        self.poured = self.poured.max(now);
    }

    /// The stage times start again (at a reset).
    pub(crate) fn clear_times(&mut self) {
        self.device_time = Duration::ZERO;
        if let Some(t) = self.timer.as_mut() {
            t.clear();
        }
    }

    /// Takes in the discharges logged since the last look.
    fn collect_discharges(&mut self, status: &crate::layout::Status) {
        let run = self.run.as_ref().expect("loaded");
        let new = readback::new_discharges(
            &self.gpu,
            run,
            self.discharges.len(),
            status,
            self.model.time_step,
        );
        for (d, energy) in new {
            self.energy.out += energy;
            self.discharges.push(d);
        }
    }
}

impl Backend for GpuBackend {
    fn describe(&self) -> String {
        format!("gpu (f32, {})", self.gpu.describe())
    }

    fn step(&mut self, n: u64) -> Result<(), RunError> {
        if self.steps + n >= u32::MAX as u64 {
            return Err(RunError {
                time: self.time(),
                step: self.steps,
                problem: format!(
                    "the GPU's step counter is 32 bits: {} steps is too many",
                    self.steps + n
                ),
                fix: "split the run: restart from a state saved with query(Fields::MOTION)".into(),
            });
        }
        let mut left = n;
        while left > 0 {
            let to_check = ENERGY_CHECK_EVERY - self.steps % ENERGY_CHECK_EVERY;
            let batch = left.min(to_check).min(STEPS_PER_SUBMIT);
            let check = batch == to_check;
            let t0 = Instant::now();
            self.submit(
                Plan {
                    forces_first: false,
                    steps: batch,
                    energy_sums: check,
                },
                true,
            );
            let run = self.run.as_ref().expect("loaded");
            let status = readback::status(&self.gpu, run);
            self.device_time += t0.elapsed();
            if let Some(t) = self.timer.as_mut() {
                t.collect(&self.gpu);
            }
            self.steps = status.step as u64;
            self.collect_poured(&status);
            self.collect_discharges(&status);
            let run = self.run.as_ref().expect("loaded");
            if status.failed != 0 {
                return Err(readback::failure(
                    &self.gpu,
                    run,
                    &self.model,
                    &status,
                    self.steps,
                ));
            }
            if self.model.guards.on_breach == OnBreach::Warn && self.warnings.len() < 2 {
                let new =
                    readback::new_warnings(&self.gpu, run, &self.model, &status, &self.warnings);
                self.warnings.extend(new);
            }
            if check {
                let sums = readback::sums(&self.gpu, run);
                self.energy.check(sums, &self.model, self.steps)?;
            }
            left -= batch;
        }
        Ok(())
    }

    fn query(&self, fields: Fields) -> State {
        // The summary's sums come from the energy-sums kernel: `query` takes
        // `&self`, so it encodes its own pass (the step state is not changed by it).
        let run = self.run.as_ref().expect("loaded");
        self.stepper().energy_sums(run);
        let sums = readback::sums(&self.gpu, run);
        let mut state = State {
            summary: Summary {
                time: self.time(),
                steps: self.steps,
                particles: sums[3] as usize,
                contacts: sums[2] as usize,
                kinetic_energy: sums[0],
                discharged_count: self.discharges.len(),
                discharged_mass: self.discharges.iter().fold(0.0, |m, d| m + d.mass),
                peak_overlap: f32::from_bits(readback::status(&self.gpu, run).peak_bits) as f64,
            },
            ..State::default()
        };
        readback::fill_state(&self.gpu, run, fields, &mut state);
        if fields.wall_loads && self.model.output.wall_loads.is_some() {
            state.wall_loads = readback::wall_loads(&self.gpu, run, &self.model);
        }
        state
    }

    fn discharges(&self) -> Vec<Discharge> {
        self.discharges.clone()
    }

    fn warnings(&self) -> Vec<RunWarning> {
        self.warnings.clone()
    }

    fn kind(&self) -> String {
        KIND.into()
    }

    /// The state buffers read back whole, and the host's state (saved.rs).
    fn save(&self) -> Result<dem_core::Saved, dem_core::MachineError> {
        self.save_record()
    }

    fn reset(&mut self, start: Start<'_>) -> Result<(), StartError> {
        let (model, saved) = match start {
            Start::Scene(m) => (m, None),
            Start::Motion(m, s) => (m, Some(s)),
            Start::Saved(m, saved) => return self.restore_record(m, saved),
        };
        if model.without_particles() != self.model {
            *self = Self::new(model, self.gpu.clone())?;
        }
        match saved {
            None => self.load(&model.particles, 0),
            Some(s) => {
                let (particles, steps) = restore(model, s)?;
                self.load(&particles, steps);
            }
        }
        Ok(())
    }

    /// Device time by stage where the adapter has timestamp queries (one
    /// step in each submission timed, standing for all of them: timing.rs),
    /// the rest of the steps' wall-clock time in `unattributed`; else all of
    /// it in `unattributed`.
    fn stage_times(&self) -> StageTimes {
        let wall = self.device_time.as_secs_f64();
        match &self.timer {
            Some(t) => t.times(wall),
            None => StageTimes {
                unattributed: wall,
                ..StageTimes::default()
            },
        }
    }
}

#[allow(dead_code)]
const _: () = assert!(
    crate::device::WORKGROUP == 64,
    "the shaders' @workgroup_size(64)"
);
