//! Particle state on the CPU: one compact record per particle, in the
//! backend's real type.

use crate::shapes::{Shapes, SPHERE};
use dem_core::model::ParticleInit;
use dem_core::physics::contact_law::Body;
use dem_core::physics::narrow_phase::Solid;
use dem_core::position::Position;
use dem_core::real::{vec_of, Real};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// One particle's motion and constants (136 bytes in f64: the material and
/// shape indices share one word). The position is `R::Pos`: a plain vector
/// in f64, a voxel and an offset in f32 (dem-core `position`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle<R: Real> {
    pub pos: R::Pos,
    pub vel: Vector3<R>,
    pub omega: Vector3<R>,
    pub orient: UnitQuaternion<R>,
    /// Bounding radius.
    pub radius: R,
    pub mass: R,
    /// Moment of inertia (the mean principal moment of an anisotropic body,
    /// whose full moments are in its shape).
    pub inertia: R,
    pub material: u16,
    /// Index into `Shapes::polyhedra`, or `shapes::SPHERE`.
    pub poly: u16,
    /// Stable id (the index in the model's particle list); sets the canonical
    /// order of a pair so that both sides compute it identically.
    pub id: u32,
}

impl<R: Real> Particle<R> {
    /// The particle of the model, its position in voxels of size `voxel` (m).
    pub fn from_init(p: &ParticleInit, shapes: &Shapes<R>, voxel: f64) -> Self {
        let q = p.orientation.quaternion();
        Self {
            pos: R::Pos::from_f64(p.position.into(), voxel),
            vel: vec_of(p.velocity.into()),
            omega: vec_of(p.angular_velocity.into()),
            orient: UnitQuaternion::new_unchecked(Quaternion::new(
                R::of(q.w),
                R::of(q.i),
                R::of(q.j),
                R::of(q.k),
            )),
            radius: R::of(p.radius),
            mass: R::of(p.mass),
            inertia: R::of(p.inertia.mean()),
            material: p.material as u16,
            poly: shapes.poly_of_shape[p.shape as usize],
            id: p.id,
        }
    }

    /// The particle as the contact law sees it, its centre at `pos` in the
    /// contact's frame (the origin for the lower id of a pair and for a
    /// wall contact, the relative vector for the other: forces.rs).
    #[inline(always)]
    pub fn body_at(&self, pos: Vector3<R>) -> Body<R> {
        Body {
            pos,
            vel: self.vel,
            omega: self.omega,
            mass: self.mass,
            inertia: self.inertia,
        }
    }

    #[inline(always)]
    pub fn is_sphere(&self) -> bool {
        self.poly == SPHERE
    }

    /// This particle's shape for the narrow phase.
    #[inline(always)]
    pub fn solid<'a>(&self, shapes: &'a Shapes<R>) -> Solid<'a, R> {
        shapes.solid(self.poly, self.radius)
    }

    /// Principal moments per unit mass if this body's differ.
    #[inline(always)]
    pub fn anisotropic<'a>(&self, shapes: &'a Shapes<R>) -> Option<&'a Vector3<R>> {
        if self.is_sphere() {
            None
        } else {
            shapes.polyhedra[self.poly as usize].anisotropic.as_ref()
        }
    }

    /// Kinetic energy, translational plus rotational, J.
    pub fn kinetic_energy(&self, shapes: &Shapes<R>) -> f64 {
        let half = R::of(0.5);
        let spin = match self.anisotropic(shapes) {
            None => self.inertia * self.omega.norm_squared(),
            Some(per_mass) => {
                let w = self.orient.inverse_transform_vector(&self.omega);
                w.component_mul(&w).dot(per_mass) * self.mass
            }
        };
        (half * self.mass * self.vel.norm_squared() + half * spin).to_f64()
    }
}
