//! Kiri (霧, "mist"): a fast, unbiased renderer for non-exponential participating media.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod cli;
pub mod color;
pub mod density;
pub mod free_path;
pub mod geometry;
pub mod majorant;
pub mod sampler;
pub mod stats;
pub mod tracking;
