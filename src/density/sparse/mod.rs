//! Sparse voxel storage in memory: a [`SparseGrid`] built from a [`VoxelTree`](super::VoxelTree)
//! (what a `.vdb` reader hands over), read with nearest or trilinear lookup, and bounded over
//! any index box fast enough that every majorant structure builds over it unchanged.
//!
//! **Layout: a brick map.** The active index bounding box, widened by the one voxel a trilinear
//! lookup at its faces reads, is cut into 8³ blocks aligned like OpenVDB's leaves; a dense table
//! holds one `u32` slot per block. A slot is an 8³ brick of values: one per leaf of the file
//! that is not uniform, and one shared brick per distinct constant (the background, each tile
//! value, every uniform leaf's value). A lookup is two dependent loads — the table, then the
//! brick — with no branch on the kind of block, since a constant brick holds 512 copies of its
//! value. Memory is 4 bytes per block of the bounding box plus 2 KiB per non-uniform leaf: for a
//! cloud whose active voxels fill a few % of its box, the table is ~1 % of the bricks, and the
//! bricks exceed the active voxels' own f32 data only by the partly active leaves at the
//! surface. A shallow tree (OpenVDB's 16³/32³ internal nodes) would save the table for huge,
//! mostly empty boxes at the price of two more dependent loads per lookup; clouds that fit in
//! memory at all are well within the table's reach ([`MAX_TABLE_BLOCKS`]), so the flat table
//! wins on lookup speed.
//!
//! **Bounds.** Each slot keeps the max and min of its 512 values, so the max or min over an index
//! box costs one comparison per block it covers fully, and per-voxel work only in the partly
//! covered non-constant blocks at its faces: over empty space and tiles, none.

mod convert;
mod grid;
mod lookup;
#[cfg(test)]
mod tests;

pub use convert::tree_from_dense;
pub use grid::{MAX_TABLE_BLOCKS, SparseError, SparseGrid};
pub use lookup::{SparseNearestTau, SparseTrilinearTau};
