//! The scene's walls as elements in the backend's real type, and the rule
//! that turns a particle's touches of one mesh into contacts: a sphere
//! resting where two triangles meet touches both along their shared edge,
//! but must feel one contact (docs/PHYSICS.md, "Walls").

use dem_core::contact_law::ContactGeometry;
use dem_core::geometry::{point_on_polygon, Region, WallElement};
use dem_core::model::ModelWall;
use dem_core::real::{vec_of, Real};
use nalgebra::Vector3;

#[derive(Clone, Debug)]
pub struct Walls<R: Real> {
    pub elements: Vec<WallElement<R>>,
    /// The wall each element belongs to.
    pub wall_of: Vec<u32>,
    pub removed_at: Vec<Option<f64>>,
}

/// A touch of a wall element by a particle.
#[derive(Clone, Copy, Debug)]
pub struct WallTouch<R: Real> {
    pub element: u32,
    pub geo: ContactGeometry<R>,
    pub region: Region,
}

impl<R: Real> Walls<R> {
    pub fn new(walls: &[ModelWall]) -> Self {
        let mut out = Walls {
            elements: Vec::new(),
            wall_of: Vec::new(),
            removed_at: Vec::new(),
        };
        for (w, wall) in walls.iter().enumerate() {
            out.removed_at.push(wall.removed_at);
            for e in &wall.elements {
                out.elements.push(convert(e));
                out.wall_of.push(w as u32);
            }
        }
        out
    }

    /// Elements whose distance from `p` is below `reach`, in element order.
    pub fn near<'a>(&'a self, p: &'a Vector3<R>, reach: R) -> impl Iterator<Item = u32> + 'a {
        self.elements
            .iter()
            .enumerate()
            .filter(move |(_, e)| e.distance(p) < reach)
            .map(|(i, _)| i as u32)
    }

    /// Whether wall `w` is still in place at `time`.
    #[inline(always)]
    pub fn present(&self, w: usize, time: f64) -> bool {
        self.removed_at[w].is_none_or(|t| time < t)
    }

    /// The contacts of a sphere with the listed elements of the walls in place
    /// at `time`. Touches are de-duplicated across all walls (a sphere where two
    /// triangles, or two polygon walls such as a floor and the gate beside it, meet
    /// touches both at the same line but must feel one contact): face touches
    /// count; an edge or vertex touch counts only if its point is not on a
    /// polygon already touched by its face, nor the point of a touch already counted.
    pub fn contacts(
        &self,
        pos: &Vector3<R>,
        radius: R,
        near: &[u32],
        time: f64,
        out: &mut Vec<WallTouch<R>>,
    ) {
        out.clear();
        for &e in near {
            if self.present(self.wall_of[e as usize] as usize, time) {
                if let Some((geo, region)) = self.elements[e as usize].contact(pos, radius) {
                    out.push(WallTouch {
                        element: e,
                        geo,
                        region,
                    });
                }
            }
        }
        if out.len() > 1 {
            let touches: Vec<WallTouch<R>> = std::mem::take(out);
            self.keep_distinct(touches, pos, radius, out);
        }
    }

    /// Appends to `out` the touches that are distinct contacts:
    /// faces first, then edges and vertices. A touch is dropped if its closest
    /// point is that of a touch already kept (two coplanar triangles both
    /// "contain" a centre right over their shared edge), and an edge or vertex
    /// touch also if its point lies on a triangle already touched by its face.
    fn keep_distinct(
        &self,
        mut touches: Vec<WallTouch<R>>,
        pos: &Vector3<R>,
        radius: R,
        out: &mut Vec<WallTouch<R>>,
    ) {
        let first = out.len();
        // Two triangles' closest points on their shared edge differ by rounding of the
        // coordinates: a few epsilon of |position| (f32: 3e-8 m at 0.5 m), or 1e-6 r.
        let scale = pos.norm() + radius;
        let tol = (radius * R::of(1e-6)).max(scale * R::default_epsilon() * R::of(64.0));
        let closest = |t: &WallTouch<R>| t.geo.point + t.geo.normal * (t.geo.overlap * R::of(0.5));
        touches.sort_by_key(|t| !matches!(t.region, Region::Face));
        for t in &touches {
            let q = closest(t);
            let duplicate = out[first..].iter().any(|kept| {
                let same_point = (closest(kept) - q).norm_squared() <= tol * tol;
                let on_touched_face = !matches!(t.region, Region::Face)
                    && matches!(kept.region, Region::Face)
                    && match &self.elements[kept.element as usize] {
                        WallElement::Polygon { vertices, normal } => {
                            point_on_polygon(&q, vertices, normal, tol)
                        }
                        WallElement::Plane { .. } => false,
                    };
                same_point || on_touched_face
            });
            if !duplicate {
                out.push(*t);
            }
        }
    }
}

fn convert<R: Real>(e: &WallElement<f64>) -> WallElement<R> {
    match e {
        WallElement::Plane { point, normal } => WallElement::Plane {
            point: vec_of((*point).into()),
            normal: vec_of((*normal).into()),
        },
        WallElement::Polygon { vertices, normal } => WallElement::Polygon {
            vertices: vertices.iter().map(|v| vec_of((*v).into())).collect(),
            normal: vec_of((*normal).into()),
        },
    }
}
