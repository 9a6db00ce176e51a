//! Unit tests of the separating-axis rule on poses with known answers (face,
//! edge and corner contacts of cubes and dodecahedra, spheres, walls,
//! symmetry, f32 against f64); the comparison with parry3d over random
//! poses is in dem-core/tests/polyhedron_contact.rs.

use super::*;
use crate::physics::polyhedron::{PlatonicSolid, PolyhedronShape};
use approx::assert_relative_eq;
use nalgebra::Unit;
use std::f64::consts::{FRAC_PI_4, SQRT_2};

/// The unit cube, vertices at (+-0.5, +-0.5, +-0.5).
fn cube() -> ConvexPolyhedron<f64> {
    let c = PolyhedronShape::platonic(PlatonicSolid::Cube, 3f64.sqrt() / 2.0)
        .unwrap()
        .geometry;
    for v in &c.vertices {
        assert_relative_eq!(v.abs(), Vector3::repeat(0.5), epsilon = 1e-12);
    }
    c
}

fn dodecahedron() -> ConvexPolyhedron<f64> {
    PolyhedronShape::platonic(PlatonicSolid::Dodecahedron, 1.0)
        .unwrap()
        .geometry
}

fn at(x: f64, y: f64, z: f64) -> Pose<f64> {
    Pose::new(Vector3::new(x, y, z), &UnitQuaternion::identity())
}

fn turned(position: Vector3<f64>, axis: Vector3<f64>, angle: f64) -> Pose<f64> {
    Pose::new(
        position,
        &UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), angle),
    )
}

/// The rotation that takes direction `from` to direction `to`.
fn turning(position: Vector3<f64>, from: Vector3<f64>, to: Vector3<f64>) -> Pose<f64> {
    let q = UnitQuaternion::rotation_between(&from, &to).unwrap();
    Pose::new(position, &q)
}

fn assert_contact(m: &Manifold<f64>, normal: Vector3<f64>, overlap: f64, point: Vector3<f64>) {
    let g = m.geometry();
    assert_relative_eq!(g.normal, normal, epsilon = 1e-12);
    assert_relative_eq!(g.overlap, overlap, epsilon = 1e-12);
    assert_relative_eq!(g.point, point, epsilon = 1e-12);
}

/// Both orders of a pair: the normal flips, overlap and point stay.
fn both_orders(
    a: &ConvexPolyhedron<f64>,
    pa: &Pose<f64>,
    b: &ConvexPolyhedron<f64>,
    pb: &Pose<f64>,
) -> Manifold<f64> {
    let ab = polyhedron_polyhedron(a, pa, b, pb).expect("contact");
    let ba = polyhedron_polyhedron(b, pb, a, pa).expect("contact");
    let (g, h) = (ab.geometry(), ba.geometry());
    assert_relative_eq!(g.normal, -h.normal, epsilon = 1e-12);
    assert_relative_eq!(g.overlap, h.overlap, epsilon = 1e-12);
    assert_relative_eq!(g.point, h.point, epsilon = 1e-12);
    ab
}

#[test]
fn cubes_face_to_face() {
    let c = cube();
    let d = 1e-3;
    let m = both_orders(&c, &at(0.0, 0.0, 0.0), &c, &at(1.0 - d, 0.0, 0.0));
    assert_contact(&m, -Vector3::x(), d, Vector3::new(0.5 - d / 2.0, 0.0, 0.0));
    assert_relative_eq!(m.weight, 4.0 * d, epsilon = 1e-12);
    // b turned 45 degrees about the normal: an octagon, same centre.
    let pb = turned(Vector3::new(1.0 - d, 0.0, 0.0), Vector3::x(), FRAC_PI_4);
    let m = both_orders(&c, &at(0.0, 0.0, 0.0), &c, &pb);
    assert_contact(&m, -Vector3::x(), d, Vector3::new(0.5 - d / 2.0, 0.0, 0.0));
    assert_relative_eq!(m.weight, 8.0 * d, epsilon = 1e-12);
    // Offset sideways: the point is the centre of the shared rectangle.
    let m = both_orders(&c, &at(0.0, 0.0, 0.0), &c, &at(1.0 - d, 0.4, -0.2));
    assert_contact(&m, -Vector3::x(), d, Vector3::new(0.5 - d / 2.0, 0.2, -0.1));
}

#[test]
fn cubes_edge_to_edge() {
    let c = cube();
    let d = 1e-2;
    // a's edge along z points to +x, b's edge along y points to -x.
    let pa = turned(Vector3::zeros(), Vector3::z(), FRAC_PI_4);
    let gap = SQRT_2 - d;
    let pb = turned(Vector3::new(gap, 0.1, 0.05), Vector3::y(), FRAC_PI_4);
    let m = both_orders(&c, &pa, &c, &pb);
    // a's edge is the line (0.707, 0, z), b's the line (gap - 0.707, y, 0.05).
    assert_contact(&m, -Vector3::x(), d, Vector3::new(gap / 2.0, 0.0, 0.05));
    assert_relative_eq!(m.weight, d, epsilon = 1e-12);
    // Crossed at 60 degrees rather than 90: the normal is the cross product.
    let pb = Pose::new(
        Vector3::new(gap, 0.0, 0.0),
        &(UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_6)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), FRAC_PI_4)),
    );
    let m = both_orders(&c, &pa, &c, &pb);
    assert_contact(&m, -Vector3::x(), d, Vector3::new(gap / 2.0, 0.0, 0.0));
}

#[test]
fn cube_corner_into_face() {
    let c = cube();
    let d = 2e-3;
    let corner = Vector3::new(-1.0, -1.0, -1.0);
    let reach = 0.5 + 3f64.sqrt() / 2.0 - d;
    let pb = turning(Vector3::new(reach, 0.1, -0.2), corner, -Vector3::x());
    let m = both_orders(&c, &at(0.0, 0.0, 0.0), &c, &pb);
    let g = m.geometry();
    assert_relative_eq!(g.normal, -Vector3::x(), epsilon = 1e-12);
    assert_relative_eq!(g.overlap, d, epsilon = 1e-12);
    // The patch is the corner's small triangle of the incident face below the
    // reference plane (sides of order d): its depth-weighted centroid lies
    // within d of the corner's halfway point.
    let corner_point = Vector3::new(0.5 - d / 2.0, 0.1, -0.2);
    assert!((g.point - corner_point).norm() < d, "{}", g.point);
    assert!(m.patch_area < 10.0 * d * d);
}

fn floor() -> WallElement<f64> {
    WallElement::Plane {
        point: Vector3::zeros(),
        normal: Vector3::z(),
    }
}

/// A dodecahedron with its face 0 facing down, centroid at `position`.
fn face_down(d: &ConvexPolyhedron<f64>, position: Vector3<f64>) -> Pose<f64> {
    turning(position, d.faces[0].normal, -Vector3::z())
}

#[test]
fn dodecahedron_flat_on_a_plane() {
    let dod = dodecahedron();
    let d = 1e-3;
    let centre = Vector3::new(0.3, -0.2, dod.faces[0].offset - d);
    let m = polyhedron_wall(&dod, &face_down(&dod, centre), &floor()).unwrap();
    assert_contact(&m, Vector3::z(), d, Vector3::new(0.3, -0.2, -d / 2.0));
    assert_relative_eq!(m.weight, 5.0 * d, epsilon = 1e-12);
}

#[test]
fn tilted_dodecahedron_pushed_on_its_deeper_side() {
    let dod = dodecahedron();
    let d = 1e-3;
    let centre = Vector3::new(0.0, 0.0, dod.faces[0].offset - d);
    let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 2e-3);
    let flat = face_down(&dod, centre);
    let pose = Pose {
        position: centre,
        rotation: tilt.to_rotation_matrix().into_inner() * flat.rotation,
    };
    let m = polyhedron_wall(&dod, &pose, &floor()).unwrap();
    let g = m.geometry();
    // The lowest vertex marks the deeper side.
    let lowest = dod
        .vertices
        .iter()
        .map(|v| pose.to_world(v))
        .min_by(|p, q| p.z.total_cmp(&q.z))
        .unwrap();
    let offset = g.point - centre;
    assert!(offset.xy().dot(&(lowest - centre).xy()) > 0.0);
    assert!(g.overlap > d);
    // Tilting the other way moves it to the other side.
    let back = Pose {
        position: centre,
        rotation: tilt.inverse().to_rotation_matrix().into_inner() * flat.rotation,
    };
    let h = polyhedron_wall(&dod, &back, &floor()).unwrap().geometry();
    assert!((h.point - centre).xy().dot(&offset.xy()) < 0.0);
}

#[test]
fn sphere_on_face_edge_vertex_and_inside() {
    let c = cube();
    let pa = at(0.0, 0.0, 0.0);
    let (r, d) = (0.3, 1e-3);
    let centre = Vector3::new(0.5 + r - d, 0.1, 0.2);
    let m = polyhedron_sphere(&c, &pa, &centre, r).unwrap();
    assert_contact(&m, -Vector3::x(), d, Vector3::new(0.5 - d / 2.0, 0.1, 0.2));
    // An edge's middle and a vertex, approached along their outward diagonals.
    for (corner, u) in [
        (
            Vector3::new(0.5, 0.5, 0.0),
            Vector3::new(1.0, 1.0, 0.0).normalize(),
        ),
        (Vector3::repeat(0.5), Vector3::repeat(1.0).normalize()),
    ] {
        let m = polyhedron_sphere(&c, &pa, &(corner + u * (r - d)), r).unwrap();
        assert_contact(&m, -u, d, corner - u * (d / 2.0));
    }
    // Centre inside, 0.1 below the +x face.
    let m = polyhedron_sphere(&c, &pa, &Vector3::new(0.4, 0.0, 0.0), 0.2).unwrap();
    assert_contact(&m, -Vector3::x(), 0.3, Vector3::new(0.35, 0.0, 0.0));
    // Centre exactly on the surface: no NaN.
    let m = polyhedron_sphere(&c, &pa, &Vector3::new(0.5, 0.1, 0.0), 0.2).unwrap();
    assert_contact(&m, -Vector3::x(), 0.2, Vector3::new(0.4, 0.1, 0.0));
    // Apart.
    assert!(polyhedron_sphere(&c, &pa, &Vector3::new(0.5 + r + 1e-9, 0.0, 0.0), r).is_none());
    let u = Vector3::repeat(1.0).normalize();
    assert!(polyhedron_sphere(&c, &pa, &(Vector3::repeat(0.5) + u * (r + 1e-9)), r).is_none());
}

fn square(half: f64, z: f64) -> Vec<Vector3<f64>> {
    vec![
        Vector3::new(-half, -half, z),
        Vector3::new(half, -half, z),
        Vector3::new(half, half, z),
        Vector3::new(-half, half, z),
    ]
}

#[test]
fn cube_on_polygon_walls() {
    let c = cube();
    let d = 1e-3;
    let pose = at(0.2, -0.1, 0.5 - d);
    let below = Vector3::new(0.2, -0.1, -d / 2.0);
    let big = WallElement::polygon(square(2.0, 0.0)).unwrap();
    let m = polyhedron_wall(&c, &pose, &big).unwrap();
    assert_contact(&m, Vector3::z(), d, below);
    // The same square wound the other way: touched from its back.
    let mut reversed = square(2.0, 0.0);
    reversed.reverse();
    let back = WallElement::polygon(reversed).unwrap();
    let m = polyhedron_wall(&c, &pose, &back).unwrap();
    assert_contact(&m, Vector3::z(), d, below);
    // From below.
    let under = at(0.2, -0.1, -0.5 + d);
    let m = polyhedron_wall(&c, &under, &big).unwrap();
    assert_contact(&m, -Vector3::z(), d, Vector3::new(0.2, -0.1, d / 2.0));
    // A strip under one edge: x in [0.6, 0.9] against the cube's [-0.3, 0.7].
    let strip = WallElement::polygon(vec![
        Vector3::new(0.6, -2.0, 0.0),
        Vector3::new(0.9, -2.0, 0.0),
        Vector3::new(0.9, 2.0, 0.0),
        Vector3::new(0.6, 2.0, 0.0),
    ])
    .unwrap();
    let m = polyhedron_wall(&c, &pose, &strip).unwrap();
    assert_contact(&m, Vector3::z(), d, Vector3::new(0.65, -0.1, -d / 2.0));
    // Triangles of one mesh merge into one contact: same normal and
    // overlap, but the point depends on the tessellation, since the
    // diagonal adds clipped points that the whole square has not (the
    // vertex-weighted centroid is not additive over a subdivision).
    let halves = [
        WallElement::polygon(vec![
            Vector3::new(-2.0, -2.0, 0.0),
            Vector3::new(2.0, -2.0, 0.0),
            Vector3::new(2.0, 2.0, 0.0),
        ]),
        WallElement::polygon(vec![
            Vector3::new(-2.0, -2.0, 0.0),
            Vector3::new(2.0, 2.0, 0.0),
            Vector3::new(-2.0, 2.0, 0.0),
        ]),
    ];
    let mut merged: Option<Manifold<f64>> = None;
    for t in halves.iter().flatten() {
        if let Some(m) = polyhedron_wall(&c, &pose, t) {
            match &mut merged {
                Some(all) => all.merge(&m),
                None => merged = Some(m),
            }
        }
    }
    let g = merged.unwrap().geometry();
    assert_relative_eq!(g.normal, Vector3::z(), epsilon = 1e-12);
    assert_relative_eq!(g.overlap, d, epsilon = 1e-12);
    assert_relative_eq!(g.point.z, -d / 2.0, epsilon = 1e-12);
    assert!((g.point - below).xy().abs().max() < 0.5);
    // Apart.
    assert!(polyhedron_wall(&c, &at(0.0, 0.0, 0.5 + 1e-9), &big).is_none());
    assert!(polyhedron_wall(&c, &at(0.0, 0.0, 0.4), &strip).is_none());
}

#[test]
fn cube_edge_on_a_strip_edge() {
    // A cube standing on an edge (along y) across a strip's edge (along x).
    let c = cube();
    let d = 1e-3;
    let pose = turned(
        Vector3::new(0.0, 0.0, SQRT_2 / 2.0 - d),
        Vector3::y(),
        FRAC_PI_4,
    );
    let strip = WallElement::polygon(vec![
        Vector3::new(-2.0, 0.0, 0.0),
        Vector3::new(2.0, 0.0, 0.0),
        Vector3::new(2.0, 3.0, 0.0),
        Vector3::new(-2.0, 3.0, 0.0),
    ])
    .unwrap();
    let m = polyhedron_wall(&c, &pose, &strip).unwrap();
    // Face axis +z (depth d) and the edge-edge axis (also z) tie: the
    // face wins, and the contact is the part of the edge over the strip.
    let g = m.geometry();
    assert_relative_eq!(g.normal, Vector3::z(), epsilon = 1e-12);
    assert_relative_eq!(g.overlap, d, epsilon = 1e-12);
    // The patch: the sliver of the incident face below the strip (width of
    // order d along x), from y = 0 to 0.5: its centroid within d of the edge's middle.
    assert!(
        (g.point - Vector3::new(0.0, 0.25, -d / 2.0)).norm() < d,
        "{}",
        g.point
    );
}

#[test]
fn apart_means_no_contact() {
    let c = cube();
    let o = at(0.0, 0.0, 0.0);
    assert!(polyhedron_polyhedron(&c, &o, &c, &at(1.0 + 1e-9, 0.0, 0.0)).is_none());
    assert!(polyhedron_polyhedron(&c, &o, &c, &at(1.0, 1.0, 1.0 + 1e-9)).is_none());
    // Edges crossing with a gap.
    let pa = turned(Vector3::zeros(), Vector3::z(), FRAC_PI_4);
    let pb = turned(
        Vector3::new(SQRT_2 + 1e-9, 0.0, 0.0),
        Vector3::y(),
        FRAC_PI_4,
    );
    assert!(polyhedron_polyhedron(&c, &pa, &c, &pb).is_none());
    // Far.
    assert!(polyhedron_polyhedron(&c, &o, &c, &at(5.0, 0.0, 0.0)).is_none());
}

#[test]
fn swapped_order_mirrors_the_contact() {
    let dod = dodecahedron();
    let mut seed = 12345u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut found = 0;
    for _ in 0..400 {
        let mut q = || {
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                next() - 0.5,
                next() - 0.5,
                next() - 0.5,
                next() - 0.5,
            ))
        };
        let (qa, qb) = (q(), q());
        let dir = Vector3::new(next() - 0.5, next() - 0.5, next() - 0.5).normalize();
        let dist = 1.5 + 0.3 * next();
        let pa = Pose::new(Vector3::zeros(), &qa);
        let pb = Pose::new(dir * dist, &qb);
        let ab = polyhedron_polyhedron(&dod, &pa, &dod, &pb);
        let ba = polyhedron_polyhedron(&dod, &pb, &dod, &pa);
        assert_eq!(ab.is_some(), ba.is_some());
        if let (Some(ab), Some(ba)) = (ab, ba) {
            found += 1;
            let (g, h) = (ab.geometry(), ba.geometry());
            assert_relative_eq!(g.normal, -h.normal, epsilon = 1e-9);
            assert_relative_eq!(g.overlap, h.overlap, epsilon = 1e-12);
            assert_relative_eq!(g.point, h.point, epsilon = 1e-9);
        }
    }
    assert!(found > 50, "only {found} contacts");
}

#[test]
fn f32_agrees_with_f64() {
    let dod = dodecahedron();
    let dod32: ConvexPolyhedron<f32> = dod.cast();
    let cast_pose = |p: &Pose<f64>| Pose::<f32> {
        position: p.position.cast(),
        rotation: p.rotation.cast(),
    };
    let mut found = 0;
    for i in 0..200 {
        let t = i as f64;
        let qa = UnitQuaternion::from_euler_angles(0.3 * t, 1.1 * t, 0.7 * t);
        let qb = UnitQuaternion::from_euler_angles(1.3 * t, 0.2 * t, 2.1 * t);
        let dir = Vector3::new((0.37 * t).sin(), (0.91 * t).cos(), (1.7 * t).sin()).normalize();
        let pa = Pose::new(Vector3::new(0.1, 0.2, 0.3), &qa);
        let pb = Pose::new(pa.position + dir * (1.55 + 0.2 * (0.13 * t).sin()), &qb);
        let (Some(m64), Some(m32)) = (
            polyhedron_polyhedron(&dod, &pa, &dod, &pb),
            polyhedron_polyhedron(&dod32, &cast_pose(&pa), &dod32, &cast_pose(&pb)),
        ) else {
            continue;
        };
        let (g, h) = (m64.geometry(), m32.geometry());
        // Skip the rare pose that sits on a tie between two axes.
        if (g.normal - h.normal.cast::<f64>()).norm() > 1e-3 {
            continue;
        }
        found += 1;
        assert!((g.normal - h.normal.cast::<f64>()).norm() < 1e-5);
        assert!((g.overlap - h.overlap as f64).abs() < 1e-5);
        assert!((g.point - h.point.cast::<f64>()).norm() < 1e-4);
    }
    assert!(found > 20, "only {found} contacts");
    // Walls and spheres.
    let pose = face_down(&dod, Vector3::new(0.0, 0.0, dod.faces[0].offset - 1e-3));
    let g = polyhedron_wall(&dod, &pose, &floor()).unwrap().geometry();
    let floor32 = WallElement::Plane {
        point: Vector3::<f32>::zeros(),
        normal: Vector3::z(),
    };
    let h = polyhedron_wall(&dod32, &cast_pose(&pose), &floor32)
        .unwrap()
        .geometry();
    assert!((g.point - h.point.cast::<f64>()).norm() < 1e-5);
    assert!((g.overlap - h.overlap as f64).abs() < 1e-5);
    let centre = Vector3::new(0.3, 0.9, 0.4);
    let g = polyhedron_sphere(&dod, &pose, &centre, 0.5)
        .unwrap()
        .geometry();
    let h = polyhedron_sphere(&dod32, &cast_pose(&pose), &centre.cast(), 0.5f32)
        .unwrap()
        .geometry();
    assert!((g.point - h.point.cast::<f64>()).norm() < 1e-5);
    assert!((g.normal - h.normal.cast::<f64>()).norm() < 1e-5);
}
