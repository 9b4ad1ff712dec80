//! Piecewise-constant 1-D and 2-D distributions, sampled in O(1) with alias tables (Walker's
//! method, built by Vose's algorithm; pbrt-v4's `AliasTable` in `mmp/pbrt-v4:
//! src/pbrt/util/sampling.h`).
//!
//! The domain is always the unit interval (square): a function given as `n` values is the step
//! function that takes value `func[i]` on `[i/n, (i+1)/n)`, and the distributions sample
//! `x ∈ [0, 1)` with density proportional to it. The environment map uses the 2-D version over
//! its texels, which is why sampling and [`Distribution1D::pdf`] pick the bin of `x` with exactly
//! the same expression as a nearest-texel lookup, `⌊x·n⌋` clamped to `n − 1`.
//!
//! **Why alias tables.** Next-event estimation draws one environment direction per scattering
//! event, and a 1024 × 512 map's CDF rows (4 MiB of f64 plus guide tables) do not stay in cache:
//! inverting them cost several cache misses per draw — about a third of a dense scene's render
//! time. An alias table answers with one 16-byte entry per dimension (two when the alias is
//! taken), and each entry carries the bin's density, so the pdf costs no further read. The
//! price is that the map from `u` to `x` is no longer monotone (no `invert`), which nothing in
//! Kiri needs: samples are independent uniforms.
//!
//! Thresholds are kept in f64: a texel that receives the leftover mass of a whole row keeps
//! its probability to ~10⁻¹⁵ instead of the ~10⁻⁴ an f32 threshold would allow. Densities are
//! returned in f32 for the render path.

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

/// One alias-table slot: with probability `threshold` the slot's own bin, else `alias`; and the
/// density of the slot's own bin (so a sample needs no second read unless the alias is taken).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Slot {
    threshold: f64,
    alias: u32,
    pdf: f32,
}

/// Walker/Vose alias slots for `weights` (non-negative, finite), with bin densities `pdf`.
/// Bins of weight 0 get threshold 0 and alias a bin of positive weight, so they are never
/// drawn; an all-zero function is uniform.
fn alias_slots(weights: &[f64], pdf: impl Fn(usize) -> f32) -> Vec<Slot> {
    let n = weights.len();
    let total: f64 = weights.iter().sum();
    let mut slots: Vec<Slot> =
        (0..n).map(|i| Slot { threshold: 1.0, alias: i as u32, pdf: pdf(i) }).collect();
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

/// Draws a slot index from `slots` with `u ∈ [0, 1]`: returns the chosen bin and a fresh
/// uniform in `[0, 1)` (what is left of `u` after the choice), for the position in the bin.
#[inline]
fn draw(slots: &[Slot], u: f32) -> (usize, f64) {
    let n = slots.len();
    let scaled = f64::from(u).clamp(0.0, 1.0) * n as f64;
    let i = (scaled as usize).min(n - 1);
    let frac = (scaled - i as f64).min(1.0);
    let slot = &slots[i];
    if frac < slot.threshold {
        (i, frac / slot.threshold)
    } else {
        // frac ≥ threshold and threshold < 1 here unless frac = 1 (u = 1 in the last slot).
        let rest = 1.0 - slot.threshold;
        let v = if rest > 0.0 { (frac - slot.threshold) / rest } else { 0.0 };
        (slot.alias as usize, v.min(1.0))
    }
}

/// The sanitised weight of a function value: negative and non-finite values count as 0.
#[inline]
fn weight(f: f32) -> f64 {
    if f.is_finite() && f > 0.0 { f64::from(f) } else { 0.0 }
}

/// A piecewise-constant density on `[0, 1)` proportional to a step function of `n` bins.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    slots: Vec<Slot>,
    /// ∫₀¹ f(x) dx = Σ func / n, in f64; 0 for an all-zero function.
    integral: f64,
}

impl Distribution1D {
    /// The distribution proportional to `func` (negative and non-finite values count as 0).
    /// An all-zero function gives the uniform distribution.
    ///
    /// # Panics
    /// If `func` is empty.
    pub fn new(func: &[f32]) -> Self {
        assert!(!func.is_empty(), "Distribution1D::new: need at least one bin");
        let weights: Vec<f64> = func.iter().map(|&f| weight(f)).collect();
        let n = weights.len();
        let sum: f64 = weights.iter().sum();
        let integral = sum / n as f64;
        let slots = alias_slots(&weights, |i| if sum > 0.0 { (weights[i] / integral) as f32 } else { 1.0 });
        Self { slots, integral }
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether there are no bins (never: construction needs one).
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// ∫₀¹ of the (sanitised) step function.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// The bin of `x ∈ [0, 1]`: `⌊x·n⌋` clamped to `n − 1`.
    #[inline]
    pub fn bin(&self, x: f32) -> usize {
        ((x * self.slots.len() as f32) as usize).min(self.slots.len() - 1)
    }

    /// Samples `x ∈ [0, 1)` from `u ∈ [0, 1]`.
    #[inline]
    pub fn sample(&self, u: f32) -> Sample1D {
        let (index, v) = draw(&self.slots, u);
        let x = clamp_to_bin(((index as f64 + v) / self.slots.len() as f64) as f32, index, self.slots.len());
        Sample1D { x, pdf: self.slots[index].pdf, index }
    }

    /// Density at `x` (0 outside `[0, 1]`).
    #[inline]
    pub fn pdf(&self, x: f32) -> f32 {
        if !(0.0..=1.0).contains(&x) {
            return 0.0;
        }
        self.slots[self.bin(x)].pdf
    }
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

/// One cell of a [`Distribution2D`]: its alias slot, its joint density and its payload, in one
/// record so that a draw (or a lookup of density and payload) reads one cache line.
///
/// The threshold is a 32-bit fixed-point fraction (`threshold / 2³²`): each cell's probability
/// is off by at most 2⁻³³ of a slot, so an estimator sampling ∝ its integrand is biased by
/// < 10⁻⁹ relative — where an f32 threshold near 1 would lose its complement — at half an
/// f64's size.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
struct Cell<P> {
    payload: P,
    pdf: f32,
    threshold: u32,
    alias: u32,
}

/// 2³², the fixed-point scale of [`Cell::threshold`].
const FIXED_ONE: f64 = 4_294_967_296.0;

/// A piecewise-constant density on `[0, 1)²` over `nx × ny` cells (row-major, `y` rows of `x`):
/// a marginal alias table over rows and one conditional table per row. Each cell also carries
/// a payload `P` (the environment map keeps its texel radiance there), returned with draws and
/// lookups at no extra memory access.
#[derive(Clone, Debug)]
pub struct Distribution2D<P = ()> {
    nx: usize,
    ny: usize,
    rows: Vec<Slot>,
    cells: Vec<Cell<P>>,
    integral: f64,
}

impl Distribution2D<()> {
    /// The distribution proportional to `func` (`nx × ny` values, row-major; negative and
    /// non-finite values count as 0). An all-zero function gives the uniform distribution.
    ///
    /// # Panics
    /// If `nx` or `ny` is 0 or `func.len() != nx·ny`.
    pub fn new(func: &[f32], nx: usize, ny: usize) -> Self {
        Self::with_payload(func, nx, ny, vec![(); func.len()])
    }
}

impl<P: Copy> Distribution2D<P> {
    /// As [`Distribution2D::new`], with `payload[y·nx + x]` attached to cell `(x, y)`.
    ///
    /// # Panics
    /// As `new`, and if `payload` has another length than `func`.
    pub fn with_payload(func: &[f32], nx: usize, ny: usize, payload: Vec<P>) -> Self {
        assert!(nx > 0 && ny > 0, "Distribution2D::new: need at least one cell, got {nx} × {ny}");
        assert_eq!(func.len(), nx * ny, "Distribution2D::new: func has the wrong length for {nx} × {ny}");
        assert_eq!(payload.len(), func.len(), "Distribution2D::with_payload: one payload per cell");
        let weights: Vec<f64> = func.iter().map(|&f| weight(f)).collect();
        let total: f64 = weights.iter().sum();
        let integral = total / (nx * ny) as f64;
        let joint = |w: f64| if total > 0.0 { (w / integral) as f32 } else { 1.0 };
        let row_sums: Vec<f64> = weights.chunks_exact(nx).map(|r| r.iter().sum()).collect();
        let rows = alias_slots(&row_sums, |j| joint(row_sums[j] / nx as f64));
        let mut cells = Vec::with_capacity(func.len());
        for (r, row_payload) in weights.chunks_exact(nx).zip(payload.chunks_exact(nx)) {
            for (i, (slot, &payload)) in
                alias_slots(r, |i| joint(r[i])).into_iter().zip(row_payload).enumerate()
            {
                // A positive threshold never rounds to 0 (the cell stays possible); a full one
                // is 1 − 2⁻³², and its alias is the cell itself.
                let fixed = (slot.threshold * FIXED_ONE).round().min(u32::MAX as f64) as u32;
                let threshold = if slot.threshold > 0.0 && r[i] > 0.0 { fixed.max(1) } else { fixed };
                cells.push(Cell { payload, pdf: slot.pdf, threshold, alias: slot.alias });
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

    /// The payload of cell `(x, y)`.
    pub fn payload(&self, x: usize, y: usize) -> &P {
        &self.cells[y * self.nx + x].payload
    }

    /// Samples `p ∈ [0, 1)²` from `u ∈ [0, 1]²` (`u[1]` picks the row, `u[0]` the column),
    /// with the payload of its cell.
    #[inline]
    pub fn sample(&self, u: [f32; 2]) -> (Sample2D, P) {
        let (row, v_row) = draw(&self.rows, u[1]);
        let row_cells = &self.cells[row * self.nx..(row + 1) * self.nx];
        let (col, v_col) = draw_cell(row_cells, u[0]);
        let x = clamp_to_bin(((col as f64 + v_col) / self.nx as f64) as f32, col, self.nx);
        let y = clamp_to_bin(((row as f64 + v_row) / self.ny as f64) as f32, row, self.ny);
        let cell = &row_cells[col];
        (Sample2D { p: [x, y], pdf: cell.pdf, index: [col, row] }, cell.payload)
    }

    /// Starts loading the record that [`sample`](Self::sample)`(u)` reads first, so that a
    /// draw made later (after other work) finds it in cache. Reads only the small row table.
    #[inline]
    pub fn prefetch(&self, u: [f32; 2]) {
        let (row, _) = draw(&self.rows, u[1]);
        let col = ((f64::from(u[0]).clamp(0.0, 1.0) * self.nx as f64) as usize).min(self.nx - 1);
        super::prefetch::prefetch(&self.cells[row * self.nx + col]);
    }

    /// Density at `p` (0 outside `[0, 1]²`).
    #[inline]
    pub fn pdf(&self, p: [f32; 2]) -> f32 {
        self.lookup(p).map_or(0.0, |(_, pdf)| pdf)
    }

    /// Payload and density of the cell of `p` (None outside `[0, 1]²`): one read.
    #[inline]
    pub fn lookup(&self, p: [f32; 2]) -> Option<(P, f32)> {
        if !((0.0..=1.0).contains(&p[0]) && (0.0..=1.0).contains(&p[1])) {
            return None;
        }
        let col = ((p[0] * self.nx as f32) as usize).min(self.nx - 1);
        let row = ((p[1] * self.ny as f32) as usize).min(self.ny - 1);
        let cell = &self.cells[row * self.nx + col];
        Some((cell.payload, cell.pdf))
    }
}

/// [`draw`] over one row's cells (fixed-point thresholds).
#[inline]
fn draw_cell<P>(cells: &[Cell<P>], u: f32) -> (usize, f64) {
    let n = cells.len();
    let scaled = f64::from(u).clamp(0.0, 1.0) * n as f64;
    let i = (scaled as usize).min(n - 1);
    let frac = (scaled - i as f64).min(1.0);
    let cell = &cells[i];
    let threshold = f64::from(cell.threshold) / FIXED_ONE;
    if frac < threshold {
        (i, frac / threshold)
    } else {
        // threshold ≤ 1 − 2⁻³², so the rest is positive.
        (cell.alias as usize, ((frac - threshold) / (1.0 - threshold)).min(1.0))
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

        let d2 = Distribution2D::new(&[0.0; 6], 3, 2);
        let (smp, ()) = d2.sample([0.5, 0.5]);
        assert_eq!(smp.pdf, 1.0);
        assert_eq!(d2.pdf([0.9, 0.1]), 1.0);
        assert!(smp.p.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn invalid_values_are_zero() {
        let d = Distribution1D::new(&[f32::NAN, -1.0, f32::INFINITY, 2.0]);
        assert_eq!(d.pdf(0.1), 0.0);
        assert_eq!(d.pdf(0.3), 0.0);
        assert_eq!(d.pdf(0.6), 0.0);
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
            let (smp, ()) = d.sample(s.next_2d());
            assert_eq!(smp.index[1], 1);
            assert_ne!(smp.index[0], 1);
            assert_eq!(smp.pdf, d.pdf(smp.p));
        }
        // The extreme uniforms land in valid cells too.
        for u in [[0.0, 0.0], [1.0_f32.next_down(), 1.0_f32.next_down()], [1.0, 1.0]] {
            let (smp, ()) = d.sample(u);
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
    }

    /// The exact probability with which `draw` picks each bin: a slot is chosen with 1/n, then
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
        /// The table's probabilities are the normalised weights (to f64 rounding), zero bins
        /// are impossible, and every slot's density is its bin's.
        #[test]
        fn alias_table_is_exact(func in prop::collection::vec(prop_oneof![Just(0.0_f32), 1e-6_f32..100.0], 1..60)) {
            let d = Distribution1D::new(&func);
            let total: f64 = func.iter().map(|&f| f64::from(f)).sum();
            for (i, p) in slot_probabilities(&d.slots).into_iter().enumerate() {
                let want = if total > 0.0 { f64::from(func[i]) / total } else { 1.0 / func.len() as f64 };
                prop_assert!((p - want).abs() <= 1e-12, "bin {}: {} vs {}", i, p, want);
                if func[i] == 0.0 && total > 0.0 {
                    prop_assert_eq!(p, 0.0);
                }
                let density = f64::from(d.slots[i].pdf);
                prop_assert!((density - want * func.len() as f64).abs() <= 1e-6 * density.max(1.0));
            }
        }

        /// Samples lie in their bin, in [0, 1), with the pdf that `pdf` reports, never in a
        /// zero bin — at any u, including the ends.
        #[test]
        fn samples_are_consistent_1d(func in prop::collection::vec(prop_oneof![Just(0.0_f32), 0.0_f32..100.0], 1..40),
                         u in prop_oneof![Just(0.0_f32), Just(1.0_f32), Just(1.0_f32.next_down()), 0.0_f32..1.0]) {
            let d = Distribution1D::new(&func);
            let smp = d.sample(u);
            prop_assert!((0.0..1.0).contains(&smp.x));
            prop_assert_eq!(smp.index, d.bin(smp.x));
            prop_assert_eq!(smp.pdf, d.pdf(smp.x));
            prop_assert!(smp.pdf > 0.0);
        }

        #[test]
        fn samples_are_consistent_2d(func in prop::collection::vec(prop_oneof![Just(0.0_f32), 0.0_f32..100.0], 12),
                         u0 in 0.0_f32..=1.0, u1 in 0.0_f32..=1.0) {
            let d = Distribution2D::new(&func, 4, 3);
            let (smp, ()) = d.sample([u0, u1]);
            prop_assert!(smp.p.iter().all(|x| (0.0..1.0).contains(x)));
            prop_assert_eq!(smp.pdf, d.pdf(smp.p));
            prop_assert!(smp.pdf > 0.0);
            prop_assert_eq!(smp.index, [d_bin(smp.p[0], 4), d_bin(smp.p[1], 3)]);
        }
    }

    proptest! {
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
            let p = d.sample(s.next_2d()).0.p;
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
