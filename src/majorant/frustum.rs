//! Majorants for camera rays, per image tile along the pinhole's frustum.
//!
//! Every primary ray of a pinhole camera starts at its apex, so a ray through image tile
//! (i, j) stays inside that tile's frustum for its whole length. Cut the frustum at depths
//! z₀ < z₁ < … (depth: distance along the view axis) and each piece is a truncated pyramid,
//! the convex hull of its eight corners: the largest τ any lookup in its corners' bounding box
//! can return ([`DensityField::tau_max_in`], trilinear support included) bounds τ on every
//! camera ray through the tile between those depths. A camera flight then needs no 3D
//! traversal: its segments are the tile column's pieces, at t = z / (d · forward), one
//! division per flight. The column is cut at voxel scale and its slices merged by the cost
//! model (a segment crossing against the tentative collisions a looser bound adds), so a
//! flight crosses few pieces whose bounds hug the density along the pixel, and meets few null
//! collisions.
//!
//! The structure is made for one camera. [`Medium`](crate::tracking::Medium) uses it only for
//! flights whose origin is the apex bit for bit and whose direction falls inside the image;
//! every other flight goes through the medium's own structure.
//!
//! **Rounding.** Directions are recomputed from the ray, not taken from the pixel, and points
//! along it are rounded: every tile's frustum is widened by [`TILE_MARGIN_PX`] pixels and every
//! slice by a relative depth margin before bounding, a hundred times the error either can have.

use rayon::prelude::*;

use crate::camera::Pinhole;
use crate::density::DensityField;
use crate::free_path::ExtinctionLaw;
use crate::geometry::{LocalFrame, Ray, Vec3};

use super::{MajorantSegment, MajorantStructure, SegmentBound, TrackingCosts};

/// How far, in pixels, every tile's frustum is widened beyond the tile: covers the rounding of
/// a direction recomputed from a ray (about 10⁻⁴ px at 512 px) with room to spare.
pub const TILE_MARGIN_PX: f64 = 0.01;

/// Relative widening of every depth slice, against the rounding of t · (d · forward).
const DEPTH_MARGIN: f64 = 1e-4;

/// Longest run of slices one piece may merge (bounds the merge's cost per column).
const MAX_RUN: usize = 64;

/// Most slices a column is cut into, however fine the voxels.
const MAX_SLICES: usize = 1024;

/// One piece of a column: the slices up to depth `z_end` merged, and their largest τ.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Piece {
    z_end: f32,
    tau_max: f32,
}

/// Per-tile piecewise bounds on τ along a pinhole camera's frustum.
#[derive(Clone, Debug)]
pub struct FrustumMajorant {
    pinhole: Pinhole,
    /// Tile side, pixels.
    tile: u32,
    /// Tiles along x and y.
    tiles: [u32; 2],
    /// Column c's pieces are `pieces[offsets[c]..offsets[c + 1]]`.
    offsets: Vec<u32>,
    pieces: Vec<Piece>,
}

/// What [`FrustumMajorant::build`] reports about the structure it made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrustumSummary {
    /// Tile side, pixels.
    pub tile: u32,
    /// Tiles along x and y.
    pub tiles: [u32; 2],
    /// Pieces over all columns.
    pub pieces: usize,
    /// Bytes held.
    pub bytes: usize,
}

impl std::fmt::Display for FrustumSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let columns = self.tiles[0] as usize * self.tiles[1] as usize;
        write!(
            f,
            "camera rays: {}x{} tiles of {} px, {:.1} pieces per tile, {} KiB",
            self.tiles[0],
            self.tiles[1],
            self.tile,
            self.pieces as f64 / columns.max(1) as f64,
            self.bytes.div_ceil(1024)
        )
    }
}

impl FrustumMajorant {
    /// Builds the structure for `pinhole` (world frame) over `field`, whose box lives in
    /// `frame` (None: the world's), within `budget` bytes: tiles of 1, 2, 4, … pixels, the
    /// finest that fits. None if the box is entirely behind the camera, or no tiling fits.
    pub fn build(
        field: &DensityField,
        frame: Option<&LocalFrame>,
        pinhole: Pinhole,
        costs: &TrackingCosts,
        budget: usize,
    ) -> Option<Self> {
        let slicing = Slicing::new(field, frame, &pinhole)?;
        let side = pinhole.width.max(pinhole.height);
        let mut tile = 1u32;
        // Start where the typical column (about four pieces, measured on the seed's media) fits,
        // so that a large image is not built at a tiling that cannot fit first.
        let typical = 4 * std::mem::size_of::<Piece>() + std::mem::size_of::<u32>();
        while tile < side && columns(&pinhole, tile) * typical > budget {
            tile *= 2;
        }
        loop {
            let built = Self::build_tiled(field, pinhole, costs, &slicing, tile);
            if built.bytes() <= budget {
                return Some(built);
            }
            if tile >= side {
                return None;
            }
            tile *= 2;
        }
    }

    fn build_tiled(
        field: &DensityField,
        pinhole: Pinhole,
        costs: &TrackingCosts,
        slicing: &Slicing,
        tile: u32,
    ) -> Self {
        let tiles = [pinhole.width.div_ceil(tile), pinhole.height.div_ceil(tile)];
        let column_pieces: Vec<Vec<Piece>> = (0..tiles[0] as usize * tiles[1] as usize)
            .into_par_iter()
            .map(|c| {
                let (tx, ty) = ((c % tiles[0] as usize) as u32, (c / tiles[0] as usize) as u32);
                let taus = slicing.column_taus(field, &pinhole, tile, tx, ty);
                // Cost per unit of depth along the column's centre ray.
                let (cx, cy) = (
                    f64::from(tx * tile) + 0.5 * f64::from(tile),
                    f64::from(ty * tile) + 0.5 * f64::from(tile),
                );
                let k = length(pinhole.plane_point(cx, cy));
                merge(&slicing.z, &taus, k, costs)
            })
            .collect();
        let mut offsets = Vec::with_capacity(column_pieces.len() + 1);
        let mut pieces = Vec::new();
        offsets.push(0);
        for p in column_pieces {
            pieces.extend(p);
            offsets.push(pieces.len() as u32);
        }
        Self { pinhole, tile, tiles, offsets, pieces }
    }

    /// The pinhole the structure was built for (world frame).
    pub fn pinhole(&self) -> &Pinhole {
        &self.pinhole
    }

    /// What was built.
    pub fn summary(&self) -> FrustumSummary {
        FrustumSummary { tile: self.tile, tiles: self.tiles, pieces: self.pieces.len(), bytes: self.bytes() }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.pieces.len() * std::mem::size_of::<Piece>() + self.offsets.len() * std::mem::size_of::<u32>()
    }

    /// The column a world ray from the apex with direction `d` runs in, if it is inside the
    /// image (up to the tile margin).
    #[inline(always)]
    pub fn column(&self, d: Vec3) -> Option<FrustumColumn<'_>> {
        let (x, y, cos) = self.pinhole.image_position(d)?;
        let m = TILE_MARGIN_PX as f32;
        let (w, h) = (self.pinhole.width as f32, self.pinhole.height as f32);
        // Also rejects NaN.
        if !(x >= -m && x <= w + m && y >= -m && y <= h + m) {
            return None;
        }
        let tile = self.tile as f32;
        let tx = ((x.max(0.0) / tile) as u32).min(self.tiles[0] - 1);
        let ty = ((y.max(0.0) / tile) as u32).min(self.tiles[1] - 1);
        let c = (ty * self.tiles[0] + tx) as usize;
        let pieces = &self.pieces[self.offsets[c] as usize..self.offsets[c + 1] as usize];
        (!pieces.is_empty()).then_some(FrustumColumn { pieces, k: 1.0 / cos })
    }
}

fn columns(pinhole: &Pinhole, tile: u32) -> usize {
    pinhole.width.div_ceil(tile) as usize * pinhole.height.div_ceil(tile) as usize
}

fn length(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The depth slices every column is cut into, and the maps the bounds are computed with.
struct Slicing {
    /// Slice boundaries, z[0] < z[1] < … (depths along the view axis).
    z: Vec<f64>,
    /// World → box-local affine map in f64: the medium's frame, then the box's [0, 1]³.
    to_unit: glam::DAffine3,
    /// Widening of every corner box in box-local units, against rounding of points.
    margin: f64,
}

impl Slicing {
    fn new(field: &DensityField, frame: Option<&LocalFrame>, pinhole: &Pinhole) -> Option<Self> {
        let bounds = field.bounds();
        let to_local = frame.map_or(glam::DAffine3::IDENTITY, |f| {
            let a = f.to_local();
            glam::DAffine3::from_mat3_translation(a.matrix3.as_dmat3(), a.translation.as_dvec3())
        });
        let (min, ext) = (bounds.min.as_dvec3(), bounds.extent().as_dvec3());
        let unit =
            glam::DAffine3::from_scale_rotation_translation(ext.recip(), glam::DQuat::IDENTITY, -min / ext);
        let to_unit = unit * to_local;
        // The box's depth range: its corners mapped back to the world.
        let to_world = to_local.inverse();
        let (apex, forward) = (pinhole.apex.as_dvec3(), pinhole.forward.as_dvec3());
        let (mut z_lo, mut z_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut scale = apex.abs().max_element();
        for i in 0..8 {
            let pick = |bit: usize, lo: f32, hi: f32| f64::from(if i & bit == 0 { lo } else { hi });
            let c = glam::DVec3::new(
                pick(1, bounds.min.x, bounds.max.x),
                pick(2, bounds.min.y, bounds.max.y),
                pick(4, bounds.min.z, bounds.max.z),
            );
            let w = to_world.transform_point3(c);
            scale = scale.max(w.abs().max_element());
            let z = (w - apex).dot(forward);
            z_lo = z_lo.min(z);
            z_hi = z_hi.max(z);
        }
        if !z_lo.is_finite() || !z_hi.is_finite() || z_hi <= 0.0 {
            return None;
        }
        let z_lo = z_lo.max(0.0);
        // Slices about one voxel thick: the smallest voxel side, in world units (a local axis's
        // unit vector has the length of its column of the local → world map).
        let res = field.voxel_res();
        let voxel = (0..3)
            .map(|a| ext[a] / res[a] as f64 * to_world.matrix3.col(a).length())
            .fold(f64::INFINITY, f64::min);
        if voxel.is_nan() || voxel <= 0.0 {
            return None;
        }
        let n = (((z_hi - z_lo) / voxel).ceil() as usize).clamp(1, MAX_SLICES);
        let z = (0..=n).map(|i| z_lo + (z_hi - z_lo) * i as f64 / n as f64).collect();
        // A point's rounding is a few ulp of the largest coordinate along the way.
        let margin = 1e-5 * (scale + 1.0) / ext.min_element();
        Some(Self { z, to_unit, margin })
    }

    /// The largest τ of each slice of tile (tx, ty)'s frustum.
    fn column_taus(&self, field: &DensityField, pinhole: &Pinhole, tile: u32, tx: u32, ty: u32) -> Vec<f32> {
        let m = TILE_MARGIN_PX;
        let (x0, x1) = (f64::from(tx * tile) - m, f64::from((tx + 1) * tile) + m);
        let (y0, y1) = (f64::from(ty * tile) - m, f64::from((ty + 1) * tile) + m);
        let dirs = [
            pinhole.plane_point(x0, y0),
            pinhole.plane_point(x1, y0),
            pinhole.plane_point(x0, y1),
            pinhole.plane_point(x1, y1),
        ]
        .map(glam::DVec3::from_array);
        let apex = pinhole.apex.as_dvec3();
        let dz = DEPTH_MARGIN * (self.z[self.z.len() - 1] - self.z[0]) + 1e-6 * self.z[self.z.len() - 1];
        self.z
            .windows(2)
            .map(|w| {
                let (za, zb) = ((w[0] - dz).max(0.0), w[1] + dz);
                let (mut lo, mut hi) =
                    (glam::DVec3::splat(f64::INFINITY), glam::DVec3::splat(f64::NEG_INFINITY));
                for d in dirs {
                    for z in [za, zb] {
                        let p = self.to_unit.transform_point3(apex + z * d);
                        lo = lo.min(p);
                        hi = hi.max(p);
                    }
                }
                let (lo, hi) = (lo - self.margin, hi + self.margin);
                if lo.max_element() > 1.0 || hi.min_element() < 0.0 {
                    return 0.0;
                }
                let clamp = |v: glam::DVec3| v.clamp(glam::DVec3::ZERO, glam::DVec3::ONE).as_vec3();
                field.tau_max_in(clamp(lo), clamp(hi))
            })
            .collect()
    }
}

/// Merges one column's slices (boundaries `z`, bounds `taus`) into the pieces that minimize
/// the predicted cost of a flight down the whole column: per piece, one crossing, and the
/// tentative collisions of its bound, τ_max · length (`k` converts depth to distance).
fn merge(z: &[f64], taus: &[f32], k: f64, costs: &TrackingCosts) -> Vec<Piece> {
    let n = taus.len();
    let (c_seg, c_col) = (f64::from(costs.crossing), f64::from(costs.collision));
    let mut best = vec![f64::INFINITY; n + 1];
    let mut from = vec![0usize; n + 1];
    best[0] = 0.0;
    for j in 1..=n {
        let mut tau = 0.0f32;
        for i in (j.saturating_sub(MAX_RUN)..j).rev() {
            tau = tau.max(taus[i]);
            let cost = best[i] + c_seg + c_col * f64::from(tau) * (z[j] - z[i]) * k;
            if cost < best[j] {
                best[j] = cost;
                from[j] = i;
            }
        }
    }
    let mut pieces = Vec::new();
    let mut j = n;
    while j > 0 {
        let i = from[j];
        let tau = taus[i..j].iter().copied().fold(0.0f32, f32::max);
        pieces.push(Piece { z_end: z[j] as f32, tau_max: tau });
        j = i;
    }
    pieces.reverse();
    pieces
}

/// The pieces of one tile column, for one flight: a [`MajorantStructure`] valid only for the
/// rays from the apex through that tile.
#[derive(Clone, Copy, Debug)]
pub struct FrustumColumn<'a> {
    pieces: &'a [Piece],
    /// 1 / (d · forward): ray parameter per unit of depth.
    k: f32,
}

/// The traversal of one camera flight through its column.
pub struct FrustumSegments<'a, L> {
    pieces: &'a [Piece],
    i: usize,
    t: f32,
    t_end: f32,
    k: f32,
    law: L,
    s_offset: f32,
}

impl<L: ExtinctionLaw> Iterator for FrustumSegments<'_, L> {
    type Item = MajorantSegment;

    #[inline(always)]
    fn next(&mut self) -> Option<MajorantSegment> {
        if self.t >= self.t_end {
            return None;
        }
        let last = self.i + 1 >= self.pieces.len();
        let piece = self.pieces[self.i.min(self.pieces.len() - 1)];
        let t0 = self.t;
        // The last piece reaches the interval's end whatever rounding says: its bound covers
        // the box's far depth, margin included.
        let t1 = if last { self.t_end } else { (piece.z_end * self.k).clamp(t0, self.t_end) };
        self.t = t1;
        self.i += 1;
        let sigma_maj = if piece.tau_max > 0.0 {
            self.law.bound(piece.tau_max, self.s_offset + t0, self.s_offset + t1)
        } else {
            0.0
        };
        Some(MajorantSegment {
            t_min: t0,
            t_max: t1,
            sigma_maj,
            tau_max: piece.tau_max,
            bound: SegmentBound::Constant,
            tau_min: 0.0,
        })
    }
}

impl MajorantStructure for FrustumColumn<'_> {
    type Segments<'a, L: ExtinctionLaw + 'a>
        = FrustumSegments<'a, L>
    where
        Self: 'a;

    #[inline(always)]
    fn segments<'a, L: ExtinctionLaw + 'a>(
        &'a self,
        _ray: &Ray,
        t_min: f32,
        t_max: f32,
        law: L,
        s_offset: f32,
    ) -> Self::Segments<'a, L> {
        // Skip the pieces that end before the flight enters the box.
        let mut i = 0;
        while i + 1 < self.pieces.len() && self.pieces[i].z_end * self.k <= t_min {
            i += 1;
        }
        FrustumSegments { pieces: self.pieces, i, t: t_min, t_end: t_max, k: self.k, law, s_offset }
    }

    fn bytes(&self) -> usize {
        std::mem::size_of_val(self.pieces)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::{Lookup, OctaveMedium, OctaveNoise};
    use crate::free_path::law::Exponential;
    use crate::geometry::Aabb;
    use crate::sampler::Sampler;

    fn pinhole(apex: Vec3, target: Vec3, width: u32, height: u32, fov_deg: f32) -> Pinhole {
        let forward = (target - apex).normalize();
        let right = forward.cross(Vec3::Y).normalize();
        let up = right.cross(forward);
        let half_w = (0.5 * fov_deg.to_radians()).tan();
        Pinhole {
            apex,
            forward,
            right,
            up,
            half_w,
            half_h: half_w * height as f32 / width as f32,
            width,
            height,
        }
    }

    fn ray_through(p: &Pinhole, x: f32, y: f32) -> Ray {
        let sx = (2.0 * x / p.width as f32 - 1.0) * p.half_w;
        let sy = (1.0 - 2.0 * y / p.height as f32) * p.half_h;
        Ray::new(p.apex, p.forward + sx * p.right + sy * p.up)
    }

    fn noise(lookup: Lookup) -> DensityField {
        let m = OctaveMedium {
            k: 10.0,
            e: 4.0,
            res: [32; 3],
            noise: OctaveNoise { seed: 5, ..Default::default() },
        };
        m.build(Aabb::new(Vec3::splat(-2.0), Vec3::splat(2.0)), lookup).unwrap()
    }

    /// Follows `rays` random camera rays down their columns: counts the points checked, the
    /// segments, and the points where τ exceeds the piece's bound; asserts that the pieces cover
    /// each box interval contiguously.
    fn walk(field: &DensityField, fm: &FrustumMajorant, p: Pinhole, rays: usize) -> [usize; 3] {
        let mut s = Sampler::new(9, 0, 0);
        let [mut points, mut segments, mut violations] = [0; 3];
        for _ in 0..rays {
            let [u, v] = s.next_2d();
            let ray = ray_through(&p, u * p.width as f32, v * p.height as f32);
            let Some((t0, t1)) = field.bounds().intersect(&ray, 0.0, f32::INFINITY) else { continue };
            let col = fm.column(ray.d).expect("a ray through the image has a column");
            let mut t = t0;
            for seg in col.segments(&ray, t0, t1, Exponential, 0.0) {
                assert_eq!(seg.t_min, t, "contiguous");
                assert!(seg.t_max >= seg.t_min);
                t = seg.t_max;
                segments += 1;
                for k in 0..=8 {
                    let tt = seg.t_min + (seg.t_max - seg.t_min) * k as f32 / 8.0;
                    violations += usize::from(field.tau(ray.at(tt)) > seg.tau_max);
                    points += 1;
                }
            }
            assert_eq!(t, t1, "the cover reaches the exit");
        }
        [points, segments, violations]
    }

    /// τ at many random points of many random camera rays never exceeds the bound of the piece
    /// the traversal puts them in.
    fn check_bounds(field: &DensityField, p: Pinhole, rays: usize) -> (usize, usize) {
        let fm = FrustumMajorant::build(field, None, p, &TrackingCosts::default(), 1 << 20).unwrap();
        let [points, segments, violations] = walk(field, &fm, p, rays);
        assert_eq!(violations, 0, "of {points} points");
        (points, segments)
    }

    /// The negative control: the same structure with every bound 10 % too low is caught by the
    /// point check. (Tracking counts such points as majorant violations; renders assert none.)
    #[test]
    fn a_bound_ten_percent_too_tight_is_caught() {
        let f = noise(Lookup::Trilinear);
        let p = pinhole(Vec3::new(0.5, 1.0, 9.0), Vec3::ZERO, 24, 16, 40.0);
        let mut fm = FrustumMajorant::build(&f, None, p, &TrackingCosts::default(), 1 << 20).unwrap();
        for piece in &mut fm.pieces {
            piece.tau_max *= 0.9;
        }
        let [points, _, violations] = walk(&f, &fm, p, 2000);
        assert!(violations > 0, "none of {points} points is above a bound 10 % too low");
    }

    #[test]
    fn bounds_hold_on_every_camera_ray_trilinear_and_nearest() {
        for lookup in [Lookup::Trilinear, Lookup::Nearest] {
            let f = noise(lookup);
            let p = pinhole(Vec3::new(0.5, 1.0, 9.0), Vec3::ZERO, 48, 32, 40.0);
            let (points, segments) = check_bounds(&f, p, 4000);
            assert!(points > 10_000 && segments > 2_000, "{points} {segments}");
        }
    }

    #[test]
    fn camera_inside_the_box_and_rays_along_the_axes() {
        let f = noise(Lookup::Trilinear);
        // Apex inside the box: depths start at 0.
        check_bounds(&f, pinhole(Vec3::new(0.3, -0.2, 0.1), Vec3::new(1.0, 0.0, -3.0), 16, 16, 90.0), 2000);
        // Axis-aligned view: the centre ray has −0.0 / 0 components.
        let p = Pinhole {
            apex: Vec3::new(0.0, 0.0, 8.0),
            forward: Vec3::new(0.0, 0.0, -1.0),
            right: Vec3::X,
            up: Vec3::Y,
            half_w: 0.3,
            half_h: 0.3,
            width: 15,
            height: 15,
        };
        check_bounds(&f, p, 2000);
        let fm = FrustumMajorant::build(&f, None, p, &TrackingCosts::default(), 1 << 20).unwrap();
        assert!(fm.column(Vec3::new(0.0, -0.0, -1.0)).is_some());
    }

    /// A medium placed rotated, or sheared: the bounds are built in its frame from world
    /// corners, and hold at the world ray's points mapped into it.
    #[test]
    fn bounds_hold_in_a_rotated_or_sheared_frame() {
        let rotated = glam::DAffine3::from_rotation_y(0.7) * glam::DAffine3::from_rotation_x(-0.3);
        let sheared = glam::DAffine3::from_mat3(glam::DMat3::from_cols_array(&[
            1.0, 0.0, 0.0, 0.4, 1.0, 0.0, 0.0, 0.2, 1.3,
        ]));
        for to_world in [rotated, sheared] {
            let (bounds, frame) =
                crate::geometry::place_box(to_world, glam::DVec3::splat(-2.0), glam::DVec3::splat(2.0))
                    .unwrap();
            let frame = frame.expect("neither map is axis-aligned");
            let m = OctaveMedium {
                k: 10.0,
                e: 4.0,
                res: [24; 3],
                noise: OctaveNoise { seed: 2, ..Default::default() },
            };
            let field = m.build(bounds, Lookup::Trilinear).unwrap();
            let p = pinhole(Vec3::new(1.0, 2.0, 10.0), Vec3::ZERO, 20, 20, 45.0);
            let fm =
                FrustumMajorant::build(&field, Some(&frame), p, &TrackingCosts::default(), 1 << 20).unwrap();
            let mut s = Sampler::new(4, 0, 0);
            let (mut points, mut violations) = (0, 0);
            for _ in 0..2000 {
                let [u, v] = s.next_2d();
                let world = ray_through(&p, u * p.width as f32, v * p.height as f32);
                let ray = frame.ray_to_local(&world);
                let Some((t0, t1)) = field.bounds().intersect(&ray, 0.0, f32::INFINITY) else { continue };
                let col = fm.column(world.d).unwrap();
                for seg in col.segments(&ray, t0, t1, Exponential, 0.0) {
                    for k in 0..=8 {
                        let t = seg.t_min + (seg.t_max - seg.t_min) * k as f32 / 8.0;
                        violations += usize::from(field.tau(ray.at(t)) > seg.tau_max);
                        points += 1;
                    }
                }
            }
            assert!(points > 5000, "{points}");
            assert_eq!(violations, 0, "of {points}");
        }
    }

    #[test]
    fn rays_outside_the_image_or_behind_get_no_column() {
        let f = noise(Lookup::Trilinear);
        let p = pinhole(Vec3::new(0.0, 0.0, 9.0), Vec3::ZERO, 32, 32, 30.0);
        let fm = FrustumMajorant::build(&f, None, p, &TrackingCosts::default(), 1 << 20).unwrap();
        assert!(fm.column(-p.forward).is_none());
        assert!(fm.column((p.forward + p.right).normalize()).is_none(), "45° is outside a 30° view");
        assert!(fm.column(Vec3::new(f32::NAN, 0.0, -1.0)).is_none());
    }

    #[test]
    fn the_budget_chooses_the_tile() {
        let f = noise(Lookup::Trilinear);
        let p = pinhole(Vec3::new(0.0, 0.0, 9.0), Vec3::ZERO, 64, 64, 40.0);
        let fine = FrustumMajorant::build(&f, None, p, &TrackingCosts::default(), 1 << 22).unwrap();
        assert_eq!(fine.summary().tile, 1);
        let coarse = FrustumMajorant::build(&f, None, p, &TrackingCosts::default(), 4096).unwrap();
        assert!(coarse.summary().tile > 1 && coarse.bytes() <= 4096, "{}", coarse.summary());
        // Coarser tiles bound more space, never less: their pieces are no tighter.
        assert!(coarse.summary().pieces < fine.summary().pieces);
    }

    #[test]
    fn a_box_behind_the_camera_builds_nothing() {
        let f = noise(Lookup::Trilinear);
        let p = pinhole(Vec3::new(0.0, 0.0, 9.0), Vec3::new(0.0, 0.0, 20.0), 8, 8, 40.0);
        assert!(FrustumMajorant::build(&f, None, p, &TrackingCosts::default(), 1 << 20).is_none());
    }

    #[test]
    fn merging_keeps_empty_runs_together_and_splits_at_peaks() {
        let z: Vec<f64> = (0..=8).map(f64::from).collect();
        let taus = [0.0, 0.0, 0.0, 50.0, 50.0, 0.0, 0.0, 0.0];
        let pieces = merge(&z, &taus, 1.0, &TrackingCosts::default());
        assert_eq!(
            pieces,
            vec![
                Piece { z_end: 3.0, tau_max: 0.0 },
                Piece { z_end: 5.0, tau_max: 50.0 },
                Piece { z_end: 8.0, tau_max: 0.0 }
            ]
        );
    }
}
