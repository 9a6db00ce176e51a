// The step's buffers: the WGSL structs and @group/@binding declarations that
// every stage's kernels share. The twin of layout.rs: each struct here is a
// `#[repr(C)]` Pod struct there, field for field (layout.rs tests the sizes),
// and the binding numbers are those of upload/mod.rs (`upload`, which binds the
// buffers in this order) and pipelines.rs (`bind_group_layouts`). Also the
// few helpers every stage's kernels use: the thread index, the stop flags,
// a shape's moments. Reads and writes nothing itself.

struct Params {
    gravity: vec3<f32>,
    dt: f32,
    // Particle slots (removed particles keep theirs, marked not alive).
    n: u32,
    // Grid buckets (a power of two) and 1 / cell width.
    cells: u32,
    inv_cell: f32,
    inv_dt: f32,
    n_walls: u32,
    n_sinks: u32,
    n_materials: u32,
    max_overlap: f32,
    // 0: stick-slip; 1: Cundall-Strack with these ratios.
    tangential: u32,
    kt_ratio: f32,
    ct_ratio: f32,
    // Spring slots per particle (Cundall-Strack), else 0.
    spring_slots: u32,
    // The grid's origin (the middle of the particles at the start): cells are
    // counted from it, so that f32 rounding of far coordinates stays small.
    grid_origin: vec3<f32>,
    // 0: velocity Verlet; 1: symplectic Euler (integrator.wgsl, kick_lengths).
    integrator: u32,
    // The run-time guards (dem-core model/guards.rs): the domain, open sides
    // at the largest f32; twice the largest kinetic energy; 1 to warn, not stop.
    domain_min: vec3<f32>,
    two_max_kinetic: f32,
    domain_max: vec3<f32>,
    warn_only: u32,
    // The voxel of the positions (position.wgsl), m.
    voxel: f32,
    _pad_voxel0: u32,
    _pad_voxel1: u32,
    _pad_voxel2: u32,
}

// The position is a voxel's centre and an offset from it (position.wgsl);
// offset.w is unused.
struct Particle {
    centre_radius: vec4<f32>,
    vel_mass: vec4<f32>,
    omega_inertia: vec4<f32>,
    orient: vec4<f32>,
    offset: vec4<f32>,
}

struct Info {
    id: u32,
    material: u32,
    // Index into poly_shapes, or SPHERE.
    shape: u32,
    alive: u32,
}

struct Force {
    force: vec3<f32>,
    // Contacts counted once: pairs where this particle has the lower id, and walls.
    contacts: u32,
    torque: vec3<f32>,
    // The deepest of those contacts' overlaps / the smaller radius, and with whom.
    ratio: f32,
    partner: u32,
    // Pair contacts where this particle has the higher id: with `contacts`, all
    // the contacts it is in (State::contact_counts).
    others: u32,
    _pad1: u32,
    _pad2: u32,
}

struct Wall {
    normal: vec3<f32>,
    // 0: plane; 1: polygon.
    kind: u32,
    point: vec3<f32>,
    first: u32,
    count: u32,
    // The step from which the element's wall is gone (a gate); u32 max if never.
    removed_step: u32,
    // The wall's material plus one; 0: none (the particle's wall coefficients).
    material: u32,
    // The wall's column of the pose table plus one; 0: a fixed wall.
    pose: u32,
    // The origin of the element's frame (position.wgsl): `point` and the
    // vertices are relative to it.
    origin_centre: vec3<f32>,
    _pad_origin0: u32,
    origin_offset: vec3<f32>,
    _pad_origin1: u32,
}

// The moving walls' poses (WallPose: wall_motion.wgsl), one row of `moving`
// per step from `first_step` (the host writes them before each submission).
struct WallPoses {
    first_step: u32,
    moving: u32,
    _pad0: u32,
    _pad1: u32,
    rows: array<WallPose>,
}

struct Sink {
    point: vec4<f32>,
    normal: vec4<f32>,
}

struct PairLaw {
    kn_fixed: f32,
    kn_per_mass: f32,
    two_zeta: f32,
    friction: f32,
    rolling_friction: f32,
    // 0: the clamped normal force; the most negative f32: the linear one.
    normal_floor: f32,
    _pad1: f32,
    _pad2: f32,
}

struct Status {
    step: atomic<u32>,
    // Bits: 1 a non-finite value, 2 an overlap beyond the limit, 4 spring slots
    // full, 8 more wall contacts than the gather holds, 16 a particle outside
    // the domain, 32 a particle too fast (16 and 32 not set in warn mode).
    failed: atomic<u32>,
    // Set by the clock of the step after a failure: every kernel then does nothing.
    stopped: atomic<u32>,
    nan_id: atomic<u32>,
    overlap_bits: atomic<u32>,
    // The lowest id of a particle whose springs or wall contacts overflowed.
    capacity_id: atomic<u32>,
    discharged: atomic<u32>,
    // The deepest overlap ratio since the start (f32 bits, as overlap_bits).
    peak_bits: atomic<u32>,
    // The first step a guard tripped (NONE if never), and the lowest id that
    // tripped it at that step: the domain, then the speed.
    domain_step: atomic<u32>,
    domain_id: atomic<u32>,
    speed_step: atomic<u32>,
    speed_id: atomic<u32>,
    // How many of the poured particles have entered (pour.wgsl), and the
    // first due one whose place is taken this step (NONE between steps).
    pour_next: u32,
    pour_blocked: atomic<u32>,
    _pad2: u32,
    _pad3: u32,
}

struct Discharge {
    step: u32,
    id: u32,
    mass: f32,
    energy: f32,
}

struct Spring {
    xi: vec3<f32>,
    key: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> particles: array<Particle>;
@group(0) @binding(2) var<storage, read_write> info: array<Info>;
@group(0) @binding(3) var<storage, read_write> forces: array<Force>;
@group(0) @binding(4) var<storage, read_write> cell_of: array<u32>;
@group(0) @binding(5) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> cell_start: array<u32>;
@group(0) @binding(7) var<storage, read_write> cell_fill: array<atomic<u32>>;
@group(0) @binding(8) var<storage, read_write> sorted: array<u32>;
@group(0) @binding(9) var<storage, read_write> block_sums: array<u32>;
@group(0) @binding(10) var<storage, read_write> walls: array<Wall>;
@group(0) @binding(11) var<storage, read_write> wall_vertices: array<vec4<f32>>;
@group(0) @binding(12) var<storage, read_write> sinks: array<Sink>;
@group(0) @binding(13) var<storage, read_write> laws: array<PairLaw>;
@group(0) @binding(14) var<storage, read_write> status: Status;
@group(0) @binding(15) var<storage, read_write> discharges: array<Discharge>;
@group(0) @binding(16) var<storage, read_write> partials: array<vec4<f32>>;
@group(0) @binding(17) var<storage, read_write> springs_old: array<Spring>;
@group(0) @binding(18) var<storage, read_write> springs_new: array<Spring>;
// The wall grid (wall_grid.wgsl): the elements near each point, as u32 words.
@group(0) @binding(19) var<storage, read_write> wall_grid: array<u32>;
// The moving walls' poses (moving_walls.wgsl); one unused row without them.
@group(0) @binding(20) var<storage, read_write> wall_poses: WallPoses;
// The pour (pour.wgsl): the count of poured particles, then each one's entry step.
@group(0) @binding(21) var<storage, read_write> pour: array<u32>;
// One wall contact of a particle (wall_loads.wgsl); `count` is used in the
// particle's first slot only.
struct WallHit {
    force: vec3<f32>,
    element: u32,
    torque: vec3<f32>,
    count: u32,
}
@group(0) @binding(22) var<storage, read_write> wall_hits: array<WallHit>;

const NONE: u32 = 0xffffffffu;
const SPHERE: u32 = 0xffffffffu;
const WALL_KEY: u32 = 0x80000000u;

// A particle's position (position.wgsl), and rounded to f32 for cells,
// sinks, bounds and energies, which need no more than that.
fn particle_place(p: Particle) -> VoxelPos {
    return VoxelPos(p.centre_radius.xyz, p.offset.xyz);
}

fn particle_position(p: Particle) -> vec3<f32> {
    return voxel_approx(particle_place(p));
}

// b's centre less a's, accurate to the spacing of the difference.
fn particle_relative(a: Particle, b: Particle) -> vec3<f32> {
    return voxel_relative(particle_place(a), particle_place(b));
}

fn thread_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * 64u;
}

fn stopped() -> bool {
    return atomicLoad(&status.stopped) != 0u;
}

// Stopped, or a non-finite value found by this step's drift: the CPU stops
// right after the drift, so the rest of the step does not run either.
fn halted() -> bool {
    return stopped() || (atomicLoad(&status.failed) & 1u) != 0u;
}

fn fail(bit: u32) {
    atomicOr(&status.failed, bit);
}

// Principal moments per mass of an anisotropic polyhedron, or w = 0.
fn anisotropy(shape: u32) -> vec4<f32> {
    if (shape == SPHERE) {
        return vec4<f32>(0.0);
    }
    return shape_inertia_per_mass(shape);
}
