//! Small scenes built in code for the analytical tests.
#![allow(dead_code)]

use dem_core::physics::contact_law::{NormalModel, TangentialModel};
use dem_core::physics::material::{Material, Stiffness};
use dem_core::scene::{
    ContactModel, Integrator, Limits, Output, ParticleSource, PlatonicSolid, PolyhedronContact,
    PolyhedronSize, Scene, Shape, Sink, Wall, WallShape,
};
use dem_core::{Backend, Fields, Model, State};
use dem_cpu::{CpuBackend, CpuOptions};

pub const R: f64 = 0.004;
pub const RHO: f64 = 1600.0;
pub const K: f64 = 3.2e5;

pub fn mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// The lab bead (`RHO`, `K`) of restitution `e` and friction `mu`.
pub fn material(e: f64, mu: f64) -> Material {
    let m = Material::bead(e, mu);
    assert_eq!((m.density, m.stiffness), (RHO, Stiffness::Normal(K)));
    m
}

pub fn sphere(p: [f64; 3], v: [f64; 3], w: [f64; 3]) -> ParticleSource {
    ParticleSource::Particle {
        shape: Shape::Sphere { radius: R },
        material: "bead".into(),
        position: p,
        velocity: v,
        angular_velocity: w,
        orientation: [1.0, 0.0, 0.0, 0.0],
    }
}

/// A platonic solid of circumradius `r` at `p`, turned by quaternion `q` (w, x, y, z).
pub fn platonic(
    solid: PlatonicSolid,
    r: f64,
    p: [f64; 3],
    v: [f64; 3],
    q: [f64; 4],
) -> ParticleSource {
    ParticleSource::Particle {
        shape: Shape::Platonic {
            solid,
            size: PolyhedronSize::Circumradius(r),
        },
        material: "bead".into(),
        position: p,
        velocity: v,
        angular_velocity: [0.0; 3],
        orientation: q,
    }
}

pub fn floor() -> Wall {
    Wall {
        name: "floor".into(),
        shape: WallShape::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        },
        removed_at: None,
        material: None,
        motion: None,
    }
}

pub struct Setup {
    pub dt: f64,
    pub gravity: [f64; 3],
    pub material: Material,
    pub particles: Vec<ParticleSource>,
    pub walls: Vec<Wall>,
    pub normal: NormalModel,
    pub tangential: TangentialModel,
    pub rolling: bool,
    pub polyhedra: PolyhedronContact,
    pub integrator: Integrator,
    pub sinks: Vec<Sink>,
}

impl Setup {
    pub fn new(dt: f64, material: Material) -> Self {
        Self {
            dt,
            gravity: [0.0; 3],
            material,
            particles: vec![],
            walls: vec![],
            normal: NormalModel::Linear,
            tangential: TangentialModel::StickSlip,
            rolling: false,
            polyhedra: PolyhedronContact::SeparatingAxis,
            integrator: Integrator::VelocityVerlet,
            sinks: vec![],
        }
    }

    pub fn model(&self) -> Model {
        let scene = Scene {
            name: "test".into(),
            description: String::new(),
            gravity: self.gravity,
            time_step: Some(self.dt),
            end_time: 1.0,
            integrator: self.integrator,
            output: Output::default(),
            materials: vec![self.material.clone()],
            contact: ContactModel {
                normal: self.normal,
                tangential: self.tangential,
                rolling_resistance: self.rolling,
                polyhedra: self.polyhedra,
            },
            particles: self.particles.clone(),
            walls: self.walls.clone(),
            sinks: self.sinks.clone(),
            hopper: None,
            gate: None,
            outside_walls_allowed: false,
            limits: Limits::default(),
            end_when_still: None,
        };
        Model::from_scene(&scene, "test").expect("test scene is valid")
    }

    pub fn backend(&self) -> CpuBackend<f64> {
        CpuBackend::new(
            &self.model(),
            CpuOptions {
                threads: 1,
                ..Default::default()
            },
        )
        .unwrap()
    }
}

pub fn motion(b: &impl Backend) -> State {
    b.query(Fields::MOTION)
}

#[allow(unused_imports)]
pub use dem_core::verify::Impact;
