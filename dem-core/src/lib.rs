//! # dem-core
//!
//! The model of the DEM simulator, shared by every backend: what a user
//! writes, what it is checked and expanded into, the physics every backend
//! computes, and the [`Backend`] trait. SI units throughout: m, kg, s, N.
//! Driving a simulation takes a dozen lines; see the crate docs of `dem-cpu`
//! for a complete example.
//!
//! The modules, in layers (docs/ARCHITECTURE.md; a module imports only from
//! its own layer and those above it in this list):
//!
//! 1. Numbers: [`real`] the floating-point type a backend runs in and how it
//!    holds a position; [`position`] positions as a voxel and an offset in
//!    f32, so that nearby positions subtract accurately; [`rng`] the seeded
//!    draws of packings and pours; [`error`] the errors, each naming the
//!    place and the fix ([`SceneError`], [`StartError`], [`RunError`]).
//! 2. [`physics`]: materials, the contact force law, wall geometry and the
//!    wall grid, prescribed wall motion, integration, shapes, polyhedra and
//!    their contact rule, the narrow-phase entry.
//! 3. [`scene`]: the RON scene format, the lab hopper builder, packings,
//!    shape and wall files.
//! 4. [`model`]: the checked, expanded model that backends run
//!    ([`Model::load`]): every particle listed, every wall in elements, the
//!    time step chosen, the run-time guards' bounds, the warnings.
//! 5. [`backend`]: the [`Backend`] trait (step, query, discharges, reset,
//!    save) and its query types; [`wall_loads`] what each wall takes from
//!    the particles; [`checkpoint`] a saved run as a file that a kill cannot
//!    leave half-written, read back checked whole; [`ending`] when a run has
//!    nothing left to simulate.
//!
//! With the `fixtures` feature, the scenes and readers that tests, benches
//! and the tool share: `verify` (closed-form scenes: impacts, a sliding
//! block), `drum` (the rotating drum and a LIGGGHTS dump reader),
//! `bench_bed` (the benchmark bed). A library user needs none of them.

pub mod backend;
#[cfg(feature = "fixtures")]
pub mod bench_bed;
pub mod checkpoint;
#[cfg(feature = "fixtures")]
pub mod drum;
pub mod ending;
pub mod error;
pub mod model;
pub mod physics;
pub mod position;
pub mod real;
pub mod rng;
pub mod scene;
#[cfg(feature = "fixtures")]
pub mod verify;
pub mod wall_loads;

pub use backend::{
    Backend, ContactForces, Discharge, Fields, PairForce, Saved, StageTimes, Start, State, Summary,
};
pub use error::{MachineError, Partner, RunError, SceneError, StartError};
pub use model::Model;
pub use real::Real;
