//! Pearson χ² goodness-of-fit test with low-expectation pooling.

use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Outcome of [`chi2_test`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chi2Result {
    /// Pearson statistic Σ (O − E)² / E over the cells after pooling.
    pub statistic: f64,
    /// Degrees of freedom: cells after pooling − 1.
    pub dof: usize,
    /// Probability of a statistic at least this large under the null
    /// hypothesis. 0 for a definite failure (samples where E = 0), NaN if
    /// pooling left fewer than two cells (the test carries no information).
    pub p_value: f64,
    /// Number of input cells with 0 < E < `min_expected` folded into the
    /// pooled cell.
    pub cells_pooled: usize,
}

/// Pearson χ² test of `observed` counts against `expected` counts.
///
/// The χ² approximation breaks down for cells with small expectations, so —
/// as in Mitsuba 3 — every cell with `expected < min_expected` is merged into
/// a single pooled cell; if the pooled cell is still below the threshold it is
/// merged into the smallest remaining cell. The usual threshold is 5.
///
/// Cells with `expected == 0` are dropped, unless they received samples: that
/// is impossible under the null hypothesis, so the result is an immediate
/// failure with `p_value == 0` and an infinite statistic.
///
/// `expected` must be scaled to the same total as `observed` (the degrees of
/// freedom assume the totals agree), e.g. via [`super::expected_counts`].
///
/// # Panics
/// If the slices differ in length or `expected` holds a negative or
/// non-finite value.
pub fn chi2_test(observed: &[f64], expected: &[f64], min_expected: f64) -> Chi2Result {
    assert_eq!(observed.len(), expected.len(), "chi2_test: observed and expected differ in length");
    assert!(
        expected.iter().all(|e| e.is_finite() && *e >= 0.0),
        "chi2_test: expected counts must be finite and non-negative"
    );
    let impossible = observed.iter().zip(expected).any(|(&o, &e)| e == 0.0 && o > 0.0);
    let (cells, cells_pooled) = pool_cells(observed, expected, min_expected);
    if impossible {
        return Chi2Result {
            statistic: f64::INFINITY,
            dof: cells.len().saturating_sub(1),
            p_value: 0.0,
            cells_pooled,
        };
    }
    let statistic = cells.iter().map(|&(o, e)| (o - e) * (o - e) / e).sum();
    let dof = cells.len().saturating_sub(1);
    Chi2Result { statistic, dof, p_value: chi2_survival(statistic, dof), cells_pooled }
}

/// Returns the (observed, expected) cells after pooling, and how many input
/// cells were pooled.
///
/// Cells are visited in increasing order of expectation so that the "smallest
/// remaining cell" that absorbs an undersized pool is simply the first cell
/// at or above the threshold.
fn pool_cells(observed: &[f64], expected: &[f64], min_expected: f64) -> (Vec<(f64, f64)>, usize) {
    let mut order: Vec<usize> = (0..expected.len()).filter(|&i| expected[i] > 0.0).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let split = order.partition_point(|&i| expected[i] < min_expected);
    let (low, high) = order.split_at(split);

    let pool = low.iter().fold((0.0, 0.0), |(o, e), &i| (o + observed[i], e + expected[i]));
    let mut cells: Vec<(f64, f64)> = high.iter().map(|&i| (observed[i], expected[i])).collect();
    if !low.is_empty() {
        match cells.first_mut() {
            Some(smallest) if pool.1 < min_expected => {
                smallest.0 += pool.0;
                smallest.1 += pool.1;
            }
            _ => cells.push(pool),
        }
    }
    (cells, low.len())
}

/// Upper tail of the χ² distribution; NaN when `dof == 0` (no test possible).
fn chi2_survival(statistic: f64, dof: usize) -> f64 {
    match ChiSquared::new(dof as f64) {
        Ok(dist) if dof > 0 => dist.sf(statistic),
        _ => f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    /// Counts of `n` draws from `sample` into `bins` equal bins on [0, 1).
    fn binned(n: usize, bins: usize, mut sample: impl FnMut() -> f64) -> Vec<f64> {
        let mut counts = vec![0.0; bins];
        for _ in 0..n {
            let b = ((sample() * bins as f64) as usize).min(bins - 1);
            counts[b] += 1.0;
        }
        counts
    }

    #[test]
    fn accepts_uniform_counts() {
        let mut rng = Pcg64::seed_from_u64(11);
        let obs = binned(100_000, 50, || rng.random::<f64>());
        let exp = vec![2000.0; 50];
        let r = chi2_test(&obs, &exp, 5.0);
        eprintln!("chi2 uniform: X² = {:.2}, p = {:.4}", r.statistic, r.p_value);
        assert_eq!(r.dof, 49);
        assert_eq!(r.cells_pooled, 0);
        assert!(r.p_value > 0.01, "p = {}", r.p_value);
    }

    #[test]
    fn rejects_wrong_distribution() {
        // Samples from the density 2x, tested against a uniform reference.
        let mut rng = Pcg64::seed_from_u64(11);
        let obs = binned(100_000, 50, || rng.random::<f64>().sqrt());
        let r = chi2_test(&obs, &[2000.0; 50], 5.0);
        eprintln!("chi2 wrong: p = {:.3e}", r.p_value);
        assert!(r.p_value < 1e-6, "p = {}", r.p_value);
    }

    #[test]
    fn rejects_slightly_wrong_distribution() {
        let mut rng = Pcg64::seed_from_u64(3);
        let obs = binned(1_000_000, 20, || rng.random::<f64>().powf(0.97));
        let r = chi2_test(&obs, &[50_000.0; 20], 5.0);
        eprintln!("chi2 slightly wrong: p = {:.3e}", r.p_value);
        assert!(r.p_value < 1e-6, "p = {}", r.p_value);
    }

    #[test]
    fn known_statistic_and_p_value() {
        // X² = (10−20)²/20 + (30−20)²/20 = 10 with 1 dof: p = erfc(√5).
        let r = chi2_test(&[10.0, 30.0], &[20.0, 20.0], 5.0);
        assert_eq!(r.dof, 1);
        assert!((r.statistic - 10.0).abs() < 1e-12);
        let p = statrs::function::erf::erfc(5.0_f64.sqrt());
        assert!((r.p_value - p).abs() < 1e-10, "{} vs {p}", r.p_value);
    }

    #[test]
    fn low_cells_pool_into_one() {
        // Two small cells (2 + 4 = 6 ≥ 5) form a pooled cell of their own.
        let (cells, pooled) = pool_cells(&[1.0, 5.0, 9.0, 11.0], &[2.0, 4.0, 10.0, 10.0], 5.0);
        assert_eq!(pooled, 2);
        assert_eq!(cells, vec![(9.0, 10.0), (11.0, 10.0), (6.0, 6.0)]);
    }

    #[test]
    fn undersized_pool_merges_into_smallest_cell() {
        let (cells, pooled) = pool_cells(&[1.0, 2.0, 20.0, 8.0], &[1.0, 2.0, 20.0, 10.0], 5.0);
        assert_eq!(pooled, 2);
        assert_eq!(cells, vec![(11.0, 13.0), (20.0, 20.0)]);
    }

    #[test]
    fn empty_expected_cells_are_ignored_when_unobserved() {
        let r = chi2_test(&[10.0, 0.0, 30.0], &[20.0, 0.0, 20.0], 5.0);
        assert_eq!(r.dof, 1);
        assert!((r.statistic - 10.0).abs() < 1e-12);
    }

    #[test]
    fn samples_in_impossible_cell_fail_definitely() {
        let r = chi2_test(&[20.0, 1.0, 20.0], &[20.5, 0.0, 20.5], 5.0);
        assert_eq!(r.p_value, 0.0);
        assert!(r.statistic.is_infinite());
    }

    #[test]
    fn single_cell_has_no_information() {
        let r = chi2_test(&[3.0, 1.0], &[2.0, 2.0], 5.0);
        assert_eq!(r.dof, 0);
        assert!(r.p_value.is_nan());
    }
}
