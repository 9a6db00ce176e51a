//! Sphere-wall contact geometry: planes, convex planar polygons and triangles
//! (the elements of a triangle mesh). Generic over the real type so the f32
//! path computes what the GPU will.

use crate::physics::contact_law::ContactGeometry;
use crate::real::Real;
use nalgebra::Vector3;

/// Which part of a polygon is closest to a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Region {
    Face,
    Edge(u32),
    Vertex(u32),
}

/// One flat piece of wall that a sphere can touch.
#[derive(Clone, Debug, PartialEq)]
pub enum WallElement<R: Real> {
    /// A half-space: particles live on the side the normal points to.
    Plane {
        point: Vector3<R>,
        normal: Vector3<R>,
    },
    /// A convex planar polygon (a triangle of a mesh is one with 3 vertices),
    /// touched from either side.
    Polygon {
        vertices: Vec<Vector3<R>>,
        normal: Vector3<R>,
    },
}

impl<R: Real> WallElement<R> {
    /// Builds a polygon element; the normal follows the vertex order
    /// (right-hand rule). `None` when the vertices span no area.
    pub fn polygon(vertices: Vec<Vector3<R>>) -> Option<Self> {
        let normal = polygon_normal(&vertices)?;
        Some(WallElement::Polygon { vertices, normal })
    }

    /// Closest point of the element to `p`, and the region it lies in.
    pub fn closest_point(&self, p: &Vector3<R>) -> (Vector3<R>, Region) {
        match self {
            WallElement::Plane { point, normal } => {
                (p - normal * (p - point).dot(normal), Region::Face)
            }
            WallElement::Polygon { vertices, normal } => {
                closest_point_on_polygon(p, vertices, normal)
            }
        }
    }

    /// Contact of a sphere (centre `p`, radius `r`) with this element.
    pub fn contact(&self, p: &Vector3<R>, r: R) -> Option<(ContactGeometry<R>, Region)> {
        match self {
            WallElement::Plane { point, normal } => {
                let s = (p - point).dot(normal);
                if s >= r {
                    return None;
                }
                let overlap = r - s;
                let geo = ContactGeometry {
                    normal: *normal,
                    overlap,
                    point: p - normal * (r - overlap * R::of(0.5)),
                    patch_area: R::zero(),
                };
                Some((geo, Region::Face))
            }
            WallElement::Polygon { vertices, normal } => {
                let (q, region) = closest_point_on_polygon(p, vertices, normal);
                let v = p - q;
                let dist2 = v.norm_squared();
                if dist2 >= r * r {
                    return None;
                }
                let dist = dist2.sqrt();
                // A centre exactly on the polygon has no direction to go: use the face normal.
                let n = if dist > R::zero() { v / dist } else { *normal };
                let overlap = r - dist;
                let geo = ContactGeometry {
                    normal: n,
                    overlap,
                    point: p - n * (r - overlap * R::of(0.5)),
                    patch_area: R::zero(),
                };
                Some((geo, region))
            }
        }
    }

    /// Smallest distance from `p` to the element (negative behind a plane).
    pub fn distance(&self, p: &Vector3<R>) -> R {
        match self {
            WallElement::Plane { point, normal } => (p - point).dot(normal),
            WallElement::Polygon { .. } => (p - self.closest_point(p).0).norm(),
        }
    }
}

/// Unit normal of a planar polygon by Newell's method; `None` if degenerate.
pub fn polygon_normal<R: Real>(vertices: &[Vector3<R>]) -> Option<Vector3<R>> {
    if vertices.len() < 3 {
        return None;
    }
    let mut n = Vector3::zeros();
    for (i, a) in vertices.iter().enumerate() {
        let b = &vertices[(i + 1) % vertices.len()];
        n += a.cross(b);
    }
    let len = n.norm();
    let scale = vertices
        .iter()
        .map(|v| (v - vertices[0]).norm())
        .fold(R::zero(), |a, b| a.max(b));
    if len <= R::of(1e-12) * scale * scale || len == R::zero() {
        None
    } else {
        Some(n / len)
    }
}

/// Closest point on a convex planar polygon (vertices in order, normal by the
/// right-hand rule). Inside the outline it is the projection onto the plane;
/// outside, the closest point of the nearest edge.
pub fn closest_point_on_polygon<R: Real>(
    p: &Vector3<R>,
    vertices: &[Vector3<R>],
    normal: &Vector3<R>,
) -> (Vector3<R>, Region) {
    let count = vertices.len();
    let mut inside = true;
    for i in 0..count {
        let a = &vertices[i];
        let b = &vertices[(i + 1) % count];
        // Outward edge normal in the polygon's plane.
        let out = (b - a).cross(normal);
        if (p - a).dot(&out) > R::zero() {
            inside = false;
            break;
        }
    }
    if inside {
        return (p - normal * (p - vertices[0]).dot(normal), Region::Face);
    }
    let mut best = (vertices[0], Region::Vertex(0));
    let mut best_d2 = R::max_value().unwrap();
    for i in 0..count {
        let a = &vertices[i];
        let b = &vertices[(i + 1) % count];
        let ab = b - a;
        let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(R::zero(), R::one());
        let (q, region) = if t <= R::zero() {
            (*a, Region::Vertex(i as u32))
        } else if t >= R::one() {
            (*b, Region::Vertex(((i + 1) % count) as u32))
        } else {
            (a + ab * t, Region::Edge(i as u32))
        };
        let d2 = (p - q).norm_squared();
        if d2 < best_d2 {
            best_d2 = d2;
            best = (q, region);
        }
    }
    best
}

/// Whether `q` lies on the polygon (within `tol` of its outline), for
/// de-duplicating mesh contacts that two triangles share.
pub fn point_on_polygon<R: Real>(
    q: &Vector3<R>,
    vertices: &[Vector3<R>],
    normal: &Vector3<R>,
    tol: R,
) -> bool {
    let (c, _) = closest_point_on_polygon(q, vertices, normal);
    (q - c).norm_squared() <= tol * tol
}

/// Where a wall element's local frame sits: the mean of its vertices (a
/// polygon) or its point (a plane). Its geometry is held relative to this, and
/// a particle's position relative to it is taken as a difference of
/// positions, so a contact is resolved at the spacing of the particle's
/// distance from it (at most the element's size), not of |x|.
pub fn element_origin(element: &WallElement<f64>) -> [f64; 3] {
    match element {
        WallElement::Plane { point, .. } => (*point).into(),
        WallElement::Polygon { vertices, .. } => {
            let sum: Vector3<f64> = vertices.iter().sum();
            (sum / vertices.len().max(1) as f64).into()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn square() -> WallElement<f64> {
        WallElement::polygon(vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(1.0, 1.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ])
        .unwrap()
    }

    #[test]
    fn face_edge_and_vertex_regions() {
        let s = square();
        let (q, r) = s.closest_point(&Vector3::new(0.5, 0.5, 0.3));
        assert_eq!(r, Region::Face);
        assert_relative_eq!(q, Vector3::new(0.5, 0.5, 0.0));
        let (q, r) = s.closest_point(&Vector3::new(0.5, -0.2, 0.1));
        assert_eq!(r, Region::Edge(0));
        assert_relative_eq!(q, Vector3::new(0.5, 0.0, 0.0));
        let (q, r) = s.closest_point(&Vector3::new(1.5, 1.5, 0.1));
        assert_eq!(r, Region::Vertex(2));
        assert_relative_eq!(q, Vector3::new(1.0, 1.0, 0.0));
    }

    #[test]
    fn sphere_on_an_edge_is_pushed_away_from_the_edge() {
        let s = square();
        let p = Vector3::new(0.5, -0.3, 0.4); // 0.5 from the edge y = 0, z = 0
        let (g, region) = s.contact(&p, 0.6).unwrap();
        assert_eq!(region, Region::Edge(0));
        assert_relative_eq!(g.overlap, 0.1, epsilon = 1e-12);
        assert_relative_eq!(g.normal, Vector3::new(0.0, -0.6, 0.8), epsilon = 1e-12);
        assert!(s.contact(&p, 0.5).is_none());
    }

    #[test]
    fn polygons_are_touched_from_both_sides_and_planes_from_one() {
        let s = square();
        let (g, _) = s.contact(&Vector3::new(0.5, 0.5, -0.1), 0.2).unwrap();
        assert_relative_eq!(g.normal, -Vector3::z());
        let plane = WallElement::Plane {
            point: Vector3::zeros(),
            normal: Vector3::z(),
        };
        let (g, _) = plane.contact(&Vector3::new(3.0, 0.0, -0.1), 0.2).unwrap();
        assert_relative_eq!(g.overlap, 0.3, epsilon = 1e-12);
        assert_relative_eq!(g.normal, Vector3::z());
    }

    #[test]
    fn degenerate_polygons_are_refused() {
        let line = vec![Vector3::zeros(), Vector3::x(), Vector3::x() * 2.0];
        assert!(WallElement::<f64>::polygon(line).is_none());
    }
}
