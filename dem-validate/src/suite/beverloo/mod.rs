//! Section 4 of the report: Beverloo's law for flat-bottomed containers
//! (docs/reference/closed-forms.md, "Hopper discharge") and the
//! LIGGGHTS silo of docs/reference/peer-codes.md (section 1).
//!
//! 1. A quasi-2D box with a slot across its whole depth, several slot widths:
//!    W = C' rho_b L sqrt(g) (D - k d)^(3/2), and the free exponent against 3/2.
//! 2. A 3D box with a square orifice in its floor, several sides:
//!    W = C rho_b sqrt(g) (D_h - k d)^(5/2), D_h = 4 A / P = D (Beverloo's
//!    hydraulic diameter), and the free exponent against 5/2.
//! 3. One slot, three fill heights: the rate does not depend on the height
//!    once the fill is deep (Janssen).
//! 4. The LIGGGHTS silo (data/scenes/liggghts-silo.ron) with three packings,
//!    against the LIGGGHTS figures and its discharge curve.
//!
//! The scenes of 1-3 come from `flat_box`; the expected values are the
//! textbook exponents and the LIGGGHTS table, never our own output.
//!
//! Cost (particle-steps, about 2e6 per second of one idle core): the quick
//! form 2.6e8 (about 2 min of one core: 3 slots of 400 spheres, 3 square
//! orifices of 700, fills of 366 and 733, the silo with 1000); the full form
//! 4.7e9 (about 40 min of one core: 5 slots of 3000 spheres, 4 orifices
//! of 3000, fills of 286 to 1720 spheres, each fill and the 2000-sphere silo
//! with `--packings` packings; each silo run is about 4.4e8).

use super::stats::mean_sd;
use super::{Case, Check, Ctx, Finished, Metric, Runs, Section, Study};
use crate::chart;
use crate::Failure;
use dem_core::physics::contact_law::TangentialModel;
use dem_core::physics::material::{Material, Stiffness};
use dem_core::scene::{
    ContactModel, Limits, Output, ParticleSource, Region, Scene, Shape, Sink, Wall, WallShape,
};
use dem_core::Discharge;
use std::f64::consts::PI;
use std::fmt::Write;

pub struct Beverloo;

/// Sphere diameter, m.
const D: f64 = 0.01;
/// Particle density, kg/m^3.
const RHO: f64 = 1150.0;
const G: f64 = 9.81;
/// The LIGGGHTS silo scene, relative to the repository root.
const SILO_FILE: &str = "data/scenes/liggghts-silo.ron";
/// The LIGGGHTS discharge curve (copied from the runs of docs/reference/peer-codes.md, section 1).
const SILO_CURVE: &str = "data/reference/liggghts-silo-discharge.csv";
/// LIGGGHTS insertion seeds of docs/reference/peer-codes.md section 1 (s1, s2, s3).
const LIGGGHTS_SEEDS: [u64; 3] = [15485863, 49979687, 67867967];
/// docs/reference/peer-codes.md section 1: rate over 10-70 % discharged, p/s, per seed.
const LIGGGHTS_RATES: [f64; 3] = [620.5, 583.8, 582.8];
const LIGGGHTS_T50: [f64; 3] = [1.64, 1.70, 1.71];
const LIGGGHTS_T90: [f64; 3] = [3.02, 3.15, 3.18];
const LIGGGHTS_LEFT: [f64; 3] = [37.0, 43.0, 43.0];
/// Relative packing spread of one run's rate, from the LIGGGHTS seeds
/// (22 / 596 p/s), used where a case has a single packing.
const PACKING_SPREAD: f64 = 0.037;
/// Allowance for the model differences of the LIGGGHTS comparison (insertion
/// at rest instead of -0.5 m/s, sink 5 mm below the floor, spring history
/// reset on mesh triangle edges), as a fraction of its rate.
const MODEL_ALLOWANCE: f64 = 0.05;

/// A sum of times without its last-bit noise (the scene text stays tidy).
/// The baseline's smallest tolerance of a Beverloo rate, relative: three times
/// the run-to-run spread of one silo run measured over LIGGGHTS' three seeds
/// (22 / 596 p/s = 3.7 %, docs/reference/peer-codes.md section 1). The series run one packing per
/// size, so they have no spread of their own.
const RUN_TO_RUN_FLOOR: f64 = 3.0 * 22.0 / 596.0;

fn round_time(t: f64) -> f64 {
    (t * 1e9).round() / 1e9
}

fn particle_mass() -> f64 {
    RHO * PI / 6.0 * D * D * D
}

/// The spheres of the LIGGGHTS silo: d = 1 cm, 1150 kg/m^3, e = 0.4, mu 0.35
/// (particles) and 0.30 (walls), LIGGGHTS' Hooke constants for Y = 1e8 Pa
/// (kn_pp = 2.946e4 N/m: 33 steps per contact at 1e-5 s, 22 at 1.5e-5 s).
pub fn sphere_material() -> Material {
    Material {
        name: "sphere".into(),
        density: RHO,
        restitution: 0.4,
        friction: 0.35,
        wall_friction: 0.30,
        stiffness: Stiffness::Normal(2.946e4),
        wall_stiffness: Some(4.466e4),
        rolling_friction: 0.0,
    }
}

/// The outlet of a flat floor, centred.
#[derive(Clone, Copy, Debug)]
pub enum Outlet {
    /// Width along x, across the whole depth (y).
    Slot(f64),
    /// Side of a square hole.
    Square(f64),
}

/// A flat-bottomed box x in [0, width], y in [0, depth], floor at z = 0 with
/// a centred outlet closed by a gate until `settle`, a lattice fill of
/// `count` spheres, a sink 5 mm below the floor.
#[derive(Clone, Debug)]
pub struct FlatBox {
    pub name: String,
    pub width: f64,
    pub depth: f64,
    pub outlet: Outlet,
    pub count: usize,
    pub settle: f64,
    pub discharge: f64,
    pub time_step: f64,
    pub seed: u64,
}

impl FlatBox {
    fn describe(&self) -> String {
        let outlet = match self.outlet {
            Outlet::Slot(w) => format!("slot {:.1} d", w / D),
            Outlet::Square(s) => format!("square {:.1} d", s / D),
        };
        format!(
            "`beverloo::flat_box` (dem-validate/src/suite/beverloo.rs): box {:.2} x {:.2} m, {outlet}, \
             {} spheres (lattice fill, seed {}), gate removed at {} s, {} s of discharge, dt {:e} s",
            self.width, self.depth, self.count, self.seed, self.settle, self.discharge, self.time_step
        )
    }
}

/// A floor mesh on the grid `xs` x `ys` at z = 0 without the cell `hole`.
fn grid_floor(xs: &[f64], ys: &[f64], hole: (usize, usize)) -> WallShape {
    let vertices = ys
        .iter()
        .flat_map(|&y| xs.iter().map(move |&x| [x, y, 0.0]))
        .collect();
    let n = xs.len() as u32;
    let mut triangles = Vec::new();
    for j in 0..ys.len() - 1 {
        for i in 0..xs.len() - 1 {
            if (i, j) == hole {
                continue;
            }
            let (i, j) = (i as u32, j as u32);
            let (a, b, c, d) = (
                j * n + i,
                j * n + i + 1,
                (j + 1) * n + i + 1,
                (j + 1) * n + i,
            );
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    WallShape::Mesh {
        vertices,
        triangles,
    }
}

fn plane(name: &str, point: [f64; 3], normal: [f64; 3]) -> Wall {
    Wall {
        name: name.into(),
        shape: WallShape::Plane { point, normal },
        removed_at: None,
        material: None,
        motion: None,
    }
}

/// The scene of a `FlatBox`.
pub fn flat_box(b: &FlatBox) -> Scene {
    let (w, l) = (b.width, b.depth);
    let (x0, x1, y0, y1, xs, ys, hole) = match b.outlet {
        Outlet::Slot(s) => {
            let (x0, x1) = (0.5 * (w - s), 0.5 * (w + s));
            (x0, x1, 0.0, l, vec![0.0, x0, x1, w], vec![0.0, l], (1, 0))
        }
        Outlet::Square(s) => {
            let (x0, x1) = (0.5 * (w - s), 0.5 * (w + s));
            let (y0, y1) = (0.5 * (l - s), 0.5 * (l + s));
            (
                x0,
                x1,
                y0,
                y1,
                vec![0.0, x0, x1, w],
                vec![0.0, y0, y1, l],
                (1, 1),
            )
        }
    };
    Scene {
        name: b.name.clone(),
        description: b.describe(),
        gravity: [0.0, 0.0, -G],
        time_step: Some(b.time_step),
        end_time: round_time(b.settle + b.discharge),
        integrator: Default::default(),
        output: Output {
            interval: 0.01,
            trace_interval: Some(b.settle),
            vtk: None,
            wall_loads: None,
            fields: None,
        },
        materials: vec![sphere_material()],
        contact: ContactModel {
            tangential: TangentialModel::CundallStrack {
                stiffness_ratio: 1.0,
                damping_ratio: 1.0,
            },
            ..ContactModel::default()
        },
        particles: vec![ParticleSource::Lattice {
            count: b.count,
            shape: Some(Shape::Sphere { radius: 0.5 * D }),
            sizes: None,
            material: "sphere".into(),
            region: Region {
                min: [0.0, 0.0, 0.0],
                max: [w, l, 10.0],
            },
            gap: 0.1,
            random_speed: 0.1,
            seed: b.seed,
        }],
        walls: vec![
            plane("x-", [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            plane("x+", [w, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            plane("y-", [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            plane("y+", [0.0, l, 0.0], [0.0, -1.0, 0.0]),
            Wall {
                name: "floor".into(),
                shape: grid_floor(&xs, &ys, hole),
                removed_at: None,
                material: None,
                motion: None,
            },
            Wall {
                name: "gate".into(),
                shape: WallShape::Polygon {
                    vertices: vec![[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]],
                },
                removed_at: Some(b.settle),
                material: None,
                motion: None,
            },
        ],
        sinks: vec![Sink {
            point: [0.0, 0.0, -0.5 * D],
            normal: [0.0, 0.0, 1.0],
        }],
        hopper: None,
        gate: None,
        outside_walls_allowed: false,
        limits: Limits::default(),
        end_when_still: Some(Default::default()),
    }
}

/// The numbers each form uses.
struct Plan {
    slot_box: (f64, f64),
    slot_sizes: Vec<f64>,
    slot_count: usize,
    square_box: f64,
    square_sizes: Vec<f64>,
    square_count: usize,
    /// Slot box for the fill heights, the slot, the heights in box widths.
    height_box: (f64, f64),
    height_slot: f64,
    heights: Vec<f64>,
    settle: f64,
    max_discharge: f64,
    time_step: f64,
    /// The silo: count, top of the fill region, settle, discharge.
    silo: Option<(usize, f64, f64, f64)>,
    series_packings: u32,
}

fn plan(ctx: &Ctx) -> Plan {
    if ctx.quick {
        Plan {
            slot_box: (0.14, 0.05),
            slot_sizes: vec![3.0, 5.0, 8.0],
            slot_count: 400,
            square_box: 0.10,
            square_sizes: vec![4.0, 5.0, 6.0],
            square_count: 700,
            height_box: (0.08, 0.05),
            height_slot: 4.0,
            heights: vec![1.0, 2.0],
            settle: 0.25,
            max_discharge: 0.5,
            time_step: 1.5e-5,
            silo: Some((1000, 0.25, 0.35, 0.5)),
            series_packings: ctx.packings,
        }
    } else {
        Plan {
            slot_box: (0.30, 0.05),
            slot_sizes: vec![3.0, 4.5, 6.0, 8.5, 12.0],
            slot_count: 3000,
            square_box: 0.16,
            square_sizes: vec![4.0, 5.0, 6.5, 8.0],
            square_count: 3000,
            height_box: (0.10, 0.05),
            height_slot: 4.0,
            heights: vec![0.5, 1.5, 3.0],
            settle: 0.5,
            max_discharge: 2.0,
            time_step: 1.5e-5,
            silo: None,
            series_packings: 1,
        }
    }
}

/// Solid fraction of a settled random packing, only to size fills and runs.
const SIZING_SOLID_FRACTION: f64 = 0.6;

/// A run length that lets about half of the fill leave at a rate guessed
/// from Beverloo with C' = 1, C = 0.58, k = 1.5 (run length only: no check
/// uses this guess).
fn discharge_time(p: &Plan, outlet: Outlet, count: usize, depth: f64) -> f64 {
    let rho_b = SIZING_SOLID_FRACTION * RHO;
    let w = match outlet {
        Outlet::Slot(s) => rho_b * depth * G.sqrt() * (s - 1.5 * D).max(0.5 * D).powf(1.5),
        Outlet::Square(s) => 0.58 * rho_b * G.sqrt() * (s - 1.5 * D).max(0.5 * D).powf(2.5),
    };
    let t = 0.5 * count as f64 * particle_mass() / w;
    (0.05 * (t / 0.05).ceil()).clamp(0.3, p.max_discharge)
}

fn box_seed(packing: u32) -> u64 {
    1000 + 7919 * packing as u64
}

fn silo_seed(packing: u32) -> u64 {
    LIGGGHTS_SEEDS
        .get(packing as usize - 1)
        .copied()
        .unwrap_or(1000 + packing as u64)
}

fn slot_case(p: &Plan, s: f64, packing: u32) -> (String, FlatBox) {
    let outlet = Outlet::Slot(s * D);
    let name = format!("beverloo/slot-D{s:.1}-p{packing}");
    let b = FlatBox {
        name: name.replace('/', "-"),
        width: p.slot_box.0,
        depth: p.slot_box.1,
        outlet,
        count: p.slot_count,
        settle: p.settle,
        discharge: discharge_time(p, outlet, p.slot_count, p.slot_box.1),
        time_step: p.time_step,
        seed: box_seed(packing),
    };
    (name, b)
}

fn square_case(p: &Plan, s: f64, packing: u32) -> (String, FlatBox) {
    let outlet = Outlet::Square(s * D);
    let name = format!("beverloo/square-D{s:.1}-p{packing}");
    let b = FlatBox {
        name: name.replace('/', "-"),
        width: p.square_box,
        depth: p.square_box,
        outlet,
        count: p.square_count,
        settle: p.settle,
        discharge: discharge_time(p, outlet, p.square_count, 0.0),
        time_step: p.time_step,
        seed: box_seed(packing),
    };
    (name, b)
}

/// Spheres for a fill `h` box widths deep (at the sizing solid fraction).
fn height_count(p: &Plan, h: f64) -> usize {
    let (w, l) = p.height_box;
    (h * w * w * l * SIZING_SOLID_FRACTION / (PI / 6.0 * D * D * D)).round() as usize
}

fn height_case(p: &Plan, h: f64, packing: u32) -> (String, FlatBox) {
    let outlet = Outlet::Slot(p.height_slot * D);
    let name = format!("beverloo/height-H{h:.1}-p{packing}");
    let shallow = height_count(p, p.heights[0]);
    let b = FlatBox {
        name: name.replace('/', "-"),
        width: p.height_box.0,
        depth: p.height_box.1,
        outlet,
        count: height_count(p, h),
        settle: p.settle,
        // Long enough for the shallowest fill to leave, which fixes the window.
        discharge: discharge_time(p, outlet, 2 * shallow, p.height_box.1),
        time_step: p.time_step,
        seed: box_seed(packing),
    };
    (name, b)
}

fn read_silo() -> Result<Scene, Failure> {
    let text = std::fs::read_to_string(SILO_FILE).map_err(|e| {
        Failure::BadInput(format!(
            "{SILO_FILE}: cannot read the LIGGGHTS silo scene: {e}\n  fix: run the suite from \
             the repository root (the scene is part of the repository)"
        ))
    })?;
    Ok(Scene::from_ron(&text, SILO_FILE)?)
}

/// The silo scene with the fill seed of `packing` (and, in the quick form,
/// fewer spheres and shorter times).
fn silo_case(p: &Plan, packing: u32) -> Result<(String, Scene, String), Failure> {
    let mut scene = read_silo()?;
    let seed = silo_seed(packing);
    let mut origin = format!("`{SILO_FILE}` with fill seed {seed}");
    let Some(ParticleSource::Random {
        count,
        seed: s,
        region,
        ..
    }) = scene.particles.first_mut()
    else {
        return Err(Failure::BadInput(format!(
            "{SILO_FILE}: particles[0] is not the Random fill of the silo\n  fix: restore the \
             file from the repository"
        )));
    };
    *s = seed;
    if let Some((n, top, settle, discharge)) = p.silo {
        *count = n;
        region.max[2] = top;
        scene.end_time = round_time(settle + discharge);
        scene.output.trace_interval = Some(settle);
        for w in &mut scene.walls {
            if w.removed_at.is_some() {
                w.removed_at = Some(settle);
            }
        }
        let _ = write!(
            origin,
            ", quick form: {n} spheres in z < {top} m, plug removed at {settle} s, {discharge} s of discharge"
        );
    }
    scene.name = format!("liggghts-silo-p{packing}");
    Ok((format!("beverloo/silo-p{packing}"), scene, origin))
}

fn to_case(name: String, b: &FlatBox, packing: u32) -> Case {
    Case {
        name,
        round: packing,
        origin: b.describe(),
        cost: b.count as f64 * (b.settle + b.discharge) / b.time_step,
        scene: flat_box(b),
    }
}

impl Study for Beverloo {
    fn name(&self) -> &'static str {
        "beverloo"
    }

    fn cases(&self, ctx: &Ctx) -> Result<Vec<Case>, Failure> {
        let p = plan(ctx);
        let mut out = Vec::new();
        for packing in 1..=p.series_packings {
            for &s in &p.slot_sizes {
                let (n, b) = slot_case(&p, s, packing);
                out.push(to_case(n, &b, packing));
            }
            for &s in &p.square_sizes {
                let (n, b) = square_case(&p, s, packing);
                out.push(to_case(n, &b, packing));
            }
        }
        for packing in 1..=ctx.packings {
            for &h in &p.heights {
                let (n, b) = height_case(&p, h, packing);
                out.push(to_case(n, &b, packing));
            }
            let (name, scene, origin) = silo_case(&p, packing)?;
            let cost = 2000.0 * scene.end_time / scene.time_step.unwrap_or(1e-5);
            out.push(Case {
                name,
                round: packing,
                scene,
                origin,
                cost,
            });
        }
        Ok(out)
    }

    fn analyse(&self, ctx: &Ctx, runs: &Runs) -> Result<Section, Failure> {
        analyse(ctx, runs)
    }
}

// ---------------------------------------------------------------- fitting

/// An ordinary least-squares line y = intercept + slope x with standard errors.
#[derive(Clone, Copy, Debug)]
pub struct Line {
    pub slope: f64,
    pub intercept: f64,
    pub se_slope: f64,
    pub se_intercept: f64,
    /// Covariance of slope and intercept.
    pub cov: f64,
}

pub fn line_fit(pts: &[(f64, f64)]) -> Option<Line> {
    let n = pts.len();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / nf;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / nf;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let s2 = if n > 2 {
        pts.iter()
            .map(|p| (p.1 - intercept - slope * p.0).powi(2))
            .sum::<f64>()
            / (nf - 2.0)
    } else {
        0.0
    };
    let var_slope = s2 / sxx;
    Some(Line {
        slope,
        intercept,
        se_slope: var_slope.sqrt(),
        se_intercept: (s2 * (1.0 / nf + mx * mx / sxx)).sqrt(),
        cov: -mx * var_slope,
    })
}

/// Beverloo with a fixed exponent n: W^(1/n) = a (D - k d), fitted as a
/// line in D. `scale` is what multiplies (D - k d)^n besides the constant
/// (rho_b L sqrt(g) for a slot, rho_b sqrt(g) for an orifice).
#[derive(Clone, Copy, Debug)]
pub struct BeverlooFit {
    pub constant: f64,
    pub se_constant: f64,
    pub k: f64,
    pub se_k: f64,
    pub line: Line,
}

/// `pts` are (outlet size m, rate kg/s).
pub fn beverloo_fit(pts: &[(f64, f64)], n: f64, scale: f64, d: f64) -> Option<BeverlooFit> {
    let lin: Vec<(f64, f64)> = pts.iter().map(|&(x, w)| (x, w.powf(1.0 / n))).collect();
    let line = line_fit(&lin)?;
    let (a, b) = (line.slope, line.intercept);
    if a <= 0.0 {
        return None;
    }
    let k = -b / (a * d);
    let (dk_da, dk_db) = (b / (a * a * d), -1.0 / (a * d));
    let var_k = dk_da * dk_da * line.se_slope.powi(2)
        + dk_db * dk_db * line.se_intercept.powi(2)
        + 2.0 * dk_da * dk_db * line.cov;
    Some(BeverlooFit {
        constant: a.powf(n) / scale,
        se_constant: n * a.powf(n - 1.0) * line.se_slope / scale,
        k,
        se_k: var_k.max(0.0).sqrt(),
        line,
    })
}

/// The free exponent: ln W = ln A + n ln(D - k d) with k given (from the
/// fixed-exponent fit); the uncertainty of k is carried by refitting at
/// k +- se_k and adding half the change of n in quadrature.
pub fn free_exponent(pts: &[(f64, f64)], k: f64, se_k: f64, d: f64) -> Option<(f64, f64)> {
    let fit = |k: f64| -> Option<Line> {
        let lg: Option<Vec<(f64, f64)>> = pts
            .iter()
            .map(|&(x, w)| (x - k * d > 0.0 && w > 0.0).then(|| ((x - k * d).ln(), w.ln())))
            .collect();
        line_fit(&lg?)
    };
    let centre = fit(k)?;
    let spread = match (fit(k + se_k), fit(k - se_k)) {
        (Some(a), Some(b)) => 0.5 * (a.slope - b.slope).abs(),
        _ => 0.0,
    };
    Some((
        centre.slope,
        (centre.se_slope.powi(2) + spread.powi(2)).sqrt(),
    ))
}

/// The exponent with k fitted too: ln W = ln A + n ln(D - k d), k chosen to
/// minimise the residual of that line (golden section over 0 <= k < the
/// smallest D / d). The uncertainty adds, to the line's standard error of n,
/// half the range of n over the k whose residual sum of squares is within
/// RSS_min (1 + 1 / (N - 3)) (a one-standard-error profile). Returns (n, se_n, k).
pub fn joint_exponent(pts: &[(f64, f64)], d: f64) -> Option<(f64, f64, f64)> {
    if pts.len() < 4 {
        return None;
    }
    let line_at = |k: f64| -> Option<Line> {
        let lg: Option<Vec<(f64, f64)>> = pts
            .iter()
            .map(|&(x, w)| (x - k * d > 0.0 && w > 0.0).then(|| ((x - k * d).ln(), w.ln())))
            .collect();
        line_fit(&lg?)
    };
    let rss = |k: f64| -> f64 {
        line_at(k).map_or(f64::INFINITY, |l| {
            pts.iter()
                .map(|&(x, w)| (w.ln() - l.intercept - l.slope * (x - k * d).ln()).powi(2))
                .sum()
        })
    };
    let k_max = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min) / d - 0.05;
    let (mut a, mut b) = (0.0, k_max.max(0.0));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let (c, e) = (b - g * (b - a), a + g * (b - a));
        if rss(c) < rss(e) {
            b = e;
        } else {
            a = c;
        }
    }
    let k = 0.5 * (a + b);
    let best = line_at(k)?;
    let limit = rss(k) * (1.0 + 1.0 / (pts.len() as f64 - 3.0));
    let (mut lo, mut hi) = (best.slope, best.slope);
    for i in 0..=400 {
        let kk = k_max.max(0.0) * i as f64 / 400.0;
        if rss(kk) <= limit {
            if let Some(l) = line_at(kk) {
                lo = lo.min(l.slope);
                hi = hi.max(l.slope);
            }
        }
    }
    let profile = 0.5 * (hi - lo);
    Some((
        best.slope,
        (best.se_slope.powi(2) + profile.powi(2)).sqrt(),
        k,
    ))
}

// ---------------------------------------------------------------- one run

/// The steady rate of a run: a line through the cumulative discharged mass
/// against time over the discharges numbered `lo..hi` (counted from the
/// gate), with the rates of the window's two halves (is it constant?).
#[derive(Clone, Copy, Debug)]
struct Rate {
    kg_s: f64,
    first_half: f64,
    second_half: f64,
    window: (usize, usize),
}

fn rate(events: &[Discharge], lo: usize, hi: usize) -> Option<Rate> {
    let hi = hi.min(events.len());
    if hi < lo + 20 {
        return None;
    }
    let mut m = 0.0;
    let cumulative: Vec<(f64, f64)> = events
        .iter()
        .map(|e| {
            m += e.mass;
            (e.time, m)
        })
        .collect();
    let slope = |a: usize, b: usize| line_fit(&cumulative[a..b]).map(|l| l.slope);
    let mid = (lo + hi) / 2;
    Some(Rate {
        kg_s: slope(lo, hi)?,
        first_half: slope(lo, mid)?,
        second_half: slope(mid, hi)?,
        window: (lo, hi),
    })
}

/// The volume of a sphere (centre height z, radius r) between two heights.
fn sphere_slab_volume(z: f64, r: f64, lo: f64, hi: f64) -> f64 {
    // Volume of the part below height h: a cap integral.
    let below = |h: f64| {
        let t = (h - (z - r)).clamp(0.0, 2.0 * r);
        PI * t * t * (3.0 * r - t) / 3.0
    };
    below(hi) - below(lo)
}

/// Bulk density of the settled fill at the gate opening: the sphere volume
/// (cut exactly at the slab faces) in the slab from 2 d above the floor to
/// 3 d below the bed surface (the 99th percentile of the centre heights),
/// over the slab's volume (the whole cross-section `area`), times the
/// particle density.
fn bulk_density(run: &Finished, gate: f64, area: f64) -> Result<(f64, f64, f64), Failure> {
    let snaps = run.snapshots()?;
    let snap = snaps
        .iter()
        .min_by(|a, b| (a.time - gate).abs().total_cmp(&(b.time - gate).abs()))
        .ok_or_else(|| {
            Failure::Stopped(format!(
                "{}: trace.csv has no snapshot\n  fix: delete {} and run the suite again",
                run.dir.display(),
                run.dir.display()
            ))
        })?;
    let mut z: Vec<f64> = snap.positions.iter().map(|p| p[2]).collect();
    z.sort_by(f64::total_cmp);
    let top = z[((z.len() as f64 * 0.99) as usize).min(z.len() - 1)] + 0.5 * D;
    let (lo, hi) = (2.0 * D, top - 3.0 * D);
    let zmax = z[z.len() - 1];
    if hi <= lo + D {
        return Ok((f64::NAN, top, zmax));
    }
    let solid: f64 = z
        .iter()
        .map(|&zc| sphere_slab_volume(zc, 0.5 * D, lo, hi))
        .sum();
    Ok((RHO * solid / (area * (hi - lo)), top, zmax))
}

/// What a finished case gives.
struct Measured {
    rate: Rate,
    rho_b: f64,
    bed_top: f64,
}

fn finished<'a>(runs: &'a Runs, name: &str, checks: &mut Vec<Check>) -> Option<&'a Finished> {
    match runs.get(name) {
        Some(r) if r.status().starts_with("finished") => Some(r),
        Some(r) => {
            checks.push(Check::assert(
                format!("{} ran to its end", r.name),
                "finished".into(),
                format!(
                    "{} (scene: {}; see {}/summary.json)",
                    r.status(),
                    r.origin,
                    r.dir.display()
                ),
                false,
            ));
            None
        }
        None => {
            checks.push(Check::assert(
                format!("{name} ran"),
                "a run".into(),
                "missing".into(),
                false,
            ));
            None
        }
    }
}

/// Rate over discharges [lo, hi) of a box case, with its bulk density.
fn measure(
    runs: &Runs,
    name: &str,
    b: &FlatBox,
    window: (usize, usize),
    checks: &mut Vec<Check>,
) -> Result<Option<Measured>, Failure> {
    let Some(run) = finished(runs, name, checks) else {
        return Ok(None);
    };
    let events = run.discharges()?;
    let Some(rate) = rate(&events, window.0, window.1) else {
        checks.push(Check::assert(
            format!("{name} discharged enough for a rate"),
            format!("at least {} discharges", window.0 + 20),
            format!("{}", events.len()),
            false,
        ));
        return Ok(None);
    };
    let (rho_b, bed_top, _) = bulk_density(run, b.settle, b.width * b.depth)?;
    Ok(Some(Measured {
        rate,
        rho_b,
        bed_top,
    }))
}

/// The window of a series case: from 5 % of the fill to half of it, or to
/// 95 % of what left in the run.
fn series_window(count: usize, discharged: usize) -> (usize, usize) {
    let lo = (count / 20).max(20);
    (lo, (count / 2).min(discharged * 19 / 20))
}

// ---------------------------------------------------------------- analysis

const COMMAND: &str = "`dem-validate suite --only beverloo`";

struct SeriesOut {
    body: String,
    checks: Vec<Check>,
    metrics: Vec<Metric>,
}

/// Cases 1 and 2: one outlet kind over several sizes.
fn series(ctx: &Ctx, p: &Plan, runs: &Runs, slot: bool) -> Result<SeriesOut, Failure> {
    let (kind, sizes, n0) = if slot {
        ("slot", &p.slot_sizes, 1.5)
    } else {
        ("square", &p.square_sizes, 2.5)
    };
    let mut checks = Vec::new();
    let mut metrics = Vec::new();
    let mut body = String::new();
    let mut pts = Vec::new();
    let mut rho_all = Vec::new();
    let _ = writeln!(
        body,
        "| D/d | packing | window (discharges) | rate W (kg/s) | first / second half (kg/s) | \
         bulk density (kg/m^3) | bed top (m) | run |\n|---|---|---|---|---|---|---|---|"
    );
    let mut example = None;
    for &s in sizes {
        let mut rates = Vec::new();
        for packing in 1..=p.series_packings {
            let (name, b) = if slot {
                slot_case(p, s, packing)
            } else {
                square_case(p, s, packing)
            };
            example.get_or_insert_with(|| b.clone());
            let discharged = runs
                .get(&name)
                .and_then(|r| r.number(&["discharged_count"]))
                .unwrap_or(0.0) as usize;
            let window = series_window(b.count, discharged);
            let Some(m) = measure(runs, &name, &b, window, &mut checks)? else {
                continue;
            };
            let _ = writeln!(
                body,
                "| {s:.1} | {packing} | {}..{} | {:.4} | {:.4} / {:.4} | {:.0} | {:.3} | `{name}` |",
                m.rate.window.0,
                m.rate.window.1,
                m.rate.kg_s,
                m.rate.first_half,
                m.rate.second_half,
                m.rho_b,
                m.bed_top
            );
            metrics.push(Metric {
                key: format!("beverloo/{kind}-D{s:.1}/rate_kg_s"),
                packing,
                value: m.rate.kg_s,
                floor: RUN_TO_RUN_FLOOR * m.rate.kg_s.abs(),
            });
            let drift = (m.rate.second_half - m.rate.first_half) / m.rate.kg_s;
            // The quick beds are too small for halves of a window to agree
            // better than their noise: the check is the full form's.
            if !ctx.quick {
                checks.push(Check::report(
                    format!("{kind} D = {s:.1} d, p{packing}: the rate is steady over its window"),
                    "halves within 10 %".into(),
                    format!("{:+.1} %", 100.0 * drift),
                    drift.abs() <= 0.10,
                ));
            }
            rates.push(m.rate.kg_s);
            if m.rho_b.is_finite() {
                rho_all.push(m.rho_b);
            }
        }
        if !rates.is_empty() {
            pts.push((s * D, mean_sd(&rates).0));
        }
    }
    let (rho_b, rho_sd) = if rho_all.is_empty() {
        (SIZING_SOLID_FRACTION * RHO, 0.0)
    } else {
        mean_sd(&rho_all)
    };
    let depth = if slot { p.slot_box.1 } else { 0.0 };
    let scale = if slot {
        rho_b * depth * G.sqrt()
    } else {
        rho_b * G.sqrt()
    };
    let b = example.expect("a series has sizes");
    let _ = writeln!(
        body,
        "\nScenes: {} (D varied; run lengths: about half the fill at a rate guessed from Beverloo \
         with C' = 1 or C = 0.58 and k = 1.5, clamped to {}..{} s; the guess only sizes the runs). \
         Command: {COMMAND}{}.\n",
        b.describe(),
        0.3,
        p.max_discharge,
        if ctx.quick { " --quick" } else { "" }
    );
    let _ = writeln!(
        body,
        "Rate: least-squares slope of the discharged mass against time over the discharges \
         numbered from 5 % of the fill to half of it (or to 95 % of what left in the run): the \
         start transient is skipped and the bed stays deeper than half its height. The two \
         halves of the window test that the rate is constant there. Bulk density rho_b: the \
         sphere volume, cut exactly at the faces, of the slab from 2 d above the floor to 3 d \
         below the bed surface (the 99th percentile of the sphere tops) at the gate opening, \
         over the slab's volume (the whole cross-section, wall layers included), times 1150 \
         kg/m^3; mean over the runs: {rho_b:.0} +- {rho_sd:.0} kg/m^3 (solid fraction {:.3}).\n",
        rho_b / RHO
    );
    let fit = beverloo_fit(&pts, n0, scale, D);
    let grows = pts.windows(2).all(|w| w[1].1 > w[0].1);
    checks.push(Check::assert(
        format!("{kind}: the rate grows with the outlet size"),
        "increasing in D".into(),
        pts.iter()
            .map(|p| format!("{:.3}", p.1))
            .collect::<Vec<_>>()
            .join(" < "),
        grows && pts.len() == sizes.len(),
    ));
    let Some(fit) = fit else {
        checks.push(Check::assert(
            format!("{kind}: Beverloo fit"),
            "a fit over the outlet sizes".into(),
            format!("{} usable sizes", pts.len()),
            false,
        ));
        return Ok(SeriesOut {
            body,
            checks,
            metrics,
        });
    };
    let (cname, law, published) = if slot {
        (
            "C'",
            "W = C' rho_b L sqrt(g) (D - k d)^(3/2), L = the slot length = the box depth",
            "for quasi-2D silos and slots the published C' is of order 1 (roughly 0.6 to 1.1 \
             by author, with the same rho_b convention) and k of order 1 to 2.5",
        )
    } else {
        (
            "C",
            "W = C rho_b sqrt(g) (D_h - k d)^(5/2), D_h = 4 A / P = D, Beverloo's hydraulic \
             diameter of the square hole (an area-equivalent circle, D_A = 2 D / sqrt(pi) = 1.128 D, \
             would give another C and k)",
            "commonly quoted for circular orifices and spheres: C about 0.58 and k about 1.5; the \
             literature spread is wide (C about 0.5 to 0.7, k about 1 to 3, by material and range \
             of D/d)",
        )
    };
    let _ = writeln!(
        body,
        "Fit of {law}: least squares of W^(1/{n0}) against D (a line a (D - k d)); \
         {cname} = a^{n0} / ({}), standard errors propagated from the line's covariance: \
         **{cname} = {:.3} +- {:.3}, k = {:.2} +- {:.2}** ({} sizes, one mean rate each). \
         For comparison, {published}: reported, not asserted.\n",
        if slot {
            "rho_b L sqrt(g)"
        } else {
            "rho_b sqrt(g)"
        },
        fit.constant,
        fit.se_constant,
        fit.k,
        fit.se_k,
        pts.len()
    );
    checks.push(Check::report(
        format!("{kind}: Beverloo {cname}, k"),
        if slot {
            "C' of order 1, k 1..2.5 (literature, wide)".into()
        } else {
            "C about 0.58, k about 1.5 (literature, wide)".into()
        },
        format!(
            "{cname} = {:.3} +- {:.3}, k = {:.2} +- {:.2}",
            fit.constant, fit.se_constant, fit.k, fit.se_k
        ),
        fit.k > 0.0 && fit.k < 3.0,
    ));
    if let Some((n, se_n)) = free_exponent(&pts, fit.k, fit.se_k, D) {
        let _ = writeln!(
            body,
            "Exponent with k from the fit above: least squares of ln W against ln(D - k d); \
             its uncertainty adds the fit's standard error and the change of n over k +- se_k: \
             n = {n:.2} +- {se_n:.2} against {n0} (reported: this k came from a fit that fixed \
             the exponent at {n0}, so it leans towards it).\n"
        );
    }
    match joint_exponent(&pts, D) {
        Some((n, se_n, k)) => {
            let margin = (2.0 * se_n).max(0.1 * n0);
            let _ = writeln!(
                body,
                "Exponent and k fitted together (k minimises the residual of the log-log line; \
                 the uncertainty adds the line's standard error of n and the range of n over \
                 the k within one standard error of the best residual): **n = {n:.2} +- \
                 {se_n:.2}** (k = {k:.2}) against {n0}. Asserted: |n - {n0}| <= max(2 se_n, \
                 10 % of {n0}) = {margin:.2}.\n"
            );
            checks.push(Check::assert(
                format!("{kind}: Beverloo exponent (n and k fitted together)"),
                format!("{n0} within max(2 se, 10 %) = {margin:.2}"),
                format!("{n:.2} +- {se_n:.2}, k = {k:.2} ({} sizes)", pts.len()),
                (n - n0).abs() <= margin,
            ));
        }
        None => {
            let _ = writeln!(
                body,
                "The exponent is not fitted with k free: {} sizes, and a free k needs at least \
                 4 (the full suite has them).\n",
                pts.len()
            );
        }
    }
    let file = format!("beverloo-{kind}.svg");
    let lin: Vec<(f64, f64)> = pts
        .iter()
        .map(|&(x, w)| (x / D, w.powf(1.0 / n0)))
        .collect();
    let x_end = pts.iter().map(|p| p.0).fold(0.0, f64::max) * 1.05;
    let x_start = fit.k * D;
    let line = vec![
        (x_start / D, 0.0),
        (x_end / D, fit.line.slope * x_end + fit.line.intercept),
    ];
    let chart_path = ctx.report.join(&file);
    chart::fit_chart(
        &chart_path,
        &format!("Beverloo, {kind} outlet: W^(1/{n0}) against D"),
        (
            "outlet size D / d",
            &format!("W^(1/{n0}) ((kg/s)^(1/{n0}))"),
        ),
        &[("runs".into(), lin)],
        &[(
            format!("fit: {cname} = {:.3}, k = {:.2}", fit.constant, fit.k),
            line,
        )],
    )
    .map_err(|e| Failure::Stopped(format!("{}: chart not written: {e}", chart_path.display())))?;
    let _ = writeln!(body, "Chart: [{file}]({file}).\n");
    Ok(SeriesOut {
        body,
        checks,
        metrics,
    })
}

/// Case 3: one slot, several fill heights.
fn heights(ctx: &Ctx, p: &Plan, runs: &Runs) -> Result<SeriesOut, Failure> {
    let mut checks = Vec::new();
    let mut metrics = Vec::new();
    let mut body = String::new();
    let shallow = height_count(p, p.heights[0]);
    // The same discharges of every fill: while the shallowest still holds
    // more than half of its spheres.
    let window = ((shallow / 20).max(10), shallow / 2);
    let _ = writeln!(
        body,
        "| fill height / box width | spheres | packing | rate W over discharges {}..{} (kg/s) | \
         bed top (m) | run |\n|---|---|---|---|---|---|",
        window.0, window.1
    );
    let mut per_height = Vec::new();
    let mut example = None;
    for &h in &p.heights {
        let mut rates = Vec::new();
        for packing in 1..=ctx.packings {
            let (name, b) = height_case(p, h, packing);
            example.get_or_insert_with(|| b.clone());
            let Some(m) = measure(runs, &name, &b, window, &mut checks)? else {
                continue;
            };
            let _ = writeln!(
                body,
                "| {h:.1} | {} | {packing} | {:.4} | {:.3} | `{name}` |",
                b.count, m.rate.kg_s, m.bed_top
            );
            metrics.push(Metric {
                key: format!("beverloo/height-H{h:.1}/rate_kg_s"),
                packing,
                value: m.rate.kg_s,
                floor: RUN_TO_RUN_FLOOR * m.rate.kg_s.abs(),
            });
            rates.push(m.rate.kg_s);
        }
        if !rates.is_empty() {
            let (m, sd) = mean_sd(&rates);
            // Standard error of the mean: the measured spread, at least the
            // LIGGGHTS seeds' relative spread of one run.
            let se = sd.max(PACKING_SPREAD * m) / (rates.len() as f64).sqrt();
            per_height.push((h, m, se));
        }
    }
    let b = example.expect("heights are given");
    let _ = writeln!(
        body,
        "\nScenes: {} (the sphere count sets the height; heights {:?} box widths at solid \
         fraction 0.6). Command: {COMMAND}{}. The rate is measured over the same discharges in \
         every fill, while the shallowest still holds more than half of its spheres.\n",
        b.describe(),
        p.heights,
        if ctx.quick { " --quick" } else { "" }
    );
    let deep: Vec<&(f64, f64, f64)> = per_height.iter().filter(|x| x.0 >= 1.0).collect();
    for pair in deep.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let tol = 3.0 * (a.2 * a.2 + b.2 * b.2).sqrt();
        checks.push(Check::assert(
            format!(
                "fill height: the rate is the same at {:.1} and {:.1} box widths",
                a.0, b.0
            ),
            format!("difference within 3 combined standard errors = {tol:.4} kg/s"),
            format!("{:.4} vs {:.4} kg/s", a.1, b.1),
            (a.1 - b.1).abs() <= tol,
        ));
    }
    if let (Some(s), Some(d)) = (per_height.first(), per_height.last()) {
        let _ = writeln!(
            body,
            "Shallowest ({:.1} widths) against deepest ({:.1} widths): {:.4} against {:.4} kg/s \
             ({:+.1} %), reported. The deep fills are compared within 3 combined standard errors \
             of their means; a run's standard error is its packings' spread, at least the \
             LIGGGHTS seeds' 3.7 % of one run (22 / 596 p/s, docs/reference/peer-codes.md section 1), over \
             sqrt(packings).\n",
            s.0,
            d.0,
            s.1,
            d.1,
            100.0 * (s.1 / d.1 - 1.0)
        );
    }
    Ok(SeriesOut {
        body,
        checks,
        metrics,
    })
}

/// The LIGGGHTS curve: (t, per-seed fractions).
fn read_curve() -> Result<Vec<(f64, Vec<f64>)>, Failure> {
    let text = std::fs::read_to_string(SILO_CURVE).map_err(|e| {
        Failure::BadInput(format!(
            "{SILO_CURVE}: cannot read the LIGGGHTS discharge curve: {e}\n  fix: run the suite \
             from the repository root"
        ))
    })?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.starts_with('#') || line.starts_with("t_s") || line.trim().is_empty() {
            continue;
        }
        let v: Result<Vec<f64>, _> = line.split(',').map(|f| f.trim().parse::<f64>()).collect();
        match v {
            Ok(v) if v.len() >= 4 => out.push((v[0], v[1..4].to_vec())),
            _ => {
                return Err(Failure::BadInput(format!(
                    "{SILO_CURVE}: line {} is not t, three fractions, ...\n  fix: restore it from \
                     the repository (git checkout -- {SILO_CURVE}): LIGGGHTS' curve of \
                     docs/reference/peer-codes.md section 1",
                    k + 1
                )))
            }
        }
    }
    Ok(out)
}

/// A time in s, or "not reached".
fn time_text(t: f64) -> String {
    if t.is_finite() {
        format!("{t:.2}")
    } else {
        "not reached".into()
    }
}

/// Case 4: the LIGGGHTS silo.
fn silo(ctx: &Ctx, p: &Plan, runs: &Runs) -> Result<SeriesOut, Failure> {
    let mut checks = Vec::new();
    let mut metrics = Vec::new();
    let mut body = String::new();
    let curve = read_curve()?;
    let (n0, gate, horizon) = match p.silo {
        Some((n, _, settle, discharge)) => (n, settle, discharge),
        None => (2000, 0.6, 5.0),
    };
    let (lo_f, hi_f) = if ctx.quick { (0.1, 0.3) } else { (0.1, 0.7) };
    let _ = writeln!(
        body,
        "| packing (seed) | rate over {:.0}-{:.0} % discharged (p/s) | t50 (s) | t90 (s) | left at \
         {horizon} s | bulk density (kg/m^3) | highest centre at the plug's removal (m) | run |\n|---|---|---|---|---|---|---|---|",
        100.0 * lo_f,
        100.0 * hi_f
    );
    let mut ours: Vec<[f64; 4]> = Vec::new();
    let mut series_curves = Vec::new();
    for packing in 1..=ctx.packings {
        let name = format!("beverloo/silo-p{packing}");
        let Some(run) = finished(runs, &name, &mut checks) else {
            continue;
        };
        let events = run.discharges()?;
        let counts: Vec<(f64, f64)> = events
            .iter()
            .enumerate()
            .map(|(k, e)| (e.time - gate, (k + 1) as f64))
            .collect();
        let lo = (lo_f * n0 as f64) as usize;
        let hi = ((hi_f * n0 as f64) as usize).min(counts.len());
        let Some(line) = (hi > lo + 20).then(|| line_fit(&counts[lo..hi])).flatten() else {
            checks.push(Check::assert(
                format!("{name} discharged enough for a rate"),
                format!("{hi_f} of {n0}"),
                format!("{}", counts.len()),
                false,
            ));
            continue;
        };
        let time_at = |f: f64| {
            counts
                .iter()
                .find(|c| c.1 >= f * n0 as f64)
                .map_or(f64::NAN, |c| c.0)
        };
        let left = n0 as f64 - counts.iter().filter(|c| c.0 <= horizon).count() as f64;
        let (rho_b, _, zmax) = bulk_density(run, gate, 0.01)?;
        let row = [line.slope, time_at(0.5), time_at(0.9), left];
        let _ = writeln!(
            body,
            "| {packing} ({}) | {:.1} | {} | {} | {:.0} | {rho_b:.0} | {zmax:.3} | `{name}` |",
            silo_seed(packing),
            row[0],
            time_text(row[1]),
            time_text(row[2]),
            row[3]
        );
        metrics.push(Metric {
            key: "beverloo/silo/rate_particles_s".into(),
            packing,
            value: line.slope,
            floor: RUN_TO_RUN_FLOOR * line.slope.abs(),
        });
        let mut pts = vec![(0.0, 0.0)];
        pts.extend(counts.iter().map(|c| (c.0, c.1 / n0 as f64)));
        series_curves.push((format!("ours, packing {packing}"), pts));
        ours.push(row);
    }
    let (lm, lsd) = mean_sd(&LIGGGHTS_RATES);
    let range = |v: &[f64]| {
        format!(
            "{:.2}-{:.2}",
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        )
    };
    let _ = writeln!(
        body,
        "| **LIGGGHTS 3.8** (3 seeds) | **{lm:.0} +- {lsd:.0}** | {} | {} | {} | | 0.189-0.192 | \
         docs/reference/peer-codes.md section 1 |",
        range(&LIGGGHTS_T50),
        range(&LIGGGHTS_T90),
        range(&LIGGGHTS_LEFT).replace(".00", "")
    );
    if !ours.is_empty() {
        let col = |k: usize| ours.iter().map(|r| r[k]).collect::<Vec<_>>();
        let (rm, rsd) = mean_sd(&col(0));
        let (tm, tsd) = mean_sd(&col(1));
        let (t9, t9sd) = mean_sd(&col(2));
        let (lf, lfsd) = mean_sd(&col(3));
        let _ = writeln!(
            body,
            "| **ours** (mean +- sd of {}) | **{rm:.0} +- {rsd:.0}** | {} +- {tsd:.2} | \
             {} +- {t9sd:.2} | {lf:.0} +- {lfsd:.0} | | | |\n",
            ours.len(),
            time_text(tm),
            time_text(t9)
        );
        let se = (rsd * rsd / ours.len() as f64 + lsd * lsd / 3.0).sqrt();
        let tol = 3.0 * se + MODEL_ALLOWANCE * lm;
        let comparable = !ctx.quick;
        let verdict = (rm - lm).abs() <= tol;
        checks.push(if comparable {
            Check::assert(
                "LIGGGHTS silo: flow rate over 10-70 % discharged",
                format!(
                    "{lm:.0} +- {tol:.0} p/s (3 combined standard errors + 5 % model allowance)"
                ),
                format!("{rm:.1} +- {rsd:.1} p/s"),
                verdict,
            )
        } else {
            Check::report(
                "LIGGGHTS silo, quick form (half the spheres, 10-30 %): flow rate",
                format!("{lm:.0} p/s for the full silo"),
                format!("{rm:.1} p/s"),
                verdict,
            )
        });
        if comparable {
            let (l50, l50sd) = mean_sd(&LIGGGHTS_T50);
            let tol50 = 3.0 * (tsd * tsd / ours.len() as f64 + l50sd * l50sd / 3.0).sqrt()
                + MODEL_ALLOWANCE * l50;
            checks.push(Check::report(
                "LIGGGHTS silo: t50",
                format!("{l50:.2} +- {tol50:.2} s"),
                format!("{tm:.2} s"),
                (tm - l50).abs() <= tol50,
            ));
            let (l90, l90sd) = mean_sd(&LIGGGHTS_T90);
            let tol90 = 3.0 * (t9sd * t9sd / ours.len() as f64 + l90sd * l90sd / 3.0).sqrt()
                + MODEL_ALLOWANCE * l90;
            checks.push(Check::report(
                "LIGGGHTS silo: t90",
                format!("{l90:.2} +- {tol90:.2} s"),
                format!("{t9:.2} s"),
                (t9 - l90).abs() <= tol90,
            ));
            let (ll, llsd) = mean_sd(&LIGGGHTS_LEFT);
            let tol_left = 3.0 * (lfsd * lfsd / ours.len() as f64 + llsd * llsd / 3.0).sqrt()
                + MODEL_ALLOWANCE * ll;
            checks.push(Check::report(
                "LIGGGHTS silo: left at 5 s",
                format!("{ll:.0} +- {tol_left:.0} spheres"),
                format!("{lf:.0} +- {lfsd:.0}"),
                (lf - ll).abs() <= tol_left,
            ));
        }
        let _ = writeln!(
            body,
            "Margin{}: |mean(ours) - mean(LIGGGHTS)| <= 3 sqrt(sd_ours^2 / n_ours + sd_LIGGGHTS^2 / 3) \
             + 5 % of the LIGGGHTS mean = {tol:.0} p/s; the 5 % covers the model differences below. \
             t50, t90 and the residual are reported with the same rule.\n",
            if comparable { " (asserted)" } else { " (reported only: the quick silo is half as deep and runs 0.5 s)" }
        );
    }
    let _ = writeln!(
        body,
        "Scene: `{SILO_FILE}` ({}), command {COMMAND}{}. The rate is the least-squares slope of \
         the discharged count against time, as `analyze_discharge.py` does with LIGGGHTS' samples \
         every 0.01 s; t50 and t90 are the times after the plug's removal when 50 % and 90 % of \
         the spheres have left. Bulk density as in case 1.\n\n\
         The two models: same spheres, Hooke constants (kn_pp = 2.946e4, kn_pw = 4.466e4 N/m, \
         via the material's `wall_stiffness`), damping from e = 0.4, kt = kn and gamma_t = gamma_n \
         (`CundallStrack(stiffness_ratio: 1, damping_ratio: 1)`), dt = 1e-5 s, flat planes for the \
         sides and the 16-triangle floor mesh. Differences: our random fill starts at rest \
         (LIGGGHTS inserts at -0.5 m/s); our sink removes a sphere 5 mm below the floor, when it \
         is wholly below it (LIGGGHTS counts it when its centre passes z = 0, about 0.02 s \
         earlier at the outlet's speed: t50 and t90 shift, the rate does not); our tangential \
         spring restarts when a sphere passes onto another triangle of the floor mesh; LIGGGHTS \
         builds its neighbour list with a 0.2 d skin, ours 0.1 d (no effect on forces).\n",
        LIGGGHTS_SEEDS
            .iter()
            .take(ctx.packings as usize)
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        if ctx.quick { " --quick" } else { "" }
    );
    let mut all = Vec::new();
    for k in 0..3 {
        all.push((
            format!("LIGGGHTS s{}", k + 1),
            curve.iter().map(|(t, f)| (*t, f[k])).collect::<Vec<_>>(),
        ));
    }
    all.extend(series_curves);
    let file = "beverloo-liggghts-silo.svg";
    let path = ctx.report.join(file);
    chart::discharge_chart(
        &path,
        &format!(
            "LIGGGHTS silo (ours: {} spheres; LIGGGHTS: 2000; 5 d square orifice): discharged fraction",
            p.silo.map_or(2000, |s| s.0)
        ),
        &all,
        None,
    )
    .map_err(|e| Failure::Stopped(format!("{}: chart not written: {e}", path.display())))?;
    let _ = writeln!(
        body,
        "Chart: [{file}]({file}): our discharged fraction against time after the plug's \
         removal, and LIGGGHTS' three seeds (`{SILO_CURVE}`, copied from the LIGGGHTS runs of docs/reference/peer-codes.md section 1).\n"
    );
    Ok(SeriesOut {
        body,
        checks,
        metrics,
    })
}

fn analyse(ctx: &Ctx, runs: &Runs) -> Result<Section, Failure> {
    let p = plan(ctx);
    let mut body = String::from(
        "Beverloo's law for flat-bottomed containers (docs/reference/closed-forms.md, \
         \"Hopper discharge\"): the rate grows as (D - k d)^(3/2) for a long slot and \
         (D - k d)^(5/2) for an orifice, and does not depend on the fill height once the fill \
         is deep. Spheres throughout: d = 1 cm, 1150 kg/m^3, e = 0.4, mu 0.35 (particles) / \
         0.30 (walls), the LIGGGHTS silo's Hooke constants (kn_pp = 2.946e4 N/m, 22 steps per \
         contact at dt = 1.5e-5 s in cases 1-3 and 33 at 1e-5 s in case 4), Cundall-Strack \
         tangential spring with kt = kn. Only the exponents, the growth with D, the height \
         independence and the LIGGGHTS rate are asserted; the constants are reported.\n\n",
    );
    let mut checks = Vec::new();
    let mut metrics = Vec::new();
    let parts = [
        (
            "### 4.1 Long slot, quasi-2D box",
            series(ctx, &p, runs, true)?,
        ),
        (
            "### 4.2 Square orifice, 3D box",
            series(ctx, &p, runs, false)?,
        ),
        ("### 4.3 Fill height", heights(ctx, &p, runs)?),
        (
            "### 4.4 The LIGGGHTS silo (docs/reference/peer-codes.md section 1)",
            silo(ctx, &p, runs)?,
        ),
    ];
    for (title, part) in parts {
        let _ = writeln!(body, "{title}\n\n{}", part.body);
        checks.extend(part.checks);
        metrics.extend(part.metrics);
    }
    body.push_str(&super::section::check_table(&checks));
    Ok(Section {
        title: "4. Beverloo's law and the LIGGGHTS silo".into(),
        body,
        checks,
        metrics,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_recovers_a_known_law() {
        let (c, k, d) = (1.1, 1.4, 0.01);
        let scale = 650.0 * 0.05 * G.sqrt();
        for (n, cc) in [(1.5, c), (2.5, 0.58)] {
            let pts: Vec<(f64, f64)> = [3.0, 4.5, 6.0, 8.5, 12.0]
                .iter()
                .map(|&s: &f64| (s * d, cc * scale * (s * d - k * d).powf(n)))
                .collect();
            let f = beverloo_fit(&pts, n, scale, d).unwrap();
            assert!((f.constant - cc).abs() < 1e-9 * cc, "{f:?}");
            assert!((f.k - k).abs() < 1e-9, "{f:?}");
            assert!(f.se_k < 1e-9 && f.se_constant < 1e-9);
            let (n_fit, se) = free_exponent(&pts, f.k, f.se_k, d).unwrap();
            assert!((n_fit - n).abs() < 1e-9 && se < 1e-9);
            let (n_joint, _, k_joint) = joint_exponent(&pts, d).unwrap();
            assert!(
                (n_joint - n).abs() < 1e-4 && (k_joint - k).abs() < 1e-3,
                "{n_joint} {k_joint}"
            );
        }
    }

    #[test]
    fn the_fit_gives_honest_errors_with_noise() {
        // 2 % noise, alternating: the errors are of that order, the truth is inside 3 se.
        let (c, k, d, n) = (0.58, 1.5, 0.01, 2.5);
        let pts: Vec<(f64, f64)> = [4.0, 5.0, 6.5, 8.0, 10.0]
            .iter()
            .enumerate()
            .map(|(i, &s): (usize, &f64)| {
                let noise = if i % 2 == 0 { 1.02 } else { 0.98 };
                (s * d, noise * c * (s * d - k * d).powf(n))
            })
            .collect();
        let f = beverloo_fit(&pts, n, 1.0, d).unwrap();
        assert!(f.se_k > 0.0 && (f.k - k).abs() < 3.0 * f.se_k, "{f:?}");
        assert!((f.constant - c).abs() < 3.0 * f.se_constant, "{f:?}");
        let (n_fit, se) = free_exponent(&pts, f.k, f.se_k, d).unwrap();
        assert!(se > 0.0 && (n_fit - n).abs() < 3.0 * se, "{n_fit} +- {se}");
        let (n_joint, se_joint, k_joint) = joint_exponent(&pts, d).unwrap();
        assert!(
            (n_joint - n).abs() < 3.0 * se_joint && (k_joint - k).abs() < 1.0,
            "{n_joint} +- {se_joint}, k {k_joint}"
        );
    }

    #[test]
    fn a_slab_cuts_a_sphere_exactly() {
        let r = 0.5;
        let v = 4.0 / 3.0 * PI * r * r * r;
        assert!((sphere_slab_volume(0.0, r, -1.0, 1.0) - v).abs() < 1e-12);
        assert!((sphere_slab_volume(0.0, r, 0.0, 1.0) - 0.5 * v).abs() < 1e-12);
        assert_eq!(sphere_slab_volume(3.0, r, 0.0, 1.0), 0.0);
    }

    #[test]
    fn the_liggghts_silo_scene_loads_with_its_constants() {
        let text = include_str!("../../../data/scenes/liggghts-silo.ron");
        let scene = Scene::from_ron(text, SILO_FILE).unwrap_or_else(|e| panic!("{e}"));
        let model =
            dem_core::Model::from_scene(&scene, SILO_FILE).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(model.particles.len(), 2000);
        assert_eq!(scene.materials[0], sphere_material());
    }

    #[test]
    fn the_box_scenes_load() {
        let p = plan(&Ctx {
            quick: true,
            report: "/tmp".into(),
            work: "/tmp".into(),
            jobs: 1,
            packings: 1,
            run: false,
        });
        for (_, b) in [
            slot_case(&p, 3.0, 1),
            square_case(&p, 4.0, 1),
            height_case(&p, 2.0, 1),
        ] {
            let scene = flat_box(&b);
            dem_core::Model::from_scene(&scene, "test").unwrap_or_else(|e| panic!("{e}"));
        }
    }
}
