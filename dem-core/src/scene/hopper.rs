//! The lab slot hopper of the seed paper (docs/reference/lab-hopper.md),
//! built from a few numbers: a wedge hopper of given width, depth and outlet,
//! half-angle beta from the vertical (90 deg is a flat floor), a gate under
//! the outlet that is removed at a set time, and a sink below it.
//!
//! Frame: x across the width (0..width), y through the depth (0..depth),
//! z up; the outlet is the slot x in [(width - outlet)/2, (width + outlet)/2]
//! at z = outlet_height, across the whole depth.

use crate::error::Num;
use crate::scene::{
    FillMethod, HopperSpec, ParticleSource, PourRate, Region, Sink, Vec3, Wall, WallShape,
    POUR_REGION_HEIGHT,
};

/// What a hopper expands into.
#[derive(Clone, Debug, PartialEq)]
pub struct HopperParts {
    pub walls: Vec<Wall>,
    pub sink: Sink,
    pub fill: ParticleSource,
}

impl HopperSpec {
    /// Rise of each floor over its horizontal run: run / tan(beta).
    pub fn floor_rise(&self) -> f64 {
        let run = 0.5 * (self.width - self.outlet_width);
        let beta = self.half_angle_deg.to_radians();
        if self.half_angle_deg >= 90.0 {
            0.0
        } else {
            run / beta.tan()
        }
    }

    /// Checks the numbers: `Err((field, problem, fix))`.
    pub fn check(&self) -> Result<(), (&'static str, String, String)> {
        let positive = [
            ("width", self.width),
            ("depth", self.depth),
            ("outlet_width", self.outlet_width),
            ("sink_below", self.sink_below),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((
                    field,
                    format!("{} must be a positive length in m", Num(v)),
                    format!("give {field} in metres, e.g. the lab hopper's"),
                ));
            }
        }
        if !(self.half_angle_deg > 0.0 && self.half_angle_deg <= 90.0) {
            return Err((
                "half_angle_deg",
                format!("{} is outside (0, 90]", Num(self.half_angle_deg)),
                "give the half-angle from the vertical in degrees: 30, 60 or 90 (flat floor)"
                    .into(),
            ));
        }
        if self.outlet_width >= self.width {
            return Err((
                "outlet_width",
                format!(
                    "{} is not narrower than the hopper ({})",
                    Num(self.outlet_width),
                    Num(self.width)
                ),
                "make the outlet narrower than the width".into(),
            ));
        }
        if !(self.gate_open_time.is_finite() && self.gate_open_time >= 0.0) {
            return Err((
                "gate_open_time",
                format!("{} is not a time", Num(self.gate_open_time)),
                "give the gate opening time in s, after the fill has settled".into(),
            ));
        }
        Ok(())
    }

    pub fn build(&self) -> HopperParts {
        let (w, d, zo) = (self.width, self.depth, self.outlet_height);
        let left = 0.5 * (w - self.outlet_width);
        let right = left + self.outlet_width;
        let zt = zo + self.floor_rise();
        let plane = |name: &str, point: Vec3, normal: Vec3| Wall {
            name: name.into(),
            shape: WallShape::Plane { point, normal },
            removed_at: None,
            material: None,
            motion: None,
        };
        let polygon = |name: &str, vertices: Vec<Vec3>, removed_at: Option<f64>| Wall {
            name: name.into(),
            shape: WallShape::Polygon { vertices },
            removed_at,
            material: None,
            motion: None,
        };
        let walls = vec![
            plane("left side", [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            plane("right side", [w, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            plane("front", [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            plane("back", [0.0, d, 0.0], [0.0, -1.0, 0.0]),
            polygon(
                "left floor",
                vec![[0.0, 0.0, zt], [left, 0.0, zo], [left, d, zo], [0.0, d, zt]],
                None,
            ),
            polygon(
                "right floor",
                vec![[right, 0.0, zo], [w, 0.0, zt], [w, d, zt], [right, d, zo]],
                None,
            ),
            polygon(
                "gate",
                vec![
                    [left, 0.0, zo],
                    [right, 0.0, zo],
                    [right, d, zo],
                    [left, d, zo],
                ],
                Some(self.gate_open_time),
            ),
        ];
        let sink = Sink {
            point: [0.5 * w, 0.5 * d, zo - self.sink_below],
            normal: [0.0, 0.0, 1.0],
        };
        let lattice = ParticleSource::Lattice {
            count: self.fill.count,
            shape: self.fill.shape.clone(),
            sizes: self.fill.sizes.clone(),
            material: self.fill.material.clone(),
            // From the top of the floors (walls are touched from both sides, so a site
            // below a sloping floor would be clear of it yet outside the hopper), and
            // tall enough for any fill. The fill slides down into the wedge as it settles.
            region: Region {
                min: [0.0, 0.0, zt],
                max: [w, d, zo + 100.0 * w.max(d)],
            },
            gap: self.fill.gap,
            random_speed: self.fill.random_speed,
            seed: self.fill.seed,
        };
        let fill = match self.fill.method {
            FillMethod::Lattice => lattice,
            FillMethod::Pour {
                duration,
                width,
                drop_height,
                speed,
            } => ParticleSource::Pour {
                shape: self.fill.shape.clone(),
                sizes: self.fill.sizes.clone(),
                material: self.fill.material.clone(),
                region: Region {
                    min: [0.5 * (w - width), 0.0, zt + drop_height],
                    max: [0.5 * (w + width), d, zt + drop_height + POUR_REGION_HEIGHT],
                },
                rate: PourRate::Count(self.fill.count),
                start: 0.0,
                end: duration,
                velocity: [0.0, 0.0, -speed],
                interval: None,
                seed: self.fill.seed,
            },
        };
        HopperParts { walls, sink, fill }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{HopperFill, Shape};

    fn spec(beta: f64) -> HopperSpec {
        HopperSpec {
            half_angle_deg: beta,
            width: 0.14,
            depth: 0.05,
            outlet_width: 0.04,
            outlet_height: 0.30,
            gate_open_time: 0.5,
            sink_below: 0.03,
            fill: HopperFill {
                count: 10,
                shape: Some(Shape::Sphere { radius: 0.004 }),
                sizes: None,
                material: "bead".into(),
                seed: 1,
                gap: 0.2,
                random_speed: 0.0,
                method: FillMethod::Lattice,
            },
        }
    }

    #[test]
    fn floor_rise_matches_the_lab_hopper() {
        // docs/reference/lab-hopper.md: 2.89 cm for beta = 60, 8.7 cm for 30, flat for 90.
        assert!((spec(60.0).floor_rise() - 0.0289).abs() < 1e-4);
        assert!((spec(30.0).floor_rise() - 0.0866).abs() < 1e-4);
        assert_eq!(spec(90.0).floor_rise(), 0.0);
    }

    #[test]
    fn the_fill_starts_above_the_floors() {
        for beta in [30.0, 60.0, 90.0] {
            let h = spec(beta);
            let ParticleSource::Lattice { region, .. } = h.build().fill else {
                panic!()
            };
            assert_eq!(region.min[2], h.outlet_height + h.floor_rise());
        }
    }

    #[test]
    fn a_poured_fill_comes_down_the_centre() {
        let mut h = spec(60.0);
        assert!(
            matches!(h.build().fill, ParticleSource::Lattice { .. }),
            "the default"
        );
        h.fill.method = FillMethod::Pour {
            duration: 0.3,
            width: 0.04,
            drop_height: 0.25,
            speed: 1.0,
        };
        let ParticleSource::Pour {
            region,
            rate,
            end,
            velocity,
            ..
        } = h.build().fill
        else {
            panic!("a pour")
        };
        assert_eq!(rate, PourRate::Count(10));
        assert_eq!((end, velocity), (0.3, [0.0, 0.0, -1.0]));
        assert_eq!(
            region.min[0] + region.max[0],
            h.width,
            "centred across the width"
        );
        assert_eq!((region.min[1], region.max[1]), (0.0, h.depth));
        assert_eq!(region.min[2], h.outlet_height + h.floor_rise() + 0.25);
    }

    #[test]
    fn bad_angles_are_refused() {
        assert_eq!(spec(0.0).check().unwrap_err().0, "half_angle_deg");
        assert_eq!(spec(95.0).check().unwrap_err().0, "half_angle_deg");
        assert!(spec(30.0).check().is_ok());
    }
}
