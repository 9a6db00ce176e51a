// Shared by every kernel: the contact geometry that every contact rule
// produces (dem-core/src/physics/contact_law.rs, ContactGeometry) and quaternion
// helpers. Quaternions are vec4 (x, y, z, w), WGSL's order; the Rust side
// stores (w, x, y, z) and converts at upload.

// A wall polygon's vertices, in a function-local array (at most 16). Write
// `Polygon`, never the array type again: naga (wgpu 30) treats a second spelling
// as another type and refuses the call.
alias Polygon = array<vec3<f32>, 16>;

struct ContactGeometry {
    // Unit normal from b to a.
    normal: vec3<f32>,
    // Overlap depth, > 0 when touching.
    overlap: f32,
    // Where the force acts.
    point: vec3<f32>,
    // Area of a polyhedron's contact patch; 0 for a point contact.
    patch_area: f32,
    // Whether the bodies touch at all (the Rust side returns an Option).
    hit: bool,
}

// A polyhedron contact as the Rust Manifold keeps it (polyhedron_contact.rs) (sums, so that pieces of one contact merge);
// hit = false is the Rust None.
struct Manifold {
    // Unit normal from b to a.
    normal: vec3<f32>,
    // The largest depth of the contact's points.
    overlap: f32,
    // sum d_i p_i.
    weighted_sum: vec3<f32>,
    // sum d_i.
    weight: f32,
    // int d p over the patch.
    patch_moment: vec3<f32>,
    // int d over the patch.
    patch_weight: f32,
    // The patch's area (projected on the reference plane).
    patch_area: f32,
    hit: bool,
}

fn no_contact() -> ContactGeometry {
    return ContactGeometry(vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0.0, false);
}

// v rotated by the unit quaternion q (x_world = q v q*).
fn quat_rotate(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    let t = 2.0 * cross(q.xyz, v);
    return v + q.w * t + cross(q.xyz, t);
}

// v rotated by the inverse of q (world to body frame).
fn quat_rotate_inv(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    return quat_rotate(vec4<f32>(-q.xyz, q.w), v);
}

// The Hamilton product a b (first b, then a).
fn quat_mul(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(
        a.w * b.xyz + b.w * a.xyz + cross(a.xyz, b.xyz),
        a.w * b.w - dot(a.xyz, b.xyz),
    );
}

// The rotation by the angle |v| about v / |v| (nalgebra's from_scaled_axis).
fn quat_from_scaled_axis(v: vec3<f32>) -> vec4<f32> {
    let angle = length(v);
    if (angle == 0.0) {
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    let half = 0.5 * angle;
    return vec4<f32>(v * (sin(half) / angle), cos(half));
}

// The rotation matrix of q (columns are the body axes in the world).
fn quat_matrix(q: vec4<f32>) -> mat3x3<f32> {
    return mat3x3<f32>(
        quat_rotate(q, vec3<f32>(1.0, 0.0, 0.0)),
        quat_rotate(q, vec3<f32>(0.0, 1.0, 0.0)),
        quat_rotate(q, vec3<f32>(0.0, 0.0, 1.0)),
    );
}
