//! Integrate stage: two passes over the particles per step (velocity
//! Verlet: a half kick and the drift, then a half kick after the forces;
//! symplectic Euler: a whole kick and the drift, then only the checks).
//! Spheres and isotropic polyhedra turn by the sphere rule, anisotropic
//! bodies by the NO_SQUISH free rotation (dem-core integrator.rs). The first
//! pass also tells whether the neighbour lists are stale; each pass reports
//! the lowest id whose state is no longer finite, and the last one, which
//! runs after the sinks, the lowest id outside the domain and the lowest id
//! faster than the guards allow (dem-core model/guards.rs): a compare or two
//! per particle.

use crate::CpuBackend;
use dem_core::physics::integrator::{drift, free_rotation, half_kick, half_kick_spin};
use dem_core::position::Position;
use dem_core::real::{vec_of, Real};
use nalgebra::Vector3;
use rayon::prelude::*;

/// The lowest ids that tripped each check of a pass (`NONE` if none did).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Breaches {
    pub non_finite: u32,
    pub outside: u32,
    pub fast: u32,
}

impl Breaches {
    pub const NONE: Breaches = Breaches {
        non_finite: u32::MAX,
        outside: u32::MAX,
        fast: u32::MAX,
    };

    fn min(self, o: Breaches) -> Breaches {
        Breaches {
            non_finite: self.non_finite.min(o.non_finite),
            outside: self.outside.min(o.outside),
            fast: self.fast.min(o.fast),
        }
    }
}

/// The guards' bounds in the backend's real type.
#[derive(Clone, Copy, Debug)]
pub(crate) struct GuardBounds<R: Real> {
    pub min: Vector3<R>,
    pub max: Vector3<R>,
    /// Twice the largest translational kinetic energy: m v^2 is compared with it.
    pub two_max_kinetic: R,
}

impl<R: Real> GuardBounds<R> {
    pub fn of(model: &dem_core::model::Model) -> Self {
        let d = &model.guards.domain;
        GuardBounds {
            min: vec_of(d.min()),
            max: vec_of(d.max()),
            two_max_kinetic: R::of(2.0 * model.guards.max_kinetic_energy),
        }
    }
}

impl<R: Real> CpuBackend<R> {
    /// The last pass of a step: the kick over `fraction` of the step (none at
    /// 0: only the checks), reporting the first particle whose velocity is no
    /// longer finite, the first outside the domain and the first too fast.
    pub(crate) fn kick(&mut self, fraction: f64) -> Breaches {
        let half_dt = R::of(fraction * self.model.time_step);
        let kick = fraction > 0.0;
        let (force, torque, shapes) = (&self.force, &self.torque, &self.shapes);
        let bounds = self.guard_bounds;
        self.pool.install(|| {
            self.particles
                .par_iter_mut()
                .zip(force.par_iter().zip(torque.par_iter()))
                .filter_map(|(p, (f, t))| {
                    match p.anisotropic(shapes) {
                        _ if !kick => {}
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
                    if !finite {
                        return Some(Breaches {
                            non_finite: p.id,
                            ..Breaches::NONE
                        });
                    }
                    // Nothing is built for a particle that trips nothing: the
                    // common case costs the compares alone.
                    let x = p.pos.approx();
                    let out = (0..3).any(|k| x[k] < bounds.min[k] || x[k] > bounds.max[k]);
                    let fast = p.mass * p.vel.norm_squared() > bounds.two_max_kinetic;
                    (out || fast).then_some(Breaches {
                        non_finite: u32::MAX,
                        outside: if out { p.id } else { u32::MAX },
                        fast: if fast { p.id } else { u32::MAX },
                    })
                })
                .reduce(|| Breaches::NONE, Breaches::min)
        })
    }

    /// The first pass of a step: the kick over `fraction` of the step, the
    /// drift, and the checks of the new state, in one sweep over the particles
    /// (one read and write of each record instead of three).
    pub(crate) fn kick_drift(&mut self, fraction: f64) -> Drifted {
        let half_dt = R::of(fraction * self.model.time_step);
        let dt = R::of(self.model.time_step);
        let voxel = self.voxel;
        let (force, torque, shapes) = (&self.force, &self.torque, &self.shapes);
        let (anchors, limit2) = self.lists.anchors();
        // A list built for other particles (none yet, or before a removal) is stale.
        let listed = anchors.len() == self.particles.len();
        self.pool.install(|| {
            self.particles
                .par_iter_mut()
                .zip(force.par_iter().zip(torque.par_iter()))
                .enumerate()
                .map(|(i, (p, (f, t)))| {
                    match p.anisotropic(shapes) {
                        None => {
                            if fraction > 0.0 {
                                let (inv_m, inv_i) = (R::one() / p.mass, R::one() / p.inertia);
                                half_kick(&mut p.vel, &mut p.omega, f, t, inv_m, inv_i, half_dt);
                            }
                            drift(&mut p.pos, &mut p.orient, &p.vel, &p.omega, dt, voxel);
                        }
                        Some(per_mass) => {
                            if fraction > 0.0 {
                                p.vel += f * (half_dt / p.mass);
                                let inv = per_mass.map(|i| R::one() / (i * p.mass));
                                half_kick_spin(&mut p.omega, t, &p.orient, &inv, half_dt);
                            }
                            p.pos.advance(&(p.vel * dt), voxel);
                            let inertia = per_mass * p.mass;
                            free_rotation(&mut p.orient, &mut p.omega, &inertia, dt);
                        }
                    }
                    let x = p.pos.approx();
                    let finite = x
                        .iter()
                        .chain(p.vel.iter())
                        .chain(p.omega.iter())
                        .all(|c| c.is_finite());
                    Drifted {
                        non_finite: if finite { u32::MAX } else { p.id },
                        stale: !listed || (x - anchors[i]).norm_squared() > limit2,
                    }
                })
                .reduce(|| Drifted::NONE, Drifted::either)
        })
    }
}

/// What the kick-and-drift pass found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Drifted {
    /// The lowest id whose state is no longer finite, or `u32::MAX`.
    pub non_finite: u32,
    /// Some particle moved beyond half the skin since the lists were built.
    pub stale: bool,
}

impl Drifted {
    const NONE: Drifted = Drifted {
        non_finite: u32::MAX,
        stale: false,
    };

    fn either(self, o: Drifted) -> Drifted {
        Drifted {
            non_finite: self.non_finite.min(o.non_finite),
            stale: self.stale || o.stale,
        }
    }
}
