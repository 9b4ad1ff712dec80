//! The rough conductor: GGX microfacets reflecting with the conductor Fresnel term, normals
//! sampled as seen from `wo` — Mitsuba 3's `roughconductor` with `distribution = "ggx"`,
//! `sample_visible = true`. On the exterior side only (wrap it `two_sided` for both):
//!
//! f·cos θᵢ = F(wo·m) D(m) G1(wo, m) G1(wi, m) / (4 cos θ_o), m = (wo + wi)/|wo + wi|,
//!
//! sampled with density D_wo(m) / (4 wo·m), so the weight is F · G1(wi, m). It loses the
//! energy of light that would scatter more than once between facets: with F = 1 the albedo
//! E(θ_o) = ∫ f cos θᵢ dωᵢ is below 1 (quadrature in `furnace_rough_conductor`):
//!
//! | α | E(0°) | E(45°) | E(85°) |
//! |---|-------|--------|--------|
//! | 0.05 | 0.9973 | 0.9958 | 0.8990 |
//! | 0.3 | 0.8774 | 0.8444 | 0.8470 |
//! | 0.7 | 0.5037 | 0.5319 | 0.6922 |
//! | 1.0 | 0.3069 = 1 − ln 2 | 0.3595 | 0.5645 |

use super::BsdfSample;
use super::fresnel::fresnel_conductor;
use super::microfacet::{Ggx, reflect};
use crate::color::Rgb;
use glam::Vec3;

/// The half-vector of a reflection pair on the exterior side, or `None`.
#[inline]
fn half_vector(wo: Vec3, wi: Vec3) -> Option<Vec3> {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return None;
    }
    let h = wo + wi;
    let len2 = h.length_squared();
    (len2 > 0.0).then(|| h / len2.sqrt())
}

/// f(wo, wi)·cos θᵢ.
#[inline]
pub fn eval(eta: Rgb, k: Rgb, alpha: f32, wo: Vec3, wi: Vec3) -> Rgb {
    let Some(m) = half_vector(wo, wi) else { return Rgb::ZERO };
    let ggx = Ggx { alpha };
    let d_g = ggx.d(m) * ggx.g(wo, wi, m);
    fresnel_conductor(wo.dot(m), eta, k) * (d_g / (4.0 * wo.z))
}

/// The density of [`sample`] per steradian: D_wo(m) / (4 wo·m).
#[inline]
pub fn pdf(alpha: f32, wo: Vec3, wi: Vec3) -> f32 {
    let Some(m) = half_vector(wo, wi) else { return 0.0 };
    let dot_o = wo.dot(m);
    if dot_o <= 0.0 {
        return 0.0;
    }
    Ggx { alpha }.pdf_visible(wo, m) / (4.0 * dot_o)
}

/// Reflects `wo` about a visible normal; `None` when `wo` is not on the exterior side or the
/// reflection goes below the surface.
#[inline]
pub fn sample(eta: Rgb, k: Rgb, alpha: f32, wo: Vec3, u: [f32; 2]) -> Option<BsdfSample> {
    if wo.z <= 0.0 {
        return None;
    }
    let ggx = Ggx { alpha };
    let wi = reflect(wo, ggx.sample_visible(wo, u));
    // Evaluate at the final wi, through the half-vector recomputed from it, so that `pdf`
    // equals [`pdf`] bit for bit; eval/pdf simplifies to F·G1(wi, m) ≤ 1.
    let m = half_vector(wo, wi)?;
    let pdf = pdf(alpha, wo, wi);
    if pdf.is_nan() || pdf <= 0.0 {
        return None;
    }
    let weight = fresnel_conductor(wo.dot(m), eta, k) * ggx.g1(wi, m);
    Some(BsdfSample { wi, weight, pdf, delta: false, transmitted: false })
}
