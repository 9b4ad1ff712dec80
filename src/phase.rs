//! Phase functions: the angular distribution of light scattered in the medium.
//!
//! **Convention** (pbrt-v4's, `mmp/pbrt-v4: src/pbrt/media.h`): both directions point *away*
//! from the scattering point. `wo` points towards where the light goes after scattering (back
//! along the path, towards the camera); `wi` points towards where the light comes from (the
//! next vertex of the path, or the sky — the same `wi` as [`crate::light`]). Light travelling
//! in direction −wi is scattered into direction wo, so *not deflecting* means `wi = −wo`, and
//! the phase function is written in terms of `cos θ = wo · wi`, which is −1 for light that goes
//! straight on.
//!
//! Values are per steradian: ∫ p(wo, wi) dωᵢ = 1 over the sphere. Both phase functions here are
//! sampled perfectly (the pdf *is* the value), so a path's weight `value / pdf` is exactly 1.
//!
//! | variant | parameter | meaning |
//! |---------|-----------|---------|
//! | `isotropic` | — | p = 1/(4π) |
//! | `hg` (Henyey–Greenstein) | `g` ∈ (−1, 1) | mean cosine of the deflection; g > 0 forward, g < 0 back |

use crate::sampling::{direction_about_axis, invert_direction_about_axis};
use glam::Vec3;
use std::f32::consts::PI;

/// 1/(4π): the isotropic phase function, per steradian.
const INV_4PI: f32 = 1.0 / (4.0 * PI);

/// One sampled incident direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseSample {
    /// Unit direction towards where the light comes from.
    pub wi: Vec3,
    /// p(wo, wi), per steradian; equals [`PhaseFunction::eval`]`(wo, wi)`.
    pub value: f32,
    /// Density of `wi` per steradian; equals [`PhaseFunction::pdf`]`(wo, wi)` and `value`.
    pub pdf: f32,
}

/// A phase function is invalid.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PhaseError {
    /// g out of range.
    #[error(
        "Henyey–Greenstein asymmetry g must be a finite number strictly between −1 and 1 \
         (g > 0 scatters forward), got {0}"
    )]
    InvalidG(f32),
}

/// The closed set of phase functions, as scene files write them (`[medium.phase] type = "hg"`,
/// `g = 0.6`).
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum PhaseFunction {
    /// Scatters equally in all directions: p = 1/(4π).
    #[default]
    Isotropic,
    /// Henyey–Greenstein with asymmetry `g` = the mean of cos(deflection angle), in (−1, 1).
    /// p(cos θ) = (1 − g²) / (4π (1 + g² + 2g cos θ)^{3/2}) with cos θ = wo · wi (pbrt-v4's
    /// form with its sign convention: g > 0 peaks at wi = −wo, forward scattering).
    #[serde(rename = "hg")]
    HenyeyGreenstein {
        /// Asymmetry parameter, in (−1, 1).
        g: f32,
    },
}

impl PhaseFunction {
    /// Checks the parameters: g must be finite and in (−1, 1) (at ±1 the function is a delta).
    pub fn validate(&self) -> Result<(), PhaseError> {
        match *self {
            PhaseFunction::Isotropic => Ok(()),
            PhaseFunction::HenyeyGreenstein { g } if g.is_finite() && g > -1.0 && g < 1.0 => Ok(()),
            PhaseFunction::HenyeyGreenstein { g } => Err(PhaseError::InvalidG(g)),
        }
    }

    /// The asymmetry g (0 for isotropic).
    #[inline]
    pub fn g(&self) -> f32 {
        match *self {
            PhaseFunction::Isotropic => 0.0,
            PhaseFunction::HenyeyGreenstein { g } => g,
        }
    }

    /// p(wo, wi) per steradian, for unit `wo` and `wi` (see the module docs for directions).
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> f32 {
        match *self {
            PhaseFunction::Isotropic => INV_4PI,
            PhaseFunction::HenyeyGreenstein { g } => henyey_greenstein(wo.dot(wi), g),
        }
    }

    /// Density per steradian with which [`sample`](Self::sample) returns `wi`; equal to
    /// [`eval`](Self::eval).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.eval(wo, wi)
    }

    /// Samples `wi` with density exactly p(wo, ·) from `u ∈ [0, 1)²`: `u[0]` sets cos θ by
    /// inverting the CDF, `u[1]` the azimuth φ = 2πu₁ about `wo`
    /// ([`direction_about_axis`]). The mapping is continuous in
    /// g (cos θ = 2u₀ − 1 at g = 0), and invertible by [`invert`](Self::invert).
    #[inline]
    pub fn sample(&self, wo: Vec3, u: [f32; 2]) -> PhaseSample {
        let cos_theta = sample_cos_theta(self.g(), u[0]);
        let wi = direction_about_axis(wo, cos_theta, u[1]);
        // Evaluate at the final wi so that value and pdf equal eval/pdf bit for bit.
        let value = self.eval(wo, wi);
        PhaseSample { wi, value, pdf: value }
    }

    /// The uniforms for which [`sample`](Self::sample) returns `wi` (up to float rounding; the
    /// azimuth `u[1]` is arbitrary when wi = ±wo).
    pub fn invert(&self, wo: Vec3, wi: Vec3) -> [f32; 2] {
        let cos_theta = wo.dot(wi).clamp(-1.0, 1.0);
        let u0 = invert_cos_theta(self.g(), cos_theta);
        [u0.clamp(0.0, 1.0), invert_direction_about_axis(wo, wi)]
    }
}

/// HG(cos θ) per steradian with cos θ = wo · wi (g > 0 peaks at cos θ = −1).
///
/// The denominator 1 + g² + 2g cos θ is rewritten as (1 − |g|)² + 2|g|(1 + sgn(g) cos θ), a sum
/// of two non-negative terms, because the direct form cancels catastrophically at the peak
/// (for g = 0.95 it is 0.0025 computed from terms of size 2).
#[inline]
fn henyey_greenstein(cos_theta: f32, g: f32) -> f32 {
    let cos_theta = cos_theta.clamp(-1.0, 1.0);
    let a = g.abs();
    // At g = 0 the second term vanishes whatever signum(±0) is.
    let denom = (1.0 - a) * (1.0 - a) + 2.0 * a * (1.0 + g.signum() * cos_theta);
    INV_4PI * (1.0 - g * g) / (denom * denom.sqrt())
}

/// Inverse CDF of cos θ under HG, mapping u = 0 to cos θ = −1 and u = 1 to +1.
///
/// pbrt-v4's −(1 + g² − ((1 − g²)/(1 + g − 2gu))²)/(2g) divides by g and cancels
/// catastrophically both as g → 0 and at u → 1 when g → 1. With a = |g| and η = 2(1 − u) (the
/// distance of ξ = 2u − 1 from 1), the 1/g cancels algebraically into
///
/// cos θ = [2(1 − a)² − 2η(1 − a)(1 + a²) − η² a(1 + a²)] / [2(1 − a + aη)²],
///
/// whose terms all have the same sign except where cos θ ≈ 0; g < 0 follows from the mirror
/// symmetry p₋g(cos θ) = p_g(−cos θ), i.e. cos θ = −F_|g|⁻¹(1 − u), with η = 2u. At g = 0 this
/// is 2u − 1 from either side, so the map is continuous in g and needs no special case.
#[inline]
fn sample_cos_theta(g: f32, u: f32) -> f32 {
    let (a, eta, sign) = if g >= 0.0 { (g, 2.0 * (1.0 - u), 1.0) } else { (-g, 2.0 * u, -1.0) };
    let (b, c) = (1.0 - a, 1.0 + a * a);
    let num = 2.0 * b * b - 2.0 * eta * b * c - eta * eta * a * c;
    let d = b + a * eta;
    sign * (num / (2.0 * d * d)).clamp(-1.0, 1.0)
}

/// The CDF of cos θ under HG, i.e. the u of [`sample_cos_theta`]: with
/// t = √(1 + g² + 2g cos θ), ξ = (2 cos θ + 3g − g³) / (t (t + 1 − g²)) and u = (ξ + 1)/2 (from
/// t = (1 − g²)/(1 − gξ), again with the 1/g cancelled).
#[inline]
fn invert_cos_theta(g: f32, cos_theta: f32) -> f32 {
    let a = g.abs();
    let t2 = (1.0 - a) * (1.0 - a) + 2.0 * a * (1.0 + g.signum() * cos_theta);
    let t = t2.max(0.0).sqrt();
    let xi = (2.0 * cos_theta + 3.0 * g - g * g * g) / (t * (t + 1.0 - g * g));
    ((xi + 1.0) * 0.5).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;
    use crate::stats::sphere::{PolarBins, SphereGrid, chi2_with_probabilities};
    use crate::stats::{MeanVar, TestFamily, z_test};
    use proptest::prelude::*;

    /// The g values tested: both signs, near-isotropic and strongly peaked.
    const GS: [f32; 9] = [-0.95, -0.5, -1e-4, 0.0, 1e-6, 0.3, 0.7, 0.9, 0.95];

    /// Unit directions used as wo: axis-aligned (including −z, a frame special case) and not.
    fn wos() -> [Vec3; 4] {
        [Vec3::Z, Vec3::NEG_Z, Vec3::new(0.3, -0.5, 0.8).normalize(), Vec3::new(-1.0, 0.2, 0.01).normalize()]
    }

    fn phases() -> Vec<PhaseFunction> {
        let mut p = vec![PhaseFunction::Isotropic];
        p.extend(GS.iter().map(|&g| PhaseFunction::HenyeyGreenstein { g }));
        p
    }

    /// ∫ p dω by composite Simpson in cos θ (2¹⁶ intervals resolve the g = 0.95 peak, of width
    /// ≈ (1 − g)² = 0.0025) at a few azimuths, in f64. The formula integrates to 1 within 1e-8
    /// for axis-aligned wo; for other wo the f32 rounding of wo · wi (≈ 1e-7) shifts the
    /// g = ±0.95 peak and costs ≈ 3e-5, hence the tolerance of 1e-4.
    #[test]
    fn normalized_by_quadrature() {
        let mut worst = (0.0_f64, String::new());
        for phase in phases() {
            for wo in wos() {
                let grid = SphereGrid::with_bins(wo, 1, 1, PolarBins::CosTheta);
                let n = 1 << 16;
                for phi in [0.0, 1.0, 4.0] {
                    let f = |i: usize| {
                        let mu = -1.0 + 2.0 * i as f64 / n as f64;
                        f64::from(phase.eval(wo, grid.direction(mu, phi).as_vec3()))
                    };
                    let simpson = |i: usize| match i {
                        0 => 1.0,
                        _ if i == n => 1.0,
                        _ if i % 2 == 1 => 4.0,
                        _ => 2.0,
                    };
                    let sum: f64 = (0..=n).map(|i| f(i) * simpson(i)).sum();
                    let integral = 2.0 * std::f64::consts::PI * sum * (2.0 / n as f64) / 3.0;
                    let case = format!("{phase:?}, wo = {wo}, φ = {phi}: ∫p dω = {integral}");
                    assert!((integral - 1.0).abs() < 1e-4, "{case}");
                    if (integral - 1.0).abs() >= worst.0 {
                        worst = ((integral - 1.0).abs(), case);
                    }
                }
            }
        }
        eprintln!("largest normalization error {:.2e}: {}", worst.0, worst.1);
    }

    #[test]
    fn sample_value_equals_eval_and_pdf() {
        let mut s = Sampler::new(5, 0, 0);
        for phase in phases() {
            for wo in wos() {
                for _ in 0..2000 {
                    let smp = phase.sample(wo, s.next_2d());
                    assert!((smp.wi.length() - 1.0).abs() < 1e-5, "{phase:?}: |wi| = {}", smp.wi.length());
                    assert_eq!(smp.value, phase.eval(wo, smp.wi));
                    assert_eq!(smp.pdf, phase.pdf(wo, smp.wi));
                    assert_eq!(smp.value / smp.pdf, 1.0);
                }
            }
        }
    }

    /// g > 0 is forward scattering: wi ≈ −wo. For HG the probability of cos θ = wo·wi < 0 is
    /// the CDF at 0, P = (1 + g)/(2g) · (1 − (1 − g)/√(1 + g²)) = 0.9771 for g = 0.9, and the
    /// mean cosine of the deflection, E[−wo·wi], is g. z-tests at family α = 0.01.
    #[test]
    fn forward_scattering_sign() {
        let forward = PhaseFunction::HenyeyGreenstein { g: 0.9 };
        let back = PhaseFunction::HenyeyGreenstein { g: -0.9 };
        assert!(forward.eval(Vec3::Z, Vec3::NEG_Z) > 100.0 * forward.eval(Vec3::Z, Vec3::Z));
        assert!(back.eval(Vec3::Z, Vec3::Z) > 100.0 * back.eval(Vec3::Z, Vec3::NEG_Z));
        let g = 0.9_f64;
        let p_forward = (1.0 + g) / (2.0 * g) * (1.0 - (1.0 - g) / (1.0 + g * g).sqrt());
        let n = 200_000;
        let mut fam = TestFamily::new(0.01, 3);
        let mut s = Sampler::new(6, 0, 0);
        let (mut below, mut above, mut cosine) = (MeanVar::default(), MeanVar::default(), MeanVar::default());
        for _ in 0..n {
            let wi = forward.sample(Vec3::Z, s.next_2d()).wi;
            below.push(if wi.z < 0.0 { 1.0 } else { 0.0 });
            cosine.push(-f64::from(wi.z));
            above.push(if back.sample(Vec3::Z, s.next_2d()).wi.z > 0.0 { 1.0 } else { 0.0 });
        }
        eprintln!(
            "P(forward) at g = 0.9: {:.5}, at g = −0.9 backward: {:.5}, expected {p_forward:.5}",
            below.mean(),
            above.mean()
        );
        assert!(below.mean() > 0.97 && above.mean() > 0.97, "g > 0 must scatter forward (wi ≈ −wo)");
        fam.check("g = 0.9: P(wi·wo < 0)", z_test(below.mean(), below.std_error(), p_forward));
        fam.check("g = −0.9: P(wi·wo > 0)", z_test(above.mean(), above.std_error(), p_forward));
        fam.check("g = 0.9: mean cosine", z_test(cosine.mean(), cosine.std_error(), g));
        fam.finish();
    }

    #[test]
    fn g_near_zero_is_continuous() {
        // The sampling map must not jump between g = 0 and tiny g (no special case to cross).
        for u in [0.0, 0.1, 0.5, 0.77, 0.999] {
            let c0 = sample_cos_theta(0.0, u);
            for g in [1e-8, -1e-8, 1e-5, -1e-5, 1e-3] {
                let c = sample_cos_theta(g, u);
                assert!((c - c0).abs() < 4.0 * g.abs() + 1e-6, "g = {g}, u = {u}: {c} vs {c0}");
            }
        }
        assert!((sample_cos_theta(0.95, 0.0) + 1.0).abs() < 1e-6);
        assert!((sample_cos_theta(0.95, 1.0) - 1.0).abs() < 1e-6);
        assert_eq!(henyey_greenstein(0.3, 0.0), INV_4PI);
    }

    #[test]
    fn validate_rejects_bad_g() {
        assert!(PhaseFunction::Isotropic.validate().is_ok());
        for g in [0.0, 0.99, -0.99, 0.999_9] {
            assert!(PhaseFunction::HenyeyGreenstein { g }.validate().is_ok(), "g = {g}");
        }
        for g in [1.0, -1.0, 1.5, f32::NAN, f32::INFINITY] {
            let err = PhaseFunction::HenyeyGreenstein { g }.validate().unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains("asymmetry g") && msg.contains(&format!("{g}")), "{msg}");
        }
    }

    #[test]
    fn invert_round_trip() {
        let mut s = Sampler::new(8, 0, 0);
        for phase in phases() {
            for wo in wos() {
                for _ in 0..2000 {
                    let u = s.next_2d();
                    let wi = phase.sample(wo, u).wi;
                    let back = phase.invert(wo, wi);
                    // u0 is recovered to within the rounding of cos θ (a few ulp), which the
                    // CDF amplifies by its slope, the density of cos θ, 2π·p; φ where defined.
                    let cos_theta = wo.dot(wi);
                    let slope = 2.0 * PI * henyey_greenstein(cos_theta, phase.g());
                    let tol = 1e-5 + 1e-6 * slope;
                    assert!((back[0] - u[0]).abs() < tol, "{phase:?} {wo}: {u:?} -> {back:?}");
                    if 1.0 - cos_theta * cos_theta > 1e-3 {
                        let d = (back[1] - u[1]).abs();
                        assert!(d.min(1.0 - d) < 1e-4, "{phase:?} {wo}: {u:?} -> {back:?}");
                    }
                }
            }
        }
    }

    /// χ² of sampled directions on a (cos θ, φ) grid about wo, expected counts from the
    /// quadrature of `pdf` over every cell; α = 0.01 for the whole family (Šidák).
    #[test]
    fn chi2_sampled_directions() {
        let cases: Vec<(PhaseFunction, Vec3)> = phases().into_iter().zip(wos().into_iter().cycle()).collect();
        let mut fam = TestFamily::new(0.01, cases.len());
        for (phase, wo) in cases {
            let grid = SphereGrid::with_bins(wo, 40, 16, PolarBins::CosTheta);
            // 64 sub-rows per row (width 7.8e-4 in cos θ) resolve the g = ±0.95 peak.
            let probs = grid.cell_probabilities(|wi| f64::from(phase.pdf(wo, wi)), 64, 1);
            let p = chi2_with_probabilities(&grid, &probs, 1_000_000, 31, |u| Some(phase.sample(wo, u).wi));
            fam.check(&format!("{phase:?}, wo = {wo}"), p);
        }
        fam.finish();
    }

    proptest! {
        // A fixed seed, so every run draws the same cases.
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x6b69_7269),
            ..ProptestConfig::default()
        })]
        #[test]
        fn samples_are_finite_unit_and_positive(g in -0.999_f32..0.999, u0 in 0.0_f32..1.0, u1 in 0.0_f32..1.0,
                                                 x in -1.0_f32..1.0, y in -1.0_f32..1.0, z in -1.0_f32..1.0) {
            let wo = Vec3::new(x, y, z);
            prop_assume!(wo.length() > 1e-3);
            let wo = wo.normalize();
            let phase = PhaseFunction::HenyeyGreenstein { g };
            let smp = phase.sample(wo, [u0, u1]);
            prop_assert!((smp.wi.length() - 1.0).abs() < 1e-5);
            prop_assert!(smp.pdf.is_finite() && smp.pdf > 0.0);
        }
    }
}
