//! A wall's load by height (`output.wall_loads.pressure`): each of its
//! contacts binned by the height of the particle's centre along `up` (against
//! gravity) into bands of equal height over the wall's extent, the force the
//! wall takes split into its part along the touched element's normal (the
//! pressure) and its tangential part along gravity (the wall's friction
//! carrying the bed: Janssen's shear). A band's area is the wall's area
//! between its heights, so that pressure = normal force / area. The centre
//! stands for the contact: on a vertical wall they share their height, on a
//! wall inclined at beta from the vertical they differ by r sin(beta), less
//! than a band when a band is wider than a particle (docs/OUTPUT.md).

use super::ModelWall;
use crate::error::SceneError;
use crate::physics::geometry::{polygon_normal, WallElement};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The bands of one wall.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bands {
    /// Index into `Model::walls`.
    pub wall: usize,
    /// Unit vector against gravity.
    pub up: [f64; 3],
    /// Height (along `up`) of the lowest band's bottom, m.
    pub bottom: f64,
    /// Height of each band, m.
    pub height: f64,
    /// The wall's area in each band, m^2.
    pub areas: Vec<f64>,
}

/// What one band of the wall takes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BandLoad {
    /// Sum of the force's components along the touched elements' normals
    /// (their magnitudes), N.
    pub normal: f64,
    /// Sum of the force's tangential parts along gravity, N (positive: the
    /// particles drag the wall down).
    pub shear: f64,
    pub contacts: u32,
}

impl Bands {
    /// The bands of `walls[wall]`: `count` of them over its extent along `up`.
    pub fn of(
        walls: &[ModelWall],
        wall: usize,
        count: usize,
        up: Vector3<f64>,
        place: &str,
    ) -> Result<Bands, SceneError> {
        let w = &walls[wall];
        let mut polygons = Vec::new();
        for e in &w.elements {
            match e {
                WallElement::Polygon { vertices, .. } => polygons.push(vertices.clone()),
                WallElement::Plane { .. } => {
                    return Err(SceneError::new(
                        place,
                        format!("{} is an infinite plane: it has no height to band", w.name),
                        "name a Polygon, Mesh or File wall",
                    ))
                }
            }
        }
        if w.motion.is_some() {
            return Err(SceneError::new(
                place,
                format!("{} moves: its bands would move with it", w.name),
                "name a fixed wall",
            ));
        }
        if count == 0 || count > 10_000 {
            return Err(SceneError::new(
                format!("{place}.bands"),
                format!("{count} is not a number of bands from 1 to 10000"),
                "give the number of height bands, e.g. 20",
            ));
        }
        let heights = polygons.iter().flatten().map(|v| v.dot(&up));
        let (lo, hi) = heights.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), h| {
            (a.min(h), b.max(h))
        });
        if hi <= lo || !hi.is_finite() {
            return Err(SceneError::new(
                place,
                format!("{} is level: all of it lies at one height", w.name),
                "name a wall that rises (a silo's side), or use wall_loads.csv for a floor",
            ));
        }
        let height = (hi - lo) / count as f64;
        let mut b = Bands {
            wall,
            up: up.into(),
            bottom: lo,
            height,
            areas: vec![0.0; count],
        };
        for p in &polygons {
            let (a, z) = p
                .iter()
                .map(|v| v.dot(&up))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, z), h| {
                    (a.min(h), z.max(h))
                });
            if z - a <= 1e-12 * (hi - lo) {
                // A level polygon (a floor in the wall) is all in the band of its height.
                let k = b.band_of(a);
                b.areas[k] += area_between(p, &up, f64::NEG_INFINITY, f64::INFINITY);
                continue;
            }
            for k in 0..count {
                let (from, to) = b.span(k);
                b.areas[k] += area_between(p, &up, from, to);
            }
        }
        Ok(b)
    }

    /// The band of a particle centred at height `h`: a centre below the wall's
    /// extent (touching its lowest edge) counts in the lowest band, one above
    /// it in the highest.
    pub fn band_of(&self, h: f64) -> usize {
        let k = ((h - self.bottom) / self.height).floor();
        (k.max(0.0) as usize).min(self.areas.len() - 1)
    }

    /// The band's bottom and top heights, m.
    pub fn span(&self, k: usize) -> (f64, f64) {
        let b = self.bottom + k as f64 * self.height;
        (b, b + self.height)
    }
}

/// The area of the convex polygon `p` between heights `a` and `b` along `up`.
fn area_between(p: &[Vector3<f64>], up: &Vector3<f64>, a: f64, b: f64) -> f64 {
    let clipped = if a.is_finite() {
        clip(&clip(p, up, a), &-up, -b)
    } else {
        p.to_vec()
    };
    if clipped.len() < 3 {
        return 0.0;
    }
    let n = polygon_normal(&clipped).unwrap_or_else(Vector3::zeros);
    let mut twice = Vector3::zeros();
    for (i, v) in clipped.iter().enumerate() {
        twice += v.cross(&clipped[(i + 1) % clipped.len()]);
    }
    0.5 * twice.dot(&n).abs()
}

/// The part of polygon `p` where `x . d >= c` (Sutherland-Hodgman, one plane).
fn clip(p: &[Vector3<f64>], d: &Vector3<f64>, c: f64) -> Vec<Vector3<f64>> {
    let mut out = Vec::with_capacity(p.len() + 1);
    for (i, x) in p.iter().enumerate() {
        let y = &p[(i + 1) % p.len()];
        let (fx, fy) = (x.dot(d) - c, y.dot(d) - c);
        if fx >= 0.0 {
            out.push(*x);
        }
        if (fx >= 0.0) != (fy >= 0.0) {
            out.push(x + (y - x) * (fx / (fx - fy)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square tube of side s from z = 0 to 1 (four walls of two triangles
    /// each) in 4 bands: each band's area is 4 s / 4.
    #[test]
    fn a_tube_has_its_perimeter_times_the_band_height_in_each_band() {
        let s = 0.2;
        let v = |x: f64, y: f64, z: f64| Vector3::new(x, y, z);
        let corners = [
            v(0.0, 0.0, 0.0),
            v(s, 0.0, 0.0),
            v(s, s, 0.0),
            v(0.0, s, 0.0),
        ];
        let mut elements = Vec::new();
        for i in 0..4 {
            let (a, b) = (corners[i], corners[(i + 1) % 4]);
            let up = Vector3::z();
            elements.push(WallElement::polygon(vec![a, b, b + up]).unwrap());
            elements.push(WallElement::polygon(vec![a, b + up, a + up]).unwrap());
        }
        let wall = ModelWall {
            name: "tube".into(),
            elements,
            removed_at: None,
            material: None,
            motion: None,
        };
        let b = Bands::of(&[wall], 0, 4, Vector3::z(), "t").unwrap();
        assert_eq!(b.areas.len(), 4);
        for a in &b.areas {
            assert!((a - 4.0 * s * 0.25).abs() < 1e-12, "{a}");
        }
        assert_eq!(b.band_of(0.3), 1);
        assert_eq!(b.band_of(1.2), 3);
        assert_eq!(b.band_of(-0.01), 0);
        assert_eq!(b.span(1), (0.25, 0.5));
    }
}
