//! The GPU backend: the model's particles, walls and coefficients in device
//! buffers, and the step loop as a sequence of compute dispatches that never
//! leaves the device. The host reads back only a 32-byte status between
//! batches of steps (to stop on runaway numerics, as the CPU backend does),
//! the energy sums every `ENERGY_CHECK_EVERY` steps, and what `query` asks for.

use crate::device::{compose, workgroups, Gpu, WORKGROUP};
use crate::layout::{
    Discharge as GpuDischarge, Force, Info, PairLaw, Params, Particle, Sink, Spring, Status, Wall,
    FAILED_NON_FINITE, FAILED_OVERLAP, FAILED_SPRINGS, FAILED_WALL_TOUCHES, NONE, WALL_KEY,
};
use crate::poly_table::PolyTable;
use dem_core::backend::{
    energy_scale, restore, Backend, Discharge, Fields, StageTimes, Start, State, Summary,
    ENERGY_CHECK_EVERY,
};
use dem_core::error::{Partner, RunError, SceneError};
use dem_core::model::{Model, ParticleInit};
use dem_core::physics::contact_law::TangentialModel;
use dem_core::physics::geometry::WallElement;
use dem_core::physics::material::PairStiffness;
use std::time::{Duration, Instant};

/// Most steps encoded into one submission (the host reads the status after each).
const STEPS_PER_SUBMIT: u64 = 200;
/// Tangential springs kept per particle (Cundall-Strack scenes only).
pub const SPRING_SLOTS: u32 = 16;
/// Most vertices of a wall polygon on the GPU (a fixed local array).
pub const MAX_POLYGON_VERTICES: usize = 16;

const COMMON: &str = include_str!("shaders/common.wgsl");
const CONTACT_LAW: &str = include_str!("shaders/contact_law.wgsl");
const SPHERE_CONTACT: &str = include_str!("shaders/sphere_contact.wgsl");
const INTEGRATOR: &str = include_str!("shaders/integrator.wgsl");
const STEP: &str = include_str!("shaders/step.wgsl");
const GRID: &str = include_str!("shaders/grid.wgsl");
const FORCES: &str = include_str!("shaders/forces.wgsl");
const POLYHEDRA: &str = include_str!("shaders/polyhedron_contact.wgsl");
const POLYHEDRA_ABSENT: &str = include_str!("shaders/polyhedra_absent.wgsl");
const POLYHEDRA_PRESENT: &str =
    "fn shape_inertia_per_mass(s: u32) -> vec4<f32> { return poly_shapes[s].inertia_per_mass; }";

/// The step's WGSL module: a scene of spheres gets no polyhedron code.
pub fn step_source(polyhedra: bool) -> String {
    let shapes = if polyhedra {
        [POLYHEDRA, POLYHEDRA_PRESENT]
    } else {
        [POLYHEDRA_ABSENT, ""]
    };
    compose(&[
        COMMON,
        CONTACT_LAW,
        SPHERE_CONTACT,
        INTEGRATOR,
        shapes[0],
        shapes[1],
        STEP,
        GRID,
        FORCES,
    ])
}

/// The kernels, in the order of one step.
struct Kernels {
    clock: wgpu::ComputePipeline,
    kick_drift: wgpu::ComputePipeline,
    sinks: wgpu::ComputePipeline,
    grid_clear: wgpu::ComputePipeline,
    grid_count: wgpu::ComputePipeline,
    scan_blocks: wgpu::ComputePipeline,
    scan_sums: wgpu::ComputePipeline,
    scan_add: wgpu::ComputePipeline,
    grid_scatter: wgpu::ComputePipeline,
    grid_sort: wgpu::ComputePipeline,
    gather: wgpu::ComputePipeline,
    kick_check: wgpu::ComputePipeline,
    reduce: wgpu::ComputePipeline,
}

/// Buffers the host reads or rewrites.
struct Buffers {
    params: wgpu::Buffer,
    particles: wgpu::Buffer,
    info: wgpu::Buffer,
    forces: wgpu::Buffer,
    status: wgpu::Buffer,
    discharges: wgpu::Buffer,
    partials: wgpu::Buffer,
}

/// Everything sized by the particle count, made at each reset.
struct Run {
    buffers: Buffers,
    /// Bind groups of group 0 for even and odd force evaluations (the spring
    /// buffers swap roles: last step's springs are read, this step's written).
    groups: [wgpu::BindGroup; 2],
    /// Particle slots (particles that left keep theirs, marked not alive).
    slots: u32,
    cells: u32,
    /// Force evaluations so far (picks the bind group).
    evaluations: u64,
}

pub struct GpuBackend {
    gpu: Gpu,
    model: Model,
    layouts: [wgpu::BindGroupLayout; 2],
    kernels: Kernels,
    /// The polyhedron tables (group 1), for scenes with polyhedra.
    polyhedra: Option<(PolyTable, wgpu::BindGroup)>,
    /// Per-shape index into the polyhedron table, or NONE (spheres).
    shape_index: Vec<u32>,
    run: Option<Run>,
    steps: u64,
    discharges: Vec<Discharge>,
    /// Energy of the particles that left, J (lowers the ceiling, as on the CPU).
    energy_out: f64,
    energy_start: f64,
    energy_scale: f64,
    device_time: Duration,
}

impl GpuBackend {
    /// A backend on `gpu` over a copy of the model's particles.
    pub fn new(model: &Model, gpu: Gpu) -> Result<Self, SceneError> {
        check_model(model, &gpu)?;
        let polyhedra = model.has_polyhedra();
        let source = step_source(polyhedra);
        let layouts = bind_group_layouts(&gpu);
        let groups = [Some(&layouts[0]), Some(&layouts[1])];
        let pipeline_layout = gpu
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("step"),
                bind_group_layouts: &groups[..if polyhedra { 2 } else { 1 }],
                immediate_size: 0,
            });
        let module = gpu
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("step"),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let make = |entry: &str| {
            gpu.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
        };
        let kernels = Kernels {
            clock: make("clock"),
            kick_drift: make("kick_drift"),
            sinks: make("sinks_remove"),
            grid_clear: make("grid_clear"),
            grid_count: make("grid_count"),
            scan_blocks: make("scan_blocks"),
            scan_sums: make("scan_sums"),
            scan_add: make("scan_add"),
            grid_scatter: make("grid_scatter"),
            grid_sort: make("grid_sort"),
            gather: make("gather"),
            kick_check: make("kick_check"),
            reduce: make("reduce"),
        };
        let (polyhedra, shape_index) = if polyhedra {
            let table = PolyTable::new(&model.shapes)?;
            let shapes = gpu.storage("poly shapes", &table.shapes);
            let data = gpu.storage("poly data", &table.data);
            let group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("polyhedra"),
                layout: &layouts[1],
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: shapes.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: data.as_entire_binding(),
                    },
                ],
            });
            let index = table.index_of_shape.clone();
            (Some((table, group)), index)
        } else {
            (None, vec![NONE; model.shapes.len()])
        };
        let mut backend = GpuBackend {
            gpu,
            model: model.without_particles(),
            layouts,
            kernels,
            polyhedra,
            shape_index,
            run: None,
            steps: 0,
            discharges: Vec::new(),
            energy_out: 0.0,
            energy_start: 0.0,
            energy_scale: 0.0,
            device_time: Duration::ZERO,
        };
        backend.reset(Start::Scene(model))?;
        Ok(backend)
    }

    /// The adapter this backend runs on.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    fn time(&self) -> f64 {
        self.steps as f64 * self.model.time_step
    }

    /// Uploads `particles` (ids are their positions in the model's list) and
    /// evaluates their forces, as the CPU backend does at a reset.
    fn load(&mut self, particles: &[ParticleInit], steps: u64) {
        let gpu = &self.gpu;
        let model = &self.model;
        let n = particles.len() as u32;
        let slots = n.max(1);
        // Buckets: a power of two about twice the particles, at least one scan block.
        let cells = (2 * slots).next_power_of_two().clamp(256, 1 << 23);
        let max_radius = particles.iter().fold(0.0f64, |m, p| m.max(p.radius));
        // Cells wider than the longest reach by more than f32 rounding of a
        // cell index (about 6e-8 of the cells from the origin, a few thousand at most).
        let cell = (2.0 * max_radius * (1.0 + 1e-4)).max(1e-12);
        let (lo, hi) = particles.iter().fold(
            ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |(mut lo, mut hi), p| {
                for c in 0..3 {
                    lo[c] = lo[c].min(p.position[c]);
                    hi[c] = hi[c].max(p.position[c]);
                }
                (lo, hi)
            },
        );
        let origin: [f32; 3] = std::array::from_fn(|c| {
            if lo[c].is_finite() {
                (0.5 * (lo[c] + hi[c])) as f32
            } else {
                0.0
            }
        });
        let (tangential, kt_ratio, ct_ratio) = match model.contact.tangential {
            TangentialModel::StickSlip => (0, 0.0, 0.0),
            TangentialModel::CundallStrack {
                stiffness_ratio,
                damping_ratio,
            } => (1, stiffness_ratio as f32, damping_ratio as f32),
        };
        let (walls, vertices) = wall_elements(model);
        let params = Params {
            gravity: model.gravity.map(|g| g as f32).into(),
            dt: model.time_step as f32,
            n: slots,
            cells,
            inv_cell: (1.0 / cell) as f32,
            inv_dt: (1.0 / model.time_step) as f32,
            n_walls: walls.len() as u32,
            n_sinks: model.sinks.len() as u32,
            n_materials: model.materials.len() as u32,
            max_overlap: f32_at_most(model.limits.max_overlap),
            tangential,
            kt_ratio,
            ct_ratio,
            spring_slots: if tangential == 1 { SPRING_SLOTS } else { 0 },
            grid_origin: origin,
            _pad: 0.0,
        };
        let gpu_particles: Vec<Particle> = particles.iter().map(particle).collect();
        let infos: Vec<Info> = particles
            .iter()
            .map(|p| Info {
                id: p.id,
                material: p.material as u32,
                shape: self.shape_index[p.shape as usize],
                alive: 1,
            })
            .collect();
        let sinks: Vec<Sink> = model
            .sinks
            .iter()
            .map(|s| Sink {
                point: [s.point[0] as f32, s.point[1] as f32, s.point[2] as f32, 0.0],
                normal: [
                    s.normal[0] as f32,
                    s.normal[1] as f32,
                    s.normal[2] as f32,
                    0.0,
                ],
            })
            .collect();
        let status = Status {
            step: steps as u32,
            nan_id: NONE,
            capacity_id: NONE,
            ..Status::default()
        };
        let spring_count = (slots * params.spring_slots).max(1) as usize;
        let empty = vec![
            Spring {
                xi: [0.0; 3],
                key: NONE,
            };
            spring_count
        ];
        let uniform = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: std::mem::size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        gpu.queue
            .write_buffer(&uniform, 0, bytemuck::bytes_of(&params));
        let u32s = |label: &str, count: u64| gpu.zeroed(label, 4 * count);
        let buffers = Buffers {
            params: uniform,
            particles: gpu.storage("particles", &gpu_particles),
            info: gpu.storage("info", &infos),
            forces: gpu.zeroed(
                "forces",
                (slots as usize * std::mem::size_of::<Force>()) as u64,
            ),
            status: gpu.storage("status", &[status]),
            discharges: gpu.zeroed(
                "discharges",
                (slots as usize * std::mem::size_of::<GpuDischarge>()) as u64,
            ),
            partials: gpu.zeroed("partials", 16 * workgroup_count(slots) as u64),
        };
        let cell_of = u32s("cell of", slots as u64);
        let cell_count = u32s("cell count", cells as u64);
        let cell_start = u32s("cell start", cells as u64 + 1);
        let cell_fill = u32s("cell fill", cells as u64);
        let sorted = u32s("sorted", slots as u64);
        let block_sums = u32s("block sums", (cells / 256) as u64);
        let walls = gpu.storage("walls", &walls);
        let wall_vertices = gpu.storage("wall vertices", &vertices);
        let sinks = gpu.storage("sinks", &sinks);
        let laws = gpu.storage("laws", &pair_laws(model));
        let springs = [
            gpu.storage("springs a", &empty),
            gpu.storage("springs b", &empty),
        ];
        let group = |old: &wgpu::Buffer, new: &wgpu::Buffer| {
            let all: [&wgpu::Buffer; 19] = [
                &buffers.params,
                &buffers.particles,
                &buffers.info,
                &buffers.forces,
                &cell_of,
                &cell_count,
                &cell_start,
                &cell_fill,
                &sorted,
                &block_sums,
                &walls,
                &wall_vertices,
                &sinks,
                &laws,
                &buffers.status,
                &buffers.discharges,
                &buffers.partials,
                old,
                new,
            ];
            let entries: Vec<wgpu::BindGroupEntry> = all
                .iter()
                .enumerate()
                .map(|(i, b)| wgpu::BindGroupEntry {
                    binding: i as u32,
                    resource: b.as_entire_binding(),
                })
                .collect();
            gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("step"),
                layout: &self.layouts[0],
                entries: &entries,
            })
        };
        let groups = [
            group(&springs[0], &springs[1]),
            group(&springs[1], &springs[0]),
        ];
        self.run = Some(Run {
            buffers,
            groups,
            slots,
            cells,
            evaluations: 0,
        });
        self.steps = steps;
        self.discharges.clear();
        self.energy_out = 0.0;
        self.device_time = Duration::ZERO;
        // Forces of the loaded state, so that a query right after a reset has them.
        self.submit(0, true, false);
        let (potential, kinetic) = self.energies();
        self.energy_start = potential + kinetic;
        let g = self.model.gravity.norm();
        let gravity = self.model.gravity;
        self.energy_scale = energy_scale(
            g,
            particles.iter().map(|p| {
                let ke = 0.5 * p.mass * p.velocity.norm_squared()
                    + 0.5
                        * p.inertia
                            .component_mul(
                                &(p.orientation.inverse() * p.angular_velocity).map(|w| w * w),
                            )
                            .sum();
                (p.mass, -p.mass * gravity.dot(&p.position), ke, p.radius)
            }),
        );
    }

    /// Encodes and submits `steps` steps (and, with `forces_first`, one force
    /// evaluation before them; with `reduce`, the energy sums after them).
    fn submit(&mut self, steps: u64, forces_first: bool, reduce: bool) {
        let run = self.run.as_mut().expect("loaded");
        let k = &self.kernels;
        let n = workgroups(run.slots);
        let cells = workgroups(run.cells);
        let blocks = run.cells / 256;
        let has_sinks = !self.model.sinks.is_empty();
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            if let Some((_, group)) = &self.polyhedra {
                pass.set_bind_group(1, group, &[]);
            }
            let dispatch =
                |pass: &mut wgpu::ComputePass, p: &wgpu::ComputePipeline, (x, y): (u32, u32)| {
                    pass.set_pipeline(p);
                    pass.dispatch_workgroups(x, y, 1);
                };
            let evaluate = |pass: &mut wgpu::ComputePass, run: &mut Run| {
                pass.set_bind_group(0, &run.groups[(run.evaluations % 2) as usize], &[]);
                run.evaluations += 1;
                for (p, size) in [
                    (&k.grid_clear, cells),
                    (&k.grid_count, n),
                    (&k.scan_blocks, (blocks, 1)),
                    (&k.scan_sums, (1, 1)),
                    (&k.scan_add, (blocks, 1)),
                    (&k.grid_scatter, n),
                    (&k.grid_sort, cells),
                    (&k.gather, n),
                ] {
                    dispatch(pass, p, size);
                }
            };
            if forces_first {
                evaluate(&mut pass, run);
            }
            for _ in 0..steps {
                pass.set_bind_group(0, &run.groups[(run.evaluations % 2) as usize], &[]);
                dispatch(&mut pass, &k.clock, (1, 1));
                dispatch(&mut pass, &k.kick_drift, n);
                if has_sinks {
                    dispatch(&mut pass, &k.sinks, n);
                }
                evaluate(&mut pass, run);
                dispatch(&mut pass, &k.kick_check, n);
            }
            if reduce {
                pass.set_bind_group(0, &run.groups[0], &[]);
                dispatch(&mut pass, &k.reduce, n);
            }
        }
        self.gpu.queue.submit([encoder.finish()]);
    }

    /// Potential and kinetic energy of the particles in the simulation (J),
    /// from per-workgroup sums on the device.
    fn energies(&mut self) -> (f64, f64) {
        self.submit(0, false, true);
        let s = self.sums();
        (s[1], s[0])
    }

    /// Sums of the last reduce: kinetic, potential, contacts, particles.
    fn sums(&self) -> [f64; 4] {
        let run = self.run.as_ref().expect("loaded");
        let partials: Vec<[f32; 4]> = self
            .gpu
            .read(&run.buffers.partials, workgroup_count(run.slots) as usize);
        partials.iter().fold([0.0; 4], |mut acc, p| {
            for c in 0..4 {
                acc[c] += p[c] as f64;
            }
            acc
        })
    }

    fn status(&self) -> Status {
        let run = self.run.as_ref().expect("loaded");
        self.gpu.read::<Status>(&run.buffers.status, 1)[0]
    }

    /// Takes in the discharges logged since the last look, in the CPU's order
    /// (by step, then id).
    fn collect_discharges(&mut self, status: &Status) {
        let have = self.discharges.len();
        let now = status.discharged as usize;
        if now <= have {
            return;
        }
        let run = self.run.as_ref().expect("loaded");
        let mut new: Vec<GpuDischarge> =
            self.gpu.read(&run.buffers.discharges, now)[have..].to_vec();
        new.sort_by_key(|d| (d.step, d.id));
        let dt = self.model.time_step;
        for d in new {
            self.energy_out += d.energy as f64;
            self.discharges.push(Discharge {
                time: d.step as f64 * dt,
                id: d.id,
                mass: d.mass as f64,
            });
        }
    }

    /// The error of a failed step, worded as the CPU backend words it.
    fn failure(&self, status: &Status) -> RunError {
        let (time, step, dt) = (self.time(), self.steps, self.model.time_step);
        if status.failed & FAILED_NON_FINITE != 0 {
            return RunError::non_finite(time, step, status.nan_id, dt);
        }
        if status.failed & FAILED_SPRINGS != 0 {
            return RunError {
                time,
                step,
                problem: format!(
                    "particle {} has more than {SPRING_SLOTS} contacts with tangential springs, the GPU backend's capacity",
                    status.capacity_id
                ),
                fix: "use the stick-slip tangential law, or run this scene with --backend cpu".into(),
            };
        }
        if status.failed & FAILED_WALL_TOUCHES != 0 {
            return RunError {
                time,
                step,
                problem: format!(
                    "particle {} touches more wall elements at once than the GPU backend holds (8 after merging)",
                    status.capacity_id
                ),
                fix: "use coarser wall meshes (fewer triangles meeting where particles rest), or run this scene with --backend cpu".into(),
            };
        }
        debug_assert!(status.failed & FAILED_OVERLAP != 0);
        let run = self.run.as_ref().expect("loaded");
        let forces: Vec<Force> = self.gpu.read(&run.buffers.forces, run.slots as usize);
        let infos: Vec<Info> = self.gpu.read(&run.buffers.info, run.slots as usize);
        // The deepest, ties to the lower id: the CPU's choice.
        let (f, i) = forces
            .iter()
            .zip(&infos)
            .filter(|(_, i)| i.alive != 0)
            .max_by(|(a, ia), (b, ib)| a.ratio.total_cmp(&b.ratio).then(ib.id.cmp(&ia.id)))
            .expect("a failing particle");
        let partner = if f.partner & WALL_KEY != 0 && f.partner != NONE {
            let element = (f.partner & !WALL_KEY) as usize;
            let (_, wall_of) = element_walls(&self.model);
            Partner::Wall(self.model.walls[wall_of[element]].name.clone())
        } else {
            Partner::Particle(f.partner)
        };
        RunError::overlap(
            time,
            step,
            i.id,
            &partner,
            f.ratio as f64,
            self.model.limits.max_overlap,
            dt,
        )
    }

    fn check_energy(&mut self) -> Result<(), RunError> {
        let s = self.sums();
        let e = s[0] + s[1];
        let rise = e - (self.energy_start - self.energy_out);
        if rise.is_finite() && rise <= self.model.limits.max_energy_growth * self.energy_scale {
            return Ok(());
        }
        Err(RunError::energy_growth(
            self.time(),
            self.steps,
            rise,
            self.energy_scale,
            self.model.time_step,
        ))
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
            self.submit(batch, false, check);
            let status = self.status();
            self.device_time += t0.elapsed();
            self.steps = status.step as u64;
            self.collect_discharges(&status);
            if status.failed != 0 {
                return Err(self.failure(&status));
            }
            if check {
                self.check_energy()?;
            }
            left -= batch;
        }
        Ok(())
    }

    fn query(&self, fields: Fields) -> State {
        // The summary's sums come from a reduce on the device: `query` takes `&self`,
        // so it encodes its own pass (the step state is not changed by it).
        let run = self.run.as_ref().expect("loaded");
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_bind_group(0, &run.groups[0], &[]);
            if let Some((_, group)) = &self.polyhedra {
                pass.set_bind_group(1, group, &[]);
            }
            pass.set_pipeline(&self.kernels.reduce);
            let (x, y) = workgroups(run.slots);
            pass.dispatch_workgroups(x, y, 1);
        }
        self.gpu.queue.submit([encoder.finish()]);
        let sums = self.sums();
        let mut state = State {
            summary: Summary {
                time: self.time(),
                steps: self.steps,
                particles: sums[3] as usize,
                contacts: sums[2] as usize,
                kinetic_energy: sums[0],
                discharged_count: self.discharges.len(),
                discharged_mass: self.discharges.iter().fold(0.0, |m, d| m + d.mass),
            },
            ..State::default()
        };
        let motion = fields.positions
            || fields.velocities
            || fields.angular_velocities
            || fields.orientations;
        let any = motion || fields.forces || fields.torques;
        if !any {
            return state;
        }
        let slots = run.slots as usize;
        let infos: Vec<Info> = self.gpu.read(&run.buffers.info, slots);
        let alive: Vec<usize> = (0..slots).filter(|&i| infos[i].alive != 0).collect();
        state.ids = alive.iter().map(|&i| infos[i].id).collect();
        let v3 = |v: [f32; 4]| [v[0] as f64, v[1] as f64, v[2] as f64];
        if motion {
            let ps: Vec<Particle> = self.gpu.read(&run.buffers.particles, slots);
            let pick = |on: bool, f: &dyn Fn(&Particle) -> [f64; 3]| {
                if on {
                    alive.iter().map(|&i| f(&ps[i])).collect()
                } else {
                    Vec::new()
                }
            };
            state.positions = pick(fields.positions, &|p| v3(p.pos_radius));
            state.velocities = pick(fields.velocities, &|p| v3(p.vel_mass));
            state.angular_velocities = pick(fields.angular_velocities, &|p| v3(p.omega_inertia));
            if fields.orientations {
                state.orientations = alive
                    .iter()
                    .map(|&i| {
                        let q = ps[i].orient;
                        [q[3] as f64, q[0] as f64, q[1] as f64, q[2] as f64]
                    })
                    .collect();
            }
        }
        if fields.forces || fields.torques {
            let fs: Vec<Force> = self.gpu.read(&run.buffers.forces, slots);
            let f3 = |v: [f32; 3]| [v[0] as f64, v[1] as f64, v[2] as f64];
            if fields.forces {
                state.forces = alive.iter().map(|&i| f3(fs[i].force)).collect();
            }
            if fields.torques {
                state.torques = alive.iter().map(|&i| f3(fs[i].torque)).collect();
            }
        }
        state
    }

    fn discharges(&self) -> Vec<Discharge> {
        self.discharges.clone()
    }

    fn reset(&mut self, start: Start<'_>) -> Result<(), SceneError> {
        let (model, saved) = match start {
            Start::Scene(m) => (m, None),
            Start::Saved(m, s) => (m, Some(s)),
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

    fn stage_times(&self) -> StageTimes {
        StageTimes {
            unattributed: self.device_time.as_secs_f64(),
            ..StageTimes::default()
        }
    }
}

/// The largest f32 not above `x`: the device compares f32 ratios with it as
/// the CPU compares with `x`.
fn f32_at_most(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x {
        f32::from_bits(f.to_bits() - 1)
    } else {
        f
    }
}

fn workgroup_count(threads: u32) -> u32 {
    let (x, y) = workgroups(threads);
    x * y
}

fn particle(p: &ParticleInit) -> Particle {
    let q = p.orientation.quaternion();
    let f = |v: f64| v as f32;
    Particle {
        pos_radius: [
            f(p.position.x),
            f(p.position.y),
            f(p.position.z),
            f(p.radius),
        ],
        vel_mass: [f(p.velocity.x), f(p.velocity.y), f(p.velocity.z), f(p.mass)],
        omega_inertia: [
            f(p.angular_velocity.x),
            f(p.angular_velocity.y),
            f(p.angular_velocity.z),
            f(p.inertia.mean()),
        ],
        orient: [f(q.i), f(q.j), f(q.k), f(q.w)],
    }
}

/// The wall each element belongs to, in element order.
fn element_walls(model: &Model) -> (usize, Vec<usize>) {
    let wall_of: Vec<usize> = model
        .walls
        .iter()
        .enumerate()
        .flat_map(|(w, wall)| std::iter::repeat_n(w, wall.elements.len()))
        .collect();
    (wall_of.len(), wall_of)
}

/// The first step at which a wall removed at `t` is gone: the CPU's
/// `time < removed_at` with time = steps dt, in f64.
fn removed_step(t: Option<f64>, dt: f64) -> u32 {
    match t {
        None => NONE,
        Some(t) => {
            let mut s = (t / dt).floor().max(0.0) as u64;
            while (s as f64) * dt < t {
                s += 1;
            }
            while s > 0 && ((s - 1) as f64) * dt >= t {
                s -= 1;
            }
            s.min(NONE as u64) as u32
        }
    }
}

fn wall_elements(model: &Model) -> (Vec<Wall>, Vec<[f32; 4]>) {
    let mut walls = Vec::new();
    let mut vertices = Vec::new();
    let f3 = |v: &nalgebra::Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    for wall in &model.walls {
        let removed = removed_step(wall.removed_at, model.time_step);
        for e in &wall.elements {
            walls.push(match e {
                WallElement::Plane { point, normal } => Wall {
                    normal: f3(normal),
                    kind: 0,
                    point: f3(point),
                    removed_step: removed,
                    ..Wall::default()
                },
                WallElement::Polygon {
                    vertices: vs,
                    normal,
                } => {
                    let first = vertices.len() as u32;
                    vertices.extend(vs.iter().map(|v| {
                        let [x, y, z] = f3(v);
                        [x, y, z, 0.0]
                    }));
                    Wall {
                        normal: f3(normal),
                        kind: 1,
                        point: f3(&vs[0]),
                        first,
                        count: vs.len() as u32,
                        removed_step: removed,
                        _pad: [0; 2],
                    }
                }
            });
        }
    }
    (walls, vertices)
}

/// Particle pairs (materials a, b at a * n + b), then each material against walls.
fn pair_laws(model: &Model) -> Vec<PairLaw> {
    let table = &model.materials;
    let rolling = model.contact.rolling_resistance;
    let law = |c: &dem_core::physics::material::PairCoefficients| {
        let (fixed, per_mass) = match c.stiffness {
            PairStiffness::Fixed(k) => (k, 0.0),
            PairStiffness::PerEffectiveMass(f) => (0.0, f),
        };
        PairLaw {
            kn_fixed: fixed as f32,
            kn_per_mass: per_mass as f32,
            two_zeta: (2.0 * c.damping_ratio) as f32,
            friction: c.friction as f32,
            rolling_friction: if rolling {
                c.rolling_friction as f32
            } else {
                0.0
            },
            _pad: [0.0; 3],
        }
    };
    let n = table.len();
    let mut laws: Vec<PairLaw> = (0..n * n).map(|k| law(table.pair(k / n, k % n))).collect();
    laws.extend((0..n).map(|a| law(table.wall(a))));
    laws
}

/// What the GPU backend cannot run, said before anything is uploaded.
fn check_model(model: &Model, gpu: &Gpu) -> Result<(), SceneError> {
    let file = &model.source;
    for (w, wall) in model.walls.iter().enumerate() {
        for (k, e) in wall.elements.iter().enumerate() {
            if let WallElement::Polygon { vertices, .. } = e {
                if vertices.len() > MAX_POLYGON_VERTICES {
                    return Err(SceneError::new(
                        format!("walls[{w}] ({}), element {k}", wall.name),
                        format!("a polygon of {} vertices; the GPU backend takes at most {MAX_POLYGON_VERTICES}", vertices.len()),
                        "split the polygon into triangles, or run with --backend cpu",
                    )
                    .in_file(file));
                }
            }
        }
    }
    if model.particles.len() >= WALL_KEY as usize {
        return Err(SceneError::new(
            "particles",
            format!(
                "{} particles; the GPU backend takes fewer than 2^31",
                model.particles.len()
            ),
            "use fewer particles",
        )
        .in_file(file));
    }
    // 18 storage buffers in group 0, and the 2 polyhedron tables in group 1.
    let need = if model.has_polyhedra() { 20 } else { 18 };
    let have = gpu.limits.max_storage_buffers_per_shader_stage;
    if have < need {
        return Err(SceneError::new(
            "--backend gpu",
            format!(
                "the adapter {} binds {have} storage buffers per shader; the GPU backend needs {need}",
                gpu.info.name,
            ),
            "use another adapter (WGPU_ADAPTER_NAME, WGPU_BACKEND=vulkan) or --backend cpu",
        ));
    }
    let springs = if model.contact.tangential.has_history() {
        SPRING_SLOTS as usize * std::mem::size_of::<Spring>()
    } else {
        0
    };
    let per_particle = std::mem::size_of::<Particle>()
        .max(std::mem::size_of::<Force>())
        .max(springs) as u64;
    let largest = model.particles.len() as u64 * per_particle;
    if largest > gpu.limits.max_storage_buffer_binding_size {
        return Err(SceneError::new(
            "particles",
            format!(
                "{} particles need a {largest}-byte buffer; the adapter {} binds at most {}",
                model.particles.len(),
                gpu.info.name,
                gpu.limits.max_storage_buffer_binding_size
            ),
            "use fewer particles, or a GPU with larger buffers",
        )
        .in_file(file));
    }
    Ok(())
}

/// Group 0: the step's buffers, 0 params (uniform) then 18 storage buffers;
/// group 1: the polyhedron tables (read only).
fn bind_group_layouts(gpu: &Gpu) -> [wgpu::BindGroupLayout; 2] {
    let entry = |binding: u32, ty: wgpu::BufferBindingType| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let mut step = vec![entry(0, wgpu::BufferBindingType::Uniform)];
    step.extend((1..19).map(|b| entry(b, wgpu::BufferBindingType::Storage { read_only: false })));
    let shapes: Vec<_> = (0..2)
        .map(|b| entry(b, wgpu::BufferBindingType::Storage { read_only: true }))
        .collect();
    let make = |label: &str, entries: &[wgpu::BindGroupLayoutEntry]| {
        gpu.device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries,
            })
    };
    [make("step", &step), make("polyhedra", &shapes)]
}

#[allow(dead_code)]
const _: () = assert!(WORKGROUP == 64, "the shaders' @workgroup_size(64)");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gate_goes_at_the_cpus_step() {
        // The CPU keeps a wall while steps * dt < removed_at, in f64.
        for (t, dt) in [
            (0.6, 1e-5),
            (0.8, 1e-5),
            (0.1, 3e-7),
            (1e-5, 1e-5),
            (0.0, 1e-5),
        ] {
            let s = removed_step(Some(t), dt) as u64;
            assert!((s as f64) * dt >= t, "gone at step {s} for t = {t}");
            assert!(
                s == 0 || ((s - 1) as f64) * dt < t,
                "still there at step {} for t = {t}",
                s - 1
            );
        }
        assert_eq!(removed_step(None, 1e-5), NONE);
    }

    #[test]
    fn the_overlap_limit_is_never_rounded_up() {
        for x in [0.1, 0.05, 0.3, 1.0 / 3.0, 0.25] {
            let f = f32_at_most(x);
            assert!(
                f as f64 <= x && f32::from_bits(f.to_bits() + 1) as f64 > x,
                "{x} -> {f}"
            );
        }
    }
}
