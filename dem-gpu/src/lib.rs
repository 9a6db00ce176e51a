//! # dem-gpu: the GPU backend
//!
//! The same physics as dem-cpu in wgpu compute shaders (WGSL), behind the same
//! [`Backend`](dem_core::Backend) trait, in f32. The whole step runs on the
//! device: integration, a hashed grid rebuilt each step by a counting sort,
//! sphere, polyhedron and wall contacts gathered per particle (no float
//! atomics), gates, sinks and the discharge log. It runs on any adapter wgpu
//! finds (Vulkan, Metal, DX12, GL), Mesa's software Vulkan device included.
//!
//! The step's stages, the same as the CPU backend's, each a WGSL file in
//! `src/shaders` (its header names its Rust twin and what it reads and writes):
//!
//! - `integrate.wgsl`: the clock, the half kicks and the drift;
//! - `sinks.wgsl`: particles behind a sink leave, logged;
//! - `neighbours.wgsl`: the hashed grid, by a counting sort;
//! - `forces.wgsl`: each particle gathers its contacts' forces;
//! - `walls.wgsl`: its wall contacts (run inside the gather);
//! - `checks.wgsl`: non-finite values, overlaps and the energy sums;
//!
//! over `bindings.wgsl` (the buffers: the twin of [`layout`]) and the physics
//! twins, each the WGSL port of one Rust module of dem-core: `common.wgsl`,
//! `contact_law.wgsl`, `sphere_contact.wgsl`, `integrator.wgsl`,
//! `polyhedron_contact.wgsl` (or `polyhedra_absent.wgsl` for scenes of
//! spheres). Each is tested against its twin (tests/contact_law.rs,
//! tests/sphere_contact.rs, tests/integrator.rs, tests/polyhedron_kernels.rs;
//! whole steps in tests/backend.rs).
//!
//! On the host: [`pipelines`] joins the WGSL into one module and makes the
//! pipelines; `upload` puts a model in buffers; `encode` holds the step as a
//! table of dispatches; `readback` reads status, discharges, failures and
//! energy sums; `timing` splits device time by stage where the adapter has
//! timestamp queries; `saved` saves a run's state buffers and restores them
//! (`Backend::save`, `Start::Saved`); [`backend`] ties them together as
//! [`GpuBackend`].
//!
//! ```no_run
//! use dem_core::{Backend, Fields, Model};
//! use dem_gpu::{device::Gpu, GpuBackend};
//!
//! let model = Model::load(std::path::Path::new("data/scenes/single-bounce.ron")).unwrap();
//! let gpu = Gpu::new().expect("a GPU adapter");
//! let mut sim = GpuBackend::new(&model, gpu).unwrap();
//! sim.step(1000).unwrap();
//! let state = sim.query(Fields { positions: true, ..Fields::NONE });
//! println!("z = {}", state.positions[0][2]);
//! ```

pub mod backend;
pub mod device;
mod encode;
pub mod layout;
pub mod pipelines;
pub mod poly_table;
mod readback;
mod saved;
mod stages;
mod timing;
mod upload;

pub use backend::GpuBackend;
