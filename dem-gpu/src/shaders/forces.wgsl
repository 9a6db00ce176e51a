// The forces stage: each particle gathers the forces of its own contacts from
// the 27 grid cells around it (neighbours.wgsl) and from the walls
// (walls.wgsl), with no atomics: the WGSL twin of dem-cpu/src/forces.rs,
// gather. A pair is evaluated with the lower id as body a, so both particles
// compute exactly opposite forces. Reads particles, info, cell_start, sorted,
// laws, springs_old, walls; writes forces, springs_new, status (capacity).

// What the gather has summed so far for one particle.
struct Sum {
    force: vec3<f32>,
    torque: vec3<f32>,
    contacts: u32,
    // Pair contacts where this particle is body b (not in `contacts`).
    others: u32,
    ratio: f32,
    partner: u32,
    // Springs written this step (Cundall-Strack).
    springs: u32,
}

// Partners collected by the cell scan before their contacts are evaluated.
const GATHER_BATCH: u32 = 16u;

fn deeper(sum: ptr<function, Sum>, ratio: f32, partner: u32) {
    if (ratio > (*sum).ratio) {
        (*sum).ratio = ratio;
        (*sum).partner = partner;
    }
}

// Last step's spring of contact `key` of particle i (zero if new).
fn old_spring(i: u32, key: u32) -> vec3<f32> {
    let base = i * params.spring_slots;
    for (var s = 0u; s < params.spring_slots; s++) {
        let k = springs_old[base + s].key;
        if (k == key) {
            return springs_old[base + s].xi;
        }
        if (k == NONE) {
            break;
        }
    }
    return vec3<f32>(0.0);
}

fn keep_spring(i: u32, sum: ptr<function, Sum>, key: u32, xi: vec3<f32>) {
    if ((*sum).springs == params.spring_slots) {
        atomicMin(&status.capacity_id, info[i].id);
        fail(4u);
        return;
    }
    springs_new[i * params.spring_slots + (*sum).springs] = Spring(xi, key);
    (*sum).springs += 1u;
}

// Geometry of two particles of which one at least is a polyhedron, a the
// lower id at the origin and b at `rel`.
fn shaped_contact(a: Particle, sa: u32, b: Particle, sb: u32, rel: vec3<f32>) -> ContactGeometry {
    let reach = a.centre_radius.w + b.centre_radius.w;
    if (dot(rel, rel) >= reach * reach) {
        return no_contact();
    }
    // One call site per polyhedron function: each is large, and a shader
    // compiler inlines every call (minutes on a software device).
    var m: Manifold;
    if (sa == SPHERE || sb == SPHERE) {
        // The rule gives the normal from the sphere to the polyhedron: from b to a
        // when b is the sphere, else flipped.
        let sphere_is_a = sa == SPHERE;
        var poly = a;
        var ball = b;
        var shape = sa;
        var at_poly = vec3<f32>(0.0);
        var at_ball = rel;
        if (sphere_is_a) {
            poly = b;
            ball = a;
            shape = sb;
            at_poly = rel;
            at_ball = vec3<f32>(0.0);
        }
        m = polyhedron_sphere(shape, at_poly, poly.orient, at_ball, ball.centre_radius.w);
        if (sphere_is_a) {
            m.normal = -m.normal;
        }
    } else {
        m = polyhedron_polyhedron(sa, vec3<f32>(0.0), a.orient, sb, rel, b.orient);
    }
    return manifold_geometry(m);
}

// The particle as the contact law sees it, its centre at `pos` in the
// contact's frame (the CPU's `body_at`).
fn body_at(p: Particle, pos: vec3<f32>) -> Body {
    return Body(pos, p.vel_mass.w, p.vel_mass.xyz, p.omega_inertia.w, p.omega_inertia.xyz);
}

fn resolve(law: PairLaw, m_eff: f32) -> ContactLaw {
    let kn = law.kn_fixed + law.kn_per_mass * m_eff;
    let cn = law.two_zeta * sqrt(kn * m_eff);
    return ContactLaw(kn, cn, law.friction, law.rolling_friction, params.tangential,
                      kn * params.kt_ratio, cn * params.ct_ratio, params.dt, params.inv_dt,
                      law.normal_floor);
}

fn add_pair(i: u32, me: Particle, mi: Info, j: u32, sum: ptr<function, Sum>) {
    let other = particles[j];
    let oi = info[j];
    let mine = mi.id < oi.id;
    var a = me;
    var ia = mi;
    var b = other;
    var ib = oi;
    if (!mine) {
        a = other;
        ia = oi;
        b = me;
        ib = mi;
    }
    // In a's frame: a at the origin, b at the relative vector (position.wgsl).
    let rel = particle_relative(a, b);
    var geo: ContactGeometry;
    if (ia.shape == SPHERE && ib.shape == SPHERE) {
        geo = sphere_sphere(vec3<f32>(0.0), a.centre_radius.w, rel, b.centre_radius.w);
    } else {
        geo = shaped_contact(a, ia.shape, b, ib.shape, rel);
    }
    if (!geo.hit) {
        return;
    }
    let ma = a.vel_mass.w;
    let mb = b.vel_mass.w;
    let m_eff = effective_mass(ma, mb);
    let law = resolve(laws[ia.material * params.n_materials + ib.material], m_eff);
    var spring = vec3<f32>(0.0);
    if (params.tangential == 1u) {
        spring = old_spring(i, oi.id);
    }
    let f = contact_force(geo, body_at(a, vec3<f32>(0.0)), body_at(b, rel), false, m_eff, law, spring);
    if (params.tangential == 1u) {
        keep_spring(i, sum, oi.id, f.spring);
    }
    if (mine) {
        (*sum).force += f.force_on_a;
        (*sum).torque += f.torque_on_a;
        (*sum).contacts += 1u;
        deeper(sum, geo.overlap / min(a.centre_radius.w, b.centre_radius.w), oi.id);
    } else {
        (*sum).force -= f.force_on_a;
        (*sum).torque += f.torque_on_b;
        (*sum).others += 1u;
    }
}

@compute @workgroup_size(64)
fn forces_gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= params.n || halted()) {
        return;
    }
    let mi = info[i];
    if (mi.alive == 0u) {
        return;
    }
    let me = particles[i];
    var sum = Sum(params.gravity * me.vel_mass.w, vec3<f32>(0.0), 0u, 0u, 0.0, NONE, 0u);
    // Two phases, in batches: a cheap scan of the 27 cells collects the
    // partners whose bounding spheres overlap this particle's, then one call
    // site evaluates them in the scan's order (the sums' order, so the bits,
    // are those of evaluating every neighbour in turn). On a device that runs
    // every branch under a lane mask (lavapipe: an `if` is not a jump, a loop
    // body runs at least once), the contact functions then run once per
    // batch, not once per neighbour; on a GPU the lanes of a warp stay
    // together through them (docs/BENCHMARKS.md, "The GPU backend").
    let c = cell_of_pos(particle_position(me));
    var batch: array<u32, GATHER_BATCH>;
    // The scan's place: the next of the 27 cells (dz, dy, dx from -1 to 1,
    // dx fastest), and the current cell's remaining range in `sorted`.
    var cell = 0u;
    var cc = c;
    var k = 0u;
    var end = 0u;
    loop {
        var n_batch = 0u;
        while (n_batch < GATHER_BATCH) {
            if (k == end) {
                if (cell == 27u) {
                    break;
                }
                cc = c + vec3<i32>(i32(cell % 3u) - 1, i32(cell / 3u % 3u) - 1, i32(cell / 9u) - 1);
                let b = bucket(cc);
                k = cell_start[b];
                end = cell_start[b + 1u];
                cell += 1u;
                continue;
            }
            let j = sorted[k];
            k += 1u;
            // The position alone (32 of the particle's 80 bytes).
            let other = VoxelPos(particles[j].centre_radius.xyz, particles[j].offset.xyz);
            let other_radius = particles[j].centre_radius.w;
            if (j == i || any(cell_of_pos(voxel_approx(other)) != cc)) {
                continue;
            }
            // The test every contact function starts with (the bounding
            // spheres apart: no contact), in the same arithmetic (written
            // as its negation so that a NaN passes on, as it did).
            let d = voxel_relative(other, particle_place(me));
            let reach = me.centre_radius.w + other_radius;
            if (!(dot(d, d) >= reach * reach)) {
                batch[n_batch] = j;
                n_batch += 1u;
            }
        }
        for (var m = 0u; m < n_batch; m++) {
            add_pair(i, me, mi, batch[m], &sum);
        }
        if (k == end && cell == 27u) {
            break;
        }
    }
    begin_wall_hits();
    if (mi.shape == SPHERE) {
        add_sphere_walls(i, me, mi, &sum);
    } else {
        add_polyhedron_walls(i, me, mi, &sum);
    }
    end_wall_hits(i);
    if (params.tangential == 1u && sum.springs < params.spring_slots) {
        springs_new[i * params.spring_slots + sum.springs].key = NONE;
    }
    forces[i] = Force(sum.force, sum.contacts, sum.torque, sum.ratio, sum.partner, sum.others, 0u, 0u);
}
