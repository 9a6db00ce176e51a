// A moving wall's pose and what it does to points, directions and
// orientations: the twin of dem-core/src/physics/wall_motion.rs (`WallPose`:
// to_frame, point_to_world, vector_to_world, velocity_at) and of the frame
// change of dem-cpu/src/moving_walls.rs (a polyhedron's orientation in the
// wall's frame, a contact brought back to the world). The pose itself is not
// computed here: the host evaluates dem-core's `WallMotion::pose_in` at each
// step's time in f64, as the CPU does, and writes it into the pose table
// (upload/wall_poses.rs, `wall_pose_rows`). Reads and writes no buffer.

struct WallPose {
    // The rotation's columns (w unused): world = rotation * frame + shift.
    r0: vec4<f32>,
    r1: vec4<f32>,
    r2: vec4<f32>,
    shift: vec4<f32>,
    // The velocity field of the wall's material: velocity + omega x (x - centre).
    velocity: vec4<f32>,
    omega: vec4<f32>,
    centre: vec4<f32>,
    // The rotation as a unit quaternion (x, y, z, w).
    turn: vec4<f32>,
}

// A world point in the wall's frame: rotation^T (p - shift).
fn pose_to_frame(pose: WallPose, p: vec3<f32>) -> vec3<f32> {
    let d = p - pose.shift.xyz;
    return vec3<f32>(dot(pose.r0.xyz, d), dot(pose.r1.xyz, d), dot(pose.r2.xyz, d));
}

// A direction of the wall's frame in the world.
fn pose_vector_to_world(pose: WallPose, v: vec3<f32>) -> vec3<f32> {
    return pose.r0.xyz * v.x + pose.r1.xyz * v.y + pose.r2.xyz * v.z;
}

// A point of the wall's frame in the world.
fn pose_point_to_world(pose: WallPose, q: vec3<f32>) -> vec3<f32> {
    return pose_vector_to_world(pose, q) + pose.shift.xyz;
}

// The velocity of the wall's material at world point x.
fn pose_velocity_at(pose: WallPose, x: vec3<f32>) -> vec3<f32> {
    return pose.velocity.xyz + cross(pose.omega.xyz, x - pose.centre.xyz);
}

// A body's orientation seen in the wall's frame: turn^-1 q.
fn pose_orient_to_frame(pose: WallPose, q: vec4<f32>) -> vec4<f32> {
    return quat_mul(vec4<f32>(-pose.turn.xyz, pose.turn.w), q);
}

// A contact found along the wall's axes, its point from the particle's
// centre, along the world's (the CPU's `to_world`).
fn pose_geometry_to_world(pose: WallPose, geo: ContactGeometry) -> ContactGeometry {
    var out = geo;
    out.normal = pose_vector_to_world(pose, geo.normal);
    out.point = pose_vector_to_world(pose, geo.point);
    return out;
}

// A polyhedron's contact pieces found along the wall's axes, their points
// from the particle's centre, along the world's.
fn pose_manifold_to_world(pose: WallPose, m: Manifold) -> Manifold {
    var out = m;
    out.normal = pose_vector_to_world(pose, m.normal);
    out.weighted_sum = pose_vector_to_world(pose, m.weighted_sum);
    out.patch_moment = pose_vector_to_world(pose, m.patch_moment);
    return out;
}
