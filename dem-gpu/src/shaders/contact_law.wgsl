// The contact force law: the WGSL twin of dem-core/src/physics/contact_law.rs, line
// by line (equations: docs/PHYSICS.md). A contact is between body a and body b
// (a particle, or a fixed wall when `b_is_wall`); the normal points from b to
// a; forces are on a, and b receives the opposite.

struct Body {
    pos: vec3<f32>,
    mass: f32,
    vel: vec3<f32>,
    // Moment of inertia about the centre (the mean principal moment of a polyhedron).
    inertia: f32,
    omega: vec3<f32>,
}

fn velocity_at(b: Body, point: vec3<f32>) -> vec3<f32> {
    return b.vel + cross(b.omega, point - b.pos);
}

// The coefficients of one contact, the pair's effective mass folded in.
struct ContactLaw {
    kn: f32,
    cn: f32,
    friction: f32,
    rolling_friction: f32,
    // 0: stick-slip; 1: Cundall-Strack spring with kt, ct.
    tangential: u32,
    kt: f32,
    ct: f32,
    dt: f32,
    inv_dt: f32,
    // F_N is raised to at least this: 0 when clamped, the most negative f32 when not.
    normal_floor: f32,
}

struct ContactForce {
    force_on_a: vec3<f32>,
    normal_force: f32,
    torque_on_a: vec3<f32>,
    torque_on_b: vec3<f32>,
    // The Cundall-Strack spring after this step (zero for stick-slip).
    spring: vec3<f32>,
}

fn effective_mass(ma: f32, mb: f32) -> f32 {
    return ma * mb / (ma + mb);
}

// The force of one contact; `spring` is the contact's tangential spring from
// the last step (Cundall-Strack only).
fn contact_force(geo: ContactGeometry, a: Body, b: Body, b_is_wall: bool, m_eff: f32,
                 law: ContactLaw, spring_in: vec3<f32>) -> ContactForce {
    let n = geo.normal;
    let va = velocity_at(a, geo.point);
    var vb = vec3<f32>(0.0);
    if (!b_is_wall) {
        vb = velocity_at(b, geo.point);
    }
    let v_rel = va - vb;
    let vn = dot(v_rel, n);

    // Normal: F_N = K_n delta - C_n (V_R . n), along n, raised to the floor.
    let fn_raw = law.kn * geo.overlap - law.cn * vn;
    let fn_mag = select(fn_raw, law.normal_floor, fn_raw < law.normal_floor);
    let coulomb = law.friction * abs(fn_mag);

    let v_t = v_rel - n * vn;
    var f_t = vec3<f32>(0.0);
    var spring = vec3<f32>(0.0);
    if (law.tangential == 0u) {
        let vt2 = dot(v_t, v_t);
        if (vt2 > 0.0) {
            // min(|V1T|, |V2T|, mu |V_T|) on squares; a wall has no speed of its own.
            var cap2 = law.friction * law.friction * vt2;
            let vat = va - n * dot(va, n);
            cap2 = min(cap2, dot(vat, vat));
            if (!b_is_wall) {
                let vbt = vb - n * dot(vb, n);
                cap2 = min(cap2, dot(vbt, vbt));
            }
            let cap = sqrt(cap2);
            let vt = sqrt(vt2);
            let mag = min(coulomb, cap * m_eff * law.inv_dt);
            f_t = v_t * (-mag / vt);
        }
    } else {
        // Keep the stored spring in the current tangent plane, at its length.
        let old_len = length(spring_in);
        var xi = spring_in - n * dot(spring_in, n);
        let in_plane = length(xi);
        if (in_plane > 0.0) {
            xi = xi * (old_len / in_plane);
        }
        xi = xi + v_t * law.dt;
        let f_spring = xi * (-law.kt);
        let fs_mag = length(f_spring);
        if (fs_mag > coulomb) {
            // Sliding: the spring is cut back to the Coulomb limit, no damping.
            xi = xi * (coulomb / fs_mag);
            f_t = xi * (-law.kt);
        } else {
            let f = f_spring - v_t * law.ct;
            let f_mag = length(f);
            if (f_mag > coulomb) {
                f_t = f * (coulomb / f_mag);
            } else {
                f_t = f;
            }
        }
        spring = xi;
    }

    let force_on_a = n * fn_mag + f_t;
    var torque_on_a = cross(geo.point - a.pos, force_on_a);
    var torque_on_b = vec3<f32>(0.0);
    if (!b_is_wall) {
        torque_on_b = cross(geo.point - b.pos, -force_on_a);
    }
    if (law.rolling_friction > 0.0) {
        let m_roll = rolling_torque(geo, a, b, b_is_wall, fn_mag, law);
        torque_on_a = torque_on_a + m_roll;
        torque_on_b = torque_on_b - m_roll;
    }
    if (geo.patch_area > 0.0) {
        let m_patch = patch_torque(geo, a, b, b_is_wall, fn_mag, law);
        torque_on_a = torque_on_a + m_patch;
        torque_on_b = torque_on_b - m_patch;
    }
    return ContactForce(force_on_a, fn_mag, torque_on_a, torque_on_b, spring);
}

// The spin of a relative to b (a wall does not turn) and the pair's effective
// moment of inertia in w (contact_law.rs, relative_spin).
fn relative_spin(a: Body, b: Body, b_is_wall: bool) -> vec4<f32> {
    if (b_is_wall) {
        return vec4<f32>(a.omega, a.inertia);
    }
    return vec4<f32>(a.omega - b.omega, a.inertia * b.inertia / (a.inertia + b.inertia));
}

// Twisting friction and rocking damping of a contact patch (contact_law.rs, patch_torque).
fn patch_torque(geo: ContactGeometry, a: Body, b: Body, b_is_wall: bool, fn_mag: f32,
                law: ContactLaw) -> vec3<f32> {
    let n = geo.normal;
    let spin = relative_spin(a, b, b_is_wall);
    let w_rel = spin.xyz;
    let i_eff = spin.w;
    let w_n = dot(w_rel, n);
    let inv_pi = 0.31830988618379067;
    let rocking = (w_rel - n * w_n) * (-law.cn * geo.patch_area * inv_pi * 0.25);
    if (w_n == 0.0) {
        return rocking;
    }
    let lever = (2.0 / 3.0) * sqrt(geo.patch_area * inv_pi);
    let mag = min(law.friction * abs(fn_mag) * lever, i_eff * abs(w_n) * law.inv_dt);
    return rocking + n * (-mag * sign(w_n));
}

// Constant rolling resistance (contact_law.rs, rolling_torque).
fn rolling_torque(geo: ContactGeometry, a: Body, b: Body, b_is_wall: bool, fn_mag: f32,
                  law: ContactLaw) -> vec3<f32> {
    let n = geo.normal;
    let spin = relative_spin(a, b, b_is_wall);
    let w_rel = spin.xyz;
    let i_eff = spin.w;
    let w_roll = w_rel - n * dot(w_rel, n);
    let w_mag = length(w_roll);
    if (w_mag == 0.0) {
        return vec3<f32>(0.0);
    }
    let lever_a = length(geo.point - a.pos);
    var r_eff = lever_a;
    if (!b_is_wall) {
        let lever_b = length(geo.point - b.pos);
        r_eff = lever_a * lever_b / (lever_a + lever_b);
    }
    let mag = min(law.rolling_friction * abs(fn_mag) * r_eff, i_eff * w_mag * law.inv_dt);
    return w_roll * (-mag / w_mag);
}
