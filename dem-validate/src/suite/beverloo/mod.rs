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

mod fits;
mod liggghts_silo;
mod outlets;
mod rates;
mod scenes;

use fits::*;
use liggghts_silo::*;
use outlets::*;
use rates::*;
use scenes::*;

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

// ---------------------------------------------------------------- one run

// ---------------------------------------------------------------- analysis

const COMMAND: &str = "`dem-validate suite --only beverloo`";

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
