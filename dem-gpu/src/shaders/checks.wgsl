// The checks stage: what stops a run on runaway numerics, as dem-cpu's
// checks do (dem-cpu/src/checks.rs: check_overlap, check_energy; non-finite ids from drifts and
// half_kicks). The non-finite and overlap tests run inside the integrate
// kernels, on the values they have just made; the energy sums are a kernel of
// their own, run every ENERGY_CHECK_EVERY steps and by query, and summed on
// the host (readback.rs). Reads particles, info, forces; writes status
// (failure bits, nan_id, overlap_bits, the guards' steps and ids) and partials (per-workgroup sums).

fn finite(v: vec3<f32>) -> bool {
    // On the bits: a shader compiler may assume no NaN and fold comparisons away.
    let exponent = bitcast<vec3<u32>>(v) & vec3<u32>(0x7f800000u);
    return all(exponent != vec3<u32>(0x7f800000u));
}

// A non-finite value in the motion of particle `id`: the lowest such id is reported.
fn flag_non_finite(id: u32) {
    atomicMin(&status.nan_id, id);
    fail(1u);
}

// An overlap beyond the limit: the deepest ratio is reported (as u32 bits:
// positive f32s order as their bits do).
fn check_overlap(f: Force) {
    // The running peak: a plain load first, so the atomic runs only when the
    // peak actually rises (rarely, once a bed has settled).
    if (f.ratio > bitcast<f32>(atomicLoad(&status.peak_bits))) {
        atomicMax(&status.peak_bits, bitcast<u32>(f.ratio));
    }
    if (f.ratio > params.max_overlap) {
        atomicMax(&status.overlap_bits, bitcast<u32>(f.ratio));
        fail(2u);
    }
}

// The guards (dem-cpu's half_kicks with `guarded`, check_guards): a particle
// outside the domain, or with m v^2 beyond twice the largest kinetic energy.
// Each records the first step it tripped and the lowest id at that step;
// unless the scene says warn, it also fails the step.
fn check_guards(id: u32, pos: vec3<f32>, vel: vec3<f32>, mass: f32) {
    let step = atomicLoad(&status.step);
    if (any(pos < params.domain_min) || any(pos > params.domain_max)) {
        let first = atomicMin(&status.domain_step, step);
        if (first >= step) {
            atomicMin(&status.domain_id, id);
            if (params.warn_only == 0u) {
                fail(16u);
            }
        }
    }
    if (mass * dot(vel, vel) > params.two_max_kinetic) {
        let first = atomicMin(&status.speed_step, step);
        if (first >= step) {
            atomicMin(&status.speed_id, id);
            if (params.warn_only == 0u) {
                fail(32u);
            }
        }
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
    return -(p.vel_mass.w * dot(params.gravity, particle_position(p)));
}

// Per-workgroup sums of (kinetic energy, potential energy, contacts, particles).
var<workgroup> reduce_tmp: array<vec4<f32>, 64>;

@compute @workgroup_size(64)
fn checks_energy_sums(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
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
