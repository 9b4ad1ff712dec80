//! The closed set of lights given by a formula rather than by a shape or an image — point, spot
//! and directional — behind one `match`, so that a scene can hold them in one list and choose
//! among them with a [`super::LightSelector`] built from [`AnalyticLight::power`].

use super::{DirectionalLight, LightLi, PointLight, SpotLight};
use crate::color::Rgb;
use glam::Vec3;

/// A point, spot or directional light. Every method forwards to the light's own (see those for
/// units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnalyticLight {
    /// An isotropic point light ([`PointLight`]).
    Point(PointLight),
    /// A spot light ([`SpotLight`]).
    Spot(SpotLight),
    /// A delta direction or a sun disc ([`DirectionalLight`]).
    Directional(DirectionalLight),
}

impl AnalyticLight {
    /// A direction towards the light from `p` and what arrives along it (`None`: nothing
    /// arrives at `p`).
    #[inline]
    pub fn sample_li(&self, p: Vec3, u: [f32; 2]) -> Option<LightLi> {
        match self {
            AnalyticLight::Point(l) => l.sample_li(p, u),
            AnalyticLight::Spot(l) => l.sample_li(p, u),
            AnalyticLight::Directional(l) => l.sample_li(p, u),
        }
    }

    /// Density per solid angle (1/sr) with which [`sample_li`](Self::sample_li) returns `wi`
    /// from `p`; 0 for a delta light.
    #[inline]
    pub fn pdf_li(&self, p: Vec3, wi: Vec3) -> f32 {
        match self {
            AnalyticLight::Point(l) => l.pdf_li(p, wi),
            AnalyticLight::Spot(l) => l.pdf_li(p, wi),
            AnalyticLight::Directional(l) => l.pdf_li(p, wi),
        }
    }

    /// Radiance (W m⁻² sr⁻¹) seen by a ray leaving the scene in direction `d`: only a sun disc
    /// has any.
    #[inline]
    pub fn eval_escape(&self, d: Vec3) -> Rgb {
        match self {
            AnalyticLight::Directional(l) => l.eval_escape(d),
            AnalyticLight::Point(_) | AnalyticLight::Spot(_) => Rgb::ZERO,
        }
    }

    /// Whether the light is a delta distribution in direction (no ray can hit it).
    #[inline]
    pub fn is_delta(&self) -> bool {
        match self {
            AnalyticLight::Directional(l) => l.is_delta(),
            AnalyticLight::Point(_) | AnalyticLight::Spot(_) => true,
        }
    }

    /// Luminance of the total power Φ (W), for a scene of bounding radius `scene_radius`.
    pub fn power(&self, scene_radius: f32) -> f32 {
        match self {
            AnalyticLight::Point(l) => l.power(scene_radius),
            AnalyticLight::Spot(l) => l.power(scene_radius),
            AnalyticLight::Directional(l) => l.power(scene_radius),
        }
    }
}

impl From<PointLight> for AnalyticLight {
    fn from(l: PointLight) -> Self {
        AnalyticLight::Point(l)
    }
}

impl From<SpotLight> for AnalyticLight {
    fn from(l: SpotLight) -> Self {
        AnalyticLight::Spot(l)
    }
}

impl From<DirectionalLight> for AnalyticLight {
    fn from(l: DirectionalLight) -> Self {
        AnalyticLight::Directional(l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::LightSelector;

    #[test]
    fn forwards_to_each_light_and_selects_by_power() {
        let point = PointLight::new(Vec3::new(0.0, 2.0, 0.0), Rgb::ONE).unwrap();
        let spot = SpotLight::new(Vec3::ZERO, Vec3::Y, Rgb::splat(2.0), 30.0, None).unwrap();
        let sun = DirectionalLight::new(Vec3::Y, Rgb::splat(3.0), 0.27).unwrap();
        let lights: [AnalyticLight; 3] = [point.into(), spot.into(), sun.into()];
        let p = Vec3::new(0.0, 1.0, 0.0);
        let u = [0.25, 0.75];
        assert_eq!(lights[0].sample_li(p, u), point.sample_li(p, u));
        assert_eq!(lights[1].sample_li(p, u), spot.sample_li(p, u));
        assert_eq!(lights[2].sample_li(p, u), sun.sample_li(p, u));
        assert_eq!(lights.map(|l| l.is_delta()), [true, true, false]);
        assert_eq!(lights.map(|l| l.pdf_li(p, Vec3::Y)), [0.0, 0.0, sun.pdf_li(p, Vec3::Y)]);
        assert_eq!(lights.map(|l| l.eval_escape(Vec3::Y)), [Rgb::ZERO, Rgb::ZERO, sun.eval_escape(Vec3::Y)]);
        let weights = lights.map(|l| l.power(10.0));
        assert_eq!(weights, [point.power(10.0), spot.power(10.0), sun.power(10.0)]);
        let sel = LightSelector::new(&weights);
        let total: f32 = weights.iter().sum();
        for (i, w) in weights.iter().enumerate() {
            assert!((sel.pmf(i) - w / total).abs() < 1e-6);
        }
    }
}
