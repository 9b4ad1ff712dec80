//! One-sample Kolmogorov–Smirnov test.

/// Outcome of [`ks_test`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KsResult {
    /// The KS statistic D = sup |F_n(x) − F(x)|.
    pub statistic: f64,
    /// Probability of a discrepancy at least this large if the samples really
    /// follow the reference CDF.
    pub p_value: f64,
    /// Number of samples the statistic was computed from.
    pub n: usize,
}

/// Tests whether `samples` were drawn from the continuous distribution `cdf`.
///
/// KS needs no binning, so it is the sharpest tool for 1-D samplers (free-path
/// distances, inverted CDFs) whose CDF is known in closed form. The p-value
/// uses the asymptotic Kolmogorov distribution with Stephens' small-n
/// correction λ = (√n + 0.12 + 0.11/√n)·D, accurate enough for n ≳ 5.
///
/// The samples are sorted in place (the empirical CDF needs sorted order and
/// copying millions of samples would be wasteful).
///
/// # Panics
/// If `samples` is empty or contains NaN: both mean the caller's sampler is
/// broken, and a p-value would hide that.
pub fn ks_test(samples: &mut [f64], cdf: impl Fn(f64) -> f64) -> KsResult {
    assert!(!samples.is_empty(), "ks_test: no samples");
    assert!(samples.iter().all(|x| !x.is_nan()), "ks_test: samples contain NaN");
    samples.sort_unstable_by(f64::total_cmp);
    let statistic = ks_statistic(samples, cdf);
    let n = samples.len();
    let sqrt_n = (n as f64).sqrt();
    let lambda = (sqrt_n + 0.12 + 0.11 / sqrt_n) * statistic;
    KsResult { statistic, p_value: kolmogorov_survival(lambda), n }
}

/// Largest gap between the empirical CDF of sorted samples and `cdf`.
///
/// The empirical CDF jumps from i/n to (i+1)/n at the i-th sample, so both
/// sides of every jump must be compared.
fn ks_statistic(sorted: &[f64], cdf: impl Fn(f64) -> f64) -> f64 {
    let n = sorted.len() as f64;
    sorted
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = cdf(x);
            let below = f - i as f64 / n;
            let above = (i + 1) as f64 / n - f;
            below.max(above)
        })
        .fold(0.0, f64::max)
}

/// Survival function Q(λ) = P(K > λ) of the Kolmogorov distribution.
///
/// For λ ≥ 1 the alternating series Q = 2 Σ (−1)^{k−1} e^{−2k²λ²} converges in
/// a handful of terms. For small λ that series converges slowly and cancels
/// badly, so the Jacobi-theta dual form
/// K(λ) = √(2π)/λ · Σ e^{−(2k−1)²π²/(8λ²)} is used instead (Q = 1 − K).
/// The result is clamped to [0, 1].
pub fn kolmogorov_survival(lambda: f64) -> f64 {
    if lambda.is_nan() {
        return f64::NAN;
    }
    if lambda <= 0.0 {
        return 1.0;
    }
    let q = if lambda >= 1.0 { alternating_series(lambda) } else { 1.0 - theta_series(lambda) };
    q.clamp(0.0, 1.0)
}

/// 2 Σ_{k≥1} (−1)^{k−1} e^{−2k²λ²}; terms fall off super-exponentially.
fn alternating_series(lambda: f64) -> f64 {
    let mut sum = 0.0;
    let mut sign = 1.0;
    for k in 1..=100 {
        let k = f64::from(k);
        let term = (-2.0 * k * k * lambda * lambda).exp();
        sum += sign * term;
        if term < 1e-17 * sum.abs() {
            break;
        }
        sign = -sign;
    }
    2.0 * sum
}

/// √(2π)/λ Σ_{k≥1} e^{−(2k−1)²π²/(8λ²)}: the Kolmogorov CDF for small λ.
fn theta_series(lambda: f64) -> f64 {
    use std::f64::consts::PI;
    let c = -PI * PI / (8.0 * lambda * lambda);
    let mut sum = 0.0;
    for k in 1..=100 {
        let odd = f64::from(2 * k - 1);
        let term = (c * odd * odd).exp();
        sum += term;
        if term <= 1e-17 * sum {
            break;
        }
    }
    (2.0 * PI).sqrt() / lambda * sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    fn uniform_samples(seed: u64, n: usize) -> Vec<f64> {
        let mut rng = Pcg64::seed_from_u64(seed);
        (0..n).map(|_| rng.random::<f64>()).collect()
    }

    fn uniform_cdf(x: f64) -> f64 {
        x.clamp(0.0, 1.0)
    }

    #[test]
    fn kolmogorov_known_values() {
        assert!((kolmogorov_survival(1.0) - 0.269_999_67).abs() < 1e-8);
        assert!((kolmogorov_survival(1.36) - 0.0494).abs() < 1e-4);
        assert!((kolmogorov_survival(1.63) - 0.0098).abs() < 1e-4);
        assert_eq!(kolmogorov_survival(0.0), 1.0);
        assert!(kolmogorov_survival(10.0) < 1e-80);
    }

    #[test]
    fn kolmogorov_branches_agree() {
        // Both series are exact; at the switch point they must coincide.
        for lambda in [0.8, 1.0, 1.2] {
            let a = alternating_series(lambda);
            let b = 1.0 - theta_series(lambda);
            assert!((a - b).abs() < 1e-12, "λ={lambda}: {a} vs {b}");
        }
    }

    #[test]
    fn kolmogorov_is_monotone() {
        let qs: Vec<f64> = (0..300).map(|i| kolmogorov_survival(f64::from(i) * 0.01)).collect();
        assert!(qs.windows(2).all(|w| w[1] <= w[0]));
    }

    #[test]
    fn accepts_uniform_samples() {
        let mut s = uniform_samples(7, 100_000);
        let r = ks_test(&mut s, uniform_cdf);
        eprintln!("KS uniform: D = {:.3e}, p = {:.4}", r.statistic, r.p_value);
        assert_eq!(r.n, 100_000);
        assert!(r.p_value > 0.01, "p = {}", r.p_value);
    }

    #[test]
    fn rejects_shifted_samples() {
        let mut s: Vec<f64> = uniform_samples(7, 100_000).into_iter().map(|x| (x + 0.01).min(1.0)).collect();
        let r = ks_test(&mut s, uniform_cdf);
        eprintln!("KS shifted: D = {:.3e}, p = {:.3e}", r.statistic, r.p_value);
        assert!(r.p_value < 1e-6, "p = {}", r.p_value);
    }

    #[test]
    fn statistic_of_single_sample() {
        // One sample at the median: the ECDF jumps 0 → 1 where F = 0.5.
        let r = ks_test(&mut [0.5], uniform_cdf);
        assert!((r.statistic - 0.5).abs() < 1e-15);
    }

    #[test]
    fn sorts_in_place() {
        let mut s = [0.9, 0.1, 0.5];
        ks_test(&mut s, uniform_cdf);
        assert_eq!(s, [0.1, 0.5, 0.9]);
    }

    #[test]
    #[should_panic(expected = "NaN")]
    fn nan_panics() {
        ks_test(&mut [0.1, f64::NAN], uniform_cdf);
    }
}
