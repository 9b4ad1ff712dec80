//! Density fields: where the heterogeneity τ(x) comes from.
//!
//! τ(x) = scale · v(x) where v is a constant or a voxel grid read with nearest or trilinear
//! lookup. The field also answers the question every majorant structure asks: what is the
//! largest τ any lookup can return inside a given box? Bounds are exact for the lookup mode —
//! trilinear interpolation is bounded by the corner voxels it reads, so those are included.

pub mod exact_range;
pub mod field;
pub mod grid;
pub mod noise;
pub mod octave_medium;
pub mod sparse;
pub mod vdb;
pub mod vol;
pub mod voxel_tree;

pub use field::{ConstantTau, DensityField, FieldError, Lookup, NearestTau, TauField, TrilinearTau};
pub use grid::{GridError, VoxelGrid};
pub use noise::OctaveNoise;
pub use octave_medium::OctaveMedium;
pub use sparse::{SparseError, SparseGrid};
pub use vol::{VolError, read_vol, write_vol};
pub use voxel_tree::{Leaf, Tile, VoxelTree};
