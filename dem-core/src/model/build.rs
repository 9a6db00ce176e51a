//! The expansion of a scene into the model: materials into pair tables,
//! walls into elements, particle sources (lists, lattices, random packings,
//! the hopper fill) into particles with their shapes, masses and inertias.

use super::checks::{
    check_no_overlaps, check_polygon, check_region, check_shape_capacity, finite3, positive,
};
use super::containment::{check_held, SourceRange};
use super::limits::{self, LoadOptions};
use super::pour::{self, PourSpec};
use super::shapes::ShapeTable;
use super::sizes::Classes;
use super::{Model, ModelWall, ParticleInit, Poured, StillRule};
use crate::error::{Num, SceneError};
use crate::physics::contact_law::TangentialModel;
use crate::physics::geometry::WallElement;
use crate::physics::material::{MaterialTable, Stiffness};
use crate::scene::generate;
use crate::scene::{ParticleSource, Scene, Sink, Vec3, WallShape};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::path::Path;

pub(super) fn build(scene: &Scene, file: &str, options: &LoadOptions) -> Result<Model, SceneError> {
    // Before anything is generated: the particles must fit the machine.
    limits::check_particle_count(scene, options)?;
    if let Some(dt) = scene.time_step {
        positive(
            "time_step",
            dt,
            "give the time step in s, e.g. 1e-5, or leave it out to have it chosen",
        )?;
    }
    positive("end_time", scene.end_time, "give the simulated time in s")?;
    positive(
        "output.interval",
        scene.output.interval,
        "give the output interval in s, e.g. 0.01",
    )?;
    if let Some(t) = scene.output.trace_interval {
        positive(
            "output.trace_interval",
            t,
            "give the trace interval in s, or leave it out",
        )?;
    }
    if let Some(t) = scene.output.vtk {
        positive(
            "output.vtk",
            t,
            "give the interval of the ParaView frames in s, e.g. 0.05, or leave it out",
        )?;
    }
    if let Some(w) = &scene.output.wall_loads {
        positive(
            "output.wall_loads.interval",
            w.interval,
            "give the interval of the wall-load samples in s, e.g. 0.01, or leave wall_loads out",
        )?;
        if let Some(a) = w.average {
            if !(a.is_finite() && a >= 0.0) {
                return Err(SceneError::new(
                    "output.wall_loads.average",
                    format!("{} is not a time", Num(a)),
                    "give the time each sample averages over in s (0: none), or leave it out for one contact time",
                ));
            }
        }
    }
    if !finite3(&scene.gravity) {
        return Err(SceneError::new(
            "gravity",
            "has a non-finite component",
            "give gravity in m/s^2, e.g. (0, 0, -9.81)",
        ));
    }
    positive(
        "limits.max_overlap",
        scene.limits.max_overlap,
        "give the largest overlap as a fraction of the radius, e.g. 0.1",
    )?;
    positive(
        "limits.max_energy_growth",
        scene.limits.max_energy_growth,
        "give a fraction, e.g. 0.05",
    )?;
    if let TangentialModel::CundallStrack {
        stiffness_ratio,
        damping_ratio,
    } = scene.contact.tangential
    {
        positive(
            "contact.tangential.stiffness_ratio",
            stiffness_ratio,
            "K_t / K_n, e.g. 1.0 as in LIGGGHTS hooke, or 2/7",
        )?;
        if !(damping_ratio.is_finite() && damping_ratio >= 0.0) {
            return Err(SceneError::new(
                "contact.tangential.damping_ratio",
                format!("{} must be zero or positive", Num(damping_ratio)),
                "C_t / C_n, e.g. 1.0",
            ));
        }
    }

    // Materials.
    if scene.materials.is_empty() {
        return Err(SceneError::new(
            "materials",
            "no material is given",
            "add at least one Material(...)",
        ));
    }
    for (i, m) in scene.materials.iter().enumerate() {
        let at = |field: &str| format!("materials[{i}] ('{}').{field}", m.name);
        positive(
            &at("density"),
            m.density,
            "give the density in kg/m^3, e.g. 1600",
        )?;
        if !(m.restitution > 0.0 && m.restitution <= 1.0) {
            return Err(SceneError::new(
                at("restitution"),
                format!("{} is outside (0, 1]", Num(m.restitution)),
                "give a coefficient of restitution between 0 (exclusive) and 1, e.g. 0.4",
            ));
        }
        for (field, v) in [
            ("friction", m.friction),
            ("wall_friction", m.wall_friction),
            ("rolling_friction", m.rolling_friction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SceneError::new(
                    at(field),
                    format!("{} must be zero or positive", Num(v)),
                    "give a friction coefficient, e.g. 0.3",
                ));
            }
        }
        match m.stiffness {
            Stiffness::Normal(k) => positive(
                &at("stiffness"),
                k,
                "give Normal(K_n) in N/m, e.g. Normal(3.2e5)",
            )?,
            Stiffness::ContactTime(t) => positive(
                &at("stiffness"),
                t,
                "give ContactTime(t_c) in s, e.g. ContactTime(1e-4)",
            )?,
        }
        if let Some(kw) = m.wall_stiffness {
            if !matches!(m.stiffness, Stiffness::Normal(_)) {
                return Err(SceneError::new(
                    at("wall_stiffness"),
                    "is given with ContactTime stiffness",
                    "use Normal(K_n) stiffness with a wall_stiffness, or leave wall_stiffness out",
                ));
            }
            positive(
                &at("wall_stiffness"),
                kw,
                "give K_n against walls in N/m, e.g. 4.466e4, or leave it out",
            )?;
        }
        if scene.materials[..i].iter().any(|o| o.name == m.name) {
            return Err(SceneError::new(
                at("name"),
                "is used twice",
                "give each material its own name",
            ));
        }
    }
    let materials = MaterialTable::with_normal(scene.materials.clone(), scene.contact.normal)
        .map_err(|e| SceneError::new("materials", e.0, "see docs/PHYSICS.md, Coefficients"))?;

    // Walls (the hopper's first, then the scene's own).
    let mut wall_specs = Vec::new();
    let mut sinks = scene.sinks.clone();
    let mut sources: Vec<(String, ParticleSource)> = Vec::new();
    if let Some(h) = &scene.hopper {
        h.check().map_err(|(field, problem, fix)| {
            SceneError::new(format!("hopper.{field}"), problem, fix)
        })?;
        let g = Vector3::from(scene.gravity);
        if g.norm() == 0.0 || g.x != 0.0 || g.y != 0.0 || g.z > 0.0 {
            return Err(SceneError::new(
                "gravity",
                "the hopper is built with z up, but gravity is not along -z",
                "give gravity as (0, 0, -9.81)",
            ));
        }
        let parts = h.build();
        wall_specs.extend(parts.walls.into_iter().map(|w| ("hopper".to_string(), w)));
        sinks.push(parts.sink);
        sources.push(("hopper.fill".into(), parts.fill));
    }
    let hopper_walls = wall_specs.len();
    wall_specs.extend(
        scene
            .walls
            .iter()
            .enumerate()
            .map(|(i, w)| (format!("walls[{i}]"), w.clone())),
    );
    // Shape and wall mesh files are found relative to the scene file.
    let dir = Path::new(file).parent().unwrap_or(Path::new("."));
    let mut walls = Vec::new();
    let mut wall_warnings = Vec::new();
    for (place, w) in &wall_specs {
        walls.push(build_wall(
            place,
            w,
            &scene.materials,
            dir,
            options,
            &mut wall_warnings,
        )?);
    }
    for (i, s) in sinks.iter().enumerate() {
        let n = Vector3::from(s.normal);
        if !(finite3(&s.point) && n.norm() > 0.0 && n.norm().is_finite()) {
            return Err(SceneError::new(
                format!("sinks[{i}]"),
                "needs a finite point and a non-zero normal",
                "e.g. Sink(point: (0, 0, 0.27), normal: (0, 0, 1))",
            ));
        }
    }
    let sinks: Vec<Sink> = sinks
        .into_iter()
        .map(|s| Sink {
            point: s.point,
            normal: Vector3::from(s.normal).normalize().into(),
        })
        .collect();
    let elements: Vec<WallElement<f64>> = walls
        .iter()
        .flat_map(|w| w.elements.iter().cloned())
        .collect();

    // Particles.
    sources.extend(
        scene
            .particles
            .iter()
            .enumerate()
            .map(|(i, p)| (format!("particles[{i}]"), p.clone())),
    );
    let gravity = Vector3::from(scene.gravity);
    let mut particles = Vec::new();
    let mut shapes = ShapeTable::with_options(options.clone());
    let mut later = Vec::new();
    let mut ranges = Vec::new();
    for (place, source) in &sources {
        let (now, poured) = (particles.len(), later.len());
        add_particles(
            place,
            source,
            &materials,
            &mut shapes,
            dir,
            &gravity,
            &elements,
            scene.end_time,
            Destinations {
                now: &mut particles,
                later: &mut later,
            },
        )?;
        let range = |poured, first, count| SourceRange {
            place: place.clone(),
            first,
            count,
            poured,
        };
        ranges.push(range(false, now, particles.len() - now));
        ranges.push(range(true, poured, later.len() - poured));
    }
    let shapes = shapes.shapes;
    let unit_warnings = super::units::warnings(scene, &materials, &shapes, &walls, hopper_walls);
    check_shape_capacity(&shapes, &scene.contact)?;
    check_no_overlaps(&particles, &shapes, &walls)?;
    if !scene.outside_walls_allowed {
        let present: Vec<Vec<&WallElement<f64>>> = walls
            .iter()
            .filter(|w| w.removed_at != Some(0.0))
            .map(|w| w.elements.iter().collect())
            .collect();
        let poured: Vec<&ParticleInit> = later.iter().map(|(_, p)| p).collect();
        check_held(&particles, &poured, &ranges, &present, &gravity)
            .map_err(|e| e.noting(&unit_warnings))?;
    }
    // Poured particles in order of entry (sources in scene order at equal
    // times), numbered after those there at the start.
    later.sort_by(|a, b| a.0.total_cmp(&b.0));
    let first_poured = particles.len();
    let poured: Vec<ParticleInit> = later
        .iter()
        .enumerate()
        .map(|(j, (_, p))| ParticleInit {
            id: (first_poured + j) as u32,
            ..p.clone()
        })
        .collect();
    // The step, the guards and the still rule are for every particle the run will have.
    // (Borrowed without a pour: a million particles are not copied for it.)
    let all: std::borrow::Cow<[ParticleInit]> = if poured.is_empty() {
        std::borrow::Cow::Borrowed(&particles)
    } else {
        particles.iter().chain(&poured).cloned().collect()
    };
    let mut wall_materials: Vec<usize> = walls.iter().filter_map(|w| w.material).collect();
    wall_materials.sort_unstable();
    wall_materials.dedup();
    let report = super::time_step::choose(
        scene.time_step,
        &materials,
        &all,
        &scene.contact,
        &wall_materials,
        scene.output.interval,
    )?;
    let time_step = match (&report, scene.time_step) {
        (Some(r), _) => r.time_step,
        (None, Some(dt)) => dt,
        (None, None) => unreachable!("choose refuses a missing step without particles"),
    };
    let end = if scene.time_step.is_some() {
        "end_time / time_step"
    } else {
        "end_time"
    };
    limits::check_run_length(end, scene.end_time, time_step, all.len())?;
    let pour: Vec<Poured> = later
        .iter()
        .zip(poured)
        .map(|((time, _), particle)| Poured {
            // The first step starting at or after the batch's time (a time
            // a whole number of steps in is that step, whatever its rounding).
            step: (time / time_step - 1e-9).ceil().max(0.0) as u64,
            time: *time,
            particle,
        })
        .collect();
    let gate = super::gate::gate_of(scene, &walls, hopper_walls)?;
    let wall_bands = wall_bands(scene, &walls, hopper_walls, &gravity)?;
    let mut warnings = wall_warnings;
    warnings.extend(unit_warnings);
    warnings.extend(super::gate::late_gate_warning(
        &walls,
        gate.as_ref(),
        scene.end_time,
        "end_time",
    ));
    warnings.extend(report.iter().filter_map(|r| r.warning()));
    if let Some(r) = &scene.limits.domain {
        if !finite3(&r.min) || !finite3(&r.max) || (0..3).any(|k| r.max[k] <= r.min[k]) {
            return Err(SceneError::new(
                "limits.domain",
                "min must be below max on every axis",
                "e.g. domain: Some(Region(min: (-0.1, -0.1, -0.1), max: (0.1, 0.1, 0.3)))",
            ));
        }
    }
    check_domain_holds_pours(scene)?;
    let guards = super::guards::guards(
        &scene.limits,
        &gravity,
        &walls,
        &sinks,
        &all,
        scene.end_time,
    );
    let last_pour = pour.last().map(|p| p.time);
    let end_when_still = still_rule(scene, &all, &walls, last_pour)?;

    Ok(Model {
        name: scene.name.clone(),
        source: String::new(),
        gravity,
        integrator: scene.integrator,
        time_step,
        time_step_report: report,
        warnings,
        end_time: scene.end_time,
        output: scene.output.clone(),
        materials,
        contact: scene.contact.clone(),
        shapes,
        particles,
        pour,
        walls,
        sinks,
        limits: scene.limits.clone(),
        guards,
        gate,
        wall_bands,
        end_when_still,
    })
}

/// The scene's `end_when_still` in numbers; `None` where it cannot apply (no
/// gravity and no speed given: a drifting cloud is never "still").
fn still_rule(
    scene: &Scene,
    particles: &[ParticleInit],
    walls: &[ModelWall],
    last_pour: Option<f64>,
) -> Result<Option<StillRule>, SceneError> {
    let Some(still) = scene.end_when_still else {
        return Ok(None);
    };
    positive(
        "end_when_still.duration",
        still.duration,
        "give how long nothing must move, in s, e.g. 0.1",
    )?;
    let speed = match still.speed {
        Some(v) => {
            positive(
                "end_when_still.speed",
                v,
                "give a speed in m/s, e.g. 0.001, or leave it out",
            )?;
            v
        }
        None => {
            let d_min = 2.0
                * particles
                    .iter()
                    .map(|p| p.radius)
                    .fold(f64::INFINITY, f64::min);
            let g = Vector3::from(scene.gravity).norm();
            if !(g > 0.0 && d_min.is_finite()) {
                return Ok(None);
            }
            STILL_FRACTION * (g * d_min).sqrt()
        }
    };
    let after = walls
        .iter()
        .filter_map(|w| w.removed_at)
        .chain(last_pour)
        .fold(0.0, f64::max);
    Ok(Some(StillRule {
        speed,
        duration: still.duration,
        after,
    }))
}

/// The bands of `output.wall_loads.pressure`, if asked for.
fn wall_bands(
    scene: &Scene,
    walls: &[ModelWall],
    hopper_walls: usize,
    gravity: &Vector3<f64>,
) -> Result<Option<crate::wall_loads::Bands>, SceneError> {
    let Some(p) = scene
        .output
        .wall_loads
        .as_ref()
        .and_then(|w| w.pressure.as_ref())
    else {
        return Ok(None);
    };
    let place = "output.wall_loads.pressure";
    let Some(k) = scene.walls.iter().position(|w| w.name == p.wall) else {
        return Err(SceneError::new(
            format!("{place}.wall"),
            format!("names the wall '{}', which the scene does not have", p.wall),
            "name one of the scene's walls (its name field)",
        ));
    };
    let Some(up) = (-gravity).try_normalize(0.0) else {
        return Err(SceneError::new(
            place,
            "the scene has no gravity to say which way is up",
            "give gravity, or leave pressure out",
        ));
    };
    crate::wall_loads::Bands::of(walls, hopper_walls + k, p.bands, up, place).map(Some)
}

/// A domain the scene gives must hold every pour's region: a particle poured
/// outside it would stop the run the step it enters.
fn check_domain_holds_pours(scene: &Scene) -> Result<(), SceneError> {
    let Some(d) = &scene.limits.domain else {
        return Ok(());
    };
    for (i, p) in scene.particles.iter().enumerate() {
        if let ParticleSource::Pour { region, .. } = p {
            if (0..3).any(|k| region.min[k] < d.min[k] || region.max[k] > d.max[k]) {
                return Err(SceneError::new(
                    format!("particles[{i}].region"),
                    "reaches outside limits.domain",
                    "enlarge limits.domain to hold the pour's region, or leave the domain out to have it chosen",
                ));
            }
        }
    }
    Ok(())
}

/// The default "still" speed as a fraction of sqrt(g d), the speed a particle
/// gains falling half its diameter.
pub const STILL_FRACTION: f64 = 0.01;

/// One wall's elements; `dir` is the scene's folder (mesh files are read
/// from it) and a mesh file's dropped slivers add to `warnings`.
pub(super) fn build_wall(
    place: &str,
    w: &crate::scene::Wall,
    materials: &[crate::physics::material::Material],
    dir: &Path,
    options: &LoadOptions,
    warnings: &mut Vec<String>,
) -> Result<ModelWall, SceneError> {
    let name = if w.name.is_empty() {
        place.to_string()
    } else {
        format!("{place} '{}'", w.name)
    };
    let material = match &w.material {
        None => None,
        Some(m) => Some(materials.iter().position(|x| &x.name == m).ok_or_else(|| {
            SceneError::new(
                format!("{name}.material"),
                format!("names the material '{m}', which the scene does not define"),
                format!(
                    "name one of the scene's materials ({}) or add a Material named '{m}'",
                    materials
                        .iter()
                        .map(|x| format!("'{}'", x.name))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?),
    };
    if let Some(m) = &w.motion {
        m.check().map_err(|(field, problem, fix)| {
            SceneError::new(format!("{name}.motion.{field}"), problem, fix)
        })?;
    }
    if let Some(t) = w.removed_at {
        if !(t.is_finite() && t >= 0.0) {
            return Err(SceneError::new(
                format!("{name}.removed_at"),
                format!("{} is not a time", Num(t)),
                "give the time in s at which the wall is taken away",
            ));
        }
    }
    let vecs =
        |vs: &[Vec3]| -> Vec<Vector3<f64>> { vs.iter().map(|v| Vector3::from(*v)).collect() };
    let elements = match &w.shape {
        WallShape::Plane { point, normal } => {
            let n = Vector3::from(*normal);
            if !(finite3(point) && n.norm() > 0.0 && n.norm().is_finite()) {
                return Err(SceneError::new(
                    format!("{name}.shape"),
                    "a plane needs a finite point and a non-zero normal",
                    "e.g. Plane(point: (0, 0, 0), normal: (0, 0, 1))",
                ));
            }
            vec![WallElement::Plane {
                point: Vector3::from(*point),
                normal: n.normalize(),
            }]
        }
        WallShape::Polygon { vertices } => {
            limits::check_list_size(
                &format!("{name}.shape.vertices"),
                vertices.len(),
                limits::MAX_MESH_TRIANGLES,
                "vertices",
            )?;
            let vs = vecs(vertices);
            check_polygon(&format!("{name}.shape.vertices"), &vs)?;
            vec![WallElement::polygon(vs).expect("checked")]
        }
        WallShape::Mesh {
            vertices,
            triangles,
        } => {
            limits::check_list_size(
                &format!("{name}.shape.triangles"),
                triangles.len(),
                limits::MAX_MESH_TRIANGLES,
                "triangles",
            )?;
            limits::check_list_size(
                &format!("{name}.shape.vertices"),
                vertices.len(),
                3 * limits::MAX_MESH_TRIANGLES,
                "vertices",
            )?;
            let vs = vecs(vertices);
            if triangles.is_empty() {
                return Err(SceneError::new(
                    format!("{name}.shape.triangles"),
                    "the mesh has no triangles",
                    "list triangles as index triples, e.g. [(0, 1, 2)]",
                ));
            }
            let mut elements = Vec::with_capacity(triangles.len());
            for (t, tri) in triangles.iter().enumerate() {
                let at = format!("{name}.shape.triangles[{t}]");
                let mut corners = Vec::with_capacity(3);
                for &k in tri {
                    let v = vs.get(k as usize).ok_or_else(|| {
                        SceneError::new(
                            &at,
                            format!(
                                "vertex index {k} is out of range (the mesh has {} vertices)",
                                vs.len()
                            ),
                            "index vertices from 0",
                        )
                    })?;
                    corners.push(*v);
                }
                check_polygon(&at, &corners)?;
                elements.push(WallElement::polygon(corners).expect("checked"));
            }
            elements
        }
        WallShape::File {
            path,
            scale,
            translation,
            rotation,
        } => {
            let file = super::wall_files::WallFile {
                path,
                scale: *scale,
                translation: *translation,
                rotation: *rotation,
            };
            let (elements, warning) = super::wall_files::file_elements(&name, &file, dir, options)?;
            warnings.extend(warning);
            elements
        }
    };
    Ok(ModelWall {
        name,
        elements,
        removed_at: w.removed_at,
        material,
        motion: w.motion,
    })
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

#[allow(clippy::too_many_arguments)]
pub(super) fn add_particles(
    place: &str,
    source: &ParticleSource,
    materials: &MaterialTable,
    shapes: &mut ShapeTable,
    dir: &Path,
    gravity: &Vector3<f64>,
    walls: &[WallElement<f64>],
    end_time: f64,
    out: Destinations,
) -> Result<(), SceneError> {
    if let ParticleSource::Particle {
        shape,
        material,
        position,
        velocity,
        angular_velocity,
        orientation,
    } = source
    {
        let shape_id = shapes.index_of(shape, place, dir)?;
        let r = shapes.shapes[shape_id as usize].bounding_radius();
        let radius_place = radius_place(&format!("{place}.shape"), shape);
        limits::check_radius(&radius_place, r)?;
        let m = material_index(place, material, materials)?;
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
        let at = crate::scene::Region {
            min: *position,
            max: *position,
        };
        limits::check_region_scale(place, &radius_place, r, &at, None)?;
        let id = out.now.len() as u32;
        out.now.push(particle(
            id,
            shape_id,
            shapes,
            m,
            materials,
            Vector3::from(*position),
            Vector3::from(*velocity),
            Vector3::from(*angular_velocity),
            UnitQuaternion::new_normalize(q),
        ));
        return Ok(());
    }
    let (shape, sizes, material, seed) = match source {
        ParticleSource::Particle { .. } => unreachable!("handled above"),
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
    let m = material_index(place, material, materials)?;
    let density = materials.materials[m].density;
    let classes = Classes::of(place, shape, sizes, density, shapes, dir)?;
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
    // Generated polyhedra get random orientations (a packing of aligned
    // polyhedra is not what a fill gives); spheres keep the identity.
    let mut turns = crate::rng::SplitMix64::new(seed ^ 0x005E_ED0F_0A1E_17A7);
    let mut random_turn = |class: usize| {
        if shapes.shapes[classes.shapes[class] as usize]
            .polyhedron()
            .is_some()
        {
            turns.unit_quaternion()
        } else {
            UnitQuaternion::identity()
        }
    };
    let mut draws = Classes::stream(seed);
    match source {
        ParticleSource::Particle { .. } => unreachable!("handled above"),
        ParticleSource::Lattice {
            count,
            region,
            gap,
            random_speed,
            seed,
            ..
        } => {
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
            limits::check_region_scale(place, &radius_place, r, region, Some(spacing))?;
            let placed = generate::lattice(
                *count,
                r,
                region,
                *gap,
                *random_speed,
                *seed,
                gravity,
                walls,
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
                let c = classes.draw(&mut draws);
                let q = random_turn(c);
                let id = out.now.len() as u32;
                out.now.push(particle(
                    id,
                    classes.shapes[c],
                    shapes,
                    m,
                    materials,
                    p,
                    v,
                    Vector3::zeros(),
                    q,
                ));
            }
        }
        ParticleSource::Random {
            count,
            region,
            seed,
            ..
        } => {
            check_region(place, region)?;
            limits::check_region_scale(place, &radius_place, r, region, None)?;
            let drawn: Vec<usize> = (0..*count).map(|_| classes.draw(&mut draws)).collect();
            // The jamming bound by the volume-mean radius of the drawn classes.
            let mean_cube = drawn.iter().map(|&c| classes.radii[c].powi(3)).sum::<f64>()
                / (*count).max(1) as f64;
            let r_volume = if classes.radii.len() == 1 {
                r
            } else {
                mean_cube.cbrt()
            };
            limits::check_random_fraction(place, *count, r_volume, region)?;
            let radii: Vec<f64> = drawn.iter().map(|&c| classes.radii[c]).collect();
            let placed = generate::random_sized(&radii, region, *seed, walls).map_err(|n| {
                SceneError::new(format!("{place}.count"), format!("only {n} of {count} particles found room (random placement jams near 38 % solids){}", super::units::size_hint(r, region)), "enlarge the region or use Lattice")
            })?;
            for (c, (p, v)) in drawn.into_iter().zip(placed) {
                let q = random_turn(c);
                let id = out.now.len() as u32;
                out.now.push(particle(
                    id,
                    classes.shapes[c],
                    shapes,
                    m,
                    materials,
                    p,
                    v,
                    Vector3::zeros(),
                    q,
                ));
            }
        }
        ParticleSource::Pour {
            region,
            rate,
            start,
            end,
            velocity,
            interval,
            seed,
            ..
        } => {
            let spec = PourSpec {
                region,
                rate: *rate,
                start: *start,
                end: *end,
                velocity,
                interval: *interval,
                seed: *seed,
            };
            let batches = pour::batches(place, &spec, &classes, gravity, walls, end_time)?;
            let v = Vector3::from(*velocity);
            for b in batches {
                for (c, p) in b.particles {
                    let q = random_turn(c);
                    // Numbered once every source is read.
                    let init = particle(
                        u32::MAX,
                        classes.shapes[c],
                        shapes,
                        m,
                        materials,
                        p,
                        v,
                        Vector3::zeros(),
                        q,
                    );
                    out.later.push((b.time, init));
                }
            }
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
