// Moving walls in the walls stage: the twin of dem-cpu/src/moving_walls.rs.
// A moving wall's elements stay where they are at t = 0 (its frame); each
// step the particle is taken into the frame of the element's wall for the
// element tests, the contact is brought back to the world, and the contact
// law sees the particle's velocity less the wall surface's there
// (docs/PHYSICS.md, "Moving walls"). The poses are the host's, one row per
// step of the submission (upload/wall_poses.rs, `write_wall_poses`): the row of this
// step is status.step less the table's first step. A fixed wall (pose 0)
// takes none of this: each helper is the identity for it. Reads walls,
// wall_poses, status.step.

fn wall_moves(e: u32) -> bool {
    return walls[e].pose != 0u;
}

// The pose of element e's wall at this step (a moving wall's element only).
fn wall_pose_now(e: u32) -> WallPose {
    let row = atomicLoad(&status.step) - wall_poses.first_step;
    return wall_poses.rows[row * wall_poses.moving + walls[e].pose - 1u];
}

// The origin of element e's frame (its point and vertices are relative to it).
fn wall_origin(e: u32) -> VoxelPos {
    return VoxelPos(walls[e].origin_centre, walls[e].origin_offset);
}

// Particle me's centre in element e's frame: a difference of positions
// (position.wgsl) for a fixed wall; in the wall's frame from the rounded
// position for a moving one (the CPU's Walls::in_frame).
fn wall_local(e: u32, me: Particle) -> vec3<f32> {
    if (!wall_moves(e)) {
        return voxel_relative(wall_origin(e), particle_place(me));
    }
    return pose_to_frame(wall_pose_now(e), particle_position(me)) - voxel_approx(wall_origin(e));
}

// The point q from particle me's centre, in element e's frame (the CPU's
// Walls::point_in_frame).
fn wall_local_point(e: u32, me: Particle, q: vec3<f32>) -> vec3<f32> {
    if (!wall_moves(e)) {
        return voxel_relative(wall_origin(e), particle_place(me)) + q;
    }
    return pose_to_frame(wall_pose_now(e), particle_position(me) + q) - voxel_approx(wall_origin(e));
}

// A body's orientation q in the frame of element e's wall.
fn wall_frame_orient(e: u32, q: vec4<f32>) -> vec4<f32> {
    if (!wall_moves(e)) {
        return q;
    }
    return pose_orient_to_frame(wall_pose_now(e), q);
}

// A sphere's contact with element e, found in its frame with the particle
// at `at`, in the particle's frame (its centre at the origin, the world's axes).
fn wall_geometry_to_particle(e: u32, geo: ContactGeometry, at: vec3<f32>) -> ContactGeometry {
    if (!geo.hit) {
        return geo;
    }
    var out = geo;
    out.point = geo.point - at;
    if (wall_moves(e)) {
        out = pose_geometry_to_world(wall_pose_now(e), out);
    }
    return out;
}

// A polyhedron's contact with element e, found in its frame with the
// particle at `at`, in the particle's frame (the CPU's Manifold::shifted).
fn wall_manifold_to_particle(e: u32, m: Manifold, at: vec3<f32>) -> Manifold {
    if (!m.hit) {
        return m;
    }
    var out = m;
    out.weighted_sum = m.weighted_sum - at * m.weight;
    out.patch_moment = m.patch_moment - at * m.patch_weight;
    if (wall_moves(e)) {
        out = pose_manifold_to_world(wall_pose_now(e), out);
    }
    return out;
}

// The particle as the contact law sees it against element e: from the wall's
// surface at the contact point (its velocity less the surface's, its spin
// unchanged), so that the fixed wall's rule applies (the CPU's add_special_contact).
fn body_against_wall(e: u32, me: Particle, point: vec3<f32>) -> Body {
    var body = body_at(me, vec3<f32>(0.0));
    if (wall_moves(e)) {
        body.vel -= pose_velocity_at(wall_pose_now(e), particle_position(me) + point);
    }
    return body;
}
