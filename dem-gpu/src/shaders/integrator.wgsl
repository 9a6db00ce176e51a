// Velocity Verlet and symplectic Euler: the WGSL twin of dem-core/src/physics/integrator.rs.

// The kicks before the drift and after the force pass, as lengths of time
// (Integrator::kick_fractions times dt): integrator 0 is velocity Verlet
// (dt/2, dt/2), 1 symplectic Euler (dt, 0).
fn kick_lengths(integrator: u32, dt: f32) -> vec2<f32> {
    if (integrator == 1u) {
        return vec2<f32>(dt, 0.0);
    }
    return vec2<f32>(0.5 * dt, 0.5 * dt);
}

// A particle's motion as the integrator changes it.
struct Motion {
    pos: vec3<f32>,
    vel: vec3<f32>,
    omega: vec3<f32>,
    orient: vec4<f32>,
}

// v += F/m half_dt and w += T/I half_dt (isotropic body; half_dt is the kick's length).
fn half_kick(m: Motion, force: vec3<f32>, torque: vec3<f32>, inv_mass: f32, inv_inertia: f32,
             half_dt: f32) -> Motion {
    var out = m;
    out.vel = m.vel + force * (inv_mass * half_dt);
    out.omega = m.omega + torque * (inv_inertia * half_dt);
    return out;
}

// w += R I^-1 R^T T half_dt for principal moments whose inverses are inv_inertia.
fn half_kick_spin(omega: vec3<f32>, torque: vec3<f32>, orient: vec4<f32>, inv_inertia: vec3<f32>,
                  half_dt: f32) -> vec3<f32> {
    let t_body = quat_rotate_inv(orient, torque);
    return omega + quat_rotate(orient, t_body * inv_inertia) * half_dt;
}

// x += v dt; the orientation turned by w dt (world-frame w).
fn drift(m: Motion, dt: f32) -> Motion {
    var out = m;
    out.pos = m.pos + m.vel * dt;
    if (any(m.omega != vec3<f32>(0.0))) {
        let turn = quat_from_scaled_axis(m.omega * dt);
        out.orient = normalize(quat_mul(turn, m.orient));
    }
    return out;
}

// Free rotation of a body with principal moments `inertia` over dt by the
// NO_SQUISH splitting 3(dt/2) 2(dt/2) 1(dt) 2(dt/2) 3(dt/2) (integrator.rs, free_rotation).
fn free_rotation(m: Motion, inertia: vec3<f32>, dt: f32) -> Motion {
    let half = dt * 0.5;
    var l = quat_rotate_inv(m.orient, m.omega) * inertia;
    var q = m.orient;
    let axes = array<u32, 5>(2u, 1u, 0u, 1u, 2u);
    let steps = array<f32, 5>(half, half, dt, half, half);
    for (var s = 0u; s < 5u; s++) {
        let k = axes[s];
        var axis = vec3<f32>(0.0);
        axis[k] = 1.0;
        let angle = l[k] / inertia[k] * steps[s];
        let turn = vec4<f32>(axis * sin(0.5 * angle), cos(0.5 * angle));
        q = quat_mul(q, turn);
        // The body frame turned by `turn`: L, fixed in the world, turns back in it.
        l = quat_rotate_inv(turn, l);
    }
    var out = m;
    out.orient = normalize(q);
    out.omega = quat_rotate(out.orient, l / inertia);
    return out;
}
