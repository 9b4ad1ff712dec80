//! Flights and shadow rays under Bitterli et al. 2018's framework ([`Family`]): regular
//! tracking with exact per-piece integration of the optical depth.
//!
//! A flight draws its free optical depth d from the family — T_sm from a surface or the camera
//! ([`FlightStart::Uncorrelated`]), T_mm from a real scattering event
//! ([`FlightStart::Scattered`]) — and walks the ray's pieces on which σ_t is one polynomial in
//! t, accumulating ∫σ_t dt in f64 until it reaches d: the collision is where it does, inside the
//! piece; a flight whose whole span holds less than d reaches its end. A shadow ray's piece
//! evaluates the family's survival of the exact optical depth of its span, T_ss or T_ms by how
//! it starts (it ends at a surface or light, which is uncorrelated).
//!
//! **Why this and not delta tracking.** The flight's distribution in t is
//! P(t′ > t) = T(Λ(t)) with Λ(t) = ∫σ_t: its hazard σ_t(t) h(Λ(t)) depends on the depth
//! already accumulated, which delta tracking never knows, and a shadow ray needs T(Λ), a
//! non-linear function of Λ, for which an unbiased estimate of Λ or of e^{−Λ} gives no
//! unbiased estimate without a debiasing series. Where Λ is exact, both are exact: the sampled
//! t has the distribution of Λ⁻¹(d) (Λ is continuous and non-decreasing along the ray) and the
//! shadow ray's T(Λ) is the survival itself, so images are unbiased and shadow rays are free of
//! estimator noise.
//!
//! **Λ is exact for every field Kiri has.** A constant field and a nearest-lookup grid are
//! constant on the cells a DDA walks. A trilinear grid is one trilinear function on each cell
//! between neighbouring voxel centres; along a ray each interpolation weight is linear in t, so
//! σ_t is a cubic in t there ([`Cubic`]) and its integral a quartic, evaluated in closed form.
//! A half-voxel DDA (twice the grid's resolution) walks pieces that each lie inside one such
//! cell, since voxel centres sit on every other half-voxel face. The collision inside the last
//! piece is the quartic's root, found by Newton's method inside a bisection bracket to a
//! relative 10⁻¹³ — exact to the f32 the collision is returned in, so nothing is approximated
//! at the scale of the image (ray marching, or the trapezoid rule per voxel, would bias it).
//! Sparse (`.vdb`) grids are walked the same way over their virtual dense grid, with their ring
//! of background voxels where the dense grid clamps. The price of trilinear is the walk: about
//! twice as many pieces per axis crossed as voxels, eight voxel reads each.
//!
//! A flight's memory is the optical depth since its start; the `s0` of a [`FlightStart`] (an
//! age, the seed framework's memory) is not used here: Kiri's integrators always start flights
//! at s0 = 0.

use glam::IVec3;

use crate::density::DensityField;
use crate::density::Lookup;
use crate::density::field::DensitySource;
use crate::free_path::{Family, FlightEnd};
use crate::geometry::{Aabb, Ray};
use crate::majorant::Dda;
use crate::sampler::Sampler;

use super::traverse::FlightSpan;
use super::{FlightEvent, FlightStart, TrackStats};

/// Why a medium cannot use the optical-depth framework.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OpticalDepthError {
    /// The family's parameters.
    #[error(transparent)]
    Family(#[from] crate::free_path::FamilyError),
}

/// Which end of the family a flight or shadow ray starting as `start` uses.
#[inline]
pub fn flight_end(start: FlightStart) -> FlightEnd {
    match start {
        FlightStart::Scattered { .. } => FlightEnd::Medium,
        FlightStart::Uncorrelated { .. } => FlightEnd::Surface,
    }
}

/// σ_t along one piece of a ray as a polynomial in the distance x = t − t₀ from the piece's
/// start: c₀ + c₁x + c₂x² + c₃x³ (1/length). Constant and nearest-lookup pieces have only c₀;
/// a trilinear cell's has degree ≤ 3, one per axis the ray moves along.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cubic(pub [f64; 4]);

impl Cubic {
    /// The constant σ.
    #[inline(always)]
    pub fn constant(sigma: f64) -> Self {
        Self([sigma, 0.0, 0.0, 0.0])
    }

    /// Whether only c₀ is non-zero (the closed-form inversion applies).
    #[inline(always)]
    fn is_constant(&self) -> bool {
        self.0[1] == 0.0 && self.0[2] == 0.0 && self.0[3] == 0.0
    }

    /// σ at x.
    #[inline(always)]
    pub fn value(&self, x: f64) -> f64 {
        let c = &self.0;
        c[0] + x * (c[1] + x * (c[2] + x * c[3]))
    }

    /// ∫₀^x σ: the optical depth from the piece's start (a quartic, exact).
    #[inline(always)]
    pub fn integral(&self, x: f64) -> f64 {
        let c = &self.0;
        x * (c[0] + x * (c[1] / 2.0 + x * (c[2] / 3.0 + x * c[3] / 4.0)))
    }

    /// The x ∈ [0, h] where [`integral`](Self::integral) reaches `target` ∈ [0, ∫₀^h σ]: the
    /// quartic's root, by Newton's method kept inside a bisection bracket (the integral is
    /// non-decreasing since σ ≥ 0; where rounding makes σ a hair negative near an empty corner,
    /// the bracket still holds), to a relative 10⁻¹³ of h — far below the f32 a collision is
    /// returned in.
    pub fn invert(&self, target: f64, h: f64) -> f64 {
        if self.is_constant() {
            return (target / self.0[0]).clamp(0.0, h);
        }
        let (mut lo, mut hi) = (0.0, h);
        let total = self.integral(h);
        // Start where a linear σ would be: exact for constant pieces, close for smooth ones.
        let mut x = if total > 0.0 { (target / total * h).clamp(0.0, h) } else { 0.5 * h };
        for _ in 0..100 {
            let g = self.integral(x) - target;
            if g > 0.0 {
                hi = x;
            } else {
                lo = x;
            }
            let slope = self.value(x);
            let newton = x - g / slope;
            let next = if slope > 0.0 && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
            if (next - x).abs() <= 1e-13 * h || hi - lo <= 1e-13 * h {
                return next;
            }
            x = next;
        }
        x
    }
}

/// `a + (b − a)(p + q x)`: one linear interpolation of the trilinear lookup, whose weight moves
/// linearly along the ray. `a` and `b` have degree ≤ 2, so the product stays a cubic.
#[inline(always)]
fn lerp_poly(a: [f64; 4], b: [f64; 4], p: f64, q: f64) -> [f64; 4] {
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2], b[3] - a[3]];
    [a[0] + d[0] * p, a[1] + d[1] * p + d[0] * q, a[2] + d[2] * p + d[1] * q, a[3] + d[3] * p + d[2] * q]
}

/// The trilinear cubic of one interpolation cell: corners `c` (x fastest: c₀₀₀, c₁₀₀, c₀₁₀, …,
/// c₁₁₁) and, per axis, the upper corner's weight `p + q x` along the piece.
#[inline(always)]
fn trilinear_cubic(c: [f64; 8], w: [(f64, f64); 3]) -> Cubic {
    let k = |v: f64| [v, 0.0, 0.0, 0.0];
    let ((px, qx), (py, qy), (pz, qz)) = (w[0], w[1], w[2]);
    let c00 = lerp_poly(k(c[0]), k(c[1]), px, qx);
    let c10 = lerp_poly(k(c[2]), k(c[3]), px, qx);
    let c01 = lerp_poly(k(c[4]), k(c[5]), px, qx);
    let c11 = lerp_poly(k(c[6]), k(c[7]), px, qx);
    Cubic(lerp_poly(lerp_poly(c00, c10, py, qy), lerp_poly(c01, c11, py, qy), pz, qz))
}

/// A ray in a grid's voxel coordinates u = (p − min)·res/extent − ½ (voxel centres at
/// integers, as the trilinear lookups place them), in f64: u(t) = `u0` + t·`du`.
struct VoxelRay {
    u0: [f64; 3],
    du: [f64; 3],
}

impl VoxelRay {
    fn new(bounds: &Aabb, res: [usize; 3], ray: &Ray) -> Self {
        let mut u0 = [0.0; 3];
        let mut du = [0.0; 3];
        for a in 0..3 {
            let to_voxel = res[a] as f64 / (bounds.max[a] as f64 - bounds.min[a] as f64);
            u0[a] = (ray.o[a] as f64 - bounds.min[a] as f64) * to_voxel - 0.5;
            du[a] = ray.d[a] as f64 * to_voxel;
        }
        Self { u0, du }
    }

    /// For the half-voxel cell `h` (per axis, of a 2·res DDA) entered at `t0`: the lower corner
    /// of the interpolation cell it lies in (−1 ..= res − 1) and, per axis, the upper corner's
    /// weight p + q x with x = t − t0. Half-cell h spans u ∈ [h/2 − ½, h/2], inside the cell
    /// between centres ⌊(h − 1)/2⌋ and the next.
    #[inline(always)]
    fn cell(&self, h: [usize; 3], t0: f32) -> ([i32; 3], [(f64, f64); 3]) {
        let mut lo = [0i32; 3];
        let mut w = [(0.0, 0.0); 3];
        for a in 0..3 {
            lo[a] = (h[a] as i32 + 1) / 2 - 1;
            w[a] = (self.u0[a] + t0 as f64 * self.du[a] - lo[a] as f64, self.du[a]);
        }
        (lo, w)
    }
}

/// Splits a DDA cell index of a grid with `res` cells into its three coordinates.
#[inline(always)]
fn unflatten(cell: usize, res: [usize; 3]) -> [usize; 3] {
    [cell % res[0], (cell / res[0]) % res[1], cell / (res[0] * res[1])]
}

/// Calls `piece(t0, t1, σ_t)` for each piece of `span` on which σ_t is one polynomial, in
/// order, until it returns true (found); returns whether one did.
///
/// Nearest lookups are constant on the voxels a DDA at the grid's resolution walks. Trilinear
/// lookups are one trilinear function on each cell between neighbouring voxel centres (and, on
/// a dense grid, constant across an axis in the half voxel outside its outermost centres, where
/// the lookup clamps); a DDA at twice the resolution walks half voxels, each inside one such
/// cell, and along a ray the trilinear function is a cubic in t.
#[inline]
fn walk(
    field: &DensityField,
    span: &FlightSpan,
    stats: &mut TrackStats,
    mut piece: impl FnMut(f32, f32, Cubic) -> bool,
) -> bool {
    let scale = field.scale() as f64;
    let bounds = field.bounds();
    let ray = &span.ray;
    match field.source() {
        DensitySource::Constant(v) => {
            stats.segments += 1;
            piece(span.t_min, span.t_max, Cubic::constant((field.scale() * v) as f64))
        }
        DensitySource::Grid { grid, lookup: Lookup::Nearest } => {
            let data = grid.data();
            for (t0, t1, cell) in Dda::new(&bounds, grid.res(), ray, span.t_min, span.t_max) {
                stats.segments += 1;
                stats.lookups += 1;
                if piece(t0, t1, Cubic::constant((field.scale() * data[cell]) as f64)) {
                    return true;
                }
            }
            false
        }
        DensitySource::Sparse { grid, lookup: Lookup::Nearest } => {
            let res = grid.res();
            for (t0, t1, cell) in Dda::new(&bounds, res, ray, span.t_min, span.t_max) {
                stats.segments += 1;
                stats.lookups += 1;
                let i = unflatten(cell, res).map(|v| v as i32);
                if piece(t0, t1, Cubic::constant(scale * grid.at(IVec3::from(i)) as f64)) {
                    return true;
                }
            }
            false
        }
        DensitySource::Grid { grid, lookup: Lookup::Trilinear } => {
            let res = grid.res();
            let half = res.map(|n| 2 * n);
            let voxel_ray = VoxelRay::new(&bounds, res, ray);
            for (t0, t1, cell) in Dda::new(&bounds, half, ray, span.t_min, span.t_max) {
                stats.segments += 1;
                stats.lookups += 1;
                let h = unflatten(cell, half);
                let (lo, mut w) = voxel_ray.cell(h, t0);
                // The clamp at the faces: outside the outermost centres an axis reads one layer.
                let mut i0 = [0usize; 3];
                let mut i1 = [0usize; 3];
                for a in 0..3 {
                    if h[a] == 0 || h[a] == half[a] - 1 {
                        i0[a] = if h[a] == 0 { 0 } else { res[a] - 1 };
                        i1[a] = i0[a];
                        w[a] = (0.0, 0.0);
                    } else {
                        i0[a] = lo[a] as usize;
                        i1[a] = i0[a] + 1;
                    }
                }
                let at = |x: usize, y: usize, z: usize| scale * grid.at(x, y, z) as f64;
                let c = [
                    at(i0[0], i0[1], i0[2]),
                    at(i1[0], i0[1], i0[2]),
                    at(i0[0], i1[1], i0[2]),
                    at(i1[0], i1[1], i0[2]),
                    at(i0[0], i0[1], i1[2]),
                    at(i1[0], i0[1], i1[2]),
                    at(i0[0], i1[1], i1[2]),
                    at(i1[0], i1[1], i1[2]),
                ];
                if piece(t0, t1, trilinear_cubic(c, w)) {
                    return true;
                }
            }
            false
        }
        DensitySource::Sparse { grid, lookup: Lookup::Trilinear } => {
            // No clamp: beyond the outermost centres the lookup interpolates towards the ring
            // of virtual voxels −1 and res (the background), which `at` reads.
            let res = grid.res();
            let half = res.map(|n| 2 * n);
            let voxel_ray = VoxelRay::new(&bounds, res, ray);
            for (t0, t1, cell) in Dda::new(&bounds, half, ray, span.t_min, span.t_max) {
                stats.segments += 1;
                stats.lookups += 1;
                let (lo, w) = voxel_ray.cell(unflatten(cell, half), t0);
                let lo = IVec3::from(lo);
                let at = |dx: i32, dy: i32, dz: i32| scale * grid.at(lo + IVec3::new(dx, dy, dz)) as f64;
                let c = [
                    at(0, 0, 0),
                    at(1, 0, 0),
                    at(0, 1, 0),
                    at(1, 1, 0),
                    at(0, 0, 1),
                    at(1, 0, 1),
                    at(0, 1, 1),
                    at(1, 1, 1),
                ];
                if piece(t0, t1, trilinear_cubic(c, w)) {
                    return true;
                }
            }
            false
        }
    }
}

/// The optical depth ∫σ_t dt over `span`, exact (up to rounding) for every field.
pub fn optical_depth(field: &DensityField, span: &FlightSpan, stats: &mut TrackStats) -> f64 {
    let mut depth = 0.0f64;
    walk(field, span, stats, |t0, t1, sigma| {
        depth += sigma.integral(t1 as f64 - t0 as f64);
        false
    });
    depth
}

/// Samples the flight `span` starting as `start` (see the module doc).
pub fn sample_flight(
    family: &Family,
    field: &DensityField,
    span: &FlightSpan,
    start: FlightStart,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> FlightEvent {
    stats.flights += 1;
    let d = family.sample(flight_end(start), sampler.next_2d());
    let mut depth = 0.0f64;
    let mut hit = f32::NAN;
    let found = walk(field, span, stats, |t0, t1, sigma| {
        let h = t1 as f64 - t0 as f64;
        let piece = sigma.integral(h);
        if depth + piece > d {
            // Inside this piece, where the depth left, d − depth < piece, is used up.
            let t = t0 as f64 + sigma.invert(d - depth, h);
            hit = (t as f32).clamp(t0, t1);
            return true;
        }
        depth += piece;
        false
    });
    if found {
        stats.real_collisions += 1;
        FlightEvent::Collision { t: hit, s: hit - span.t_min }
    } else {
        FlightEvent::Escaped
    }
}

/// The survival of the shadow-ray piece `span` starting as `start`: T_ss or T_ms of its exact
/// optical depth (no random numbers are used).
pub fn transmittance(
    family: &Family,
    field: &DensityField,
    span: &FlightSpan,
    start: FlightStart,
    stats: &mut TrackStats,
) -> f32 {
    stats.transmittance_calls += 1;
    family.survival(flight_end(start), optical_depth(field, span, stats)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    use crate::density::sparse::tree_from_dense;
    use crate::density::{SparseGrid, VoxelGrid};
    use crate::free_path::optical_depth::tests::{every_family, pit};
    use crate::free_path::{FirstFlight, FreePathModel};
    use crate::geometry::Vec3;
    use crate::majorant::{MajorantKind, MajorantSpec};
    use crate::stats::{TestFamily, ks_test};
    use crate::tracking::Medium;

    fn medium(field: DensityField, family: Family) -> Medium {
        Medium::new(
            field,
            FreePathModel::Exponential,
            FirstFlight::Reciprocal,
            MajorantSpec::new(MajorantKind::Global),
        )
        .unwrap()
        .with_family(family)
        .unwrap()
    }

    /// A 5 × 4 × 6 grid with empty voxels, a dense one and gentle ones, read with `lookup`.
    fn lumpy_grid() -> VoxelGrid {
        let data: Vec<f32> =
            (0..120).map(|i| [0.0, 0.4, 2.3, 0.9, 0.05, 0.0, 1.2][(i * 5 + i / 7) % 7]).collect();
        VoxelGrid::new([5, 4, 6], data).unwrap()
    }

    /// The box of [`lumpy_grid`] and an oblique ray that enters and leaves it through faces at
    /// angles, so it crosses the clamped (or ring) half voxels at the faces too.
    fn lumpy_box() -> (Aabb, Ray) {
        let bounds = Aabb::new(Vec3::new(-1.0, 0.0, 0.5), Vec3::new(1.5, 1.2, 2.0));
        (bounds, Ray::new(Vec3::new(-1.6, 0.15, 0.2), Vec3::new(1.0, 0.3, 0.45).normalize()))
    }

    /// The lumpy grid, trilinear, dense.
    fn trilinear() -> (DensityField, Ray) {
        let (bounds, ray) = lumpy_box();
        (DensityField::grid(bounds, 1.1, lumpy_grid(), Lookup::Trilinear).unwrap(), ray)
    }

    /// The lumpy grid as a sparse grid whose background (its ring) is 0.6, read with `lookup`.
    fn sparse(lookup: Lookup) -> (DensityField, Ray) {
        let (bounds, ray) = lumpy_box();
        let tree = tree_from_dense(&lumpy_grid(), IVec3::new(3, -9, 0), 0.6, glam::DAffine3::IDENTITY);
        let grid = Arc::new(SparseGrid::from_tree(&tree).unwrap());
        (DensityField::sparse(bounds, 1.1, grid, lookup).unwrap(), ray)
    }

    /// A 4³ piecewise-constant field with empty and dense cells, and an oblique ray through it.
    fn blocky() -> (DensityField, Ray) {
        let data: Vec<f32> = (0..64).map(|i| [0.0, 0.3, 1.7, 0.9, 0.05][(i * 7 + i / 5) % 5]).collect();
        let grid = VoxelGrid::new([4, 4, 4], data).unwrap();
        let bounds = Aabb::new(Vec3::ZERO, Vec3::new(2.0, 1.0, 1.5));
        let field = DensityField::grid(bounds, 1.3, grid, Lookup::Nearest).unwrap();
        let ray = Ray::new(Vec3::new(-0.5, 0.1, 0.2), Vec3::new(1.0, 0.35, 0.4).normalize());
        (field, ray)
    }

    /// Λ(t) along `ray` tabulated from point lookups (midpoint rule, independent of the DDA),
    /// for t in [0, t_end].
    fn tabulate(field: &DensityField, ray: &Ray, t_end: f32) -> impl Fn(f64) -> f64 {
        let n = 1_000_000;
        let h = t_end as f64 / n as f64;
        let mut acc = vec![0.0f64; n + 1];
        for i in 0..n {
            let p = ray.at(((i as f64 + 0.5) * h) as f32);
            let inside = field.bounds().contains(p);
            acc[i + 1] = acc[i] + if inside { field.tau(p) as f64 * h } else { 0.0 };
        }
        move |t: f64| {
            let x = (t / h).clamp(0.0, n as f64);
            let i = (x as usize).min(n - 1);
            acc[i] + (acc[i + 1] - acc[i]) * (x - i as f64)
        }
    }

    /// KS of free paths for every family and both starts, through a homogeneous box, the
    /// piecewise-constant field, the trilinear one, and the sparse grid read trilinear and
    /// nearest, by the randomized PIT of t against 1 − T(Λ(t)) with the
    /// flight's end as an atom (fixed seeds; family-wise false-alarm rate 1%, Šidák-corrected).
    #[test]
    fn free_paths_follow_the_family_of_the_optical_depth() {
        const N: usize = 20_000;
        let families = every_family();
        let (grid, grid_ray) = blocky();
        let homogeneous =
            DensityField::constant(Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0)), 0.8).unwrap();
        let (tri, tri_ray) = trilinear();
        let (sparse_tri, sparse_ray) = sparse(Lookup::Trilinear);
        let (sparse_near, _) = sparse(Lookup::Nearest);
        let cases = [
            ("homogeneous", homogeneous, Ray::new(Vec3::new(0.0, 0.0, -3.0), Vec3::Z)),
            ("blocky", grid, grid_ray),
            ("trilinear", tri, tri_ray),
            ("sparse trilinear", sparse_tri, sparse_ray),
            ("sparse nearest", sparse_near, sparse_ray),
        ];
        let mut fam = TestFamily::new(0.01, 2 * cases.len() * families.len());
        for (c, (name, field, ray)) in cases.iter().enumerate() {
            let (_, t_exit) = field.bounds().intersect(ray, 0.0, f32::INFINITY).unwrap();
            let t_max = t_exit + 0.5;
            let lambda = tabulate(field, ray, t_max);
            for (i, family) in families.iter().enumerate() {
                let m = medium(field.clone(), family.clone());
                for start in [FlightStart::Uncorrelated { s0: 0.0 }, FlightStart::Scattered { s0: 0.0 }] {
                    let end = flight_end(start);
                    let mut sampler = Sampler::new(77, (c * 100 + i) as u64, end as u64);
                    let mut stats = TrackStats::default();
                    let mut u: Vec<f64> = (0..N)
                        .map(|_| {
                            let t = match m.sample_flight(ray, t_max, start, &mut sampler, &mut stats) {
                                FlightEvent::Collision { t, .. } => t as f64,
                                FlightEvent::Escaped => t_max as f64,
                            };
                            let v = sampler.next_f32() as f64;
                            // Survival in t: T(Λ(t)) before the end, 0 at it (an escape).
                            let survival = |t: f64| {
                                if t >= t_max as f64 { 0.0 } else { family.survival(end, lambda(t)) }
                            };
                            // The atoms' window, 10⁻³ relative, is far wider than the table's
                            // error at cell faces (~4e-6 in Λ) and smears the continuous part
                            // symmetrically, by less than KS resolves at this N.
                            pit(survival, t, v, 1e-3)
                        })
                        .collect();
                    let r = ks_test(&mut u, |x| x.clamp(0.0, 1.0));
                    fam.check(
                        &format!("{name} {} {end:?} (D = {:.4})", family.name(), r.statistic),
                        r.p_value,
                    );
                    assert_eq!(stats.majorant_violations, 0);
                }
            }
        }
        fam.finish();
    }

    /// The cubic of every half-voxel piece is the trilinear lookup along the ray: at random
    /// points of every piece of random rays through the dense and the sparse grid, both against
    /// the f32 point lookup (to its rounding), and the pieces tile the span.
    #[test]
    fn pieces_are_the_trilinear_lookup_along_the_ray() {
        let mut sampler = Sampler::new(4, 5, 6);
        for (name, field) in [("dense", trilinear().0), ("sparse", sparse(Lookup::Trilinear).0)] {
            let b = field.bounds();
            let mut pieces = 0;
            for _ in 0..200 {
                let inside = |s: &mut Sampler| {
                    b.min + Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * b.extent()
                };
                let (p, q) = (inside(&mut sampler), inside(&mut sampler));
                let ray = Ray::new(p - (q - p), q - p);
                let Some((t_min, t_max)) = b.intersect(&ray, 0.0, f32::INFINITY) else { continue };
                let span = FlightSpan { ray, t_min, t_max, s_offset: 0.0 };
                let mut last = t_min;
                walk(&field, &span, &mut TrackStats::default(), |t0, t1, sigma| {
                    assert_eq!(t0, last, "{name}: pieces are contiguous");
                    last = t1;
                    pieces += 1;
                    for k in 0..4 {
                        let x = (t1 - t0) as f64 * (k as f64 + sampler.next_f32() as f64) / 4.0;
                        let lookup = field.tau(ray.at(t0 + x as f32)) as f64;
                        let got = sigma.value(x);
                        assert!((got - lookup).abs() < 2e-4 * (1.0 + lookup), "{name}: {got} vs {lookup}");
                    }
                    false
                });
                assert_eq!(last, t_max, "{name}: pieces cover the span");
            }
            assert!(pieces > 2000, "{name}: {pieces} pieces");
        }
    }

    /// The quartic's root is the optical depth's inverse: round trips on cubics of every shape,
    /// including ones with a zero of σ inside the piece.
    #[test]
    fn cubic_inversion_round_trips() {
        let cubics = [
            Cubic::constant(0.7),
            Cubic([0.0, 0.0, 0.0, 2.0]),
            Cubic([1.0, -2.0, 1.0, 0.0]),
            Cubic([0.3, 1.5, -2.0, 0.8]),
            Cubic([2.0, -1.0, -0.5, 0.6]),
        ];
        for c in cubics {
            let h = 1.0;
            for k in 0..=50 {
                let x = h * k as f64 / 50.0;
                assert!(c.value(x) >= 0.0, "{c:?} is a density on the piece");
                let target = c.integral(x);
                let back = c.invert(target, h);
                assert!((c.integral(back) - target).abs() < 1e-12, "{c:?} at {x}: {back}");
                if c.value(x) > 1e-3 {
                    assert!((back - x).abs() < 1e-9, "{c:?} at {x}: {back}");
                }
            }
        }
    }

    /// Shadow rays return the family's survival of the exact optical depth, deterministically.
    #[test]
    fn shadow_rays_are_the_survival_of_the_exact_optical_depth() {
        for (field, ray) in [blocky(), trilinear(), sparse(Lookup::Trilinear)] {
            let (field, ray) = (field, ray);
            let (_, t_exit) = field.bounds().intersect(&ray, 0.0, f32::INFINITY).unwrap();
            let lambda = tabulate(&field, &ray, t_exit + 1.0);
            let mut sampler = Sampler::new(1, 2, 3);
            let mut stats = TrackStats::default();
            for family in every_family() {
                let m = medium(field.clone(), family.clone());
                for t in [0.4f32, 1.1, 1.9, t_exit + 1.0] {
                    for start in [FlightStart::Uncorrelated { s0: 0.0 }, FlightStart::Scattered { s0: 0.0 }] {
                        let tr = m.transmittance(&ray, t, start, &mut sampler, &mut stats) as f64;
                        let expected = family.survival(flight_end(start), lambda(t as f64));
                        // The tabulated Λ is good to ~1e-5; a step of a Dirac family may sit there.
                        let near_step = family.is_dirac()
                            && (family.survival(flight_end(start), lambda(t as f64) * 0.999)
                                - family.survival(flight_end(start), lambda(t as f64) * 1.001))
                            .abs()
                                > 1e-3;
                        assert!(
                            near_step || (tr - expected).abs() < 1e-4,
                            "{family:?} t {t}: {tr} vs {expected}"
                        );
                    }
                }
            }
            assert_eq!(stats.tentative_collisions, 0);
        }
    }
}
