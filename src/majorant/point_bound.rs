//! A finer grid of τ maxima, read at a point rather than traversed.
//!
//! A uniform grid's cells trade two costs: fine cells bound tightly (few null collisions, few
//! density lookups) but a flight crosses many of them; coarse cells are crossed quickly but
//! bound loosely. A [`PointBound`] takes the tightness of a fine grid without its crossings:
//! flights traverse the coarse cells, and at each tentative collision the tracker reads the
//! fine cell holding the point — one cache-resident load, no traversal — and evaluates the
//! law at it, σ(τ_fine, s). Where u·σ̄ is already above that bound the collision is null
//! without a density lookup (two-stage thinning, the same decision a lookup would give, so the
//! same flights bit for bit). The density grid is usually far larger than the cache, so a
//! lookup saved is a memory miss saved. (Shadow rays do not use it: see
//! [`residual_ratio_track`](crate::tracking::ratio::residual_ratio_track).)
//!
//! The maxima are stored as bfloat16 rounded *up* (the top 16 bits of the f32, plus one ulp if
//! any lower bit was set): decoding is a shift, every stored value is ≥ the exact maximum (at
//! most 2⁻⁷ above it), and a value beyond f32's range stays +∞. Half the memory of f32 and the
//! same guarantee: the bound never falls below a lookup.

use crate::density::DensityField;
use crate::geometry::Vec3;

use super::GridFrame;
use super::grid::per_cell;

/// The most bytes a point bound takes: small enough to stay in a core's L2 cache (a point
/// bound that misses the cache saves a lookup's miss only to pay its own — measured: on the
/// seed's medium a 64³ point bound, 512 KiB, made `auto` 8–13 % slower where 32³ made it
/// 4–9 % faster).
pub const MAX_BYTES: usize = 64 * 1024;

/// The largest share of the density's bytes a point bound may take: a density that small stays
/// in cache itself, and its lookups are cheap already.
pub const MAX_SHARE: f64 = 0.0625;

/// Per-cell τ maxima of a fine uniform grid over the medium's box, looked up at points.
#[derive(Clone, Debug)]
pub struct PointBound {
    frame: GridFrame,
    res: [usize; 3],
    /// bfloat16 bit patterns, rounded up, x fastest.
    tau_max: Vec<u16>,
}

impl PointBound {
    /// The maxima of `field` over `res` cells (each bounds every lookup inside its cell, as a
    /// traversed grid's cells do: [`DensityField::tau_max_in`]).
    pub fn new(field: &DensityField, res: [usize; 3]) -> Self {
        let tau_max = per_cell(res, |lo, hi| field.tau_max_in(lo, hi)).into_iter().map(bf16_up).collect();
        Self { frame: GridFrame::new(&field.bounds(), res), res, tau_max }
    }

    /// The point bound a grid of `grid_res` cells over `field` gets: the grid refined by the
    /// largest integer factor that keeps it within [`MAX_BYTES`], no finer than the voxels (a
    /// cell smaller than a voxel reads the same voxels), within [`MAX_SHARE`] of the density's
    /// bytes; `None` where that is not finer than the grid itself (or the field is a constant,
    /// which every cell bounds exactly).
    pub fn res_for(field: &DensityField, grid_res: [usize; 3]) -> Option<[usize; 3]> {
        let voxels = field.voxel_res();
        let max_cells = MAX_BYTES / std::mem::size_of::<u16>();
        let cells = grid_res.iter().product::<usize>().max(1);
        let factor = (1..).take_while(|f: &usize| f.pow(3) * cells <= max_cells).last().unwrap_or(1);
        let mut res = [0; 3];
        for a in 0..3 {
            res[a] = (grid_res[a] * factor).min(voxels[a]).max(grid_res[a]);
        }
        let bytes = res.iter().product::<usize>() * std::mem::size_of::<u16>();
        let finer = (0..3).any(|a| res[a] > grid_res[a]);
        (finer && bytes as f64 <= MAX_SHARE * field.bytes() as f64).then_some(res)
    }

    /// An upper bound on every lookup at `p` (a world point inside the medium's box).
    #[inline(always)]
    pub fn tau_max_at(&self, p: Vec3) -> f32 {
        f32::from_bits(u32::from(self.tau_max[self.frame.cell_of(p)]) << 16)
    }

    /// Cells per axis.
    pub fn res(&self) -> [usize; 3] {
        self.res
    }

    /// Bytes of storage.
    pub fn bytes(&self) -> usize {
        self.tau_max.len() * std::mem::size_of::<u16>()
    }
}

/// The smallest bfloat16 ≥ `x` (as bits); +∞ for NaN, 0 for `x` ≤ 0.
fn bf16_up(x: f32) -> u16 {
    if x.is_nan() {
        return 0x7f80;
    }
    if x <= 0.0 {
        return 0;
    }
    let bits = x.to_bits();
    // Positive floats are ordered like their bit patterns: one more in the top half is the
    // next bfloat16 up (the largest finite value's successor is +∞).
    let top = (bits >> 16) + u32::from(bits & 0xffff != 0);
    top as u16
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::{Lookup, VoxelGrid};
    use crate::geometry::Aabb;
    use crate::sampler::Sampler;

    fn decode(h: u16) -> f32 {
        f32::from_bits(u32::from(h) << 16)
    }

    #[test]
    fn bfloat16_rounds_up_and_keeps_the_range() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..100_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let x = f32::from_bits((state >> 32) as u32 & 0x7fff_ffff);
            if x.is_nan() {
                continue;
            }
            let y = decode(bf16_up(x));
            assert!(y >= x, "{x:e} rounded down to {y:e}");
            assert!(x == 0.0 || y.is_infinite() || y <= x * (1.0 + 1.0 / 128.0) || x < f32::MIN_POSITIVE);
        }
        assert_eq!(decode(bf16_up(f32::MAX)), f32::INFINITY);
        assert_eq!(decode(bf16_up(f32::INFINITY)), f32::INFINITY);
        assert_eq!(decode(bf16_up(f32::NAN)), f32::INFINITY);
        assert_eq!(decode(bf16_up(-0.0)), 0.0);
        assert_eq!(decode(bf16_up(1.0)), 1.0);
    }

    #[test]
    fn the_bound_holds_at_every_point_for_both_lookups() {
        let bounds = Aabb::new(Vec3::new(-1.0, -2.0, 0.5), Vec3::new(2.0, 1.0, 2.5));
        let res = [9, 7, 5];
        let mut sampler = Sampler::new(3, 1, 0);
        let values: Vec<f32> =
            (0..res.iter().product::<usize>()).map(|_| sampler.next_f32().powi(6) * 40.0).collect();
        for lookup in [Lookup::Nearest, Lookup::Trilinear] {
            let grid = VoxelGrid::new(res, values.clone()).unwrap();
            let field = DensityField::grid(bounds, 1.5, grid, lookup).unwrap();
            let bound = PointBound::new(&field, [13, 6, 11]);
            for _ in 0..200_000 {
                let u = Vec3::new(sampler.next_f32(), sampler.next_f32(), sampler.next_f32());
                let p = bounds.min + u * bounds.extent();
                assert!(field.tau(p) <= bound.tau_max_at(p), "{lookup:?} at {p:?}");
            }
            // The box's faces and corners, where the cell is clamped.
            for p in [bounds.min, bounds.max, Vec3::new(bounds.max.x, bounds.min.y, bounds.max.z)] {
                assert!(field.tau(p) <= bound.tau_max_at(p));
            }
        }
    }

    #[test]
    fn resolution_follows_the_grid_the_voxels_and_the_memory_share() {
        let bounds = Aabb::UNIT;
        let dense = |n: usize| {
            let grid = VoxelGrid::new([n; 3], vec![1.0; n * n * n]).unwrap();
            DensityField::grid(bounds, 1.0, grid, Lookup::Trilinear).unwrap()
        };
        // 32³ cells of 2 bytes: the most that fits MAX_BYTES.
        assert_eq!(PointBound::res_for(&dense(128), [16; 3]), Some([32; 3]));
        assert_eq!(PointBound::res_for(&dense(128), [8; 3]), Some([32; 3]));
        assert_eq!(PointBound::res_for(&dense(128), [5; 3]), Some([30; 3]));
        // No finer grid fits.
        assert_eq!(PointBound::res_for(&dense(128), [32; 3]), None);
        // A small grid is its own best bound (it stays in cache): over the memory share.
        assert_eq!(PointBound::res_for(&dense(48), [16; 3]), None);
        assert_eq!(PointBound::res_for(&DensityField::constant(bounds, 2.0).unwrap(), [16; 3]), None);
        // Capped by the voxels along a thin axis.
        let grid = VoxelGrid::new([128, 128, 20], vec![1.0; 128 * 128 * 20]).unwrap();
        let slab = DensityField::grid(bounds, 1.0, grid, Lookup::Trilinear).unwrap();
        assert_eq!(PointBound::res_for(&slab, [10, 10, 8]), Some([30, 30, 20]));
        // Nothing where it would be no finer than the grid.
        assert_eq!(PointBound::res_for(&slab, [128, 128, 20]), None);
    }
}
