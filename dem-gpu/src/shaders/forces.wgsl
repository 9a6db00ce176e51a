// The force stage: each particle gathers the forces of its own contacts from
// the 27 grid cells around it and from the walls (no atomics): the WGSL twin
// of dem-cpu/src/forces.rs, gather. A pair is evaluated with the lower id as
// body a, so both particles compute exactly opposite forces.

// What the gather has summed so far for one particle.
struct Sum {
    force: vec3<f32>,
    torque: vec3<f32>,
    contacts: u32,
    ratio: f32,
    partner: u32,
    // Springs written this step (Cundall-Strack).
    springs: u32,
}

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

// Geometry of two particles of which one at least is a polyhedron, a the lower id.
fn shaped_contact(a: Particle, sa: u32, b: Particle, sb: u32) -> ContactGeometry {
    let reach = a.pos_radius.w + b.pos_radius.w;
    let d = a.pos_radius.xyz - b.pos_radius.xyz;
    if (dot(d, d) >= reach * reach) {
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
        if (sphere_is_a) {
            poly = b;
            ball = a;
            shape = sb;
        }
        m = polyhedron_sphere(shape, poly.pos_radius.xyz, poly.orient, ball.pos_radius.xyz, ball.pos_radius.w);
        if (sphere_is_a) {
            m.normal = -m.normal;
        }
    } else {
        m = polyhedron_polyhedron(sa, a.pos_radius.xyz, a.orient, sb, b.pos_radius.xyz, b.orient);
    }
    return manifold_geometry(m);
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
    var geo: ContactGeometry;
    if (ia.shape == SPHERE && ib.shape == SPHERE) {
        geo = sphere_sphere(a.pos_radius.xyz, a.pos_radius.w, b.pos_radius.xyz, b.pos_radius.w);
    } else {
        geo = shaped_contact(a, ia.shape, b, ib.shape);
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
    let f = contact_force(geo, body_of(a), body_of(b), false, m_eff, law, spring);
    if (params.tangential == 1u) {
        keep_spring(i, sum, oi.id, f.spring);
    }
    if (mine) {
        (*sum).force += f.force_on_a;
        (*sum).torque += f.torque_on_a;
        (*sum).contacts += 1u;
        deeper(sum, geo.overlap / min(a.pos_radius.w, b.pos_radius.w), oi.id);
    } else {
        (*sum).force -= f.force_on_a;
        (*sum).torque += f.torque_on_b;
    }
}

fn add_wall_contact(i: u32, me: Particle, mi: Info, e: u32, geo: ContactGeometry, sum: ptr<function, Sum>) {
    let mass = me.vel_mass.w;
    let law = resolve(laws[params.n_materials * params.n_materials + mi.material], mass);
    let key = WALL_KEY | e;
    var spring = vec3<f32>(0.0);
    if (params.tangential == 1u) {
        spring = old_spring(i, key);
    }
    let wall = Body(vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0.0, vec3<f32>(0.0));
    let f = contact_force(geo, body_of(me), wall, true, mass, law, spring);
    if (params.tangential == 1u) {
        keep_spring(i, sum, key, f.spring);
    }
    (*sum).force += f.force_on_a;
    (*sum).torque += f.torque_on_a;
    (*sum).contacts += 1u;
    deeper(sum, geo.overlap / me.pos_radius.w, key);
}

fn wall_present(e: u32) -> bool {
    return atomicLoad(&status.step) < walls[e].removed_step;
}

fn load_polygon(e: u32, v: ptr<function, Polygon>) -> u32 {
    let w = walls[e];
    for (var k = 0u; k < w.count; k++) {
        (*v)[k] = wall_vertices[w.first + k].xyz;
    }
    return w.count;
}

struct WallTouch {
    element: u32,
    geo: ContactGeometry,
    region: u32,
}

// A sphere's wall contacts, de-duplicated across all walls as the CPU's
// Walls::contacts does: faces first; an edge or vertex touch counts only if its
// point is not on a polygon already touched by its face, nor the point of a
// touch already counted.
fn add_sphere_walls(i: u32, me: Particle, mi: Info, sum: ptr<function, Sum>) {
    let pos = me.pos_radius.xyz;
    let r = me.pos_radius.w;
    var touches: array<WallTouch, 8>;
    var count = 0u;
    var poly: Polygon;
    for (var e = 0u; e < params.n_walls; e++) {
        if (!wall_present(e)) {
            continue;
        }
        let w = walls[e];
        var t = WallTouch(e, no_contact(), REGION_FACE);
        if (w.kind == 0u) {
            t.geo = sphere_plane(pos, r, w.point, w.normal);
        } else {
            let n = load_polygon(e, &poly);
            let touch = sphere_polygon(pos, r, &poly, n, w.normal);
            t.geo = touch.geo;
            t.region = touch.region;
        }
        if (t.geo.hit) {
            if (count == MAX_WALL_TOUCHES) {
                atomicMin(&status.capacity_id, mi.id);
                fail(8u);
                break;
            }
            touches[count] = t;
            count += 1u;
        }
    }
    if (count == 1u) {
        add_wall_contact(i, me, mi, touches[0].element, touches[0].geo, sum);
        return;
    }
    // Two closest points on a shared edge differ by rounding of the coordinates.
    let tol = max(r * 1e-6, (length(pos) + r) * 1.1920929e-7 * 64.0);
    var kept: array<u32, 8>;
    var n_kept = 0u;
    for (var round = 0u; round < 2u; round++) {
        for (var k = 0u; k < count; k++) {
            let t = touches[k];
            let is_face = t.region == REGION_FACE;
            if (is_face != (round == 0u)) {
                continue;
            }
            let q = t.geo.point + t.geo.normal * (t.geo.overlap * 0.5);
            var duplicate = false;
            for (var m = 0u; m < n_kept; m++) {
                let kt = touches[kept[m]];
                let qk = kt.geo.point + kt.geo.normal * (kt.geo.overlap * 0.5);
                let dq = qk - q;
                var on_touched_face = false;
                if (!is_face && kt.region == REGION_FACE && walls[kt.element].kind == 1u) {
                    let n = load_polygon(kt.element, &poly);
                    on_touched_face = point_on_polygon(q, &poly, n, walls[kt.element].normal, tol);
                }
                if (dot(dq, dq) <= tol * tol || on_touched_face) {
                    duplicate = true;
                    break;
                }
            }
            if (!duplicate) {
                kept[n_kept] = k;
                n_kept += 1u;
            }
        }
    }
    for (var m = 0u; m < n_kept; m++) {
        let t = touches[kept[m]];
        add_wall_contact(i, me, mi, t.element, t.geo, sum);
    }
}

// A polyhedron's wall contacts: pieces on coplanar elements (same normal)
// merge into one contact (dem-cpu/src/forces.rs, add_polyhedron_walls).
fn add_polyhedron_walls(i: u32, me: Particle, mi: Info, sum: ptr<function, Sum>) {
    var merged: array<Manifold, 8>;
    var first: array<u32, 8>;
    var count = 0u;
    var poly: Polygon;
    let parallel = 1.0 - 1e-6;
    for (var e = 0u; e < params.n_walls; e++) {
        if (!wall_present(e)) {
            continue;
        }
        let w = walls[e];
        // The bounding sphere first (the CPU's wall lists do this): the contact
        // functions are large, and their local arrays cost even when they miss.
        let pos = me.pos_radius.xyz;
        // A hair beyond the bounding radius: a vertex at it may touch after rounding.
        let r = me.pos_radius.w * (1.0 + 1e-5);
        var n = 0u;
        if (w.kind == 0u) {
            if (dot(pos - w.point, w.normal) >= r) {
                continue;
            }
        } else {
            n = load_polygon(e, &poly);
            let q = closest_point_on_polygon(pos, &poly, n, w.normal).point;
            if (dot(pos - q, pos - q) >= r * r) {
                continue;
            }
        }
        var m: Manifold;
        if (w.kind == 0u) {
            m = polyhedron_plane(mi.shape, pos, me.orient, w.point, w.normal);
        } else {
            m = polyhedron_polygon(mi.shape, pos, me.orient, &poly, n, w.normal);
        }
        if (!m.hit) {
            continue;
        }
        var found = false;
        for (var k = 0u; k < count; k++) {
            if (dot(merged[k].normal, m.normal) > parallel) {
                merged[k] = manifold_merge(merged[k], m);
                found = true;
                break;
            }
        }
        if (!found) {
            if (count == MAX_WALL_TOUCHES) {
                atomicMin(&status.capacity_id, mi.id);
                fail(8u);
                break;
            }
            merged[count] = m;
            first[count] = e;
            count += 1u;
        }
    }
    for (var k = 0u; k < count; k++) {
        add_wall_contact(i, me, mi, first[k], manifold_geometry(merged[k]), sum);
    }
}

@compute @workgroup_size(64)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= params.n || halted()) {
        return;
    }
    let mi = info[i];
    if (mi.alive == 0u) {
        return;
    }
    let me = particles[i];
    var sum = Sum(params.gravity * me.vel_mass.w, vec3<f32>(0.0), 0u, 0.0, NONE, 0u);
    let c = cell_of_pos(me.pos_radius.xyz);
    for (var dz = -1; dz <= 1; dz++) {
        for (var dy = -1; dy <= 1; dy++) {
            for (var dx = -1; dx <= 1; dx++) {
                let cc = c + vec3<i32>(dx, dy, dz);
                let b = bucket(cc);
                let e = cell_start[b + 1u];
                for (var k = cell_start[b]; k < e; k++) {
                    let j = sorted[k];
                    if (j == i || any(cell_of_pos(particles[j].pos_radius.xyz) != cc)) {
                        continue;
                    }
                    add_pair(i, me, mi, j, &sum);
                }
            }
        }
    }
    if (mi.shape == SPHERE) {
        add_sphere_walls(i, me, mi, &sum);
    } else {
        add_polyhedron_walls(i, me, mi, &sum);
    }
    if (params.tangential == 1u && sum.springs < params.spring_slots) {
        springs_new[i * params.spring_slots + sum.springs].key = NONE;
    }
    forces[i] = Force(sum.force, sum.contacts, sum.torque, sum.ratio, sum.partner, 0u, 0u, 0u);
}
