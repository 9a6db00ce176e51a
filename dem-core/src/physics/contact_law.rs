//! The contact force law, as plain functions: the one place the physics of a
//! contact is written in Rust. dem-cpu calls these; dem-gpu's shaders mirror
//! them line by line. Equations and derivations: docs/PHYSICS.md.
//!
//! Conventions: a contact is between body `a` and body `b` (a particle or a
//! fixed wall). The unit normal points from `b` to `a`; the overlap is
//! positive when the bodies interpenetrate; forces returned act on `a`, and
//! `b` receives the opposite force.

use crate::real::Real;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The motion and mass of one body at a contact.
#[derive(Clone, Copy, Debug)]
pub struct Body<R: Real> {
    pub pos: Vector3<R>,
    pub vel: Vector3<R>,
    pub omega: Vector3<R>,
    pub mass: R,
    /// Moment of inertia about the centre (spheres: 2/5 m r^2).
    pub inertia: R,
}

impl<R: Real> Body<R> {
    /// Velocity of the material point of this body at `point`.
    #[inline(always)]
    pub fn velocity_at(&self, point: &Vector3<R>) -> Vector3<R> {
        self.vel + self.omega.cross(&(point - self.pos))
    }
}

/// Where and how deep two bodies touch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactGeometry<R: Real> {
    /// Unit normal from b to a.
    pub normal: Vector3<R>,
    /// Overlap depth delta > 0.
    pub overlap: R,
    /// Point where the force acts.
    pub point: Vector3<R>,
    /// Area of the contact patch (a polyhedron's face on a face or a wall):
    /// it sets the patch's twisting friction and rocking damping. Zero for a
    /// point contact (spheres, a vertex or an edge), which has neither.
    pub patch_area: R,
}

/// Sphere-sphere contact: the point is the middle of the overlap lens.
#[inline(always)]
pub fn sphere_sphere<R: Real>(
    pa: &Vector3<R>,
    ra: R,
    pb: &Vector3<R>,
    rb: R,
) -> Option<ContactGeometry<R>> {
    let d = pa - pb;
    let reach = ra + rb;
    let dist2 = d.norm_squared();
    if dist2 >= reach * reach || dist2 == R::zero() {
        return None;
    }
    let dist = dist2.sqrt();
    // One division and three products instead of three divisions: the
    // division's latency sat on the path of every contact (docs/BENCHMARKS.md).
    let normal = d * (R::one() / dist);
    let overlap = reach - dist;
    let point = pa - normal * (ra - overlap * R::of(0.5));
    Some(ContactGeometry {
        normal,
        overlap,
        point,
        patch_area: R::zero(),
    })
}

/// The tangential force model (a scene chooses one).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum TangentialModel {
    /// The Coulomb stick-slip law of the BLAZE-DEM papers: no memory,
    /// F_T = -min(mu |F_N|, min(min(|V1T|, |V2T|), mu |V_T|) m_eff / dt) t.
    #[default]
    StickSlip,
    /// A Cundall-Strack tangential spring with history, capped by Coulomb
    /// (LIGGGHTS `model hooke tangential history`): K_t = stiffness_ratio K_n,
    /// C_t = damping_ratio C_n, damping applied only while sticking.
    CundallStrack {
        stiffness_ratio: f64,
        damping_ratio: f64,
    },
}

impl TangentialModel {
    /// Whether contacts carry a spring from step to step.
    pub fn has_history(&self) -> bool {
        matches!(self, TangentialModel::CundallStrack { .. })
    }
}

/// The normal force law (a scene chooses one).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum NormalModel {
    /// F_N = K_n delta - C_n v_n as written: the dashpot pulls (F_N < 0) at the
    /// end of a contact. C_n from the restitution: z = -ln e / sqrt(pi^2 + ln^2 e).
    #[default]
    Linear,
    /// F_N = max(0, K_n delta - C_n v_n): no attraction, the contact ends when the
    /// force vanishes. The damping is corrected so that the restitution is still
    /// the material's e (Schwager & Poeschel 2007; `material::clamped_damping_ratio`).
    ClampedLinear,
}

impl NormalModel {
    /// The lowest normal force the law allows: 0 when clamped, -infinity when not
    /// (so that the clamp is a compare-and-select that changes nothing).
    pub fn normal_floor(&self) -> f64 {
        match self {
            NormalModel::Linear => f64::NEG_INFINITY,
            NormalModel::ClampedLinear => 0.0,
        }
    }
}

/// Coefficients of one contact, with the pair's effective mass folded in.
#[derive(Clone, Copy, Debug)]
pub struct ContactLaw<R: Real> {
    pub kn: R,
    pub cn: R,
    pub friction: R,
    pub tangential: TangentialLaw<R>,
    /// Rolling resistance mu_r; zero turns it off.
    pub rolling_friction: R,
    /// F_N is raised to at least this: 0 for the clamped law, -infinity
    /// (or the most negative finite value) for the linear one.
    pub normal_floor: R,
    pub dt: R,
    /// 1 / dt, so the hot path multiplies instead of dividing.
    pub inv_dt: R,
}

/// The tangential model with its coefficients resolved for one contact.
#[derive(Clone, Copy, Debug)]
pub enum TangentialLaw<R: Real> {
    StickSlip,
    CundallStrack { kt: R, ct: R },
}

/// What a contact does to its two bodies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce<R: Real> {
    pub force_on_a: Vector3<R>,
    pub torque_on_a: Vector3<R>,
    pub torque_on_b: Vector3<R>,
    /// Signed normal force |F_N| along the normal (may be slightly negative
    /// at the end of a contact unless the law is clamped).
    pub normal_force: R,
}

/// Effective mass: m_a m_b / (m_a + m_b), or m_a against a fixed wall.
#[inline(always)]
pub fn effective_mass<R: Real>(ma: R, mb: Option<R>) -> R {
    match mb {
        Some(mb) => ma * mb / (ma + mb),
        None => ma,
    }
}

/// The force of one contact. `b == None` is a fixed wall. `spring` is the
/// tangential spring of this contact from the previous step (Cundall-Strack
/// only; start at zero) and is updated in place.
#[inline(always)]
pub fn contact_force<R: Real>(
    geo: &ContactGeometry<R>,
    a: &Body<R>,
    b: Option<&Body<R>>,
    m_eff: R,
    law: &ContactLaw<R>,
    spring: Option<&mut Vector3<R>>,
) -> ContactForce<R> {
    let n = geo.normal;
    let va = a.velocity_at(&geo.point);
    let vb = match b {
        Some(b) => b.velocity_at(&geo.point),
        None => Vector3::zeros(),
    };
    let v_rel = va - vb;
    let vn = v_rel.dot(&n);

    let fn_mag = normal_magnitude(geo.overlap, vn, law);
    let coulomb = law.friction * fn_mag.abs();

    let v_t = v_rel - n * vn;
    let f_t = match law.tangential {
        TangentialLaw::StickSlip => {
            let vt2 = v_t.norm_squared();
            if vt2 > R::zero() {
                // min(|V1T|, |V2T|, mu |V_T|), taken on squares: sqrt is monotonic and
                // correctly rounded, so this is the same number with one square root.
                // The slowest moving body's own tangential speed; a fixed wall has none
                // and is left out of the minimum (docs/PHYSICS.md).
                let mut cap2 = law.friction * law.friction * vt2;
                cap2 = cap2.min((va - n * va.dot(&n)).norm_squared());
                if b.is_some() {
                    cap2 = cap2.min((vb - n * vb.dot(&n)).norm_squared());
                }
                // The two roots are independent, so the processor overlaps them.
                let (cap, vt) = (cap2.sqrt(), vt2.sqrt());
                let mag = coulomb.min(cap * m_eff * law.inv_dt);
                v_t * (-mag / vt)
            } else {
                Vector3::zeros()
            }
        }
        TangentialLaw::CundallStrack { kt, ct } => {
            let spring = spring.expect("Cundall-Strack contacts carry a spring");
            // Keep the stored spring in the current tangent plane, at its length.
            let old_len = spring.norm();
            let mut xi = *spring - n * spring.dot(&n);
            let in_plane = xi.norm();
            if in_plane > R::zero() {
                xi *= old_len / in_plane;
            }
            xi += v_t * law.dt;
            let f_spring = xi * (-kt);
            let fs_mag = f_spring.norm();
            let f = if fs_mag > coulomb {
                // Sliding: the spring is cut back to the Coulomb limit, no damping.
                xi *= coulomb / fs_mag;
                xi * (-kt)
            } else {
                let f = f_spring - v_t * ct;
                let f_mag = f.norm();
                if f_mag > coulomb {
                    f * (coulomb / f_mag)
                } else {
                    f
                }
            };
            *spring = xi;
            f
        }
    };

    let force_on_a = n * fn_mag + f_t;
    let mut torque_on_a = (geo.point - a.pos).cross(&force_on_a);
    let mut torque_on_b = match b {
        Some(b) => (geo.point - b.pos).cross(&(-force_on_a)),
        None => Vector3::zeros(),
    };

    if law.rolling_friction > R::zero() {
        let m_roll = rolling_torque(geo, a, b, fn_mag, law);
        torque_on_a += m_roll;
        torque_on_b -= m_roll;
    }
    if geo.patch_area > R::zero() {
        let m_patch = patch_torque(geo, a, b, fn_mag, law);
        torque_on_a += m_patch;
        torque_on_b -= m_patch;
    }

    ContactForce {
        force_on_a,
        torque_on_a,
        torque_on_b,
        normal_force: fn_mag,
    }
}

/// The normal force F_N = K_n delta - C_n (V_R . n), raised to the law's floor
/// (0 when clamped). A compare and select, which keeps a NaN (max would drop it).
#[inline(always)]
fn normal_magnitude<R: Real>(overlap: R, vn: R, law: &ContactLaw<R>) -> R {
    let fn_raw = law.kn * overlap - law.cn * vn;
    if fn_raw < law.normal_floor {
        law.normal_floor
    } else {
        fn_raw
    }
}

/// The force of a contact between frictionless spheres (or a frictionless
/// sphere and a wall) without rolling resistance: the normal force alone, and
/// no torque, since a sphere's normal points through its centre. The relative
/// normal speed comes from the centres' velocities: a spin moves a sphere's
/// surface only across the normal. `contact_force` gives the same force to
/// rounding; this skips the tangential law and both torques (the model plan's
/// "rotation: no torque", docs/PHYSICS.md).
#[inline(always)]
pub fn normal_contact_force<R: Real>(
    geo: &ContactGeometry<R>,
    va: &Vector3<R>,
    vb: Option<&Vector3<R>>,
    law: &ContactLaw<R>,
) -> ContactForce<R> {
    let v_rel = match vb {
        Some(vb) => va - vb,
        None => *va,
    };
    let fn_mag = normal_magnitude(geo.overlap, v_rel.dot(&geo.normal), law);
    ContactForce {
        force_on_a: geo.normal * fn_mag,
        torque_on_a: Vector3::zeros(),
        torque_on_b: Vector3::zeros(),
        normal_force: fn_mag,
    }
}

/// The torque of a contact patch, which a force at one point lacks
/// (docs/PHYSICS.md, section 13), modelling the patch as a disc of its area A:
/// - twisting friction: the Coulomb torque of a patch sliding round its
///   centre, M_t = -mu |F_N| r_t along the relative spin about the normal, with
///   r_t = (2/3) sqrt(A/pi), limited like the stick-slip law to what stops that
///   spin within a step. Without it a polyhedron resting on a face spins for ever.
/// - rocking damping: the dashpot spread over the patch resists rocking with
///   M_r = -C_n <x^2> w_t, <x^2> = A/(4 pi) the disc's second moment per area
///   and w_t the relative spin about axes in the patch; the rocking stiffness
///   K_n <x^2> comes already from the moving force point.
#[inline(always)]
fn patch_torque<R: Real>(
    geo: &ContactGeometry<R>,
    a: &Body<R>,
    b: Option<&Body<R>>,
    fn_mag: R,
    law: &ContactLaw<R>,
) -> Vector3<R> {
    let n = geo.normal;
    let (w_rel, i_eff) = relative_spin(a, b);
    let w_n = w_rel.dot(&n);
    let inv_pi = R::of(std::f64::consts::FRAC_1_PI);
    let rocking = (w_rel - n * w_n) * (-law.cn * geo.patch_area * inv_pi * R::of(0.25));
    if w_n == R::zero() {
        return rocking;
    }
    let lever = R::of(2.0 / 3.0) * (geo.patch_area * inv_pi).sqrt();
    let mag = (law.friction * fn_mag.abs() * lever).min(i_eff * w_n.abs() * law.inv_dt);
    rocking + n * (-mag * w_n.signum())
}

/// The spin of `a` relative to `b` (a wall does not turn) and the pair's
/// effective moment of inertia, I_a I_b / (I_a + I_b) or I_a.
#[inline(always)]
fn relative_spin<R: Real>(a: &Body<R>, b: Option<&Body<R>>) -> (Vector3<R>, R) {
    match b {
        Some(b) => (
            a.omega - b.omega,
            a.inertia * b.inertia / (a.inertia + b.inertia),
        ),
        None => (a.omega, a.inertia),
    }
}

/// Constant rolling resistance: M_r = -mu_r |F_N| R_eff along the relative
/// rolling rate, limited so that it never reverses that rate within a step.
#[inline(always)]
fn rolling_torque<R: Real>(
    geo: &ContactGeometry<R>,
    a: &Body<R>,
    b: Option<&Body<R>>,
    fn_mag: R,
    law: &ContactLaw<R>,
) -> Vector3<R> {
    let n = geo.normal;
    let (w_rel, i_eff) = relative_spin(a, b);
    let w_roll = w_rel - n * w_rel.dot(&n);
    let w_mag = w_roll.norm();
    if w_mag == R::zero() {
        return Vector3::zeros();
    }
    let lever_a = (geo.point - a.pos).norm();
    let r_eff = match b {
        Some(b) => {
            let lever_b = (geo.point - b.pos).norm();
            lever_a * lever_b / (lever_a + lever_b)
        }
        None => lever_a,
    };
    let mag = (law.rolling_friction * fn_mag.abs() * r_eff).min(i_eff * w_mag * law.inv_dt);
    w_roll * (-mag / w_mag)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn body(x: f64, vx: f64) -> Body<f64> {
        Body {
            pos: Vector3::new(x, 0.0, 0.0),
            vel: Vector3::new(vx, 0.0, 0.0),
            omega: Vector3::zeros(),
            mass: 1.0,
            inertia: 0.4,
        }
    }

    fn law() -> ContactLaw<f64> {
        ContactLaw {
            kn: 1e4,
            cn: 2.0,
            friction: 0.3,
            tangential: TangentialLaw::StickSlip,
            rolling_friction: 0.0,
            normal_floor: f64::NEG_INFINITY,
            dt: 1e-5,
            inv_dt: 1e5,
        }
    }

    #[test]
    fn the_clamped_law_never_pulls_and_the_linear_one_does() {
        let g =
            sphere_sphere(&Vector3::zeros(), 1.0, &Vector3::new(1.9999, 0.0, 0.0), 1.0).unwrap();
        // Separating fast: K delta = 1, C v = 2: the linear dashpot pulls with 1 N.
        let (a, b) = (body(0.0, -1.0), body(1.9999, 0.0));
        let linear = contact_force(&g, &a, Some(&b), 0.5, &law(), None);
        assert_relative_eq!(linear.normal_force, 1.0 - 2.0, max_relative = 1e-9);
        let mut clamped = law();
        clamped.normal_floor = 0.0;
        let f = contact_force(&g, &a, Some(&b), 0.5, &clamped, None);
        assert_eq!(f.normal_force, 0.0);
        assert_eq!(f.force_on_a, Vector3::zeros());
        // Pushing: both the same to the bit.
        let a = body(0.0, 1.0);
        let f1 = contact_force(&g, &a, Some(&b), 0.5, &law(), None);
        let f2 = contact_force(&g, &a, Some(&b), 0.5, &clamped, None);
        assert_eq!(f1, f2);
    }

    #[test]
    fn overlapping_spheres_push_apart_along_the_line_of_centres() {
        let pa = Vector3::new(0.0, 0.0, 0.0);
        let pb = Vector3::new(1.9, 0.0, 0.0);
        let g = sphere_sphere(&pa, 1.0, &pb, 1.0).unwrap();
        assert_relative_eq!(g.overlap, 0.1, epsilon = 1e-12);
        assert_relative_eq!(g.normal, Vector3::new(-1.0, 0.0, 0.0));
        assert_relative_eq!(g.point, Vector3::new(0.95, 0.0, 0.0), epsilon = 1e-12);
        let (a, b) = (body(0.0, 0.0), body(1.9, 0.0));
        let f = contact_force(&g, &a, Some(&b), 0.5, &law(), None);
        assert_relative_eq!(f.force_on_a.x, -1e3, epsilon = 1e-9);
        assert_relative_eq!(f.torque_on_a.norm(), 0.0);
    }

    #[test]
    fn separated_or_coincident_spheres_do_not_touch() {
        let p = Vector3::new(0.0, 0.0, 0.0);
        assert!(sphere_sphere(&p, 1.0, &Vector3::new(2.0, 0.0, 0.0), 1.0).is_none());
        assert!(sphere_sphere(&p, 1.0, &p, 1.0).is_none());
    }

    #[test]
    fn approach_adds_damping_separation_subtracts_it() {
        let g = sphere_sphere(&Vector3::zeros(), 1.0, &Vector3::new(1.9, 0.0, 0.0), 1.0).unwrap();
        let closing = contact_force(
            &g,
            &body(0.0, 1.0),
            Some(&body(1.9, 0.0)),
            0.5,
            &law(),
            None,
        );
        let opening = contact_force(
            &g,
            &body(0.0, -1.0),
            Some(&body(1.9, 0.0)),
            0.5,
            &law(),
            None,
        );
        assert_relative_eq!(closing.normal_force, 1e3 + 2.0, max_relative = 1e-12);
        assert_relative_eq!(opening.normal_force, 1e3 - 2.0, max_relative = 1e-12);
    }

    #[test]
    fn sliding_friction_is_capped_by_coulomb() {
        // A sphere resting 1 mm into a wall and sliding fast along it.
        let geo = ContactGeometry {
            normal: Vector3::z(),
            overlap: 1e-3,
            point: Vector3::new(0.0, 0.0, -1.0),
            patch_area: 0.0,
        };
        let mut a = body(0.0, 2.0);
        a.pos = Vector3::zeros();
        let f = contact_force(&geo, &a, None, 1.0, &law(), None);
        assert_relative_eq!(f.force_on_a.x, -0.3 * 10.0, epsilon = 1e-12);
        // Friction (-x) at the bottom spins the sphere towards rolling along +x, which is +y spin.
        assert!(f.torque_on_a.y > 0.0);
    }

    #[test]
    fn cundall_strack_spring_sticks_then_slides() {
        let geo = ContactGeometry {
            normal: Vector3::z(),
            overlap: 1e-3,
            point: Vector3::new(0.0, 0.0, -1.0),
            patch_area: 0.0,
        };
        let mut l = law();
        l.tangential = TangentialLaw::CundallStrack { kt: 1e4, ct: 0.0 };
        let mut a = body(0.0, 1e-3);
        a.pos = Vector3::zeros();
        let mut spring = Vector3::zeros();
        // One step of 1e-5 s at 1e-3 m/s stretches the spring 1e-8 m: 1e-4 N, below 3 N.
        let f = contact_force(&geo, &a, None, 1.0, &l, Some(&mut spring));
        assert_relative_eq!(f.force_on_a.x, -1e-4, max_relative = 1e-9);
        assert_relative_eq!(spring.x, 1e-8, max_relative = 1e-9);
        // Stretched past the Coulomb limit it slides and the spring is cut back.
        spring = Vector3::new(1.0, 0.0, 0.0);
        let f = contact_force(&geo, &a, None, 1.0, &l, Some(&mut spring));
        assert_relative_eq!(f.force_on_a.x, -3.0, max_relative = 1e-12);
        assert_relative_eq!(spring.x, 3.0 / 1e4, max_relative = 1e-12);
    }

    #[test]
    fn rolling_resistance_opposes_rolling_and_never_reverses_it() {
        let geo = ContactGeometry {
            normal: Vector3::z(),
            overlap: 1e-3,
            point: Vector3::new(0.0, 0.0, -1.0),
            patch_area: 0.0,
        };
        let mut l = law();
        l.rolling_friction = 0.01;
        let mut a = body(0.0, 0.0);
        a.pos = Vector3::zeros();
        a.omega = Vector3::new(0.0, 5.0, 0.0);
        let f = contact_force(&geo, &a, None, 1.0, &l, None);
        // |M| = mu_r |F_N| r with the lever r = |point - centre| = 1, against the spin
        // (the spin also makes the contact point slide: take that torque out).
        let friction_torque = (geo.point - a.pos).cross(&(f.force_on_a - Vector3::z() * 10.0));
        let rolling = f.torque_on_a - friction_torque;
        assert_relative_eq!(rolling.y, -0.01 * 10.0, max_relative = 1e-9);
        // A tiny spin is stopped, not reversed: |M| dt / I <= |w|.
        a.omega = Vector3::new(0.0, 1e-9, 0.0);
        let m = rolling_torque(&geo, &a, None, 10.0, &l);
        assert_relative_eq!(m.y * l.dt / a.inertia, -1e-9, max_relative = 1e-9);
    }
}
