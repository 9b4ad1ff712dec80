//! Two-sided z-test for Monte Carlo estimator means.

use statrs::function::erf::erfc;

/// Relative tolerance under which a zero-variance estimate counts as exact.
const EXACT_RELATIVE_TOLERANCE: f64 = 1e-12;

/// Two-sided p-value for the hypothesis that an estimator with sample mean
/// `mean` and standard error `std_error` has true mean `expected`.
///
/// By the CLT the mean of many independent estimates is normal, so
/// p = P(|Z| ≥ |mean − expected| / std_error) = erfc(|z| / √2); `erfc` keeps
/// precision far into the tail where 1 − Φ would round to zero.
///
/// A zero standard error arises for deterministic estimators (e.g. a
/// homogeneous medium where every path has the same weight). Then the
/// estimate is either exactly right — p = 1 if it matches within a relative
/// 1e-12 — or definitely wrong, p = 0. NaN inputs give a NaN p-value.
///
/// # Panics
/// If `std_error` is negative.
pub fn z_test(mean: f64, std_error: f64, expected: f64) -> f64 {
    assert!(std_error >= 0.0 || std_error.is_nan(), "z_test: negative standard error");
    let diff = (mean - expected).abs();
    if std_error == 0.0 {
        let scale = mean.abs().max(expected.abs());
        return if diff <= EXACT_RELATIVE_TOLERANCE * scale { 1.0 } else { 0.0 };
    }
    let z = diff / std_error;
    erfc(z / std::f64::consts::SQRT_2).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        assert!((z_test(0.0, 1.0, 0.0) - 1.0).abs() < 1e-15);
        assert!((z_test(1.959_963_985, 1.0, 0.0) - 0.05).abs() < 1e-9);
        assert!((z_test(-2.575_829_304, 1.0, 0.0) - 0.01).abs() < 1e-9);
        // Scale invariance: only the z-score matters.
        assert!((z_test(13.0, 2.0, 10.0) - z_test(1.5, 1.0, 0.0)).abs() < 1e-15);
    }

    #[test]
    fn far_tail_stays_positive() {
        let p = z_test(10.0, 1.0, 0.0);
        assert!(p > 0.0 && p < 1e-22, "p = {p}");
    }

    #[test]
    fn zero_std_error() {
        assert_eq!(z_test(1.0, 0.0, 1.0), 1.0);
        assert_eq!(z_test(1.0 + 1e-14, 0.0, 1.0), 1.0);
        assert_eq!(z_test(0.0, 0.0, 0.0), 1.0);
        assert_eq!(z_test(1.0 + 1e-9, 0.0, 1.0), 0.0);
        assert_eq!(z_test(1e-300, 0.0, 0.0), 0.0);
    }

    #[test]
    fn nan_propagates() {
        assert!(z_test(f64::NAN, 1.0, 0.0).is_nan());
        assert!(z_test(1.0, f64::NAN, 0.0).is_nan());
    }
}
