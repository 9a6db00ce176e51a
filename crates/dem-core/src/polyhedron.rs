//! Convex polyhedral particle shapes: the geometry the contact code reads
//! (vertices, faces with their planes, edges with their two faces), in the
//! body frame, i.e. centroid at the origin and axes along the principal axes
//! of inertia.

use crate::real::{vec_of, Real};
use nalgebra::Vector3;

/// One face: its outward unit normal, its plane offset (`normal . x = offset`
/// for points on it; positive, since the centroid is inside) and its vertex
/// loop, counter-clockwise seen from outside, as a range of `face_vertices`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Face<R: Real> {
    pub normal: Vector3<R>,
    pub offset: R,
    pub first: u32,
    pub count: u32,
}

/// One edge: its two vertices and the two faces that meet at it. Going from
/// `a` to `b`, `faces[0]` is on the left seen from outside (its loop runs a -> b).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Edge {
    pub a: u32,
    pub b: u32,
    pub faces: [u32; 2],
}

/// A convex polyhedron in its body frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexPolyhedron<R: Real> {
    pub vertices: Vec<Vector3<R>>,
    pub faces: Vec<Face<R>>,
    /// Vertex indices of all face loops, one after another.
    pub face_vertices: Vec<u32>,
    pub edges: Vec<Edge>,
    /// Largest |vertex|: the bounding sphere about the centroid.
    pub bounding_radius: R,
    /// Smallest face offset: the largest sphere about the centroid inside.
    pub inscribed_radius: R,
}

impl<R: Real> ConvexPolyhedron<R> {
    /// The vertex indices of face `f`, in loop order.
    #[inline(always)]
    pub fn face_loop(&self, f: usize) -> &[u32] {
        let face = &self.faces[f];
        &self.face_vertices[face.first as usize..(face.first + face.count) as usize]
    }

    /// The same polyhedron in another real type.
    pub fn cast<S: Real>(&self) -> ConvexPolyhedron<S> {
        let v = |x: &Vector3<R>| vec_of::<S>(crate::real::vec_to_f64(x));
        ConvexPolyhedron {
            vertices: self.vertices.iter().map(v).collect(),
            faces: self
                .faces
                .iter()
                .map(|f| Face {
                    normal: v(&f.normal),
                    offset: S::of(f.offset.to_f64()),
                    first: f.first,
                    count: f.count,
                })
                .collect(),
            face_vertices: self.face_vertices.clone(),
            edges: self.edges.clone(),
            bounding_radius: S::of(self.bounding_radius.to_f64()),
            inscribed_radius: S::of(self.inscribed_radius.to_f64()),
        }
    }
}
