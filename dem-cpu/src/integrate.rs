//! Integrate stage: the kicks and the drift of every particle, in parallel
//! (velocity Verlet: a half kick before the drift and one after the forces;
//! symplectic Euler: a whole kick before the drift); spheres and isotropic polyhedra by the sphere rule,
//! anisotropic bodies by the NO_SQUISH free rotation (dem-core integrator.rs).
//! Each pass reports the lowest id whose state is no longer finite.

use crate::CpuBackend;
use dem_core::physics::integrator::{drift, free_rotation, half_kick, half_kick_spin};
use dem_core::real::Real;
use rayon::prelude::*;

impl<R: Real> CpuBackend<R> {
    /// Kicks over `fraction` of the step, and report the first particle whose
    /// velocity is no longer finite.
    pub(crate) fn kicks(&mut self, fraction: f64) -> Option<u32> {
        let half_dt = R::of(fraction * self.model.time_step);
        let (force, torque, shapes) = (&self.force, &self.torque, &self.shapes);
        self.pool.install(|| {
            self.particles
                .par_iter_mut()
                .zip(force.par_iter().zip(torque.par_iter()))
                .filter_map(|(p, (f, t))| {
                    match p.anisotropic(shapes) {
                        None => half_kick(
                            &mut p.vel,
                            &mut p.omega,
                            f,
                            t,
                            R::one() / p.mass,
                            R::one() / p.inertia,
                            half_dt,
                        ),
                        Some(per_mass) => {
                            p.vel += f * (half_dt / p.mass);
                            let inv = per_mass.map(|i| R::one() / (i * p.mass));
                            half_kick_spin(&mut p.omega, t, &p.orient, &inv, half_dt);
                        }
                    }
                    let finite = p.vel.iter().chain(p.omega.iter()).all(|c| c.is_finite());
                    (!finite).then_some(p.id)
                })
                .min()
        })
    }

    /// Drift, and report the first particle whose state is no longer finite.
    pub(crate) fn drifts(&mut self) -> Option<u32> {
        let dt = R::of(self.model.time_step);
        let shapes = &self.shapes;
        self.pool.install(|| {
            self.particles
                .par_iter_mut()
                .filter_map(|p| {
                    match p.anisotropic(shapes) {
                        None => drift(&mut p.pos, &mut p.orient, &p.vel, &p.omega, dt),
                        Some(per_mass) => {
                            p.pos += p.vel * dt;
                            let inertia = per_mass * p.mass;
                            free_rotation(&mut p.orient, &mut p.omega, &inertia, dt);
                        }
                    }
                    let finite = p
                        .pos
                        .iter()
                        .chain(p.vel.iter())
                        .chain(p.omega.iter())
                        .all(|c| c.is_finite());
                    (!finite).then_some(p.id)
                })
                .min()
        })
    }
}
