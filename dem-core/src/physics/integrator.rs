//! Explicit time integration: velocity Verlet (kick-drift-kick, the
//! default) or symplectic Euler (kick-drift), built from the same kicks,
//! drift and NO_SQUISH rotation.
//!
//! Velocity Verlet is the default because it gives positions and velocities
//! at the same instant (so kinetic energy is reported without a half-step
//! lag), is second order for the conservative part, and is what LIGGGHTS
//! (`fix nve/sphere`) uses. Symplectic Euler is what EDEM and many other DEM
//! codes use. Both need one force evaluation per step and step the same
//! positions (the leapfrog); they differ in the first kick and in the velocity
//! reported at the end of a step. docs/PHYSICS.md, "Integrators".

use crate::position::Position;
use crate::real::Real;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The time integrator a scene chooses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Integrator {
    /// v += a dt/2, x += v dt, forces, v += a dt/2: second order, positions and
    /// velocities at the same instant.
    #[default]
    VelocityVerlet,
    /// v += a(x_n) dt, x += v dt: first order; the velocity reported at the end of
    /// a step is the one that moved the particle over it (half a step behind the position).
    SymplecticEuler,
}

impl Integrator {
    /// The kicks before the drift and after the force pass, as fractions of the step.
    pub fn kick_fractions(self) -> (f64, f64) {
        match self {
            Integrator::VelocityVerlet => (0.5, 0.5),
            Integrator::SymplecticEuler => (1.0, 0.0),
        }
    }
}

/// A kick over `half_dt` (half the step for velocity Verlet, the whole step
/// for symplectic Euler): v += a half_dt, w += alpha half_dt.
#[inline(always)]
pub fn half_kick<R: Real>(
    vel: &mut Vector3<R>,
    omega: &mut Vector3<R>,
    force: &Vector3<R>,
    torque: &Vector3<R>,
    inv_mass: R,
    inv_inertia: R,
    half_dt: R,
) {
    *vel += force * (inv_mass * half_dt);
    *omega += torque * (inv_inertia * half_dt);
}

/// Drift: x += v dt (in voxels of size `voxel` for an f32 position), and the
/// orientation turned by w dt (world-frame w).
#[inline(always)]
pub fn drift<R: Real, P: Position<R>>(
    pos: &mut P,
    orient: &mut UnitQuaternion<R>,
    vel: &Vector3<R>,
    omega: &Vector3<R>,
    dt: R,
    voxel: R,
) {
    pos.advance(&(vel * dt), voxel);
    if *omega != Vector3::zeros() {
        let turn = turn_by(omega * dt);
        // Renormalise: products of unit quaternions drift off unit length in floating point.
        *orient = UnitQuaternion::new_normalize((turn * *orient).into_inner());
    }
}

/// The turn by the rotation vector `v` (angle |v| about v / |v|), as
/// `UnitQuaternion::from_scaled_axis`. A step turns a particle by a small
/// angle, for which cos(|v|/2) and sin(|v|/2) / |v| are their Taylor series to
/// the x^6 term (x = |v|/2 below 0.01: the first term left out is below 1e-21
/// of the result, far under rounding), without a square root or sine: the
/// sphere drift's cost was mostly the sine and cosine (docs/BENCHMARKS.md).
#[inline(always)]
pub fn turn_by<R: Real>(v: Vector3<R>) -> UnitQuaternion<R> {
    let x2 = v.norm_squared() * R::of(0.25);
    let (cos, sin_over_angle) = if x2 < R::of(1e-4) {
        let c = R::one() - x2 * (R::of(0.5) - x2 * (R::of(1.0 / 24.0) - x2 * R::of(1.0 / 720.0)));
        let s = R::of(0.5)
            * (R::one()
                - x2 * (R::of(1.0 / 6.0) - x2 * (R::of(1.0 / 120.0) - x2 * R::of(1.0 / 5040.0))));
        (c, s)
    } else {
        let x = x2.sqrt();
        let (s, c) = x.sin_cos();
        (c, s / (x + x))
    };
    UnitQuaternion::new_unchecked(Quaternion::from_parts(cos, v * sin_over_angle))
}

/// A kick of the spin of a body whose principal moments `inv_inertia`
/// (inverses, body frame) differ: w += R I^-1 R^T T half_dt, the orientation
/// held fixed during the kick.
#[inline(always)]
pub fn half_kick_spin<R: Real>(
    omega: &mut Vector3<R>,
    torque: &Vector3<R>,
    orient: &UnitQuaternion<R>,
    inv_inertia: &Vector3<R>,
    half_dt: R,
) {
    let t_body = orient.inverse_transform_vector(torque);
    *omega += orient.transform_vector(&t_body.component_mul(inv_inertia)) * half_dt;
}

/// Free rotation of a body with principal moments `inertia` over `dt`, by the
/// NO_SQUISH splitting (Miller et al., J. Chem. Phys. 116, 8649, 2002): the
/// free rotor's energy L1^2/2I1 + L2^2/2I2 + L3^2/2I3 is split into its three
/// terms, each an exact turn about one principal axis, applied as
/// 3(dt/2) 2(dt/2) 1(dt) 2(dt/2) 3(dt/2). Symplectic and time-reversible:
/// the world angular momentum is kept to rounding and the energy error stays
/// bounded (no drift) over any number of steps; the gyroscopic term of
/// Euler's equations is in the turns. `omega` is the world spin, updated.
#[inline]
pub fn free_rotation<R: Real>(
    orient: &mut UnitQuaternion<R>,
    omega: &mut Vector3<R>,
    inertia: &Vector3<R>,
    dt: R,
) {
    let half = dt * R::of(0.5);
    // Angular momentum in the body frame.
    let mut l = orient
        .inverse_transform_vector(omega)
        .component_mul(inertia);
    let mut q = *orient;
    for (k, h) in [(2, half), (1, half), (0, dt), (1, half), (2, half)] {
        let axis = Vector3::ith_axis(k);
        let turn = UnitQuaternion::from_axis_angle(&axis, l[k] / inertia[k] * h);
        q *= turn;
        // The body frame turned by `turn`: L, fixed in the world, turns back in it.
        l = turn.inverse_transform_vector(&l);
    }
    *orient = UnitQuaternion::new_normalize(q.into_inner());
    *omega = orient.transform_vector(&l.component_div(inertia));
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn free_fall_is_exact_for_constant_force() {
        // Velocity Verlet integrates constant acceleration exactly: x = x0 + v0 t + g t^2 / 2.
        let g = Vector3::new(0.0, 0.0, -9.81);
        let (mut x, mut v, mut w) = (
            Vector3::zeros(),
            Vector3::new(1.0, 0.0, 2.0),
            Vector3::zeros(),
        );
        let mut q = UnitQuaternion::identity();
        let dt = 1e-3;
        for _ in 0..1000 {
            half_kick(&mut v, &mut w, &g, &Vector3::zeros(), 1.0, 1.0, dt / 2.0);
            drift(&mut x, &mut q, &v, &w, dt, 1.0);
            half_kick(&mut v, &mut w, &g, &Vector3::zeros(), 1.0, 1.0, dt / 2.0);
        }
        assert_relative_eq!(x, Vector3::new(1.0, 0.0, 2.0 - 9.81 / 2.0), epsilon = 1e-10);
        assert_relative_eq!(v, Vector3::new(1.0, 0.0, 2.0 - 9.81), epsilon = 1e-10);
    }

    /// One step of `scheme` for a point mass of unit mass under `accel`, as the
    /// backends compose it: a kick, the drift, the force, a kick (if any).
    fn step_point(
        scheme: Integrator,
        x: &mut Vector3<f64>,
        v: &mut Vector3<f64>,
        a: &mut Vector3<f64>,
        accel: impl Fn(&Vector3<f64>) -> Vector3<f64>,
        dt: f64,
    ) {
        let (before, after) = scheme.kick_fractions();
        let (mut w, mut q, z) = (
            Vector3::zeros(),
            UnitQuaternion::identity(),
            Vector3::zeros(),
        );
        half_kick(v, &mut w, a, &z, 1.0, 1.0, before * dt);
        drift(x, &mut q, v, &w, dt, 1.0);
        *a = accel(x);
        if after > 0.0 {
            half_kick(v, &mut w, a, &z, 1.0, 1.0, after * dt);
        }
    }

    #[test]
    fn symplectic_euler_falls_half_a_step_ahead_of_the_exact_parabola() {
        // x_n = x_0 + v_0 t_n + g dt^2 n (n + 1) / 2 = exact + g dt t_n / 2: a
        // first-order position error, the exact velocity at whole steps.
        let g = Vector3::new(0.0, 0.0, -9.81);
        let v0 = Vector3::new(1.0, 0.0, 2.0);
        for dt in [1e-3f64, 5e-4] {
            let (mut x, mut v, mut a) = (Vector3::zeros(), v0, g);
            let n = (1.0 / dt).round() as usize;
            for _ in 0..n {
                step_point(
                    Integrator::SymplecticEuler,
                    &mut x,
                    &mut v,
                    &mut a,
                    |_| g,
                    dt,
                );
            }
            let t = n as f64 * dt;
            let exact = v0 * t + g * (t * t / 2.0);
            // Rounding over n additions of O(1) numbers: ~1e-13.
            assert_relative_eq!(x - exact, g * (dt * t / 2.0), epsilon = 1e-10);
            assert_relative_eq!(v, v0 + g * t, epsilon = 1e-10);
        }
    }

    /// Largest spread over `steps` steps of the oscillator x'' = -w^2 x (w = 1,
    /// x_0 = 1) of the scheme's conserved modified energy, and the largest |x|.
    fn oscillator(scheme: Integrator, dt: f64, steps: usize) -> (f64, f64) {
        let k = Vector3::new(1.0, 0.0, 0.0);
        let (mut x, mut v) = (k, Vector3::zeros());
        let mut a = -x;
        // The shadow energies, exact for the linear map of each scheme:
        // symplectic Euler v^2 + x^2 - dt x v (v after the kick, x after the
        // drift); velocity Verlet v^2 / (1 - dt^2 / 4) + x^2.
        let modified = |x: &Vector3<f64>, v: &Vector3<f64>| match scheme {
            Integrator::SymplecticEuler => v.dot(v) + x.dot(x) - dt * x.dot(v),
            Integrator::VelocityVerlet => v.dot(v) / (1.0 - dt * dt / 4.0) + x.dot(x),
        };
        let (mut lo, mut hi, mut far) = (f64::MAX, f64::MIN, 0.0f64);
        for _ in 0..steps {
            step_point(scheme, &mut x, &mut v, &mut a, |x| -x, dt);
            let h = modified(&x, &v);
            (lo, hi, far) = (lo.min(h), hi.max(h), far.max(x.norm()));
        }
        (hi - lo, far)
    }

    #[test]
    fn both_schemes_keep_a_modified_energy_of_the_oscillator_below_w_dt_2() {
        for scheme in [Integrator::VelocityVerlet, Integrator::SymplecticEuler] {
            for dt in [0.01, 0.5, 1.0, 1.9] {
                // The modified energy (about 1) is kept to rounding: 1e-5 steps
                // of 1e-16 each at worst.
                let (spread, far) = oscillator(scheme, dt, 100_000);
                assert!(spread < 1e-10, "{scheme:?} w dt = {dt}: spread {spread:e}");
                // Bounded amplitude: at most 1 / sqrt(1 - dt^2 / 4) (3.2 at 1.9).
                assert!(far < 1.0 / (1.0 - dt * dt / 4.0).sqrt() + 1e-9, "{far}");
            }
            // Beyond w dt = 2 the map's eigenvalues leave the unit circle: at 2.1
            // the larger is 1.88 in size, so 100 steps grow x by about 1e27.
            let (_, far) = oscillator(scheme, 2.1, 100);
            assert!(far > 1e20, "{scheme:?} stayed at {far} beyond w dt = 2");
        }
    }

    #[test]
    fn the_turn_of_a_step_is_the_exact_rotation() {
        // Angles from 1e-9 to 0.1 rad, both sides of the series' threshold (0.02 rad):
        // within a few rounding errors of nalgebra's sine-and-cosine form.
        let mut rng = crate::rng::SplitMix64::new(7);
        for k in 0..2000 {
            let angle = 10f64.powf(-9.0 + 8.0 * k as f64 / 2000.0);
            let axis = rng.unit_vector();
            let v = axis * angle;
            let ours = turn_by(v).into_inner();
            let exact = UnitQuaternion::from_scaled_axis(v).into_inner();
            assert!(
                (ours.coords - exact.coords).amax() <= 4.0 * f64::EPSILON,
                "angle {angle}: {ours:?} against {exact:?}"
            );
            assert!((ours.norm() - 1.0).abs() <= 4.0 * f64::EPSILON);
        }
    }

    #[test]
    fn steady_spin_turns_the_orientation_by_w_t() {
        let w = Vector3::new(0.0, 0.0, 2.0);
        let mut q = UnitQuaternion::identity();
        let mut x = Vector3::zeros();
        for _ in 0..1000 {
            drift(&mut x, &mut q, &Vector3::zeros(), &w, 1e-3, 1.0);
        }
        assert_relative_eq!(q.angle(), 2.0, epsilon = 1e-9);
        assert_relative_eq!(q.norm(), 1.0, epsilon = 1e-15);
    }

    /// Kinetic energy and world angular momentum of a body spinning at `w`.
    fn energy_momentum(
        q: &UnitQuaternion<f64>,
        w: &Vector3<f64>,
        i: &Vector3<f64>,
    ) -> (f64, Vector3<f64>) {
        let wb = q.inverse_transform_vector(w);
        let lb = wb.component_mul(i);
        (0.5 * wb.dot(&lb), q.transform_vector(&lb))
    }

    #[test]
    fn torque_free_asymmetric_body_keeps_energy_and_angular_momentum() {
        // A box 1 x 2 x 3 (I ~ 13, 10, 5 per 12), spun off every axis: 2e5 steps
        // of dt = 1e-3 over roughly 60 tumbling periods.
        let i = Vector3::new(5.0, 10.0, 13.0) / 12.0;
        let mut q = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1);
        let mut w = Vector3::new(1.0, 2.0, -1.5);
        let (e0, l0) = energy_momentum(&q, &w, &i);
        let mut e_err: f64 = 0.0;
        for _ in 0..200_000 {
            free_rotation(&mut q, &mut w, &i, 1e-3);
            let (e, l) = energy_momentum(&q, &w, &i);
            e_err = e_err.max((e - e0).abs() / e0);
            // Each turn conserves the world momentum exactly; only rounding accumulates
            // (the round trip w -> L -> w and the renormalisation, ~1e-16 a step, at
            // worst linearly: 2e-11 over 2e5 steps).
            assert!(
                (l - l0).norm() < 1e-10 * l0.norm(),
                "L drifted to {l} from {l0}"
            );
        }
        // The splitting's energy error is O((|w| dt)^2) ~ 1e-5 and bounded: it
        // oscillates with the tumbling and does not grow.
        assert!(e_err < 1e-5, "energy error {e_err}");
        assert!((q.norm() - 1.0).abs() < 1e-12);
    }

    /// Largest angle between the body axis `k` and its starting direction
    /// over `steps` steps of free rotation starting about axis `k`.
    fn wobble(k: usize, steps: usize) -> f64 {
        let i = Vector3::new(1.0, 2.0, 3.0);
        let mut q = UnitQuaternion::identity();
        let mut w = Vector3::ith_axis(k).into_inner() * 2.0 + Vector3::new(1e-4, 1e-4, 1e-4);
        let axis = Vector3::ith_axis(k).into_inner();
        let mut worst: f64 = 0.0;
        for _ in 0..steps {
            free_rotation(&mut q, &mut w, &i, 1e-3);
            worst = worst.max(q.transform_vector(&axis).angle(&axis));
        }
        worst
    }

    #[test]
    fn rotation_about_the_intermediate_axis_is_unstable() {
        // Spun at 2 rad/s about an axis, perturbed by 1e-4 rad/s, for 40 s.
        // About the smallest and largest moments the perturbation stays small
        // (a wobble of order 1e-4 rad); about the intermediate one it grows
        // exponentially (rate 2 sqrt((I2-I1)(I3-I2)/(I1 I3)) = 1.6 /s) until the
        // body flips over (the Dzhanibekov effect): the axis turns by about pi.
        let stable_small = wobble(0, 40_000);
        let unstable = wobble(1, 40_000);
        let stable_large = wobble(2, 40_000);
        assert!(stable_small < 1e-2, "axis 1 wobbled {stable_small}");
        assert!(stable_large < 1e-2, "axis 3 wobbled {stable_large}");
        assert!(unstable > 3.0, "axis 2 only turned {unstable}");
    }

    #[test]
    fn isotropic_free_rotation_matches_the_sphere_drift() {
        // The splitting's three turns do not commute exactly: O((w dt)^3) a step, so
        // 1000 steps of w dt = 2.3e-3 differ from the exact turn by ~1e-5 rad.
        let i = Vector3::repeat(0.4);
        let (mut q1, mut q2) = (UnitQuaternion::identity(), UnitQuaternion::identity());
        let mut w1 = Vector3::new(0.5, -1.0, 2.0);
        let w2 = w1;
        let mut x = Vector3::zeros();
        for _ in 0..1000 {
            free_rotation(&mut q1, &mut w1, &i, 1e-3);
            drift(&mut x, &mut q2, &Vector3::zeros(), &w2, 1e-3, 1.0);
        }
        assert_relative_eq!(w1, w2, epsilon = 1e-12);
        assert!(q1.angle_to(&q2) < 5e-5, "{}", q1.angle_to(&q2));
    }
}
