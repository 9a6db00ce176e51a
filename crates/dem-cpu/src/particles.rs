//! Particle state on the CPU: one compact record per particle, in the
//! backend's real type.

use dem_core::contact_law::Body;
use dem_core::model::ParticleInit;
use dem_core::real::{vec_of, Real};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// One particle's motion and constants (136 bytes in f64).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle<R: Real> {
    pub pos: Vector3<R>,
    pub vel: Vector3<R>,
    pub omega: Vector3<R>,
    pub orient: UnitQuaternion<R>,
    pub radius: R,
    pub mass: R,
    pub inertia: R,
    pub material: u32,
    /// Stable id (the index in the model's particle list); sets the canonical
    /// order of a pair so that both sides compute it identically.
    pub id: u32,
}

impl<R: Real> Particle<R> {
    pub fn from_init(p: &ParticleInit) -> Self {
        let q = p.orientation.quaternion();
        Self {
            pos: vec_of(p.position.into()),
            vel: vec_of(p.velocity.into()),
            omega: vec_of(p.angular_velocity.into()),
            orient: UnitQuaternion::new_unchecked(Quaternion::new(
                R::of(q.w),
                R::of(q.i),
                R::of(q.j),
                R::of(q.k),
            )),
            radius: R::of(p.shape.bounding_radius()),
            mass: R::of(p.mass),
            inertia: R::of(p.inertia),
            material: p.material as u32,
            id: p.id,
        }
    }

    #[inline(always)]
    pub fn body(&self) -> Body<R> {
        Body {
            pos: self.pos,
            vel: self.vel,
            omega: self.omega,
            mass: self.mass,
            inertia: self.inertia,
        }
    }

    /// Kinetic energy, translational plus rotational, J.
    pub fn kinetic_energy(&self) -> f64 {
        let half = R::of(0.5);
        (half * self.mass * self.vel.norm_squared()
            + half * self.inertia * self.omega.norm_squared())
        .to_f64()
    }
}
