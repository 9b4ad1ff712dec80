//! Lights that are not shapes: the environment — radiance arriving from infinitely far away,
//! as a function of direction — and the analytic lights ([`AnalyticLight`]: point, spot and
//! directional, the sun disc among them), with the power-proportional choice among lights
//! ([`LightSelector`]). Emitting shapes are bound to their geometry by the world
//! ([`crate::scene`]).
//!
//! The environment [`Light`] is either a constant colour or an
//! environment map ([`Envmap`], whose sampling scheme is derived in [`envmap`]; how its image
//! covers the sphere, with the Jacobians, is in [`mapping`], and the piecewise-constant
//! distribution it samples from in [`distribution`]). Both offer the same triplet as every
//! sampler in Kiri: [`Light::sample`] (takes uniforms, returns a [`LightSample`]),
//! [`Light::pdf`] and [`Light::eval`]. Image files are read by [`crate::image_io`]; the
//! uniform-sphere warp of a constant light is [`crate::sampling`]'s.
//!
//! **Direction convention.** Every direction given to or returned by a light points *from the
//! scene towards the sky*, i.e. towards where the light comes from — the `wi` of a phase
//! function ([`crate::phase`]). World up is +Y.
//!
//! **Densities** are per unit solid angle (1/sr). A returned `pdf == 0` means "no sample" (a
//! direction the light cannot produce, such as the exact pole of an equirectangular map or a
//! point outside an angular map's disc); the caller must skip it, not divide by it.

pub mod analytic;
pub mod bilinear;
pub mod directional;
pub mod distribution;
pub mod emission;
pub mod envmap;
#[cfg(test)]
mod envmap_sampling_tests;
pub mod li;
pub mod mapping;
pub mod point;
pub mod selector;
pub mod spot;

pub use distribution::{Distribution2D, Sample2D};
pub use envmap::{Envmap, EnvmapError, EnvmapProblem};
pub use mapping::EnvMapping;

pub use analytic::AnalyticLight;
pub use directional::DirectionalLight;
pub use emission::{EmissionRadiance, EmissionSource, MediumEmission};
pub use li::{LightError, LightLi};
pub use point::PointLight;
pub use selector::LightSelector;
pub use spot::SpotLight;

use crate::color::Rgb;
use crate::sampling::{UNIFORM_SPHERE_PDF, sample_uniform_sphere};
use glam::Vec3;

/// One light sample: a direction towards the sky and what arrives from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the scene towards the sky.
    pub wi: Vec3,
    /// Radiance arriving from `wi` (W m⁻² sr⁻¹ per channel, times the map's scale); equals
    /// [`Light::eval`]`(wi)`.
    pub radiance: Rgb,
    /// Density of `wi` per unit solid angle (1/sr); equals [`Light::pdf`]`(wi)`. 0 means the
    /// sample failed and must be skipped.
    pub pdf: f32,
}

/// An environment light.
#[derive(Clone, Debug)]
pub enum Light {
    /// The same radiance from every direction (the "white furnace" when it is 1).
    Constant(Rgb),
    /// Radiance looked up in an image (boxed: an envmap is much larger than a colour).
    Envmap(Box<Envmap>),
}

impl Light {
    /// Radiance arriving from direction `dir` (unit, pointing towards the sky).
    #[inline]
    pub fn eval(&self, dir: Vec3) -> Rgb {
        match self {
            Light::Constant(c) => *c,
            Light::Envmap(map) => map.eval(dir),
        }
    }

    /// Samples a direction towards the sky from uniforms `u ∈ [0, 1)²`: uniformly on the sphere
    /// for a constant light, by luminance × solid angle for an envmap.
    #[inline]
    pub fn sample(&self, u: [f32; 2]) -> LightSample {
        match self {
            Light::Constant(c) => {
                LightSample { wi: sample_uniform_sphere(u), radiance: *c, pdf: UNIFORM_SPHERE_PDF }
            }
            Light::Envmap(map) => map.sample(u),
        }
    }

    /// Density per solid angle with which [`sample`](Self::sample) returns `dir`.
    #[inline]
    pub fn pdf(&self, dir: Vec3) -> f32 {
        match self {
            Light::Constant(_) => UNIFORM_SPHERE_PDF,
            Light::Envmap(map) => map.pdf(dir),
        }
    }

    /// Starts loading what [`sample`](Self::sample)`(u)` will read (a cache prefetch hint, `light/prefetch.rs`).
    #[inline]
    pub fn prefetch(&self, u: [f32; 2]) {
        if let Light::Envmap(map) = self {
            map.prefetch(u);
        }
    }

    /// [`eval`](Self::eval) and [`pdf`](Self::pdf) of `dir` together (one texel read for an
    /// environment map): what an escaping path needs for MIS.
    #[inline]
    pub fn eval_pdf(&self, dir: Vec3) -> (Rgb, f32) {
        match self {
            Light::Constant(c) => (*c, UNIFORM_SPHERE_PDF),
            Light::Envmap(map) => map.eval_pdf(dir),
        }
    }
}

impl From<Envmap> for Light {
    fn from(map: Envmap) -> Self {
        Light::Envmap(Box::new(map))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;

    #[test]
    fn constant_light_is_consistent() {
        let light = Light::Constant(Rgb::new(1.0, 0.5, 0.25));
        let mut s = Sampler::new(4, 0, 0);
        for _ in 0..1000 {
            let u = s.next_2d();
            let smp = light.sample(u);
            assert_eq!(smp.wi, sample_uniform_sphere(u));
            assert_eq!(smp.radiance, light.eval(smp.wi));
            assert_eq!(smp.pdf, light.pdf(smp.wi));
            assert_eq!(light.eval_pdf(smp.wi), (smp.radiance, smp.pdf));
        }
    }
}
