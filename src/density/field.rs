//! The density field τ(x) = scale · v(x) and its monomorphized lookup views.

use std::sync::Arc;

use crate::closed_set::ClosedSet;
use crate::geometry::{Aabb, BoxError, LocalFrame, PlacementError, Vec3, place_box};

use super::noise::NoiseConfigError;
use super::sparse::SparseGrid;
use super::{GridError, VoxelGrid};

/// How a grid is read between voxel centres.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Lookup {
    /// `nearest`: piecewise constant, the voxel containing the point.
    Nearest,
    /// `trilinear`: trilinear between the eight surrounding voxel centres, indices clamped at
    /// the faces (Mitsuba 3's convention).
    #[default]
    Trilinear,
}

impl ClosedSet for Lookup {
    const WHAT: &'static str = "lookup";
    const VARIANTS: &'static [Self] = &[Lookup::Nearest, Lookup::Trilinear];

    fn name(self) -> &'static str {
        match self {
            Lookup::Nearest => "nearest",
            Lookup::Trilinear => "trilinear",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Lookup::Nearest => "Piecewise constant: the voxel containing the point",
            Lookup::Trilinear => {
                "Trilinear between the eight surrounding voxel centres, indices clamped at the faces \
                 (Mitsuba 3's convention)"
            }
        }
    }
}

crate::closed_set_traits!(Lookup);

/// What is wrong with a density field request.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FieldError {
    /// The box.
    #[error(transparent)]
    Bounds(#[from] BoxError),
    /// Negative or non-finite scale.
    #[error("density scale must be finite and non-negative, got {0}")]
    Scale(f32),
    /// Negative or non-finite constant.
    #[error("constant density must be finite and non-negative, got {0}")]
    Constant(f32),
    /// The voxel grid.
    #[error(transparent)]
    Grid(#[from] GridError),
    /// The scale times the largest voxel is beyond f32.
    #[error("density scale {scale} times the largest voxel {max:e} overflows f32 (τ must stay below 3.4e38)")]
    Overflow {
        /// The scale.
        scale: f32,
        /// The largest voxel value.
        max: f32,
    },
    /// The octave-noise medium's K.
    #[error("K must be finite and > 0, got {0}")]
    K(f32),
    /// The octave-noise medium's E.
    #[error("E must be finite and >= 1, got {0}")]
    E(f32),
    /// The octave noise's parameters.
    #[error(transparent)]
    Noise(#[from] NoiseConfigError),
    /// A sparse grid's placement in the world.
    #[error("sparse grid placement: {0}")]
    Placement(#[from] PlacementError),
}

/// Where the values v(x) come from.
#[derive(Clone, Debug)]
pub enum DensitySource {
    /// The same value everywhere in the box.
    Constant(f32),
    /// A voxel grid over the box (shared, since several media may reuse one large grid).
    Grid {
        /// The voxels.
        grid: Arc<VoxelGrid>,
        /// How they are read.
        lookup: Lookup,
    },
    /// A sparse grid (a `.vdb` file's) over the box: its active bounding box widened by ½ voxel
    /// (see [`SparseGrid`] for the convention).
    Sparse {
        /// The voxels.
        grid: Arc<SparseGrid>,
        /// How they are read.
        lookup: Lookup,
    },
}

/// τ(x) = scale · v(x) over an axis-aligned box, zero outside it.
#[derive(Clone, Debug)]
pub struct DensityField {
    bounds: Aabb,
    scale: f32,
    source: DensitySource,
}

/// Half-width, in voxels, of the band around a region's faces whose voxels the region's bound
/// includes: a lookup point computed as `o + t·d` near a face may land a rounding error on the
/// far side of it. 10⁻³ voxel covers the rounding of rays that start ten box sizes away.
const FACE_BAND_VOXELS: f32 = 1e-3;

impl DensityField {
    /// A field over `bounds` (validated by the caller) with `scale ≥ 0` applied to `source`.
    pub fn new(bounds: Aabb, scale: f32, source: DensitySource) -> Result<Self, FieldError> {
        bounds.validate()?;
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(FieldError::Scale(scale));
        }
        if let DensitySource::Constant(v) = source
            && !(v.is_finite() && v >= 0.0)
        {
            return Err(FieldError::Constant(v));
        }
        let max = match &source {
            DensitySource::Constant(v) => *v,
            DensitySource::Grid { grid, .. } => grid.max(),
            DensitySource::Sparse { grid, .. } => grid.max(),
        };
        if !(scale * max).is_finite() {
            return Err(FieldError::Overflow { scale, max });
        }
        Ok(Self { bounds, scale, source })
    }

    /// A constant τ over `bounds`.
    pub fn constant(bounds: Aabb, tau: f32) -> Result<Self, FieldError> {
        Self::new(bounds, 1.0, DensitySource::Constant(tau))
    }

    /// A grid scaled by `scale` over `bounds`.
    pub fn grid(bounds: Aabb, scale: f32, grid: VoxelGrid, lookup: Lookup) -> Result<Self, FieldError> {
        Self::new(bounds, scale, DensitySource::Grid { grid: Arc::new(grid), lookup })
    }

    /// A sparse grid scaled by `scale` over `bounds` (the grid's index box, mapped to the
    /// medium's frame).
    pub fn sparse(
        bounds: Aabb,
        scale: f32,
        grid: Arc<SparseGrid>,
        lookup: Lookup,
    ) -> Result<Self, FieldError> {
        Self::new(bounds, scale, DensitySource::Sparse { grid, lookup })
    }

    /// A sparse grid placed in the world by `to_world ∘ index_to_world` (the file's map, then
    /// the scene's): the field over the grid's index box (its active voxels widened by ½) in
    /// the medium's frame, and that frame (see [`place_box`]: None when the map is axis-aligned,
    /// so the box is tracked in world space).
    pub fn placed_sparse(
        grid: Arc<SparseGrid>,
        to_world: glam::DAffine3,
        scale: f32,
        lookup: Lookup,
    ) -> Result<(Self, Option<LocalFrame>), FieldError> {
        let (lo, hi) = grid.index_box();
        let (bounds, frame) = place_box(to_world * grid.index_to_world(), lo, hi)?;
        Ok((Self::sparse(bounds, scale, grid, lookup)?, frame))
    }

    /// Voxels per axis of the grid behind the field (1 for a constant): finer majorant cells
    /// than half a voxel cannot bound tighter.
    pub fn voxel_res(&self) -> [usize; 3] {
        match &self.source {
            DensitySource::Constant(_) => [1; 3],
            DensitySource::Grid { grid, .. } => grid.res(),
            DensitySource::Sparse { grid, .. } => grid.res(),
        }
    }

    /// The box the medium fills.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The multiplier applied to the source values.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// Where the values come from.
    pub fn source(&self) -> &DensitySource {
        &self.source
    }

    /// Bytes of voxel storage (0 for a constant).
    pub fn bytes(&self) -> usize {
        match &self.source {
            DensitySource::Constant(_) => 0,
            DensitySource::Grid { grid, .. } => grid.bytes(),
            DensitySource::Sparse { grid, .. } => grid.bytes(),
        }
    }

    /// Largest τ anywhere in the box.
    pub fn tau_max(&self) -> f32 {
        self.tau_max_in(Vec3::ZERO, Vec3::ONE)
    }

    /// The voxels a lookup at any point of the box-local region `[lo, hi]` (coordinates in
    /// `[0, 1]³`) reads — corners included for trilinear, plus the rounding band of
    /// [`FACE_BAND_VOXELS`] — as an inclusive index range.
    fn read_range(grid: &VoxelGrid, lookup: Lookup, lo: Vec3, hi: Vec3) -> ([usize; 3], [usize; 3]) {
        let res = grid.res();
        let (shift, extra) = match lookup {
            Lookup::Nearest => (0.0, 0),
            Lookup::Trilinear => (0.5, 1),
        };
        let mut ilo = [0usize; 3];
        let mut ihi = [0usize; 3];
        for a in 0..3 {
            let n = res[a] as f32;
            let last = res[a] - 1;
            let first_read = (lo[a] * n - shift - FACE_BAND_VOXELS).floor();
            let last_read = (hi[a] * n - shift + FACE_BAND_VOXELS).floor();
            ilo[a] = (first_read.max(0.0) as usize).min(last);
            ihi[a] = ((last_read.max(0.0) as usize) + extra).min(last);
        }
        (ilo, ihi)
    }

    /// The same for a sparse grid, whose trilinear lookup also reads the ring of voxels just
    /// outside its box (virtual indices −1 and res) instead of clamping.
    fn sparse_read_range(
        grid: &SparseGrid,
        lookup: Lookup,
        lo: Vec3,
        hi: Vec3,
    ) -> (glam::IVec3, glam::IVec3) {
        let res = grid.res();
        let (first, last) = Self::read_span(res, lookup, lo, hi);
        let (floor, ceil) = match lookup {
            Lookup::Nearest => (0.0, -1.0),
            Lookup::Trilinear => (-1.0, 0.0),
        };
        let clamp = |v: Vec3| {
            let top = Vec3::new(res[0] as f32, res[1] as f32, res[2] as f32) + Vec3::splat(ceil);
            v.clamp(Vec3::splat(floor), top).as_ivec3()
        };
        (clamp(first), clamp(last))
    }

    /// First and last voxel (as floats, unclamped below the ring) that a lookup in `[lo, hi]`
    /// reads on each axis of a `res` grid, the rounding band included. The last is taken as the
    /// dense grid's [`read_range`](Self::read_range) takes it (at least voxel 0 before the
    /// trilinear neighbour is added), so over the same voxels both bound alike.
    fn read_span(res: [usize; 3], lookup: Lookup, lo: Vec3, hi: Vec3) -> (Vec3, Vec3) {
        let (shift, extra) = match lookup {
            Lookup::Nearest => (0.0, 0.0),
            Lookup::Trilinear => (0.5, 1.0),
        };
        let n = Vec3::new(res[0] as f32, res[1] as f32, res[2] as f32);
        let first = (lo * n - Vec3::splat(shift + FACE_BAND_VOXELS)).floor();
        let last =
            (hi * n - Vec3::splat(shift - FACE_BAND_VOXELS)).floor().max(Vec3::ZERO) + Vec3::splat(extra);
        (first, last)
    }

    /// Largest τ that a lookup at any point of the box-local region `[lo, hi]` (coordinates in
    /// `[0, 1]³`) can return: the largest of the voxels the lookup mode reads there.
    pub fn tau_max_in(&self, lo: Vec3, hi: Vec3) -> f32 {
        match &self.source {
            DensitySource::Constant(v) => self.scale * v,
            DensitySource::Grid { grid, lookup } => {
                let (ilo, ihi) = Self::read_range(grid, *lookup, lo, hi);
                self.scale * grid.max_in(ilo, ihi)
            }
            DensitySource::Sparse { grid, lookup } => {
                let (ilo, ihi) = Self::sparse_read_range(grid, *lookup, lo, hi);
                self.scale * grid.max_in(ilo, ihi)
            }
        }
    }

    /// Smallest τ that a lookup at any point of `[lo, hi]` can return: the smallest of the voxels
    /// read there (a trilinear value is a convex combination of its corners, so never below
    /// their minimum). The minorant of residual ratio tracking.
    pub fn tau_min_in(&self, lo: Vec3, hi: Vec3) -> f32 {
        match &self.source {
            DensitySource::Constant(v) => self.scale * v,
            DensitySource::Grid { grid, lookup } => {
                let (ilo, ihi) = Self::read_range(grid, *lookup, lo, hi);
                self.scale * grid.min_in(ilo, ihi)
            }
            DensitySource::Sparse { grid, lookup } => {
                let (ilo, ihi) = Self::sparse_read_range(grid, *lookup, lo, hi);
                self.scale * grid.min_in(ilo, ihi)
            }
        }
    }

    /// τ at a world point (dispatched: for tests and setup, not the hot path).
    pub fn tau(&self, p: Vec3) -> f32 {
        crate::dispatch_field!(self, f => f.tau(p))
    }
}

/// A concrete, borrowed view of a density field with one lookup mode, so that trackers are
/// monomorphized over it. Points are world points inside the field's box.
pub trait TauField: Sync {
    /// τ(p) in 1/length.
    fn tau(&self, p: Vec3) -> f32;

    /// Hints the cache to fetch what [`tau`](Self::tau) at `p` will read, so that a caller with
    /// other work to do meanwhile (another flight) finds it there. Computes nothing; the
    /// default, for views held in registers or in small tables, does nothing.
    #[inline(always)]
    fn prefetch(&self, _p: Vec3) {}
}

/// Runs `$body` with `$f` bound to the concrete [`TauField`] view of `$field`
/// (a `&DensityField`): the single dispatch point for lookups.
#[macro_export]
macro_rules! dispatch_field {
    ($field:expr, $f:ident => $body:expr) => {{
        let field: &$crate::density::DensityField = $field;
        match field.source() {
            $crate::density::field::DensitySource::Constant(v) => {
                let $f = $crate::density::ConstantTau { tau: field.scale() * v };
                $body
            }
            $crate::density::field::DensitySource::Grid { grid, lookup } => match lookup {
                $crate::density::Lookup::Nearest => {
                    let $f = $crate::density::NearestTau::new(field.bounds(), field.scale(), grid);
                    $body
                }
                $crate::density::Lookup::Trilinear => {
                    let $f = $crate::density::TrilinearTau::new(field.bounds(), field.scale(), grid);
                    $body
                }
            },
            $crate::density::field::DensitySource::Sparse { grid, lookup } => match lookup {
                $crate::density::Lookup::Nearest => {
                    let $f =
                        $crate::density::sparse::SparseNearestTau::new(field.bounds(), field.scale(), grid);
                    $body
                }
                $crate::density::Lookup::Trilinear => {
                    let $f =
                        $crate::density::sparse::SparseTrilinearTau::new(field.bounds(), field.scale(), grid);
                    $body
                }
            },
        }
    }};
}

/// A constant τ.
#[derive(Clone, Copy, Debug)]
pub struct ConstantTau {
    /// The value.
    pub tau: f32,
}

impl TauField for ConstantTau {
    #[inline(always)]
    fn tau(&self, _p: Vec3) -> f32 {
        self.tau
    }
}

/// The precomputed world → voxel-coordinate map shared by both grid views.
#[derive(Clone, Copy, Debug)]
struct VoxelMap {
    min: Vec3,
    to_voxel: Vec3,
    nx: usize,
    nxy: usize,
    last: Vec3,
}

impl VoxelMap {
    fn new(bounds: Aabb, grid: &VoxelGrid) -> Self {
        let res = grid.res();
        let res_f = Vec3::new(res[0] as f32, res[1] as f32, res[2] as f32);
        Self {
            min: bounds.min,
            to_voxel: res_f / bounds.extent(),
            nx: res[0],
            nxy: res[0] * res[1],
            last: res_f - Vec3::ONE,
        }
    }
}

/// Nearest-voxel lookup.
#[derive(Clone, Copy, Debug)]
pub struct NearestTau<'a> {
    data: &'a [f32],
    map: VoxelMap,
    scale: f32,
}

impl<'a> NearestTau<'a> {
    /// A view of `grid` over `bounds`.
    pub fn new(bounds: Aabb, scale: f32, grid: &'a VoxelGrid) -> Self {
        Self { data: grid.data(), map: VoxelMap::new(bounds, grid), scale }
    }
}

impl TauField for NearestTau<'_> {
    #[inline(always)]
    fn tau(&self, p: Vec3) -> f32 {
        // Clamping in float before the cast keeps the index in range (and maps NaN to 0).
        let u = ((p - self.map.min) * self.map.to_voxel).clamp(Vec3::ZERO, self.map.last);
        let i = u.x as usize + self.map.nx * (u.y as usize) + self.map.nxy * (u.z as usize);
        self.scale * self.data[i]
    }

    #[inline(always)]
    fn prefetch(&self, p: Vec3) {
        let u = ((p - self.map.min) * self.map.to_voxel).clamp(Vec3::ZERO, self.map.last);
        let i = u.x as usize + self.map.nx * (u.y as usize) + self.map.nxy * (u.z as usize);
        crate::memory::prefetch(&self.data[i]);
    }
}

/// Trilinear lookup between voxel centres, clamped at the faces.
#[derive(Clone, Copy, Debug)]
pub struct TrilinearTau<'a> {
    data: &'a [f32],
    map: VoxelMap,
    scale: f32,
}

impl<'a> TrilinearTau<'a> {
    /// A view of `grid` over `bounds`.
    pub fn new(bounds: Aabb, scale: f32, grid: &'a VoxelGrid) -> Self {
        Self { data: grid.data(), map: VoxelMap::new(bounds, grid), scale }
    }
}

impl TauField for TrilinearTau<'_> {
    #[inline(always)]
    fn tau(&self, p: Vec3) -> f32 {
        let m = &self.map;
        // Voxel centres sit at integer coordinates after the −½ shift; clamping to
        // [0, n − 1] implements Mitsuba's clamp-at-the-faces.
        self.at_voxel(((p - m.min) * m.to_voxel - Vec3::splat(0.5)).clamp(Vec3::ZERO, m.last))
    }

    /// The four rows of two voxels the interpolation reads (a row's second voxel shares its
    /// cache line unless the first ends one, when the line after is fetched too).
    #[inline(always)]
    fn prefetch(&self, p: Vec3) {
        let m = &self.map;
        let u = ((p - m.min) * m.to_voxel - Vec3::splat(0.5)).clamp(Vec3::ZERO, m.last);
        let (x, y, z) = (u.x as usize, u.y as usize, u.z as usize);
        let dx = usize::from((x as f32) < m.last.x);
        let dy = if (y as f32) < m.last.y { m.nx } else { 0 };
        let dz = if (z as f32) < m.last.z { m.nxy } else { 0 };
        let base = x + m.nx * y + m.nxy * z;
        for row in [base, base + dy, base + dz, base + dy + dz] {
            crate::memory::prefetch(&self.data[row]);
            crate::memory::prefetch(&self.data[row + dx]);
        }
    }
}

impl TrilinearTau<'_> {
    /// τ at voxel coordinates `u ∈ [0, n − 1]³` (centres at integers): the interpolation that
    /// [`TauField::tau`] does after mapping the point.
    #[inline(always)]
    pub fn at_voxel(&self, u: Vec3) -> f32 {
        let m = &self.map;
        // u ≥ 0 after the clamp, so truncation is floor (and avoids a libm call on x86-64).
        let (x, y, z) = (u.x as usize, u.y as usize, u.z as usize);
        let i0 = Vec3::new(x as f32, y as f32, z as f32);
        let f = u - i0;
        // Neighbour offsets are 0 on an axis whose lower index is already the last voxel.
        let dx = usize::from(i0.x < m.last.x);
        let dy = if i0.y < m.last.y { m.nx } else { 0 };
        let dz = if i0.z < m.last.z { m.nxy } else { 0 };
        let base = x + m.nx * y + m.nxy * z;
        let d = self.data;
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let c00 = lerp(d[base], d[base + dx], f.x);
        let c10 = lerp(d[base + dy], d[base + dy + dx], f.x);
        let c01 = lerp(d[base + dz], d[base + dz + dx], f.x);
        let c11 = lerp(d[base + dz + dy], d[base + dz + dy + dx], f.x);
        self.scale * lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp_grid() -> VoxelGrid {
        // v = x index + 10 y + 100 z on a 4×3×2 grid.
        let data = (0..24).map(|i| ((i % 4) + 10 * ((i / 4) % 3) + 100 * (i / 12)) as f32).collect();
        VoxelGrid::new([4, 3, 2], data).unwrap()
    }

    #[test]
    fn lookups_follow_mitsuba_conventions() {
        let b = Aabb::new(Vec3::new(-1.0, 0.0, 0.0), Vec3::new(3.0, 3.0, 2.0));
        let g = ramp_grid();
        let nearest = DensityField::grid(b, 2.0, g.clone(), Lookup::Nearest).unwrap();
        let tri = DensityField::grid(b, 2.0, g, Lookup::Trilinear).unwrap();
        // Voxel centres: world x = −1 + (i + ½), y = j + ½, z = k + ½.
        let centre = Vec3::new(0.5, 1.5, 0.5); // voxel (1, 1, 0)
        assert_eq!(nearest.tau(centre), 2.0 * 11.0);
        assert_eq!(tri.tau(centre), 2.0 * 11.0);
        // Halfway between x-centres 1 and 2 the trilinear value is their mean; the ramp is linear.
        assert!((tri.tau(Vec3::new(1.0, 1.5, 1.0)) - 2.0 * (1.5 + 10.0 + 50.0)).abs() < 1e-4);
        // Clamped at the faces: beyond the first centre the value stays that of voxel 0.
        assert_eq!(tri.tau(Vec3::new(-1.0, 0.0, 0.0)), 0.0);
        assert_eq!(tri.tau(Vec3::new(3.0, 3.0, 2.0)), 2.0 * 123.0);
    }

    #[test]
    fn region_bounds_are_exact_for_the_lookup() {
        let g = ramp_grid();
        let nearest = DensityField::grid(Aabb::UNIT, 1.0, g.clone(), Lookup::Nearest).unwrap();
        let tri = DensityField::grid(Aabb::UNIT, 1.0, g, Lookup::Trilinear).unwrap();
        // x ∈ [0, 0.3] covers voxel 0 and part of voxel 1 (faces at 0.25, 0.5).
        let (lo, hi) = (Vec3::ZERO, Vec3::new(0.3, 0.2, 0.4));
        assert_eq!(nearest.tau_max_in(lo, hi), 1.0);
        // Trilinear there reads x-centres 0–1 (0.125, 0.375), y-centres 0–1 (1/6, 1/2) and
        // z-centres 0–1 (0.25, 0.75): the corners of every interpolation cell it touches.
        assert_eq!(tri.tau_max_in(lo, hi), 1.0 + 10.0 + 100.0);
        assert_eq!(nearest.tau_max(), 123.0);
        assert_eq!(tri.tau_max(), 123.0);
    }
}
