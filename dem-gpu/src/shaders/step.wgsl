// The step's buffers and kernels. One step is, in order (backend.rs, encode_step):
// clock, kick_drift, sinks, grid_clear, grid_count, scan_blocks, scan_sums,
// scan_add, grid_scatter, grid_sort, gather, kick_check: the CPU backend's
// step loop (dem-cpu/src/lib.rs, step_once) stage by stage. Buffer layouts
// mirror the Pod structs of layout.rs.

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
    _pad: f32,
}

struct Particle {
    pos_radius: vec4<f32>,
    vel_mass: vec4<f32>,
    omega_inertia: vec4<f32>,
    orient: vec4<f32>,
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
    _pad0: u32,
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
    _pad0: u32,
    _pad1: u32,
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
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

struct Status {
    step: atomic<u32>,
    // Bits: 1 a non-finite value, 2 an overlap beyond the limit, 4 spring slots
    // full, 8 more wall contacts than the gather holds.
    failed: atomic<u32>,
    // Set by the clock of the step after a failure: every kernel then does nothing.
    stopped: atomic<u32>,
    nan_id: atomic<u32>,
    overlap_bits: atomic<u32>,
    // The lowest id of a particle whose springs or wall contacts overflowed.
    capacity_id: atomic<u32>,
    discharged: atomic<u32>,
    _pad: u32,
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

const NONE: u32 = 0xffffffffu;
const SPHERE: u32 = 0xffffffffu;
const WALL_KEY: u32 = 0x80000000u;
const MAX_WALL_TOUCHES: u32 = 8u;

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

fn body_of(p: Particle) -> Body {
    return Body(p.pos_radius.xyz, p.vel_mass.w, p.vel_mass.xyz, p.omega_inertia.w, p.omega_inertia.xyz);
}

fn resolve(law: PairLaw, m_eff: f32) -> ContactLaw {
    let kn = law.kn_fixed + law.kn_per_mass * m_eff;
    let cn = law.two_zeta * sqrt(kn * m_eff);
    return ContactLaw(kn, cn, law.friction, law.rolling_friction, params.tangential,
                      kn * params.kt_ratio, cn * params.ct_ratio, params.dt, params.inv_dt);
}

// Principal moments per mass of an anisotropic polyhedron, or w = 0.
fn anisotropy(shape: u32) -> vec4<f32> {
    if (shape == SPHERE) {
        return vec4<f32>(0.0);
    }
    return shape_inertia_per_mass(shape);
}

fn finite(v: vec3<f32>) -> bool {
    // On the bits: a shader compiler may assume no NaN and fold comparisons away.
    let exponent = bitcast<vec3<u32>>(v) & vec3<u32>(0x7f800000u);
    return all(exponent != vec3<u32>(0x7f800000u));
}

@compute @workgroup_size(1)
fn clock() {
    if (atomicLoad(&status.failed) != 0u) {
        atomicStore(&status.stopped, 1u);
        return;
    }
    atomicAdd(&status.step, 1u);
}

// A half kick of particle p by its force f (the CPU's half_kicks): the
// isotropic kick, or the spin kick of a body whose moments differ.
fn kick(p: Particle, f: Force, per_mass: vec4<f32>) -> Motion {
    let mass = p.vel_mass.w;
    let half_dt = 0.5 * params.dt;
    var m = Motion(p.pos_radius.xyz, p.vel_mass.xyz, p.omega_inertia.xyz, p.orient);
    if (per_mass.w == 0.0) {
        return half_kick(m, f.force, f.torque, 1.0 / mass, 1.0 / p.omega_inertia.w, half_dt);
    }
    m.vel = m.vel + f.force * (half_dt / mass);
    m.omega = half_kick_spin(m.omega, f.torque, m.orient, 1.0 / (per_mass.xyz * mass), half_dt);
    return m;
}

// First half kick and drift (the CPU's half_kicks then drifts).
@compute @workgroup_size(64)
fn kick_drift(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= params.n || stopped() || info[i].alive == 0u) {
        return;
    }
    let p = particles[i];
    let mass = p.vel_mass.w;
    let per_mass = anisotropy(info[i].shape);
    var m = kick(p, forces[i], per_mass);
    if (per_mass.w == 0.0) {
        m = drift(m, params.dt);
    } else {
        m.pos = m.pos + m.vel * params.dt;
        m = free_rotation(m, per_mass.xyz * mass, params.dt);
    }
    particles[i] = Particle(vec4<f32>(m.pos, p.pos_radius.w), vec4<f32>(m.vel, mass),
                            vec4<f32>(m.omega, p.omega_inertia.w), m.orient);
    if (!(finite(m.pos) && finite(m.vel) && finite(m.omega))) {
        atomicMin(&status.nan_id, info[i].id);
        fail(1u);
    }
}

fn kinetic_energy(p: Particle, shape: u32) -> f32 {
    let mass = p.vel_mass.w;
    let w = p.omega_inertia.xyz;
    var spin = p.omega_inertia.w * dot(w, w);
    let per_mass = anisotropy(shape);
    if (per_mass.w != 0.0) {
        let wb = quat_rotate_inv(p.orient, w);
        spin = dot(wb * wb, per_mass.xyz) * mass;
    }
    return 0.5 * mass * dot(p.vel_mass.xyz, p.vel_mass.xyz) + 0.5 * spin;
}

fn potential_energy(p: Particle) -> f32 {
    return -(p.vel_mass.w * dot(params.gravity, p.pos_radius.xyz));
}

// Particles behind a sink leave, logged with their mechanical energy.
@compute @workgroup_size(64)
fn sinks_remove(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= params.n || halted() || info[i].alive == 0u) {
        return;
    }
    let p = particles[i];
    var behind = false;
    for (var s = 0u; s < params.n_sinks; s++) {
        if (dot(p.pos_radius.xyz - sinks[s].point.xyz, sinks[s].normal.xyz) < 0.0) {
            behind = true;
        }
    }
    if (!behind) {
        return;
    }
    info[i].alive = 0u;
    let k = atomicAdd(&status.discharged, 1u);
    let energy = kinetic_energy(p, info[i].shape) + potential_energy(p);
    discharges[k] = Discharge(atomicLoad(&status.step), info[i].id, p.vel_mass.w, energy);
}

// Second half kick, then the checks of the step (the CPU's half_kicks and check_overlap).
@compute @workgroup_size(64)
fn kick_check(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= params.n || halted() || info[i].alive == 0u) {
        return;
    }
    let p = particles[i];
    let f = forces[i];
    let mass = p.vel_mass.w;
    let m = kick(p, f, anisotropy(info[i].shape));
    particles[i].vel_mass = vec4<f32>(m.vel, mass);
    particles[i].omega_inertia = vec4<f32>(m.omega, p.omega_inertia.w);
    if (!(finite(m.vel) && finite(m.omega))) {
        atomicMin(&status.nan_id, info[i].id);
        fail(1u);
    }
    if (f.ratio > params.max_overlap) {
        atomicMax(&status.overlap_bits, bitcast<u32>(f.ratio));
        fail(2u);
    }
}

// Per-workgroup sums of (kinetic energy, potential energy, contacts, particles).
var<workgroup> reduce_tmp: array<vec4<f32>, 64>;

@compute @workgroup_size(64)
fn reduce(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
          @builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3<u32>) {
    let i = thread_index(gid, nwg);
    var v = vec4<f32>(0.0);
    if (i < params.n) {
        if (info[i].alive != 0u) {
            let p = particles[i];
            v = vec4<f32>(kinetic_energy(p, info[i].shape), potential_energy(p), f32(forces[i].contacts), 1.0);
        }
    }
    reduce_tmp[lid] = v;
    for (var off = 32u; off > 0u; off = off / 2u) {
        workgroupBarrier();
        if (lid < off) {
            reduce_tmp[lid] = reduce_tmp[lid] + reduce_tmp[lid + off];
        }
    }
    if (lid == 0u) {
        partials[wid.x + wid.y * nwg.x] = reduce_tmp[0];
    }
}
