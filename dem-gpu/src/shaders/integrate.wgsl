// The integrate stage: the step's clock and the kicks and drift over every
// particle (velocity Verlet: half kicks on both sides of the forces;
// symplectic Euler: a whole kick before the drift, none after). The twin of
// dem-cpu's integrate stage (dem-cpu/src/integrate.rs: kicks, drifts, then
// kicks after the forces, in the order of lib.rs step_once), on
// integrator.wgsl (the twin of dem-core/src/physics/integrator.rs).
// Reads forces, info; writes particles (motion), status (step, failure bits).
// The second kick also runs the step's overlap check (checks.wgsl) on the
// forces it reads: one kernel, as the CPU checks right after its second kick.

@compute @workgroup_size(1)
fn integrate_clock() {
    if (atomicLoad(&status.failed) != 0u) {
        atomicStore(&status.stopped, 1u);
        return;
    }
    atomicAdd(&status.step, 1u);
}

// A kick over half_dt of particle p by its force f (the CPU's kicks): the
// isotropic kick, or the spin kick of a body whose moments differ.
fn kick(p: Particle, f: Force, per_mass: vec4<f32>, half_dt: f32) -> Motion {
    let mass = p.vel_mass.w;
    // The drift moves `pos` from the origin: it comes out as the step's
    // displacement, which the voxels then take (position.wgsl).
    var m = Motion(vec3<f32>(0.0), p.vel_mass.xyz, p.omega_inertia.xyz, p.orient);
    if (per_mass.w == 0.0) {
        return half_kick(m, f.force, f.torque, 1.0 / mass, 1.0 / p.omega_inertia.w, half_dt);
    }
    m.vel = m.vel + f.force * (half_dt / mass);
    m.omega = half_kick_spin(m.omega, f.torque, m.orient, 1.0 / (per_mass.xyz * mass), half_dt);
    return m;
}

// The first kick and the drift (the CPU's kicks then drifts).
@compute @workgroup_size(64)
fn integrate_kick_drift(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= params.n || stopped() || info[i].alive == 0u) {
        return;
    }
    let p = particles[i];
    let mass = p.vel_mass.w;
    let per_mass = anisotropy(info[i].shape);
    var m = kick(p, forces[i], per_mass, kick_lengths(params.integrator, params.dt).x);
    if (per_mass.w == 0.0) {
        m = drift(m, params.dt);
    } else {
        m.pos = m.pos + m.vel * params.dt;
        m = free_rotation(m, per_mass.xyz * mass, params.dt);
    }
    let place = voxel_advance(particle_place(p), m.pos, params.voxel);
    particles[i] = Particle(vec4<f32>(place.centre, p.centre_radius.w), vec4<f32>(m.vel, mass),
                            vec4<f32>(m.omega, p.omega_inertia.w), m.orient,
                            vec4<f32>(place.offset, 0.0));
    if (!(finite(voxel_approx(place)) && finite(m.vel) && finite(m.omega))) {
        flag_non_finite(info[i].id);
    }
}

// The kick after the forces (velocity Verlet's second half; symplectic Euler
// has none), then the checks of the step (the CPU's kicks with the guards,
// check_guards and check_overlap): after the sinks, so that a particle a sink
// took out never trips the domain.
@compute @workgroup_size(64)
fn integrate_kick_check(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= params.n || halted() || info[i].alive == 0u) {
        return;
    }
    let p = particles[i];
    let f = forces[i];
    let mass = p.vel_mass.w;
    let after = kick_lengths(params.integrator, params.dt).y;
    var vel = p.vel_mass.xyz;
    var finite_state = true;
    if (after > 0.0) {
        let m = kick(p, f, anisotropy(info[i].shape), after);
        particles[i].vel_mass = vec4<f32>(m.vel, mass);
        particles[i].omega_inertia = vec4<f32>(m.omega, p.omega_inertia.w);
        vel = m.vel;
        finite_state = finite(m.vel) && finite(m.omega);
    }
    if (!finite_state) {
        flag_non_finite(info[i].id);
    } else {
        check_guards(info[i].id, particle_position(p), vel, mass);
    }
    check_overlap(f);
}
