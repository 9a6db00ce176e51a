//! Particle shapes resolved from the scene: what a backend needs of each
//! distinct shape (mass properties, bounding sphere, contact geometry).
//! Particles refer to a shape by index, so a million dodecahedra share one.

use crate::error::SceneError;
use crate::polyhedron::{circumradius_for_equivalent_diameter, load_points, PolyhedronShape};
use crate::scene::{PolyhedronSize, Shape};
use nalgebra::{UnitQuaternion, Vector3};
use std::path::Path;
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
    /// Resolves a scene shape; `place` names it in messages and `dir` is the
    /// folder the scene file is in (shape files are relative to it).
    pub fn from_scene(shape: &Shape, place: &str, dir: &Path) -> Result<Self, SceneError> {
        let wrap = |field: &str| {
            let at = format!("{place}.shape{field}");
            move |e: crate::polyhedron::ShapeError| SceneError::new(at.clone(), e.problem, e.fix)
        };
        let positive = |field: &str, v: f64, fix: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SceneError::new(
                    format!("{place}.shape{field}"),
                    format!("{v} must be positive"),
                    fix,
                ))
            }
        };
        match shape {
            Shape::Sphere { radius } => {
                positive(
                    ".radius",
                    *radius,
                    "give the sphere radius in m, e.g. 0.004",
                )?;
                Ok(ParticleShape::Sphere { radius: *radius })
            }
            Shape::Platonic { solid, size } => {
                let r = match *size {
                    PolyhedronSize::Circumradius(r) => {
                        positive(".size", r, "give the circumradius in m, e.g. 0.00495")?;
                        r
                    }
                    PolyhedronSize::EquivalentDiameter(d) => {
                        positive(".size", d, "give the equivalent diameter in m, e.g. 0.008")?;
                        circumradius_for_equivalent_diameter(*solid, d)
                    }
                };
                let p = PolyhedronShape::platonic(*solid, r).map_err(wrap(""))?;
                Ok(ParticleShape::Polyhedron(Arc::new(p)))
            }
            Shape::Hull { vertices, convex } => {
                let points: Vec<Vector3<f64>> =
                    vertices.iter().map(|v| Vector3::from(*v)).collect();
                let p =
                    PolyhedronShape::from_points(&points, *convex).map_err(wrap(".vertices"))?;
                Ok(ParticleShape::Polyhedron(Arc::new(p)))
            }
            Shape::File {
                path,
                scale,
                convex,
            } => {
                positive(
                    ".scale",
                    *scale,
                    "give the factor from file units to m, e.g. 0.001 for mm",
                )?;
                let points = load_points(&dir.join(path)).map_err(wrap(".path"))?;
                let points: Vec<Vector3<f64>> = points.iter().map(|p| p * *scale).collect();
                let p = PolyhedronShape::from_points(&points, *convex).map_err(wrap(".path"))?;
                Ok(ParticleShape::Polyhedron(Arc::new(p)))
            }
        }
    }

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

    pub fn polyhedron(&self) -> Option<&PolyhedronShape> {
        match self {
            ParticleShape::Sphere { .. } => None,
            ParticleShape::Polyhedron(p) => Some(p),
        }
    }
}

/// The distinct shapes of a scene as its sources are read, each resolved once.
#[derive(Clone, Debug, Default)]
pub struct ShapeTable {
    pub shapes: Vec<ParticleShape>,
    written: Vec<Shape>,
}

impl ShapeTable {
    /// The index of `shape`, resolving it the first time it is seen.
    pub fn index_of(&mut self, shape: &Shape, place: &str, dir: &Path) -> Result<u32, SceneError> {
        if let Some(i) = self.written.iter().position(|s| s == shape) {
            return Ok(i as u32);
        }
        self.shapes
            .push(ParticleShape::from_scene(shape, place, dir)?);
        self.written.push(shape.clone());
        Ok(self.shapes.len() as u32 - 1)
    }
}
