//! Kiri's integration tests, one binary. What belongs where:
//!
//! - `common`: the independent references (optical depth along a ray by closed form per
//!   voxel or by adaptive quadrature) and the flight-checking helpers.
//! - `free_paths`: sampled free-path distributions against analytic CDFs (constant τ) and
//!   against the references (heterogeneous grids), every model × start × structure (KS).
//! - `transmittance`: ratio tracking against the same references (z-tests).
//! - `majorant_properties`: property tests of conservativeness and DDA covers.
//! - `formats`: file formats read from files written by the reference implementations.
//! - `hot_path`: the tracking hot path allocates nothing (counting allocator).
//! - `extreme_voxels`: a speck of τ up to 10³⁸ renders in bounded time, exactly.
//! - `memory`: structure storage against the density grid's, and large grids.
//! - `chromatic`: hero-channel flights and per-channel transmittances against each channel's
//!   reference, and chromatic renders against one grey render per channel.
//! - `emission`: glowing media against closed forms, both sources, every law and convention.
//! - `render`: white furnace, integrator and structure agreement per pixel, determinism.
//! - `cli`: the real `kiri` binary, on good and bad input.
//! - `fuzz`: a fixed-seed campaign of mutated inputs of every file parser (no panic, hang or
//!   oversized allocation; valid scenes render).
//! - `vdb`: the OpenVDB reader against files OpenVDB wrote, codecs, bad and broken files.
//! - `checkpoint`: checkpoints, SIGKILL/SIGTERM/SIGINT and resume, pass ranges and `kiri merge`,
//!   each final EXR byte for byte against one uninterrupted render.
//! - `world`: media bounded by shapes, surfaces and lights: closed forms at index-matched
//!   surfaces for every law and convention, white furnaces with surfaces, bad worlds, and
//!   `auto`'s pilot rays from the world.
//! - `architecture`: modules use only their own and lower layers of `src/lib.rs`'s list.

mod architecture;
mod checkpoint;
mod chromatic;
mod cli;
mod common;
mod emission;
mod extreme_voxels;
mod formats;
mod free_paths;
mod fuzz;
mod hot_path;
mod majorant_properties;
mod memory;
mod render;
mod sparse;
mod transmittance;
mod vdb;
mod world;
