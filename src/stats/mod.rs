//! Statistical test harness shared by every sampling test in Kiri.
//!
//! A renderer that claims to be *unbiased* must back that up with hypothesis
//! tests rather than eyeballed images. The design follows the spirit of
//! Mitsuba 3's `chi2.py`: draw many samples from the code under test, compare
//! them against an independently computed reference distribution, and turn the
//! discrepancy into a p-value. Many such tests run per suite, so
//! [`TestFamily`] applies a Šidák correction to keep the *family-wise* false
//! alarm rate fixed, and prints every p-value so a reviewer can see how close
//! each test came to failing.
//!
//! * [`ks_test`] — one-sample Kolmogorov–Smirnov for continuous 1-D samples.
//! * [`chi2_test`] — Pearson χ² on binned counts, with low-expectation pooling.
//! * [`z_test`] with [`MeanVar`] — checks a Monte Carlo estimator's mean.
//! * [`histogram()`] and [`expected_counts`] — turn samples and a CDF into the
//!   observed/expected vectors that [`chi2_test`] consumes.
//! * `sphere` (tests only) — χ² of direction samplers on a grid over the sphere, with expected
//!   counts integrated from the sampler's pdf; shared by the sampling, light and phase tests.

mod chi2;
mod family;
mod histogram;
mod ks;
mod mean_var;
#[cfg(test)]
pub(crate) mod sphere;
mod z;

pub use chi2::{Chi2Result, chi2_test};
pub use family::{TestFamily, sidak_alpha};
pub use histogram::{expected_counts, histogram};
pub use ks::{KsResult, kolmogorov_survival, ks_test};
pub use mean_var::MeanVar;
pub use z::z_test;
