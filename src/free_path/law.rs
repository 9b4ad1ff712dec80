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

    /// Optical depth between two ages at constant τ: Λ(τ, `s_b`) − Λ(τ, `s_a`) for
    /// 0 ≤ `s_a` ≤ `s_b`, in f64. Laws override the difference with a form that does not
    /// cancel when s_a is large and the interval short.
    #[inline(always)]
    fn optical_depth_between(&self, tau: f64, s_a: f64, s_b: f64) -> f64 {
        self.optical_depth(tau, s_b) - self.optical_depth(tau, s_a)
    }

    /// The age s_b ≥ `s_a` at which the optical depth since `s_a` reaches `depth` ≥ 0 at constant
    /// τ > 0: the inverse of [`optical_depth_between`](Self::optical_depth_between) in its second
    /// age. With `depth` a standard exponential variate this samples the next arrival of the
    /// Poisson process of rate σ(τ, s) (the tentative collisions of an age-exact majorant).
    /// In f64; +∞ when the depth is never reached (σ → 0 as s → ∞ under `davis`, say).
    fn sample_age(&self, tau: f64, s_a: f64, depth: f64) -> f64;

    /// Λ⁻¹: the age s with Λ(τ, s) = `depth`, for τ > 0.
    #[inline(always)]
    fn invert_optical_depth(&self, tau: f64, depth: f64) -> f64 {
        self.sample_age(tau, 0.0, depth)
    }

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

    /// inf of σ(`tau_min`, s) over s ∈ [`s_near`, `s_far`]: a lower bound on σ over a segment
    /// whose τ is at least `tau_min` (every law is non-decreasing in τ), evaluated once, at the
    /// end the law's monotonicity in s says. Unlike [`bound`](Self::bound) it carries no guard:
    /// residual ratio tracking, its user, stays unbiased with any control.
    #[inline(always)]
    fn lower(&self, tau_min: f32, s_near: f32, s_far: f32) -> f32 {
        let s = match Self::MONOTONICITY {
            Monotonicity::Constant | Monotonicity::Increasing => s_near,
            Monotonicity::Decreasing => s_far,
        };
        self.sigma(tau_min, s)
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

    /// Optical depth between two ages, dispatched.
    pub fn optical_depth_between(self, tau: f64, s_a: f64, s_b: f64) -> f64 {
        dispatch_law!(self, l => l.optical_depth_between(tau, s_a, s_b))
    }

    /// The age at which the optical depth since `s_a` reaches `depth`, dispatched.
    pub fn sample_age(self, tau: f64, s_a: f64, depth: f64) -> f64 {
        dispatch_law!(self, l => l.sample_age(tau, s_a, depth))
    }

    /// Λ⁻¹, dispatched.
    pub fn invert_optical_depth(self, tau: f64, depth: f64) -> f64 {
        dispatch_law!(self, l => l.invert_optical_depth(tau, depth))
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
    #[inline(always)]
    fn optical_depth_between(&self, tau: f64, s_a: f64, s_b: f64) -> f64 {
        tau * (s_b - s_a)
    }
    #[inline(always)]
    fn sample_age(&self, tau: f64, s_a: f64, depth: f64) -> f64 {
        s_a + depth / tau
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
        // τ · x/(x + 1) with x = τs: never τ²s, which overflows f32 from τ ≈ 2·10¹⁹ (a valid
        // opaque voxel); x = ∞ is held at f32::MAX, where x/(x + 1) rounds to 1.
        let ts = (tau * s).min(f32::MAX);
        tau * (ts / (ts + 1.0))
    }
    fn optical_depth(&self, tau: f64, s: f64) -> f64 {
        // Λ = τ s − ln(1 + τ s), without the cancellation where Λ ≈ (τ s)²/2.
        x_minus_ln_1p(tau * s)
    }
    #[inline(always)]
    fn optical_depth_between(&self, tau: f64, s_a: f64, s_b: f64) -> f64 {
        // Λ(s_b) − Λ(s_a) = z − ln(1 + z/c), z = τ (s_b − s_a), c = 1 + τ s_a.
        let cm1 = tau * s_a;
        depth_of_shifted_log(tau * (s_b - s_a), 1.0 + cm1, cm1)
    }
    #[inline(always)]
    fn sample_age(&self, tau: f64, s_a: f64, depth: f64) -> f64 {
        // z − ln(1 + z/c) = depth has no elementary inverse (it is a Lambert W₋₁ problem).
        let cm1 = tau * s_a;
        s_a + solve_shifted_log(depth, 1.0 + cm1, cm1) / tau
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
        // As gamma2's: the ratio first, so that no product exceeds τ.
        let ts = (tau * s).min(f32::MAX);
        tau * ((1.0 + ts) / (2.0 + ts))
    }
    fn optical_depth(&self, tau: f64, s: f64) -> f64 {
        // Λ_u = −ln T_u = τ s − ln(1 + τ s / 2).
        let ts = tau * s;
        ts - (0.5 * ts).ln_1p()
    }
    #[inline(always)]
    fn optical_depth_between(&self, tau: f64, s_a: f64, s_b: f64) -> f64 {
        // Λ_u(s_b) − Λ_u(s_a) = z − ln(1 + z/c), z = τ (s_b − s_a), c = 2 + τ s_a.
        let cm1 = 1.0 + tau * s_a;
        depth_of_shifted_log(tau * (s_b - s_a), 1.0 + cm1, cm1)
    }
    #[inline(always)]
    fn sample_age(&self, tau: f64, s_a: f64, depth: f64) -> f64 {
        let cm1 = 1.0 + tau * s_a;
        s_a + solve_shifted_log(depth, 1.0 + cm1, cm1) / tau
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
        // τ/(1 + τs/a) as 1/(1/τ + s/a): finite for any τ (→ a/s as τ → ∞, where τs/a would
        // overflow and the direct form give 0), and 0 at τ = 0.
        1.0 / (1.0 / tau + s * self.inv_a)
    }
    fn optical_depth(&self, tau: f64, s: f64) -> f64 {
        let a = self.a as f64;
        a * (tau * s / a).ln_1p()
    }
    #[inline(always)]
    fn optical_depth_between(&self, tau: f64, s_a: f64, s_b: f64) -> f64 {
        // a ln((a + τ s_b)/(a + τ s_a)), written so a short interval at a large age keeps its digits.
        let a = self.a as f64;
        a * (tau * (s_b - s_a) / (a + tau * s_a)).ln_1p()
    }
    #[inline(always)]
    fn sample_age(&self, tau: f64, s_a: f64, depth: f64) -> f64 {
        // Closed form: s_b − s_a = ((a + τ s_a)/τ) (e^{depth/a} − 1).
        let a = self.a as f64;
        s_a + (a + tau * s_a) / tau * (depth / a).exp_m1()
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
        // As davis's, finite for any τ.
        self.a_minus_1_over_a / (1.0 / tau + s * self.inv_a)
    }
    fn optical_depth(&self, tau: f64, s: f64) -> f64 {
        let a = self.a as f64;
        (a - 1.0) * (tau * s / a).ln_1p()
    }
    #[inline(always)]
    fn optical_depth_between(&self, tau: f64, s_a: f64, s_b: f64) -> f64 {
        let a = self.a as f64;
        (a - 1.0) * (tau * (s_b - s_a) / (a + tau * s_a)).ln_1p()
    }
    #[inline(always)]
    fn sample_age(&self, tau: f64, s_a: f64, depth: f64) -> f64 {
        // Closed form: s_b − s_a = ((a + τ s_a)/τ) (e^{depth/(a−1)} − 1).
        let a = self.a as f64;
        s_a + (a + tau * s_a) / tau * (depth / (a - 1.0)).exp_m1()
    }
    fn sigma_sup(&self, tau: f32) -> f32 {
        tau * self.a_minus_1_over_a
    }
}

/// φ(x) = x − ln(1 + x) for x ≥ 0, accurate to a few ulp: for small x the difference cancels
/// (φ ≈ x²/2), so there its Taylor series is summed instead.
#[inline(always)]
fn x_minus_ln_1p(x: f64) -> f64 {
    if x < 0.01 {
        // Σ_{k≥2} (−1)^k x^k / k; the first omitted term is below 2·10⁻¹⁶ φ(x) for x < 0.01.
        let mut sum = 0.0;
        for k in (2..=10).rev() {
            sum = x * (1.0 / k as f64 - sum);
        }
        x * sum
    } else {
        x - x.ln_1p()
    }
}

/// g(z) = z − ln(1 + z/c) for z ≥ 0 and c ≥ 1 (`cm1` = c − 1, passed exactly rather than
/// recomputed by a subtraction): the optical depth of both `gamma2` laws over an age interval
/// (c = 1 + τ s_a for the scattered law, c = 2 + τ s_a for the first flight). Written as
/// z (c − 1)/c + φ(z/c), a sum of two non-negative terms, so nothing cancels.
#[inline(always)]
fn depth_of_shifted_log(z: f64, c: f64, cm1: f64) -> f64 {
    z * cm1 / c + x_minus_ln_1p(z / c)
}

/// The z ≥ 0 with g(z) = z − ln(1 + z/c) = `y` (see [`depth_of_shifted_log`]), by safeguarded
/// Halley iteration. g is increasing and convex with g(0) = 0, g' = (c − 1 + z)/(c + z) and
/// g'' = 1/(c + z)² (neither needs another logarithm). The start is the smallest of three upper
/// bounds on the root:
/// - g(z) ≥ z (c − 1)/c (since ln(1 + w) ≤ w), so z ≤ y c/(c − 1);
/// - g(z) ≥ z − ln(1 + z) ≥ z²/(2(1 + z)), so z ≤ y + √(y² + 2y) (tight as y → 0);
/// - the root is a fixed point of z = y + ln(1 + z/c), so z ≤ y + ln(1 + z_hi/c) for any upper
///   bound z_hi (tight as y → ∞).
///
/// Halley converges cubically from there (two to four steps for depths of order one). The
/// bracket [lo, hi] is kept from the signs of g − y, and a step that leaves it is replaced by
/// bisection. It stops once a step is below 10⁻⁹ z: the step just taken then leaves an error of
/// order (10⁻⁹)³ relative, far below f64's own rounding (~10⁻¹⁶), itself far below the f32 the
/// renderer stores positions in.
fn solve_shifted_log(y: f64, c: f64, cm1: f64) -> f64 {
    // Zero depth (and NaN, which compares false) stays at the start.
    if y.is_nan() || y <= 0.0 {
        return 0.0;
    }
    if y == f64::INFINITY {
        return f64::INFINITY;
    }
    let mut hi = y + (y * (y + 2.0)).sqrt();
    if cm1 > 0.0 {
        hi = hi.min(y * c / cm1);
    }
    hi = hi.min(y + (hi / c).ln_1p());
    let mut lo = 0.0f64;
    let mut z = hi;
    for _ in 0..100 {
        let f = depth_of_shifted_log(z, c, cm1) - y;
        if f == 0.0 {
            return z;
        }
        if f > 0.0 {
            hi = z;
        } else {
            lo = z;
        }
        let inv = 1.0 / (c + z);
        let d1 = (cm1 + z) * inv;
        let d2 = inv * inv;
        let mut next = z - 2.0 * f * d1 / (2.0 * d1 * d1 - f * d2);
        if next <= lo || next >= hi || next.is_nan() {
            next = 0.5 * (lo + hi);
        }
        if (next - z).abs() <= 1e-9 * z {
            return next;
        }
        z = next;
    }
    z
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

    #[test]
    fn lower_is_the_least_sigma_over_the_ages() {
        for law in LAWS {
            crate::dispatch_law!(law, l => {
                for &tau in &[0.0f32, 0.5, 3.0, 30.0] {
                    for (a, b) in [(0.0f32, 0.1f32), (0.1, 2.0), (1.5, 1.5), (0.0, 50.0)] {
                        let lower = l.lower(tau, a, b);
                        let least = (0..=100)
                            .map(|i| l.sigma(tau, a + (b - a) * i as f32 / 100.0))
                            .fold(f32::INFINITY, f32::min);
                        assert_eq!(lower, least, "{} tau {tau} ages {a}..{b}", law.name());
                    }
                }
            })
        }
    }

    /// Log-spaced values from `lo` to `hi`, `n` of them.
    fn log_space(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        (0..n).map(move |i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
    }

    /// The ages the inversion tests sweep: 0, and log-spaced from 10⁻⁶ to 10³.
    fn ages() -> impl Iterator<Item = f64> {
        std::iter::once(0.0).chain(log_space(1e-6, 1e3, 19))
    }

    /// Λ⁻¹(Λ(s)) = s, and the age sampled from s_a with the depth between s_a and s_b is s_b,
    /// over τ ∈ [10⁻³, 10³] and ages in [0, 10³] (τ s from 0 to 10⁶), to ~10⁻¹² relative.
    #[test]
    fn sample_age_inverts_the_optical_depth() {
        let mut worst = 0.0f64;
        for law in LAWS {
            for tau in log_space(1e-3, 1e3, 13) {
                for s in ages() {
                    let back = law.invert_optical_depth(tau, law.optical_depth(tau, s));
                    let err = (back - s).abs() / s.max(f64::MIN_POSITIVE);
                    assert!(back == s || err < 1e-11, "{}: τ={tau} s={s}: Λ⁻¹(Λ(s))={back}", law.name());
                    worst = worst.max(if back == s { 0.0 } else { err });
                    for ds in log_space(1e-6, 1e3, 10) {
                        let s_b = s + ds;
                        let depth = law.optical_depth_between(tau, s, s_b);
                        assert!(depth > 0.0, "{}: τ={tau} [{s}, {s_b}]: depth {depth}", law.name());
                        let got = law.sample_age(tau, s, depth);
                        // Relative to the interval: the sampled point must land at its place in it.
                        let err = (got - s_b).abs() / ds;
                        assert!(
                            err < 1e-9,
                            "{}: τ={tau} s_a={s} s_b={s_b}: sampled {got} (err {err:e})",
                            law.name()
                        );
                        worst = worst.max(err);
                    }
                }
            }
        }
        eprintln!("worst relative round-trip error: {worst:e}");
    }

    /// Λ' = σ: the depth over a short interval divided by its length (midpoint rule, error
    /// O(h²)) is σ at the midpoint, over τ ∈ [10⁻³, 10³] and s ∈ [0, 10³] — which also checks
    /// `optical_depth_between` against σ directly, not only against `optical_depth`.
    #[test]
    fn optical_depth_between_differentiates_to_sigma() {
        for law in LAWS {
            for tau in log_space(1e-3, 1e3, 13) {
                for s in ages() {
                    // h well below the scale on which σ changes (1/τ, or s itself): near s = 0
                    // the midpoint rule errs by τh/6 relative to σ ≈ τ²s, so h ≪ 1/τ.
                    let h = 1e-6 * (s + 1.0 / tau);
                    let numeric = law.optical_depth_between(tau, s, s + h) / h;
                    let exact = law.sigma(tau as f32, (s + 0.5 * h) as f32) as f64;
                    assert!(
                        (numeric - exact).abs() <= 1e-5 * exact + 1e-30,
                        "{}: τ={tau} s={s}: ΔΛ/h={numeric} σ={exact}",
                        law.name()
                    );
                }
            }
        }
    }

    /// The stable interval forms agree with the difference of the closed forms where that
    /// difference does not cancel.
    #[test]
    fn optical_depth_between_is_the_difference_of_optical_depths() {
        for law in LAWS {
            for tau in [0.01, 0.7, 3.0, 50.0] {
                for (s_a, s_b) in [(0.0, 0.5), (0.2, 1.0), (1.0, 9.0), (0.0, 100.0)] {
                    let diff = law.optical_depth(tau, s_b) - law.optical_depth(tau, s_a);
                    let between = law.optical_depth_between(tau, s_a, s_b);
                    assert!((diff - between).abs() <= 1e-12 * diff.abs().max(1e-300), "{}", law.name());
                }
            }
        }
    }

    /// The closed forms of Λ named in the README, written out independently.
    #[test]
    fn optical_depths_have_their_closed_forms() {
        let (tau, s, a) = (1.3f64, 0.8f64, 2.5f64);
        let ts = tau * s;
        let expected = [
            ts,
            ts - (1.0 + ts).ln(),
            ts - (1.0 + ts / 2.0).ln(),
            a * (1.0 + ts / a).ln(),
            (a - 1.0) * (1.0 + ts / a).ln(),
        ];
        for (law, e) in LAWS.into_iter().zip(expected) {
            assert!((law.optical_depth(tau, s) - e).abs() < 1e-14, "{}", law.name());
        }
    }

    /// The Newton solver for z − ln(1 + z/c) = y at its extremes: the start just after a
    /// scattering (c = 1, where g'(0) = 0), tiny and huge depths, and large c.
    #[test]
    fn shifted_log_solver_converges_everywhere() {
        for (c, cm1) in [(1.0, 0.0), (2.0, 1.0), (1.0 + 1e-9, 1e-9), (1e6, 1e6 - 1.0)] {
            for y in log_space(1e-30, 1e8, 39) {
                let z = solve_shifted_log(y, c, cm1);
                let back = depth_of_shifted_log(z, c, cm1);
                assert!((back - y).abs() <= 1e-13 * y, "c={c} y={y}: z={z} g(z)={back}");
            }
            assert_eq!(solve_shifted_log(0.0, c, cm1), 0.0);
            assert_eq!(solve_shifted_log(f64::INFINITY, c, cm1), f64::INFINITY);
        }
    }
}
