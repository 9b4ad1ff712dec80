//! The rough dielectric boundary (Walter et al., "Microfacet Models for Refraction through
//! Rough Surfaces", EGSR 2007), with GGX normals sampled as seen from `wo` — Mitsuba 3's
//! `roughdielectric` with `distribution = "ggx"`, `sample_visible = true`.
//!
//! With n_o, n_i the indices on the sides of `wo` and `wi`, η' = n_i/n_o, and m the
//! (generalized) half-vector oriented to +z,
//!
//! * reflection: f·|cos θᵢ| = F D G / (4 |cos θ_o|), m ∝ wo + wi;
//! * transmission: f·|cos θᵢ| = (1 − F) D G |wi·m| |wo·m| / (|cos θ_o| (wo·m + η' wi·m)²),
//!   m ∝ wo + η' wi. The importance-transport BTDF carries a further η'², which the radiance
//!   factor 1/η'² cancels (see [`crate::material`]).
//!
//! F is the dielectric Fresnel term at wo·m, G the separable Smith term. Sampling draws m from
//! the visible normals of `wo` (mirrored through the origin when `wo` is inside), then
//! reflection with probability F, else refraction, so the weight is G1(wi, m) (times (n_o/n_i)²
//! for a refraction).

use super::BsdfSample;
use super::fresnel::fresnel_dielectric;
use super::microfacet::{Ggx, reflect};
use crate::color::Rgb;
use glam::Vec3;

/// The microfacet configuration connecting `wo` and `wi`.
struct Config {
    /// Whether both are on the same side.
    reflect: bool,
    /// n_i / n_o.
    eta_p: f32,
    /// The half-vector, m.z > 0.
    m: Vec3,
    /// wo·m.
    dot_o: f32,
    /// wi·m.
    dot_i: f32,
}

/// The half-vector of `wo`, `wi`; `None` where no facet connects them (grazing directions, a
/// facet seen from behind by either direction).
#[inline]
fn config(eta: f32, wo: Vec3, wi: Vec3) -> Option<Config> {
    let (co, ci) = (wo.z, wi.z);
    if co == 0.0 || ci == 0.0 {
        return None;
    }
    let reflect = co * ci > 0.0;
    let eta_p = if co > 0.0 { eta } else { 1.0 / eta };
    let h = if reflect { wo + wi } else { wo + wi * eta_p };
    let len2 = h.length_squared();
    if len2.is_nan() || len2 <= 0.0 {
        return None;
    }
    let m = h / len2.sqrt();
    let m = if m.z < 0.0 { -m } else { m };
    let (dot_o, dot_i) = (wo.dot(m), wi.dot(m));
    if m.z == 0.0 || dot_o * co <= 0.0 || dot_i * ci <= 0.0 {
        return None;
    }
    Some(Config { reflect, eta_p, m, dot_o, dot_i })
}

/// f(wo, wi)·|cos θᵢ|.
#[inline]
pub fn eval(eta: f32, alpha: f32, wo: Vec3, wi: Vec3) -> Rgb {
    let Some(c) = config(eta, wo, wi) else { return Rgb::ZERO };
    let ggx = Ggx { alpha };
    let d_g = ggx.d(c.m) * ggx.g(wo, wi, c.m);
    let f = fresnel(eta, &c);
    let value = if c.reflect {
        f * d_g / (4.0 * wo.z.abs())
    } else {
        let denom = c.dot_o + c.eta_p * c.dot_i;
        (1.0 - f) * d_g * (c.dot_i * c.dot_o).abs() / (wo.z.abs() * denom * denom)
    };
    Rgb::splat(value)
}

/// The density of [`sample`] per steradian.
#[inline]
pub fn pdf(eta: f32, alpha: f32, wo: Vec3, wi: Vec3) -> f32 {
    let Some(c) = config(eta, wo, wi) else { return 0.0 };
    lobe_pdf(&Ggx { alpha }, wo, &c, fresnel(eta, &c))
}

/// F of the configuration. For a transmission F is the same seen from either side, and is
/// computed from the side of the lower index: from the denser side near the critical angle
/// cos θ_t = √(1 − sin²θ η'²) cancels catastrophically (a relative error of 10% at
/// cos θ_t ≈ 10⁻³ was measured), which broke reciprocity in the tails.
#[inline]
fn fresnel(eta: f32, c: &Config) -> f32 {
    let cos = if c.reflect || c.eta_p >= 1.0 { c.dot_o } else { c.dot_i };
    fresnel_dielectric(cos, eta).r
}

/// Density of wi = visible-normal density of m × lobe probability × |∂m/∂wi|.
#[inline]
fn lobe_pdf(ggx: &Ggx, wo: Vec3, c: &Config, f: f32) -> f32 {
    let visible = ggx.pdf_visible(wo * wo.z.signum(), c.m);
    if c.reflect {
        visible * f / (4.0 * c.dot_i.abs())
    } else {
        let denom = c.dot_o + c.eta_p * c.dot_i;
        visible * (1.0 - f) * c.eta_p * c.eta_p * c.dot_i.abs() / (denom * denom)
    }
}

/// Samples m from the normals visible from `wo`, then reflection (probability F) or refraction
/// chosen by `u_lobe`. `None` for a grazing `wo` or when the direction leaves on the wrong
/// side of the macro-surface (a reflection below it, a refraction above).
#[inline]
pub fn sample(eta: f32, alpha: f32, wo: Vec3, u_lobe: f32, u: [f32; 2]) -> Option<BsdfSample> {
    let co = wo.z;
    if co == 0.0 {
        return None;
    }
    let ggx = Ggx { alpha };
    let m = ggx.sample_visible(wo * co.signum(), u);
    let dot_o = wo.dot(m);
    if dot_o * co <= 0.0 {
        return None;
    }
    let fr = fresnel_dielectric(dot_o, eta);
    let reflected = u_lobe < fr.r;
    let wi = if reflected {
        reflect(wo, m)
    } else {
        // Snell about m: the tangential part shrinks by n_o/n_i, the normal part is cos θ_t.
        (-fr.eta_ti * wo + m * (fr.eta_ti * dot_o + fr.cos_t)).normalize()
    };
    // Evaluate at the final wi, through the half-vector recomputed from it, so that `pdf`
    // equals [`pdf`] bit for bit and the weight is eval/pdf to rounding; the ratio simplifies
    // to G1(wi, m)·(n_o/n_i)² for a refraction, so it stays ≤ 1 (times the radiance factor).
    // A direction on the wrong side of the macro-surface is caught by `config` (its m does
    // not connect wo and wi by the chosen lobe, or it is a lobe of zero density).
    let c = config(eta, wo, wi)?;
    if c.reflect != reflected {
        return None;
    }
    let pdf = lobe_pdf(&ggx, wo, &c, fresnel(eta, &c));
    if pdf.is_nan() || pdf <= 0.0 {
        return None;
    }
    let scale = if c.reflect { 1.0 } else { 1.0 / (c.eta_p * c.eta_p) };
    Some(BsdfSample {
        wi,
        weight: Rgb::splat(ggx.g1(wi, c.m) * scale),
        pdf,
        delta: false,
        transmitted: !c.reflect,
    })
}
