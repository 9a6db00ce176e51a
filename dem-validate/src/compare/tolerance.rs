//! Tolerances of a cross-check of a backend that holds its state in f32 against
//! the f64 reference (docs/COMPARE.md derives each): the per-contact and
//! per-particle bounds of what rounding a state to f32 changes in its forces and
//! torques ([`bounds`], from [`contact_bound`] and the position errors
//! [`pair_delta_d`] and [`wall_delta_d`]), and the f32 spacing [`ulp32`] they
//! are built on. The Student t quantiles of the bulk check are in
//! student_t.rs.

use dem_core::model::{Model, ParticleInit};
use dem_core::physics::contact_law::TangentialModel;
use dem_core::physics::geometry::element_origin;
use dem_core::physics::geometry::WallElement;
use dem_core::physics::material::damping_coefficient;
use dem_core::physics::narrow_phase::{contact, wall_contact};
use dem_core::State;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// The orientation of a body as the narrow phase takes it. Bitwise the
/// quaternion of the former path (a particle's `UnitQuaternion` overwritten
/// through `as_mut_unchecked`, then `renormalize()`): nalgebra's
/// `Unit::renormalize` and `Unit::new_normalize` (which `from_quaternion`
/// calls) both take `coords.norm()` and `unscale_mut` by it. A unit test holds
/// the two side by side.
fn orientation(d: &Body) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(d.q[0], d.q[1], d.q[2], d.q[3]))
}

/// A pair's overlap and normal in the reference geometry (None: apart).
fn pair_manifold(model: &Model, a: &Body, b: &Body) -> Option<(f64, Vector3<f64>)> {
    let (qa, qb) = (orientation(a), orientation(b));
    let (sa, sb) = (
        model.shape_of(a.init).solid(),
        model.shape_of(b.init).solid(),
    );
    contact(sa, (&a.pos, &qa), sb, (&b.pos, &qb))
        .filter(|m| m.overlap > 0.0)
        .map(|m| (m.overlap, m.normal))
}

/// A particle's overlap and normal with a wall element (None: apart).
fn wall_manifold(model: &Model, a: &Body, e: &WallElement<f64>) -> Option<(f64, Vector3<f64>)> {
    let q = orientation(a);
    wall_contact(model.shape_of(a.init).solid(), (&a.pos, &q), e)
        .filter(|m| m.overlap > 0.0)
        .map(|m| (m.overlap, m.normal))
}

/// The overlap of a pair in the reference geometry (None: apart).
fn pair_overlap(model: &Model, a: &Body, b: &Body) -> Option<f64> {
    let (qa, qb) = (orientation(a), orientation(b));
    let (sa, sb) = (
        model.shape_of(a.init).solid(),
        model.shape_of(b.init).solid(),
    );
    contact(sa, (&a.pos, &qa), sb, (&b.pos, &qb))
        .map(|m| m.overlap)
        .filter(|o| *o > 0.0)
}

/// A polyhedron contact's overlap and normal in the reference geometry, with
/// `body` at `pos` turned to `q` (None: apart).
type Pose<'a> = dyn Fn(&Vector3<f64>, &UnitQuaternion<f64>) -> Option<(f64, Vector3<f64>)> + 'a;

/// How far a polyhedron contact's overlap and normal move when its body moves
/// by the f32 rounding of the pose (docs/COMPARE.md, "Polyhedra"). The
/// separating-axis rule is not smooth: where two axes give nearly the same
/// depth, or a face contact and an edge contact trade places, a pose moved by
/// rounding gives another normal and depth. So this is measured, not bounded
/// in closed form: the contact evaluated with the body shifted by `shift` along
/// each axis both ways and turned by `shift / r` about each axis both ways (12
/// poses). Returns the largest change of the overlap (a contact that vanishes
/// counts its whole overlap) and of the normal.
fn pose_spread(
    contact_at: &Pose,
    base: (f64, Vector3<f64>),
    pos: &Vector3<f64>,
    q: &UnitQuaternion<f64>,
    shift: f64,
    r: f64,
) -> (f64, f64) {
    let (mut d_overlap, mut d_normal): (f64, f64) = (0.0, 0.0);
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let mut step = Vector3::zeros();
            step[axis] = sign * shift;
            let turned = UnitQuaternion::from_scaled_axis(step / r) * q;
            for moved in [contact_at(&(pos + step), q), contact_at(pos, &turned)] {
                match moved {
                    Some((o, n)) => {
                        d_overlap = d_overlap.max((o - base.0).abs());
                        d_normal = d_normal.max((n - base.1).norm());
                    }
                    None => d_overlap = d_overlap.max(base.0),
                }
            }
        }
    }
    (d_overlap, d_normal)
}

/// The overlap of a particle with a wall element (None: apart).
fn wall_overlap(model: &Model, a: &Body, e: &WallElement<f64>) -> Option<f64> {
    let q = orientation(a);
    wall_contact(model.shape_of(a.init).solid(), (&a.pos, &q), e)
        .map(|m| m.overlap)
        .filter(|o| *o > 0.0)
}

/// Machine epsilon of f32 (the spacing of f32 numbers just above 1).
pub const EPS32: f64 = f32::EPSILON as f64;

/// Spacing of f32 numbers at |x|.
pub fn ulp32(x: f64) -> f64 {
    let a = (x.abs() as f32).max(f32::MIN_POSITIVE);
    (f32::from_bits(a.to_bits() + 1) - a) as f64
}

/// Position error of a pair contact's overlap in an f32 backend that holds
/// positions in voxels of size `voxel` (dem-core `position`;
/// docs/COMPARE.md, "Check 1"): per axis, both offsets rounded (half the
/// spacing at V/2 each), their difference (half the spacing at V) and the
/// relative vector (half the spacing at `d`, the centres' distance); the
/// distance's own arithmetic (2 eps32 d), the radii rounded to f32, and, for
/// a polyhedron, its corners rebuilt from position and orientation in f32.
pub fn pair_delta_d(voxel: f64, d: f64, r_a: f64, r_b: f64, polyhedron: bool) -> f64 {
    3f64.sqrt() * (ulp32(0.5 * voxel) + 0.5 * (ulp32(voxel) + ulp32(d)))
        + 2.0 * EPS32 * d
        + 0.5 * (ulp32(r_a) + ulp32(r_b))
        + corners(polyhedron, r_a + r_b)
}

/// Position error of a wall contact's overlap (as [`pair_delta_d`]): the
/// particle is placed in the element's frame by a difference of positions
/// (half the spacing at `lever`, its distance from the element's origin), the
/// element's points are held relative to the origin (half the spacing at
/// `extent`, their largest distance from it; 0 for a plane), and the
/// distance to the element is a dot product with an f32 normal over the
/// lever (4 eps32 lever: five roundings at most of half eps32 and the
/// normal's own rounding, sqrt(3) eps32 / 2, over the lever).
pub fn wall_delta_d(voxel: f64, lever: f64, extent: f64, r: f64, polyhedron: bool) -> f64 {
    let extent = if extent > 0.0 { ulp32(extent) } else { 0.0 };
    3f64.sqrt() * (ulp32(0.5 * voxel) + 0.5 * (ulp32(voxel) + ulp32(lever) + extent))
        + 4.0 * EPS32 * lever
        + 0.5 * ulp32(r)
        + corners(polyhedron, r)
}

/// A polyhedron's corners transformed in f32: 4 eps32 of the radii.
fn corners(polyhedron: bool, radii: f64) -> f64 {
    if polyhedron {
        4.0 * EPS32 * radii
    } else {
        0.0
    }
}

/// A particle of a state, as the bounds read it.
#[derive(Clone, Copy)]
pub struct Body<'a> {
    pub init: &'a ParticleInit,
    pub pos: Vector3<f64>,
    pub vel: Vector3<f64>,
    pub omega: Vector3<f64>,
    /// Orientation (w, x, y, z).
    pub q: [f64; 4],
}

/// Per-particle tolerances of force and torque on one state, from the contacts
/// the state has (docs/COMPARE.md, "Check 1").
pub struct Bounds {
    /// Per particle, in the state's order: tolerance of |F_c - F_r|, N.
    pub force: Vec<f64>,
    /// Tolerance of |T_c - T_r|, N m.
    pub torque: Vec<f64>,
    /// Contacts at the edge of contact (within 2 delta_d of touching).
    pub marginal: usize,
    /// Contacts the geometric pass found.
    pub contacts: usize,
}

/// One contact as its bound reads it.
#[derive(Clone, Copy, Debug)]
pub struct Contact {
    /// Overlap in the reference state, m (0 for a near miss).
    pub overlap: f64,
    /// Position error of the overlap, m ([`pair_delta_d`], [`wall_delta_d`]).
    pub delta_d: f64,
    /// The pair's normal stiffness k (N/m), damping ratio, friction mu and
    /// rolling friction mu_r (0 where the scene has no rolling resistance).
    pub stiffness: f64,
    pub damping_ratio: f64,
    pub friction: f64,
    pub rolling_friction: f64,
    /// At the edge of contact: it may exist in one backend only.
    pub marginal: bool,
    /// A polyhedron contact's largest change of overlap (m) and of normal
    /// under poses moved by rounding ([`pose_spread`]); 0 for spheres.
    pub overlap_spread: f64,
    pub normal_spread: f64,
}

/// One contact's share of the tolerances of its particle(s).
pub struct ContactBound {
    /// Bound of the error of the contact force, N.
    pub df: f64,
    /// Bound of the error of its torque on a, and on b, N m.
    pub dt_a: f64,
    pub dt_b: f64,
}

/// The bound of one contact between `a` and `b` (None: a wall), docs/COMPARE.md,
/// "Check 1".
pub fn contact_bound(model: &Model, a: &Body, b: Option<&Body>, c: &Contact) -> ContactBound {
    let Contact {
        overlap,
        delta_d: dd,
        stiffness: k,
        damping_ratio,
        friction,
        rolling_friction: rolling,
        marginal,
        overlap_spread,
        normal_spread,
    } = *c;
    let dt = model.time_step;
    let ma = a.init.mass;
    let m_eff = match b {
        Some(b) => ma * b.init.mass / (ma + b.init.mass),
        None => ma,
    };
    let ia = a.init.inertia.max();
    let i_eff = match b {
        Some(b) => ia * b.init.inertia.max() / (ia + b.init.inertia.max()),
        None => ia,
    };
    let cn = damping_coefficient(k, m_eff, damping_ratio);
    let (rb, vb, wb) = match b {
        Some(b) => (b.init.radius, b.vel, b.omega),
        None => (f64::INFINITY, Vector3::zeros(), Vector3::zeros()),
    };
    let ra = a.init.radius;
    let r_min = ra.min(rb);
    let v_rel = (a.vel - vb).norm() + a.omega.norm() * ra + wb.norm() * rb.min(1e300);
    let w_rel = (a.omega - wb).norm();
    // Direction error of the normal.
    let dn = dd / r_min;
    // Rounding of the velocities and the tilt of the normal.
    let dv = EPS32 * (a.vel.norm() + vb.norm() + a.omega.norm() * ra + wb.norm() * rb.min(1e300))
        + v_rel * dn;
    let dw = EPS32 * (a.omega.norm() + wb.norm()) + w_rel * dn;
    let f = k * overlap.max(0.0) + cn * v_rel;
    // Normal force: spring on the overlap error, dashpot on the velocity error,
    // relative rounding of the arithmetic.
    let dfn = k * dd + cn * dv + 8.0 * EPS32 * f;
    // Tangential: Coulomb part mu dF_N; the velocity-capped part moves with the
    // velocity error times m_eff / dt (stick-slip) or (K_t dt + C_t) (a spring
    // that starts at zero after a reset); the whole force turns with the normal.
    let g_t = match model.contact.tangential {
        TangentialModel::StickSlip => m_eff / dt,
        TangentialModel::CundallStrack {
            stiffness_ratio,
            damping_ratio,
        } => stiffness_ratio * k * dt + damping_ratio * cn,
    };
    // A polyhedron contact whose rule may switch within rounding: the spring on
    // the overlap's change and the force turned by the normal's.
    let switch = (1.0 + friction) * (k * overlap_spread + f * normal_spread);
    let mut df = (1.0 + friction) * (dfn + f * dn) + 2.0 * g_t * dv + switch;
    if marginal {
        // At the edge of contact the whole force may be there in one backend only:
        // the spring on at most 2 delta_d plus the dashpot and its friction.
        df += (1.0 + friction) * (k * (overlap.max(0.0) + 2.0 * dd) + cn * v_rel);
    }
    // Torque: lever times the force error, force times the error of its point
    // (spheres: a few delta_d; polyhedra: the depth-weighted patch centroid moves by up to
    // its size times delta_d / overlap), rolling and patch torques (mu_r R dF_N, and
    // their spin caps I_eff / dt times the spin error).
    let point_error = |r: f64, poly: bool| {
        if poly {
            2.0 * r * (dd / overlap.max(dd)).min(1.0) + 2.0 * dd
        } else {
            2.0 * dd
        }
    };
    let poly_a = model.shape_of(a.init).polyhedron().is_some();
    let spin = (rolling + friction) * r_min.min(ra) * dfn + 3.0 * i_eff / dt * dw;
    let dt_a = ra * df + f * (1.0 + friction) * point_error(ra, poly_a) + spin;
    let dt_b = match b {
        Some(b) => {
            let poly_b = model.shape_of(b.init).polyhedron().is_some();
            rb * df + f * (1.0 + friction) * point_error(rb, poly_b) + spin
        }
        None => 0.0,
    };
    ContactBound { df, dt_a, dt_b }
}

/// Per-particle tolerances of a state of a model (check 1).
pub fn bounds(model: &Model, state: &State) -> Bounds {
    let n = state.ids.len();
    let bodies: Vec<Body> = (0..n)
        .map(|k| {
            let p = state.positions[k];
            let q = state.orientations[k];
            Body {
                init: &model.particles[state.ids[k] as usize],
                pos: Vector3::from(p),
                vel: Vector3::from(state.velocities[k]),
                omega: Vector3::from(state.angular_velocities[k]),
                q,
            }
        })
        .collect();
    let g = model.gravity.norm();
    let mut force: Vec<f64> = bodies
        .iter()
        .map(|d| 8.0 * EPS32 * d.init.mass * g + 1e-300)
        .collect();
    let mut torque = vec![1e-300; n];
    let (mut marginal, mut contacts) = (0, 0);
    let rolling_on = model.contact.rolling_resistance;
    // Position error of a contact's overlap (docs/COMPARE.md).
    let voxel = model.voxel_size();
    let is_poly = |a: &Body| model.shape_of(a.init).polyhedron().is_some();
    // Pairs: sweep along x.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| bodies[i].pos.x.total_cmp(&bodies[j].pos.x));
    let r_max = bodies.iter().map(|d| d.init.radius).fold(0.0, f64::max);
    // A margin far above any position error (which is below 1e-6 of 2 r_max).
    let margin = 1e-3 * r_max;
    for (s, &i) in order.iter().enumerate() {
        for &j in &order[s + 1..] {
            let (a, b) = (&bodies[i], &bodies[j]);
            if b.pos.x - a.pos.x > 2.0 * r_max + margin {
                break;
            }
            let (ra, rb) = (a.init.radius, b.init.radius);
            let d = (a.pos - b.pos).norm();
            if d >= ra + rb + margin {
                continue;
            }
            let dd = pair_delta_d(voxel, d, ra, rb, is_poly(a) || is_poly(b));
            let reach = a.init.radius + b.init.radius + 2.0 * dd;
            if (a.pos - b.pos).norm_squared() >= reach * reach {
                continue;
            }
            let overlap = pair_overlap(model, a, b);
            // Edge of contact: within 2 delta_d of touching (for a near miss, try b moved
            // 2 delta_d towards a along the centre line).
            let near_miss = overlap.is_none() && {
                let shift = (a.pos - b.pos).normalize() * (2.0 * dd);
                let moved = Body {
                    pos: b.pos + shift,
                    ..*b
                };
                pair_overlap(model, a, &moved).is_some()
            };
            let is_marginal = near_miss || overlap.is_some_and(|o| o <= 2.0 * dd);
            if overlap.is_none() && !near_miss {
                continue;
            }
            if overlap.is_some() {
                contacts += 1;
            }
            if is_marginal {
                marginal += 1;
            }
            let pair = model.materials.pair(a.init.material, b.init.material);
            let m_eff = a.init.mass * b.init.mass / (a.init.mass + b.init.mass);
            let spread = match pair_manifold(model, a, b) {
                Some(base) if is_poly(a) || is_poly(b) => {
                    let (qa, sa, sb) = (
                        orientation(a),
                        model.shape_of(a.init).solid(),
                        model.shape_of(b.init).solid(),
                    );
                    let at = |p: &Vector3<f64>, q: &UnitQuaternion<f64>| {
                        contact(sa, (&a.pos, &qa), sb, (p, q))
                            .filter(|m| m.overlap > 0.0)
                            .map(|m| (m.overlap, m.normal))
                    };
                    pose_spread(&at, base, &b.pos, &orientation(b), dd, rb)
                }
                _ => (0.0, 0.0),
            };
            let contact = Contact {
                overlap: overlap.unwrap_or(0.0),
                delta_d: dd,
                stiffness: pair.normal_stiffness(m_eff),
                damping_ratio: pair.damping_ratio,
                friction: pair.friction,
                rolling_friction: if rolling_on {
                    pair.rolling_friction
                } else {
                    0.0
                },
                marginal: is_marginal,
                overlap_spread: spread.0,
                normal_spread: spread.1,
            };
            let cb = contact_bound(model, a, Some(b), &contact);
            force[i] += cb.df;
            force[j] += cb.df;
            torque[i] += cb.dt_a;
            torque[j] += cb.dt_b;
        }
    }
    // Walls in place at this time.
    let time = state.summary.time;
    for (i, a) in bodies.iter().enumerate() {
        for w in model
            .walls
            .iter()
            .filter(|w| w.removed_at.is_none_or(|t| time < t))
        {
            for e in &w.elements {
                // The element's frame (dem-core `physics::geometry::element_origin`); a
                // moving wall's frame is reached through world coordinates: the
                // rounded position (|x|), the f32 transform R^T (x - shift) (its
                // sums and the rotation's own rounding, over |x - shift|, which
                // |x| + |shift| bounds), and the origin's rounding (|origin|).
                let o = Vector3::from(element_origin(e));
                let lever = (a.pos - o).norm()
                    + w.motion.map_or(0.0, |m| {
                        let shift = m.pose_in::<f64>(time).shift.norm();
                        2.0 * a.pos.norm() + shift + o.norm()
                    });
                let extent = match e {
                    WallElement::Plane { .. } => 0.0,
                    WallElement::Polygon { vertices, .. } => {
                        vertices.iter().map(|v| (v - o).norm()).fold(0.0, f64::max)
                    }
                };
                let dd = wall_delta_d(voxel, lever, extent, a.init.radius, is_poly(a));
                let (q, _) = e.closest_point(&a.pos);
                let gap_centre = (a.pos - q).norm();
                if gap_centre > a.init.radius + 2.0 * dd && e.distance(&a.pos) > 0.0 {
                    continue;
                }
                let overlap = wall_overlap(model, a, e);
                let near_miss = overlap.is_none() && {
                    let towards = q - a.pos;
                    let dir = if towards.norm() > 0.0 {
                        towards.normalize()
                    } else {
                        Vector3::zeros()
                    };
                    let moved = Body {
                        pos: a.pos + dir * (2.0 * dd),
                        ..*a
                    };
                    wall_overlap(model, &moved, e).is_some()
                };
                if overlap.is_none() && !near_miss {
                    continue;
                }
                if overlap.is_some() {
                    contacts += 1;
                }
                let is_marginal = near_miss || overlap.is_some_and(|o| o <= 2.0 * dd);
                if is_marginal {
                    marginal += 1;
                }
                let law = model.materials.wall(a.init.material);
                let spread = match wall_manifold(model, a, e) {
                    Some(base) if is_poly(a) => {
                        let sa = model.shape_of(a.init).solid();
                        let at = |p: &Vector3<f64>, q: &UnitQuaternion<f64>| {
                            wall_contact(sa, (p, q), e)
                                .filter(|m| m.overlap > 0.0)
                                .map(|m| (m.overlap, m.normal))
                        };
                        pose_spread(&at, base, &a.pos, &orientation(a), dd, a.init.radius)
                    }
                    _ => (0.0, 0.0),
                };
                let contact = Contact {
                    overlap: overlap.unwrap_or(0.0),
                    delta_d: dd,
                    stiffness: law.normal_stiffness(a.init.mass),
                    damping_ratio: law.damping_ratio,
                    friction: law.friction,
                    rolling_friction: if rolling_on {
                        law.rolling_friction
                    } else {
                        0.0
                    },
                    marginal: is_marginal,
                    overlap_spread: spread.0,
                    normal_spread: spread.1,
                };
                let cb = contact_bound(model, a, None, &contact);
                force[i] += cb.df;
                torque[i] += cb.dt_a;
            }
        }
    }
    Bounds {
        force,
        torque,
        marginal,
        contacts,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_core::scene::Scene;
    use dem_core::Summary;

    /// single-bounce's bead material (k = 3.2e5 N/m, mu = mu_wall = 0.3, e = 0.45),
    /// radius 4 mm, the particles given (far from each other: where they sit in the
    /// scene does not matter, the states below place them), a floor at z = 0.
    fn model(positions: &[[f64; 3]]) -> Model {
        let particles: String = positions
            .iter()
            .map(|p| {
                format!(
                    "Particle(shape: Sphere(radius: 0.004), material: \"bead\", position: ({}, {}, {})),",
                    p[0], p[1], p[2]
                )
            })
            .collect();
        let text = format!(
            r#"Scene(
                name: "tolerance-test",
                gravity: (0.0, 0.0, -9.81),
                time_step: 1e-6,
                end_time: 0.1,
                output: (interval: 0.001),
                materials: [
                    Material(name: "bead", density: 1600.0, restitution: 0.45, friction: 0.3,
                             wall_friction: 0.3, stiffness: Normal(3.2e5)),
                ],
                particles: [{particles}],
                walls: [
                    (name: "floor", shape: Plane(point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0))),
                ],
            )"#
        );
        let scene = Scene::from_ron(&text, "test").unwrap();
        Model::from_scene(&scene, "test").unwrap()
    }

    /// A state of the model's particles at rest at `positions`.
    fn at_rest(positions: &[[f64; 3]]) -> State {
        let n = positions.len();
        State {
            summary: Summary::default(),
            ids: (0..n as u32).collect(),
            positions: positions.to_vec(),
            velocities: vec![[0.0; 3]; n],
            angular_velocities: vec![[0.0; 3]; n],
            orientations: vec![[1.0, 0.0, 0.0, 0.0]; n],
            forces: Vec::new(),
            torques: Vec::new(),
            contact_counts: Vec::new(),
            wall_loads: Default::default(),
            contact_forces: Default::default(),
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
    }

    /// The bead's mass, 1600 kg/m^3 (4/3) pi (4 mm)^3 = 4.289e-4 kg, and the floor
    /// of the particle force tolerance, 8 eps32 m g (= 4.0e-9 N).
    fn weight_floor(m: &Model) -> f64 {
        let mass = 1600.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.004f64.powi(3);
        assert!(close(m.particles[0].mass, mass));
        assert!(close(m.gravity.norm(), 9.81));
        // As bounds() computes it, from the model's own mass and |g|.
        8.0 * EPS32 * m.particles[0].mass * m.gravity.norm() + 1e-300
    }

    #[test]
    fn ulp32_is_the_f32_spacing() {
        // 1 is 2^0: its spacing is 2^-23; 3 lies in [2, 4): 2^-22; 0.054 in
        // [2^-5, 2^-4): 2^-28; 0 and anything below f32's smallest normal get the
        // spacing of the subnormals, 2^-149.
        assert_eq!(ulp32(1.0), 2f64.powi(-23));
        assert_eq!(ulp32(1.0), EPS32);
        assert_eq!(ulp32(-3.0), 2f64.powi(-22));
        assert_eq!(ulp32(0.054), 2f64.powi(-28));
        assert_eq!(ulp32(0.0), 2f64.powi(-149));
        assert_eq!(ulp32(1e-300), 2f64.powi(-149));
    }

    #[test]
    fn delta_d_is_the_spacing_of_the_voxel_and_the_distance() {
        // Beads of r = 4 mm: the voxel is 2^-6 m (the largest power of two not above
        // twice 8 mm); spacings: 2^-30 at V/2 = 2^-7 and at d = 8 mm, 2^-29 at V, 2^-31 at r.
        // Pair: sqrt(3) (2^-30 + (2^-29 + 2^-30) / 2) + 2 eps32 8 mm + (2^-31 + 2^-31) / 2
        //     = 4.0328e-9 + 1.9073e-9 + 0.4657e-9 = 6.4058e-9 m.
        let v = 2f64.powi(-6);
        let pair = pair_delta_d(v, 0.008, 0.004, 0.004, false);
        assert!((pair - 6.4058e-9).abs() < 1e-13, "{pair}");
        // Far below what plain f32 coordinates at 0.5 m give (sqrt(3) 2 u(0.5) = 2.07e-7 m).
        assert!(pair < 0.035 * 3f64.sqrt() * 2.0 * ulp32(0.5));
        // A polyhedron adds 4 eps32 (r_a + r_b) = 4 2^-23 8 mm = 3.815e-9 m.
        let poly = pair_delta_d(v, 0.008, 0.004, 0.004, true);
        assert!(close(poly - pair, 4.0 * EPS32 * 0.008));
        assert!((4.0 * EPS32 * 0.008 - 3.815e-9).abs() < 1e-12);
        // Wall: a bead 0.1 m from the origin of a polygon 0.07 m across: spacings
        // 2^-27 at the lever (0.1 in [2^-4, 2^-3)) and at the extent (0.07, the same
        // binade), so sqrt(3) (2^-30 + (2^-29 + 2^-27 + 2^-27) / 2) + 4 eps32 0.1
        // + 2^-31 / 2 = 1.6131e-8 + 4.7684e-8 + 2.328e-10 = 6.4048e-8 m: the lever's
        // dot product dominates.
        let wall = wall_delta_d(v, 0.1, 0.07, 0.004, false);
        let hand = 3f64.sqrt() * (2f64.powi(-30) + 0.5 * (2f64.powi(-29) + 2.0 * 2f64.powi(-27)))
            + 4.0 * EPS32 * 0.1
            + 0.5 * 2f64.powi(-31);
        assert!(close(wall, hand), "{wall} {hand}");
        assert!((wall - 6.4048e-8).abs() < 1e-12, "{wall}");
        // A plane has no extent term.
        assert!(close(
            wall_delta_d(v, 0.1, 0.0, 0.004, false),
            hand - 3f64.sqrt() * 0.5 * 2f64.powi(-27)
        ));
    }

    #[test]
    fn a_resting_sphere_on_the_floor() {
        // A bead of r = 4 mm at rest on the floor, 1 um deep (far above 2 delta_d: not
        // at the edge of contact). The floor's origin is its point (0, 0, 0): the lever
        // is z = 0.003999, in [2^-8, 2^-7), spacing 2^-31; the voxel is 2^-6, so
        //   dd = sqrt(3) (2^-30 + (2^-29 + 2^-31) / 2) + 4 eps32 z + 2^-31 / 2
        //      = 3.6295e-9 + 1.9069e-9 + 0.2328e-9             = 5.7692e-9 m.
        // At rest every velocity term is 0, so
        //   F = k o = 3.2e5 1e-6 = 0.32 N,  dF_n = k dd + 8 eps32 F,
        //   dF = (1 + mu)(dF_n + F dd / r)                      = 2.401e-3 N,
        //   tol_T = r dF + (1 + mu) F 2 dd + mu r dF_n
        //         = 9.604e-6 + 4.8e-9 + 2.216e-6                 = 1.182e-5 N m,
        // with mu = 0.3 (the wall friction), plus 8 eps32 m g on the force.
        let z = 0.004 - 1e-6;
        let p = [[0.0, 0.0, z]];
        let m = model(&[[0.0, 0.0, 0.01]]);
        let b = bounds(&m, &at_rest(&p));
        assert_eq!((b.contacts, b.marginal), (1, 0));
        let (k, mu, r) = (3.2e5, 0.3, 0.004);
        let law = m.materials.wall(0);
        assert_eq!((law.normal_stiffness(1.0), law.friction), (k, mu));
        let u = 2f64.powi(-31);
        assert_eq!(ulp32(z), u);
        let dd = 3f64.sqrt() * (2.0 * u + 0.5 * (4.0 * u + u)) + 4.0 * EPS32 * z + 0.5 * u;
        assert!((dd - 5.7692e-9).abs() < 1e-13, "{dd}");
        let o = r - z;
        let f = k * o;
        let dfn = k * dd + 8.0 * EPS32 * f;
        let df = (1.0 + mu) * (dfn + f * dd / r);
        let dt = r * df + (1.0 + mu) * f * 2.0 * dd + mu * r * dfn;
        assert!(close(b.force[0], df + weight_floor(&m)), "{}", b.force[0]);
        assert!(close(b.torque[0], dt), "{}", b.torque[0]);
        assert!((b.force[0] - 2.401e-3).abs() < 0.001e-3, "{}", b.force[0]);
        assert!((b.torque[0] - 1.182e-5).abs() < 0.001e-5, "{}", b.torque[0]);
    }

    #[test]
    fn a_pair_out_of_reach_has_no_contact() {
        // Two beads 1 mm apart, well above the floor: no contact; each particle keeps
        // only the floor of its tolerance, 8 eps32 m g (torque: 1e-300).
        let p = [[0.0, 0.0, 0.05], [0.009, 0.0, 0.05]];
        let m = model(&[[0.0, 0.0, 0.05], [0.02, 0.0, 0.05]]);
        let b = bounds(&m, &at_rest(&p));
        assert_eq!((b.contacts, b.marginal), (0, 0));
        for k in 0..2 {
            assert_eq!(b.force[k], weight_floor(&m));
            assert_eq!(b.torque[k], 1e-300);
        }
    }

    #[test]
    fn a_marginal_contact_adds_the_edge_term() {
        // Two beads at rest, 1e-9 m apart along x, high above the floor: not touching,
        // but within 2 delta_d (delta_d = 6.4058e-9 m, as in the test above), so a
        // near miss at the edge of contact.
        // Overlap 0 and no velocities: dF_n = k dd, and the edge term adds
        // (1 + mu) k (0 + 2 dd): dF = (1 + mu)(k dd + 2 k dd) = 3 (1 + mu) k dd
        // = 7.99e-3 N, with the pair's k = 2 k k / (k + k) = 3.2e5 and mu = 0.3.
        let x = 0.004 + 0.5e-9;
        let p = [[-x, 0.0, 0.0055], [x, 0.0, 0.0055]];
        let m = model(&[[0.0, 0.0, 0.05], [0.02, 0.0, 0.05]]);
        let b = bounds(&m, &at_rest(&p));
        assert_eq!((b.contacts, b.marginal), (0, 1));
        let (k, mu) = (3.2e5, 0.3);
        let pair = m.materials.pair(0, 0);
        assert_eq!((pair.normal_stiffness(1.0), pair.friction), (k, mu));
        let dd = pair_delta_d(2f64.powi(-6), 0.008 + 1e-9, 0.004, 0.004, false);
        assert!((dd - 6.4058e-9).abs() < 1e-13, "{dd}");
        for f in &b.force {
            assert!(
                close(*f, 3.0 * (1.0 + mu) * k * dd + weight_floor(&m)),
                "{f}"
            );
            assert!((f - 7.99e-3).abs() < 0.01e-3, "{f}");
        }
        // The same contact, not marginal, lacks exactly the edge term.
        let body = |k: usize| Body {
            init: &m.particles[k],
            pos: Vector3::from(p[k]),
            vel: Vector3::zeros(),
            omega: Vector3::zeros(),
            q: [1.0, 0.0, 0.0, 0.0],
        };
        let c = Contact {
            overlap: 0.0,
            delta_d: dd,
            stiffness: k,
            damping_ratio: pair.damping_ratio,
            friction: mu,
            rolling_friction: 0.0,
            marginal: true,
            overlap_spread: 0.0,
            normal_spread: 0.0,
        };
        let with = contact_bound(&m, &body(0), Some(&body(1)), &c);
        let without = contact_bound(
            &m,
            &body(0),
            Some(&body(1)),
            &Contact {
                marginal: false,
                ..c
            },
        );
        assert!(close(without.df, (1.0 + mu) * k * dd));
        assert!(close(with.df - without.df, (1.0 + mu) * k * 2.0 * dd));
    }

    #[test]
    fn pose_quaternion_is_bitwise_the_renormalize_path() {
        // The former path: a particle's UnitQuaternion overwritten unchecked, then
        // renormalize(). Orientations as a f32 backend returns them are off unit by
        // ~1e-7; both paths must give the same bits.
        let m = model(&[[0.0, 0.0, 0.05]]);
        for q in [
            [1.0, 0.0, 0.0, 0.0],
            [0.5, 0.5, 0.5, 0.5],
            [0.9238795, 0.3826834, 0.0, 0.0],
            [0.1f32 as f64, 0.7f32 as f64, -0.3f32 as f64, 0.64f32 as f64],
            [0.70710677, -0.0, 0.70710677, 1e-8],
        ] {
            let mut u = m.particles[0].orientation;
            let c = &mut u.as_mut_unchecked().coords;
            (c.x, c.y, c.z, c.w) = (q[1], q[2], q[3], q[0]);
            u.renormalize();
            let body = Body {
                init: &m.particles[0],
                pos: Vector3::zeros(),
                vel: Vector3::zeros(),
                omega: Vector3::zeros(),
                q,
            };
            let new = orientation(&body);
            let bits =
                |q: &UnitQuaternion<f64>| q.coords.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&u), bits(&new), "{q:?}");
        }
    }
}
