//! The range of τ along a short piece of a ray, as tight as the lookup allows: what the
//! majorant structures use to refine their bound locally around extreme voxels.
//!
//! [`DensityField::tau_max_in`] bounds a box by the *voxels* a lookup there may read, which is
//! exact for a cell of many voxels but never shrinks below one voxel's support: inside the
//! 2-voxel support of a speck of τ = 10³⁸ (a valid, opaque voxel) every trilinear box gets the
//! speck's value, however far from it the interpolated τ really is. Here the box is bounded by
//! the *interpolant* itself: trilinear interpolation is multilinear inside each cell between
//! eight voxel centres, so its extremes over an axis-aligned box lie at the corners of the
//! pieces the centre lattice cuts the box into — points each of whose coordinates is a box
//! face or a lattice plane inside the box. As the box shrinks, the range closes in on τ along
//! the ray, which is what lets a bisection isolate a speck. Nearest lookup is piecewise
//! constant, so its exact range is the range of the voxels the box touches.
//!
//! **Rounding.** A tracker looks τ up at `ray.at(t)` computed in f32, which can land a few ulp
//! beyond the exact segment; the box is widened by that much (not by the millivoxel band the
//! cell bounds use, which would smear a speck's value over a slab of its neighbours).

use crate::geometry::Vec3;

use super::VoxelGrid;
use super::field::{DensityField, DensitySource, Lookup, TrilinearTau};

/// Largest number of lattice planes per axis inside a box before the range falls back to the
/// voxels read (conservative, one voxel's support): beyond it the box spans several voxels and
/// the cell-level bound is as good.
const MAX_PLANES: usize = 4;

/// Ulps of rounding allowed for in a computed lookup point or voxel coordinate.
const ROUNDING_ULPS: f32 = 8.0;

impl DensityField {
    /// `(max, min)` of τ over every lookup a tracker can make at `ray.at(t)` for t between the
    /// two points `p` and `q` (world points on one ray, in either order): exact for the
    /// lookup's interpolant up to f32 rounding, so it shrinks with the segment.
    pub fn tau_range_between(&self, p: Vec3, q: Vec3) -> (f32, f32) {
        let bounds = self.bounds();
        let (grid, lookup) = match self.source() {
            DensitySource::Constant(v) => return (self.scale() * v, self.scale() * v),
            DensitySource::Grid { grid, lookup } => (grid.as_ref(), *lookup),
            DensitySource::Sparse { .. } => {
                // The sparse grid's region bounds (its voxels, not yet its interpolant):
                // conservative, and exact down to one voxel's support.
                let lo = bounds.to_local(p.min(q));
                let hi = bounds.to_local(p.max(q));
                return (self.tau_max_in(lo, hi), self.tau_min_in(lo, hi));
            }
        };
        let band = ROUNDING_ULPS * f32::EPSILON * p.abs().max(q.abs()).max_element().max(1e-30);
        let lo_w = p.min(q) - Vec3::splat(band);
        let hi_w = p.max(q) + Vec3::splat(band);
        let res = grid.res();
        let n = Vec3::new(res[0] as f32, res[1] as f32, res[2] as f32);
        let to_voxel = n / bounds.extent();
        // Voxel coordinates of the box, as the lookups compute them (x·n of the box-local
        // coordinate; minus ½ for trilinear, whose centres sit at integers), widened for their
        // own rounding.
        let shift = if lookup == Lookup::Trilinear { 0.5 } else { 0.0 };
        let widen = |u: Vec3| ROUNDING_ULPS * f32::EPSILON * (u.abs() + Vec3::ONE);
        let ulo = (lo_w - bounds.min) * to_voxel - Vec3::splat(shift);
        let uhi = (hi_w - bounds.min) * to_voxel - Vec3::splat(shift);
        let (ulo, uhi) = (ulo - widen(ulo), uhi + widen(uhi));
        let last = n - Vec3::ONE;
        match lookup {
            Lookup::Nearest => {
                let range = voxel_range(ulo, uhi, last, 0);
                let s = self.scale();
                (s * grid.max_in(range.0, range.1), s * grid.min_in(range.0, range.1))
            }
            Lookup::Trilinear => {
                let (ulo, uhi) = (ulo.clamp(Vec3::ZERO, last), uhi.clamp(Vec3::ZERO, last));
                let planes: [Vec<f32>; 3] = std::array::from_fn(|a| axis_candidates(ulo[a], uhi[a]));
                if planes.iter().any(|c| c.len() > MAX_PLANES + 2) {
                    let range = voxel_range(ulo, uhi, last, 1);
                    let s = self.scale();
                    return (s * grid.max_in(range.0, range.1), s * grid.min_in(range.0, range.1));
                }
                let view = TrilinearTau::new(bounds, self.scale(), grid);
                let (mut max, mut min) = (0.0f32, f32::INFINITY);
                for &z in &planes[2] {
                    for &y in &planes[1] {
                        for &x in &planes[0] {
                            let tau = view.at_voxel(Vec3::new(x, y, z));
                            max = max.max(tau);
                            min = min.min(tau);
                        }
                    }
                }
                (max, min)
            }
        }
    }
}

/// The box faces `lo`, `hi` of one axis (voxel coordinates) and every lattice plane strictly
/// between them.
fn axis_candidates(lo: f32, hi: f32) -> Vec<f32> {
    let mut c = vec![lo];
    let mut plane = lo.floor() + 1.0;
    while plane < hi && c.len() <= MAX_PLANES + 1 {
        c.push(plane);
        plane += 1.0;
    }
    c.push(hi);
    c
}

/// Inclusive voxel index range covering voxel coordinates `[lo, hi]`, plus `extra` voxels
/// above (the upper corners a trilinear lookup reads), clamped to the grid.
fn voxel_range(lo: Vec3, hi: Vec3, last: Vec3, extra: usize) -> ([usize; 3], [usize; 3]) {
    let lo = lo.floor().clamp(Vec3::ZERO, last);
    let hi = hi.floor().clamp(Vec3::ZERO, last);
    let lim = [last.x as usize, last.y as usize, last.z as usize];
    let ilo = [lo.x as usize, lo.y as usize, lo.z as usize];
    let ihi = [0, 1, 2].map(|a| (hi[a] as usize + extra).min(lim[a]));
    (ilo, ihi)
}

/// The voxel of `grid` holding the largest value in the inclusive index range, and the value.
pub fn argmax_in(grid: &VoxelGrid, lo: [usize; 3], hi: [usize; 3]) -> ([usize; 3], f32) {
    let mut best = (lo, f32::NEG_INFINITY);
    for z in lo[2]..=hi[2] {
        for y in lo[1]..=hi[1] {
            for x in lo[0]..=hi[0] {
                let v = grid.at(x, y, z);
                if v > best.1 {
                    best = ([x, y, z], v);
                }
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;
    use crate::sampler::Sampler;

    /// An 8³ grid of ones with one speck of 10³⁸ at voxel (4, 3, 5).
    fn speck(lookup: Lookup) -> DensityField {
        let mut data = vec![1.0f32; 512];
        data[4 + 8 * 3 + 64 * 5] = 1e38;
        DensityField::grid(Aabb::UNIT, 1.0, VoxelGrid::new([8; 3], data).unwrap(), lookup).unwrap()
    }

    /// The range bounds every lookup on the piece, for both lookups, pieces of every length.
    #[test]
    fn range_bounds_every_lookup_on_the_piece() {
        for lookup in [Lookup::Nearest, Lookup::Trilinear] {
            let field = speck(lookup);
            let mut s = Sampler::new(3, 0, 0);
            for i in 0..20_000 {
                let o = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32());
                let d = (Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) - Vec3::splat(0.5)).normalize();
                let len = 10f32.powf(-6.0 * s.next_f32()) * 0.3;
                let (p, q) = (o, o + d * len);
                let (max, min) = field.tau_range_between(p, q);
                for k in 0..=8 {
                    let tau = field.tau(o + d * (len * k as f32 / 8.0));
                    assert!(
                        tau <= max * (1.0 + 1e-6) && tau >= min * (1.0 - 1e-6),
                        "{lookup} #{i}: {tau} ∉ [{min}, {max}]"
                    );
                }
            }
        }
    }

    /// Far from the speck, a short piece's range is the ones around it, not the speck: the range
    /// shrinks with the piece (where the voxel-read bound would stay 10³⁸ across the support).
    #[test]
    fn range_shrinks_onto_the_interpolant() {
        let field = speck(Lookup::Trilinear);
        // Voxel centre (4.5, 3.5, 5.5)/8 holds the speck; 0.7 voxel to its −x side the
        // interpolant is 0.3 · 10³⁸ + 0.7, and 1.2 voxels away it is 1 (outside the support).
        let at = |dx: f32| Vec3::new((4.5 + dx) / 8.0, 3.5 / 8.0, 5.5 / 8.0);
        let (max, min) = field.tau_range_between(at(-1.2), at(-1.1));
        assert_eq!((max, min), (1.0, 1.0));
        let (max, min) = field.tau_range_between(at(-0.7001), at(-0.6999));
        assert!(max / min < 1.001 && (max / 0.3e38 - 1.0).abs() < 1e-3, "{max} {min}");
        let (max, _) = field.tau_range_between(at(-0.2), at(0.2));
        assert_eq!(max, 1e38);
        let nearest = speck(Lookup::Nearest);
        assert_eq!(nearest.tau_range_between(at(-0.9), at(-0.6)), (1.0, 1.0));
        assert_eq!(nearest.tau_range_between(at(-0.4), at(0.4)), (1e38, 1e38));
    }
}
