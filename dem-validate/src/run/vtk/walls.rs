//! The walls of one frame as a VTK PolyData file (.vtp): each wall element a
//! polygon (an infinite plane as a square over the scene's extent), the wall's
//! index as cell data and the names in field data. A wall removed at
//! `removed_at` is absent from the frames from then on.

use super::xml::{self, Appended};
use dem_core::physics::geometry::WallElement;
use dem_core::Model;
use nalgebra::Vector3;

/// The elements of wall `w` as they stand at `time`: none once the wall is
/// removed. The one place the VTK output reads wall geometry, so that a wall
/// that moves (its pose at `time`) is drawn where it is.
pub fn wall_elements_at(model: &Model, w: usize, time: f64) -> Vec<WallElement<f64>> {
    let wall = &model.walls[w];
    if wall.removed_at.is_some_and(|t| time >= t) {
        return Vec::new();
    }
    let Some(pose) = wall.pose_at(time) else {
        return wall.elements.clone();
    };
    wall.elements
        .iter()
        .map(|e| match e {
            WallElement::Plane { point, normal } => WallElement::Plane {
                point: pose.point_to_world(point),
                normal: pose.vector_to_world(normal),
            },
            WallElement::Polygon { vertices, normal } => WallElement::Polygon {
                vertices: vertices.iter().map(|v| pose.point_to_world(v)).collect(),
                normal: pose.vector_to_world(normal),
            },
        })
        .collect()
}

/// The box a plane is drawn over: its centre and half its diagonal.
#[derive(Clone, Copy, Debug)]
pub struct Extent {
    pub centre: Vector3<f64>,
    pub half: f64,
}

impl Extent {
    /// The particles at the start and the finite walls, or a metre about the
    /// origin for a scene of planes and nothing else.
    pub fn of(model: &Model) -> Extent {
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        let mut take = |p: Vector3<f64>, r: f64| {
            lo = lo.inf(&p.add_scalar(-r));
            hi = hi.sup(&p.add_scalar(r));
        };
        for p in model.all_particles() {
            take(p.position, p.radius);
        }
        for w in &model.walls {
            for e in &w.elements {
                if let WallElement::Polygon { vertices, .. } = e {
                    vertices.iter().for_each(|v| take(*v, 0.0));
                }
            }
        }
        // Nothing finite was taken.
        if lo.x > hi.x {
            return Extent {
                centre: Vector3::zeros(),
                half: 0.5,
            };
        }
        Extent {
            centre: 0.5 * (lo + hi),
            half: (0.5 * (hi - lo).norm()).max(1e-3),
        }
    }
}

/// An element's outline: a polygon's vertices, a plane's square (centred on
/// the extent's centre projected onto it, sides twice the extent's half).
pub fn outline(e: &WallElement<f64>, extent: &Extent) -> Vec<Vector3<f64>> {
    match e {
        WallElement::Polygon { vertices, .. } => vertices.clone(),
        WallElement::Plane { point, normal } => {
            let c = extent.centre - normal * (extent.centre - point).dot(normal);
            // Any two directions across the normal.
            let seed = if normal.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            let u = normal.cross(&seed).normalize() * extent.half;
            let v = normal.cross(&u);
            vec![c - u - v, c + u - v, c + u + v, c - u + v]
        }
    }
}

/// The outlines in place at `time`, each with its wall's index.
pub fn outlines_at(model: &Model, time: f64, extent: &Extent) -> Vec<(i32, Vec<Vector3<f64>>)> {
    (0..model.walls.len())
        .flat_map(|w| {
            wall_elements_at(model, w, time)
                .into_iter()
                .map(move |e| (w as i32, outline(&e, extent)))
        })
        .collect()
}

/// A fingerprint of the outlines: a frame writes a new walls file only when it changes.
pub fn fingerprint(outlines: &[(i32, Vec<Vector3<f64>>)]) -> u64 {
    // FNV-1a over the bits: equal geometry, equal print.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    };
    for (w, vs) in outlines {
        eat(*w as u64);
        eat(vs.len() as u64);
        for v in vs {
            v.iter().for_each(|c| eat(c.to_bits()));
        }
    }
    h
}

/// The .vtp file of the outlines at `time`.
pub fn file(model: &Model, time: f64, outlines: &[(i32, Vec<Vector3<f64>>)]) -> Vec<u8> {
    let mut a = Appended::default();
    let points: usize = outlines.iter().map(|(_, v)| v.len()).sum();
    let coords = a.array(
        "Points",
        3,
        outlines
            .iter()
            .flat_map(|(_, vs)| vs.iter().flat_map(|v| [v.x as f32, v.y as f32, v.z as f32]))
            .collect::<Vec<_>>()
            .into_iter(),
    );
    let connectivity = a.array("connectivity", 1, 0..points as i32);
    let mut end = 0i32;
    let offsets = a.array(
        "offsets",
        1,
        outlines
            .iter()
            .map(|(_, v)| {
                end += v.len() as i32;
                end
            })
            .collect::<Vec<_>>()
            .into_iter(),
    );
    let wall = a.array("wall", 1, outlines.iter().map(|(w, _)| *w));
    let names: Vec<String> = model.walls.iter().map(|w| w.name.clone()).collect();
    let body = format!(
        "<FieldData>\n{}\n{}\n</FieldData>\n<Piece NumberOfPoints=\"{points}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">\n<CellData Scalars=\"wall\">\n{wall}\n</CellData>\n<Points>\n{coords}\n</Points>\n<Polys>\n{connectivity}\n{offsets}\n</Polys>\n</Piece>\n",
        xml::time_value(time),
        xml::strings("wall_names", &names),
        outlines.len(),
    );
    xml::file("PolyData", &body, &a)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = r#"Scene(name: "box", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1,
        materials: [Material(name: "bead", density: 1600, restitution: 0.5, friction: 0.3,
            wall_friction: 0.3, stiffness: Normal(3.2e5))],
        particles: [Particle(shape: Sphere(radius: 0.004), material: "bead", position: (0, 0, 0.1))],
        walls: [
            (name: "floor", shape: Plane(point: (0, 0, 0), normal: (0, 0, 1))),
            (name: "gate", shape: Polygon(vertices: [(-0.1, -0.1, 0.05), (0.1, -0.1, 0.05), (0.1, 0.1, 0.05), (-0.1, 0.1, 0.05)]), removed_at: Some(0.5)),
        ])"#;

    #[test]
    fn a_removed_wall_has_no_elements_from_its_removal_on() {
        let model = Model::parse(SCENE, "box").unwrap();
        assert_eq!(wall_elements_at(&model, 1, 0.4999).len(), 1);
        assert!(wall_elements_at(&model, 1, 0.5).is_empty());
        assert_eq!(wall_elements_at(&model, 0, 10.0).len(), 1);
        let extent = Extent::of(&model);
        assert_eq!(outlines_at(&model, 0.4, &extent).len(), 2);
        let after = outlines_at(&model, 0.6, &extent);
        assert_eq!(after.len(), 1);
        assert_eq!(after[0].0, 0, "the floor is left");
        assert_ne!(
            fingerprint(&outlines_at(&model, 0.4, &extent)),
            fingerprint(&after)
        );
    }

    #[test]
    fn a_moving_wall_is_drawn_where_its_pose_puts_it() {
        // The gate turning at pi/2 rad/s about the vertical: a quarter turn in
        // 1 s takes its corner (0.1, -0.1) to (0.1, 0.1).
        let turning = SCENE.replace(
            "removed_at: Some(0.5)",
            "motion: Some(Rotate(axis_point: (0, 0, 0), axis: (0, 0, 1), rate: 1.5707963267948966))",
        );
        let model = Model::parse(&turning, "box").unwrap();
        let WallElement::Polygon { vertices, normal } = &wall_elements_at(&model, 1, 1.0)[0] else {
            panic!("a polygon");
        };
        assert!(
            (vertices[1] - Vector3::new(0.1, 0.1, 0.05)).norm() < 1e-12,
            "{}",
            vertices[1]
        );
        assert!((normal - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
        let extent = Extent::of(&model);
        assert_ne!(
            fingerprint(&outlines_at(&model, 0.0, &extent)),
            fingerprint(&outlines_at(&model, 0.5, &extent)),
            "a moving wall's file is written again"
        );
    }

    #[test]
    fn a_plane_is_drawn_as_a_square_on_it_about_the_scene() {
        let model = Model::parse(SCENE, "box").unwrap();
        let extent = Extent::of(&model);
        // The gate's corners and the particle: x, y from -0.1 to 0.1, z 0.05 to 0.104.
        assert!((extent.centre.z - 0.077).abs() < 1e-12, "{extent:?}");
        let square = outline(&model.walls[0].elements[0], &extent);
        assert_eq!(square.len(), 4);
        for (k, p) in square.iter().enumerate() {
            assert!(p.z.abs() < 1e-15, "corner {k} off the plane: {p:?}");
            let side = (square[(k + 1) % 4] - p).norm();
            assert!((side - 2.0 * extent.half).abs() < 1e-12, "side {side}");
        }
    }
}
