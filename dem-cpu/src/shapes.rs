//! The polyhedral shapes of a scene in the backend's real type, with parry3d's
//! form of each when the scene asks for the exact rule; a particle's shape as
//! the narrow phase (dem-core) takes it. Spheres are not in this table: a
//! scene of spheres never touches it.

use dem_core::error::SceneError;
use dem_core::physics::narrow_phase::Solid;
use dem_core::physics::polyhedron::ConvexPolyhedron;
use dem_core::physics::polyhedron_contact::exact::ExactShape;
use dem_core::physics::shape::ParticleShape;
use dem_core::real::{vec_of, Real};
use dem_core::scene::PolyhedronContact;
use nalgebra::Vector3;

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

    /// The narrow phase's shape of a particle of shape index `poly`
    /// ([`SPHERE`] or an index into `polyhedra`) and bounding radius `radius`.
    #[inline(always)]
    pub fn solid(&self, poly: u16, radius: R) -> Solid<'_, R> {
        if poly == SPHERE {
            return Solid::Sphere { radius };
        }
        let poly = &self.polyhedra[poly as usize];
        Solid::Polyhedron {
            geometry: &poly.geometry,
            exact: poly.exact.as_ref(),
        }
    }
}
