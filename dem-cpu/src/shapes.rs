//! The polyhedral shapes of a scene in the backend's real type, and the
//! dispatch of a contact to the fast rule or to parry3d (the scene chooses).
//! Spheres are not in this table: a scene of spheres never touches it.

use dem_core::error::SceneError;
use dem_core::geometry::WallElement;
use dem_core::parry_bridge::{
    exact_polyhedron_polyhedron, exact_polyhedron_sphere, exact_polyhedron_wall, ExactShape,
};
use dem_core::polyhedron::ConvexPolyhedron;
use dem_core::polyhedron_contact::{
    polyhedron_polyhedron, polyhedron_sphere, polyhedron_wall, Manifold, Pose,
};
use dem_core::real::{vec_of, vec_to_f64, Real};
use dem_core::scene::PolyhedronContact;
use dem_core::shape::ParticleShape;
use nalgebra::{UnitQuaternion, Vector3};

/// A particle's `poly` index when it is a sphere.
pub const SPHERE: u16 = u16::MAX;

/// One polyhedral shape.
pub struct Polyhedron<R: Real> {
    pub geometry: ConvexPolyhedron<R>,
    /// Principal moments per unit mass when they differ (None: isotropic, the
    /// spin is integrated as a sphere's, as for every platonic solid).
    pub anisotropic: Option<Vector3<R>>,
    /// parry3d's form of the shape, when the scene asks for the exact rule.
    exact: Option<ExactShape>,
}

/// The polyhedra of a scene, and the model's shape index of each.
pub struct Shapes<R: Real> {
    pub polyhedra: Vec<Polyhedron<R>>,
    /// For each model shape, its index here or `SPHERE`.
    pub poly_of_shape: Vec<u16>,
}

impl<R: Real> Shapes<R> {
    pub fn new(shapes: &[ParticleShape], rule: PolyhedronContact) -> Result<Self, SceneError> {
        let mut out = Shapes {
            polyhedra: Vec::new(),
            poly_of_shape: Vec::new(),
        };
        for (k, s) in shapes.iter().enumerate() {
            match s.polyhedron() {
                None => out.poly_of_shape.push(SPHERE),
                Some(p) => {
                    let isotropic = p.is_isotropic();
                    let exact = match rule {
                        PolyhedronContact::SeparatingAxis => None,
                        PolyhedronContact::Exact => {
                            Some(ExactShape::new(&p.geometry).ok_or_else(|| {
                                SceneError::new(
                                    format!("particle shape {k}"),
                                    "parry3d does not accept it as a convex polyhedron",
                                    "use contact: (polyhedra: SeparatingAxis), or a simpler hull",
                                )
                            })?)
                        }
                    };
                    if out.polyhedra.len() >= SPHERE as usize {
                        return Err(SceneError::new(
                            "particles",
                            format!("more than {} distinct polyhedral shapes", SPHERE),
                            "use fewer distinct shapes",
                        ));
                    }
                    out.poly_of_shape.push(out.polyhedra.len() as u16);
                    out.polyhedra.push(Polyhedron {
                        geometry: p.geometry.cast(),
                        anisotropic: (!isotropic).then(|| vec_of(p.inertia_per_mass.into())),
                        exact,
                    });
                }
            }
        }
        Ok(out)
    }

    /// Contact of polyhedron `a` with polyhedron `b`; normal from b to a.
    #[inline]
    pub fn polyhedron_polyhedron(
        &self,
        a: u16,
        pa: (&Vector3<R>, &UnitQuaternion<R>),
        b: u16,
        pb: (&Vector3<R>, &UnitQuaternion<R>),
    ) -> Option<Manifold<R>> {
        let (sa, sb) = (&self.polyhedra[a as usize], &self.polyhedra[b as usize]);
        match (&sa.exact, &sb.exact) {
            (Some(ea), Some(eb)) => {
                exact_polyhedron_polyhedron(ea, &pose64(pa), eb, &pose64(pb)).map(cast_manifold)
            }
            _ => polyhedron_polyhedron(
                &sa.geometry,
                &Pose::new(*pa.0, pa.1),
                &sb.geometry,
                &Pose::new(*pb.0, pb.1),
            ),
        }
    }

    /// Contact of polyhedron `a` with a sphere; normal from the sphere to a.
    #[inline]
    pub fn polyhedron_sphere(
        &self,
        a: u16,
        pa: (&Vector3<R>, &UnitQuaternion<R>),
        centre: &Vector3<R>,
        radius: R,
    ) -> Option<Manifold<R>> {
        let sa = &self.polyhedra[a as usize];
        match &sa.exact {
            Some(ea) => exact_polyhedron_sphere(
                ea,
                &pose64(pa),
                &Vector3::from(vec_to_f64(centre)),
                radius.to_f64(),
            )
            .map(cast_manifold),
            None => polyhedron_sphere(&sa.geometry, &Pose::new(*pa.0, pa.1), centre, radius),
        }
    }

    /// Contact of polyhedron `a` with a wall element; normal from the wall to a.
    #[inline]
    pub fn polyhedron_wall(
        &self,
        a: u16,
        pa: (&Vector3<R>, &UnitQuaternion<R>),
        wall: &WallElement<R>,
    ) -> Option<Manifold<R>> {
        let sa = &self.polyhedra[a as usize];
        match &sa.exact {
            Some(ea) => exact_polyhedron_wall(ea, &pose64(pa), &wall64(wall)).map(cast_manifold),
            None => polyhedron_wall(&sa.geometry, &Pose::new(*pa.0, pa.1), wall),
        }
    }
}

fn pose64<R: Real>(p: (&Vector3<R>, &UnitQuaternion<R>)) -> Pose<f64> {
    let q = p.1.quaternion();
    let q = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
        q.w.to_f64(),
        q.i.to_f64(),
        q.j.to_f64(),
        q.k.to_f64(),
    ));
    Pose::new(Vector3::from(vec_to_f64(p.0)), &q)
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
