//! What a sparse volume file holds, in its own index space, before Kiri decides how to store it:
//! leaves of 8³ voxels, constant tiles of larger aligned blocks, a background value everywhere
//! else, and the map from index space to world space.
//!
//! This is the hand-over point between a file reader (OpenVDB's tree of 8³ leaves under 16³ and
//! 32³ internal nodes) and the in-memory sparse storage that lookups and majorant structures use.
//! It follows OpenVDB's conventions so a reader can fill it without re-indexing: voxel (i, j, k)
//! has its centre at index coordinate (i, j, k), and a leaf's values are ordered with z fastest,
//! offset = (x − x₀)·64 + (y − y₀)·8 + (z − z₀).

use glam::{DAffine3, IVec3};

/// Voxels per leaf edge.
pub const LEAF_DIM: i32 = 8;
/// Voxels per leaf.
pub const LEAF_VOXELS: usize = 512;

/// One 8³ block of voxels.
#[derive(Clone, Debug, PartialEq)]
pub struct Leaf {
    /// Index of the leaf's first voxel; every component a multiple of [`LEAF_DIM`].
    pub origin: IVec3,
    /// Values, z fastest (see the module docs). Inactive voxels keep the value the file gives
    /// them (usually the background): lookups read it like any other.
    pub values: Box<[f32; LEAF_VOXELS]>,
    /// Active-voxel mask, bit `offset % 64` of word `offset / 64`.
    pub active: [u64; 8],
}

impl Leaf {
    /// Active voxels in this leaf.
    pub fn active_count(&self) -> u64 {
        self.active.iter().map(|w| w.count_ones() as u64).sum()
    }

    /// Whether the voxel at `offset` is active.
    pub fn is_active(&self, offset: usize) -> bool {
        self.active[offset / 64] >> (offset % 64) & 1 == 1
    }
}

/// An aligned cube of voxels that all hold one value (an OpenVDB tile at any level).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tile {
    /// Index of the tile's first voxel; every component a multiple of `size`.
    pub origin: IVec3,
    /// Edge length in voxels: 8 (a leaf-sized tile), 128 (a tile of a 16³ internal node's
    /// child slot, i.e. 16·8) or 4096 (a root-level tile, 32·16·8).
    pub size: i32,
    /// The value of every voxel in the tile.
    pub value: f32,
    /// Whether the tile's voxels are active.
    pub active: bool,
}

impl Tile {
    /// Voxels covered.
    pub fn voxel_count(&self) -> u64 {
        (self.size as u64).pow(3)
    }
}

/// A whole sparse grid as read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct VoxelTree {
    /// The grid's name in its file (`density` by default).
    pub name: String,
    /// The value of every voxel not in a leaf or tile.
    pub background: f32,
    /// Leaves, in any order, no two with the same origin.
    pub leaves: Vec<Leaf>,
    /// Tiles, in any order, disjoint from each other and from the leaves.
    pub tiles: Vec<Tile>,
    /// Index space → world space (voxel centres at integer index coordinates).
    pub index_to_world: DAffine3,
}

impl VoxelTree {
    /// Active voxels: those of active tiles and the active bits of the leaves.
    pub fn active_voxel_count(&self) -> u64 {
        let in_leaves: u64 = self.leaves.iter().map(Leaf::active_count).sum();
        let in_tiles: u64 = self.tiles.iter().filter(|t| t.active).map(Tile::voxel_count).sum();
        in_leaves + in_tiles
    }

    /// Inclusive index bounding box `(min, max)` of the active voxels, `None` when none is
    /// active.
    pub fn active_index_bounds(&self) -> Option<(IVec3, IVec3)> {
        let mut lo = IVec3::MAX;
        let mut hi = IVec3::MIN;
        for leaf in &self.leaves {
            for offset in (0..LEAF_VOXELS).filter(|&o| leaf.is_active(o)) {
                let o = offset as i32;
                let p = leaf.origin + IVec3::new(o >> 6, (o >> 3) & 7, o & 7);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        for tile in self.tiles.iter().filter(|t| t.active) {
            lo = lo.min(tile.origin);
            hi = hi.max(tile.origin + IVec3::splat(tile.size - 1));
        }
        (lo.x <= hi.x).then_some((lo, hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_bounds_follow_the_masks_and_tiles() {
        let mut active = [0u64; 8];
        // Voxel (1, 2, 3) of the leaf at (8, 0, -8): offset 64 + 16 + 3 = 83.
        active[1] |= 1 << (83 - 64);
        let leaf = Leaf { origin: IVec3::new(8, 0, -8), values: Box::new([0.5; LEAF_VOXELS]), active };
        let tile = Tile { origin: IVec3::new(128, 0, 0), size: 128, value: 1.0, active: true };
        let off = Tile { origin: IVec3::new(-128, 0, 0), size: 128, value: 1.0, active: false };
        let tree = VoxelTree {
            name: "density".into(),
            background: 0.0,
            leaves: vec![leaf],
            tiles: vec![tile, off],
            index_to_world: DAffine3::IDENTITY,
        };
        assert_eq!(tree.active_voxel_count(), 1 + 128u64.pow(3));
        assert_eq!(tree.active_index_bounds(), Some((IVec3::new(9, 0, -5), IVec3::new(255, 127, 127))));
        let empty = VoxelTree { leaves: vec![], tiles: vec![], ..tree };
        assert_eq!(empty.active_index_bounds(), None);
    }
}
