//! The polyhedral shapes of a model as the shader reads them
//! (`shaders/polyhedron_contact.wgsl`): one [`GpuPolyShape`] header per
//! distinct polyhedron (`poly_shapes`, group 1 binding 0) and one flat array
//! of `vec4<f32>` (`poly_data`, group 1 binding 1) holding, shape after shape,
//!
//! - its vertices: `(x, y, z, 0)`, body frame;
//! - its face planes: `(nx, ny, nz, offset)`, outward unit normal, `n.x = offset`;
//! - its face ranges: `(first, count, 0, 0)` into its face-vertex list;
//! - its face-vertex list: vertex indices, four to a `vec4`, loop order
//!   (counter-clockwise seen from outside);
//! - its edges: `(vertex a, vertex b, face 0, face 1)`.
//!
//! Indices are relative to the shape and stored as exact `f32` values (all
//! below 2^24; a bit pattern would be a denormal, which some devices flush
//! to zero on load). Offsets into `poly_data` live in the header as `u32`.

use bytemuck::{Pod, Zeroable};
use dem_core::physics::polyhedron::ConvexPolyhedron;
use dem_core::physics::polyhedron_contact::{fits, MAX_FACE_VERTICES, MAX_VERTICES};
use dem_core::physics::shape::ParticleShape;
use dem_core::SceneError;
use std::sync::Arc;

/// One polyhedral shape's header (64 bytes), WGSL `struct PolyShape`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPolyShape {
    /// Principal moments of inertia / mass (ascending), and 1.0 if they
    /// differ (`PolyhedronShape::is_isotropic`, the CPU's rule too), else 0.0.
    pub inertia_per_mass: [f32; 4],
    /// Bounding radius, inscribed radius, 0, 0.
    pub radii: [f32; 4],
    /// First vertex (in `data`), vertex count, first face plane, face count.
    pub vertices_faces: [u32; 4],
    /// First face range, first face-vertex word, first edge, edge count.
    pub lists: [u32; 4],
}

/// The model's polyhedral shapes, ready to upload.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PolyTable {
    /// One header per distinct polyhedron (`poly_shapes`).
    pub shapes: Vec<GpuPolyShape>,
    /// The shapes' geometry (`poly_data`).
    pub data: Vec<[f32; 4]>,
    /// For each shape of the model, the index into `shapes` of its
    /// polyhedron, or `u32::MAX` for a sphere.
    pub index_of_shape: Vec<u32>,
}

impl PolyTable {
    /// The table of `shapes` (the model's shapes, in order). A shape used
    /// twice through the same `Arc` is stored once. Fails for a polyhedron
    /// too large for the shader's fixed buffers.
    pub fn new(shapes: &[ParticleShape]) -> Result<PolyTable, SceneError> {
        let mut table = PolyTable::default();
        let mut stored: Vec<*const dem_core::physics::polyhedron::PolyhedronShape> = Vec::new();
        for (k, shape) in shapes.iter().enumerate() {
            let ParticleShape::Polyhedron(poly) = shape else {
                table.index_of_shape.push(u32::MAX);
                continue;
            };
            if let Some(i) = stored.iter().position(|p| *p == Arc::as_ptr(poly)) {
                table.index_of_shape.push(i as u32);
                continue;
            }
            let g = &poly.geometry;
            if !fits(g) {
                let widest = g.faces.iter().map(|f| f.count).max().unwrap_or(0);
                return Err(SceneError::new(
                    format!("shapes[{k}]"),
                    format!(
                        "this polyhedron has {} vertices and up to {widest} vertices on a face; \
                         the GPU contact rule holds at most {MAX_VERTICES} vertices per body \
                         and {MAX_FACE_VERTICES} per face",
                        g.vertices.len()
                    ),
                    format!(
                        "simplify the shape (fewer hull points, at most {MAX_VERTICES} corners \
                         and {MAX_FACE_VERTICES} per face), or use the CPU backend"
                    ),
                ));
            }
            stored.push(Arc::as_ptr(poly));
            table.index_of_shape.push(table.shapes.len() as u32);
            let header = table.push_geometry(
                &g.cast::<f32>(),
                &poly.inertia_per_mass,
                !poly.is_isotropic(),
            );
            table.shapes.push(header);
        }
        Ok(table)
    }

    /// Appends one shape's geometry to `data` and returns its header.
    fn push_geometry(
        &mut self,
        g: &ConvexPolyhedron<f32>,
        inertia_per_mass: &nalgebra::Vector3<f64>,
        anisotropic: bool,
    ) -> GpuPolyShape {
        let data = &mut self.data;
        let at = |data: &Vec<[f32; 4]>| data.len() as u32;
        let vertex_first = at(data);
        data.extend(g.vertices.iter().map(|v| [v.x, v.y, v.z, 0.0]));
        let plane_first = at(data);
        data.extend(
            g.faces
                .iter()
                .map(|f| [f.normal.x, f.normal.y, f.normal.z, f.offset]),
        );
        let range_first = at(data);
        data.extend(
            g.faces
                .iter()
                .map(|f| [f.first as f32, f.count as f32, 0.0, 0.0]),
        );
        let index_first = at(data);
        data.extend(g.face_vertices.chunks(4).map(|c| {
            let mut w = [0.0f32; 4];
            for (slot, &i) in w.iter_mut().zip(c) {
                *slot = i as f32;
            }
            w
        }));
        let edge_first = at(data);
        data.extend(
            g.edges
                .iter()
                .map(|e| [e.a as f32, e.b as f32, e.faces[0] as f32, e.faces[1] as f32]),
        );
        let i = inertia_per_mass;
        GpuPolyShape {
            inertia_per_mass: [
                i.x as f32,
                i.y as f32,
                i.z as f32,
                if anisotropic { 1.0 } else { 0.0 },
            ],
            radii: [g.bounding_radius, g.inscribed_radius, 0.0, 0.0],
            vertices_faces: [
                vertex_first,
                g.vertices.len() as u32,
                plane_first,
                g.faces.len() as u32,
            ],
            lists: [range_first, index_first, edge_first, g.edges.len() as u32],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_core::physics::polyhedron::{PlatonicSolid, PolyhedronShape};
    use nalgebra::Vector3;
    use std::mem::size_of;

    fn platonic(solid: PlatonicSolid) -> ParticleShape {
        ParticleShape::Polyhedron(Arc::new(PolyhedronShape::platonic(solid, 1.0).unwrap()))
    }

    #[test]
    fn the_header_is_the_wgsl_struct() {
        // PolyShape: four vec4 (16-byte aligned), 64 bytes, stride 64.
        assert_eq!(size_of::<GpuPolyShape>(), 64);
        assert_eq!(std::mem::align_of::<GpuPolyShape>(), 4);
    }

    #[test]
    fn shapes_are_laid_out_in_order_and_spheres_get_none() {
        let cube = platonic(PlatonicSolid::Cube);
        let shapes = vec![
            ParticleShape::Sphere { radius: 0.1 },
            cube.clone(),
            platonic(PlatonicSolid::Dodecahedron),
            cube,
        ];
        let t = PolyTable::new(&shapes).unwrap();
        assert_eq!(t.index_of_shape, vec![u32::MAX, 0, 1, 0]);
        assert_eq!(t.shapes.len(), 2);
        let ParticleShape::Polyhedron(p) = &shapes[2] else {
            unreachable!()
        };
        let g = p.geometry.cast::<f32>();
        let h = t.shapes[1];
        let [v0, nv, p0, nf] = h.vertices_faces;
        let [r0, i0, e0, ne] = h.lists;
        assert_eq!((nv, nf, ne), (20, 12, 30));
        for (i, v) in g.vertices.iter().enumerate() {
            assert_eq!(t.data[v0 as usize + i], [v.x, v.y, v.z, 0.0]);
        }
        for (f, face) in g.faces.iter().enumerate() {
            assert_eq!(t.data[p0 as usize + f][3], face.offset);
            let range = t.data[r0 as usize + f];
            assert_eq!((range[0] as u32, range[1] as u32), (face.first, face.count));
            for (k, &v) in g.face_loop(f).iter().enumerate() {
                let j = face.first as usize + k;
                assert_eq!(t.data[i0 as usize + j / 4][j % 4] as u32, v);
            }
        }
        for (k, e) in g.edges.iter().enumerate() {
            let w = t.data[e0 as usize + k].map(|x| x as u32);
            assert_eq!(w, [e.a, e.b, e.faces[0], e.faces[1]]);
        }
        assert_eq!(h.radii[0], g.bounding_radius);
        assert_eq!(h.radii[1], g.inscribed_radius);
        // Platonic solids are isotropic.
        assert_eq!(h.inertia_per_mass[3], 0.0);
        assert!(t.data.len() as u32 >= e0 + ne);
    }

    #[test]
    fn a_box_is_anisotropic() {
        let mut points = Vec::new();
        for x in [-1.0, 1.0] {
            for y in [-2.0, 2.0] {
                for z in [-3.0, 3.0] {
                    points.push(Vector3::new(x, y, z));
                }
            }
        }
        let shape = ParticleShape::Polyhedron(Arc::new(
            PolyhedronShape::from_points(&points, true).unwrap(),
        ));
        let t = PolyTable::new(&[shape]).unwrap();
        assert_eq!(t.shapes[0].inertia_per_mass[3], 1.0);
        // Ascending moments: (4 + 9)/3 is the largest, about the shortest axis.
        assert!((t.shapes[0].inertia_per_mass[2] - 13.0 / 3.0).abs() < 1e-5);
    }

    #[test]
    fn too_many_vertices_are_refused_with_a_fix() {
        // 100 points on a sphere: a hull of 100 vertices.
        let mut rng = dem_core::rng::SplitMix64::new(3);
        let points: Vec<Vector3<f64>> = (0..100).map(|_| rng.unit_vector()).collect();
        let shape = ParticleShape::Polyhedron(Arc::new(
            PolyhedronShape::from_points(&points, false).unwrap(),
        ));
        let e = PolyTable::new(&[ParticleShape::Sphere { radius: 1.0 }, shape]).unwrap_err();
        assert_eq!(e.place, "shapes[1]");
        assert!(e.problem.contains("at most 64 vertices"), "{}", e.problem);
        // The library names no command-line flag (the tool adds those).
        assert!(e.fix.contains("CPU backend"), "{}", e.fix);
    }
}
