//! Piecewise-constant 1-D and 2-D distributions, sampled by inverting their CDFs (pbrt-v4's
//! `PiecewiseConstant1D` / `PiecewiseConstant2D`, `mmp/pbrt-v4: src/pbrt/util/sampling.h`).
//!
//! The domain is always the unit interval (square): a function given as `n` values is the step
//! function that takes value `func[i]` on `[i/n, (i+1)/n)`, and the distributions sample
//! `x ∈ [0, 1)` with density proportional to it. The environment map uses the 2-D version over
//! its texels, which is why sampling and [`Distribution1D::pdf`] pick the bin of `x` with exactly
//! the same expression as a nearest-texel lookup, `⌊x·n⌋` clamped to `n − 1`.
//!
//! CDFs are kept in f64: a 1024 × 512 map has texels whose probability is far below the f32
//! spacing of a CDF near 1, and an f32 CDF would silently never sample them while `pdf` reports
//! them as possible. Densities are returned in f32 for the render path.

/// One draw from a [`Distribution1D`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample1D {
    /// The sample, in `[0, 1)`, always inside bin `index`.
    pub x: f32,
    /// Density of `x` with respect to length on `[0, 1)`; equals [`Distribution1D::pdf`]`(x)`.
    pub pdf: f32,
    /// The bin that `x` lies in: `⌊x·n⌋`.
    pub index: usize,
}

/// A piecewise-constant density on `[0, 1)` proportional to a step function of `n` bins.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    /// The step function, sanitised (negative and non-finite values replaced by 0).
    func: Vec<f32>,
    /// `cdf[i]` = probability of the bins before `i`; `cdf[0] = 0`, `cdf[n] = 1` exactly.
    cdf: Vec<f64>,
    /// ∫₀¹ f(x) dx = Σ func / n, in f64; 0 for an all-zero function.
    integral: f64,
    /// Guide table (the cutpoint method): `guide[j]` is the bin that `u = j/n` falls in, so a
    /// search for `u` starts there and scans forward a step or two on average, instead of a
    /// binary search whose ~log₂ n probes each miss the cache on a large map's CDF rows.
    guide: Vec<u32>,
}

impl Distribution1D {
    /// The distribution proportional to `func`.
    ///
    /// Negative and non-finite values are treated as 0 (a density cannot be negative, and a NaN
    /// would poison the whole CDF). A function that is 0 everywhere — e.g. an all-black row of
    /// an environment map — falls back to the uniform distribution rather than producing NaN;
    /// [`integral`](Self::integral) still reports 0 so that callers can tell.
    ///
    /// # Panics
    /// If `func` is empty: there is no distribution over zero bins.
    pub fn new(func: &[f32]) -> Self {
        assert!(!func.is_empty(), "Distribution1D::new: need at least one bin");
        let func: Vec<f32> = func.iter().map(|&f| if f.is_finite() && f > 0.0 { f } else { 0.0 }).collect();
        let n = func.len();
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0);
        let mut sum = 0.0_f64;
        for &f in &func {
            sum += f64::from(f);
            cdf.push(sum);
        }
        if sum > 0.0 {
            cdf.iter_mut().for_each(|c| *c /= sum);
        } else {
            // Uniform fallback: cdf[i] = i/n.
            cdf.iter_mut().enumerate().for_each(|(i, c)| *c = i as f64 / n as f64);
        }
        cdf[n] = 1.0;
        let guide = (0..n)
            .map(|j| (cdf.partition_point(|&c| c <= j as f64 / n as f64) - 1).min(n - 1) as u32)
            .collect();
        Self { func, cdf, integral: sum / n as f64, guide }
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.func.len()
    }

    /// Always false: a distribution has at least one bin. (Present because clippy pairs it with
    /// [`len`](Self::len).)
    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    /// ∫₀¹ f(x) dx of the (sanitised) step function: Σ func / n. 0 means the uniform fallback is
    /// in use.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// The sanitised step function.
    pub fn func(&self) -> &[f32] {
        &self.func
    }

    /// The bin of `x ∈ [0, 1]`: `⌊x·n⌋`, with `x = 1` put in the last bin. This is the same
    /// expression as a nearest-texel lookup, so the pdf of a texel and its value always agree.
    #[inline]
    pub fn bin(&self, x: f32) -> usize {
        ((x * self.func.len() as f32) as usize).min(self.func.len() - 1)
    }

    /// Density of bin `i` with respect to length: `func[i] / integral`, or 1 under the uniform
    /// fallback.
    #[inline]
    fn bin_pdf(&self, i: usize) -> f32 {
        if self.integral > 0.0 { (f64::from(self.func[i]) / self.integral) as f32 } else { 1.0 }
    }

    /// Draws `x` by inverting the CDF at `u ∈ [0, 1)`; bins of zero probability are never
    /// returned, and `x` is linear in `u` within a bin (so [`invert`](Self::invert) undoes it).
    pub fn sample(&self, u: f32) -> Sample1D {
        let n = self.func.len();
        let u = f64::from(u).clamp(0.0, 1.0);
        // Largest i with cdf[i] ≤ u. Because cdf[i+1] > u for that i, a zero-width bin (where
        // cdf[i] == cdf[i+1]) can only be chosen when u == 1, which the clamp to n − 1 and the
        // skip below handle.
        // Start at the guide entry of u's 1/n-slot (never past the answer, since the CDF is
        // monotone) and scan forward to the largest i with cdf[i] ≤ u.
        let mut index = self.guide[((u * n as f64) as usize).min(n - 1)] as usize;
        while index + 1 < n && self.cdf[index + 1] <= u {
            index += 1;
        }
        while index > 0 && self.cdf[index + 1] <= self.cdf[index] {
            index -= 1;
        }
        let width = self.cdf[index + 1] - self.cdf[index];
        let du = if width > 0.0 { ((u - self.cdf[index]) / width).clamp(0.0, 1.0) } else { 0.0 };
        let x = ((index as f64 + du) / n as f64) as f32;
        // Rounding to f32 can carry x across a bin edge; pull it back so that `x` is inside
        // `index` and the caller's lookup of x hits the bin that was sampled.
        let x = clamp_to_bin(x, index, n);
        Sample1D { x, pdf: self.bin_pdf(index), index }
    }

    /// Density of `x` with respect to length; 0 outside `[0, 1]` (and for NaN).
    pub fn pdf(&self, x: f32) -> f32 {
        if !(0.0..=1.0).contains(&x) {
            return 0.0;
        }
        self.bin_pdf(self.bin(x))
    }

    /// The CDF at `x`: the `u` for which [`sample`](Self::sample) returns `x` (for `x` in a bin
    /// of non-zero probability). `x` is clamped to `[0, 1]`.
    pub fn invert(&self, x: f32) -> f32 {
        let n = self.func.len();
        let x = f64::from(x).clamp(0.0, 1.0);
        let i = ((x * n as f64) as usize).min(n - 1);
        let dx = x * n as f64 - i as f64;
        (self.cdf[i] + dx * (self.cdf[i + 1] - self.cdf[i])) as f32
    }
}

/// Clamps `x` into `[i/n, (i+1)/n)` as seen by the f32 bin lookup `⌊x·n⌋`.
fn clamp_to_bin(mut x: f32, i: usize, n: usize) -> f32 {
    let nf = n as f32;
    // A handful of ulp steps always suffices: x is within rounding of the bin.
    for _ in 0..8 {
        let b = ((x * nf) as usize).min(n - 1);
        if b == i {
            break;
        }
        x = if b > i { x.next_down() } else { x.next_up() };
    }
    x.min(1.0_f32.next_down())
}

/// One draw from a [`Distribution2D`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample2D {
    /// The sample `[x, y] ∈ [0, 1)²`.
    pub p: [f32; 2],
    /// Density with respect to area on the unit square; equals [`Distribution2D::pdf`]`(p)`.
    pub pdf: f32,
    /// The cell `[column, row]` that `p` lies in.
    pub index: [usize; 2],
}

/// A piecewise-constant density on `[0, 1)²` over a grid of `nx × ny` cells: the marginal
/// distribution of rows times the conditional distribution of columns within each row.
#[derive(Clone, Debug)]
pub struct Distribution2D {
    /// One distribution over columns per row.
    conditional: Vec<Distribution1D>,
    /// Distribution over rows, proportional to each row's integral.
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution proportional to `func`, given row-major with `nx` columns (`x`) and `ny`
    /// rows (`y`): cell `(i, j)` is `func[j·nx + i]` and covers `[i/nx, (i+1)/nx) × [j/ny,
    /// (j+1)/ny)`. Values are sanitised as in [`Distribution1D::new`]; an all-zero function
    /// gives the uniform distribution.
    ///
    /// # Panics
    /// If `nx` or `ny` is 0 or `func.len() != nx·ny`.
    pub fn new(func: &[f32], nx: usize, ny: usize) -> Self {
        assert!(nx > 0 && ny > 0, "Distribution2D::new: need at least one cell, got {nx} × {ny}");
        assert_eq!(func.len(), nx * ny, "Distribution2D::new: func has the wrong length for {nx} × {ny}");
        let conditional: Vec<Distribution1D> = func.chunks_exact(nx).map(Distribution1D::new).collect();
        let row_integrals: Vec<f32> = conditional.iter().map(|c| c.integral() as f32).collect();
        // A row whose integral underflows f32 but is not zero would become unsampleable while
        // its cells keep a positive pdf; keep it (barely) possible instead.
        let row_integrals: Vec<f32> = row_integrals
            .iter()
            .zip(&conditional)
            .map(|(&r, c)| if r == 0.0 && c.integral() > 0.0 { f32::MIN_POSITIVE } else { r })
            .collect();
        Self { conditional, marginal: Distribution1D::new(&row_integrals) }
    }

    /// Grid size `[nx, ny]`.
    pub fn size(&self) -> [usize; 2] {
        [self.conditional[0].len(), self.conditional.len()]
    }

    /// ∫∫ f over the unit square (the mean cell value); 0 means the uniform fallback is in use.
    pub fn integral(&self) -> f64 {
        self.marginal.integral()
    }

    /// Draws a point: `u[1]` picks the row from the marginal, `u[0]` the column within it.
    pub fn sample(&self, u: [f32; 2]) -> Sample2D {
        let row = self.marginal.sample(u[1]);
        let col = self.conditional[row.index].sample(u[0]);
        Sample2D { p: [col.x, row.x], pdf: row.pdf * col.pdf, index: [col.index, row.index] }
    }

    /// Density of `p` with respect to area; 0 outside `[0, 1]²`.
    pub fn pdf(&self, p: [f32; 2]) -> f32 {
        let pdf_y = self.marginal.pdf(p[1]);
        if pdf_y == 0.0 {
            return 0.0;
        }
        let row = self.marginal.bin(p[1]);
        pdf_y * self.conditional[row].pdf(p[0])
    }

    /// The `u` for which [`sample`](Self::sample) returns `p` (for `p` in a cell of non-zero
    /// probability).
    pub fn invert(&self, p: [f32; 2]) -> [f32; 2] {
        let row = self.marginal.bin(p[1].clamp(0.0, 1.0));
        [self.conditional[row].invert(p[0]), self.marginal.invert(p[1])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;
    use crate::stats::{TestFamily, chi2_test};
    use proptest::prelude::*;

    /// Family-wise significance level of the χ² tests in this file.
    const ALPHA: f64 = 0.01;

    #[test]
    fn all_zero_function_is_uniform_without_nan() {
        let d = Distribution1D::new(&[0.0; 4]);
        assert_eq!(d.integral(), 0.0);
        let mut s = Sampler::new(1, 0, 0);
        for _ in 0..1000 {
            let smp = d.sample(s.next_f32());
            assert!((0.0..1.0).contains(&smp.x));
            assert_eq!(smp.pdf, 1.0);
            assert_eq!(smp.index, d.bin(smp.x));
        }
        assert_eq!(d.pdf(0.3), 1.0);
        assert!((d.invert(0.3) - 0.3).abs() < 1e-6);

        let d2 = Distribution2D::new(&[0.0; 6], 3, 2);
        let smp = d2.sample([0.5, 0.5]);
        assert_eq!(smp.pdf, 1.0);
        assert_eq!(d2.pdf([0.9, 0.1]), 1.0);
        assert!(smp.p.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn invalid_values_are_zero() {
        let d = Distribution1D::new(&[f32::NAN, -1.0, f32::INFINITY, 2.0]);
        assert_eq!(d.func(), &[0.0, 0.0, 0.0, 2.0]);
        assert_eq!(d.pdf(0.1), 0.0);
        assert_eq!(d.pdf(0.8), 4.0);
        assert_eq!(d.sample(0.0).index, 3);
    }

    #[test]
    fn zero_rows_and_bins_have_zero_pdf_and_are_never_sampled() {
        // Row 0 all black, row 1 with a zero cell in the middle.
        let d = Distribution2D::new(&[0.0, 0.0, 0.0, 1.0, 0.0, 3.0], 3, 2);
        assert_eq!(d.pdf([0.5, 0.2]), 0.0);
        assert_eq!(d.pdf([0.5, 0.7]), 0.0);
        // Density: cell value / mean cell value = 3 / (4/6).
        assert!((d.pdf([0.9, 0.7]) - 4.5).abs() < 1e-6);
        let mut s = Sampler::new(2, 0, 0);
        for _ in 0..10_000 {
            let smp = d.sample(s.next_2d());
            assert_eq!(smp.index[1], 1);
            assert_ne!(smp.index[0], 1);
            assert_eq!(smp.pdf, d.pdf(smp.p));
        }
        // The extreme uniforms land in valid cells too.
        for u in [[0.0, 0.0], [1.0_f32.next_down(), 1.0_f32.next_down()], [1.0, 1.0]] {
            let smp = d.sample(u);
            assert!(smp.pdf > 0.0, "{u:?} -> {smp:?}");
        }
    }

    #[test]
    fn pdf_outside_domain_is_zero() {
        let d = Distribution1D::new(&[1.0, 2.0]);
        assert_eq!(d.pdf(-0.1), 0.0);
        assert_eq!(d.pdf(1.1), 0.0);
        assert_eq!(d.pdf(f32::NAN), 0.0);
        assert!((d.pdf(1.0) - 4.0 / 3.0).abs() < 1e-6);
    }

    #[test]
    fn one_bin() {
        let d = Distribution1D::new(&[5.0]);
        let smp = d.sample(0.25);
        assert_eq!((smp.x, smp.pdf, smp.index), (0.25, 1.0, 0));
        assert_eq!(d.invert(0.25), 0.25);
    }

    proptest! {
        /// sample → invert returns u (in bins of non-zero probability, where sample is
        /// invertible), the pdf matches, and zero bins are never sampled.
        #[test]
        fn round_trip_1d(func in prop::collection::vec(prop_oneof![Just(0.0_f32), 0.0_f32..100.0], 1..40),
                         u in 0.0_f32..1.0) {
            let d = Distribution1D::new(&func);
            let smp = d.sample(u);
            prop_assert!((0.0..1.0).contains(&smp.x));
            prop_assert_eq!(smp.index, d.bin(smp.x));
            prop_assert_eq!(smp.pdf, d.pdf(smp.x));
            prop_assert!(smp.pdf > 0.0);
            let back = d.invert(smp.x);
            prop_assert!((back - u).abs() < 1e-4, "u = {}, x = {}, invert = {}", u, smp.x, back);
        }

        #[test]
        fn round_trip_2d(func in prop::collection::vec(prop_oneof![Just(0.0_f32), 0.0_f32..100.0], 12),
                         u0 in 0.0_f32..1.0, u1 in 0.0_f32..1.0) {
            let d = Distribution2D::new(&func, 4, 3);
            let smp = d.sample([u0, u1]);
            prop_assert_eq!(smp.pdf, d.pdf(smp.p));
            prop_assert!(smp.pdf > 0.0);
            let back = d.invert(smp.p);
            prop_assert!((back[0] - u0).abs() < 1e-4 && (back[1] - u1).abs() < 1e-4,
                         "u = {:?}, p = {:?}, invert = {:?}", [u0, u1], smp.p, back);
        }
    }

    /// χ² of 2-D samples on a grid of `k × k` sub-cells per cell (so non-uniformity within a
    /// cell is caught too) against the exact expected counts func[cell]/Σfunc/k².
    fn chi2_2d(func: &[f32], nx: usize, ny: usize, n: usize, seed: u64) -> f64 {
        let k = 3;
        let d = Distribution2D::new(func, nx, ny);
        let (gx, gy) = (nx * k, ny * k);
        let mut observed = vec![0.0; gx * gy];
        let mut s = Sampler::new(seed, 0, 0);
        for _ in 0..n {
            let p = d.sample(s.next_2d()).p;
            let i = ((f64::from(p[0]) * gx as f64) as usize).min(gx - 1);
            let j = ((f64::from(p[1]) * gy as f64) as usize).min(gy - 1);
            observed[j * gx + i] += 1.0;
        }
        let total: f64 = func.iter().map(|&f| f64::from(f.max(0.0))).sum();
        let expected: Vec<f64> = (0..gx * gy)
            .map(|c| {
                let (i, j) = (c % gx / k, c / gx / k);
                let w =
                    if total > 0.0 { f64::from(func[j * nx + i]) / total } else { 1.0 / (nx * ny) as f64 };
                n as f64 * w / (k * k) as f64
            })
            .collect();
        chi2_test(&observed, &expected, 5.0).p_value
    }

    #[test]
    fn chi2_samples_follow_the_function() {
        let mut fam = TestFamily::new(ALPHA, 5);
        // A 1-D function with a zero bin, as a 1-row 2-D one.
        fam.check("1d ramp with zero", chi2_2d(&[1.0, 0.0, 2.0, 5.0, 0.5], 5, 1, 200_000, 11));
        // A 1-D function as a single column.
        fam.check("1d column", chi2_2d(&[3.0, 1.0, 0.25, 8.0], 1, 4, 200_000, 12));
        // Smooth-ish 2-D function.
        let f: Vec<f32> = (0..48).map(|c| 1.0 + ((c * 7) % 11) as f32).collect();
        fam.check("2d 8x6", chi2_2d(&f, 8, 6, 500_000, 13));
        // High dynamic range: one bright cell among dim ones, plus zero rows.
        let mut hdr = vec![1e-3_f32; 64];
        hdr[0..8].fill(0.0);
        hdr[37] = 50.0;
        fam.check("2d hdr", chi2_2d(&hdr, 8, 8, 500_000, 14));
        fam.check("2d all zero", chi2_2d(&[0.0; 12], 4, 3, 200_000, 15));
        fam.finish();
    }
}
