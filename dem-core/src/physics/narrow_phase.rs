//! The narrow phase: the one entry that finds the contact of two bodies, or of
//! a body and a wall element, whatever their shapes. It picks the rule for the
//! pair (sphere-sphere, the polyhedron rule, or parry3d's exact reference
//! when the scene asks for it); the model's start check, the CPU backend's
//! force stage and the tolerances of `compare` all call it.

use crate::physics::contact_law::{sphere_sphere, ContactGeometry};
use crate::physics::geometry::WallElement;
use crate::physics::polyhedron::ConvexPolyhedron;
use crate::physics::polyhedron_contact::exact::{
    exact_polyhedron_polyhedron, exact_polyhedron_sphere, exact_polyhedron_wall, ExactShape,
};
use crate::physics::polyhedron_contact::{
    polyhedron_polyhedron_hinted, polyhedron_sphere, polyhedron_wall, Manifold, Pose, SatHint,
};
use crate::real::{vec_of, vec_to_f64, Real};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// A body's shape as the narrow phase sees it.
#[derive(Clone, Copy)]
pub enum Solid<'a, R: Real> {
    Sphere {
        radius: R,
    },
    /// `exact`: parry3d's form of the shape, when the scene asks for the exact rule.
    Polyhedron {
        geometry: &'a ConvexPolyhedron<R>,
        exact: Option<&'a ExactShape>,
    },
}

/// Where a body is: its centre and orientation.
pub type Placed<'a, R> = (&'a Vector3<R>, &'a UnitQuaternion<R>);

impl<R: Real> Solid<'_, R> {
    /// Radius of the smallest sphere about the centre that holds the body.
    pub fn bounding_radius(&self) -> R {
        match self {
            Solid::Sphere { radius } => *radius,
            Solid::Polyhedron { geometry, .. } => geometry.bounding_radius,
        }
    }
}

/// The contact of body `a` with body `b`, if they touch: normal from b to a.
/// Pairs with a polyhedron are tested on their bounding spheres first (most
/// listed pairs of polyhedra do not touch).
pub fn contact<R: Real>(
    a: Solid<R>,
    at_a: Placed<R>,
    b: Solid<R>,
    at_b: Placed<R>,
) -> Option<Manifold<R>> {
    contact_hinted(a, at_a, b, at_b, &mut SatHint::None)
}

/// [`contact`] for a caller that keeps each pair's [`SatHint`] from one step
/// to the next: two polyhedra under the separating-axis rule read it and
/// leave this step's (`polyhedron_polyhedron_hinted`); every other pair
/// leaves it alone. The contact is bitwise that of [`contact`].
pub fn contact_hinted<R: Real>(
    a: Solid<R>,
    at_a: Placed<R>,
    b: Solid<R>,
    at_b: Placed<R>,
    hint: &mut SatHint,
) -> Option<Manifold<R>> {
    if let (Solid::Sphere { radius: ra }, Solid::Sphere { radius: rb }) = (a, b) {
        return sphere_sphere(at_a.0, ra, at_b.0, rb).map(|g| point_manifold(&g));
    }
    let reach = a.bounding_radius() + b.bounding_radius();
    if (at_a.0 - at_b.0).norm_squared() >= reach * reach {
        return None;
    }
    match (a, b) {
        (
            Solid::Polyhedron {
                geometry: ga,
                exact: ea,
            },
            Solid::Polyhedron {
                geometry: gb,
                exact: eb,
            },
        ) => match (ea, eb) {
            (Some(ea), Some(eb)) => {
                exact_polyhedron_polyhedron(ea, &pose64(at_a), eb, &pose64(at_b)).map(cast_manifold)
            }
            _ => {
                let (m, next) =
                    polyhedron_polyhedron_hinted(ga, &pose(at_a), gb, &pose(at_b), *hint);
                *hint = next;
                m
            }
        },
        (Solid::Polyhedron { geometry, exact }, Solid::Sphere { radius }) => {
            polyhedron_sphere_by(geometry, exact, at_a, at_b.0, radius)
        }
        (Solid::Sphere { radius }, Solid::Polyhedron { geometry, exact }) => {
            // The rule gives the normal from the sphere (a) to the polyhedron (b): flip it.
            let mut m = polyhedron_sphere_by(geometry, exact, at_b, at_a.0, radius)?;
            m.normal = -m.normal;
            Some(m)
        }
        (Solid::Sphere { .. }, Solid::Sphere { .. }) => unreachable!("handled above"),
    }
}

/// The contact of body `a` with one wall element, if they touch: normal from
/// the wall to a. A sphere's contacts with the several elements of one mesh
/// are reduced to distinct ones by the caller (dem-cpu walls.rs), a
/// polyhedron's merged where their normals are parallel.
pub fn wall_contact<R: Real>(
    a: Solid<R>,
    at_a: Placed<R>,
    wall: &WallElement<R>,
) -> Option<Manifold<R>> {
    match a {
        Solid::Sphere { radius } => wall
            .contact(at_a.0, radius)
            .map(|(g, _)| point_manifold(&g)),
        Solid::Polyhedron {
            exact: Some(exact), ..
        } => exact_polyhedron_wall(exact, &pose64(at_a), &wall64(wall)).map(cast_manifold),
        Solid::Polyhedron { geometry, .. } => polyhedron_wall(geometry, &pose(at_a), wall),
    }
}

fn polyhedron_sphere_by<R: Real>(
    geometry: &ConvexPolyhedron<R>,
    exact: Option<&ExactShape>,
    at: Placed<R>,
    centre: &Vector3<R>,
    radius: R,
) -> Option<Manifold<R>> {
    match exact {
        Some(e) => exact_polyhedron_sphere(
            e,
            &pose64(at),
            &Vector3::from(vec_to_f64(centre)),
            radius.to_f64(),
        )
        .map(cast_manifold),
        None => polyhedron_sphere(geometry, &pose(at), centre, radius),
    }
}

/// A point contact as a manifold of one point: its geometry is the same
/// numbers (the point divided by a weight of one).
fn point_manifold<R: Real>(g: &ContactGeometry<R>) -> Manifold<R> {
    Manifold {
        normal: g.normal,
        overlap: g.overlap,
        weighted_sum: g.point,
        weight: R::one(),
        patch_moment: Vector3::zeros(),
        patch_weight: R::zero(),
        patch_area: g.patch_area,
    }
}

fn pose<R: Real>(at: Placed<R>) -> Pose<R> {
    Pose::new(*at.0, at.1)
}

fn pose64<R: Real>(at: Placed<R>) -> Pose<f64> {
    let q = at.1.quaternion();
    let q = UnitQuaternion::new_normalize(Quaternion::new(
        q.w.to_f64(),
        q.i.to_f64(),
        q.j.to_f64(),
        q.k.to_f64(),
    ));
    Pose::new(Vector3::from(vec_to_f64(at.0)), &q)
}

fn wall64<R: Real>(w: &WallElement<R>) -> WallElement<f64> {
    let v = |x: &Vector3<R>| Vector3::from(vec_to_f64(x));
    match w {
        WallElement::Plane { point, normal } => WallElement::Plane {
            point: v(point),
            normal: v(normal),
        },
        WallElement::Polygon { vertices, normal } => WallElement::Polygon {
            vertices: vertices.iter().map(v).collect(),
            normal: v(normal),
        },
    }
}

fn cast_manifold<R: Real>(m: Manifold<f64>) -> Manifold<R> {
    Manifold {
        normal: vec_of(m.normal.into()),
        overlap: R::of(m.overlap),
        weighted_sum: vec_of(m.weighted_sum.into()),
        weight: R::of(m.weight),
        patch_moment: vec_of(m.patch_moment.into()),
        patch_weight: R::of(m.patch_weight),
        patch_area: R::of(m.patch_area),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::polyhedron::{PlatonicSolid, PolyhedronShape};

    fn at(x: f64) -> (Vector3<f64>, UnitQuaternion<f64>) {
        (Vector3::new(x, 0.0, 0.0), UnitQuaternion::identity())
    }

    #[test]
    fn spheres_meet_along_the_line_of_centres() {
        // Radii 1 and 2, centres 2.5 apart: overlap 0.5, normal +x from b to a,
        // point halfway through the overlap, 0.75 from a's centre.
        let (pa, qa) = at(2.5);
        let (pb, qb) = at(0.0);
        let m = contact(
            Solid::Sphere { radius: 1.0 },
            (&pa, &qa),
            Solid::Sphere { radius: 2.0 },
            (&pb, &qb),
        )
        .unwrap();
        let g = m.geometry();
        assert_eq!(g.overlap, 0.5);
        assert_eq!(g.normal, Vector3::x());
        assert_eq!(g.point, Vector3::new(1.75, 0.0, 0.0));
    }

    #[test]
    fn a_cube_and_a_sphere_in_either_order_give_opposite_normals() {
        // A unit cube (half-width 0.5) at the origin, a sphere of radius 0.25 at x = 0.7:
        // 0.05 deep into the +x face.
        let cube = PolyhedronShape::platonic(PlatonicSolid::Cube, 3f64.sqrt() / 2.0).unwrap();
        let poly = Solid::Polyhedron {
            geometry: &cube.geometry,
            exact: None,
        };
        let ball = Solid::Sphere { radius: 0.25 };
        let (pc, qc) = at(0.0);
        let (ps, qs) = at(0.7);
        let cube_first = contact(poly, (&pc, &qc), ball, (&ps, &qs)).unwrap();
        let ball_first = contact(ball, (&ps, &qs), poly, (&pc, &qc)).unwrap();
        assert!(
            (cube_first.overlap - 0.05).abs() < 1e-12,
            "{}",
            cube_first.overlap
        );
        assert_eq!(cube_first.overlap, ball_first.overlap);
        assert_eq!(cube_first.normal, -ball_first.normal);
        assert!((ball_first.normal - Vector3::x()).norm() < 1e-12);
        // Beyond the bounding spheres: no contact.
        let (far, _) = at(0.87 + 0.25 + 1e-9);
        assert!(contact(poly, (&pc, &qc), ball, (&far, &qs)).is_none());
    }

    #[test]
    fn a_sphere_on_a_plane() {
        let floor = WallElement::Plane {
            point: Vector3::zeros(),
            normal: Vector3::z(),
        };
        let p = Vector3::new(0.0, 0.0, 0.9);
        let q = UnitQuaternion::identity();
        let m = wall_contact::<f64>(Solid::Sphere { radius: 1.0 }, (&p, &q), &floor).unwrap();
        assert!((m.overlap - 0.1).abs() < 1e-15);
        assert_eq!(m.normal, Vector3::z());
    }
}
