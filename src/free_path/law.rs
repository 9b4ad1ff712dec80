//! Extinction laws σ(τ, s) and their closed-form optical depths.
//!
//! Every law here is non-decreasing in τ and monotone in s, which is what lets a majorant
//! built from a per-region bound on τ bound σ too (seed paper, Eqs. (21)–(23)).

/// How a law's extinction changes with the age `s` at fixed τ: decides where on a segment
/// an s-dependent bound is attained (far end when increasing, near end when decreasing).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Monotonicity {
    /// σ does not depend on s (the exponential medium).
    Constant,
    /// σ grows with s (negatively correlated particles, e.g. `gamma2`).
    Increasing,
    /// σ shrinks with s (positively correlated, clustered particles, e.g. `davis`).
    Decreasing,
}

/// Relative guard added to every bound so that float rounding in the evaluation of σ at a
/// sample point (interpolation weights, `s₀ + t`) can never push σ above its bound. It is
/// 2⁻²⁰ ≈ 1e-6: a rounding guard, not a loose pad — it costs about one null collision per
/// million tentative ones.
pub const ROUNDING_GUARD: f32 = 1.0 + 1.0 / 1_048_576.0;

/// One extinction law σ(τ, s): a concrete type per law so the trackers' hot loops are
/// monomorphized and do not dispatch per collision.
pub trait ExtinctionLaw: Copy + Send + Sync {
    /// How σ changes with s.
    const MONOTONICITY: Monotonicity;

    /// The enum value naming this law (for tables keyed by law, and for reports).
    fn as_law(&self) -> Law;

    /// Extinction σ(τ, s) in 1/length, for τ ≥ 0 and s ≥ 0.
    fn sigma(&self, tau: f32, s: f32) -> f32;

    /// Optical depth Λ(τ, s) = ∫₀ˢ σ(τ, u) du, in f64: the reference that tests and analytic
    /// transmittances integrate against. The survival of a flight that starts at age s₀ at
    /// constant τ is exp(−(Λ(τ, s₀ + t) − Λ(τ, s₀))).
    fn optical_depth(&self, tau: f64, s: f64) -> f64;

    /// sup over all s ≥ 0 of σ(τ, s): the age-free bound used by `global` and `grid-a`.
    fn sigma_sup(&self, tau: f32) -> f32;

    /// sup of σ(τ', s) over τ' ≤ `tau_max` and s ∈ [`s_near`, `s_far`], with the rounding
    /// guard applied: the bound of an s-dependent majorant on one segment.
    #[inline(always)]
    fn bound(&self, tau_max: f32, s_near: f32, s_far: f32) -> f32 {
        let s = match Self::MONOTONICITY {
            Monotonicity::Constant | Monotonicity::Decreasing => s_near,
            Monotonicity::Increasing => s_far,
        };
        self.sigma(tau_max, s) * ROUNDING_GUARD
    }
}

/// The closed set of laws, for storage and dispatch (see [`dispatch_law!`](crate::dispatch_law)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// σ = τ.
    Exponential,
    /// σ = τ² s / (τ s + 1), Eq. (19).
    Gamma2,
    /// First-flight (uncorrelated start) extinction of `gamma2`: σ_u = τ (1 + τ s) / (2 + τ s).
    Gamma2Reciprocal,
    /// σ = τ / (1 + τ s / a).
    Davis(f32),
    /// First-flight extinction of `davis`: σ_u = τ (a − 1) / (a + τ s), for a > 1.
    DavisReciprocal(f32),
}

/// Runs `$body` with `$l` bound to the concrete law type of `$law` (a [`Law`]): the single
/// dispatch point that turns the enum into a monomorphized call.
#[macro_export]
macro_rules! dispatch_law {
    ($law:expr, $l:ident => $body:expr) => {
        match $law {
            $crate::free_path::Law::Exponential => {
                let $l = $crate::free_path::Exponential;
                $body
            }
            $crate::free_path::Law::Gamma2 => {
                let $l = $crate::free_path::Gamma2;
                $body
            }
            $crate::free_path::Law::Gamma2Reciprocal => {
                let $l = $crate::free_path::Gamma2Reciprocal;
                $body
            }
            $crate::free_path::Law::Davis(a) => {
                let $l = $crate::free_path::Davis::new(a);
                $body
            }
            $crate::free_path::Law::DavisReciprocal(a) => {
                let $l = $crate::free_path::DavisReciprocal::new(a);
                $body
            }
        }
    };
}

impl Law {
    /// Extinction σ(τ, s), dispatched (convenient off the hot path).
    pub fn sigma(self, tau: f32, s: f32) -> f32 {
        dispatch_law!(self, l => l.sigma(tau, s))
    }

    /// Optical depth Λ(τ, s), dispatched.
    pub fn optical_depth(self, tau: f64, s: f64) -> f64 {
        dispatch_law!(self, l => l.optical_depth(tau, s))
    }

    /// sup over s of σ(τ, s), dispatched.
    pub fn sigma_sup(self, tau: f32) -> f32 {
        dispatch_law!(self, l => l.sigma_sup(tau))
    }

    /// Monotonicity in s, dispatched.
    pub fn monotonicity(self) -> Monotonicity {
        fn m<L: ExtinctionLaw>(_: L) -> Monotonicity {
            L::MONOTONICITY
        }
        dispatch_law!(self, l => m(l))
    }

    /// Short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Law::Exponential => "exponential",
            Law::Gamma2 => "gamma2",
            Law::Gamma2Reciprocal => "gamma2-reciprocal",
            Law::Davis(_) => "davis",
            Law::DavisReciprocal(_) => "davis-reciprocal",
        }
    }
}

/// Classic exponential medium: σ = τ, independent of s.
#[derive(Clone, Copy, Debug, Default)]
pub struct Exponential;

impl ExtinctionLaw for Exponential {
    const MONOTONICITY: Monotonicity = Monotonicity::Constant;
    fn as_law(&self) -> Law {
        Law::Exponential
    }
    #[inline(always)]
    fn sigma(&self, tau: f32, _s: f32) -> f32 {
        tau
    }
    fn optical_depth(&self, tau: f64, s: f64) -> f64 {
        tau * s
    }
    fn sigma_sup(&self, tau: f32) -> f32 {
        tau
    }
}

/// The seed paper's model, Eq. (19): σ = τ² s / (τ s + 1) ≤ τ (Eq. (20)).
/// At constant τ the survival is (1 + τ s) e^{−τ s}, the Gamma(2, τ) law: mean free path 2/τ.
#[derive(Clone, Copy, Debug, Default)]
pub struct Gamma2;

impl ExtinctionLaw for Gamma2 {
    const MONOTONICITY: Monotonicity = Monotonicity::Increasing;
    fn as_law(&self) -> Law {
        Law::Gamma2
    }
    #[inline(always)]
    fn sigma(&self, tau: f32, s: f32) -> f32 {
        let ts = tau * s;
        tau * ts / (ts + 1.0)
    }
    fn optical_depth(&self, tau: f64, s: f64) -> f64 {
        // Λ = τ s − ln(1 + τ s); ln_1p keeps it accurate for small τ s, where Λ ≈ (τ s)²/2.
        let ts = tau * s;
        ts - ts.ln_1p()
    }
    fn sigma_sup(&self, tau: f32) -> f32 {
        tau
    }
}

/// First flight of [`Gamma2`] from a point uncorrelated with the particles (Bitterli et al.
/// 2018): T_u(s) = (1/μ) ∫ₛ^∞ T = (1 + τ s / 2) e^{−τ s}, so σ_u = τ (1 + τ s) / (2 + τ s),
/// which starts at τ/2 and rises to τ.
#[derive(Clone, Copy, Debug, Default)]
pub struct Gamma2Reciprocal;

impl ExtinctionLaw for Gamma2Reciprocal {
    const MONOTONICITY: Monotonicity = Monotonicity::Increasing;
    fn as_law(&self) -> Law {
        Law::Gamma2Reciprocal
    }
    #[inline(always)]
    fn sigma(&self, tau: f32, s: f32) -> f32 {
        let ts = tau * s;
        tau * (1.0 + ts) / (2.0 + ts)
    }
    fn optical_depth(&self, tau: f64, s: f64) -> f64 {
        let ts = tau * s;
        ts - (0.5 * ts).ln_1p()
    }
    fn sigma_sup(&self, tau: f32) -> f32 {
        tau
    }
}

/// A positively correlated (clustered) family: σ = τ / (1 + τ s / a), a > 0, with constant-τ
/// survival (1 + τ s / a)^{−a}. It decreases in s, exercising the other direction of every
/// s-dependent bound. As a → ∞ it tends to the exponential medium.
#[derive(Clone, Copy, Debug)]
pub struct Davis {
    a: f32,
    inv_a: f32,
}

impl Davis {
    /// The law with shape `a` (> 0; validated by [`FreePathModel::validate`](super::FreePathModel::validate)).
    pub fn new(a: f32) -> Self {
        Self { a, inv_a: 1.0 / a }
    }
}

impl ExtinctionLaw for Davis {
    const MONOTONICITY: Monotonicity = Monotonicity::Decreasing;
    fn as_law(&self) -> Law {
        Law::Davis(self.a)
    }
    #[inline(always)]
    fn sigma(&self, tau: f32, s: f32) -> f32 {
        tau / (1.0 + tau * s * self.inv_a)
    }
    fn optical_depth(&self, tau: f64, s: f64) -> f64 {
        let a = self.a as f64;
        a * (tau * s / a).ln_1p()
    }
    fn sigma_sup(&self, tau: f32) -> f32 {
        tau
    }
}

/// First flight of [`Davis`] from an uncorrelated point. With μ = a / (τ (a − 1)) (finite only
/// for a > 1), T_u(s) = (1/μ) ∫ₛ^∞ (1 + τ t / a)^{−a} dt = (1 + τ s / a)^{1−a}, hence
/// σ_u = −d ln T_u / ds = τ (a − 1) / (a + τ s): again decreasing in s, at most τ (a − 1) / a.
#[derive(Clone, Copy, Debug)]
pub struct DavisReciprocal {
    a: f32,
    inv_a: f32,
    a_minus_1_over_a: f32,
}

impl DavisReciprocal {
    /// The law with shape `a` (> 1).
    pub fn new(a: f32) -> Self {
        Self { a, inv_a: 1.0 / a, a_minus_1_over_a: (a - 1.0) / a }
    }
}

impl ExtinctionLaw for DavisReciprocal {
    const MONOTONICITY: Monotonicity = Monotonicity::Decreasing;
    fn as_law(&self) -> Law {
        Law::DavisReciprocal(self.a)
    }
    #[inline(always)]
    fn sigma(&self, tau: f32, s: f32) -> f32 {
        tau * self.a_minus_1_over_a / (1.0 + tau * s * self.inv_a)
    }
    fn optical_depth(&self, tau: f64, s: f64) -> f64 {
        let a = self.a as f64;
        (a - 1.0) * (tau * s / a).ln_1p()
    }
    fn sigma_sup(&self, tau: f32) -> f32 {
        tau * self.a_minus_1_over_a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAWS: [Law; 5] =
        [Law::Exponential, Law::Gamma2, Law::Gamma2Reciprocal, Law::Davis(2.5), Law::DavisReciprocal(2.5)];

    /// σ must be the derivative of Λ: checked by central differences at many (τ, s).
    #[test]
    fn optical_depth_is_the_integral_of_sigma() {
        for law in LAWS {
            for &tau in &[0.0, 0.3, 1.0, 7.0, 40.0] {
                for &s in &[0.01, 0.2, 1.0, 3.0] {
                    let h = 1e-5;
                    let numeric = (law.optical_depth(tau, s + h) - law.optical_depth(tau, s - h)) / (2.0 * h);
                    let exact = law.sigma(tau as f32, s as f32) as f64;
                    assert!(
                        (numeric - exact).abs() <= 1e-4 * (1.0 + exact),
                        "{}: τ={tau} s={s}: dΛ/ds={numeric} σ={exact}",
                        law.name()
                    );
                }
                assert_eq!(law.optical_depth(tau, 0.0), 0.0);
            }
        }
    }

    /// The reciprocal laws must be the mean-free-path-weighted survivals of their models:
    /// T_u(s) = (1/μ) ∫ₛ^∞ T(t) dt, checked by quadrature.
    #[test]
    fn reciprocal_laws_are_mfp_weighted_survivals() {
        let tau = 1.7f64;
        for (model, first) in
            [(Law::Gamma2, Law::Gamma2Reciprocal), (Law::Davis(3.0), Law::DavisReciprocal(3.0))]
        {
            let t = |s: f64| (-model.optical_depth(tau, s)).exp();
            // Substitution t = s + x/(1−x) maps [s, ∞) to [0, 1); midpoint rule, fine grid.
            let tail = |s: f64| {
                let n = 200_000;
                (0..n)
                    .map(|i| {
                        let x = (i as f64 + 0.5) / n as f64;
                        t(s + x / (1.0 - x)) / ((1.0 - x) * (1.0 - x)) / n as f64
                    })
                    .sum::<f64>()
            };
            let mu = tail(0.0);
            for &s in &[0.0, 0.3, 1.0, 2.5] {
                let expected = tail(s) / mu;
                let got = (-first.optical_depth(tau, s)).exp();
                assert!((expected - got).abs() < 1e-4, "{}: s={s}: {expected} vs {got}", first.name());
            }
        }
    }

    #[test]
    fn monotone_and_bounded_by_sup() {
        for law in LAWS {
            for &tau in &[0.0f32, 0.5, 3.0, 30.0] {
                let mut prev = law.sigma(tau, 0.0);
                for i in 1..200 {
                    let s = i as f32 * 0.05;
                    let sigma = law.sigma(tau, s);
                    assert!(sigma <= law.sigma_sup(tau) * ROUNDING_GUARD);
                    match law.monotonicity() {
                        Monotonicity::Constant => assert_eq!(sigma, prev),
                        Monotonicity::Increasing => assert!(sigma >= prev),
                        Monotonicity::Decreasing => assert!(sigma <= prev),
                    }
                    prev = sigma;
                }
            }
        }
    }
}
