// Sphere contacts: with a sphere (dem-core/src/physics/contact_law.rs, sphere_sphere)
// and with wall elements, planes and convex polygons (dem-core/src/physics/geometry.rs).


// Closest-point regions of a polygon, as geometry.rs's Region.
const REGION_FACE: u32 = 0u;
const REGION_EDGE: u32 = 1u;
const REGION_VERTEX: u32 = 2u;

// Sphere-sphere contact: the point is the middle of the overlap lens.
fn sphere_sphere(pa: vec3<f32>, ra: f32, pb: vec3<f32>, rb: f32) -> ContactGeometry {
    let d = pa - pb;
    let reach = ra + rb;
    let dist2 = dot(d, d);
    if (dist2 >= reach * reach || dist2 == 0.0) {
        return no_contact();
    }
    let dist = sqrt(dist2);
    // One division, three products (dem-core contact_law.rs).
    let normal = d * (1.0 / dist);
    let overlap = reach - dist;
    let point = pa - normal * (ra - overlap * 0.5);
    return ContactGeometry(normal, overlap, point, 0.0, true);
}

// A sphere on the side of a half-space that its normal points to.
fn sphere_plane(p: vec3<f32>, r: f32, point: vec3<f32>, normal: vec3<f32>) -> ContactGeometry {
    let s = dot(p - point, normal);
    if (s >= r) {
        return no_contact();
    }
    let overlap = r - s;
    return ContactGeometry(normal, overlap, p - normal * (r - overlap * 0.5), 0.0, true);
}

struct Closest {
    point: vec3<f32>,
    region: u32,
}

// Closest point on a convex planar polygon (geometry.rs, closest_point_on_polygon).
fn closest_point_on_polygon(p: vec3<f32>, v: ptr<function, Polygon>, count: u32,
                            normal: vec3<f32>) -> Closest {
    var inside = true;
    for (var i = 0u; i < count; i++) {
        let a = (*v)[i];
        let b = (*v)[(i + 1u) % count];
        let out = cross(b - a, normal);
        if (dot(p - a, out) > 0.0) {
            inside = false;
            break;
        }
    }
    if (inside) {
        return Closest(p - normal * dot(p - (*v)[0], normal), REGION_FACE);
    }
    var best = Closest((*v)[0], REGION_VERTEX);
    var best_d2 = 3.4e38;
    for (var i = 0u; i < count; i++) {
        let a = (*v)[i];
        let b = (*v)[(i + 1u) % count];
        let ab = b - a;
        let t = clamp(dot(p - a, ab) / dot(ab, ab), 0.0, 1.0);
        var q = a + ab * t;
        var region = REGION_EDGE;
        if (t <= 0.0) {
            q = a;
            region = REGION_VERTEX;
        } else if (t >= 1.0) {
            q = b;
            region = REGION_VERTEX;
        }
        let d2 = dot(p - q, p - q);
        if (d2 < best_d2) {
            best_d2 = d2;
            best = Closest(q, region);
        }
    }
    return best;
}

struct PolygonTouch {
    geo: ContactGeometry,
    region: u32,
}

// A sphere touching a polygon, from either side (geometry.rs, WallElement::contact).
fn sphere_polygon(p: vec3<f32>, r: f32, v: ptr<function, Polygon>, count: u32,
                  normal: vec3<f32>) -> PolygonTouch {
    let c = closest_point_on_polygon(p, v, count, normal);
    let d = p - c.point;
    let dist2 = dot(d, d);
    if (dist2 >= r * r) {
        return PolygonTouch(no_contact(), c.region);
    }
    let dist = sqrt(dist2);
    // A centre exactly on the polygon has no direction to go: use the face normal.
    var n = normal;
    if (dist > 0.0) {
        n = d / dist;
    }
    let overlap = r - dist;
    return PolygonTouch(ContactGeometry(n, overlap, p - n * (r - overlap * 0.5), 0.0, true), c.region);
}

// Whether q lies on the polygon within tol (geometry.rs, point_on_polygon).
fn point_on_polygon(q: vec3<f32>, v: ptr<function, Polygon>, count: u32, normal: vec3<f32>,
                    tol: f32) -> bool {
    let c = closest_point_on_polygon(q, v, count, normal);
    let d = q - c.point;
    return dot(d, d) <= tol * tol;
}
