//! The model on the device: what the GPU backend cannot run (said before
//! anything is uploaded), then the particles, walls, sinks, pair laws and the
//! step's constants in the buffers of shaders/bindings.wgsl, and the bind
//! groups over them.

use crate::device::{workgroups, Gpu};
use crate::encode::STEPS_PER_SUBMIT;
use crate::layout::{
    Discharge, Force, Info, PairLaw, Params, Particle, Sink, Spring, Status, Wall, WallHit,
    WallPose, WallPoses, MAX_WALL_HITS, NONE, WALL_KEY,
};
use crate::pipelines::{POLYHEDRON_STORAGE_BUFFERS, STEP_STORAGE_BUFFERS};
use crate::poly_table::PolyTable;
use dem_core::error::{MachineError, SceneError, StartError};
use dem_core::model::{Model, ParticleInit};
use dem_core::physics::contact_law::TangentialModel;
use dem_core::physics::geometry::WallElement;
use dem_core::physics::integrator::Integrator;
use dem_core::physics::pair_law::pair_laws as pair_laws_of;
use dem_core::physics::wall_grid::WallGrid;
use dem_core::physics::wall_motion::WallMotion;
use dem_core::position::{element_origin, Position, VoxelPos};
use dem_core::scene::OnBreach;

/// Tangential springs kept per particle (Cundall-Strack scenes only).
pub const SPRING_SLOTS: u32 = 16;
/// Most vertices of a wall element on the GPU (a fixed local array); a
/// larger convex polygon is split at upload (`device_elements`).
pub const MAX_POLYGON_VERTICES: usize = 16;
/// Most vertices of a scene's polygon on the GPU: split into pieces of at
/// most `MAX_POLYGON_VERTICES`, one piece of every `MAX_POLYGON_VERTICES - 1`th
/// vertex and the rim between them.
pub const MAX_SPLIT_POLYGON_VERTICES: usize = MAX_POLYGON_VERTICES * (MAX_POLYGON_VERTICES - 1);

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

/// What the GPU backend cannot run, said before anything is uploaded.
pub(crate) fn check_model(model: &Model, gpu: &Gpu) -> Result<(), StartError> {
    let file = &model.source;
    for (w, wall) in model.walls.iter().enumerate() {
        for (k, e) in wall.elements.iter().enumerate() {
            if let WallElement::Polygon { vertices, .. } = e {
                if vertices.len() > MAX_SPLIT_POLYGON_VERTICES {
                    return Err(SceneError::new(
                        format!("walls[{w}] ({}), element {k}", wall.name),
                        format!("a polygon of {} vertices; the GPU backend takes at most {MAX_SPLIT_POLYGON_VERTICES}", vertices.len()),
                        "split the polygon into triangles, or use the CPU backend",
                    )
                    .in_file(file)
                    .into());
                }
            }
        }
    }
    if model.particle_count() >= WALL_KEY as usize {
        return Err(SceneError::new(
            "particles",
            format!(
                "{} particles (those poured in included); the GPU backend takes fewer than 2^31",
                model.particle_count()
            ),
            "use fewer particles",
        )
        .in_file(file)
        .into());
    }
    // The step's storage buffers in group 0, and the polyhedron tables in group 1.
    let need = if model.has_polyhedra() {
        STEP_STORAGE_BUFFERS + POLYHEDRON_STORAGE_BUFFERS
    } else {
        STEP_STORAGE_BUFFERS
    };
    let have = gpu.limits.max_storage_buffers_per_shader_stage;
    if have < need {
        return Err(StartError::Machine(MachineError {
            resource: format!("the adapter {}", gpu.info.name),
            problem: format!(
                "it binds {have} storage buffers per shader; the GPU backend needs {need}"
            ),
            fix: "use another adapter (WGPU_ADAPTER_NAME, WGPU_BACKEND=vulkan) or the CPU backend"
                .into(),
        }));
    }
    check_slots(model, model.particle_count() as u64, gpu)
}

/// Whether `slots` particle slots of `model` fit the adapter's largest binding.
pub(crate) fn check_slots(model: &Model, slots: u64, gpu: &Gpu) -> Result<(), StartError> {
    let springs = spring_slots(model) as usize * std::mem::size_of::<Spring>();
    let wall_hits = match model.output.wall_loads {
        Some(_) => MAX_WALL_HITS * std::mem::size_of::<WallHit>(),
        None => 0,
    };
    let per_particle = std::mem::size_of::<Particle>()
        .max(std::mem::size_of::<Force>())
        .max(springs)
        .max(wall_hits) as u64;
    let largest = slots * per_particle;
    if largest > gpu.limits.max_storage_buffer_binding_size {
        return Err(SceneError::new(
            "particles",
            format!(
                "{slots} particles need a {largest}-byte buffer; the adapter {} binds at most {}",
                gpu.info.name, gpu.limits.max_storage_buffer_binding_size
            ),
            if wall_hits > 0 {
                "use fewer particles, a GPU with larger buffers, or leave output.wall_loads out \
                 (256 bytes a particle)"
            } else {
                "use fewer particles, or a GPU with larger buffers"
            },
        )
        .in_file(&model.source)
        .into());
    }
    Ok(())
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

/// The wall each device element belongs to, in element order (the order of
/// the walls buffer).
pub(crate) fn element_walls(model: &Model) -> Vec<usize> {
    device_elements(model).into_iter().map(|(w, _)| w).collect()
}

/// The wall elements as the device holds them, each with its wall, in the
/// model's order; a convex polygon of more than `MAX_POLYGON_VERTICES`
/// vertices (a drum's end disc) as the pieces of `split_polygon` in its
/// place. The pieces are coplanar and share the polygon's normal, so the
/// walls stage's rules make them the one contact the CPU finds (a sphere's
/// touches of two pieces at one point de-duplicated, a polyhedron's pieces
/// merged), within rounding; a Cundall-Strack spring is keyed by the piece,
/// so a bead sliding across a piece's edge starts a new one, as on a mesh.
pub(crate) fn device_elements(model: &Model) -> Vec<(usize, WallElement<f64>)> {
    let mut out = Vec::new();
    for (w, wall) in model.walls.iter().enumerate() {
        for e in &wall.elements {
            match e {
                WallElement::Polygon { vertices, normal }
                    if vertices.len() > MAX_POLYGON_VERTICES =>
                {
                    out.extend(split_polygon(vertices, normal).into_iter().map(|p| (w, p)));
                }
                _ => out.push((w, e.clone())),
            }
        }
    }
    out
}

/// For each device element (`device_elements`), the model element it is or
/// is a piece of: its index among all walls' elements in the model's order
/// (the index the wall loads report).
pub(crate) fn model_elements(model: &Model) -> Vec<u32> {
    let mut out = Vec::new();
    let mut index = 0u32;
    for wall in &model.walls {
        for e in &wall.elements {
            let pieces = match e {
                WallElement::Polygon { vertices, normal }
                    if vertices.len() > MAX_POLYGON_VERTICES =>
                {
                    split_polygon(vertices, normal).len()
                }
                _ => 1,
            };
            out.extend(std::iter::repeat_n(index, pieces));
            index += 1;
        }
    }
    out
}

/// A convex polygon of n vertices as pieces of at most `MAX_POLYGON_VERTICES`:
/// the polygon of every s-th vertex (s = ceil(n / MAX), so it has at most
/// MAX), and between each two of its vertices the rim piece of the s + 1
/// vertices from one to the next. Subsets of a convex polygon's vertices in
/// order are convex, and the pieces tile it; a rim piece of two vertices (an
/// edge of the inner polygon already) has no area and is left out.
fn split_polygon(
    vertices: &[nalgebra::Vector3<f64>],
    normal: &nalgebra::Vector3<f64>,
) -> Vec<WallElement<f64>> {
    let n = vertices.len();
    let s = n.div_ceil(MAX_POLYGON_VERTICES);
    debug_assert!(s < MAX_POLYGON_VERTICES);
    let piece = |idx: Vec<usize>| WallElement::Polygon {
        vertices: idx.into_iter().map(|i| vertices[i % n]).collect(),
        normal: *normal,
    };
    let inner: Vec<usize> = (0..n).step_by(s).collect();
    let mut out = vec![piece(inner.clone())];
    for (k, &a) in inner.iter().enumerate() {
        let b = inner.get(k + 1).copied().unwrap_or(n);
        if b - a >= 2 {
            out.push(piece((a..=b).collect()));
        }
    }
    out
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

/// The grid over the wall elements (dem-core `physics::wall_grid`) for the
/// largest bounding radius of the model and of the particles uploaded (a
/// contact is an element closer than the radius).
fn wall_grid_words(model: &Model, particles: &[Particle]) -> Vec<u32> {
    let elements: Vec<WallElement<f64>> =
        device_elements(model).into_iter().map(|(_, e)| e).collect();
    if model.has_moving_walls() {
        return scan_words(elements.len());
    }
    let reach = particles
        .iter()
        .map(|p| f64::from(p.centre_radius[3]))
        .fold(model.max_radius(), f64::max);
    WallGrid::build(&elements, reach).device_words()
}

/// The wall grid's words (`WallGrid::device_words`' layout) of a grid of no
/// cells whose always-tested list is every element, in order: with a moving
/// wall the device scans all elements, as the CPU does (`Walls::gridded`),
/// since the grid holds each element at its place at t = 0.
fn scan_words(elements: usize) -> Vec<u32> {
    // dims 0 x 0 x 0, the count, origin 0 and 1 / cell 0 (as f32 bits), the
    // elements, and the one cell start of no cells.
    let mut w = vec![0, 0, 0, elements as u32, 0, 0, 0, 0];
    w.extend(0..elements as u32);
    w.push(0);
    w
}

/// The moving walls, in wall order: their motions (column k of the pose table).
fn moving_walls(model: &Model) -> Vec<WallMotion> {
    model.walls.iter().filter_map(|w| w.motion).collect()
}

/// Bytes of the pose table: the head, and a row of poses for each step a
/// submission may hold, a force evaluation first (one unused pose without moving walls).
fn wall_poses_bytes(model: &Model) -> u64 {
    let rows = (STEPS_PER_SUBMIT + 1) * moving_walls(model).len() as u64;
    (std::mem::size_of::<WallPoses>() + std::mem::size_of::<WallPose>() * rows.max(1) as usize)
        as u64
}

/// The moving walls' poses at steps `first` ..= `last`, row by row: each at
/// t = step dt in f64 (the CPU's `time()`), in f32 as the CPU's f32 backend
/// holds it (`WallMotion::pose_in`), with its quaternion (`WallPose::of`).
pub(crate) fn wall_pose_rows(model: &Model, first: u64, last: u64) -> Vec<WallPose> {
    let motions = moving_walls(model);
    (first..=last)
        .flat_map(|step| {
            let t = step as f64 * model.time_step;
            motions
                .iter()
                .map(move |m| WallPose::of(&m.pose_in::<f32>(t)))
        })
        .collect()
}

/// Writes the poses of steps `first` ..= `first + steps` into the pose table,
/// before a submission of `steps` steps starting at step `first` (its force
/// evaluation, if any, at `first`; step k's forces at `first + k`). Nothing
/// without moving walls.
pub(crate) fn write_wall_poses(gpu: &Gpu, run: &Run, model: &Model, first: u64, steps: u64) {
    let moving = moving_walls(model).len();
    if moving == 0 {
        return;
    }
    debug_assert!(steps <= STEPS_PER_SUBMIT);
    let head = WallPoses {
        first_step: first as u32,
        moving: moving as u32,
        _pad: [0; 2],
    };
    let mut bytes = bytemuck::bytes_of(&head).to_vec();
    bytes.extend_from_slice(bytemuck::cast_slice(&wall_pose_rows(
        model,
        first,
        first + steps,
    )));
    gpu.queue.write_buffer(&run.buffers.wall_poses, 0, &bytes);
}

/// Every wall's elements, in order, and the polygons' vertices.
fn wall_elements(model: &Model) -> (Vec<Wall>, Vec<[f32; 4]>) {
    let mut walls = Vec::new();
    let mut vertices = Vec::new();
    let f3 = |v: &nalgebra::Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    // Each wall's column of the pose table plus one, 0 if it stays.
    let mut moving = 0;
    let poses: Vec<u32> = model
        .walls
        .iter()
        .map(|wall| match wall.motion {
            Some(_) => {
                moving += 1;
                moving
            }
            None => 0,
        })
        .collect();
    let voxel = model.voxel_size();
    for (w, e) in &device_elements(model) {
        let wall = &model.walls[*w];
        let removed = removed_step(wall.removed_at, model.time_step);
        let material = wall.material.map_or(0, |m| m as u32 + 1);
        let pose = poses[*w];
        // Points relative to the element's origin, as the CPU holds them (walls.rs).
        let o = nalgebra::Vector3::from(element_origin(e));
        let origin = VoxelPos::from_f64(o.into(), voxel);
        let local = |v: &nalgebra::Vector3<f64>| f3(&(v - o));
        let mut device = match e {
            WallElement::Plane { point, normal } => Wall {
                normal: f3(normal),
                kind: 0,
                point: local(point),
                ..Wall::default()
            },
            WallElement::Polygon {
                vertices: vs,
                normal,
            } => {
                let first = vertices.len() as u32;
                vertices.extend(vs.iter().map(|v| {
                    let [x, y, z] = local(v);
                    [x, y, z, 0.0]
                }));
                Wall {
                    normal: f3(normal),
                    kind: 1,
                    point: local(&vs[0]),
                    first,
                    count: vs.len() as u32,
                    ..Wall::default()
                }
            }
        };
        device.removed_step = removed;
        device.material = material;
        device.pose = pose;
        device.origin_centre = origin.centre.into();
        device.origin_offset = origin.offset.into();
        walls.push(device);
    }
    (walls, vertices)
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

    /// The pose table holds, row by row from the first step, each moving wall
    /// (in wall order) at t = step dt; a fixed wall's elements point at no column.
    #[test]
    fn the_pose_table_is_each_moving_wall_at_each_steps_time() {
        let model = Model::parse(
            r#"Scene(name: "t", gravity: (0, 0, -9.81), time_step: 1e-4, end_time: 1,
            materials: [Material(name: "m", density: 1000, restitution: 0.5, friction: 0.5,
                wall_friction: 0.5, stiffness: Normal(1e4))],
            particles: [Particle(shape: Sphere(radius: 0.01), material: "m", position: (0, 0, 0.5))],
            walls: [
                (shape: Plane(point: (0, 0, 0), normal: (0, 0, 1)),
                    motion: Some(Vibrate(direction: (0, 0, 1), amplitude: 0.001, frequency: 20))),
                (shape: Plane(point: (1, 0, 0), normal: (-1, 0, 0))),
                (shape: Polygon(vertices: [(-1, -1, 1), (1, -1, 1), (0, 1, 1)]),
                    motion: Some(Rotate(axis_point: (0, 0, 1), axis: (0, 0, 1), rate: 3))),
            ])"#,
            "t",
        )
        .unwrap();
        let (walls, _) = wall_elements(&model);
        assert_eq!(walls.iter().map(|w| w.pose).collect::<Vec<_>>(), [1, 0, 2]);
        let rows = wall_pose_rows(&model, 5, 7);
        assert_eq!(rows.len(), 3 * 2);
        let motions = moving_walls(&model);
        for (r, row) in rows.chunks(2).enumerate() {
            let t = (5 + r) as f64 * 1e-4;
            for (k, pose) in row.iter().enumerate() {
                assert_eq!(*pose, WallPose::of(&motions[k].pose_in::<f32>(t)));
            }
        }
        assert_ne!(rows[0], rows[2], "the walls move between steps");
    }

    /// A large convex polygon's pieces: each within the device's vertex
    /// limit, convex (every turn the same way about the normal), of the
    /// polygon's normal, and together its area (the shoelace sum of each).
    #[test]
    fn a_large_polygon_splits_into_convex_pieces_that_tile_it() {
        let area = |vs: &[nalgebra::Vector3<f64>]| {
            (0..vs.len())
                .map(|i| vs[i].cross(&vs[(i + 1) % vs.len()]).y)
                .sum::<f64>()
                / 2.0
        };
        for n in [17, 32, 48, 49, 96, 240] {
            let vs: Vec<nalgebra::Vector3<f64>> = (0..n)
                .map(|k| {
                    let a = -2.0 * std::f64::consts::PI * k as f64 / n as f64;
                    nalgebra::Vector3::new(0.05 * a.cos(), 0.02, 0.05 * a.sin())
                })
                .collect();
            let normal = nalgebra::Vector3::y();
            let pieces = split_polygon(&vs, &normal);
            let mut total = 0.0;
            for p in &pieces {
                let WallElement::Polygon {
                    vertices,
                    normal: pn,
                } = p
                else {
                    panic!("a polygon")
                };
                assert!(vertices.len() >= 3 && vertices.len() <= MAX_POLYGON_VERTICES);
                assert_eq!(*pn, normal);
                for i in 0..vertices.len() {
                    let (a, b, c) = (
                        vertices[i],
                        vertices[(i + 1) % vertices.len()],
                        vertices[(i + 2) % vertices.len()],
                    );
                    assert!(
                        (b - a).cross(&(c - b)).dot(&normal) > 0.0,
                        "n = {n}: not convex"
                    );
                }
                total += area(vertices);
            }
            let whole = area(&vs);
            assert!(
                (total - whole).abs() < 1e-12 * whole.abs(),
                "n = {n}: pieces {total} against {whole}"
            );
        }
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
