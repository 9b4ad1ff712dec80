//! Environment lights: radiance arriving from infinitely far away, as a function of direction.
//!
//! Kiri's scenes are lit only by the sky, so a light is either a constant colour or an
//! environment map ([`Envmap`]; mappings, Jacobians and the sampling scheme are derived in
//! [`envmap`], the piecewise-constant distributions it samples from are in [`distribution`]).
//! Both offer the same triplet as every sampler in Kiri:
//! [`Light::sample`] (takes uniforms, returns a [`LightSample`]), [`Light::pdf`] and
//! [`Light::eval`].
//!
//! **Direction convention.** Every direction given to or returned by a light points *from the
//! scene towards the sky*, i.e. towards where the light comes from — the `wi` of a phase
//! function ([`crate::phase`]). World up is +Y.
//!
//! **Densities** are per unit solid angle (1/sr). A returned `pdf == 0` means "no sample" (a
//! direction the light cannot produce, such as the exact pole of an equirectangular map or a
//! point outside an angular map's disc); the caller must skip it, not divide by it.

pub mod distribution;
pub mod envmap;
mod prefetch;
#[cfg(test)]
pub(crate) mod testing;

pub use distribution::{Distribution2D, Sample2D};
pub use envmap::{EnvMapping, Envmap, EnvmapError, FileFormat, ImageProblem, RgbImage, write_exr};

use crate::color::Rgb;
use glam::Vec3;
use std::f32::consts::PI;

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

/// Density of the uniform distribution on the unit sphere: 1/(4π) per steradian.
pub const UNIFORM_SPHERE_PDF: f32 = 1.0 / (4.0 * PI);

/// Maps `u ∈ [0, 1)²` to a uniformly distributed unit direction (Archimedes' hat-box theorem:
/// z = 1 − 2u₀ is uniform, φ = 2πu₁). The density is [`UNIFORM_SPHERE_PDF`].
#[inline]
pub fn sample_uniform_sphere(u: [f32; 2]) -> Vec3 {
    let z = 1.0 - 2.0 * u[0];
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (sin_phi, cos_phi) = (2.0 * PI * u[1]).sin_cos();
    Vec3::new(r * cos_phi, r * sin_phi, z)
}

/// The `u` for which [`sample_uniform_sphere`] returns `dir` (unit). φ is ill-defined at the
/// poles, where `u[1] = 0` is returned.
#[inline]
pub fn invert_uniform_sphere(dir: Vec3) -> [f32; 2] {
    let u0 = ((1.0 - dir.z) * 0.5).clamp(0.0, 1.0);
    let phi = dir.y.atan2(dir.x);
    let u1 = phi / (2.0 * PI);
    let u1 = if u1 < 0.0 { u1 + 1.0 } else { u1 };
    [u0, u1.min(1.0_f32.next_down())]
}

#[cfg(test)]
mod tests {
    use super::testing::{SphereGrid, chi2_sphere};
    use super::*;
    use crate::sampler::Sampler;
    use crate::stats::TestFamily;

    #[test]
    fn uniform_sphere_round_trip() {
        let mut s = Sampler::new(3, 0, 0);
        for _ in 0..10_000 {
            let u = s.next_2d();
            let d = sample_uniform_sphere(u);
            assert!((d.length() - 1.0).abs() < 1e-5);
            let back = invert_uniform_sphere(d);
            if (1.0 - d.z * d.z) > 1e-4 {
                assert!((back[0] - u[0]).abs() < 1e-4, "{u:?} -> {back:?}");
                let du1 = (back[1] - u[1]).abs();
                assert!(du1.min(1.0 - du1) < 1e-4, "{u:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn constant_light_is_consistent() {
        let light = Light::Constant(Rgb::new(1.0, 0.5, 0.25));
        let mut s = Sampler::new(4, 0, 0);
        for _ in 0..1000 {
            let smp = light.sample(s.next_2d());
            assert_eq!(smp.radiance, light.eval(smp.wi));
            assert_eq!(smp.pdf, light.pdf(smp.wi));
        }
    }

    /// χ² of uniform-sphere samples in a (θ, φ) grid about +Y, α = 0.01.
    #[test]
    fn chi2_uniform_sphere() {
        let mut fam = TestFamily::new(0.01, 1);
        let light = Light::Constant(Rgb::ONE);
        let grid = SphereGrid::new(Vec3::Y, 16, 32);
        let p = chi2_sphere(&grid, 1_000_000, 21, |u| light.sample(u), |d| f64::from(light.pdf(d)));
        fam.check("uniform sphere", p);
        fam.finish();
    }
}
