//! # dem-core
//!
//! The model of the DEM simulator, shared by every backend: the scene format
//! ([`scene`]), its checked expansion ([`model::Model`]), materials and pair
//! coefficients ([`material`]), the contact force law ([`contact_law`]), wall
//! geometry ([`geometry`]), time integration ([`integrator`]) and the
//! [`Backend`] trait. SI units throughout: m, kg, s, N.
//!
//! Driving a simulation takes a dozen lines; see the crate docs of `dem-cpu`
//! for a complete example.

pub mod backend;
pub mod bed;
pub mod contact_law;
pub mod error;
pub mod generate;
pub mod geometry;
pub mod hopper;
pub mod integrator;
pub mod material;
pub mod model;
pub mod parry_bridge;
pub mod polyhedron;
pub mod polyhedron_contact;
pub mod real;
pub mod rng;
pub mod scene;
pub mod shape;
pub mod tolerance;

pub use backend::{Backend, Discharge, Fields, StageTimes, Start, State, Summary};
pub use error::{Partner, RunError, SceneError};
pub use model::Model;
pub use real::Real;
