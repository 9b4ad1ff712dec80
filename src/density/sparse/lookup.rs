//! The two lookup views of a [`SparseGrid`] over a box, allocation-free and monomorphized like
//! the dense grid's ([`NearestTau`](crate::density::NearestTau),
//! [`TrilinearTau`](crate::density::TrilinearTau)), whose arithmetic they repeat step for step so
//! that equal voxels give bit-identical values.

use glam::{IVec3, Vec3};

use crate::density::TauField;
use crate::density::voxel_tree::LEAF_VOXELS;
use crate::geometry::Aabb;

use super::SparseGrid;

/// The world → virtual-voxel map of a sparse grid over a box (see [`SparseGrid`]).
#[derive(Clone, Copy, Debug)]
struct SparseMap {
    min: Vec3,
    to_voxel: Vec3,
    /// res − 1: the last voxel of the virtual grid.
    last: Vec3,
    /// res: the upper ring.
    res: Vec3,
    pad: IVec3,
}

impl SparseMap {
    fn new(bounds: Aabb, grid: &SparseGrid) -> Self {
        let r = grid.res();
        let res = Vec3::new(r[0] as f32, r[1] as f32, r[2] as f32);
        Self { min: bounds.min, to_voxel: res / bounds.extent(), last: res - Vec3::ONE, res, pad: grid.pad() }
    }
}

/// Nearest-voxel lookup of a sparse grid.
#[derive(Clone, Copy, Debug)]
pub struct SparseNearestTau<'a> {
    grid: &'a SparseGrid,
    map: SparseMap,
    scale: f32,
}

impl<'a> SparseNearestTau<'a> {
    /// A view of `grid` over `bounds`.
    pub fn new(bounds: Aabb, scale: f32, grid: &'a SparseGrid) -> Self {
        Self { grid, map: SparseMap::new(bounds, grid), scale }
    }
}

impl TauField for SparseNearestTau<'_> {
    #[inline(always)]
    fn tau(&self, p: Vec3) -> f32 {
        // As the dense grid: clamp in float (NaN goes to 0), truncate (= floor for u ≥ 0).
        let u = ((p - self.map.min) * self.map.to_voxel).clamp(Vec3::ZERO, self.map.last);
        self.scale * self.grid.at_table(u.as_ivec3() + self.map.pad)
    }
}

/// Trilinear lookup of a sparse grid between voxel centres; beyond the outermost active centres
/// it interpolates towards the ring outside (the background), where the dense grid clamps.
#[derive(Clone, Copy, Debug)]
pub struct SparseTrilinearTau<'a> {
    grid: &'a SparseGrid,
    map: SparseMap,
    scale: f32,
}

impl<'a> SparseTrilinearTau<'a> {
    /// A view of `grid` over `bounds`.
    pub fn new(bounds: Aabb, scale: f32, grid: &'a SparseGrid) -> Self {
        Self { grid, map: SparseMap::new(bounds, grid), scale }
    }
}

impl TauField for SparseTrilinearTau<'_> {
    #[inline(always)]
    fn tau(&self, p: Vec3) -> f32 {
        let m = &self.map;
        // Voxel centres at integer u; the ring's centres are u = −1 and u = res.
        let u = ((p - m.min) * m.to_voxel - Vec3::splat(0.5)).clamp(Vec3::splat(-1.0), m.res);
        // floor(u) without a libm call: truncation, one less where it rounded up (u < 0); the
        // lower corner stays at most res − 1 so the upper one is still inside the ring.
        let t = u.as_ivec3();
        let i = IVec3::select(t.as_vec3().cmpgt(u), t - IVec3::ONE, t).min(m.last.as_ivec3());
        let f = u - i.as_vec3();
        let v = i + m.pad;
        let w = v & IVec3::splat(7);
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let [d000, d100, d010, d110, d001, d101, d011, d111] = if w.cmplt(IVec3::splat(7)).all() {
            // All eight corners in one brick (343 of 512 cells): one table load.
            let g = self.grid;
            let b: IVec3 = v >> 3i32;
            let blocks = g.blocks();
            let block = b.x as usize + blocks[0] * (b.y as usize + blocks[1] * b.z as usize);
            let base = g.table()[block] as usize * LEAF_VOXELS + ((w.x << 6) | (w.y << 3) | w.z) as usize;
            let c = &g.values()[base..base + 64 + 8 + 2];
            [c[0], c[64], c[8], c[72], c[1], c[65], c[9], c[73]]
        } else {
            let g = self.grid;
            let at = |dx: i32, dy: i32, dz: i32| g.at_table(v + IVec3::new(dx, dy, dz));
            [
                at(0, 0, 0),
                at(1, 0, 0),
                at(0, 1, 0),
                at(1, 1, 0),
                at(0, 0, 1),
                at(1, 0, 1),
                at(0, 1, 1),
                at(1, 1, 1),
            ]
        };
        let c00 = lerp(d000, d100, f.x);
        let c10 = lerp(d010, d110, f.x);
        let c01 = lerp(d001, d101, f.x);
        let c11 = lerp(d011, d111, f.x);
        self.scale * lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z)
    }
}
