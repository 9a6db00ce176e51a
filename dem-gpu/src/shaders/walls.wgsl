// The walls stage, run inside the force gather: a particle's contacts with
// the wall elements (planes and convex polygons), de-duplicated or merged as
// the CPU's wall contacts are (dem-cpu/src/walls.rs, add_walls; dem-core/src/physics/geometry.rs
// for the element geometry, in sphere_contact.wgsl and
// polyhedron_contact.wgsl). The elements near a particle come from the wall
// grid (wall_grid.wgsl), in element order; each element is tested in its own
// frame, the particle placed there by a difference of positions
// (position.wgsl), a moving wall's in its wall's frame (moving_walls.wgsl),
// and each contact is brought to the particle's frame (its centre at the
// origin) before the rules that compare contacts of different elements. Reads walls, wall_vertices,
// wall_grid, wall_poses, laws, springs_old, status.step (gates, poses); adds
// to the particle's Sum (forces.wgsl), writes springs_new and status (capacity).

const MAX_WALL_TOUCHES: u32 = 8u;

// Where a particle of material `a` finds its law against a wall of
// `wall_material` (its material plus one, 0 for none) in the pair-law table:
// the twin of dem-core's pair_law.rs wall_law_index.
fn wall_law(a: u32, wall_material: u32) -> u32 {
    let n = params.n_materials;
    if (wall_material == 0u) {
        return n * n + a;
    }
    return a * n + wall_material - 1u;
}

fn add_wall_contact(i: u32, me: Particle, mi: Info, e: u32, geo: ContactGeometry, sum: ptr<function, Sum>) {
    let mass = me.vel_mass.w;
    let law = resolve(laws[wall_law(mi.material, walls[e].material)], mass);
    let key = WALL_KEY | e;
    var spring = vec3<f32>(0.0);
    if (params.tangential == 1u) {
        spring = old_spring(i, key);
    }
    let wall = Body(vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0.0, vec3<f32>(0.0));
    let f = contact_force(geo, body_against_wall(e, me, geo.point), wall, true, mass, law, spring);
    if (params.tangential == 1u) {
        keep_spring(i, sum, key, f.spring);
    }
    (*sum).force += f.force_on_a;
    (*sum).torque += f.torque_on_a;
    (*sum).contacts += 1u;
    deeper(sum, geo.overlap / me.centre_radius.w, key);
    record_wall_hit(i, e, f);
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
    let pos = particle_position(me);
    let r = me.centre_radius.w;
    var touches: array<WallTouch, 8>;
    var count = 0u;
    var poly: Polygon;
    var cursor = wall_cursor(pos);
    loop {
        let e = wall_next(&cursor);
        if (e == NONE) {
            break;
        }
        if (!wall_present(e)) {
            continue;
        }
        let w = walls[e];
        var t = WallTouch(e, no_contact(), REGION_FACE);
        let at = wall_local(e, me);
        if (w.kind == 0u) {
            t.geo = sphere_plane(at, r, w.point, w.normal);
        } else {
            let n = load_polygon(e, &poly);
            let touch = sphere_polygon(at, r, &poly, n, w.normal);
            t.geo = touch.geo;
            t.region = touch.region;
        }
        t.geo = wall_geometry_to_particle(e, t.geo, at);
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
                    let qk_frame = wall_local_point(kt.element, me, q);
                    on_touched_face = point_on_polygon(qk_frame, &poly, n, walls[kt.element].normal, tol);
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
// merge into one contact (dem-cpu's walls stage, add_polyhedron_walls). As
// in the particle gather (forces.wgsl), a cheap scan first collects the
// elements within the bounding sphere (the CPU's wall lists do this test),
// then one call site per contact function evaluates them in order: their
// local arrays and straight-line code then run once per batch, not once per
// wall element, on a device that runs untaken branches under a mask.
fn add_polyhedron_walls(i: u32, me: Particle, mi: Info, sum: ptr<function, Sum>) {
    var merged: array<Manifold, 8>;
    var first: array<u32, 8>;
    var count = 0u;
    var poly: Polygon;
    var batch: array<u32, GATHER_BATCH>;
    let parallel = 1.0 - 1e-6;
    let pos = particle_position(me);
    // A hair beyond the bounding radius: a vertex at it may touch after rounding.
    let r = me.centre_radius.w * (1.0 + 1e-5);
    var cursor = wall_cursor(pos);
    var e = wall_next(&cursor);
    var full = false;
    loop {
        var n_batch = 0u;
        while (n_batch < GATHER_BATCH && e != NONE) {
            let w = walls[e];
            var near = wall_present(e);
            let at = wall_local(e, me);
            if (w.kind == 0u) {
                near = near && !(dot(at - w.point, w.normal) >= r);
            } else {
                let n = load_polygon(e, &poly);
                let q = closest_point_on_polygon(at, &poly, n, w.normal).point;
                near = near && !(dot(at - q, at - q) >= r * r);
            }
            if (near) {
                batch[n_batch] = e;
                n_batch += 1u;
            }
            e = wall_next(&cursor);
        }
        for (var b = 0u; b < n_batch; b++) {
            let el = batch[b];
            let w = walls[el];
            var m: Manifold;
            let at = wall_local(el, me);
            let turned = wall_frame_orient(el, me.orient);
            if (w.kind == 0u) {
                m = polyhedron_plane(mi.shape, at, turned, w.point, w.normal);
            } else {
                let n = load_polygon(el, &poly);
                m = polyhedron_polygon(mi.shape, at, turned, &poly, n, w.normal);
            }
            m = wall_manifold_to_particle(el, m, at);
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
                    full = true;
                    break;
                }
                merged[count] = m;
                first[count] = el;
                count += 1u;
            }
        }
        if (full || e == NONE) {
            break;
        }
    }
    for (var k = 0u; k < count; k++) {
        add_wall_contact(i, me, mi, first[k], manifold_geometry(merged[k]), sum);
    }
}
