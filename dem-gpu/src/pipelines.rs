//! The step's shader module and its pipelines: the WGSL files joined into one
//! module (WGSL has no `#include`), the bind group layouts (the twin of
//! shaders/bindings.wgsl), and one compute pipeline per kernel of
//! [`Kernel::ALL`].

use crate::device::{compose, Gpu};
use crate::stages::Kernel;

/// The physics twins: each mirrors one Rust module of dem-core (named at its top).
const COMMON: &str = include_str!("shaders/common.wgsl");
const CONTACT_LAW: &str = include_str!("shaders/contact_law.wgsl");
const SPHERE_CONTACT: &str = include_str!("shaders/sphere_contact.wgsl");
const INTEGRATOR: &str = include_str!("shaders/integrator.wgsl");
const POSITION: &str = include_str!("shaders/position.wgsl");
const POLYHEDRA: &str = include_str!("shaders/polyhedron_contact.wgsl");
const POLYHEDRA_ABSENT: &str = include_str!("shaders/polyhedra_absent.wgsl");
const POLYHEDRA_PRESENT: &str =
    "fn shape_inertia_per_mass(s: u32) -> vec4<f32> { return poly_shapes[s].inertia_per_mass; }";

/// The step's buffers, then its stages in step order (each the twin of a
/// stage of the CPU backend's step loop).
const BINDINGS: &str = include_str!("shaders/bindings.wgsl");
const INTEGRATE: &str = include_str!("shaders/integrate.wgsl");
const POUR: &str = include_str!("shaders/pour.wgsl");
const SINKS: &str = include_str!("shaders/sinks.wgsl");
const NEIGHBOURS: &str = include_str!("shaders/neighbours.wgsl");
const FORCES: &str = include_str!("shaders/forces.wgsl");
const WALL_GRID: &str = include_str!("shaders/wall_grid.wgsl");
const WALL_MOTION: &str = include_str!("shaders/wall_motion.wgsl");
const MOVING_WALLS: &str = include_str!("shaders/moving_walls.wgsl");
const WALLS: &str = include_str!("shaders/walls.wgsl");
const CHECKS: &str = include_str!("shaders/checks.wgsl");
const WALL_LOADS: &str = include_str!("shaders/wall_loads.wgsl");
/// Without wall loads the gather records nothing: the calls compile away.
const WALL_LOADS_ABSENT: &str = "fn begin_wall_hits() {}\n\
    fn record_wall_hit(i: u32, e: u32, f: ContactForce) {}\n\
    fn end_wall_hits(i: u32) {}";

/// The step's WGSL module: a scene of spheres gets no polyhedron code, and
/// one without wall loads no recording of them.
pub fn step_source(polyhedra: bool) -> String {
    step_source_with(polyhedra, false)
}

/// [`step_source`], with the wall loads recorded when `wall_loads`.
pub fn step_source_with(polyhedra: bool, wall_loads: bool) -> String {
    let shapes = if polyhedra {
        [POLYHEDRA, POLYHEDRA_PRESENT]
    } else {
        [POLYHEDRA_ABSENT, ""]
    };
    compose(&[
        COMMON,
        CONTACT_LAW,
        SPHERE_CONTACT,
        INTEGRATOR,
        POSITION,
        shapes[0],
        shapes[1],
        BINDINGS,
        INTEGRATE,
        POUR,
        SINKS,
        NEIGHBOURS,
        FORCES,
        WALL_GRID,
        WALL_MOTION,
        MOVING_WALLS,
        WALLS,
        [WALL_LOADS_ABSENT, WALL_LOADS][wall_loads as usize],
        CHECKS,
    ])
}

/// Storage buffers of group 0 (bindings 1 to 22 of shaders/bindings.wgsl).
pub const STEP_STORAGE_BUFFERS: u32 = 22;
/// Storage buffers of group 1, the polyhedron tables.
pub const POLYHEDRON_STORAGE_BUFFERS: u32 = 2;

/// Group 0: the step's buffers, 0 params (uniform) then 22 storage buffers;
/// group 1: the polyhedron tables (read only).
pub(crate) fn bind_group_layouts(gpu: &Gpu) -> [wgpu::BindGroupLayout; 2] {
    let entry = |binding: u32, ty: wgpu::BufferBindingType| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let mut step = vec![entry(0, wgpu::BufferBindingType::Uniform)];
    step.extend(
        (1..=STEP_STORAGE_BUFFERS)
            .map(|b| entry(b, wgpu::BufferBindingType::Storage { read_only: false })),
    );
    let shapes: Vec<_> = (0..POLYHEDRON_STORAGE_BUFFERS)
        .map(|b| entry(b, wgpu::BufferBindingType::Storage { read_only: true }))
        .collect();
    let make = |label: &str, entries: &[wgpu::BindGroupLayoutEntry]| {
        gpu.device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries,
            })
    };
    [make("step", &step), make("polyhedra", &shapes)]
}

/// One compute pipeline per kernel, indexed by [`Kernel`].
pub(crate) struct Kernels(Vec<wgpu::ComputePipeline>);

impl Kernels {
    /// Compiles the step's module once and makes every kernel's pipeline from it.
    pub(crate) fn new(
        gpu: &Gpu,
        layouts: &[wgpu::BindGroupLayout; 2],
        polyhedra: bool,
        wall_loads: bool,
    ) -> Self {
        let groups = [Some(&layouts[0]), Some(&layouts[1])];
        let pipeline_layout = gpu
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("step"),
                bind_group_layouts: &groups[..if polyhedra { 2 } else { 1 }],
                immediate_size: 0,
            });
        let module = gpu
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("step"),
                source: wgpu::ShaderSource::Wgsl(step_source_with(polyhedra, wall_loads).into()),
            });
        Kernels(
            Kernel::ALL
                .iter()
                .map(|k| {
                    gpu.device
                        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                            label: Some(k.entry()),
                            layout: Some(&pipeline_layout),
                            module: &module,
                            entry_point: Some(k.entry()),
                            compilation_options: Default::default(),
                            cache: None,
                        })
                })
                .collect(),
        )
    }
}

impl std::ops::Index<Kernel> for Kernels {
    type Output = wgpu::ComputePipeline;
    fn index(&self, k: Kernel) -> &wgpu::ComputePipeline {
        &self.0[k as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kernel_is_an_entry_point_of_the_module() {
        for polyhedra in [false, true] {
            let source = step_source(polyhedra);
            for k in Kernel::ALL {
                assert!(
                    source.contains(&format!("fn {}(", k.entry())),
                    "{} is not in the step's module",
                    k.entry()
                );
            }
        }
    }

    #[test]
    fn a_scene_of_spheres_compiles_no_polyhedron_code() {
        // The model plan's "spheres only: no polyhedron code runs", on the GPU:
        // the sphere module carries only the stubs of polyhedra_absent.wgsl.
        let (spheres, polyhedra) = (step_source(false), step_source(true));
        assert!(!spheres.contains("fn poly_vertex("));
        assert!(polyhedra.contains("fn poly_vertex("));
        // All but the stubs of polyhedron_contact.wgsl is left out.
        assert!(
            polyhedra.len() - spheres.len() > POLYHEDRA.len() * 9 / 10,
            "the sphere module is {} bytes, the polyhedron one {}, polyhedron_contact.wgsl {}",
            spheres.len(),
            polyhedra.len(),
            POLYHEDRA.len()
        );
    }
}
