//! An isotropic point light: Mitsuba 3's `point` emitter (`mitsuba-renderer/mitsuba3:
//! src/emitters/point.cpp`), radiant intensity `intensity` (W sr⁻¹) in every direction from
//! `position`, so that a scene point at distance r receives irradiance I / r² on a surface
//! facing it.
//!
//! | parameter | unit | default in Mitsuba |
//! |-----------|------|--------------------|
//! | `position` | world units | origin |
//! | `intensity` | W sr⁻¹ per channel | 1 |

use super::li::{LightError, LightLi, finite_point, positive_power};
use crate::color::{Rgb, luminance};
use glam::Vec3;
use std::f32::consts::PI;

/// A point light at `position` of radiant intensity `intensity` (W sr⁻¹ per channel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    position: Vec3,
    intensity: Rgb,
}

impl PointLight {
    /// A point light at `position` (finite) with radiant intensity `intensity` (W sr⁻¹; finite,
    /// ≥ 0 per channel, > 0 in one).
    pub fn new(position: Vec3, intensity: Rgb) -> Result<Self, LightError> {
        Ok(Self {
            position: finite_point("position", position)?,
            intensity: positive_power("intensity", intensity)?,
        })
    }

    /// Position (world units).
    pub fn position(&self) -> Vec3 {
        self.position
    }

    /// Radiant intensity (W sr⁻¹ per channel).
    pub fn intensity(&self) -> Rgb {
        self.intensity
    }

    /// The light as seen from `p`: direction, I / dist² and distance (`u` is unused: nothing is
    /// sampled). `None` when `p` is at the light (no direction, infinite irradiance) or so close
    /// that I / dist² overflows.
    #[inline]
    pub fn sample_li(&self, p: Vec3, _u: [f32; 2]) -> Option<LightLi> {
        let to_light = self.position - p;
        let dist2 = to_light.length_squared();
        let radiance = self.intensity / dist2;
        if !(dist2 > 0.0 && radiance.is_finite()) {
            return None;
        }
        let dist = dist2.sqrt();
        Some(LightLi { wi: to_light / dist, radiance, pdf: 1.0, dist, delta: true })
    }

    /// 0: no direction sampled by another strategy ever reaches a point.
    #[inline]
    pub fn pdf_li(&self, _p: Vec3, _wi: Vec3) -> f32 {
        0.0
    }

    /// Luminance of the total emitted power, Φ = 4π · luminance(I) (W); `scene_radius` is
    /// unused (it matters only to a directional light).
    pub fn power(&self, _scene_radius: f32) -> f32 {
        4.0 * PI * luminance(self.intensity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;

    #[test]
    fn irradiance_falls_off_as_inverse_square() {
        let i = Rgb::new(2.0, 1.0, 0.5);
        let light = PointLight::new(Vec3::new(1.0, 2.0, 3.0), i).unwrap();
        let dir = Vec3::new(0.3, -0.4, 0.2).normalize();
        for r in [0.01_f32, 0.5, 1.0, 3.0, 100.0] {
            let p = light.position() - dir * r;
            let li = light.sample_li(p, [0.5, 0.5]).unwrap();
            // The f32 position's rounding (~1e-7) is magnified by 1/r in the direction.
            assert!((li.wi - dir).length() < 1e-6 / r.min(0.1), "r = {r}: wi = {}", li.wi);
            assert!((li.dist - r).abs() <= 1e-5 * r.max(1.0), "r = {r}: dist = {}", li.dist);
            let want = i / (r * r);
            assert!((li.radiance - want).abs().max_element() <= 1e-4 * want.max_element(), "r = {r}");
            assert_eq!((li.pdf, li.delta), (1.0, true));
            assert_eq!(light.pdf_li(p, li.wi), 0.0);
        }
        // Doubling the distance quarters the irradiance (a ratio, independent of I).
        let near = light.sample_li(light.position() - dir, [0.0; 2]).unwrap().radiance;
        let far = light.sample_li(light.position() - 2.0 * dir, [0.0; 2]).unwrap().radiance;
        assert!((near / far - Rgb::splat(4.0)).abs().max_element() < 1e-4);
    }

    #[test]
    fn samples_are_consistent_everywhere() {
        let light = PointLight::new(Vec3::ZERO, Rgb::ONE).unwrap();
        let mut s = Sampler::new(5, 0, 0);
        for _ in 0..1000 {
            let [a, b] = s.next_2d();
            let p = Vec3::new(a - 0.5, b - 0.5, a * b) * 20.0;
            let li = light.sample_li(p, s.next_2d()).unwrap();
            assert!((li.wi.length() - 1.0).abs() < 1e-5);
            assert!((p + li.wi * li.dist).length() < 1e-4 * p.length().max(1.0));
        }
    }

    #[test]
    fn at_the_light_there_is_no_sample() {
        let light = PointLight::new(Vec3::ONE, Rgb::ONE).unwrap();
        assert_eq!(light.sample_li(Vec3::ONE, [0.5; 2]), None);
    }

    #[test]
    fn power_is_four_pi_luminance() {
        let i = Rgb::new(3.0, 2.0, 1.0);
        let light = PointLight::new(Vec3::ZERO, i).unwrap();
        let want = 4.0 * std::f64::consts::PI * (0.2126 * 3.0 + 0.7152 * 2.0 + 0.0722);
        assert!((f64::from(light.power(1.0)) - want).abs() < 1e-5 * want);
        assert_eq!(light.power(1.0), light.power(1000.0));
    }

    #[test]
    fn bad_parameters_are_errors() {
        let e = PointLight::new(Vec3::new(0.0, f32::NAN, 0.0), Rgb::ONE).unwrap_err();
        assert!(matches!(e, LightError::NotFinite { parameter: "position", .. }), "{e}");
        let e = PointLight::new(Vec3::ZERO, Rgb::new(1.0, f32::INFINITY, 1.0)).unwrap_err();
        assert!(matches!(e, LightError::NotFinite { parameter: "intensity", .. }), "{e}");
        for bad in [Rgb::ZERO, Rgb::new(1.0, -0.1, 1.0), Rgb::splat(-1.0)] {
            let e = PointLight::new(Vec3::ZERO, bad).unwrap_err();
            assert_eq!(e, LightError::NoPower { parameter: "intensity", value: bad });
            assert!(e.to_string().contains("zero or negative power"), "{e}");
        }
    }
}
