//! The model on the device: the particles, sinks, pair laws, the pour table
//! and the step's constants in the buffers of shaders/bindings.wgsl, and the
//! bind groups over them. What the backend cannot run is said first
//! (`capacity.rs`); the walls (`walls.rs`) and the moving walls' pose table
//! (`wall_poses.rs`) have files of their own.

mod capacity;
mod wall_poses;
mod walls;

pub(crate) use capacity::{check_model, check_slots};
use wall_poses::wall_poses_bytes;
pub(crate) use wall_poses::write_wall_poses;
pub use walls::MAX_POLYGON_VERTICES;
pub(crate) use walls::{element_walls, model_elements};
use walls::{wall_elements, wall_grid_words};

use crate::device::{workgroups, Gpu};
use crate::layout::{
    Discharge, Force, Info, PairLaw, Params, Particle, Sink, Spring, Status, WallHit,
    MAX_WALL_HITS, NONE,
};
use crate::pipelines::STEP_STORAGE_BUFFERS;
use crate::poly_table::PolyTable;
use dem_core::error::SceneError;
use dem_core::model::{Model, ParticleInit};
use dem_core::physics::contact_law::TangentialModel;
use dem_core::physics::integrator::Integrator;
use dem_core::physics::pair_law::pair_laws as pair_laws_of;
use dem_core::position::{Position, VoxelPos};
use dem_core::scene::OnBreach;

/// Tangential springs kept per particle (Cundall-Strack scenes only).
pub const SPRING_SLOTS: u32 = 16;
/// Buffers the host reads or rewrites.
pub(crate) struct Buffers {
    pub params: wgpu::Buffer,
    pub particles: wgpu::Buffer,
    pub info: wgpu::Buffer,
    pub forces: wgpu::Buffer,
    pub status: wgpu::Buffer,
    pub discharges: wgpu::Buffer,
    pub partials: wgpu::Buffer,
    /// The tangential springs, two buffers that swap roles (see `Run::groups`).
    pub springs: [wgpu::Buffer; 2],
    /// Each particle's wall contacts of the last force evaluation, when the
    /// scene asks for wall loads (`MAX_WALL_HITS` slots each); one slot otherwise.
    pub wall_hits: wgpu::Buffer,
    /// The moving walls' poses, a row per step of a submission (`write_wall_poses`).
    pub wall_poses: wgpu::Buffer,
}

/// Everything sized by the particle count, made at each reset.
pub(crate) struct Run {
    pub buffers: Buffers,
    /// Bind groups of group 0 for even and odd force evaluations (the spring
    /// buffers swap roles: last step's springs are read, this step's written).
    pub groups: [wgpu::BindGroup; 2],
    /// Particle slots (particles that left keep theirs, marked not alive).
    pub slots: u32,
    pub cells: u32,
    /// Force evaluations so far (picks the bind group).
    pub evaluations: u64,
    /// The particle-dependent part of the step's constants.
    pub grid: Grid,
}

impl Run {
    /// The springs buffer the next force evaluation reads (the last one's).
    pub(crate) fn current_springs(&self) -> &wgpu::Buffer {
        &self.buffers.springs[(self.evaluations % 2) as usize]
    }
}

/// The hashed grid, fixed at upload from the particles then: its buckets,
/// 1 / cell width and origin (part of `Params`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Grid {
    pub cells: u32,
    pub inv_cell: f32,
    pub origin: [f32; 3],
}

/// What the state buffers of a run start with: a fresh upload's (the
/// particles at rest in the grid, forces zero, no springs, an empty log), or
/// a saved run's (saved.rs).
pub(crate) struct Contents {
    pub particles: Vec<Particle>,
    pub infos: Vec<Info>,
    pub grid: Grid,
    pub status: Status,
    /// The last force evaluation's, or zero.
    pub forces: Option<Vec<Force>>,
    /// The device's discharge log (one entry per slot), or empty.
    pub discharges: Option<Vec<Discharge>>,
    /// The springs the next force evaluation reads, or none.
    pub springs: Option<Vec<Spring>>,
    /// Force evaluations so far: which springs buffer is read next.
    pub evaluations: u64,
    /// The last force evaluation's wall contacts (wall loads), or none yet.
    pub wall_hits: Option<Vec<WallHit>>,
}

/// The polyhedron tables and their bind group (group 1), for scenes with polyhedra.
pub(crate) type Polyhedra = Option<(PolyTable, wgpu::BindGroup)>;

/// The polyhedron tables, and each shape's index into them, or NONE (spheres).
pub(crate) fn polyhedra(
    gpu: &Gpu,
    model: &Model,
    layout: &wgpu::BindGroupLayout,
) -> Result<(Polyhedra, Vec<u32>), SceneError> {
    if !model.has_polyhedra() {
        return Ok((None, vec![NONE; model.shapes.len()]));
    }
    let table = PolyTable::new(&model.shapes)?;
    let shapes = gpu.storage("poly shapes", &table.shapes);
    let data = gpu.storage("poly data", &table.data);
    let group = gpu.bind_layout(layout, Some("polyhedra"), &[&shapes, &data]);
    let index = table.index_of_shape.clone();
    Ok((Some((table, group)), index))
}

/// The hashed grid's buckets for `slots` particle slots: a power of two
/// about twice the particles, at least one scan block.
pub(crate) fn cells_for(slots: u32) -> u32 {
    (2 * slots).next_power_of_two().clamp(256, 1 << 23)
}

/// The hashed grid's buckets, cell width and origin for `particles`.
fn grid<'a>(particles: impl Iterator<Item = &'a ParticleInit> + Clone, slots: u32) -> Grid {
    let cells = cells_for(slots);
    let max_radius = particles.clone().fold(0.0f64, |m, p| m.max(p.radius));
    // Cells wider than the longest reach by more than f32 rounding of a
    // cell index (about 6e-8 of the cells from the origin, a few thousand at most).
    let cell = (2.0 * max_radius * (1.0 + 1e-4)).max(1e-12);
    let (lo, hi) = particles.fold(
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
    Grid {
        cells,
        inv_cell: (1.0 / cell) as f32,
        origin,
    }
}

/// The step's constants.
fn params(model: &Model, slots: u32, walls: usize, grid: Grid) -> Params {
    let (tangential, kt_ratio, ct_ratio) = match model.contact.tangential {
        TangentialModel::StickSlip => (0, 0.0, 0.0),
        TangentialModel::CundallStrack {
            stiffness_ratio,
            damping_ratio,
        } => (1, stiffness_ratio as f32, damping_ratio as f32),
    };
    Params {
        gravity: model.gravity.map(|g| g as f32).into(),
        dt: model.time_step as f32,
        n: slots,
        cells: grid.cells,
        inv_cell: grid.inv_cell,
        inv_dt: (1.0 / model.time_step) as f32,
        n_walls: walls as u32,
        n_sinks: model.sinks.len() as u32,
        n_materials: model.materials.len() as u32,
        max_overlap: f32_at_most(model.limits.max_overlap),
        tangential,
        kt_ratio,
        ct_ratio,
        spring_slots: if tangential == 1 { SPRING_SLOTS } else { 0 },
        grid_origin: grid.origin,
        integrator: match model.integrator {
            Integrator::VelocityVerlet => 0,
            Integrator::SymplecticEuler => 1,
        },
        // The guards' bounds (dem-core model/guards.rs); an open side is the largest f32.
        domain_min: model
            .guards
            .domain
            .min()
            .map(|x| x.max(-(f32::MAX as f64)) as f32),
        two_max_kinetic: f32_at_most(2.0 * model.guards.max_kinetic_energy),
        domain_max: model
            .guards
            .domain
            .max()
            .map(|x| x.min(f32::MAX as f64) as f32),
        warn_only: (model.guards.on_breach == OnBreach::Warn) as u32,
        voxel: model.voxel_size() as f32,
        _pad_voxel: [0; 3],
    }
}

/// The model's poured particles still to enter at step `steps`: those due at
/// or after it (a run reset from a motion alone is taken to have let the
/// earlier ones in on time, as the CPU takes it), and how many came before.
pub(crate) fn pour_pending(model: &Model, steps: u64) -> (usize, Vec<ParticleInit>) {
    let first = model.pour.partition_point(|p| p.step < steps);
    let pending = model.pour[first..]
        .iter()
        .map(|p| p.particle.clone())
        .collect();
    (first, pending)
}

/// Uploads `particles` (ids are their positions in the model's list) at step
/// `steps`, then the model's poured particles still to enter (`pour_pending`)
/// in the last slots, not alive, with the model's walls, sinks and pair laws,
/// bound to `layout` (group 0). Forces are zero until the first evaluation.
pub(crate) fn upload(
    gpu: &Gpu,
    model: &Model,
    layout: &wgpu::BindGroupLayout,
    shape_index: &[u32],
    particles: &[ParticleInit],
    steps: u64,
) -> Run {
    let (poured, pending) = pour_pending(model, steps);
    let all: Vec<&ParticleInit> = particles.iter().chain(&pending).collect();
    let slots = (all.len() as u32).max(1);
    let contents = Contents {
        particles: all
            .iter()
            .map(|p| particle(p, model.voxel_size()))
            .collect(),
        infos: all
            .iter()
            .enumerate()
            .map(|(k, p)| Info {
                id: p.id,
                material: p.material as u32,
                shape: shape_index[p.shape as usize],
                alive: (k < particles.len()) as u32,
            })
            .collect(),
        grid: grid(all.iter().copied(), slots),
        status: Status {
            step: steps as u32,
            pour_next: poured as u32,
            pour_blocked: NONE,
            nan_id: NONE,
            capacity_id: NONE,
            domain_id: NONE,
            domain_step: NONE,
            speed_id: NONE,
            speed_step: NONE,
            ..Status::default()
        },
        forces: None,
        discharges: None,
        springs: None,
        evaluations: 0,
        wall_hits: None,
    };
    upload_contents(gpu, model, layout, contents)
}

/// The model's sinks as the shaders read them.
fn sinks(model: &Model) -> Vec<Sink> {
    model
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
        .collect()
}

/// Spring slots per particle on the device: `SPRING_SLOTS` in scenes whose
/// tangential law keeps a history, else none.
pub(crate) fn spring_slots(model: &Model) -> u32 {
    if model.contact.tangential.has_history() {
        SPRING_SLOTS
    } else {
        0
    }
}

/// The constant buffers of a run, as bytes: the step's constants less what
/// depends on the particles (slots and grid), the walls, their vertices,
/// the sinks and the pair laws. A saved run keeps their digest (saved.rs).
pub(crate) fn constant_bytes(model: &Model) -> Vec<u8> {
    let (walls, vertices) = wall_elements(model);
    let grid = Grid {
        cells: 0,
        inv_cell: 0.0,
        origin: [0.0; 3],
    };
    let mut bytes = bytemuck::bytes_of(&params(model, 0, walls.len(), grid)).to_vec();
    bytes.extend_from_slice(bytemuck::cast_slice(&walls));
    bytes.extend_from_slice(bytemuck::cast_slice(&vertices));
    bytes.extend_from_slice(bytemuck::cast_slice(&sinks(model)));
    bytes.extend_from_slice(bytemuck::cast_slice(&pair_laws(model)));
    // (A scene without a pour keeps the digest it had before pours ran here.)
    if !model.pour.is_empty() {
        bytes.extend_from_slice(bytemuck::cast_slice(&pour_words(model)));
    }
    bytes
}

/// The pour table (pour.wgsl): the count of poured particles, then each
/// one's entry step, ascending (the GPU's clock is 32 bits, so are they).
fn pour_words(model: &Model) -> Vec<u32> {
    let mut w = vec![model.pour.len() as u32];
    w.extend(model.pour.iter().map(|p| p.step.min(NONE as u64) as u32));
    w
}

/// A run over `contents` (one entry per particle slot), with the model's
/// walls, sinks and pair laws, bound to `layout` (group 0).
pub(crate) fn upload_contents(
    gpu: &Gpu,
    model: &Model,
    layout: &wgpu::BindGroupLayout,
    contents: Contents,
) -> Run {
    let slots = (contents.particles.len() as u32).max(1);
    let grid = contents.grid;
    let cells = grid.cells;
    let (walls, vertices) = wall_elements(model);
    let params = params(model, slots, walls.len(), grid);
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
    let per_slot = |label: &str, size: usize| gpu.zeroed(label, (slots as usize * size) as u64);
    // The springs the next evaluation reads in the buffer it reads them from.
    let current = (contents.evaluations % 2) as usize;
    let mut springs = [&empty, &empty];
    if let Some(saved) = &contents.springs {
        springs[current] = saved;
    }
    let buffers = Buffers {
        params: uniform,
        particles: gpu.storage("particles", &contents.particles),
        info: gpu.storage("info", &contents.infos),
        forces: match &contents.forces {
            Some(f) => gpu.storage("forces", f),
            None => per_slot("forces", std::mem::size_of::<Force>()),
        },
        status: gpu.storage("status", &[contents.status]),
        discharges: match &contents.discharges {
            Some(d) => gpu.storage("discharges", d),
            None => per_slot("discharges", std::mem::size_of::<Discharge>()),
        },
        partials: gpu.zeroed("partials", 16 * workgroup_count(slots) as u64),
        springs: [
            gpu.storage("springs a", springs[0]),
            gpu.storage("springs b", springs[1]),
        ],
        wall_hits: match (&contents.wall_hits, model.output.wall_loads.as_ref()) {
            (Some(h), _) => gpu.storage("wall hits", h),
            (None, Some(_)) => per_slot("wall hits", MAX_WALL_HITS * size_of::<WallHit>()),
            (None, None) => gpu.zeroed("wall hits", size_of::<WallHit>() as u64),
        },
        wall_poses: gpu.zeroed("wall poses", wall_poses_bytes(model)),
    };
    let cell_of = u32s("cell of", slots as u64);
    let cell_count = u32s("cell count", cells as u64);
    let cell_start = u32s("cell start", cells as u64 + 1);
    let cell_fill = u32s("cell fill", cells as u64);
    let sorted = u32s("sorted", slots as u64);
    let block_sums = u32s("block sums", (cells / 256) as u64);
    let wall_grid = gpu.storage("wall grid", &wall_grid_words(model, &contents.particles));
    let walls = gpu.storage("walls", &walls);
    let wall_vertices = gpu.storage("wall vertices", &vertices);
    let sinks = gpu.storage("sinks", &sinks(model));
    let laws = gpu.storage("laws", &pair_laws(model));
    let pour = gpu.storage("pour", &pour_words(model));
    // Group 0 in the order of its bindings (shaders/bindings.wgsl).
    let group = |old: &wgpu::Buffer, new: &wgpu::Buffer| {
        let all: [&wgpu::Buffer; 1 + STEP_STORAGE_BUFFERS as usize] = [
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
            &wall_grid,
            &buffers.wall_poses,
            &pour,
            &buffers.wall_hits,
        ];
        gpu.bind_layout(layout, Some("step"), &all)
    };
    let groups = [
        group(&buffers.springs[0], &buffers.springs[1]),
        group(&buffers.springs[1], &buffers.springs[0]),
    ];
    Run {
        buffers,
        groups,
        slots,
        cells,
        evaluations: contents.evaluations,
        grid,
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

/// Workgroups of a dispatch over `threads` (one partial sum each).
pub(crate) fn workgroup_count(threads: u32) -> u32 {
    let (x, y) = workgroups(threads);
    x * y
}

/// A particle as the device holds it, its position in voxels of size `voxel`
/// (dem-core `position`: the CPU's f32 path holds the same bits).
fn particle(p: &ParticleInit, voxel: f64) -> Particle {
    let q = p.orientation.quaternion();
    let f = |v: f64| v as f32;
    let place = VoxelPos::from_f64(p.position.into(), voxel);
    Particle {
        centre_radius: [place.centre.x, place.centre.y, place.centre.z, f(p.radius)],
        vel_mass: [f(p.velocity.x), f(p.velocity.y), f(p.velocity.z), f(p.mass)],
        omega_inertia: [
            f(p.angular_velocity.x),
            f(p.angular_velocity.y),
            f(p.angular_velocity.z),
            f(p.inertia.mean()),
        ],
        orient: [f(q.i), f(q.j), f(q.k), f(q.w)],
        offset: [place.offset.x, place.offset.y, place.offset.z, 0.0],
    }
}

/// dem-core's flattened pair-law table in f32, as the shaders read it:
/// particle pairs (materials a, b at a * n + b), then each material against walls.
pub(crate) fn pair_laws(model: &Model) -> Vec<PairLaw> {
    pair_laws_of::<f32>(&model.materials, model.contact.rolling_resistance)
        .into_iter()
        .map(|l| PairLaw {
            kn_fixed: l.kn_fixed,
            kn_per_mass: l.kn_per_mass,
            two_zeta: l.two_zeta,
            friction: l.friction,
            rolling_friction: l.rolling_friction,
            // -infinity (the linear law) as the most negative finite f32: shaders
            // may assume no infinities; the compare never holds for either.
            normal_floor: l.normal_floor.max(f32::MIN),
            _pad: [0.0; 2],
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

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
