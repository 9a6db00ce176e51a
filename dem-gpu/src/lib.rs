//! # dem-gpu: the GPU backend
//!
//! The same physics as dem-cpu in wgpu compute shaders (WGSL), behind the same
//! [`Backend`](dem_core::Backend) trait, in f32. The whole step runs on the
//! device: integration, a hashed grid rebuilt each step by a counting sort,
//! sphere, polyhedron and wall contacts gathered per particle (no float
//! atomics), gates, sinks and the discharge log. It runs on any adapter wgpu
//! finds (Vulkan, Metal, DX12, GL), Mesa's software Vulkan device included.
//!
//! Each WGSL file in `src/shaders` mirrors one Rust module of dem-core or
//! dem-cpu (named at its top) and is tested against it (tests/kernels.rs,
//! tests/polyhedron_kernels.rs, tests/backend.rs).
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
pub mod layout;
pub mod poly_table;

pub use backend::GpuBackend;
