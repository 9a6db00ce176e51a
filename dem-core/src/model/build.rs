//! The expansion of a scene into the model: materials into pair tables,
//! walls into elements, particle sources (lists, lattices, random packings,
//! the hopper fill) into particles with their shapes, masses and inertias.

use super::checks::{check_no_overlaps, check_polygon, check_shape_capacity, finite3, positive};
use super::containment::{check_held, SourceRange};
use super::limits::{self, LoadOptions};
use super::settings;
use super::shapes::ShapeTable;
use super::sources::{add_particles, Against, Destinations};
use super::time_step::TimeStepReport;
use super::{Model, ModelWall, ParticleInit, Poured, StillRule};
use crate::error::{Num, SceneError};
use crate::physics::geometry::WallElement;
use crate::physics::material::MaterialTable;
use crate::scene::{ParticleSource, Scene, Sink, Vec3, WallShape};
use nalgebra::Vector3;
use std::path::Path;

pub(super) fn build(scene: &Scene, file: &str, options: &LoadOptions) -> Result<Model, SceneError> {
    // Before anything is generated: the particles must fit the machine.
    limits::check_particle_count(scene, options)?;
    settings::check(scene)?;
    let materials = settings::materials(scene)?;
    // Shape and wall mesh files are found relative to the scene file.
    let dir = Path::new(file).parent().unwrap_or(Path::new("."));
    let Walled {
        walls,
        warnings: wall_warnings,
        sinks,
        sources,
        hopper_walls,
    } = walls_of(scene, dir, options)?;
    let gravity = Vector3::from(scene.gravity);
    let Placed {
        particles,
        mut later,
        ranges,
        shapes,
    } = particles_of(scene, sources, &materials, &walls, dir, options)?;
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
    let poured = in_entry_order(&mut later, particles.len());
    // The step, the guards and the still rule are for every particle the run will have.
    // (Borrowed without a pour: a million particles are not copied for it.)
    let all: std::borrow::Cow<[ParticleInit]> = if poured.is_empty() {
        std::borrow::Cow::Borrowed(&particles)
    } else {
        particles.iter().chain(&poured).cloned().collect()
    };
    let (report, time_step) = time_step_of(scene, &materials, &all, &walls)?;
    let pour = entry_steps(&later, poured, time_step);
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

/// What the scene's walls and sinks become, and the particle sources they
/// bring (the hopper's fill).
struct Walled {
    walls: Vec<ModelWall>,
    /// Warnings of the wall files (slivers left out).
    warnings: Vec<String>,
    sinks: Vec<Sink>,
    sources: Vec<(String, ParticleSource)>,
    /// How many of `walls` the hopper built (they come first).
    hopper_walls: usize,
}

/// The walls (the hopper's first, then the scene's own) and the sinks.
fn walls_of(scene: &Scene, dir: &Path, options: &LoadOptions) -> Result<Walled, SceneError> {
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
    Ok(Walled {
        walls,
        warnings: wall_warnings,
        sinks,
        sources,
        hopper_walls,
    })
}

/// The particles of every source: those there at the start, those poured
/// later (with their times), each source's range of them, and the shapes.
struct Placed {
    particles: Vec<ParticleInit>,
    later: Vec<(f64, ParticleInit)>,
    ranges: Vec<SourceRange>,
    shapes: ShapeTable,
}

/// Every source's particles, the hopper's fill first, in scene order.
fn particles_of(
    scene: &Scene,
    mut sources: Vec<(String, ParticleSource)>,
    materials: &MaterialTable,
    walls: &[ModelWall],
    dir: &Path,
    options: &LoadOptions,
) -> Result<Placed, SceneError> {
    let elements: Vec<WallElement<f64>> = walls
        .iter()
        .flat_map(|w| w.elements.iter().cloned())
        .collect();
    sources.extend(
        scene
            .particles
            .iter()
            .enumerate()
            .map(|(i, p)| (format!("particles[{i}]"), p.clone())),
    );
    let gravity = Vector3::from(scene.gravity);
    let against = Against {
        materials,
        dir,
        gravity: &gravity,
        walls: &elements,
        end_time: scene.end_time,
    };
    let mut particles = Vec::new();
    let mut shapes = ShapeTable::with_options(options.clone());
    let mut later = Vec::new();
    let mut ranges = Vec::new();
    for (place, source) in &sources {
        let (now, poured) = (particles.len(), later.len());
        add_particles(
            place,
            source,
            &mut shapes,
            &against,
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
    Ok(Placed {
        particles,
        later,
        ranges,
        shapes,
    })
}

/// The time step (chosen, or the scene's checked) and its report, for every
/// particle the run will have; and the run's length checked.
fn time_step_of(
    scene: &Scene,
    materials: &MaterialTable,
    all: &[ParticleInit],
    walls: &[ModelWall],
) -> Result<(Option<TimeStepReport>, f64), SceneError> {
    let mut wall_materials: Vec<usize> = walls.iter().filter_map(|w| w.material).collect();
    wall_materials.sort_unstable();
    wall_materials.dedup();
    let report = super::time_step::choose(
        scene.time_step,
        materials,
        all,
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
    Ok((report, time_step))
}

/// The poured particles in order of entry (sources in scene order at equal
/// times), numbered after the `first` there at the start.
fn in_entry_order(later: &mut [(f64, ParticleInit)], first: usize) -> Vec<ParticleInit> {
    later.sort_by(|a, b| a.0.total_cmp(&b.0));
    later
        .iter()
        .enumerate()
        .map(|(j, (_, p))| ParticleInit {
            id: (first + j) as u32,
            ..p.clone()
        })
        .collect()
}

/// Each poured particle with the step it enters at.
fn entry_steps(
    later: &[(f64, ParticleInit)],
    poured: Vec<ParticleInit>,
    time_step: f64,
) -> Vec<Poured> {
    later
        .iter()
        .zip(poured)
        .map(|((time, _), particle)| Poured {
            // The first step starting at or after the batch's time (a time
            // a whole number of steps in is that step, whatever its rounding).
            step: (time / time_step - 1e-9).ceil().max(0.0) as u64,
            time: *time,
            particle,
        })
        .collect()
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
) -> Result<Option<super::wall_bands::Bands>, SceneError> {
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
    super::wall_bands::Bands::of(walls, hopper_walls + k, p.bands, up, place).map(Some)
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
    let material = wall_material(&name, w, materials)?;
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
        } => mesh_elements(&name, vertices, triangles)?,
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

/// The index of a wall's material, if it names one.
fn wall_material(
    name: &str,
    w: &crate::scene::Wall,
    materials: &[crate::physics::material::Material],
) -> Result<Option<usize>, SceneError> {
    Ok(match &w.material {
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
    })
}

/// A mesh wall's triangles, each checked.
fn mesh_elements(
    name: &str,
    vertices: &[Vec3],
    triangles: &[[u32; 3]],
) -> Result<Vec<WallElement<f64>>, SceneError> {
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
    let vs: Vec<Vector3<f64>> = vertices.iter().map(|v| Vector3::from(*v)).collect();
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
    Ok(elements)
}
