//! Dense grids as voxel trees: a [`VoxelGrid`] laid into 8³ leaves at an index origin, every
//! voxel active — so a `.vol` grid can be stored sparsely and tests can compare the two storages
//! over the same voxels.

use glam::{DAffine3, IVec3};

use crate::density::VoxelGrid;
use crate::density::voxel_tree::{LEAF_DIM, LEAF_VOXELS, Leaf, VoxelTree};

/// The voxels of `grid` (x fastest) as a tree whose voxel (i, j, k) of the grid is index
/// `origin + (i, j, k)`, all active; leaf voxels outside the grid hold `background` and are
/// inactive.
pub fn tree_from_dense(
    grid: &VoxelGrid,
    origin: IVec3,
    background: f32,
    index_to_world: DAffine3,
) -> VoxelTree {
    let res = grid.res().map(|r| r as i32);
    let hi = origin + IVec3::from(res) - IVec3::ONE;
    let first = origin.div_euclid(IVec3::splat(LEAF_DIM));
    let last = hi.div_euclid(IVec3::splat(LEAF_DIM));
    let mut leaves = Vec::new();
    for bz in first.z..=last.z {
        for by in first.y..=last.y {
            for bx in first.x..=last.x {
                let leaf_origin = IVec3::new(bx, by, bz) * LEAF_DIM;
                let mut values = Box::new([background; LEAF_VOXELS]);
                let mut active = [0u64; 8];
                for offset in 0..LEAF_VOXELS {
                    let o = offset as i32;
                    let g = leaf_origin + IVec3::new(o >> 6, (o >> 3) & 7, o & 7) - origin;
                    if g.cmpge(IVec3::ZERO).all() && g.cmplt(IVec3::from(res)).all() {
                        values[offset] = grid.at(g.x as usize, g.y as usize, g.z as usize);
                        active[offset / 64] |= 1 << (offset % 64);
                    }
                }
                leaves.push(Leaf { origin: leaf_origin, values, active });
            }
        }
    }
    VoxelTree { name: "density".into(), background, leaves, tiles: Vec::new(), index_to_world }
}
