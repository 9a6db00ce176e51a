// The pour, at the start of a step (after the clock, before the first kick):
// the twin of dem-cpu/src/pour.rs (docs/DESIGN.md, "Pouring"). Every poured
// particle has a slot from the upload, the last slots in the order of entry,
// not alive until it enters; `pour` holds their count and each one's entry
// step. The particles due by this step (entry step <= the step's start, the
// CPU's `steps` before its clock) enter in order, each unless its place is
// taken (its sphere overlaps that of a particle in the simulation or of one
// entering before it); then it and every one after it wait for a later step.
// An entrant's force is its weight, its torque zero, as the CPU gives it (it
// has no contact); its springs are empty (a slot not alive writes none).
// Reads pour, particles, info, status.step; writes info.alive, forces,
// status.pour_next and status.pour_blocked.

// The slot of poured particle k: the pour's slots are the last ones.
fn pour_slot(k: u32) -> u32 {
    return params.n - pour[0] + k;
}

// The end of the poured particles due at step s: those from pour_next with
// an entry step <= s (entry steps ascend).
fn pour_due_end(s: u32) -> u32 {
    var k = status.pour_next;
    let count = pour[0];
    while (k < count && pour[1u + k] <= s) {
        k += 1u;
    }
    return k;
}

// A particle's bounding sphere (centre, radius).
fn placed_sphere(p: Particle) -> vec4<f32> {
    return vec4<f32>(particle_position(p), p.centre_radius.w);
}

// Whether two spheres (centre, radius) overlap: the CPU's place-taken test.
fn pour_overlap(a: vec4<f32>, b: vec4<f32>) -> bool {
    let d = a.xyz - b.xyz;
    let reach = a.w + b.w;
    return dot(d, d) < reach * reach;
}

// Each particle in the simulation marks the first due entrant whose place it
// takes; each due entrant, the first place an earlier entrant takes: the
// first of all is where the CPU's ordered pass stops.
@compute @workgroup_size(64)
fn integrate_pour_check(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= params.n || stopped()) {
        return;
    }
    let next = status.pour_next;
    let end = pour_due_end(atomicLoad(&status.step) - 1u);
    if (end == next) {
        return;
    }
    let me = placed_sphere(particles[i]);
    if (info[i].alive != 0u) {
        for (var j = next; j < end; j++) {
            if (pour_overlap(me, placed_sphere(particles[pour_slot(j)]))) {
                atomicMin(&status.pour_blocked, j);
                return;
            }
        }
        return;
    }
    let base = params.n - pour[0];
    if (i < base + next || i >= base + end) {
        return;
    }
    let mine = i - base;
    for (var j = next; j < mine; j++) {
        if (pour_overlap(me, placed_sphere(particles[pour_slot(j)]))) {
            atomicMin(&status.pour_blocked, mine);
            return;
        }
    }
}

// The due entrants before the first whose place is taken enter.
@compute @workgroup_size(1)
fn integrate_pour_enter() {
    if (stopped()) {
        return;
    }
    let next = status.pour_next;
    let stop = min(pour_due_end(atomicLoad(&status.step) - 1u), atomicLoad(&status.pour_blocked));
    for (var j = next; j < stop; j++) {
        let k = pour_slot(j);
        info[k].alive = 1u;
        forces[k] = Force(params.gravity * particles[k].vel_mass.w, 0u, vec3<f32>(0.0), 0.0, NONE, 0u, 0u, 0u);
    }
    status.pour_next = max(stop, next);
    atomicStore(&status.pour_blocked, NONE);
}
