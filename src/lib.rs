//! Kiri (霧, "mist"): a fast, unbiased renderer for non-exponential participating media.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod camera;
pub mod cli;
pub mod color;
pub mod density;
pub mod experiment;
pub mod film;
pub mod free_path;
pub mod geometry;
pub mod integrator;
pub mod light;
pub mod majorant;
pub mod phase;
pub mod sampler;
pub mod scene;
pub mod stats;
pub mod tracking;
