// Contact of convex polyhedra with polyhedra, spheres, planes and polygon
// walls: the WGSL port of dem-core/src/physics/polyhedron_contact/mod.rs, whose
// module doc is the specification (SAT over a's faces, b's faces, then the
// Gauss-map-pruned edge pairs with a witness check and an unpruned rerun;
// ties within TIE_TOLERANCE (r_a + r_b) prefer a's faces, then b's faces,
// over edges; reference/incident face clipping; the patch integrals). Each
// function below is the Rust function of the same name (poly_ prefix), with
// the same loops, candidate order, tie rules, early outs and capacities, in
// f32. Composed after common.wgsl (ContactGeometry, no_contact, quat_*).
//
// Differences from the Rust code that do not change results:
// - query_edges keeps no list of b's candidate edges (the Rust u8 array of
//   186): it tests may_cross for b's edge inside the loop, which visits the
//   same edges in the same order with less private memory.
// - lowest_height keeps one running minimum instead of two (min is exact, so
//   the result is the same).
// - integers of the shape tables are stored as exact f32 values (not bit
//   patterns, which would be denormals some devices flush).
//
// Shape tables (built by dem-gpu/src/poly_table.rs): for each shape, in
// poly_data, its vertices (xyz, 0), its face planes (normal xyz, offset), its
// face ranges (first index into its face-vertex list, count, 0, 0), its
// face-vertex list (vertex indices, 4 per vec4) and its edges (vertex a,
// vertex b, face 0, face 1), all indices relative to the shape.

struct PolyShape {
    // xyz: principal moments of inertia / mass (ascending); w: 1.0 if they
    // differ (anisotropic), else 0.0.
    inertia_per_mass: vec4<f32>,
    // x: bounding radius, y: inscribed radius, zw: 0.
    radii: vec4<f32>,
    // x: first vertex in poly_data, y: vertex count, z: first face plane, w: face count.
    vertices_faces: vec4<u32>,
    // x: first face range, y: first face-vertex word, z: first edge, w: edge count.
    lists: vec4<u32>,
}

@group(1) @binding(0) var<storage, read> poly_shapes: array<PolyShape>;
@group(1) @binding(1) var<storage, read> poly_data: array<vec4<f32>>;

// `Manifold` (the Rust Manifold) is in common.wgsl: the step composes it without this file.

const POLY_MAX_VERTICES: u32 = 64u;
const POLY_MAX_FACE_VERTICES: u32 = 16u;
const POLY_MAX_WALL_VERTICES: u32 = 16u;
const POLY_CLIP_CAPACITY: u32 = 32u;
// Rust TIE_TOLERANCE.
const POLY_TIE_TOLERANCE: f32 = 1e-6;
// Rust ARC_EPSILONS * f32::EPSILON (64 * 2^-23).
const POLY_ARC_EPS: f32 = 7.62939453125e-6;
// Rust PARALLEL_SIN2.
const POLY_PARALLEL_SIN2: f32 = 1e-8;
// Rust huge().
const POLY_HUGE: f32 = 1e30;

fn poly_no_manifold() -> Manifold {
    return Manifold(vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0.0, 0.0, false);
}

// Rust Manifold::geometry: the patch's depth-weighted centroid, or the
// points' one for a contact without a patch. (No contact: no_contact().)
fn manifold_geometry(m: Manifold) -> ContactGeometry {
    if (!m.hit) {
        return no_contact();
    }
    var point: vec3<f32>;
    if (m.patch_weight > 0.0) {
        point = m.patch_moment / m.patch_weight;
    } else {
        point = m.weighted_sum / m.weight;
    }
    return ContactGeometry(m.normal, m.overlap, point, m.patch_area, true);
}

// Rust Manifold::merge (a's normal kept); a missing piece (hit = false)
// leaves the other as it is, as the Option the CPU backend folds into.
fn manifold_merge(a: Manifold, b: Manifold) -> Manifold {
    if (!a.hit) {
        return b;
    }
    if (!b.hit) {
        return a;
    }
    var m = a;
    m.overlap = max(a.overlap, b.overlap);
    m.weighted_sum = a.weighted_sum + b.weighted_sum;
    m.weight = a.weight + b.weight;
    m.patch_moment = a.patch_moment + b.patch_moment;
    m.patch_weight = a.patch_weight + b.patch_weight;
    m.patch_area = a.patch_area + b.patch_area;
    return m;
}

// ---- Shape table access ----

fn poly_vertex(sh: PolyShape, i: u32) -> vec3<f32> {
    return poly_data[sh.vertices_faces.x + i].xyz;
}

// Face f's plane: outward unit normal xyz, offset w.
fn poly_plane(sh: PolyShape, f: u32) -> vec4<f32> {
    return poly_data[sh.vertices_faces.z + f];
}

// Face f's range in the face-vertex list: (first, count).
fn poly_face_range(sh: PolyShape, f: u32) -> vec2<u32> {
    return vec2<u32>(poly_data[sh.lists.x + f].xy);
}

// Entry i of the face-vertex list (a vertex index).
fn poly_index(sh: PolyShape, i: u32) -> u32 {
    return u32(poly_data[sh.lists.y + i / 4u][i % 4u]);
}

// Edge e: (vertex a, vertex b, face 0, face 1).
fn poly_edge(sh: PolyShape, e: u32) -> vec4<u32> {
    return vec4<u32>(poly_data[sh.lists.z + e]);
}

// ---- Rigid maps between body frames (Rust RigidMap) ----

struct PolyMap {
    rot: mat3x3<f32>,
    shift: vec3<f32>,
}

fn poly_map_identity() -> PolyMap {
    return PolyMap(mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0)), vec3<f32>(0.0));
}

// From b's body frame to a's, given the rotation matrices and positions.
fn poly_map_between(ra: mat3x3<f32>, pos_a: vec3<f32>, rb: mat3x3<f32>, pos_b: vec3<f32>) -> PolyMap {
    return PolyMap(transpose(ra) * rb, (pos_b - pos_a) * ra);
}

fn poly_map_inverse(m: PolyMap) -> PolyMap {
    let rot = transpose(m.rot);
    return PolyMap(rot, -(rot * m.shift));
}

fn poly_map_point(m: PolyMap, x: vec3<f32>) -> vec3<f32> {
    return m.rot * x + m.shift;
}

// ---- Point sums (Rust PointSum) ----

struct PolyPointSum {
    overlap: f32,
    weighted_sum: vec3<f32>,
    weight: f32,
    patch_moment: vec3<f32>,
    patch_weight: f32,
    patch_area: f32,
}

fn poly_sum_empty() -> PolyPointSum {
    return PolyPointSum(0.0, vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0.0, 0.0);
}

// Adds a point at depth `depth`; points that do not penetrate weigh nothing.
fn poly_sum_add(s: PolyPointSum, point: vec3<f32>, depth: f32) -> PolyPointSum {
    var r = s;
    if (depth > 0.0) {
        r.overlap = max(r.overlap, depth);
        r.weighted_sum += point * depth;
        r.weight += depth;
    }
    return r;
}

// The world-frame manifold, given the normal (b to a) in a's frame.
fn poly_sum_into_world(s: PolyPointSum, normal: vec3<f32>, ra: mat3x3<f32>, pos_a: vec3<f32>) -> Manifold {
    return Manifold(
        ra * normal,
        s.overlap,
        ra * s.weighted_sum + pos_a * s.weight,
        s.weight,
        ra * s.patch_moment + pos_a * s.patch_weight,
        s.patch_weight,
        s.patch_area,
        true,
    );
}

struct PolyPatch {
    moment: vec3<f32>,
    weight: f32,
    area: f32,
}

// Rust patch_integrals: corners xyz = halfway points m_i, w = depths d_i.
fn poly_patch_integrals(corners: ptr<function, array<vec4<f32>, 32>>, count: u32, n: vec3<f32>) -> PolyPatch {
    var below: array<vec4<f32>, 32>;
    var len = 0u;
    for (var i = 0u; i < count; i++) {
        let cp = (*corners)[i];
        let cq = (*corners)[select(i + 1u, 0u, i + 1u == count)];
        let dp = cp.w;
        let dq = cq.w;
        if (dp >= 0.0 && len < POLY_CLIP_CAPACITY) {
            below[len] = cp;
            len += 1u;
        }
        if ((dp >= 0.0) != (dq >= 0.0) && len < POLY_CLIP_CAPACITY) {
            let t = dp / (dp - dq);
            below[len] = vec4<f32>(cp.xyz + (cq.xyz - cp.xyz) * t, 0.0);
            len += 1u;
        }
    }
    var res = PolyPatch(vec3<f32>(0.0), 0.0, 0.0);
    if (len < 3u) {
        return res;
    }
    let third = 1.0 / 3.0;
    let twelfth = 1.0 / 12.0;
    let m0 = below[0].xyz;
    let d0 = below[0].w;
    for (var i = 1u; i + 1u < len; i++) {
        let m1 = below[i].xyz;
        let d1 = below[i].w;
        let m2 = below[i + 1u].xyz;
        let d2 = below[i + 1u].w;
        let a = abs(dot(n, cross(m1 - m0, m2 - m0))) * 0.5;
        let sum_d = d0 + d1 + d2;
        res.area += a;
        res.weight += a * sum_d * third;
        res.moment += ((m0 + m1 + m2) * sum_d + m0 * d0 + m1 * d1 + m2 * d2) * (a * twelfth);
    }
    return res;
}

// Rust PointSum::add_patch: the patch of `polygon` below the plane n.x = offset.
fn poly_sum_add_patch(s: PolyPointSum, polygon: ptr<function, array<vec3<f32>, 32>>, len: u32, n: vec3<f32>, offset: f32) -> PolyPointSum {
    var points: array<vec4<f32>, 32>;
    for (var i = 0u; i < len; i++) {
        let x = (*polygon)[i];
        let d = offset - dot(n, x);
        points[i] = vec4<f32>(x + n * (d * 0.5), d);
    }
    let p = poly_patch_integrals(&points, len, n);
    var r = s;
    r.patch_moment += p.moment;
    r.patch_weight += p.weight;
    r.patch_area += p.area;
    return r;
}

// ---- Loops (Rust Loop::of_face, centroid) ----

// Face f of `sh`, mapped by `m`, into `out`; returns its length.
fn poly_face_loop(sh: PolyShape, f: u32, m: PolyMap, out: ptr<function, Polygon>) -> u32 {
    let range = poly_face_range(sh, f);
    var len = 0u;
    for (var i = 0u; i < range.y; i++) {
        if (len < POLY_MAX_FACE_VERTICES) {
            (*out)[len] = poly_map_point(m, poly_vertex(sh, poly_index(sh, range.x + i)));
            len += 1u;
        }
    }
    return len;
}

fn poly_centroid(l: ptr<function, Polygon>, len: u32) -> vec3<f32> {
    var c = vec3<f32>(0.0);
    for (var i = 0u; i < len; i++) {
        c += (*l)[i];
    }
    return c / f32(len);
}

// ---- The SAT ----

struct PolyFaceAxis {
    depth: f32,
    face: u32,
    // false: a separating face was found (the Rust None).
    ok: bool,
}

struct PolyEdgeAxis {
    // Unit, from b to a, in a's frame.
    normal: vec3<f32>,
    depth: f32,
    edge_a: u32,
    edge_b: u32,
    // false: a separating edge pair was found (the Rust None).
    ok: bool,
}

fn poly_edge_axis_none() -> PolyEdgeAxis {
    return PolyEdgeAxis(vec3<f32>(0.0), POLY_HUGE, 0u, 0u, true);
}

fn poly_face_bit(f: u32) -> u32 {
    if (f < 32u) {
        return 1u << f;
    }
    return 0u;
}

// Rust lowest_height: the least height of q's vertices above n.x = offset,
// setting `bit` in `outside` for each vertex more than tol above it.
fn poly_lowest_height(q: PolyShape, n: vec3<f32>, offset: f32, tol: f32, bit: u32, outside: ptr<function, array<u32, 64>>) -> f32 {
    var low = POLY_HUGE;
    let count = min(q.vertices_faces.y, POLY_MAX_VERTICES);
    for (var i = 0u; i < count; i++) {
        let h = dot(n, poly_vertex(q, i)) - offset;
        if (h < low) {
            low = h;
        }
        (*outside)[i] |= bit * u32(h > tol);
    }
    return low;
}

// Rust query_faces: the SAT over p's faces against q's vertices; p_to_q maps
// p's frame to q's. Sets in q_outside the bits of the faces each vertex of q
// is outside of.
fn poly_query_faces(p: PolyShape, q: PolyShape, p_to_q: PolyMap, tol: f32, q_outside: ptr<function, array<u32, 64>>) -> PolyFaceAxis {
    let c = -(p_to_q.shift * p_to_q.rot);
    let face_count = p.vertices_faces.w;
    var first = 0u;
    var least_h = POLY_HUGE;
    for (var f = 0u; f < face_count; f++) {
        let plane = poly_plane(p, f);
        let h = plane.w - dot(plane.xyz, c);
        if (h < least_h) {
            least_h = h;
            first = f;
        }
    }
    var best = PolyFaceAxis(POLY_HUGE, 0u, true);
    for (var k = 0u; k < face_count; k++) {
        // `first`, then the others in order.
        var f = k;
        if (k == 0u) {
            f = first;
        } else if (k <= first) {
            f = k - 1u;
        }
        let plane = poly_plane(p, f);
        if (plane.w - dot(plane.xyz, c) >= best.depth + tol) {
            continue;
        }
        let n = p_to_q.rot * plane.xyz;
        let offset = plane.w + dot(n, p_to_q.shift);
        let depth = -poly_lowest_height(q, n, offset, tol, poly_face_bit(f), q_outside);
        if (depth <= 0.0) {
            best.ok = false;
            return best;
        }
        if (depth < best.depth) {
            best.depth = depth;
            best.face = f;
        }
    }
    return best;
}

// Rust arcs_cross (Gregorius, GDC 2013).
fn poly_arcs_cross(a1: vec3<f32>, a2: vec3<f32>, a2xa1: vec3<f32>, b1: vec3<f32>, b2: vec3<f32>) -> bool {
    let eps = POLY_ARC_EPS;
    let b1_side = dot(b1, a2xa1);
    let b2_side = dot(b2, a2xa1);
    if (b1_side * b2_side >= -eps * dot(a2xa1, a2xa1)) {
        return false;
    }
    let b2xb1 = cross(b2, b1);
    let a1_side = dot(a1, b2xb1);
    let a2_side = dot(a2, b2xb1);
    return a1_side * a2_side < -eps * dot(b2xb1, b2xb1) && b1_side * a2_side > 0.0;
}

struct PolyEdgeDepth {
    normal: vec3<f32>,
    depth: f32,
    // false: (near-)parallel edges.
    ok: bool,
}

// Rust edge_axis + edge_pair_depth: along the axis of the edges p0 + s da and
// q0 + t db, turned outward from a (centroid at the origin), the depth of b's
// edge behind a's and the normal from b to a.
fn poly_edge_pair_depth(p0: vec3<f32>, da: vec3<f32>, q0: vec3<f32>, db: vec3<f32>) -> PolyEdgeDepth {
    var axis = cross(da, db);
    let len2 = dot(axis, axis);
    if (len2 <= POLY_PARALLEL_SIN2 * dot(da, da) * dot(db, db)) {
        return PolyEdgeDepth(vec3<f32>(0.0), 0.0, false);
    }
    axis = axis / sqrt(len2);
    if (dot(axis, p0) < 0.0) {
        axis = -axis;
    }
    return PolyEdgeDepth(-axis, -dot(axis, q0 - p0), true);
}

// Rust query_edges: the SAT over the edge pairs that pass the pruning.
fn poly_query_edges(a: PolyShape, b: PolyShape, b_to_a: PolyMap, a_outside: ptr<function, array<u32, 64>>, b_outside: ptr<function, array<u32, 64>>) -> PolyEdgeAxis {
    var best = poly_edge_axis_none();
    for (var ia = 0u; ia < a.lists.w; ia++) {
        let ea = poly_edge(a, ia);
        if (((*a_outside)[ea.x] & (*a_outside)[ea.y]) != 0u) {
            continue;
        }
        // The Gauss-map test runs in b's frame.
        let u1 = poly_plane(a, ea.z).xyz * b_to_a.rot;
        let u2 = poly_plane(a, ea.w).xyz * b_to_a.rot;
        let u2xu1 = cross(u2, u1);
        for (var ib = 0u; ib < b.lists.w; ib++) {
            let eb = poly_edge(b, ib);
            // b's candidate edges: those that may cross into a.
            if (((*b_outside)[eb.x] & (*b_outside)[eb.y]) != 0u) {
                continue;
            }
            // The Minkowski difference a - b has b's Gauss map negated.
            let v1 = -poly_plane(b, eb.z).xyz;
            let v2 = -poly_plane(b, eb.w).xyz;
            if (!poly_arcs_cross(u1, u2, u2xu1, v1, v2)) {
                continue;
            }
            let p0 = poly_vertex(a, ea.x);
            let da = poly_vertex(a, ea.y) - p0;
            let q0 = poly_map_point(b_to_a, poly_vertex(b, eb.x));
            let db = poly_map_point(b_to_a, poly_vertex(b, eb.y)) - q0;
            let r = poly_edge_pair_depth(p0, da, q0, db);
            if (!r.ok) {
                continue;
            }
            if (r.depth <= 0.0) {
                best.ok = false;
                return best;
            }
            if (r.depth < best.depth) {
                best = PolyEdgeAxis(r.normal, r.depth, ia, ib, true);
            }
        }
    }
    return best;
}

// Rust most_antiparallel_face: the face of `body` whose normal (rotated by
// `m`) is most anti-parallel to n.
fn poly_most_antiparallel_face(body: PolyShape, m: PolyMap, n: vec3<f32>) -> u32 {
    let n_body = n * m.rot;
    var best_c = POLY_HUGE;
    var best_f = 0u;
    for (var f = 0u; f < body.vertices_faces.w; f++) {
        let c = dot(poly_plane(body, f).xyz, n_body);
        if (c < best_c) {
            best_c = c;
            best_f = f;
        }
    }
    return best_f;
}

// Rust clip_by_plane (Sutherland-Hodgman): the part of input on the side
// side.x <= limit, into out; returns its length.
fn poly_clip_by_plane(input: ptr<function, array<vec3<f32>, 32>>, in_len: u32, side: vec3<f32>, limit: f32, out: ptr<function, array<vec3<f32>, 32>>) -> u32 {
    var len = 0u;
    for (var i = 0u; i < in_len; i++) {
        let p = (*input)[i];
        let q = (*input)[select(i + 1u, 0u, i + 1u == in_len)];
        let dp = dot(side, p) - limit;
        let dq = dot(side, q) - limit;
        if (dp <= 0.0 && len < POLY_CLIP_CAPACITY) {
            (*out)[len] = p;
            len += 1u;
        }
        if ((dp <= 0.0) != (dq <= 0.0) && len < POLY_CLIP_CAPACITY) {
            (*out)[len] = p + (q - p) * (dp / (dp - dq));
            len += 1u;
        }
    }
    return len;
}

struct PolyClipped {
    sum: PolyPointSum,
    // The deepest clipped point (on the incident body's surface).
    deepest: vec3<f32>,
}

// Rust clip_and_sum: clips `incident` against the side planes of
// `reference` (normal n, plane n.x = offset) and sums the clipped points
// below the plane, each moved halfway to the reference surface.
fn poly_clip_and_sum(reference: ptr<function, Polygon>, ref_len: u32, n: vec3<f32>, offset: f32, incident: ptr<function, Polygon>, inc_len: u32) -> PolyClipped {
    let inside = poly_centroid(reference, ref_len);
    var buf0: array<vec3<f32>, 32>;
    var buf1: array<vec3<f32>, 32>;
    var len0 = inc_len;
    var len1 = 0u;
    for (var i = 0u; i < inc_len; i++) {
        buf0[i] = (*incident)[i];
    }
    var current = 0u;
    for (var k = 0u; k < ref_len; k++) {
        let v = (*reference)[k];
        let w = (*reference)[select(k + 1u, 0u, k + 1u == ref_len)];
        var side = cross(w - v, n);
        if (dot(side, inside - v) > 0.0) {
            side = -side;
        }
        if (current == 0u) {
            len1 = poly_clip_by_plane(&buf0, len0, side, dot(side, v), &buf1);
        } else {
            len0 = poly_clip_by_plane(&buf1, len1, side, dot(side, v), &buf0);
        }
        current = 1u - current;
        if (select(len0, len1, current == 1u) == 0u) {
            break;
        }
    }
    if (current == 1u) {
        buf0 = buf1;
        len0 = len1;
    }
    var sum = poly_sum_empty();
    var deepest = vec3<f32>(0.0);
    for (var i = 0u; i < len0; i++) {
        let p = buf0[i];
        let depth = offset - dot(n, p);
        if (depth > sum.overlap) {
            deepest = p;
        }
        sum = poly_sum_add(sum, p + n * (depth * 0.5), depth);
    }
    sum = poly_sum_add_patch(sum, &buf0, len0, n, offset);
    return PolyClipped(sum, deepest);
}

// Rust deepest_vertex: the fallback of a degenerate clip.
fn poly_deepest_vertex(body: PolyShape, m: PolyMap, n: vec3<f32>, depth: f32) -> PolyPointSum {
    var lowest_h = POLY_HUGE;
    var lowest_p = vec3<f32>(0.0);
    for (var i = 0u; i < body.vertices_faces.y; i++) {
        let p = poly_map_point(m, poly_vertex(body, i));
        let h = dot(n, p);
        if (h < lowest_h) {
            lowest_h = h;
            lowest_p = p;
        }
    }
    return poly_sum_add(poly_sum_empty(), lowest_p + n * (depth * 0.5), depth);
}

// Rust closest_points_of_segments (Ericson 5.1.9): the closest point on
// p0-p1 (x) and on q0-q1 (y), as a 2-column matrix.
struct PolySegmentPoints {
    x: vec3<f32>,
    y: vec3<f32>,
}

fn poly_closest_points_of_segments(p0: vec3<f32>, p1: vec3<f32>, q0: vec3<f32>, q1: vec3<f32>) -> PolySegmentPoints {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = dot(d1, d1);
    let e = dot(d2, d2);
    let f = dot(d2, r);
    let c = dot(d1, r);
    let b = dot(d1, d2);
    let denom = a * e - b * b;
    var s = 0.0;
    if (denom > 0.0) {
        s = clamp((b * f - c * e) / denom, 0.0, 1.0);
    }
    var t = (b * s + f) / e;
    if (t < 0.0) {
        t = 0.0;
        s = clamp(-c / a, 0.0, 1.0);
    } else if (t > 1.0) {
        t = 1.0;
        s = clamp((b - c) / a, 0.0, 1.0);
    }
    return PolySegmentPoints(p0 + d1 * s, q0 + d2 * t);
}

// Rust edge_point: one point at the middle of the closest points of two edges.
fn poly_edge_point(p0: vec3<f32>, p1: vec3<f32>, q0: vec3<f32>, q1: vec3<f32>, depth: f32) -> PolyPointSum {
    let c = poly_closest_points_of_segments(p0, p1, q0, q1);
    return poly_sum_add(poly_sum_empty(), (c.x + c.y) * 0.5, depth);
}

// Rust height_above: how far x (in a's frame) is outside `body`, whose frame
// to_body maps to.
fn poly_height_above(body: PolyShape, to_body: PolyMap, x: vec3<f32>) -> f32 {
    let y = poly_map_point(to_body, x);
    var h = -POLY_HUGE;
    for (var f = 0u; f < body.vertices_faces.w; f++) {
        let plane = poly_plane(body, f);
        let hf = dot(plane.xyz, y) - plane.w;
        if (hf > h) {
            h = hf;
        }
    }
    return h;
}

struct PolyContact {
    sum: PolyPointSum,
    // b to a, in a's frame.
    normal: vec3<f32>,
    ok: bool,
}

// Rust Pair::contact: the contact of the least deep axis (with the tie
// rule), in a's frame; with `witnessed`, none unless a point of one body's
// surface is found inside the other.
fn poly_pair_contact(a: PolyShape, b: PolyShape, b_to_a: PolyMap, a_to_b: PolyMap, tol: f32, face_a: PolyFaceAxis, face_b: PolyFaceAxis, edge: PolyEdgeAxis, witnessed: bool) -> PolyContact {
    let best_face_depth = min(face_a.depth, face_b.depth);
    if (edge.depth < best_face_depth - tol) {
        let ea = poly_edge(a, edge.edge_a);
        let eb = poly_edge(b, edge.edge_b);
        let c = poly_closest_points_of_segments(
            poly_vertex(a, ea.x),
            poly_vertex(a, ea.y),
            poly_map_point(b_to_a, poly_vertex(b, eb.x)),
            poly_map_point(b_to_a, poly_vertex(b, eb.y)),
        );
        if (witnessed && poly_height_above(b, a_to_b, c.x) > tol) {
            return PolyContact(poly_sum_empty(), vec3<f32>(0.0), false);
        }
        let sum = poly_sum_add(poly_sum_empty(), (c.x + c.y) * 0.5, edge.depth);
        return PolyContact(sum, edge.normal, true);
    }
    // The reference face, and the other body as the incident one.
    let identity = poly_map_identity();
    let ref_is_b = face_b.depth < face_a.depth - tol;
    var ref_body = a;
    var ref_face = face_a.face;
    var ref_map = identity;
    var to_ref = identity;
    var inc_body = b;
    var inc_map = b_to_a;
    if (ref_is_b) {
        ref_body = b;
        ref_face = face_b.face;
        ref_map = b_to_a;
        to_ref = a_to_b;
        inc_body = a;
        inc_map = identity;
    }
    let plane = poly_plane(ref_body, ref_face);
    let n = ref_map.rot * plane.xyz;
    let offset = plane.w + dot(n, ref_map.shift);
    var reference: Polygon;
    let ref_len = poly_face_loop(ref_body, ref_face, ref_map, &reference);
    let normal = select(-n, n, ref_is_b);
    let incident_face = poly_most_antiparallel_face(inc_body, inc_map, n);
    var incident: Polygon;
    let inc_len = poly_face_loop(inc_body, incident_face, inc_map, &incident);
    let clipped = poly_clip_and_sum(&reference, ref_len, n, offset, &incident, inc_len);
    var sum = clipped.sum;
    if (witnessed && (sum.weight <= 0.0 || poly_height_above(ref_body, to_ref, clipped.deepest) > tol)) {
        return PolyContact(sum, normal, false);
    }
    if (sum.weight <= 0.0) {
        sum = poly_deepest_vertex(inc_body, inc_map, n, best_face_depth);
    }
    return PolyContact(sum, normal, true);
}

// Contact of two convex polyhedra (shapes sa and sb); the normal points from b to a.
fn polyhedron_polyhedron(sa: u32, pos_a: vec3<f32>, q_a: vec4<f32>, sb: u32, pos_b: vec3<f32>, q_b: vec4<f32>) -> Manifold {
    let a = poly_shapes[sa];
    let b = poly_shapes[sb];
    let ra = quat_matrix(q_a);
    let rb = quat_matrix(q_b);
    let b_to_a = poly_map_between(ra, pos_a, rb, pos_b);
    let reach = a.radii.x + b.radii.x;
    if (dot(b_to_a.shift, b_to_a.shift) >= reach * reach) {
        return poly_no_manifold();
    }
    let tol = POLY_TIE_TOLERANCE * reach;
    let a_to_b = poly_map_inverse(b_to_a);
    var a_outside: array<u32, 64>;
    var b_outside: array<u32, 64>;
    let face_a = poly_query_faces(a, b, a_to_b, tol, &b_outside);
    if (!face_a.ok) {
        return poly_no_manifold();
    }
    let face_b = poly_query_faces(b, a, b_to_a, tol, &a_outside);
    if (!face_b.ok) {
        return poly_no_manifold();
    }
    // Two passes (one call site each, so the shader compiler inlines the
    // edge search and the clipping once): the pruned edge search with the
    // witness check, then, without a witness (the pruning may have hidden a
    // separating axis), the unpruned one (the outside flags cleared).
    for (var attempt = 0u; attempt < 2u; attempt++) {
        let witnessed = attempt == 0u;
        if (!witnessed) {
            for (var i = 0u; i < POLY_MAX_VERTICES; i++) {
                a_outside[i] = 0u;
                b_outside[i] = 0u;
            }
        }
        let edge = poly_query_edges(a, b, b_to_a, &a_outside, &b_outside);
        if (!edge.ok) {
            return poly_no_manifold();
        }
        let c = poly_pair_contact(a, b, b_to_a, a_to_b, tol, face_a, face_b, edge, witnessed);
        if (c.ok) {
            return poly_sum_into_world(c.sum, c.normal, ra, pos_a);
        }
    }
    return poly_no_manifold();
}

// Rust closest_point_on_face: the closest point of face f to c, which is at
// height h above the face's plane.
fn poly_closest_point_on_face(body: PolyShape, f: u32, c: vec3<f32>, h: f32) -> vec3<f32> {
    let n = poly_plane(body, f).xyz;
    let range = poly_face_range(body, f);
    let projected = c - n * h;
    var inside = true;
    for (var k = 0u; k < range.y; k++) {
        let v = poly_vertex(body, poly_index(body, range.x + k));
        let w = poly_vertex(body, poly_index(body, range.x + (k + 1u) % range.y));
        // The loop is counter-clockwise about n: (w - v) x n points out.
        if (dot(projected - v, cross(w - v, n)) > 0.0) {
            inside = false;
            break;
        }
    }
    if (inside) {
        return projected;
    }
    var best_d2 = POLY_HUGE;
    var best_q = projected;
    for (var k = 0u; k < range.y; k++) {
        let v = poly_vertex(body, poly_index(body, range.x + k));
        let w = poly_vertex(body, poly_index(body, range.x + (k + 1u) % range.y));
        let e = w - v;
        let t = clamp(dot(c - v, e) / dot(e, e), 0.0, 1.0);
        let q = v + e * t;
        let d2 = dot(c - q, c - q);
        if (d2 < best_d2) {
            best_d2 = d2;
            best_q = q;
        }
    }
    return best_q;
}

// Contact of a polyhedron (shape s) with a sphere; the normal points from
// the sphere to the polyhedron.
fn polyhedron_sphere(s: u32, pos: vec3<f32>, q: vec4<f32>, centre: vec3<f32>, radius: f32) -> Manifold {
    let a = poly_shapes[s];
    let ra = quat_matrix(q);
    let c = (centre - pos) * ra;
    let reach = a.radii.x + radius;
    if (dot(c, c) >= reach * reach) {
        return poly_no_manifold();
    }
    // The face plane the centre is highest above (or least deep below).
    var top_h = -POLY_HUGE;
    var top_f = 0u;
    for (var f = 0u; f < a.vertices_faces.w; f++) {
        let plane = poly_plane(a, f);
        let h = dot(plane.xyz, c) - plane.w;
        if (h > top_h) {
            top_h = h;
            top_f = f;
        }
    }
    var normal: vec3<f32>;
    var dist: f32;
    if (top_h <= 0.0) {
        normal = -poly_plane(a, top_f).xyz;
        dist = top_h;
    } else {
        var closest_d2 = POLY_HUGE;
        var closest_q = c;
        for (var f = 0u; f < a.vertices_faces.w; f++) {
            let plane = poly_plane(a, f);
            let h = dot(plane.xyz, c) - plane.w;
            if (h > 0.0) {
                let qf = poly_closest_point_on_face(a, f, c, h);
                let d2 = dot(qf - c, qf - c);
                if (d2 < closest_d2) {
                    closest_d2 = d2;
                    closest_q = qf;
                }
            }
        }
        let d = sqrt(closest_d2);
        if (d >= radius) {
            return poly_no_manifold();
        }
        // d >= top_h > 0 in exact arithmetic; the guard is for underflow.
        if (d > 0.0) {
            normal = (closest_q - c) / d;
        } else {
            normal = -poly_plane(a, top_f).xyz;
        }
        dist = d;
    }
    let overlap = radius - dist;
    let sum = poly_sum_add(poly_sum_empty(), c + normal * ((radius + dist) * 0.5), overlap);
    return poly_sum_into_world(sum, normal, ra, pos);
}

// Contact of a polyhedron (shape s) with the plane through `point` of unit
// normal `normal`; the normal points from the plane to the polyhedron.
fn polyhedron_plane(s: u32, pos: vec3<f32>, q: vec4<f32>, point: vec3<f32>, normal: vec3<f32>) -> Manifold {
    let a = poly_shapes[s];
    let centre_height = dot(pos - point, normal);
    if (centre_height >= a.radii.x) {
        return poly_no_manifold();
    }
    let ra = quat_matrix(q);
    let n = normal * ra;
    var sum = poly_sum_empty();
    for (var i = 0u; i < a.vertices_faces.y; i++) {
        let v = poly_vertex(a, i);
        let depth = -(dot(n, v) + centre_height);
        sum = poly_sum_add(sum, v + n * (depth * 0.5), depth);
    }
    if (sum.weight <= 0.0) {
        return poly_no_manifold();
    }
    // The patch: the face most facing the plane, below it.
    let identity = poly_map_identity();
    let incident = poly_most_antiparallel_face(a, identity, n);
    var face: Polygon;
    let len = poly_face_loop(a, incident, identity, &face);
    var polygon: array<vec3<f32>, 32>;
    for (var i = 0u; i < len; i++) {
        polygon[i] = face[i];
    }
    sum = poly_sum_add_patch(sum, &polygon, len, n, -centre_height);
    // The wall's own normal, not rotated there and back.
    var m = poly_sum_into_world(sum, n, ra, pos);
    m.normal = normal;
    return m;
}

// Rust query_polygon_edges: the SAT over the edge pairs of a and a polygon
// (in a's frame, plane normal m), on each polygon edge's two quarter arcs.
fn poly_query_polygon_edges(a: PolyShape, polygon: ptr<function, Polygon>, len: u32, m: vec3<f32>) -> PolyEdgeAxis {
    let inside = poly_centroid(polygon, len);
    var sides: Polygon;
    for (var k = 0u; k < len; k++) {
        let q0 = (*polygon)[k];
        let q1 = (*polygon)[select(k + 1u, 0u, k + 1u == len)];
        let side = cross(q1 - q0, m);
        sides[k] = select(side, -side, dot(side, inside - q0) > 0.0);
    }
    var best = poly_edge_axis_none();
    for (var ia = 0u; ia < a.lists.w; ia++) {
        let ea = poly_edge(a, ia);
        let p0 = poly_vertex(a, ea.x);
        let da = poly_vertex(a, ea.y) - p0;
        let u1 = poly_plane(a, ea.z).xyz;
        let u2 = poly_plane(a, ea.w).xyz;
        let u2xu1 = cross(u2, u1);
        for (var k = 0u; k < len; k++) {
            let s = sides[k];
            if (!(poly_arcs_cross(u1, u2, u2xu1, -m, -s) || poly_arcs_cross(u1, u2, u2xu1, -s, m))) {
                continue;
            }
            let q0 = (*polygon)[k];
            let dp = (*polygon)[select(k + 1u, 0u, k + 1u == len)] - q0;
            let r = poly_edge_pair_depth(p0, da, q0, dp);
            if (!r.ok) {
                continue;
            }
            if (r.depth <= 0.0) {
                best.ok = false;
                return best;
            }
            if (r.depth < best.depth) {
                best = PolyEdgeAxis(r.normal, r.depth, ia, k, true);
            }
        }
    }
    return best;
}

// Rust deepest_corner: the fallback of a degenerate clip against a wall.
fn poly_deepest_corner(corners: ptr<function, Polygon>, len: u32, n: vec3<f32>, depth: f32) -> PolyPointSum {
    var lowest_h = POLY_HUGE;
    var lowest_p = (*corners)[0];
    for (var i = 0u; i < len; i++) {
        let p = (*corners)[i];
        let h = dot(n, p);
        if (h < lowest_h) {
            lowest_h = h;
            lowest_p = p;
        }
    }
    return poly_sum_add(poly_sum_empty(), lowest_p + n * (depth * 0.5), depth);
}

// Contact of a polyhedron (shape s) with a convex polygon wall of `count`
// (<= POLY_MAX_WALL_VERTICES) world-frame vertices and unit normal `normal`
// (right-hand rule of the vertex order), touched from either side: the
// polygon as a zero-thickness body. The normal points from the wall to the
// polyhedron.
fn polyhedron_polygon(s: u32, pos: vec3<f32>, q: vec4<f32>, vertices: ptr<function, Polygon>, count: u32, normal: vec3<f32>) -> Manifold {
    let a = poly_shapes[s];
    let ra = quat_matrix(q);
    let m = normal * ra;
    let height = dot((*vertices)[0] - pos, normal);
    if (abs(height) >= a.radii.x) {
        return poly_no_manifold();
    }
    var polygon: Polygon;
    var len = 0u;
    for (var i = 0u; i < count; i++) {
        if (len < POLY_MAX_FACE_VERTICES) {
            polygon[len] = ((*vertices)[i] - pos) * ra;
            len += 1u;
        }
    }
    let tol = POLY_TIE_TOLERANCE * a.radii.x;

    // a's faces against the polygon's corners.
    var face_a = PolyFaceAxis(POLY_HUGE, 0u, true);
    for (var f = 0u; f < a.vertices_faces.w; f++) {
        let plane = poly_plane(a, f);
        var lowest = POLY_HUGE;
        for (var i = 0u; i < len; i++) {
            let sf = dot(plane.xyz, polygon[i]);
            if (sf < lowest) {
                lowest = sf;
            }
        }
        let depth = plane.w - lowest;
        if (depth <= 0.0) {
            return poly_no_manifold();
        }
        if (depth < face_a.depth) {
            face_a.depth = depth;
            face_a.face = f;
        }
    }

    // The polygon's two faces against a's vertices.
    var lowest = POLY_HUGE;
    var highest = -POLY_HUGE;
    for (var i = 0u; i < a.vertices_faces.y; i++) {
        let sv = dot(m, poly_vertex(a, i)) - height;
        if (sv < lowest) {
            lowest = sv;
        }
        if (sv > highest) {
            highest = sv;
        }
    }
    if (-lowest <= 0.0 || highest <= 0.0) {
        return poly_no_manifold();
    }
    // Polygon face: normal n_wall from the wall to a, depth along it.
    var wall_depth = highest;
    var n_wall = -m;
    if (-lowest <= highest) {
        wall_depth = -lowest;
        n_wall = m;
    }

    let edge = poly_query_polygon_edges(a, &polygon, len, m);
    if (!edge.ok) {
        return poly_no_manifold();
    }
    let best_face_depth = min(face_a.depth, wall_depth);
    let identity = poly_map_identity();
    if (edge.depth < best_face_depth - tol) {
        let ea = poly_edge(a, edge.edge_a);
        let k = edge.edge_b;
        let sum = poly_edge_point(
            poly_vertex(a, ea.x),
            poly_vertex(a, ea.y),
            polygon[k],
            polygon[(k + 1u) % len],
            edge.depth,
        );
        return poly_sum_into_world(sum, edge.normal, ra, pos);
    }
    // The reference and incident loops, then one clipping (one call site).
    var reference: Polygon;
    var ref_len: u32;
    var incident: Polygon;
    var inc_len: u32;
    var n: vec3<f32>;
    var offset: f32;
    let wall_is_ref = wall_depth < face_a.depth - tol;
    if (wall_is_ref) {
        // The polygon is the reference face, a's face the incident one.
        reference = polygon;
        ref_len = len;
        n = n_wall;
        offset = dot(n_wall, polygon[0]);
        let incident_face = poly_most_antiparallel_face(a, identity, n_wall);
        inc_len = poly_face_loop(a, incident_face, identity, &incident);
    } else {
        // a's face is the reference, the polygon the incident face.
        let plane = poly_plane(a, face_a.face);
        ref_len = poly_face_loop(a, face_a.face, identity, &reference);
        n = plane.xyz;
        offset = plane.w;
        incident = polygon;
        inc_len = len;
    }
    var sum = poly_clip_and_sum(&reference, ref_len, n, offset, &incident, inc_len).sum;
    if (wall_is_ref) {
        if (sum.weight <= 0.0) {
            sum = poly_deepest_vertex(a, identity, n_wall, wall_depth);
        }
        return poly_sum_into_world(sum, n_wall, ra, pos);
    }
    if (sum.weight <= 0.0) {
        sum = poly_deepest_corner(&polygon, len, n, face_a.depth);
    }
    return poly_sum_into_world(sum, -n, ra, pos);
}
