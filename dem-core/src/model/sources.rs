//! A particle source's particles: one particle as written, or a sized
//! source's (a lattice, a random packing, a pour) with their size classes,
//! materials and orientations drawn from the source's seed.

use super::checks::{check_region, finite3};
use super::limits;
use super::pour::{self, PourSpec};
use super::shapes::ShapeTable;
use super::sizes::Classes;
use super::ParticleInit;
use crate::error::{Num, SceneError};
use crate::physics::geometry::WallElement;
use crate::physics::material::MaterialTable;
use crate::scene::generate;
use crate::scene::ParticleSource;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::path::Path;

/// Where a source's particles go: those there at the start, and those a
/// `Pour` brings in later (with their batch's time; numbered after all others).
pub(super) struct Destinations<'a> {
    pub now: &'a mut Vec<ParticleInit>,
    pub later: &'a mut Vec<(f64, ParticleInit)>,
}

/// One particle of shape `shape_id` and `material`: its mass, inertia and
/// bounding radius from the shape; `q` is the orientation of the frame the
/// shape was written in.
#[allow(clippy::too_many_arguments)]
fn particle(
    id: u32,
    shape_id: u32,
    shapes: &ShapeTable,
    material: usize,
    materials: &MaterialTable,
    p: Vector3<f64>,
    v: Vector3<f64>,
    w: Vector3<f64>,
    q: UnitQuaternion<f64>,
) -> ParticleInit {
    let shape = &shapes.shapes[shape_id as usize];
    let mass = materials.materials[material].density * shape.volume();
    ParticleInit {
        id,
        shape: shape_id,
        material,
        mass,
        inertia: mass * shape.inertia_per_mass(),
        radius: shape.bounding_radius(),
        position: p,
        velocity: v,
        angular_velocity: w,
        // The scene gives the orientation of the frame the shape was written in.
        orientation: q * shape.body_to_input(),
    }
}

/// What every source's particles are built against.
pub(super) struct Against<'a> {
    pub materials: &'a MaterialTable,
    /// The scene file's folder (shape files are found from it).
    pub dir: &'a Path,
    pub gravity: &'a Vector3<f64>,
    pub walls: &'a [WallElement<f64>],
    pub end_time: f64,
}

/// A source's particles, into `out`: one particle, or a sized source's
/// lattice, random packing or pour.
pub(super) fn add_particles(
    place: &str,
    source: &ParticleSource,
    shapes: &mut ShapeTable,
    at: &Against,
    out: Destinations,
) -> Result<(), SceneError> {
    match source {
        ParticleSource::Particle {
            shape,
            material,
            position,
            velocity,
            angular_velocity,
            orientation,
        } => {
            let shape_id = shapes.index_of(shape, place, at.dir)?;
            let r = shapes.shapes[shape_id as usize].bounding_radius();
            let radius_place = radius_place(&format!("{place}.shape"), shape);
            limits::check_radius(&radius_place, r)?;
            let m = material_index(place, material, at.materials)?;
            for (field, v) in [
                ("position", position),
                ("velocity", velocity),
                ("angular_velocity", angular_velocity),
            ] {
                if !finite3(v) {
                    return Err(SceneError::new(
                        format!("{place}.{field}"),
                        "has a non-finite component",
                        "give three finite numbers",
                    ));
                }
            }
            let q = Quaternion::new(
                orientation[0],
                orientation[1],
                orientation[2],
                orientation[3],
            );
            if !(q.norm() > 0.0 && q.norm().is_finite()) {
                return Err(SceneError::new(
                    format!("{place}.orientation"),
                    "is not a rotation",
                    "give a unit quaternion (w, x, y, z), e.g. (1, 0, 0, 0)",
                ));
            }
            let point = crate::scene::Region {
                min: *position,
                max: *position,
            };
            limits::check_region_scale(place, &radius_place, r, &point, None)?;
            let id = out.now.len() as u32;
            out.now.push(particle(
                id,
                shape_id,
                shapes,
                m,
                at.materials,
                Vector3::from(*position),
                Vector3::from(*velocity),
                Vector3::from(*angular_velocity),
                UnitQuaternion::new_normalize(q),
            ));
            Ok(())
        }
        _ => add_sized(place, source, shapes, at, out),
    }
}

/// What every particle of one sized source shares: its size classes and
/// material, and the streams its classes and orientations are drawn from.
struct Drawn<'a> {
    classes: Classes,
    material: usize,
    materials: &'a MaterialTable,
    shapes: &'a ShapeTable,
    draws: crate::rng::SplitMix64,
    turns: crate::rng::SplitMix64,
}

impl Drawn<'_> {
    /// The next particle's size class.
    fn class(&mut self) -> usize {
        self.classes.draw(&mut self.draws)
    }

    /// A particle of class `c` at `p` moving at `v`. Generated polyhedra get
    /// random orientations (a packing of aligned polyhedra is not what a
    /// fill gives); spheres keep the identity.
    fn particle(&mut self, id: u32, c: usize, p: Vector3<f64>, v: Vector3<f64>) -> ParticleInit {
        let shape = self.classes.shapes[c];
        let q = if self.shapes.shapes[shape as usize].polyhedron().is_some() {
            self.turns.unit_quaternion()
        } else {
            UnitQuaternion::identity()
        };
        let zero = Vector3::zeros();
        particle(
            id,
            shape,
            self.shapes,
            self.material,
            self.materials,
            p,
            v,
            zero,
            q,
        )
    }
}

/// A sized source's particles (a lattice, a random packing or a pour), its
/// classes and their radii checked first.
fn add_sized(
    place: &str,
    source: &ParticleSource,
    shapes: &mut ShapeTable,
    at: &Against,
    out: Destinations,
) -> Result<(), SceneError> {
    let (shape, sizes, material, seed) = match source {
        ParticleSource::Particle { .. } => unreachable!("add_particles takes it"),
        ParticleSource::Lattice {
            shape,
            sizes,
            material,
            seed,
            ..
        }
        | ParticleSource::Random {
            shape,
            sizes,
            material,
            seed,
            ..
        }
        | ParticleSource::Pour {
            shape,
            sizes,
            material,
            seed,
            ..
        } => (shape.as_ref(), sizes.as_ref(), material, *seed),
    };
    let m = material_index(place, material, at.materials)?;
    let density = at.materials.materials[m].density;
    let classes = Classes::of(place, shape, sizes, density, shapes, at.dir)?;
    for (k, &r) in classes.radii.iter().enumerate() {
        let written = shape
            .or_else(|| sizes.map(|s| &s.classes[k].shape))
            .expect("one is given");
        limits::check_radius(&radius_place(&classes.places[k], written), r)?;
    }
    let r = classes.max_radius();
    let radius_place = match (shape, sizes) {
        (Some(s), _) => radius_place(&format!("{place}.shape"), s),
        _ => format!("{place}.sizes"),
    };
    let mut d = Drawn {
        classes,
        material: m,
        materials: at.materials,
        shapes,
        draws: Classes::stream(seed),
        turns: crate::rng::SplitMix64::new(seed ^ 0x005E_ED0F_0A1E_17A7),
    };
    match source {
        ParticleSource::Particle { .. } => unreachable!("add_particles takes it"),
        ParticleSource::Lattice { .. } => lattice(place, source, r, &radius_place, &mut d, at, out),
        ParticleSource::Random { .. } => random(place, source, r, &radius_place, &mut d, at, out),
        ParticleSource::Pour { .. } => pour_in(place, source, &mut d, at, out),
    }
}

/// A lattice source's particles: sites spaced for the largest class `r`.
fn lattice(
    place: &str,
    source: &ParticleSource,
    r: f64,
    radius_place: &str,
    d: &mut Drawn,
    at: &Against,
    out: Destinations,
) -> Result<(), SceneError> {
    let ParticleSource::Lattice {
        count,
        region,
        gap,
        random_speed,
        seed,
        ..
    } = source
    else {
        unreachable!("add_sized matches it")
    };
    check_region(place, region)?;
    if !(gap.is_finite() && *gap >= 0.0) {
        return Err(SceneError::new(
            format!("{place}.gap"),
            format!("{} must be zero or positive", Num(*gap)),
            "give the gap as a fraction of the diameter, e.g. 0.1",
        ));
    }
    if !(random_speed.is_finite() && *random_speed >= 0.0) {
        return Err(SceneError::new(
            format!("{place}.random_speed"),
            format!("{} must be zero or positive", Num(*random_speed)),
            "give a speed in m/s, e.g. 0.1",
        ));
    }
    // Sites spaced for the largest class.
    let spacing = 2.0 * r * (1.0 + gap);
    limits::check_region_scale(place, radius_place, r, region, Some(spacing))?;
    let placed = generate::lattice(
        *count,
        r,
        region,
        *gap,
        *random_speed,
        *seed,
        at.gravity,
        at.walls,
    )
    .map_err(|n| {
        SceneError::new(
            format!("{place}.count"),
            format!(
                "only {n} of {count} particles fit in the region at this spacing{}",
                super::units::size_hint(r, region)
            ),
            "enlarge the region, lower the count or the gap",
        )
    })?;
    for (p, v) in placed {
        let c = d.class();
        let id = out.now.len() as u32;
        out.now.push(d.particle(id, c, p, v));
    }
    Ok(())
}

/// A random packing's particles, their classes drawn first.
fn random(
    place: &str,
    source: &ParticleSource,
    r: f64,
    radius_place: &str,
    d: &mut Drawn,
    at: &Against,
    out: Destinations,
) -> Result<(), SceneError> {
    let ParticleSource::Random {
        count,
        region,
        seed,
        ..
    } = source
    else {
        unreachable!("add_sized matches it")
    };
    check_region(place, region)?;
    limits::check_region_scale(place, radius_place, r, region, None)?;
    let drawn: Vec<usize> = (0..*count).map(|_| d.class()).collect();
    // The jamming bound by the volume-mean radius of the drawn classes.
    let mean_cube = drawn
        .iter()
        .map(|&c| d.classes.radii[c].powi(3))
        .sum::<f64>()
        / (*count).max(1) as f64;
    let r_volume = if d.classes.radii.len() == 1 {
        r
    } else {
        mean_cube.cbrt()
    };
    limits::check_random_fraction(place, *count, r_volume, region)?;
    let radii: Vec<f64> = drawn.iter().map(|&c| d.classes.radii[c]).collect();
    let placed = generate::random_sized(&radii, region, *seed, at.walls).map_err(|n| {
        SceneError::new(format!("{place}.count"), format!("only {n} of {count} particles found room (random placement jams near 38 % solids){}", super::units::size_hint(r, region)), "enlarge the region or use Lattice")
    })?;
    for (c, (p, v)) in drawn.into_iter().zip(placed) {
        let id = out.now.len() as u32;
        out.now.push(d.particle(id, c, p, v));
    }
    Ok(())
}

/// A pour's particles, each with the time of its batch.
fn pour_in(
    place: &str,
    source: &ParticleSource,
    d: &mut Drawn,
    at: &Against,
    out: Destinations,
) -> Result<(), SceneError> {
    let ParticleSource::Pour {
        region,
        rate,
        start,
        end,
        velocity,
        interval,
        seed,
        ..
    } = source
    else {
        unreachable!("add_sized matches it")
    };
    let spec = PourSpec {
        region,
        rate: *rate,
        start: *start,
        end: *end,
        velocity,
        interval: *interval,
        seed: *seed,
    };
    let batches = pour::batches(place, &spec, &d.classes, at.gravity, at.walls, at.end_time)?;
    let v = Vector3::from(*velocity);
    for b in batches {
        for (c, p) in b.particles {
            // Numbered once every source is read.
            out.later.push((b.time, d.particle(u32::MAX, c, p, v)));
        }
    }
    Ok(())
}

/// Where a shape's size is written, for the radius check's message.
fn radius_place(shape_place: &str, shape: &crate::scene::Shape) -> String {
    match shape {
        crate::scene::Shape::Sphere { .. } => format!("{shape_place}.radius"),
        crate::scene::Shape::Platonic { .. } => format!("{shape_place}.size"),
        _ => shape_place.to_string(),
    }
}

pub(super) fn material_index(
    place: &str,
    name: &str,
    materials: &MaterialTable,
) -> Result<usize, SceneError> {
    materials.index_of(name).ok_or_else(|| {
        let known: Vec<&str> = materials
            .materials
            .iter()
            .map(|m| m.name.as_str())
            .collect();
        SceneError::new(
            format!("{place}.material"),
            format!("'{name}' is not a material of this scene"),
            format!("use one of: {}", known.join(", ")),
        )
    })
}
