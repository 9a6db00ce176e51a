//! # dem-core
//!
//! The model of the DEM simulator, shared by every backend. Read it in the
//! order data flows (docs/ARCHITECTURE.md):
//!
//! 1. [`scene`]: what a user writes: the RON scene format, the hopper
//!    builder, particle packings, shape files.
//! 2. [`model`]: the checked, expanded model that backends run
//!    ([`Model::load`]): every particle listed, every wall in elements,
//!    every check of the input, each failure a [`SceneError`] that names the
//!    place and the fix.
//! 3. [`physics`]: what every backend computes: materials, the contact force
//!    law, wall geometry, integration, shapes, polyhedra and their contact
//!    rule, the narrow-phase entry.
//! 4. [`backend`]: the [`Backend`] trait every backend implements (step,
//!    query, reset), its query types, stage timings, and what is shared by
//!    the backends' step loops (restarts, the energy scale).
//!
//! [`checkpoint`] writes a saved run ([`Backend::save`]) to a file that a
//! kill cannot leave half-written, and reads it back checked whole.
//! [`ending`] says when a run has nothing left to simulate before its end
//! time. [`position`] holds a particle's place so that nearby places
//! subtract accurately in f32 (a voxel and an offset). [`wall_loads`] sums
//! what each wall takes from the particles. SI units throughout: m,
//! kg, s, N. Driving a simulation takes a dozen lines; see the crate docs of
//! `dem-cpu` for a complete example.

pub mod backend;
#[doc(hidden)]
pub mod bench_bed;
pub mod checkpoint;
pub mod drum;
pub mod ending;
pub mod error;
pub mod model;
pub mod physics;
pub mod position;
pub mod real;
pub mod rng;
pub mod scene;
pub mod verify;
pub mod wall_loads;

pub use backend::{
    Backend, ContactForces, Discharge, Fields, PairForce, Saved, StageTimes, Start, State, Summary,
};
pub use error::{MachineError, Partner, RunError, SceneError, StartError};
pub use model::Model;
pub use real::Real;
