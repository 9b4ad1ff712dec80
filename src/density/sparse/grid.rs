//! The brick map: building it from a [`VoxelTree`], reading single voxels, and bounding index
//! boxes.

use std::collections::HashMap;
use std::collections::hash_map::Entry;

use glam::{DAffine3, DVec3, IVec3};

use crate::density::grid::checked_voxel_count;
use crate::density::voxel_tree::{LEAF_DIM, LEAF_VOXELS, VoxelTree};
use crate::density::{GridError, VoxelGrid};

/// Largest number of 8³ blocks the slot table may have (2²⁶: a 256 MiB table over a
/// 3,200³-voxel box). A bounding box beyond it is an absurd extent — usually one stray active
/// voxel far from the rest, or a root-level active tile — and fails clearly rather than
/// exhausting memory.
pub const MAX_TABLE_BLOCKS: usize = 1 << 26;

/// What makes a voxel tree impossible to store.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SparseError {
    /// No voxel is active, so the medium has no extent.
    #[error("grid '{0}' has no active voxels: the medium would be empty")]
    Empty(String),
    /// A voxel (of a leaf or a tile) holds NaN, an infinity or a negative value.
    #[error(
        "grid '{grid}': voxel ({}, {}, {}) holds {value}: densities must be finite and non-negative",
        index.x, index.y, index.z
    )]
    BadValue {
        /// The grid's name.
        grid: String,
        /// The voxel's index coordinates.
        index: IVec3,
        /// The offending value.
        value: f32,
    },
    /// The background is NaN, infinite or negative.
    #[error("grid '{grid}': background {value} must be finite and non-negative")]
    BadBackground {
        /// The grid's name.
        grid: String,
        /// The background value.
        value: f32,
    },
    /// The active voxels span more blocks than [`MAX_TABLE_BLOCKS`], or their ring leaves the
    /// i32 index range.
    #[error(
        "grid '{grid}': the active voxels span index {lo} ..= {hi}, {blocks} blocks of 8^3 with their ring: more than the {MAX_TABLE_BLOCKS} Kiri stores, or beyond the i32 index range"
    )]
    Extent {
        /// The grid's name.
        grid: String,
        /// Lowest active index.
        lo: IVec3,
        /// Highest active index.
        hi: IVec3,
        /// Blocks the table would need.
        blocks: u64,
    },
    /// A leaf or tile breaks the tree's structure (misaligned, bad size, overlapping).
    #[error("grid '{grid}': {what}")]
    Malformed {
        /// The grid's name.
        grid: String,
        /// What is wrong.
        what: String,
    },
    /// The index-to-world map is singular or not finite.
    #[error("grid '{0}': the index-to-world transform is singular or not finite")]
    Transform(String),
}

/// Sparse voxel values over the active region of a [`VoxelTree`], in the convention of
/// [`VoxelGrid`] so that [`DensityField`](crate::density::DensityField) maps a box onto it the
/// same way.
///
/// **Voxel convention.** OpenVDB voxel (i, j, k) has its centre at index coordinate (i, j, k)
/// and fills [i − ½, i + ½) on each axis. The medium's box is the active index bounding box
/// `lo ..= hi` widened by ½ voxel, `[lo − ½, hi + ½]`; over it the grid behaves as a dense grid
/// of `res = hi − lo + 1` voxels in Kiri's (Mitsuba's) convention, voxel `lo + n` filling
/// `[n, n + 1)/res` of the box with its centre at `(n + ½)/res`. Voxel *n* of that virtual grid
/// is file voxel `lo + n`; n runs over `−1 ..= res` here, the outer ring (n = −1 and n = res)
/// being the voxels just outside the active box, which hold the background (or whatever the
/// file has there). Nearest lookup clamps to `0 .. res`, like the dense grid; trilinear does not
/// clamp at the faces as the dense grid does, but reads the ring — the file's values beyond the
/// active region, usually the background, as OpenVDB's samplers do.
#[derive(Clone, Debug)]
pub struct SparseGrid {
    name: String,
    /// Index of the virtual grid's voxel 0 (the lowest active index).
    active_lo: IVec3,
    /// Active bounding box size in voxels.
    res: [usize; 3],
    /// Offset added to a virtual voxel index to reach table coordinates (voxels from the
    /// table's first block corner); 1 ..= 8 on each axis.
    pad: IVec3,
    /// Blocks per table axis.
    blocks: [usize; 3],
    /// The slot of each block, x fastest.
    table: Vec<u32>,
    /// 512 values per slot, z fastest within a brick (the file's leaf order).
    values: Vec<f32>,
    /// Largest and smallest value of each slot.
    slot_max: Vec<f32>,
    slot_min: Vec<f32>,
    /// Slots `0 .. constant_slots` are uniform bricks.
    constant_slots: u32,
    background: f32,
    active_voxels: u64,
    max: f32,
    index_to_world: DAffine3,
}

/// Offset of voxel (x, y, z) within a brick: z fastest, as in the file's leaves.
#[inline(always)]
fn brick_offset(x: i32, y: i32, z: i32) -> usize {
    ((x << 6) | (y << 3) | z) as usize
}

fn check_value(grid: &str, index: IVec3, value: f32) -> Result<(), SparseError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(SparseError::BadValue { grid: grid.into(), index, value })
    }
}

/// The constant slots: one per distinct value, deduplicated by bit pattern.
struct Constants {
    index: HashMap<u32, u32>,
    values: Vec<f32>,
}

impl Constants {
    fn slot(&mut self, value: f32) -> u32 {
        match self.index.entry(value.to_bits()) {
            Entry::Occupied(e) => *e.get(),
            Entry::Vacant(e) => {
                self.values.push(value);
                *e.insert(self.values.len() as u32 - 1)
            }
        }
    }
}

impl SparseGrid {
    /// Stores `tree`'s values over its active bounding box (plus the one-voxel ring trilinear
    /// reads). Every value a lookup can read — active or not, leaves, tiles and background — is
    /// checked to be finite and non-negative; leaves and tiles must be aligned and disjoint.
    pub fn from_tree(tree: &VoxelTree) -> Result<Self, SparseError> {
        let name = tree.name.as_str();
        let malformed = |what: String| SparseError::Malformed { grid: name.into(), what };
        if !(tree.background.is_finite() && tree.background >= 0.0) {
            return Err(SparseError::BadBackground { grid: name.into(), value: tree.background });
        }
        let m = tree.index_to_world.matrix3;
        let det = m.determinant();
        if !(det.is_finite() && det != 0.0 && tree.index_to_world.translation.is_finite()) {
            return Err(SparseError::Transform(name.into()));
        }
        let (lo, hi) = tree.active_index_bounds().ok_or_else(|| SparseError::Empty(name.into()))?;
        // The table covers lo − 1 ..= hi + 1 in whole aligned blocks; computed in i64 so that
        // indices near i32's range cannot overflow.
        let block_lo = (lo.as_i64vec3() - 1).div_euclid(glam::I64Vec3::splat(LEAF_DIM as i64));
        let block_hi = (hi.as_i64vec3() + 1).div_euclid(glam::I64Vec3::splat(LEAF_DIM as i64));
        let nb = block_hi - block_lo + 1;
        let total = (nb.x as u64).saturating_mul(nb.y as u64).saturating_mul(nb.z as u64);
        let corners_fit = (block_lo * 8).cmpge(glam::I64Vec3::splat(i32::MIN as i64)).all()
            && ((block_hi + 1) * 8).cmple(glam::I64Vec3::splat(i32::MAX as i64)).all();
        if total > MAX_TABLE_BLOCKS as u64 || !corners_fit {
            return Err(SparseError::Extent { grid: name.into(), lo, hi, blocks: total });
        }
        let blocks = [nb.x as usize, nb.y as usize, nb.z as usize];
        let table_origin = (block_lo * LEAF_DIM as i64).as_ivec3();
        let res = [(hi.x - lo.x + 1) as usize, (hi.y - lo.y + 1) as usize, (hi.z - lo.z + 1) as usize];
        // The table lies inside i32 index space (lo − 1 − 7 ≥ i32::MIN cannot fail for an
        // active voxel); the block of an aligned origin is (origin − table origin) / 8.
        let block_of = |origin: IVec3| -> Option<usize> {
            let b = (origin.as_i64vec3() - table_origin.as_i64vec3()).div_euclid(glam::I64Vec3::splat(8));
            let inside = (0..3).all(|a| b[a] >= 0 && (b[a] as usize) < blocks[a]);
            inside.then(|| b.x as usize + blocks[0] * (b.y as usize + blocks[1] * b.z as usize))
        };

        let mut constants = Constants { index: HashMap::new(), values: Vec::new() };
        let background_slot = constants.slot(tree.background);
        let mut table = vec![background_slot; total as usize];
        let mut assigned = vec![false; total as usize];
        let mut claim = |block: usize, what: &dyn Fn() -> String| -> Result<(), SparseError> {
            if std::mem::replace(&mut assigned[block], true) {
                return Err(malformed(format!("{} overlaps another leaf or tile", what())));
            }
            Ok(())
        };

        // Tiles: shared constant slots over the blocks they cover inside the table.
        for tile in &tree.tiles {
            let what = || format!("tile at {} of size {}", tile.origin, tile.size);
            if tile.size < LEAF_DIM
                || tile.size % LEAF_DIM != 0
                || tile.origin.rem_euclid(IVec3::splat(tile.size)) != IVec3::ZERO
            {
                return Err(malformed(format!("{} is not an aligned multiple of 8", what())));
            }
            let t_lo = tile.origin.as_i64vec3();
            let t_hi = t_lo + (tile.size as i64 - 1);
            let table_lo = table_origin.as_i64vec3();
            let table_hi =
                table_lo + glam::I64Vec3::new(blocks[0] as i64, blocks[1] as i64, blocks[2] as i64) * 8 - 1;
            let c_lo = t_lo.max(table_lo);
            let c_hi = t_hi.min(table_hi);
            if (0..3).any(|a| c_lo[a] > c_hi[a]) {
                continue; // never read
            }
            check_value(name, tile.origin, tile.value)?;
            let slot = constants.slot(tile.value);
            let b_lo = (c_lo - table_lo) / 8;
            let b_hi = (c_hi - table_lo) / 8;
            for bz in b_lo.z..=b_hi.z {
                for by in b_lo.y..=b_hi.y {
                    for bx in b_lo.x..=b_hi.x {
                        let b = bx as usize + blocks[0] * (by as usize + blocks[1] * bz as usize);
                        claim(b, &what)?;
                        table[b] = slot;
                    }
                }
            }
        }

        // Leaves: validated, uniform ones folded into constant slots, the rest kept as bricks.
        let mut kept: Vec<(usize, usize)> = Vec::new(); // (block, leaf index)
        for (li, leaf) in tree.leaves.iter().enumerate() {
            let what = || format!("leaf at {}", leaf.origin);
            if leaf.origin.rem_euclid(IVec3::splat(LEAF_DIM)) != IVec3::ZERO {
                return Err(malformed(format!("{} is not aligned to 8", what())));
            }
            let Some(block) = block_of(leaf.origin) else {
                continue; // outside the active box and its ring: never read
            };
            claim(block, &what)?;
            for (offset, &value) in leaf.values.iter().enumerate() {
                let o = offset as i32;
                check_value(name, leaf.origin + IVec3::new(o >> 6, (o >> 3) & 7, o & 7), value)?;
            }
            let first = leaf.values[0];
            if leaf.values.iter().all(|v| v.to_bits() == first.to_bits()) {
                table[block] = constants.slot(first);
            } else {
                kept.push((block, li));
            }
        }

        let constant_slots = constants.values.len() as u32;
        let slots = constants.values.len() + kept.len();
        let mut values = Vec::with_capacity(slots * LEAF_VOXELS);
        let mut slot_max = Vec::with_capacity(slots);
        let mut slot_min = Vec::with_capacity(slots);
        for &v in &constants.values {
            values.extend(std::iter::repeat_n(v, LEAF_VOXELS));
            slot_max.push(v);
            slot_min.push(v);
        }
        for (i, &(block, li)) in kept.iter().enumerate() {
            let leaf = &tree.leaves[li];
            values.extend_from_slice(&leaf.values[..]);
            slot_max.push(leaf.values.iter().copied().fold(0.0f32, f32::max));
            slot_min.push(leaf.values.iter().copied().fold(f32::INFINITY, f32::min));
            table[block] = constant_slots + i as u32;
        }
        let max = table.iter().map(|&s| slot_max[s as usize]).fold(0.0f32, f32::max);
        Ok(Self {
            name: name.into(),
            active_lo: lo,
            res,
            pad: lo - table_origin,
            blocks,
            table,
            values,
            slot_max,
            slot_min,
            constant_slots,
            background: tree.background,
            active_voxels: tree.active_voxel_count(),
            max,
            index_to_world: tree.index_to_world,
        })
    }

    /// The grid's name in its file.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Voxels per axis of the active bounding box (the virtual dense grid's resolution).
    pub fn res(&self) -> [usize; 3] {
        self.res
    }

    /// Index of the lowest active voxel: voxel 0 of the virtual grid.
    pub fn active_lo(&self) -> IVec3 {
        self.active_lo
    }

    /// The medium's box in index coordinates: the active bounding box widened by ½ voxel.
    pub fn index_box(&self) -> (DVec3, DVec3) {
        let lo = self.active_lo.as_dvec3() - 0.5;
        let n = DVec3::new(self.res[0] as f64, self.res[1] as f64, self.res[2] as f64);
        (lo, lo + n)
    }

    /// The file's index → world map.
    pub fn index_to_world(&self) -> DAffine3 {
        self.index_to_world
    }

    /// The value of voxels outside every leaf and tile.
    pub fn background(&self) -> f32 {
        self.background
    }

    /// Active voxels of the tree the grid was built from.
    pub fn active_voxels(&self) -> u64 {
        self.active_voxels
    }

    /// Bricks stored: uniform ones (shared) and leaf payloads.
    pub fn slot_counts(&self) -> (usize, usize) {
        (self.constant_slots as usize, self.slot_max.len() - self.constant_slots as usize)
    }

    /// Largest value any lookup can read.
    pub fn max(&self) -> f32 {
        self.max
    }

    /// Bytes of memory held: the table, the bricks and their bounds (what `kiri info` reports).
    pub fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.name.len()
            + self.table.capacity() * std::mem::size_of::<u32>()
            + (self.values.capacity() + self.slot_max.capacity() + self.slot_min.capacity())
                * std::mem::size_of::<f32>()
    }

    /// Blocks per table axis.
    pub(super) fn blocks(&self) -> [usize; 3] {
        self.blocks
    }

    /// Table coordinates of virtual voxel `n` (n ∈ −1 ..= res on each axis).
    #[inline(always)]
    pub(super) fn pad(&self) -> IVec3 {
        self.pad
    }

    /// The slot table, x fastest.
    #[inline(always)]
    pub(super) fn table(&self) -> &[u32] {
        &self.table
    }

    /// The bricks.
    #[inline(always)]
    pub(super) fn values(&self) -> &[f32] {
        &self.values
    }

    /// The value at table coordinates `v` (voxels from the table's corner; in range).
    #[inline(always)]
    pub(super) fn at_table(&self, v: IVec3) -> f32 {
        let b: IVec3 = v >> 3i32;
        let block = b.x as usize + self.blocks[0] * (b.y as usize + self.blocks[1] * b.z as usize);
        let slot = self.table[block] as usize;
        self.values[slot * LEAF_VOXELS + brick_offset(v.x & 7, v.y & 7, v.z & 7)]
    }

    /// The value of virtual voxel `n` (clamped into −1 ..= res).
    pub fn at(&self, n: IVec3) -> f32 {
        let res = IVec3::new(self.res[0] as i32, self.res[1] as i32, self.res[2] as i32);
        self.at_table(n.clamp(IVec3::splat(-1), res) + self.pad)
    }

    /// Largest value over the inclusive virtual voxel box `lo ..= hi` (clamped into −1 ..= res).
    pub fn max_in(&self, lo: IVec3, hi: IVec3) -> f32 {
        self.fold_in(lo, hi, 0.0, &self.slot_max, f32::max)
    }

    /// Smallest value over the inclusive virtual voxel box `lo ..= hi` (clamped into −1 ..= res).
    pub fn min_in(&self, lo: IVec3, hi: IVec3) -> f32 {
        self.fold_in(lo, hi, f32::INFINITY, &self.slot_min, f32::min)
    }

    /// Folds `op` over the values of a voxel box: a whole block or a constant one by its
    /// summary, a partly covered brick voxel by voxel.
    fn fold_in(&self, lo: IVec3, hi: IVec3, init: f32, summary: &[f32], op: fn(f32, f32) -> f32) -> f32 {
        let res = IVec3::new(self.res[0] as i32, self.res[1] as i32, self.res[2] as i32);
        let lo = lo.clamp(IVec3::splat(-1), res) + self.pad;
        let hi = hi.clamp(IVec3::splat(-1), res) + self.pad;
        if (0..3).any(|a| lo[a] > hi[a]) {
            return init;
        }
        let (b_lo, b_hi): (IVec3, IVec3) = (lo >> 3i32, hi >> 3i32);
        let mut acc = init;
        for bz in b_lo.z..=b_hi.z {
            for by in b_lo.y..=b_hi.y {
                for bx in b_lo.x..=b_hi.x {
                    let b = IVec3::new(bx, by, bz);
                    let block = bx as usize + self.blocks[0] * (by as usize + self.blocks[1] * bz as usize);
                    let slot = self.table[block];
                    let corner = b * LEAF_DIM;
                    let v_lo = (lo - corner).max(IVec3::ZERO);
                    let v_hi = (hi - corner).min(IVec3::splat(LEAF_DIM - 1));
                    let whole = v_lo == IVec3::ZERO && v_hi == IVec3::splat(LEAF_DIM - 1);
                    if whole || slot < self.constant_slots {
                        acc = op(acc, summary[slot as usize]);
                        continue;
                    }
                    let brick = &self.values[slot as usize * LEAF_VOXELS..][..LEAF_VOXELS];
                    for x in v_lo.x..=v_hi.x {
                        for y in v_lo.y..=v_hi.y {
                            let row = &brick[brick_offset(x, y, v_lo.z)..=brick_offset(x, y, v_hi.z)];
                            acc = row.iter().fold(acc, |a, &v| op(a, v));
                        }
                    }
                }
            }
        }
        acc
    }

    /// The same values over the active bounding box as a dense [`VoxelGrid`] (x fastest): for
    /// comparisons and for measuring what sparsity costs. Lookups agree with the sparse grid's
    /// everywhere except, for trilinear, within ½ voxel of the box's faces, where the dense grid
    /// clamps and the sparse one reads the ring.
    pub fn to_dense(&self) -> Result<VoxelGrid, GridError> {
        let n = checked_voxel_count(self.res)?;
        let mut data = Vec::with_capacity(n);
        for z in 0..self.res[2] as i32 {
            for y in 0..self.res[1] as i32 {
                for x in 0..self.res[0] as i32 {
                    data.push(self.at_table(IVec3::new(x, y, z) + self.pad));
                }
            }
        }
        VoxelGrid::new(self.res, data)
    }
}
