//! Binning helpers that feed [`super::chi2_test`].

/// Counts `samples` into the bins `[edges[i], edges[i+1])`.
///
/// The last bin is closed on the right so that a sample exactly at the upper
/// end of the domain (e.g. 1.0 for a unit-interval sampler) is counted.
/// Samples outside `[edges[0], edges[last]]` and NaNs are dropped; if the
/// expected counts are normalised to `samples.len()`, [`super::chi2_test`]
/// will then detect the lost mass instead of it being silently clamped in.
///
/// # Panics
/// If there are fewer than two edges or they are not strictly increasing.
pub fn histogram(samples: &[f64], edges: &[f64]) -> Vec<f64> {
    check_edges(edges);
    let bins = edges.len() - 1;
    let (lo, hi) = (edges[0], edges[bins]);
    let mut counts = vec![0.0; bins];
    for &x in samples.iter().filter(|&&x| x >= lo && x <= hi) {
        let bin = (edges.partition_point(|&e| e <= x) - 1).min(bins - 1);
        counts[bin] += 1.0;
    }
    counts
}

/// Expected bin counts for `n` samples from a distribution with CDF `cdf`:
/// `n·(F(edges[i+1]) − F(edges[i]))`, the `expected` argument of
/// [`super::chi2_test`] matching [`histogram`].
///
/// # Panics
/// Under the same conditions as [`histogram`].
pub fn expected_counts(edges: &[f64], cdf: impl Fn(f64) -> f64, n: usize) -> Vec<f64> {
    check_edges(edges);
    let f: Vec<f64> = edges.iter().map(|&e| cdf(e)).collect();
    f.windows(2).map(|w| n as f64 * (w[1] - w[0])).collect()
}

fn check_edges(edges: &[f64]) {
    assert!(edges.len() >= 2, "histogram: need at least two bin edges");
    assert!(edges.windows(2).all(|w| w[0] < w[1]), "histogram: bin edges must be strictly increasing");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::chi2_test;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    #[test]
    fn bins_are_half_open_except_last() {
        let edges = [0.0, 1.0, 2.0, 3.0];
        let samples = [0.0, 0.5, 1.0, 2.999, 3.0, -0.1, 3.1, f64::NAN];
        assert_eq!(histogram(&samples, &edges), vec![2.0, 1.0, 2.0]);
    }

    #[test]
    fn expected_counts_sum_to_n() {
        let edges: Vec<f64> = (0..=10).map(|i| f64::from(i) / 10.0).collect();
        let exp = expected_counts(&edges, |x| x * x, 1000);
        assert!((exp.iter().sum::<f64>() - 1000.0).abs() < 1e-9);
        assert!((exp[0] - 10.0).abs() < 1e-9);
    }

    #[test]
    fn histogram_and_chi2_accept_exponential() {
        let mut rng = Pcg64::seed_from_u64(9);
        let n = 200_000;
        let samples: Vec<f64> = (0..n).map(|_| -(1.0 - rng.random::<f64>()).ln()).collect();
        let edges: Vec<f64> = (0..=40).map(|i| f64::from(i) * 0.25).collect();
        let cdf = |x: f64| 1.0 - (-x).exp();
        let obs = histogram(&samples, &edges);
        let mut exp = expected_counts(&edges, cdf, n);
        // The tail beyond the last edge becomes its own cell.
        exp.push(n as f64 * (1.0 - cdf(10.0)));
        let mut obs = obs;
        obs.push(samples.iter().filter(|&&x| x > 10.0).count() as f64);
        let r = chi2_test(&obs, &exp, 5.0);
        eprintln!("exponential chi2: p = {:.4}, pooled {}", r.p_value, r.cells_pooled);
        assert!(r.p_value > 0.01);
    }

    #[test]
    #[should_panic(expected = "strictly increasing")]
    fn unsorted_edges_panic() {
        histogram(&[0.5], &[0.0, 1.0, 1.0]);
    }
}
