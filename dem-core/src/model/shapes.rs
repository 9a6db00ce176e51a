//! The scene's particle shapes resolved into [`ParticleShape`]s (hulls built,
//! mass properties computed, shape files read), each distinct shape once.

use super::limits::{self, LoadOptions};
use crate::error::{Num, SceneError};
use crate::physics::polyhedron::{
    circumradius_for_equivalent_diameter, PolyhedronShape, ShapeError,
};
use crate::physics::shape::ParticleShape;
use crate::scene::shape_files::load_points;
use crate::scene::{PolyhedronSize, Shape};
use nalgebra::Vector3;
use std::path::Path;
use std::sync::Arc;

/// Resolves a scene shape; `place` names it in messages and `dir` is the
/// folder the scene file is in (shape files are relative to it).
pub fn resolve(shape: &Shape, place: &str, dir: &Path) -> Result<ParticleShape, SceneError> {
    resolve_with(shape, place, dir, &LoadOptions::from_env())
}

/// [`resolve`] under `options` (where shape files may lie).
pub fn resolve_with(
    shape: &Shape,
    place: &str,
    dir: &Path,
    options: &LoadOptions,
) -> Result<ParticleShape, SceneError> {
    let wrap = |field: &str| {
        let at = format!("{place}.shape{field}");
        move |e: ShapeError| SceneError::new(at.clone(), e.problem, e.fix)
    };
    let positive = |field: &str, v: f64, fix: &str| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(SceneError::new(
                format!("{place}.shape{field}"),
                format!("{} must be positive", Num(v)),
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
            limits::check_list_size(
                &format!("{place}.shape.vertices"),
                vertices.len(),
                limits::MAX_SHAPE_POINTS,
                "points",
            )?;
            let points: Vec<Vector3<f64>> = vertices.iter().map(|v| Vector3::from(*v)).collect();
            let p = PolyhedronShape::from_points(&points, *convex).map_err(wrap(".vertices"))?;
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
            // Refused before it is read: a path out of the scene's folder,
            // anything but a regular file, a file too large.
            limits::check_named_file(dir, path, options).map_err(|(problem, fix)| {
                SceneError::new(format!("{place}.shape.path"), problem, fix)
            })?;
            let points = load_points(&dir.join(path)).map_err(wrap(".path"))?;
            limits::check_list_size(
                &format!("{place}.shape.path"),
                points.len(),
                limits::MAX_SHAPE_POINTS,
                "vertices",
            )?;
            let points: Vec<Vector3<f64>> = points.iter().map(|p| p * *scale).collect();
            let p = PolyhedronShape::from_points(&points, *convex).map_err(wrap(".path"))?;
            Ok(ParticleShape::Polyhedron(Arc::new(p)))
        }
    }
}

/// The distinct shapes of a scene as its sources are read, each resolved once.
#[derive(Clone, Debug, Default)]
pub struct ShapeTable {
    pub shapes: Vec<ParticleShape>,
    written: Vec<Shape>,
    options: LoadOptions,
}

impl ShapeTable {
    /// An empty table whose shape files are read under `options`.
    pub fn with_options(options: LoadOptions) -> Self {
        Self {
            options,
            ..Self::default()
        }
    }

    /// The index of `shape`, resolving it the first time it is seen.
    pub fn index_of(&mut self, shape: &Shape, place: &str, dir: &Path) -> Result<u32, SceneError> {
        if let Some(i) = self.written.iter().position(|s| s == shape) {
            return Ok(i as u32);
        }
        self.shapes
            .push(resolve_with(shape, place, dir, &self.options)?);
        self.written.push(shape.clone());
        Ok(self.shapes.len() as u32 - 1)
    }
}
