//! Explicit time integration: velocity Verlet (kick-drift-kick).
//!
//! Chosen over symplectic Euler because it gives positions and velocities at
//! the same instant (so kinetic energy is reported without a half-step lag),
//! is second order for the conservative part, and is what LIGGGHTS
//! (`fix nve/sphere`) uses, so the two codes integrate the same way. It needs
//! one force evaluation per step, like symplectic Euler. docs/PHYSICS.md.

use crate::real::Real;
use nalgebra::{UnitQuaternion, Vector3};

/// First half of a step: v += a dt/2, w += alpha dt/2.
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

/// Drift: x += v dt, and the orientation turned by w dt (world-frame w).
#[inline(always)]
pub fn drift<R: Real>(
    pos: &mut Vector3<R>,
    orient: &mut UnitQuaternion<R>,
    vel: &Vector3<R>,
    omega: &Vector3<R>,
    dt: R,
) {
    *pos += vel * dt;
    if *omega != Vector3::zeros() {
        let turn = UnitQuaternion::from_scaled_axis(omega * dt);
        // Renormalise: products of unit quaternions drift off unit length in floating point.
        *orient = UnitQuaternion::new_normalize((turn * *orient).into_inner());
    }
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
            drift(&mut x, &mut q, &v, &w, dt);
            half_kick(&mut v, &mut w, &g, &Vector3::zeros(), 1.0, 1.0, dt / 2.0);
        }
        assert_relative_eq!(x, Vector3::new(1.0, 0.0, 2.0 - 9.81 / 2.0), epsilon = 1e-10);
        assert_relative_eq!(v, Vector3::new(1.0, 0.0, 2.0 - 9.81), epsilon = 1e-10);
    }

    #[test]
    fn steady_spin_turns_the_orientation_by_w_t() {
        let w = Vector3::new(0.0, 0.0, 2.0);
        let mut q = UnitQuaternion::identity();
        let mut x = Vector3::zeros();
        for _ in 0..1000 {
            drift(&mut x, &mut q, &Vector3::zeros(), &w, 1e-3);
        }
        assert_relative_eq!(q.angle(), 2.0, epsilon = 1e-9);
        assert_relative_eq!(q.norm(), 1.0, epsilon = 1e-15);
    }
}
