//! Flow pattern, arching and intermittency of one hopper run, made
//! quantitative. Particles are tagged at the gate opening by initial layer
//! (six layers of equal count, bottom to top) and by lateral place
//! (xi = |x - axis| / local half-width: "axis" xi < 1/3, "wall" xi > 2/3).
//!
//! Layer order (described in the report; the mass flow index of Ketterhagen
//! et al. 2009 decides the pattern, suite/hopper/patterns.rs): a run looks
//! like **funnel flow** when the bottom layer's wall particles leave (median)
//! after the top layer's axis particles or never (a stagnant zone: last in,
//! first out); otherwise like **mass flow** (first in, first out).
//!
//! Intermittency: the discharge counted in windows of `WINDOW` s over the
//! steady part (the 20th to the 80th percentile of the discharges), its coefficient of
//! variation, and stoppages: gaps between discharges longer than `STOPPAGE` s
//! before 90 % of the final discharge (arches that form and break).

use super::cases::Snapshot;
use dem_core::scene::HopperSpec;
use dem_core::Discharge;
use std::collections::HashMap;

pub const LAYERS: usize = 6;
pub const WINDOW: f64 = 0.05;
/// About 70 mean intervals of the lab hopper's stream (1400 p/s): a steady
/// random stream practically never pauses this long.
pub const STOPPAGE: f64 = 0.05;

/// The slot hopper's outline in the x-z plane.
#[derive(Clone, Copy, Debug)]
pub struct Outline {
    pub width: f64,
    pub depth: f64,
    pub outlet_width: f64,
    pub outlet_height: f64,
    pub floor_rise: f64,
}

impl Outline {
    pub fn of(h: &HopperSpec) -> Outline {
        Outline {
            width: h.width,
            depth: h.depth,
            outlet_width: h.outlet_width,
            outlet_height: h.outlet_height,
            floor_rise: h.floor_rise(),
        }
    }

    pub fn axis(&self) -> f64 {
        0.5 * self.width
    }

    /// Half the free width at height z (the floors narrow it to the outlet).
    pub fn half_width_at(&self, z: f64) -> f64 {
        let (half, slot) = (0.5 * self.width, 0.5 * self.outlet_width);
        if self.floor_rise <= 0.0 {
            return half;
        }
        let up = (z - self.outlet_height).clamp(0.0, self.floor_rise);
        slot + (half - slot) * up / self.floor_rise
    }

    /// The walls as polylines (x, z), for pictures.
    pub fn polylines(&self, top: f64) -> Vec<Vec<(f64, f64)>> {
        let (w, zo, r) = (self.width, self.outlet_height, self.floor_rise);
        let left = 0.5 * (w - self.outlet_width);
        vec![
            vec![(0.0, top), (0.0, zo + r), (left, zo)],
            vec![(w - left, zo), (w, zo + r), (w, top)],
        ]
    }
}

/// Median discharge times (s after the gate) of one layer.
#[derive(Clone, Debug)]
pub struct LayerTimes {
    pub all: Option<f64>,
    pub axis: Option<f64>,
    pub wall: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlowClass {
    Mass,
    Funnel,
    /// Nothing left, or a group the criterion reads was empty.
    Undetermined,
}

impl FlowClass {
    pub fn label(self) -> &'static str {
        match self {
            FlowClass::Mass => "mass flow",
            FlowClass::Funnel => "funnel flow",
            FlowClass::Undetermined => "undetermined",
        }
    }
}

#[derive(Clone, Debug)]
pub struct Pattern {
    /// Bottom to top.
    pub layers: Vec<LayerTimes>,
    pub class: FlowClass,
    /// Fraction of the fill that never left and moved less than one diameter
    /// between the gate and the end: the stagnant zone.
    pub stagnant_fraction: f64,
    /// Each particle's layer (for pictures).
    pub layer_of: HashMap<u32, usize>,
    /// The coarse-grained wall-to-axis velocity ratio (`wall_axis_ratio`).
    pub wall_axis_ratio: Option<f64>,
}

/// Each particle's initial layer (0 at the bottom to `LAYERS - 1`), entry
/// for entry of `positions` (at the gate opening): `LAYERS` layers of equal
/// count by height. The one rule of the flow-pattern analysis and of the VTK
/// output's `initial_layer` tag.
pub fn initial_layers(positions: &[[f64; 3]]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..positions.len()).collect();
    order.sort_by(|&a, &b| positions[a][2].total_cmp(&positions[b][2]));
    let n = order.len();
    let mut layer = vec![0; n];
    for (rank, &k) in order.iter().enumerate() {
        layer[k] = (rank * LAYERS / n.max(1)).min(LAYERS - 1);
    }
    layer
}

/// The median of times where `None` (never discharged) counts as later than any.
fn median(mut times: Vec<Option<f64>>) -> Option<f64> {
    if times.is_empty() {
        return None;
    }
    times.sort_by(|a, b| match (a, b) {
        (Some(x), Some(y)) => x.total_cmp(y),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    times[(times.len() - 1) / 2]
}

pub fn pattern(
    outline: &Outline,
    at_gate: &Snapshot,
    at_end: &Snapshot,
    discharges: &[Discharge],
    gate: f64,
    diameter: f64,
) -> Pattern {
    let left: HashMap<u32, f64> = discharges.iter().map(|d| (d.id, d.time - gate)).collect();
    let end_pos: HashMap<u32, [f64; 3]> = at_end
        .ids
        .iter()
        .copied()
        .zip(at_end.positions.iter().copied())
        .collect();
    let initial = initial_layers(&at_gate.positions);
    let n = initial.len();
    let mut layer_of = HashMap::new();
    let mut groups = vec![(Vec::new(), Vec::new(), Vec::new()); LAYERS];
    let mut stagnant = 0usize;
    for (k, &layer) in initial.iter().enumerate() {
        let (id, p) = (at_gate.ids[k], at_gate.positions[k]);
        layer_of.insert(id, layer);
        let t = left.get(&id).copied();
        let xi = (p[0] - outline.axis()).abs() / outline.half_width_at(p[2]).max(1e-12);
        let g = &mut groups[layer];
        g.0.push(t);
        if xi < 1.0 / 3.0 {
            g.1.push(t);
        } else if xi > 2.0 / 3.0 {
            g.2.push(t);
        }
        if t.is_none() {
            if let Some(q) = end_pos.get(&id) {
                let moved =
                    ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
                if moved < diameter {
                    stagnant += 1;
                }
            }
        }
    }
    let bottom_wall_n = groups.first().map_or(0, |g| g.2.len());
    let top_axis_n = groups.last().map_or(0, |g| g.1.len());
    let layers: Vec<LayerTimes> = groups
        .into_iter()
        .map(|(all, axis, wall)| LayerTimes {
            all: median(all),
            axis: median(axis),
            wall: median(wall),
        })
        .collect();
    let bottom_wall = layers.first().and_then(|l| l.wall);
    let top_axis = layers.last().and_then(|l| l.axis);
    let class = if discharges.is_empty() || bottom_wall_n == 0 || top_axis_n == 0 {
        FlowClass::Undetermined
    } else {
        match (bottom_wall, top_axis) {
            (None, _) => FlowClass::Funnel,
            (Some(w), Some(a)) if w > a => FlowClass::Funnel,
            _ => FlowClass::Mass,
        }
    };
    Pattern {
        layers,
        class,
        stagnant_fraction: stagnant as f64 / n.max(1) as f64,
        layer_of,
        wall_axis_ratio: None,
    }
}

/// Where the wall-to-axis velocity ratio is read: this many diameters above
/// the top of the sloping floors (the transition), and this many from a wall.
pub const RATIO_HEIGHT_D: f64 = 4.0;
pub const RATIO_WALL_D: f64 = 1.5;
/// Ketterhagen et al. (Powder Technol. 194, 2009) call a hopper's flow mass
/// flow where the wall-to-centre velocity ratio (their mass flow index)
/// exceeds this.
pub const MASS_FLOW_INDEX: f64 = 0.3;

/// The wall-to-axis velocity ratio: the coarse-grained downward velocity
/// (Gaussian kernel of one diameter, run/fields/grain.rs) `RATIO_WALL_D`
/// diameters from either side wall over that on the axis, `RATIO_HEIGHT_D`
/// diameters above the transition, at the middle and quarters of the depth,
/// the means over the frames between 20 and 60 % of the discharge (the
/// steady part). Each particle counts with equal mass (one shape per hopper
/// case). `None` without such frames or without flow on the axis.
pub fn wall_axis_ratio(
    outline: &Outline,
    frames: &[Snapshot],
    discharges: &[Discharge],
    fill_count: usize,
    diameter: f64,
) -> Option<f64> {
    use crate::run::fields::grain::{velocity_at, Body, Kernel};
    use nalgebra::Vector3;
    let kernel = Kernel::new(diameter);
    let z = outline.outlet_height + outline.floor_rise + RATIO_HEIGHT_D * diameter;
    let half = outline.half_width_at(z);
    let inset = RATIO_WALL_D * diameter;
    let depths = [0.25, 0.5, 0.75].map(|f| f * outline.depth);
    let at = |x: f64| depths.map(|y| Vector3::new(x, y, z));
    let walls: Vec<Vector3<f64>> = at(outline.axis() - half + inset)
        .into_iter()
        .chain(at(outline.axis() + half - inset))
        .collect();
    let axis = at(outline.axis()).to_vec();
    let (mut wall_sum, mut axis_sum, mut frames_used) = (0.0, 0.0, 0);
    for f in frames {
        let gone = discharges.iter().filter(|d| d.time <= f.time).count() as f64;
        let share = gone / fill_count.max(1) as f64;
        if !(0.2..=0.6).contains(&share) {
            continue;
        }
        let bodies: Vec<Body> = (0..f.ids.len())
            .map(|k| Body {
                position: Vector3::from(f.positions[k]),
                velocity: Vector3::from(f.velocities[k]),
                mass: 1.0,
                volume: 0.0,
            })
            .collect();
        let down = |points: &[Vector3<f64>]| -> f64 {
            let v = velocity_at(&kernel, &bodies, points);
            v.iter().map(|v| v.map_or(0.0, |v| -v.z)).sum::<f64>() / points.len() as f64
        };
        wall_sum += down(&walls);
        axis_sum += down(&axis);
        frames_used += 1;
    }
    (frames_used > 0 && axis_sum > 0.0).then(|| wall_sum / axis_sum)
}

#[derive(Clone, Debug, Default)]
pub struct Intermittency {
    /// Coefficient of variation of the windowed rate.
    pub cv: f64,
    /// A Poisson stream of the same mean rate would have this CV.
    pub poisson_cv: f64,
    pub stoppages: usize,
    pub longest_gap: f64,
}

pub fn intermittency(discharges: &[Discharge], gate: f64) -> Intermittency {
    let n = discharges.len();
    if n < 20 {
        return Intermittency::default();
    }
    let (lo, hi) = (discharges[n / 5].time, discharges[(4 * n) / 5].time);
    let windows = ((hi - lo) / WINDOW).floor() as usize;
    if windows < 2 {
        // Too short a steady part to have a spread of windowed rates.
        return Intermittency::default();
    }
    let mut counts = vec![0usize; windows.max(1)];
    for d in discharges.iter().filter(|d| d.time >= lo) {
        let k = ((d.time - lo) / WINDOW) as usize;
        if k < windows {
            counts[k] += 1;
        }
    }
    let m = counts.iter().sum::<usize>() as f64 / counts.len() as f64;
    let var = counts.iter().map(|&c| (c as f64 - m).powi(2)).sum::<f64>()
        / (counts.len().max(2) - 1) as f64;
    let until = discharges[(9 * n) / 10].time;
    let mut stoppages = 0;
    let mut longest: f64 = 0.0;
    let mut prev = gate;
    for d in discharges.iter().take_while(|d| d.time <= until) {
        let gap = d.time - prev;
        if prev > gate && gap > STOPPAGE {
            stoppages += 1;
        }
        if prev > gate {
            longest = longest.max(gap);
        }
        prev = d.time;
    }
    Intermittency {
        cv: if m > 0.0 { var.sqrt() / m } else { 0.0 },
        poisson_cv: if m > 0.0 { 1.0 / m.sqrt() } else { 0.0 },
        stoppages,
        longest_gap: longest,
    }
}

/// Colours of the layers, bottom to top (alternating light and dark, like the
/// coloured layers of the paper's Figure 5).
const COLOURS: [(u8, u8, u8); LAYERS] = [
    (31, 119, 180),
    (255, 200, 40),
    (214, 39, 40),
    (120, 200, 120),
    (100, 60, 160),
    (255, 140, 20),
];

/// A front view through the depth, one panel per snapshot with its title,
/// particles coloured by their initial layer, written as PNG.
pub fn picture(
    path: &std::path::Path,
    outline: &Outline,
    panels: &[(String, &Snapshot)],
    layer_of: &HashMap<u32, usize>,
    radius: f64,
    top: f64,
) -> Result<(), String> {
    use plotters::prelude::*;
    const SCALE: f64 = 1800.0; // pixels per metre
    const GAP: u32 = 16;
    const TITLE: u32 = 28;
    let (x0, x1) = (-0.005, outline.width + 0.005);
    let (z0, z1) = (outline.outlet_height - 0.03, top);
    let pw = ((x1 - x0) * SCALE) as u32;
    let ph = ((z1 - z0) * SCALE) as u32;
    let n = panels.len() as u32;
    let (w, h) = (n * pw + (n + 1) * GAP, ph + 2 * GAP + TITLE);
    crate::chart::write_png(path, (w, h), |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        for (k, (title, snap)) in panels.iter().enumerate() {
            let left = GAP + k as u32 * (pw + GAP);
            let area = root.margin(GAP, GAP, left, w - left - pw);
            let mut chart = ChartBuilder::on(&area)
                .caption(title, ("sans-serif", 18))
                .build_cartesian_2d(x0..x1, z0..z1)
                .map_err(|e| e.to_string())?;
            // Back to front: the particles nearest the viewer (small y) are drawn last.
            let mut order: Vec<usize> = (0..snap.ids.len()).collect();
            order.sort_by(|&a, &b| snap.positions[b][1].total_cmp(&snap.positions[a][1]));
            let px = ((radius * SCALE).round() as i32).max(1);
            chart
                .draw_series(order.into_iter().filter_map(|i| {
                    let p = snap.positions[i];
                    let layer = *layer_of.get(&snap.ids[i])?;
                    let (r, g, b) = COLOURS[layer];
                    // Depth cue: particles at the back are drawn a little darker.
                    let shade = 1.0 - 0.35 * (p[1] / outline.depth).clamp(0.0, 1.0);
                    let c = RGBColor(
                        (r as f64 * shade) as u8,
                        (g as f64 * shade) as u8,
                        (b as f64 * shade) as u8,
                    );
                    Some(Circle::new((p[0], p[2]), px, c.filled()))
                }))
                .map_err(|e| e.to_string())?;
            for line in outline.polylines(top) {
                chart
                    .draw_series(LineSeries::new(line, BLACK.stroke_width(3)))
                    .map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outline() -> Outline {
        Outline {
            width: 0.14,
            depth: 0.05,
            outlet_width: 0.04,
            outlet_height: 0.3,
            floor_rise: 0.0289,
        }
    }

    fn bed(n: usize) -> Snapshot {
        // A bed of n particles on a grid across the width, rising in z.
        let mut s = Snapshot {
            time: 0.6,
            ids: Vec::new(),
            positions: Vec::new(),
            velocities: Vec::new(),
        };
        for k in 0..n {
            s.ids.push(k as u32);
            let x = 0.005 + 0.13 * ((k % 10) as f64 / 9.0);
            s.positions.push([x, 0.025, 0.34 + 0.01 * (k / 10) as f64]);
            s.velocities.push([0.0; 3]);
        }
        s
    }

    #[test]
    fn first_in_first_out_is_mass_flow_and_a_stagnant_side_is_funnel_flow() {
        let gate = 0.6;
        let s = bed(600);
        // Mass flow: particles leave in order of height.
        let fifo: Vec<Discharge> = (0..600)
            .map(|k| Discharge {
                time: gate + 0.001 * k as f64,
                id: k,
                mass: 1e-3,
            })
            .collect();
        let p = pattern(&outline(), &s, &s, &fifo, gate, 0.008);
        assert_eq!(p.class, FlowClass::Mass);
        assert!(p.layers.windows(2).all(|w| w[0].all < w[1].all));
        // Funnel flow: only the central columns leave, top first.
        let central: Vec<Discharge> = (0..600u32)
            .rev()
            .filter(|k| (3..7).contains(&(k % 10)))
            .enumerate()
            .map(|(j, k)| Discharge {
                time: gate + 0.001 * j as f64,
                id: k,
                mass: 1e-3,
            })
            .collect();
        let p = pattern(&outline(), &s, &s, &central, gate, 0.008);
        assert_eq!(p.class, FlowClass::Funnel);
        assert!((p.stagnant_fraction - 0.6).abs() < 1e-9);
    }

    #[test]
    fn a_steady_stream_has_no_stoppages_and_a_pause_is_one() {
        let mut d: Vec<Discharge> = (0..1000)
            .map(|k| Discharge {
                time: 1.0 + 0.001 * k as f64,
                id: k,
                mass: 1e-3,
            })
            .collect();
        let i = intermittency(&d, 1.0);
        assert_eq!(i.stoppages, 0);
        assert!(i.cv < 0.05);
        for e in d.iter_mut().skip(300) {
            e.time += 0.2;
        }
        let i = intermittency(&d, 1.0);
        assert_eq!(i.stoppages, 1);
        assert!((i.longest_gap - 0.201).abs() < 1e-9);
    }
}

#[cfg(test)]
mod layer_tests {
    use super::*;

    #[test]
    fn layers_are_six_of_equal_count_by_height_whatever_the_order() {
        // Twelve particles, listed top to bottom: two to a layer, the lowest in 0.
        let positions: Vec<[f64; 3]> = (0..12).map(|k| [0.0, 0.0, 1.0 - k as f64 * 0.1]).collect();
        let layers = initial_layers(&positions);
        assert_eq!(layers, vec![5, 5, 4, 4, 3, 3, 2, 2, 1, 1, 0, 0]);
        assert!(initial_layers(&[]).is_empty());
    }
}

#[cfg(test)]
mod ratio_tests {
    use super::*;

    /// A bed moving down as a plug has a ratio of 1; one whose particles
    /// near the walls stand has a ratio near 0.
    #[test]
    fn a_plug_is_one_and_standing_sides_are_near_zero() {
        let o = Outline {
            width: 0.14,
            depth: 0.05,
            outlet_width: 0.04,
            outlet_height: 0.3,
            floor_rise: 0.0289,
        };
        let d = 0.006;
        let frame = |side_speed: f64| {
            let mut s = Snapshot {
                time: 1.0,
                ids: Vec::new(),
                positions: Vec::new(),
                velocities: Vec::new(),
            };
            let mut id = 0;
            for i in 0..23 {
                for j in 0..8 {
                    for k in 0..20 {
                        let x = 0.003 + i as f64 * d;
                        let p = [x, 0.003 + j as f64 * d, 0.33 + k as f64 * d];
                        let xi = (x - o.axis()).abs() / (0.5 * o.width);
                        let v = if xi > 0.6 { side_speed } else { -0.1 };
                        s.ids.push(id);
                        s.positions.push(p);
                        s.velocities.push([0.0, 0.0, v]);
                        id += 1;
                    }
                }
            }
            s
        };
        let gone: Vec<Discharge> = (0..40)
            .map(|k| Discharge {
                time: 0.9,
                id: 10_000 + k,
                mass: 1.0,
            })
            .collect();
        let plug = wall_axis_ratio(&o, &[frame(-0.1)], &gone, 100, d).unwrap();
        assert!((plug - 1.0).abs() < 1e-9, "{plug}");
        let funnel = wall_axis_ratio(&o, &[frame(0.0)], &gone, 100, d).unwrap();
        assert!(funnel < 0.05, "{funnel}");
        // No frame in the steady part: no ratio.
        assert!(wall_axis_ratio(&o, &[frame(-0.1)], &gone[..5], 100, d).is_none());
    }
}
