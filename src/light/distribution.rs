//! A piecewise-constant 2-D distribution on the unit square, sampled in O(1) with alias tables
//! (Walker's method, built by Vose's algorithm; pbrt-v4's `AliasTable` in `mmp/pbrt-v4:
//! src/pbrt/util/sampling.h`).
//!
//! A function given as `nx × ny` values is the step function that takes value `func[y·nx + x]`
//! on cell `[x/nx, (x+1)/nx) × [y/ny, (y+1)/ny)`, and [`Distribution2D`] samples points with
//! density proportional to it (a marginal table over rows, a conditional table per row).
//! Sampling and [`Distribution2D::pdf`] pick the cell of `p` with the same expression, `⌊x·n⌋`
//! clamped to `n − 1`. The environment map's filtered image ([`super::bilinear`]) uses it to
//! pick a cell between texel centres, then places the point inside with its own density.
//!
//! **Why alias tables.** Next-event estimation draws one environment direction per scattering
//! event, and a 1024 × 512 map's CDF rows (4 MiB of f64 plus guide tables) do not stay in cache:
//! inverting them cost several cache misses per draw — about a third of a dense scene's render
//! time. With alias tables a draw reads one record of the (small, cached) row table and one
//! record of the row — two when the alias is taken — and that record also holds the cell's
//! density, so nothing else of the table is read. The price is that the
//! map from `u` to `p` is not monotone (no `invert`), which nothing in Kiri needs: samples are
//! independent uniforms.
//!
//! Row thresholds are f64 and cell thresholds 32-bit fixed point (see `Cell`): a cell that
//! receives the leftover mass of a whole row keeps its probability, where an f32 threshold near 1
//! would lose its complement. Densities are returned in f32 for the render path.

/// One alias-table slot: with probability `threshold` the slot's own bin, else `alias`. The
/// slots, [`alias_slots`] and [`draw_by`] also make the 1-D table of [`super::LightSelector`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Slot {
    pub(super) threshold: f64,
    pub(super) alias: u32,
}

/// Walker/Vose alias slots for `weights` (non-negative, finite). Bins of weight 0 get
/// threshold 0 and alias a bin of positive weight, so they are never drawn; an all-zero
/// function is uniform.
pub(super) fn alias_slots(weights: &[f64]) -> Vec<Slot> {
    let n = weights.len();
    let total: f64 = weights.iter().sum();
    let mut slots: Vec<Slot> = (0..n).map(|i| Slot { threshold: 1.0, alias: i as u32 }).collect();
    if total <= 0.0 {
        return slots;
    }
    let mut scaled: Vec<f64> = weights.iter().map(|&w| w * n as f64 / total).collect();
    let (mut small, mut large): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| scaled[i] < 1.0);
    while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
        small.pop();
        slots[s].threshold = scaled[s];
        slots[s].alias = l as u32;
        // What the large bin has left after filling slot s's remainder.
        scaled[l] -= 1.0 - scaled[s];
        if scaled[l] < 1.0 {
            large.pop();
            small.push(l);
        }
    }
    // What is left is 1 up to rounding and keeps its own bin, except a bin of zero weight
    // (possible only through rounding), which must stay impossible.
    let heaviest = (0..n).max_by(|&a, &b| weights[a].total_cmp(&weights[b])).unwrap_or(0);
    for i in small.into_iter().chain(large) {
        if weights[i] > 0.0 {
            slots[i].threshold = 1.0;
            slots[i].alias = i as u32;
        } else {
            slots[i].threshold = 0.0;
            slots[i].alias = heaviest as u32;
        }
    }
    slots
}

/// Draws a bin from an alias table of `n` slots with `u ∈ [0, 1]`, where `slot(i)` is slot i's
/// threshold in [0, 1] and alias: returns the bin and a fresh uniform in `[0, 1)` (what is left
/// of `u` after the choice), for the position in the bin.
#[inline(always)]
pub(super) fn draw_by(n: usize, u: f32, slot: impl Fn(usize) -> (f64, u32)) -> (usize, f64) {
    let scaled = f64::from(u).clamp(0.0, 1.0) * n as f64;
    let i = (scaled as usize).min(n - 1);
    let frac = (scaled - i as f64).min(1.0);
    let (threshold, alias) = slot(i);
    if frac < threshold {
        (i, frac / threshold)
    } else {
        // frac ≥ threshold: the alias (a full slot reaches here only at u = 1, and is its own).
        let rest = 1.0 - threshold;
        let v = if rest > 0.0 { (frac - threshold) / rest } else { 0.0 };
        (alias as usize, v.min(1.0))
    }
}

/// The sanitised weight of a function value: negative and non-finite values count as 0.
#[inline]
pub(super) fn weight(f: f32) -> f64 {
    if f.is_finite() && f > 0.0 { f64::from(f) } else { 0.0 }
}

/// `x`, moved by a few ulp if rounding carried it out of bin `i` of `n`, and below 1.
fn clamp_to_bin(mut x: f32, i: usize, n: usize) -> f32 {
    let nf = n as f32;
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
    /// The sample in `[0, 1)²`, inside cell `index`.
    pub p: [f32; 2],
    /// Density with respect to area on the unit square; equals [`Distribution2D::pdf`]`(p)`.
    pub pdf: f32,
    /// The cell `[⌊p₀·nx⌋, ⌊p₁·ny⌋]`.
    pub index: [usize; 2],
}

/// One cell of a [`Distribution2D`]: its alias slot and its joint density, in one 12-byte record,
/// so that a draw (or a density lookup) reads one record (one cache line, two for the one record
/// in eight that straddles a line boundary).
///
/// The threshold is a 32-bit fixed-point fraction (`threshold / 2³²`): each cell's probability
/// is off by at most 2⁻³³ of a slot, so an estimator sampling ∝ its integrand is biased by
/// < 10⁻⁹ relative — where an f32 threshold near 1 would lose its complement — at half an
/// f64's size.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
struct Cell {
    pdf: f32,
    threshold: u32,
    alias: u32,
}

/// 2³², the fixed-point scale of [`Cell::threshold`].
const FIXED_ONE: f64 = 4_294_967_296.0;

/// A piecewise-constant density on `[0, 1)²` over `nx × ny` cells (row-major, `y` rows of `x`):
/// a marginal alias table over rows and one conditional table per row.
#[derive(Clone, Debug)]
pub struct Distribution2D {
    nx: usize,
    ny: usize,
    rows: Vec<Slot>,
    cells: Vec<Cell>,
    integral: f64,
}

impl Distribution2D {
    /// The distribution proportional to `func` (`nx × ny` values, row-major; negative and
    /// non-finite values count as 0). An all-zero function gives the uniform distribution.
    ///
    /// # Panics
    /// If `nx` or `ny` is 0 or `func.len() != nx·ny`.
    pub fn new(func: &[f32], nx: usize, ny: usize) -> Self {
        assert!(nx > 0 && ny > 0, "Distribution2D::new: need at least one cell, got {nx} × {ny}");
        assert_eq!(func.len(), nx * ny, "Distribution2D::new: func has the wrong length for {nx} × {ny}");
        let weights: Vec<f64> = func.iter().map(|&f| weight(f)).collect();
        let total: f64 = weights.iter().sum();
        let integral = total / (nx * ny) as f64;
        let joint = |w: f64| if total > 0.0 { (w / integral) as f32 } else { 1.0 };
        let row_sums: Vec<f64> = weights.chunks_exact(nx).map(|r| r.iter().sum()).collect();
        let rows = alias_slots(&row_sums);
        let mut cells = Vec::with_capacity(func.len());
        for r in weights.chunks_exact(nx) {
            for (i, slot) in alias_slots(r).into_iter().enumerate() {
                // A positive threshold never rounds to 0 (the cell stays possible); a full one
                // is 1 − 2⁻³², and its alias is the cell itself.
                let fixed = (slot.threshold * FIXED_ONE).round().min(u32::MAX as f64) as u32;
                let threshold = if slot.threshold > 0.0 && r[i] > 0.0 { fixed.max(1) } else { fixed };
                cells.push(Cell { pdf: joint(r[i]), threshold, alias: slot.alias });
            }
        }
        Self { nx, ny, rows, cells, integral }
    }

    /// `[nx, ny]`.
    pub fn size(&self) -> [usize; 2] {
        [self.nx, self.ny]
    }

    /// ∫ over the unit square of the (sanitised) function.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Samples `p ∈ [0, 1)²` from `u ∈ [0, 1]²` (`u[1]` picks the row, `u[0]` the column).
    #[inline]
    pub fn sample(&self, u: [f32; 2]) -> Sample2D {
        let (row, v_row) = draw_by(self.ny, u[1], |j| (self.rows[j].threshold, self.rows[j].alias));
        let row_cells = &self.cells[row * self.nx..(row + 1) * self.nx];
        let (col, v_col) =
            draw_by(self.nx, u[0], |i| (f64::from(row_cells[i].threshold) / FIXED_ONE, row_cells[i].alias));
        let x = clamp_to_bin(((col as f64 + v_col) / self.nx as f64) as f32, col, self.nx);
        let y = clamp_to_bin(((row as f64 + v_row) / self.ny as f64) as f32, row, self.ny);
        let cell = &row_cells[col];
        Sample2D { p: [x, y], pdf: cell.pdf, index: [col, row] }
    }

    /// Draws a cell from `u ∈ [0, 1]²` as [`sample`](Self::sample) does, returning its index,
    /// a fresh uniform point `[0, 1)²` inside it at full precision (what is left of `u` after
    /// the alias choices, before any rounding to the unit square): for callers that place
    /// their own density inside the cell.
    #[inline]
    pub fn sample_cell(&self, u: [f32; 2]) -> ([usize; 2], [f32; 2]) {
        let (row, v_row) = draw_by(self.ny, u[1], |j| (self.rows[j].threshold, self.rows[j].alias));
        let row_cells = &self.cells[row * self.nx..(row + 1) * self.nx];
        let (col, v_col) =
            draw_by(self.nx, u[0], |i| (f64::from(row_cells[i].threshold) / FIXED_ONE, row_cells[i].alias));
        let below_one = |v: f64| (v as f32).min(1.0_f32.next_down());
        ([col, row], [below_one(v_col), below_one(v_row)])
    }

    /// Starts loading the record that [`sample`](Self::sample)`(u)` reads first, so that a
    /// draw made later (after other work) finds it in cache, and returns that cell
    /// `[column, row]` (the draw's own unless the column's alias redirects it). Reads only the
    /// small row table.
    #[inline]
    pub fn prefetch(&self, u: [f32; 2]) -> [usize; 2] {
        let (row, _) = draw_by(self.ny, u[1], |j| (self.rows[j].threshold, self.rows[j].alias));
        let col = ((f64::from(u[0]).clamp(0.0, 1.0) * self.nx as f64) as usize).min(self.nx - 1);
        crate::memory::prefetch(&self.cells[row * self.nx + col]);
        [col, row]
    }

    /// Density at `p` (0 outside `[0, 1]²`).
    #[inline]
    pub fn pdf(&self, p: [f32; 2]) -> f32 {
        if !((0.0..=1.0).contains(&p[0]) && (0.0..=1.0).contains(&p[1])) {
            return 0.0;
        }
        let col = ((p[0] * self.nx as f32) as usize).min(self.nx - 1);
        let row = ((p[1] * self.ny as f32) as usize).min(self.ny - 1);
        self.cells[row * self.nx + col].pdf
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

    /// A one-row distribution: the 1-D case.
    fn row(func: &[f32]) -> Distribution2D {
        Distribution2D::new(func, func.len(), 1)
    }

    #[test]
    fn all_zero_function_is_uniform_without_nan() {
        let d = row(&[0.0; 4]);
        assert_eq!(d.integral(), 0.0);
        let mut s = Sampler::new(1, 0, 0);
        for _ in 0..1000 {
            let smp = d.sample(s.next_2d());
            assert!((0.0..1.0).contains(&smp.p[0]));
            assert_eq!(smp.pdf, 1.0);
            assert_eq!(smp.index[0], d_bin(smp.p[0], 4));
        }
        assert_eq!(d.pdf([0.3, 0.5]), 1.0);

        let d2 = Distribution2D::new(&[0.0; 6], 3, 2);
        let smp = d2.sample([0.5, 0.5]);
        assert_eq!(smp.pdf, 1.0);
        assert_eq!(d2.pdf([0.9, 0.1]), 1.0);
        assert!(smp.p.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn invalid_values_are_zero() {
        let d = row(&[f32::NAN, -1.0, f32::INFINITY, 2.0]);
        for x in [0.1, 0.3, 0.6] {
            assert_eq!(d.pdf([x, 0.5]), 0.0);
        }
        assert_eq!(d.pdf([0.8, 0.5]), 4.0);
        assert_eq!(d.sample([0.0, 0.0]).index, [3, 0]);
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
        let d = row(&[1.0, 2.0]);
        for p in [[-0.1, 0.5], [1.1, 0.5], [0.5, -0.1], [0.5, 1.1], [f32::NAN, 0.5]] {
            assert_eq!(d.pdf(p), 0.0, "{p:?}");
        }
        assert!((d.pdf([1.0, 1.0]) - 4.0 / 3.0).abs() < 1e-6);
    }

    #[test]
    fn one_bin() {
        let d = row(&[5.0]);
        let smp = d.sample([0.25, 0.5]);
        assert_eq!((smp.p, smp.pdf, smp.index), ([0.25, 0.5], 1.0, [0, 0]));
    }

    /// The exact probability with which `draw_by` picks each bin: a slot is chosen with 1/n, then
    /// its own bin with `threshold`, its alias with the rest.
    fn slot_probabilities(slots: &[Slot]) -> Vec<f64> {
        let n = slots.len() as f64;
        let mut p = vec![0.0; slots.len()];
        for (i, s) in slots.iter().enumerate() {
            p[i] += s.threshold / n;
            p[s.alias as usize] += (1.0 - s.threshold) / n;
        }
        p
    }

    proptest! {
        // A fixed seed, so every run draws the same cases.
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x6b69_7269),
            ..ProptestConfig::default()
        })]
        /// The table's probabilities are the normalised weights (to f64 rounding) and zero
        /// bins are impossible.
        #[test]
        fn alias_table_is_exact(func in prop::collection::vec(prop_oneof![Just(0.0_f32), 1e-6_f32..100.0], 1..60)) {
            let w: Vec<f64> = func.iter().map(|&f| f64::from(f)).collect();
            let total: f64 = w.iter().sum();
            let slots = alias_slots(&w);
            for (i, p) in slot_probabilities(&slots).into_iter().enumerate() {
                let want = if total > 0.0 { w[i] / total } else { 1.0 / w.len() as f64 };
                prop_assert!((p - want).abs() <= 1e-12, "bin {}: {} vs {}", i, p, want);
                if w[i] == 0.0 && total > 0.0 {
                    prop_assert_eq!(p, 0.0);
                }
            }
        }

        /// Samples lie in their bin, in [0, 1), with the pdf that `pdf` reports, never in a
        /// zero bin — at any u, including the ends.
        #[test]
        fn samples_are_consistent_1d(func in prop::collection::vec(prop_oneof![Just(0.0_f32), 0.0_f32..100.0], 1..40),
                         u in prop_oneof![Just(0.0_f32), Just(1.0_f32), Just(1.0_f32.next_down()), 0.0_f32..1.0]) {
            let d = row(&func);
            let smp = d.sample([u, 0.5]);
            prop_assert!((0.0..1.0).contains(&smp.p[0]));
            prop_assert_eq!(smp.index[0], d_bin(smp.p[0], func.len()));
            prop_assert_eq!(smp.pdf, d.pdf(smp.p));
            prop_assert!(smp.pdf > 0.0);
        }

        #[test]
        fn samples_are_consistent_2d(func in prop::collection::vec(prop_oneof![Just(0.0_f32), 0.0_f32..100.0], 12),
                         u0 in 0.0_f32..=1.0, u1 in 0.0_f32..=1.0) {
            let d = Distribution2D::new(&func, 4, 3);
            let smp = d.sample([u0, u1]);
            prop_assert!(smp.p.iter().all(|x| (0.0..1.0).contains(x)));
            prop_assert_eq!(smp.pdf, d.pdf(smp.p));
            prop_assert!(smp.pdf > 0.0);
            prop_assert_eq!(smp.index, [d_bin(smp.p[0], 4), d_bin(smp.p[1], 3)]);
        }
    }

    proptest! {
        // A fixed seed, so every run draws the same cases.
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x6b69_7269),
            ..ProptestConfig::default()
        })]
        /// The 2-D tables' cell probabilities (marginal × fixed-point conditional) are the
        /// normalised weights, zero cells impossible, and each cell's density is its own.
        #[test]
        fn alias_table_2d_is_exact(func in prop::collection::vec(prop_oneof![Just(0.0_f32), 1e-6_f32..100.0], 20)) {
            let (nx, ny) = (5, 4);
            let d = Distribution2D::new(&func, nx, ny);
            let total: f64 = func.iter().map(|&f| f64::from(f)).sum();
            let rows = slot_probabilities(&d.rows);
            for y in 0..ny {
                let cells = &d.cells[y * nx..(y + 1) * nx];
                let mut cond = vec![0.0; nx];
                for (i, c) in cells.iter().enumerate() {
                    let t = f64::from(c.threshold) / FIXED_ONE;
                    cond[i] += t / nx as f64;
                    cond[c.alias as usize] += (1.0 - t) / nx as f64;
                }
                for x in 0..nx {
                    let f = f64::from(func[y * nx + x]);
                    let p = rows[y] * cond[x];
                    let want = if total > 0.0 { f / total } else { 1.0 / (nx * ny) as f64 };
                    // Fixed-point rounding moves at most 2⁻³³ of a slot: ≤ 1.2e-10 per cell in
                    // absolute probability, which bounds the relative bias of an estimator that
                    // samples ∝ its integrand by the same amount.
                    prop_assert!((p - want).abs() <= 1e-9, "cell {},{}: {} vs {}", x, y, p, want);
                    if f == 0.0 && total > 0.0 {
                        prop_assert_eq!(p, 0.0);
                    }
                }
            }
        }
    }

    fn d_bin(x: f32, n: usize) -> usize {
        ((x * n as f32) as usize).min(n - 1)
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
