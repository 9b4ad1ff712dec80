//! A bilinearly filtered image and a sampler that follows the filtered function exactly.
//!
//! **Filter.** Texel (x, y) of a `W × H` image is a sample at its centre `((x + ½)/W, (y + ½)/H)`
//! of the unit square; between centres the image is interpolated bilinearly (the textbook
//! convention, so the filtered map is the nearest-texel map smoothed in place, not shifted).
//! Along an axis that wraps (the longitude of an equirectangular map) the last texel
//! interpolates with the first across the seam; along one that does not, the half texel
//! between the outermost centres and the edge keeps the edge texel's value.
//!
//! **Cells.** The interpolant is bilinear on each *cell* between four neighbouring centres —
//! `W` cells per row along a wrapping axis, `W + 1` along a clamped one (the two outer ones half
//! as wide and constant along that axis). Each texel carries its RGB and a sampling weight `f`
//! (luminance × solid-angle factor for an environment map), interpolated alike.
//!
//! **Memory.** Each texel is stored once, its RGB beside its weight (16 bytes, four to a cache
//! line), and each cell keeps only its alias slot (12 bytes): 14 MB for a 1024 × 512 map. A
//! lookup reads the cell's four corners from two rows of texels (two cache lines, read in
//! parallel); a draw reads its cell's slot, then those corners, and the caller prefetches both
//! while the path is being tracked. (Copying the four corners into every cell record, 76 bytes
//! a cell, made each a single read but the table 40 MB: larger than the last-level cache, so
//! that every read missed it and pushed the density grid out.)
//!
//! **Sampling.** A [`Distribution2D`] over the cells, weighted by the integral of `f` over each
//! (its area × the mean of its corners), picks a cell; inside it the point is drawn from the
//! bilinear patch of its four corner weights by inverting its marginal and conditional
//! (both linear densities, inverted in closed form, as pbrt-v4's `SampleBilinear`). The density
//! of the whole sampler on the unit square is therefore exactly `f(s, t) / ∫f` — the filtered
//! weight itself — which [`FilteredImage::eval`] returns at any point, so light sampling and the
//! MIS weight of a path that escapes compute the same function.

use super::distribution::Distribution2D;
use crate::color::Rgb;

/// One image axis: `n` texel centres, wrapping around or clamped at the edges.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Axis {
    n: usize,
    wrap: bool,
}

/// Where a coordinate falls along an [`Axis`]: its cell, the two vertices it interpolates
/// between and the weight of the upper one.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Span {
    cell: usize,
    lower: usize,
    upper: usize,
    frac: f32,
}

impl Axis {
    /// Cells along the axis.
    fn cells(self) -> usize {
        if self.wrap { self.n } else { self.n + 1 }
    }

    /// The span of coordinate `x ∈ [0, 1]`: cell c lies between the centres c − 1 and c, i.e.
    /// over `[(c − ½)/n, (c + ½)/n)` (wrapped, or cut at 0 and 1).
    #[inline]
    fn locate(self, x: f32) -> Span {
        let n = self.n;
        let v = x * n as f32 + 0.5;
        // v ≥ ½ for x ∈ [0, 1], so truncation is the floor: no libm call on baseline x86-64
        // (this runs for every escaping path), and the float of an index below 2²⁴ is exact.
        let c = v.max(0.0) as usize;
        let frac = v - c as f32;
        if self.wrap {
            // c ≤ n for x ≤ 1: one compare instead of an integer division.
            let cell = if c < n { c } else { c % n };
            Span { cell, lower: if cell == 0 { n - 1 } else { cell - 1 }, upper: cell, frac }
        } else if c == 0 {
            Span { cell: 0, lower: 0, upper: 0, frac }
        } else if c >= n {
            Span { cell: n, lower: n - 1, upper: n - 1, frac }
        } else {
            Span { cell: c, lower: c - 1, upper: c, frac }
        }
    }

    /// The vertices at the lower and upper end of `cell`.
    fn vertices(self, cell: usize) -> (usize, usize) {
        let n = self.n;
        if self.wrap { ((cell + n - 1) % n, cell) } else { (cell.saturating_sub(1), cell.min(n - 1)) }
    }

    /// Start and width of `cell` in `[0, 1]` coordinates (a wrapped cell 0 starts below 0).
    fn extent(self, cell: usize) -> (f64, f64) {
        let n = self.n as f64;
        let lo = (cell as f64 - 0.5) / n;
        let hi = (cell as f64 + 0.5) / n;
        if self.wrap { (lo, 1.0 / n) } else { (lo.max(0.0), hi.min(1.0) - lo.max(0.0)) }
    }

    /// The coordinate at fraction `u` of `cell`, folded into `[0, 1)` on a wrapping axis and
    /// kept inside the cell on a clamped one.
    #[inline]
    fn place(self, cell: usize, u: f32) -> f32 {
        let (lo, width) = self.extent(cell);
        let x = lo + f64::from(u) * width;
        if self.wrap {
            // Only cell 0 starts below 0, by half a cell: one add folds it (no fmod).
            let x = if x < 0.0 { x + 1.0 } else { x } as f32;
            if x >= 1.0 { 0.0 } else { x }
        } else {
            (x as f32).clamp(0.0, 1.0)
        }
    }
}

/// Samples `x ∈ [0, 1)` with density ∝ `(1 − x)·a + x·b` from `u ∈ [0, 1)`: the root of the
/// quadratic CDF in the form that is stable for any `a, b ≥ 0` (no cancellation when a ≈ b).
#[inline]
pub fn sample_linear(u: f32, a: f32, b: f32) -> f32 {
    if a == b {
        return u;
    }
    if u == 0.0 {
        // Also where a = 0, whose formula would be 0/0.
        return 0.0;
    }
    let x = u * (a + b) / (a + ((1.0 - u) * a * a + u * b * b).sqrt());
    x.min(1.0_f32.next_down())
}

/// Density on `[0, 1]` of [`sample_linear`]: `2·((1 − x)·a + x·b)/(a + b)`.
#[inline]
pub fn linear_pdf(x: f32, a: f32, b: f32) -> f32 {
    if a + b == 0.0 {
        return 1.0;
    }
    2.0 * ((1.0 - x) * a + x * b) / (a + b)
}

/// Samples `[x, y] ∈ [0, 1)²` with density ∝ the bilinear patch of corner weights `w =
/// [w(0,0), w(1,0), w(0,1), w(1,1)]`: `y` from the marginal, then `x` from the conditional.
#[inline]
pub fn sample_bilinear(u: [f32; 2], w: [f32; 4]) -> [f32; 2] {
    let y = sample_linear(u[1], w[0] + w[1], w[2] + w[3]);
    let x = sample_linear(u[0], w[0] + (w[2] - w[0]) * y, w[1] + (w[3] - w[1]) * y);
    [x, y]
}

/// Density on `[0, 1]²` of [`sample_bilinear`].
#[inline]
pub fn bilinear_pdf(p: [f32; 2], w: [f32; 4]) -> f32 {
    let [x, y] = p;
    let v = (1.0 - x) * (1.0 - y) * w[0] + x * (1.0 - y) * w[1] + (1.0 - x) * y * w[2] + x * y * w[3];
    let mean = 0.25 * (w[0] + w[1] + w[2] + w[3]);
    if mean > 0.0 { v / mean } else { 1.0 }
}

/// The four corners of a cell, `[(0, 0), (1, 0), (0, 1), (1, 1)]` (s, then t).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Corners {
    rgb: [[f32; 3]; 4],
    weight: [f32; 4],
}

/// One texel: its colour and its sampling weight, read together.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
struct Texel {
    rgb: [f32; 3],
    weight: f32,
}

/// What the filtered image holds at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filtered {
    /// The interpolated texel colour.
    pub rgb: Rgb,
    /// Density of [`FilteredImage::sample`] at the point, per unit area of the unit square.
    pub pdf: f32,
}

/// One point drawn by [`FilteredImage::sample`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilteredSample {
    /// The point `[s, t] ∈ [0, 1]²`.
    pub st: [f32; 2],
    /// What the image holds there ([`FilteredImage::eval`] at `st`).
    pub value: Filtered,
}

/// An RGB image filtered bilinearly, with a sampler whose density is its filtered weight
/// (see the [module docs](self)).
#[derive(Clone, Debug)]
pub struct FilteredImage {
    s_axis: Axis,
    t_axis: Axis,
    /// The cells' alias slots.
    cells: Distribution2D,
    /// The texels, row-major.
    texels: Vec<Texel>,
    /// 1 / ∫f over the unit square.
    inv_integral: f32,
}

impl FilteredImage {
    /// The filtered image of `texels` (`width × height`, row-major, valid colours) with
    /// per-texel sampling weights `weights` (finite, ≥ 0, not all 0), the first axis wrapping
    /// if `wrap_s`.
    ///
    /// # Panics
    /// If a size is 0, a slice has the wrong length, or every weight is 0.
    pub fn new(texels: &[Rgb], weights: &[f32], width: usize, height: usize, wrap_s: bool) -> Self {
        assert!(width > 0 && height > 0 && texels.len() == width * height && weights.len() == texels.len());
        let s_axis = Axis { n: width, wrap: wrap_s };
        let t_axis = Axis { n: height, wrap: false };
        let (ncx, ncy) = (s_axis.cells(), t_axis.cells());
        let mut integrals = Vec::with_capacity(ncx * ncy);
        let mut total = 0.0_f64;
        for cy in 0..ncy {
            let (y0, y1) = t_axis.vertices(cy);
            let (_, height_t) = t_axis.extent(cy);
            for cx in 0..ncx {
                let (x0, x1) = s_axis.vertices(cx);
                let (_, width_s) = s_axis.extent(cx);
                let at = [y0 * width + x0, y0 * width + x1, y1 * width + x0, y1 * width + x1];
                let integral =
                    width_s * height_t * 0.25 * at.iter().map(|&i| f64::from(weights[i])).sum::<f64>();
                total += integral;
                integrals.push(integral as f32);
            }
        }
        assert!(total > 0.0, "FilteredImage::new: every weight is 0");
        let cells = Distribution2D::new(&integrals, ncx, ncy);
        let texels =
            texels.iter().zip(weights).map(|(t, &weight)| Texel { rgb: t.to_array(), weight }).collect();
        Self { s_axis, t_axis, cells, texels, inv_integral: (1.0 / total) as f32 }
    }

    /// The corners of the cell between texel columns `x0`, `x1` and rows `y0`, `y1`.
    #[inline(always)]
    fn corners(&self, (x0, x1): (usize, usize), (y0, y1): (usize, usize)) -> Corners {
        let w = self.s_axis.n;
        let t = [y0 * w + x0, y0 * w + x1, y1 * w + x0, y1 * w + x1].map(|i| self.texels[i]);
        Corners { rgb: t.map(|t| t.rgb), weight: t.map(|t| t.weight) }
    }

    /// The filtered colour and sampling density at `st ∈ [0, 1]²` (clamped into it).
    #[inline]
    pub fn eval(&self, st: [f32; 2]) -> Filtered {
        let sx = self.s_axis.locate(st[0].clamp(0.0, 1.0));
        let sy = self.t_axis.locate(st[1].clamp(0.0, 1.0));
        let corners = self.corners((sx.lower, sx.upper), (sy.lower, sy.upper));
        self.interpolate(&corners, [sx.frac, sy.frac])
    }

    /// The bilinear interpolant of a cell's corners at fraction `[fx, fy]` of it.
    #[inline(always)]
    fn interpolate(&self, c: &Corners, [fx, fy]: [f32; 2]) -> Filtered {
        let mix = |v: [f32; 4]| {
            let top = v[0] + (v[1] - v[0]) * fx;
            let bottom = v[2] + (v[3] - v[2]) * fx;
            // Interpolation of non-negative values cannot go negative, but rounding in the
            // difference form can leave −0 or a −ulp: clamp.
            (top + (bottom - top) * fy).max(0.0)
        };
        let channel = |k: usize| mix([c.rgb[0][k], c.rgb[1][k], c.rgb[2][k], c.rgb[3][k]]);
        Filtered { rgb: Rgb::new(channel(0), channel(1), channel(2)), pdf: mix(c.weight) * self.inv_integral }
    }

    /// Draws a point with density `eval(st).pdf` from `u ∈ [0, 1)²`.
    #[inline]
    pub fn sample(&self, u: [f32; 2]) -> FilteredSample {
        let ([cx, cy], v) = self.cells.sample_cell(u);
        let corners = self.corners(self.s_axis.vertices(cx), self.t_axis.vertices(cy));
        let frac = sample_bilinear(v, corners.weight);
        let st = [self.s_axis.place(cx, frac[0]), self.t_axis.place(cy, frac[1])];
        // The value at the drawn fraction of the drawn cell: what `eval(st)` computes, up to
        // the rounding of `st` (and from the record already read).
        FilteredSample { st, value: self.interpolate(&corners, frac) }
    }

    /// Starts loading what [`sample`](Self::sample)`(u)` reads first.
    #[inline]
    pub fn prefetch(&self, u: [f32; 2]) {
        let [cx, cy] = self.cells.prefetch(u);
        // The corners of that cell (the draw's own unless its alias redirects it): two rows.
        let w = self.s_axis.n;
        let ((x0, _), (y0, y1)) = (self.s_axis.vertices(cx), self.t_axis.vertices(cy));
        crate::memory::prefetch(&self.texels[y0 * w + x0]);
        crate::memory::prefetch(&self.texels[y1 * w + x0]);
    }

    /// The unfiltered colour of texel `(x, y)`.
    pub fn texel(&self, x: usize, y: usize) -> Rgb {
        Rgb::from_array(self.texels[y * self.s_axis.n + x].rgb)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;
    use crate::stats::{TestFamily, chi2_test};

    #[test]
    fn linear_sampler_inverts_its_cdf() {
        for (a, b) in [(1.0, 3.0), (3.0, 1.0), (0.0, 1.0), (1.0, 0.0), (2.0, 2.0), (1e-6, 5.0)] {
            for i in 0..=100 {
                let u = i as f32 / 100.0 * 0.999_999;
                let x = sample_linear(u, a, b);
                assert!((0.0..1.0).contains(&x), "{a} {b} {u}: {x}");
                // CDF(x) = (a x + (b − a) x²/2) / ((a + b)/2).
                let (xd, ad, bd) = (f64::from(x), f64::from(a), f64::from(b));
                let cdf = (ad * xd + (bd - ad) * xd * xd / 2.0) / ((ad + bd) / 2.0);
                assert!((cdf - f64::from(u)).abs() < 2e-6, "{a} {b} {u}: CDF({x}) = {cdf}");
            }
        }
    }

    /// χ² of the bilinear patch sampler against its density integrated per bin (α = 0.01
    /// for the family of patches).
    #[test]
    fn bilinear_sampler_follows_its_density() {
        let patches = [[1.0, 2.0, 3.0, 4.0], [0.0, 0.0, 0.0, 1.0], [5.0, 0.0, 0.0, 5.0], [1.0; 4]];
        let mut fam = TestFamily::new(0.01, patches.len());
        for (k, w) in patches.into_iter().enumerate() {
            let bins = 8;
            let mut observed = vec![0.0; bins * bins];
            let mut rng = Sampler::new(40 + k as u64, 0, 0);
            let n = 200_000;
            for _ in 0..n {
                let [x, y] = sample_bilinear(rng.next_2d(), w);
                observed[(y * bins as f32) as usize * bins + (x * bins as f32) as usize] += 1.0;
            }
            // The density is bilinear, so the 2 × 2 Gauss–Legendre rule integrates it exactly.
            let g = [0.5 - 0.5 / 3f64.sqrt(), 0.5 + 0.5 / 3f64.sqrt()];
            let expected: Vec<f64> = (0..bins * bins)
                .map(|b| {
                    let (i, j) = ((b % bins) as f64, (b / bins) as f64);
                    let mut p = 0.0;
                    for gx in g {
                        for gy in g {
                            let pt = [((i + gx) / bins as f64) as f32, ((j + gy) / bins as f64) as f32];
                            p += f64::from(bilinear_pdf(pt, w)) / 4.0;
                        }
                    }
                    p / (bins * bins) as f64 * n as f64
                })
                .collect();
            fam.check(&format!("patch {w:?}"), chi2_test(&observed, &expected, 5.0).p_value);
        }
        fam.finish();
    }

    #[test]
    fn eval_interpolates_between_centres_and_wraps() {
        // 4 × 2, wrapping in s: row 0 = 0, 1, 2, 3; row 1 = 10 × that.
        let texels: Vec<Rgb> =
            (0..8).map(|i| Rgb::splat((i % 4) as f32 * if i < 4 { 1.0 } else { 10.0 })).collect();
        let weights = vec![1.0; 8];
        let img = FilteredImage::new(&texels, &weights, 4, 2, true);
        let at = |s: f32, t: f32| img.eval([s, t]).rgb.x;
        assert_eq!(at(0.125, 0.25), 0.0, "a centre holds its texel");
        assert_eq!(at(0.375, 0.25), 1.0);
        assert!((at(0.25, 0.25) - 0.5).abs() < 1e-6, "halfway between centres");
        assert!((at(0.0, 0.25) - 1.5).abs() < 1e-6, "across the seam: between 3 and 0");
        assert_eq!(at(0.375, 0.0), 1.0, "above the top centre row: the edge value");
        assert!((at(0.375, 0.5) - 5.5).abs() < 1e-5, "between the rows");
        assert_eq!(at(0.375, 1.0), 10.0);
        // Uniform weights: the density is 1 everywhere.
        for (s, t) in [(0.0, 0.0), (0.3, 0.7), (0.99, 0.01)] {
            assert!((img.eval([s, t]).pdf - 1.0).abs() < 1e-6);
        }
    }
}
