//! Particle shapes: what a backend needs of each distinct shape (mass
//! properties, bounding sphere, contact geometry). Particles refer to a
//! shape by index, so a million dodecahedra share one.

use crate::physics::narrow_phase::Solid;
use crate::physics::polyhedron::PolyhedronShape;
use nalgebra::{UnitQuaternion, Vector3};
use std::sync::Arc;

/// One distinct particle shape of a model.
#[derive(Clone, Debug, PartialEq)]
pub enum ParticleShape {
    Sphere {
        radius: f64,
    },
    /// A convex polyhedron in its principal frame.
    Polyhedron(Arc<PolyhedronShape>),
}

impl ParticleShape {
    pub fn volume(&self) -> f64 {
        match self {
            ParticleShape::Sphere { radius } => 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3),
            ParticleShape::Polyhedron(p) => p.volume,
        }
    }

    /// Principal moments of inertia per unit mass about the centroid.
    pub fn inertia_per_mass(&self) -> Vector3<f64> {
        match self {
            ParticleShape::Sphere { radius } => Vector3::repeat(0.4 * radius * radius),
            ParticleShape::Polyhedron(p) => p.inertia_per_mass,
        }
    }

    /// Radius of the smallest sphere about the centroid that holds the shape.
    pub fn bounding_radius(&self) -> f64 {
        match self {
            ParticleShape::Sphere { radius } => *radius,
            ParticleShape::Polyhedron(p) => p.geometry.bounding_radius,
        }
    }

    /// Radius of the sphere of the same volume.
    pub fn equivalent_radius(&self) -> f64 {
        (self.volume() * 3.0 / (4.0 * std::f64::consts::PI)).cbrt()
    }

    /// The rotation from the body (principal) frame to the frame the shape was
    /// given in: a particle's orientation is `given * body_to_input`.
    pub fn body_to_input(&self) -> UnitQuaternion<f64> {
        match self {
            ParticleShape::Sphere { .. } => UnitQuaternion::identity(),
            ParticleShape::Polyhedron(p) => p.body_to_input,
        }
    }

    /// The shape for the narrow phase, in f64 with the fast polyhedron rule.
    pub fn solid(&self) -> Solid<'_, f64> {
        match self {
            ParticleShape::Sphere { radius } => Solid::Sphere { radius: *radius },
            ParticleShape::Polyhedron(p) => Solid::Polyhedron {
                geometry: &p.geometry,
                exact: None,
            },
        }
    }

    pub fn polyhedron(&self) -> Option<&PolyhedronShape> {
        match self {
            ParticleShape::Sphere { .. } => None,
            ParticleShape::Polyhedron(p) => Some(p),
        }
    }
}
