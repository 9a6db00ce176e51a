//! The benchmark bed: N spheres of the lab hopper's bead material (or N of its
//! dodecahedra) in a box
//! whose footprint grows with N so that the settled bed is always about 18
//! diameters deep, like the LIGGGHTS anchor's bed
//! (docs/reference/peer-codes.md, section 2). Used by `dem-validate bench` and the
//! criterion benches, so both time the same thing.

use crate::physics::material::Material;
use crate::scene::{
    ContactModel, Limits, Output, ParticleSource, PlatonicSolid, PolyhedronSize, Region, Scene,
    Shape, Wall, WallShape,
};

pub const RADIUS: f64 = 0.004;
/// Circumradius of the lab's dodecahedra.
pub const DODECAHEDRON_RADIUS: f64 = 0.00495;

/// What the bed is made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BedParticles {
    /// Beads of radius 4 mm, 1600 kg/m^3, mu 0.3.
    Spheres,
    /// The lab's dodecahedra: circumradius 4.95 mm, 1250 kg/m^3, mu 0.35.
    Dodecahedra,
}
pub const DT: f64 = 1e-5;

fn bead(restitution: f64) -> Material {
    Material::bead(restitution, 0.3)
}

/// A box, with N beads on a lattice above its floor that settle into a bed
/// about 18 diameters deep; `restitution` lets a caller settle it with extra damping.
pub fn bed_scene(n: usize, restitution: f64) -> Scene {
    bed_of(n, restitution, BedParticles::Spheres)
}

/// The bed of `bed_scene` made of `particles`.
pub fn bed_of(n: usize, restitution: f64, particles: BedParticles) -> Scene {
    let (shape, material, d, volume, solids) = match particles {
        BedParticles::Spheres => (
            Shape::Sphere { radius: RADIUS },
            bead(restitution),
            2.0 * RADIUS,
            4.0 / 3.0 * std::f64::consts::PI * RADIUS.powi(3),
            0.58,
        ),
        BedParticles::Dodecahedra => {
            let mut m = bead(restitution);
            m.name = "dodecahedron".into();
            m.density = 1250.0;
            m.friction = 0.35;
            // Volume of the dodecahedron of circumradius r: 2.7852 r^3.
            let volume = 2.785_163_863_085_328 * DODECAHEDRON_RADIUS.powi(3);
            let shape = Shape::Platonic {
                solid: PlatonicSolid::Dodecahedron,
                size: PolyhedronSize::Circumradius(DODECAHEDRON_RADIUS),
            };
            (shape, m, 2.0 * DODECAHEDRON_RADIUS, volume, 0.55)
        }
    };
    // Footprint for an 18 d deep bed.
    let side = (n as f64 * volume / (solids * 18.0 * d))
        .sqrt()
        .max(4.0 * d);
    let plane = |point: [f64; 3], normal: [f64; 3]| Wall {
        name: String::new(),
        shape: WallShape::Plane { point, normal },
        removed_at: None,
        material: None,
        motion: None,
    };
    Scene {
        name: format!("bed-{n}"),
        description: String::new(),
        gravity: [0.0, 0.0, -9.81],
        time_step: Some(DT),
        end_time: 1.0,
        integrator: Default::default(),
        output: Output::default(),
        materials: vec![material.clone()],
        contact: ContactModel::default(),
        particles: vec![ParticleSource::Lattice {
            count: n,
            shape: Some(shape),
            sizes: None,
            material: material.name.clone(),
            region: Region {
                min: [0.0, 0.0, 0.0],
                max: [side, side, 1000.0 * d],
            },
            gap: 0.05,
            random_speed: 0.05,
            seed: 11,
        }],
        walls: vec![
            plane([0.0; 3], [0.0, 0.0, 1.0]),
            plane([0.0; 3], [1.0, 0.0, 0.0]),
            plane([side, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            plane([0.0; 3], [0.0, 1.0, 0.0]),
            plane([0.0, side, 0.0], [0.0, -1.0, 0.0]),
        ],
        sinks: vec![],
        hopper: None,
        gate: None,
        outside_walls_allowed: false,
        limits: Limits::default(),
        end_when_still: None,
    }
}
