//! The Lambertian reflector: f = R/π on the exterior side, sampled by cosine-weighted
//! directions so that the path weight is R exactly (Mitsuba 3's `diffuse`).

use super::BsdfSample;
use crate::color::Rgb;
use glam::Vec3;
use std::f32::consts::{FRAC_1_PI, PI};

/// f·cos θᵢ = R cos θᵢ / π when both directions are on the exterior side, else 0.
#[inline]
pub fn eval(reflectance: Rgb, wo: Vec3, wi: Vec3) -> Rgb {
    if wo.z > 0.0 && wi.z > 0.0 { reflectance * (wi.z * FRAC_1_PI) } else { Rgb::ZERO }
}

/// cos θᵢ / π on the exterior side when `wo` is there, else 0.
#[inline]
pub fn pdf(wo: Vec3, wi: Vec3) -> f32 {
    if wo.z > 0.0 && wi.z > 0.0 { wi.z * FRAC_1_PI } else { 0.0 }
}

/// A cosine-weighted direction about +z; `None` when `wo` is not on the exterior side.
#[inline]
pub fn sample(reflectance: Rgb, wo: Vec3, u: [f32; 2]) -> Option<BsdfSample> {
    if wo.z <= 0.0 {
        return None;
    }
    let wi = sample_cosine_hemisphere(u);
    Some(BsdfSample { wi, weight: reflectance, pdf: wi.z * FRAC_1_PI, delta: false, transmitted: false })
}

/// Malley's method in polar form: a point uniform on the unit disk (r = √u₀, φ = 2πu₁)
/// projected up to the hemisphere has density cos θ / π. z = √(1 − u₀) > 0 for u₀ < 1, so the
/// direction is never exactly grazing.
#[inline]
pub fn sample_cosine_hemisphere(u: [f32; 2]) -> Vec3 {
    let r = u[0].sqrt();
    let (sin_phi, cos_phi) = (2.0 * PI * u[1]).sin_cos();
    Vec3::new(r * cos_phi, r * sin_phi, (1.0 - u[0]).max(0.0).sqrt())
}

/// The `u` for which [`sample_cosine_hemisphere`] returns the unit upper-hemisphere `wi`.
pub fn invert_cosine_hemisphere(wi: Vec3) -> [f32; 2] {
    let u0 = (1.0 - wi.z * wi.z).clamp(0.0, 1.0);
    let phi = wi.y.atan2(wi.x) / (2.0 * PI);
    let u1 = if phi < 0.0 { phi + 1.0 } else { phi };
    [u0.min(1.0_f32.next_down()), u1.min(1.0_f32.next_down())]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;

    #[test]
    fn cosine_hemisphere_round_trip() {
        let mut s = Sampler::new(11, 0, 0);
        for _ in 0..10_000 {
            let u = s.next_2d();
            let wi = sample_cosine_hemisphere(u);
            assert!((wi.length() - 1.0).abs() < 1e-5 && wi.z > 0.0);
            let back = invert_cosine_hemisphere(wi);
            assert!((back[0] - u[0]).abs() < 1e-4, "{u:?} -> {back:?}");
            // φ is defined away from the pole.
            if u[0] > 1e-4 {
                let d = (back[1] - u[1]).abs();
                assert!(d.min(1.0 - d) < 1e-4, "{u:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn one_sided() {
        let r = Rgb::new(0.2, 0.5, 0.8);
        let up = Vec3::new(0.3, 0.1, 0.9).normalize();
        let down = Vec3::new(0.3, 0.1, -0.9).normalize();
        assert!(eval(r, up, up).min_element() > 0.0);
        assert_eq!(eval(r, down, down), Rgb::ZERO);
        assert_eq!(eval(r, up, down), Rgb::ZERO);
        assert_eq!(pdf(down, down), 0.0);
        assert!(sample(r, down, [0.3, 0.3]).is_none());
        assert!(sample(r, Vec3::X, [0.3, 0.3]).is_none());
    }
}
