//! The walls on the device: every wall's elements in model order, a convex
//! polygon of more vertices than a device element holds split into pieces,
//! the step at which a removed wall is gone, and the grid over the elements.

use crate::layout::{Particle, Wall, NONE};
use dem_core::model::Model;
use dem_core::physics::geometry::element_origin;
use dem_core::physics::geometry::WallElement;
use dem_core::physics::wall_grid::WallGrid;
use dem_core::position::{Position, VoxelPos};

/// Most vertices of a wall element on the GPU (a fixed local array); a
/// larger convex polygon is split at upload (`device_elements`).
pub const MAX_POLYGON_VERTICES: usize = 16;

/// Most vertices of a scene's polygon on the GPU: split into pieces of at
/// most `MAX_POLYGON_VERTICES`, one piece of every `MAX_POLYGON_VERTICES - 1`th
/// vertex and the rim between them.
pub const MAX_SPLIT_POLYGON_VERTICES: usize = MAX_POLYGON_VERTICES * (MAX_POLYGON_VERTICES - 1);

/// The wall each device element belongs to, in element order (the order of
/// the walls buffer).
pub(crate) fn element_walls(model: &Model) -> Vec<usize> {
    device_elements(model).into_iter().map(|(w, _)| w).collect()
}

/// The wall elements as the device holds them, each with its wall, in the
/// model's order; a convex polygon of more than `MAX_POLYGON_VERTICES`
/// vertices (a drum's end disc) as the pieces of `split_polygon` in its
/// place. The pieces are coplanar and share the polygon's normal, so the
/// walls stage's rules make them the one contact the CPU finds (a sphere's
/// touches of two pieces at one point de-duplicated, a polyhedron's pieces
/// merged), within rounding; a Cundall-Strack spring is keyed by the piece,
/// so a bead sliding across a piece's edge starts a new one, as on a mesh.
pub(crate) fn device_elements(model: &Model) -> Vec<(usize, WallElement<f64>)> {
    let mut out = Vec::new();
    for (w, wall) in model.walls.iter().enumerate() {
        for e in &wall.elements {
            match e {
                WallElement::Polygon { vertices, normal }
                    if vertices.len() > MAX_POLYGON_VERTICES =>
                {
                    out.extend(split_polygon(vertices, normal).into_iter().map(|p| (w, p)));
                }
                _ => out.push((w, e.clone())),
            }
        }
    }
    out
}

/// For each device element (`device_elements`), the model element it is or
/// is a piece of: its index among all walls' elements in the model's order
/// (the index the wall loads report).
pub(crate) fn model_elements(model: &Model) -> Vec<u32> {
    let mut out = Vec::new();
    let mut index = 0u32;
    for wall in &model.walls {
        for e in &wall.elements {
            let pieces = match e {
                WallElement::Polygon { vertices, normal }
                    if vertices.len() > MAX_POLYGON_VERTICES =>
                {
                    split_polygon(vertices, normal).len()
                }
                _ => 1,
            };
            out.extend(std::iter::repeat_n(index, pieces));
            index += 1;
        }
    }
    out
}

/// A convex polygon of n vertices as pieces of at most `MAX_POLYGON_VERTICES`:
/// the polygon of every s-th vertex (s = ceil(n / MAX), so it has at most
/// MAX), and between each two of its vertices the rim piece of the s + 1
/// vertices from one to the next. Subsets of a convex polygon's vertices in
/// order are convex, and the pieces tile it; a rim piece of two vertices (an
/// edge of the inner polygon already) has no area and is left out.
pub(super) fn split_polygon(
    vertices: &[nalgebra::Vector3<f64>],
    normal: &nalgebra::Vector3<f64>,
) -> Vec<WallElement<f64>> {
    let n = vertices.len();
    let s = n.div_ceil(MAX_POLYGON_VERTICES);
    debug_assert!(s < MAX_POLYGON_VERTICES);
    let piece = |idx: Vec<usize>| WallElement::Polygon {
        vertices: idx.into_iter().map(|i| vertices[i % n]).collect(),
        normal: *normal,
    };
    let inner: Vec<usize> = (0..n).step_by(s).collect();
    let mut out = vec![piece(inner.clone())];
    for (k, &a) in inner.iter().enumerate() {
        let b = inner.get(k + 1).copied().unwrap_or(n);
        if b - a >= 2 {
            out.push(piece((a..=b).collect()));
        }
    }
    out
}

/// The first step at which a wall removed at `t` is gone: the CPU's
/// `time < removed_at` with time = steps dt, in f64.
pub(super) fn removed_step(t: Option<f64>, dt: f64) -> u32 {
    match t {
        None => NONE,
        Some(t) => {
            let mut s = (t / dt).floor().max(0.0) as u64;
            while (s as f64) * dt < t {
                s += 1;
            }
            while s > 0 && ((s - 1) as f64) * dt >= t {
                s -= 1;
            }
            s.min(NONE as u64) as u32
        }
    }
}

/// The grid over the wall elements (dem-core `physics::wall_grid`) for the
/// largest bounding radius of the model and of the particles uploaded (a
/// contact is an element closer than the radius).
pub(super) fn wall_grid_words(model: &Model, particles: &[Particle]) -> Vec<u32> {
    let elements: Vec<WallElement<f64>> =
        device_elements(model).into_iter().map(|(_, e)| e).collect();
    if model.has_moving_walls() {
        return scan_words(elements.len());
    }
    let reach = particles
        .iter()
        .map(|p| f64::from(p.centre_radius[3]))
        .fold(model.max_radius(), f64::max);
    WallGrid::build(&elements, reach).device_words()
}

/// The wall grid's words (`WallGrid::device_words`' layout) of a grid of no
/// cells whose always-tested list is every element, in order: with a moving
/// wall the device scans all elements, as the CPU does (`Walls::gridded`),
/// since the grid holds each element at its place at t = 0.
pub(super) fn scan_words(elements: usize) -> Vec<u32> {
    // dims 0 x 0 x 0, the count, origin 0 and 1 / cell 0 (as f32 bits), the
    // elements, and the one cell start of no cells.
    let mut w = vec![0, 0, 0, elements as u32, 0, 0, 0, 0];
    w.extend(0..elements as u32);
    w.push(0);
    w
}

/// Every wall's elements, in order, and the polygons' vertices.
pub(super) fn wall_elements(model: &Model) -> (Vec<Wall>, Vec<[f32; 4]>) {
    let mut walls = Vec::new();
    let mut vertices = Vec::new();
    let f3 = |v: &nalgebra::Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    // Each wall's column of the pose table plus one, 0 if it stays.
    let mut moving = 0;
    let poses: Vec<u32> = model
        .walls
        .iter()
        .map(|wall| match wall.motion {
            Some(_) => {
                moving += 1;
                moving
            }
            None => 0,
        })
        .collect();
    let voxel = model.voxel_size();
    for (w, e) in &device_elements(model) {
        let wall = &model.walls[*w];
        let removed = removed_step(wall.removed_at, model.time_step);
        let material = wall.material.map_or(0, |m| m as u32 + 1);
        let pose = poses[*w];
        // Points relative to the element's origin, as the CPU holds them (walls.rs).
        let o = nalgebra::Vector3::from(element_origin(e));
        let origin = VoxelPos::from_f64(o.into(), voxel);
        let local = |v: &nalgebra::Vector3<f64>| f3(&(v - o));
        let mut device = match e {
            WallElement::Plane { point, normal } => Wall {
                normal: f3(normal),
                kind: 0,
                point: local(point),
                ..Wall::default()
            },
            WallElement::Polygon {
                vertices: vs,
                normal,
            } => {
                let first = vertices.len() as u32;
                vertices.extend(vs.iter().map(|v| {
                    let [x, y, z] = local(v);
                    [x, y, z, 0.0]
                }));
                Wall {
                    normal: f3(normal),
                    kind: 1,
                    point: local(&vs[0]),
                    first,
                    count: vs.len() as u32,
                    ..Wall::default()
                }
            }
        };
        device.removed_step = removed;
        device.material = material;
        device.pose = pose;
        device.origin_centre = origin.centre.into();
        device.origin_offset = origin.offset.into();
        walls.push(device);
    }
    (walls, vertices)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gate_goes_at_the_cpus_step() {
        // The CPU keeps a wall while steps * dt < removed_at, in f64.
        for (t, dt) in [
            (0.6, 1e-5),
            (0.8, 1e-5),
            (0.1, 3e-7),
            (1e-5, 1e-5),
            (0.0, 1e-5),
        ] {
            let s = removed_step(Some(t), dt) as u64;
            assert!((s as f64) * dt >= t, "gone at step {s} for t = {t}");
            assert!(
                s == 0 || ((s - 1) as f64) * dt < t,
                "still there at step {} for t = {t}",
                s - 1
            );
        }
        assert_eq!(removed_step(None, 1e-5), NONE);
    }

    /// A large convex polygon's pieces: each within the device's vertex
    /// limit, convex (every turn the same way about the normal), of the
    /// polygon's normal, and together its area (the shoelace sum of each).
    #[test]
    fn a_large_polygon_splits_into_convex_pieces_that_tile_it() {
        let area = |vs: &[nalgebra::Vector3<f64>]| {
            (0..vs.len())
                .map(|i| vs[i].cross(&vs[(i + 1) % vs.len()]).y)
                .sum::<f64>()
                / 2.0
        };
        for n in [17, 32, 48, 49, 96, 240] {
            let vs: Vec<nalgebra::Vector3<f64>> = (0..n)
                .map(|k| {
                    let a = -2.0 * std::f64::consts::PI * k as f64 / n as f64;
                    nalgebra::Vector3::new(0.05 * a.cos(), 0.02, 0.05 * a.sin())
                })
                .collect();
            let normal = nalgebra::Vector3::y();
            let pieces = split_polygon(&vs, &normal);
            let mut total = 0.0;
            for p in &pieces {
                let WallElement::Polygon {
                    vertices,
                    normal: pn,
                } = p
                else {
                    panic!("a polygon")
                };
                assert!(vertices.len() >= 3 && vertices.len() <= MAX_POLYGON_VERTICES);
                assert_eq!(*pn, normal);
                for i in 0..vertices.len() {
                    let (a, b, c) = (
                        vertices[i],
                        vertices[(i + 1) % vertices.len()],
                        vertices[(i + 2) % vertices.len()],
                    );
                    assert!(
                        (b - a).cross(&(c - b)).dot(&normal) > 0.0,
                        "n = {n}: not convex"
                    );
                }
                total += area(vertices);
            }
            let whole = area(&vs);
            assert!(
                (total - whole).abs() < 1e-12 * whole.abs(),
                "n = {n}: pieces {total} against {whole}"
            );
        }
    }
}
