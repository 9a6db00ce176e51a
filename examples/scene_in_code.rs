//! Build a scene in code, without a file: a box of planes, 400 beads on a
//! jittered lattice, settled under gravity until nothing moves.
//!
//! ```text
//! cargo run --release -p dem-cpu --example scene_in_code
//! ```

use dem_core::ending::StillWatch;
use dem_core::physics::material::{Material, Stiffness};
use dem_core::scene::{ParticleSource, Region, Scene, Shape, Wall, WallShape};
use dem_core::{Backend, Fields, Model};
use dem_cpu::{CpuBackend, CpuOptions};
use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    let height = settle(400)?;
    println!("the bed settled {height:.4} m high");
    Ok(())
}

/// A box 6 cm square; returns the settled bed's height (its highest bead's top).
fn settle(count: usize) -> Result<f64, Box<dyn Error>> {
    let half = 0.03;
    let plane = |name: &str, point: [f64; 3], normal: [f64; 3]| Wall {
        name: name.into(),
        shape: WallShape::Plane { point, normal },
        removed_at: None,
        material: None, // the beads' wall_friction against it
        motion: None,   // fixed
    };
    let scene = Scene {
        name: "box-in-code".into(),
        description: "beads settling in a box, built in code".into(),
        gravity: [0.0, 0.0, -9.81],
        time_step: None, // chosen from the shortest contact, and the reason kept
        end_time: 2.0,
        integrator: Default::default(),
        output: Default::default(),
        materials: vec![Material {
            name: "glass".into(),
            density: 2500.0,
            restitution: 0.5,
            friction: 0.4,
            wall_friction: 0.3,
            stiffness: Stiffness::Normal(1e4),
            wall_stiffness: None,
            rolling_friction: 0.0,
        }],
        contact: Default::default(),
        particles: vec![ParticleSource::Lattice {
            count,
            shape: Some(Shape::Sphere { radius: 0.002 }),
            sizes: None,
            material: "glass".into(),
            region: Region {
                min: [-half, -half, 0.0],
                max: [half, half, 0.1],
            },
            gap: 0.2,
            random_speed: 0.05,
            seed: 7,
        }],
        walls: vec![
            plane("floor", [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            plane("x-", [-half, 0.0, 0.0], [1.0, 0.0, 0.0]),
            plane("x+", [half, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            plane("y-", [0.0, -half, 0.0], [0.0, 1.0, 0.0]),
            plane("y+", [0.0, half, 0.0], [0.0, -1.0, 0.0]),
        ],
        sinks: Vec::new(),
        hopper: None,
        gate: None,
        outside_walls_allowed: false,
        limits: Default::default(),
        // The default: end once every bead is slower than 1 % of sqrt(g d) for 0.1 s.
        end_when_still: Some(Default::default()),
    };
    // The same checks as a file gets; "in code" names the scene in messages.
    let model = Model::from_scene(&scene, "in code")?;
    if let Some(r) = &model.time_step_report {
        println!("{}", r.reason());
    }
    let mut sim = CpuBackend::<f64>::new(&model, CpuOptions::default())?;
    let mut watch = StillWatch::new(&model);
    let every = (model.output.interval / model.time_step).round() as u64;
    while sim.query(Fields::NONE).summary.time < model.end_time {
        sim.step(every)?;
        if watch.as_mut().is_some_and(|w| w.still(&sim)) {
            break;
        }
    }
    let s = sim.query(Fields {
        positions: true,
        ..Fields::NONE
    });
    println!(
        "t = {:.2} s: {} beads, {} contacts, KE {:.2e} J",
        s.summary.time, s.summary.particles, s.summary.contacts, s.summary.kinetic_energy
    );
    let top = s.positions.iter().map(|p| p[2]).fold(0.0, f64::max) + 0.002;
    Ok(top)
}

// `cargo test` runs the example. 400 beads of d = 4 mm hold a solid volume
// V = 400 (pi/6) d^3 = 1.34e-5 m^3; on the box's 0.06^2 m^2 at a random packing
// fraction between close (0.64) and loose (0.55; 0.50 allows for the looser
// layers at the walls) the bed stands V / (A phi) = 5.8 to 7.4 mm, and its
// highest bead's top lies at most one diameter above that.
#[test]
fn the_example_settles_a_bed() {
    let h = settle(400).unwrap();
    assert!((0.0058..0.0114).contains(&h), "height {h} m");
}
