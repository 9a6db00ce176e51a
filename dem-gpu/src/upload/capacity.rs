//! What the GPU backend cannot run or the adapter cannot hold, said before
//! anything is uploaded: a `StartError` naming the scene's part, or the
//! machine's limit.

use super::spring_slots;
use super::walls::MAX_SPLIT_POLYGON_VERTICES;
use crate::device::Gpu;
use crate::layout::{Force, Particle, Spring, WallHit, MAX_WALL_HITS, WALL_KEY};
use crate::pipelines::{POLYHEDRON_STORAGE_BUFFERS, STEP_STORAGE_BUFFERS};
use dem_core::error::{MachineError, SceneError, StartError};
use dem_core::model::Model;
use dem_core::physics::geometry::WallElement;

/// What the GPU backend cannot run, said before anything is uploaded.
pub(crate) fn check_model(model: &Model, gpu: &Gpu) -> Result<(), StartError> {
    let file = &model.source;
    for (w, wall) in model.walls.iter().enumerate() {
        for (k, e) in wall.elements.iter().enumerate() {
            if let WallElement::Polygon { vertices, .. } = e {
                if vertices.len() > MAX_SPLIT_POLYGON_VERTICES {
                    return Err(SceneError::new(
                        format!("walls[{w}] ({}), element {k}", wall.name),
                        format!("a polygon of {} vertices; the GPU backend takes at most {MAX_SPLIT_POLYGON_VERTICES}", vertices.len()),
                        "split the polygon into triangles, or use the CPU backend",
                    )
                    .in_file(file)
                    .into());
                }
            }
        }
    }
    if model.particle_count() >= WALL_KEY as usize {
        return Err(SceneError::new(
            "particles",
            format!(
                "{} particles (those poured in included); the GPU backend takes fewer than 2^31",
                model.particle_count()
            ),
            "use fewer particles",
        )
        .in_file(file)
        .into());
    }
    // The step's storage buffers in group 0, and the polyhedron tables in group 1.
    let need = if model.has_polyhedra() {
        STEP_STORAGE_BUFFERS + POLYHEDRON_STORAGE_BUFFERS
    } else {
        STEP_STORAGE_BUFFERS
    };
    let have = gpu.limits.max_storage_buffers_per_shader_stage;
    if have < need {
        return Err(StartError::Machine(MachineError {
            resource: format!("the adapter {}", gpu.info.name),
            problem: format!(
                "it binds {have} storage buffers per shader; the GPU backend needs {need}"
            ),
            fix: "use another adapter (WGPU_ADAPTER_NAME, WGPU_BACKEND=vulkan) or the CPU backend"
                .into(),
        }));
    }
    check_slots(model, model.particle_count() as u64, gpu)
}

/// Whether `slots` particle slots of `model` fit the adapter's largest binding.
pub(crate) fn check_slots(model: &Model, slots: u64, gpu: &Gpu) -> Result<(), StartError> {
    let springs = spring_slots(model) as usize * std::mem::size_of::<Spring>();
    let wall_hits = match model.output.wall_loads {
        Some(_) => MAX_WALL_HITS * std::mem::size_of::<WallHit>(),
        None => 0,
    };
    let per_particle = std::mem::size_of::<Particle>()
        .max(std::mem::size_of::<Force>())
        .max(springs)
        .max(wall_hits) as u64;
    let largest = slots * per_particle;
    if largest > gpu.limits.max_storage_buffer_binding_size {
        return Err(SceneError::new(
            "particles",
            format!(
                "{slots} particles need a {largest}-byte buffer; the adapter {} binds at most {}",
                gpu.info.name, gpu.limits.max_storage_buffer_binding_size
            ),
            if wall_hits > 0 {
                "use fewer particles, a GPU with larger buffers, or leave output.wall_loads out \
                 (256 bytes a particle)"
            } else {
                "use fewer particles, or a GPU with larger buffers"
            },
        )
        .in_file(&model.source)
        .into());
    }
    Ok(())
}
