//! The closed-form questions: the restitution of a head-on binary impact and
//! of a bead on a plane, with the bead of the lab hopper (data/scenes/
//! hopper-60-spheres.ron: its density, stiffness and e), measured through any
//! backend, every phase of first touch in one run.

use super::plan::{Engine, Question, Setting};
use super::{set_time_step, stopped};
use crate::{Failure, Precision};
use dem_core::physics::contact_law::NormalModel;
use dem_core::physics::material::{Material, Stiffness};
use dem_core::scene::{
    ContactModel, Limits, Output, ParticleSource, PolyhedronContact, Scene, Shape, Wall, WallShape,
};
use dem_core::verify::Impact;
use dem_core::{Backend, Model};
use dem_cpu::{CpuBackend, CpuOptions};
use dem_gpu::device::Gpu;
use dem_gpu::GpuBackend;
use std::time::Instant;

const BEAD_FILE: &str = "data/scenes/hopper-60-spheres.ron";
const BEAD_SCENE: &str = include_str!("../../../data/scenes/hopper-60-spheres.ron");
/// Approach speed of each body, m/s (a drop of about 1.3 cm).
const V0: f64 = 0.5;
/// The stepping is repeated until it has taken this long, so that a cost of a
/// few microseconds is not a clock's rounding.
const TIMED_AT_LEAST: f64 = 0.05;

/// The lab hopper's bead and its radius.
fn bead() -> Result<(Material, f64), Failure> {
    let scene = Scene::from_ron(BEAD_SCENE, BEAD_FILE)?;
    let radius = match scene.hopper.as_ref().and_then(|h| h.fill.shape.as_ref()) {
        Some(Shape::Sphere { radius }) => *radius,
        _ => {
            return Err(Failure::BadInput(format!(
                "{BEAD_FILE}: the pareto impacts need a hopper filled with spheres"
            )))
        }
    };
    let mut m = scene.materials[0].clone();
    // Head-on impacts have no tangential motion; no rolling either.
    m.rolling_friction = 0.0;
    Ok((m, radius))
}

/// The closed-form restitution of the linear law: the material's e.
pub fn restitution() -> Result<f64, Failure> {
    Ok(bead()?.0.restitution)
}

/// Two beads closing at 2 V0 on the x axis, or one falling at V0 onto a
/// floor at z = 0; no gravity, so that only the contact acts. They start a
/// gap apart that closes `phase` (0..1) of the way into the first step: the
/// first touch falls at that phase of a step, which the averages sweep. One
/// impact per phase, side by side 3 radii apart (none touches another), so
/// that one run answers every phase: the bodies of impact k are particles
/// 2k, 2k + 1 (pairs) or k (on the floor).
fn scene(dt: f64, on_wall: bool, phases: &[f64]) -> Result<(Scene, Impact, f64, f64), Failure> {
    let (material, r) = bead()?;
    let Stiffness::Normal(k) = material.stiffness else {
        return Err(Failure::BadInput(format!(
            "{BEAD_FILE}: the pareto impacts need a `Normal(K_n)` stiffness"
        )));
    };
    let mass = material.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let bead_at = |p: [f64; 3], v: [f64; 3]| ParticleSource::Particle {
        shape: Shape::Sphere { radius: r },
        material: material.name.clone(),
        position: p,
        velocity: v,
        angular_velocity: [0.0; 3],
        orientation: [1.0, 0.0, 0.0, 0.0],
    };
    let approach = if on_wall { V0 } else { 2.0 * V0 };
    // A square grid of impacts in the plane across the approach.
    let side = (phases.len() as f64).sqrt().ceil() as usize;
    let spot = |i: usize| (3.0 * r * (i % side) as f64, 3.0 * r * (i / side) as f64);
    let mut particles = Vec::new();
    for (i, phase) in phases.iter().enumerate() {
        let gap = phase * approach * dt;
        let (u, w) = spot(i);
        if on_wall {
            particles.push(bead_at([u, w, r + gap], [0.0, 0.0, -V0]));
        } else {
            particles.push(bead_at([-r - gap / 2.0, u, w], [V0, 0.0, 0.0]));
            particles.push(bead_at([r + gap / 2.0, u, w], [-V0, 0.0, 0.0]));
        }
    }
    let (walls, m_eff) = if on_wall {
        let floor = Wall {
            name: "floor".into(),
            shape: WallShape::Plane {
                point: [0.0; 3],
                normal: [0.0, 0.0, 1.0],
            },
            removed_at: None,
            material: None,
            motion: None,
        };
        (vec![floor], mass)
    } else {
        (vec![], mass / 2.0)
    };
    let closed = Impact::for_law(NormalModel::Linear, k, m_eff, material.restitution);
    let mut scene = Scene {
        name: "pareto-impact".into(),
        description: String::new(),
        gravity: [0.0; 3],
        // Set below through `set_time_step`, whatever the field's type.
        time_step: Default::default(),
        end_time: 1.0,
        output: Output::default(),
        materials: vec![material],
        contact: ContactModel {
            normal: NormalModel::Linear,
            tangential: Default::default(),
            rolling_resistance: false,
            polyhedra: PolyhedronContact::SeparatingAxis,
        },
        particles,
        walls,
        sinks: vec![],
        hopper: None,
        gate: None,
        outside_walls_allowed: false,
        limits: Limits::default(),
        integrator: Default::default(),
        end_when_still: None,
    };
    set_time_step(&mut scene, dt);
    Ok((scene, closed, r, approach))
}

/// Cost (wall s per simulated s of one impact) and the measured restitution
/// at each of `phases` phases of first touch, (k + 1/2) / phases of a step.
pub fn measure(s: &Setting, gpu: Option<&Gpu>, phases: u32) -> Result<(f64, Vec<f64>), Failure> {
    let all: Vec<f64> = (0..phases)
        .map(|k| (f64::from(k) + 0.5) / f64::from(phases))
        .collect();
    let values = run(s, gpu, &all, false)?.1;
    // The cost does not depend on the phase: timed on one impact, mid-step.
    Ok((run(s, gpu, &[0.5], true)?.0, values))
}

/// The impacts at `phases`, side by side in one run: its cost when `timed`
/// (else 0), and each impact's restitution.
fn run(
    s: &Setting,
    gpu: Option<&Gpu>,
    phases: &[f64],
    timed: bool,
) -> Result<(f64, Vec<f64>), Failure> {
    let on_wall = s.question == Question::WallImpact;
    let (scene, closed, _, approach) = scene(s.dt, on_wall, phases)?;
    let model = Model::from_scene(&scene, "pareto impact")?;
    // The first step closes the gap; twice the contact time after it, the
    // contact is over.
    let steps = 1 + (2.0 * closed.contact_time() / s.dt).ceil() as u64;
    let options = CpuOptions {
        threads: 1,
        skin: s.skin,
        pairs_once: None,
    };
    macro_rules! with_backend {
        (|$b:ident| $body:expr) => {
            match s.engine {
                Engine::Cpu(Precision::F64) => {
                    let mut $b = CpuBackend::<f64>::new(&model, options.clone())?;
                    $body
                }
                Engine::Cpu(Precision::F32) => {
                    let mut $b = CpuBackend::<f32>::new(&model, options.clone())?;
                    $body
                }
                Engine::Gpu => {
                    let gpu = gpu.ok_or_else(|| {
                        Failure::BadInput("pareto: a GPU point without a GPU".into())
                    })?;
                    let mut $b = GpuBackend::new(&model, gpu.clone())?;
                    $body
                }
            }
        };
    }
    let values = with_backend!(|b| {
        b.step(steps).map_err(|e| stopped(s, e))?;
        rebounds(&b.query(dem_core::Fields::MOTION), on_wall, approach)
    });
    // The cost is of the stepping alone, on fresh backends, repeated until
    // the clock can tell.
    let (mut wall, mut runs) = (0.0, 0u32);
    while timed && wall < TIMED_AT_LEAST {
        wall += with_backend!(|b| {
            let t = Instant::now();
            b.step(steps).map_err(|e| stopped(s, e))?;
            // The GPU queues work: a query waits for it.
            let _ = b.query(dem_core::Fields::NONE);
            t.elapsed().as_secs_f64()
        });
        runs += 1;
    }
    let cost = if timed {
        wall / (f64::from(runs) * steps as f64 * s.dt)
    } else {
        0.0
    };
    Ok((cost, values))
}

/// Each impact's rebound over its approach, from the bodies' velocities
/// after the contact (a backend reports them in its own order: `ids`).
fn rebounds(st: &dem_core::State, on_wall: bool, approach: f64) -> Vec<f64> {
    let mut v = vec![[0.0; 3]; st.ids.len()];
    for (i, &id) in st.ids.iter().enumerate() {
        v[id as usize] = st.velocities[i];
    }
    if on_wall {
        v.iter().map(|b| b[2] / approach).collect()
    } else {
        v.chunks(2)
            .map(|p| (p[1][0] - p[0][0]) / approach)
            .collect()
    }
}
