//! The stability map's scenes, built in code through one helper ([`scene`]),
//! and the model of a scene at any step, the load check's limit aside
//! ([`model_at`]).

use dem_core::physics::material::{Material, Stiffness};
use dem_core::scene::{
    ContactModel, Integrator, Limits, Output, ParticleSource, PlatonicSolid, PolyhedronSize, Scene,
    Shape, Wall, WallShape,
};
use dem_core::verify::Impact;
use dem_core::Model;
use nalgebra::{UnitQuaternion, Vector3};

/// The lab bead's values: 4 mm radius, 1600 kg/m^3, K_n = 3.2e5 N/m.
pub const R: f64 = 0.004;
pub const RHO: f64 = 1600.0;
pub const K: f64 = 3.2e5;
/// The dodecahedron's circumradius: the lab particle's (docs/reference/lab-hopper.md).
pub const DODECA_R: f64 = 4.95e-3;

/// The particle shapes of the map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Body {
    Sphere,
    Dodecahedron,
}

impl Body {
    pub const ALL: [Body; 2] = [Body::Sphere, Body::Dodecahedron];
    pub fn label(self) -> &'static str {
        match self {
            Body::Sphere => "sphere",
            Body::Dodecahedron => "dodecahedron",
        }
    }
    pub fn shape(self) -> Shape {
        match self {
            Body::Sphere => Shape::Sphere { radius: R },
            Body::Dodecahedron => Shape::Platonic {
                solid: PlatonicSolid::Dodecahedron,
                size: PolyhedronSize::Circumradius(DODECA_R),
            },
        }
    }
    /// Mass (kg), and the distance from the centre to a face (a sphere: its radius).
    pub fn mass_and_half_width(self) -> (f64, f64) {
        match self {
            Body::Sphere => (RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3), R),
            Body::Dodecahedron => {
                let s = dem_core::model::shapes::resolve(
                    &self.shape(),
                    "stability",
                    std::path::Path::new("."),
                )
                .expect("the dodecahedron resolves");
                let poly = &s.polyhedron().expect("a polyhedron").geometry;
                (RHO * s.volume(), poly.inscribed_radius)
            }
        }
    }
    /// An orientation that turns a face to +x (a sphere: the identity), and
    /// its mirror through x = 0 (the same body turned by pi about x).
    pub fn face_to_x(self) -> (UnitQuaternion<f64>, UnitQuaternion<f64>) {
        match self {
            Body::Sphere => (UnitQuaternion::identity(), UnitQuaternion::identity()),
            Body::Dodecahedron => {
                let s = dem_core::model::shapes::resolve(
                    &self.shape(),
                    "stability",
                    std::path::Path::new("."),
                )
                .expect("the dodecahedron resolves");
                let poly = &s.polyhedron().expect("a polyhedron").geometry;
                let q = UnitQuaternion::rotation_between(&poly.faces[0].normal, &Vector3::x())
                    .expect("a face normal");
                let mirror = UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0) * q;
                (q, mirror)
            }
        }
    }
    /// A face turned to -z (resting flat on a floor).
    pub fn face_down(self) -> UnitQuaternion<f64> {
        let (q, _) = self.face_to_x();
        UnitQuaternion::rotation_between(&Vector3::x(), &-Vector3::z()).expect("a quarter turn") * q
    }
}

/// The lab bead (`RHO`, `K`) of restitution `e` and friction `mu`.
pub fn material(e: f64, mu: f64) -> Material {
    let m = Material::bead(e, mu);
    assert_eq!((m.density, m.stiffness), (RHO, Stiffness::Normal(K)));
    m
}

pub fn particle(body: Body, p: [f64; 3], v: [f64; 3], q: UnitQuaternion<f64>) -> ParticleSource {
    let q = q.quaternion();
    ParticleSource::Particle {
        shape: body.shape(),
        material: "bead".into(),
        position: p,
        velocity: v,
        angular_velocity: [0.0; 3],
        orientation: [q.w, q.i, q.j, q.k],
    }
}

pub fn wall(name: &str, shape: WallShape) -> Wall {
    Wall {
        name: name.into(),
        shape,
        removed_at: None,
        material: None,
        motion: None,
    }
}

pub fn floor() -> Wall {
    wall(
        "floor",
        WallShape::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        },
    )
}

/// A floor and four side walls whose faces stand `at` from the z axis.
pub fn open_box(at: f64) -> Vec<Wall> {
    let mut walls = vec![floor()];
    for (name, normal) in [
        ("x-", [1.0, 0.0, 0.0]),
        ("x+", [-1.0, 0.0, 0.0]),
        ("y-", [0.0, 1.0, 0.0]),
        ("y+", [0.0, -1.0, 0.0]),
    ] {
        let point = [-normal[0] * at, -normal[1] * at, 0.0];
        walls.push(wall(name, WallShape::Plane { point, normal }));
    }
    walls
}

/// The one place the map writes a `Scene`: everything else takes its defaults.
pub fn scene(
    dt: f64,
    gravity: [f64; 3],
    material: Material,
    particles: Vec<ParticleSource>,
    walls: Vec<Wall>,
) -> Scene {
    Scene {
        name: "stability".into(),
        description: String::new(),
        gravity,
        time_step: Some(dt),
        end_time: 1.0,
        integrator: Integrator::default(),
        output: Output::default(),
        materials: vec![material],
        contact: ContactModel::default(),
        particles,
        walls,
        sinks: vec![],
        hopper: None,
        gate: None,
        outside_walls_allowed: false,
        limits: Limits::default(),
        end_when_still: None,
    }
}

/// The binary contact time of the map's material at restitution `e`, for
/// bodies of mass `m` (the pair's, or on a wall).
pub fn contact_time(m_eff: f64, e: f64) -> f64 {
    Impact::new(K, m_eff, e).contact_time()
}

/// The scene as a model stepping `dt` with `integrator`. The load check
/// refuses fewer than 5 steps per contact (model/checks.rs): such a model is
/// built at a legal step (a tenth of `tc`) and its `time_step` set after the
/// checks, which a user cannot do (those rows are outside what a scene may run).
pub fn model_at(scene: &Scene, dt: f64, tc: f64, integrator: Integrator) -> Result<Model, String> {
    let mut legal = scene.clone();
    legal.time_step = Some(dt.min(0.1 * tc));
    legal.integrator = integrator;
    let mut model = Model::from_scene(&legal, "stability").map_err(|e| e.to_string())?;
    model.time_step = dt;
    Ok(model)
}
