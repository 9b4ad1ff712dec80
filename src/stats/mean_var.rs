//! Online mean/variance accumulation.

/// Welford's numerically stable running mean and variance.
///
/// Summing x and x² separately loses all precision when the mean is large
/// relative to the spread, which is exactly the regime of a converging
/// Monte Carlo estimator. Welford's update avoids that, and [`MeanVar::merge`]
/// (Chan et al.) lets per-thread accumulators be combined after a parallel
/// run, e.g. `par_iter().fold(MeanVar::new, ..).reduce(MeanVar::new, ..)`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MeanVar {
    count: u64,
    mean: f64,
    /// Sum of squared deviations from the current mean.
    m2: f64,
}

impl MeanVar {
    /// An empty accumulator.
    pub const fn new() -> Self {
        Self { count: 0, mean: 0.0, m2: 0.0 }
    }

    /// Adds one observation.
    pub fn push(&mut self, x: f64) {
        self.count += 1;
        let delta = x - self.mean;
        self.mean += delta / self.count as f64;
        self.m2 += delta * (x - self.mean);
    }

    /// Folds `other` into `self`, as if all of its observations had been
    /// pushed here.
    pub fn merge(&mut self, other: &Self) {
        if other.count == 0 {
            return;
        }
        if self.count == 0 {
            *self = *other;
            return;
        }
        let (na, nb) = (self.count as f64, other.count as f64);
        let n = na + nb;
        let delta = other.mean - self.mean;
        self.mean += delta * nb / n;
        self.m2 += other.m2 + delta * delta * na * nb / n;
        self.count += other.count;
    }

    /// Number of observations.
    pub const fn count(&self) -> u64 {
        self.count
    }

    /// Sample mean; NaN when empty, so a missing estimate cannot pass a test.
    pub fn mean(&self) -> f64 {
        if self.count == 0 { f64::NAN } else { self.mean }
    }

    /// Unbiased sample variance (divides by n − 1); NaN with fewer than two
    /// observations, where no spread estimate exists.
    pub fn variance(&self) -> f64 {
        if self.count < 2 { f64::NAN } else { self.m2 / (self.count - 1) as f64 }
    }

    /// Standard error of the mean, √(variance / n): the `std_error` argument
    /// of [`super::z_test`].
    pub fn std_error(&self) -> f64 {
        (self.variance() / self.count as f64).sqrt()
    }
}

impl Extend<f64> for MeanVar {
    fn extend<I: IntoIterator<Item = f64>>(&mut self, iter: I) {
        iter.into_iter().for_each(|x| self.push(x));
    }
}

impl FromIterator<f64> for MeanVar {
    fn from_iter<I: IntoIterator<Item = f64>>(iter: I) -> Self {
        let mut acc = Self::new();
        acc.extend(iter);
        acc
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    fn data(n: usize) -> Vec<f64> {
        let mut rng = Pcg64::seed_from_u64(5);
        // Large offset: the case where naive Σx² would lose precision.
        (0..n).map(|_| 1e6 + rng.random::<f64>() * 3.0).collect()
    }

    fn two_pass(xs: &[f64]) -> (f64, f64) {
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, var)
    }

    fn assert_close(a: f64, b: f64, rel: f64) {
        assert!((a - b).abs() <= rel * b.abs(), "{a} vs {b}");
    }

    #[test]
    fn matches_two_pass() {
        let xs = data(10_000);
        let acc: MeanVar = xs.iter().copied().collect();
        let (mean, var) = two_pass(&xs);
        assert_eq!(acc.count(), 10_000);
        assert_close(acc.mean(), mean, 1e-14);
        assert_close(acc.variance(), var, 1e-9);
        assert_close(acc.std_error(), (var / 10_000.0).sqrt(), 1e-9);
    }

    #[test]
    fn merge_matches_sequential() {
        let xs = data(1_001);
        let whole: MeanVar = xs.iter().copied().collect();
        for split in [0, 1, 500, 1_000, 1_001] {
            let mut a: MeanVar = xs[..split].iter().copied().collect();
            let b: MeanVar = xs[split..].iter().copied().collect();
            a.merge(&b);
            assert_eq!(a.count(), whole.count());
            assert_close(a.mean(), whole.mean(), 1e-14);
            assert_close(a.variance(), whole.variance(), 1e-9);
        }
    }

    #[test]
    fn small_counts() {
        let mut acc = MeanVar::new();
        assert!(acc.mean().is_nan() && acc.variance().is_nan());
        acc.push(2.0);
        assert_eq!(acc.mean(), 2.0);
        assert!(acc.variance().is_nan() && acc.std_error().is_nan());
        acc.push(4.0);
        assert_eq!(acc.variance(), 2.0);
        assert_eq!(acc.std_error(), 1.0);
    }
}
