// The sinks stage: particles behind a sink plane leave the simulation, each
// logged with its step, mass and mechanical energy. The twin of dem-cpu's
// sinks stage (dem-cpu/src/sinks.rs, apply_sinks). Reads particles, sinks, status.step; writes
// info.alive, discharges, status.discharged.

// Particles behind a sink leave, logged with their mechanical energy.
@compute @workgroup_size(64)
fn sinks_remove(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= params.n || halted() || info[i].alive == 0u) {
        return;
    }
    let p = particles[i];
    let x = particle_position(p);
    var behind = false;
    for (var s = 0u; s < params.n_sinks; s++) {
        if (dot(x - sinks[s].point.xyz, sinks[s].normal.xyz) < 0.0) {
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
