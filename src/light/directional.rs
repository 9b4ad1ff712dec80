//! A directional light, from a delta direction (Mitsuba 3's `directional` emitter,
//! `mitsuba-renderer/mitsuba3: src/emitters/directional.cpp`) or a sun disc of small angular
//! radius, parameterised in both cases by its **irradiance** E: the power per unit area
//! (W m⁻²) it delivers to a surface perpendicular to it.
//!
//! | parameter | unit | default |
//! |-----------|------|---------|
//! | `direction` | unit vector *towards the light* (Kiri's convention; Mitsuba's `direction` is the opposite, the way the light travels — see [`DirectionalLight::radiating_along`]) | — |
//! | `irradiance` | W m⁻² per channel | 1 in Mitsuba |
//! | `angular_radius_deg` | degrees: 0 (delta) or [0.01°, 90°]; the sun is about 0.27° | 0 |
//!
//! **The sun disc.** With angular radius α > 0 the light is a uniform radiance L over the cone
//! of half-angle α about `direction`. A surface perpendicular to the axis receives
//! E = ∫_cone L cos θ dω = 2π L ∫₀^α cos θ sin θ dθ = π L sin²α, hence
//!
//! ```text
//! L = E / (π sin²α)        (W m⁻² sr⁻¹)
//! ```
//!
//! Directions are sampled uniformly in the cone, pdf = 1/Ω with Ω = 2π (1 − cos α) =
//! 4π sin²(α/2) (the half-angle form keeps its digits at α = 0.27°, where 1 − cos α ≈ 1e-5). As
//! α → 0 an NEE estimate L cos θ / pdf tends to E cos θ₀, the delta light's: L / pdf =
//! 2E / (1 + cos α) → E. A sun disc is not a delta light: escaping rays see it
//! ([`DirectionalLight::eval_escape`]) and the integrator weights both strategies with
//! [`DirectionalLight::pdf_li`].
//!
//! Whether a direction d is in the cone is decided by sin²θ = |d × axis|² / |d|² ≤ sin²α with
//! d · axis > 0 (α ≤ 90°), not by comparing cos θ with cos α: near the axis f32 holds cos θ to
//! 6e-8, about half a percent of 1 − cos α for the sun, where the cross product is exact to
//! rounding.
//!
//! **Power** (for choosing lights): Φ = π r² E, what crosses a disc of the scene's bounding
//! radius r perpendicular to the light (Mitsuba's `sample_ray` weight, pbrt-v4's
//! `DistantLight::Phi`).

use super::li::{LightError, LightLi, finite_angle, positive_power, unit_direction};
use crate::color::{Rgb, luminance};
use crate::geometry::Frame;
use glam::Vec3;
use std::f32::consts::PI;

/// The smallest non-zero angular radius (degrees), 36″. f32 unit vectors form a lattice of
/// spacing ≲ 6e-8 per component, and a disc must hold enough of its points for the sampled
/// directions to be uniform: at 0.01° it holds ~10⁷; at 0.001° (~10⁵) a χ² of 2·10⁶ samples on
/// 64 equal cells already sees the lattice (p ≈ 1e-31, measured). Use 0 for a smaller sun.
pub const MIN_ANGULAR_RADIUS_DEG: f32 = 0.01;

/// A light from infinitely far away in `direction` (unit, towards the light), of irradiance
/// `irradiance` (W m⁻² per channel) on a surface perpendicular to it: a delta direction at
/// angular radius 0, a disc of uniform radiance otherwise (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    direction: Vec3,
    irradiance: Rgb,
    angular_radius_deg: f32,
    /// Frame about `direction`, for sampling the cone.
    frame: Frame,
    /// 1 − cos α = 2 sin²(α/2); 0 for a delta light.
    one_minus_cos: f32,
    /// sin²α.
    sin2_alpha: f32,
    /// L = E / (π sin²α) for a disc; E for a delta light.
    radiance: Rgb,
    /// 1/Ω for a disc; 1 for a delta light.
    pdf: f32,
}

impl DirectionalLight {
    /// A light in `direction` (finite, non-zero, need not be unit; pointing **towards** the
    /// light) of irradiance `irradiance` (W m⁻²; ≥ 0 per channel, > 0 in one), a delta light
    /// when `angular_radius_deg` is 0, else a disc of that angular radius ∈
    /// [[`MIN_ANGULAR_RADIUS_DEG`], 90°].
    pub fn new(direction: Vec3, irradiance: Rgb, angular_radius_deg: f32) -> Result<Self, LightError> {
        let direction = unit_direction("direction", direction)?;
        let irradiance = positive_power("irradiance", irradiance)?;
        let deg = finite_angle("angular_radius_deg", angular_radius_deg)?;
        if !(deg == 0.0 || (MIN_ANGULAR_RADIUS_DEG..=90.0).contains(&deg)) {
            return Err(LightError::AngleOutOfRange {
                parameter: "angular_radius_deg",
                value_deg: deg,
                range: "0 (a delta light) or [0.01°, 90°]",
            });
        }
        let frame = Frame::from_z(direction);
        let (one_minus_cos, sin2_alpha, radiance, pdf) = if deg == 0.0 {
            (0.0, 0.0, irradiance, 1.0)
        } else {
            let alpha = f64::from(deg).to_radians();
            let half_sin = (alpha / 2.0).sin();
            let one_minus_cos = 2.0 * half_sin * half_sin;
            let sin2 = alpha.sin().powi(2);
            let pi = std::f64::consts::PI;
            let l = irradiance.as_dvec3() / (pi * sin2);
            (one_minus_cos as f32, sin2 as f32, l.as_vec3(), (1.0 / (2.0 * pi * one_minus_cos)) as f32)
        };
        Ok(Self {
            direction,
            irradiance,
            angular_radius_deg: deg,
            frame,
            one_minus_cos,
            sin2_alpha,
            radiance,
            pdf,
        })
    }

    /// [`new`](Self::new) from Mitsuba 3's parameterisation: `direction` is the way the light
    /// *travels* (towards the scene), the opposite of Kiri's.
    pub fn radiating_along(
        direction: Vec3,
        irradiance: Rgb,
        angular_radius_deg: f32,
    ) -> Result<Self, LightError> {
        Self::new(-direction, irradiance, angular_radius_deg)
    }

    /// Unit direction towards the light.
    pub fn direction(&self) -> Vec3 {
        self.direction
    }

    /// Irradiance on a surface perpendicular to the light (W m⁻² per channel).
    pub fn irradiance(&self) -> Rgb {
        self.irradiance
    }

    /// Angular radius (degrees); 0 for a delta light.
    pub fn angular_radius_deg(&self) -> f32 {
        self.angular_radius_deg
    }

    /// Whether the light is a delta direction (angular radius 0).
    pub fn is_delta(&self) -> bool {
        self.angular_radius_deg == 0.0
    }

    /// The disc's radiance L = E / (π sin²α) (W m⁻² sr⁻¹ per channel), or `None` for a delta
    /// light.
    pub fn disc_radiance(&self) -> Option<Rgb> {
        (!self.is_delta()).then_some(self.radiance)
    }

    /// Whether the direction `d` (any non-zero length) is inside the disc (always false for
    /// a delta light). See the module doc for the test.
    #[inline]
    fn in_disc(&self, d: Vec3) -> bool {
        let cos = d.dot(self.direction);
        !self.is_delta()
            && cos > 0.0
            && d.cross(self.direction).length_squared() <= self.sin2_alpha * d.length_squared()
    }

    /// A direction towards the light from `u ∈ [0, 1)²`, the same at every point `p`: the
    /// axis with the irradiance for a delta light; for a disc, uniform in the cone
    /// (1 − cos θ = u₀ (1 − cos α), φ = 2π u₁) with its radiance and pdf 1/Ω. Never `None`.
    #[inline]
    pub fn sample_li(&self, _p: Vec3, u: [f32; 2]) -> Option<LightLi> {
        if self.is_delta() {
            return Some(LightLi {
                wi: self.direction,
                radiance: self.irradiance,
                pdf: 1.0,
                dist: f32::INFINITY,
                delta: true,
            });
        }
        // sin θ from 1 − cos θ directly: (1 − cos θ)(1 + cos θ), without cancellation.
        let one_minus_cos = u[0] * self.one_minus_cos;
        let cos_theta = 1.0 - one_minus_cos;
        let sin_theta = (one_minus_cos * (2.0 - one_minus_cos)).max(0.0).sqrt();
        let (sin_phi, cos_phi) = (2.0 * PI * u[1]).sin_cos();
        let wi =
            self.frame.to_world(Vec3::new(sin_theta * cos_phi, sin_theta * sin_phi, cos_theta)).normalize();
        Some(LightLi { wi, radiance: self.radiance, pdf: self.pdf, dist: f32::INFINITY, delta: false })
    }

    /// Density per solid angle with which [`sample_li`](Self::sample_li) returns `wi`: 1/Ω in
    /// the disc, 0 outside it and always 0 for a delta light.
    #[inline]
    pub fn pdf_li(&self, _p: Vec3, wi: Vec3) -> f32 {
        if self.in_disc(wi) { self.pdf } else { 0.0 }
    }

    /// Radiance (W m⁻² sr⁻¹ per channel) that a ray escaping the scene in direction `d` sees:
    /// L in the disc, 0 outside it and always 0 for a delta light (which no ray can hit).
    #[inline]
    pub fn eval_escape(&self, d: Vec3) -> Rgb {
        if self.in_disc(d) { self.radiance } else { Rgb::ZERO }
    }

    /// Luminance of the power through the scene, Φ = π r² · luminance(E) (W), with `r` the
    /// radius of the scene's bounding sphere (world units).
    pub fn power(&self, scene_radius: f32) -> f32 {
        PI * scene_radius * scene_radius * luminance(self.irradiance)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;
    use crate::stats::sphere::{SphereGrid, chi2_sphere};
    use crate::stats::{MeanVar, TestFamily, chi2_test, z_test};
    use std::f64::consts::PI as PI64;

    /// Family-wise false-alarm rate of the statistical tests in this file.
    const ALPHA: f64 = 0.01;

    fn sun(deg: f32) -> DirectionalLight {
        DirectionalLight::new(Vec3::new(0.3, 0.9, -0.2), Rgb::new(3.0, 2.0, 1.0), deg).unwrap()
    }

    #[test]
    fn delta_light_returns_the_irradiance() {
        let e = Rgb::new(1.0, 2.0, 3.0);
        let light = DirectionalLight::new(Vec3::new(0.0, 2.0, 0.0), e, 0.0).unwrap();
        let li = light.sample_li(Vec3::new(5.0, -1.0, 2.0), [0.3, 0.7]).unwrap();
        assert_eq!(li, LightLi { wi: Vec3::Y, radiance: e, pdf: 1.0, dist: f32::INFINITY, delta: true });
        assert_eq!(light.pdf_li(Vec3::ZERO, Vec3::Y), 0.0);
        assert_eq!(light.eval_escape(Vec3::Y), Rgb::ZERO);
        assert_eq!(light.disc_radiance(), None);
        // Mitsuba's `direction` is the way the light travels.
        let m = DirectionalLight::radiating_along(Vec3::NEG_Y, e, 0.0).unwrap();
        assert_eq!(m.direction(), Vec3::Y);
    }

    /// χ² of `sample_li` against `pdf_li` on the sphere harness, for cones whose edge lies on a
    /// row boundary of the grid (rows of 180°/n_polar about the light), so that the quadrature
    /// of the discontinuous pdf is exact in θ.
    #[test]
    fn chi2_disc_samples_follow_pdf_li() {
        let cases = [(2.5_f32, 72_usize), (10.0, 36), (30.0, 36), (90.0, 18)];
        let mut fam = TestFamily::new(ALPHA, cases.len());
        for (i, &(deg, n_polar)) in cases.iter().enumerate() {
            let light = sun(deg);
            let grid = SphereGrid::new(light.direction(), n_polar, 24);
            let p = chi2_sphere(
                &grid,
                400_000,
                70 + i as u64,
                |u| light.sample_li(Vec3::ZERO, u).map(|li| li.wi),
                |d| f64::from(light.pdf_li(Vec3::ZERO, d)),
            );
            fam.check(&format!("disc {deg}°"), p);
        }
        fam.finish();
    }

    /// For discs too small for the sphere grid (the sun's 0.27°): χ² on 8 rings of equal solid
    /// angle × 8 sectors about the axis, where uniform sampling in the cone gives every cell the
    /// same expected count. 1 − cos θ is computed in f64 from |d − axis|² / 2, exact near the
    /// axis, so the binning does not share the sampler's arithmetic.
    #[test]
    fn chi2_small_disc_is_uniform_in_the_cone() {
        let cases = [0.27_f32, MIN_ANGULAR_RADIUS_DEG, 0.05];
        let mut fam = TestFamily::new(ALPHA, cases.len());
        for (c, &deg) in cases.iter().enumerate() {
            let light = sun(deg);
            let axis = light.direction().as_dvec3();
            let (b1, b2) = (light.frame.x.as_dvec3(), light.frame.y.as_dvec3());
            let h = 2.0 * (f64::from(deg).to_radians() / 2.0).sin().powi(2);
            let (rings, sectors, n) = (8, 8, 200_000);
            let mut observed = vec![0.0; rings * sectors + 1];
            let mut s = Sampler::new(80 + c as u64, 0, 0);
            // f32 unit vectors are rounded by ≲ 6e-8 per component, which moves a direction's
            // chord |d − axis| = √(2h t) by that much: t by 2·6e-8/√(2h) relative, 0.07 % at
            // the smallest disc. Samples rounded past the rim by up to 4× that go to the last
            // ring; any farther is a sampler bug.
            let rim = 4.0 * 2.0 * 6e-8 / (2.0 * h).sqrt();
            let mut max_t: f64 = 0.0;
            for _ in 0..n {
                let li = light.sample_li(Vec3::ZERO, s.next_2d()).unwrap();
                assert_eq!(li.pdf, light.pdf);
                let d = li.wi.as_dvec3();
                let t = (d - axis).length_squared() / 2.0 / h;
                max_t = max_t.max(t);
                if t > 1.0 + rim {
                    observed[rings * sectors] += 1.0;
                    continue;
                }
                let phi = d.dot(b2).atan2(d.dot(b1)).rem_euclid(2.0 * PI64) / (2.0 * PI64);
                let i = ((t * rings as f64) as usize).min(rings - 1);
                let j = ((phi * sectors as f64) as usize).min(sectors - 1);
                observed[i * sectors + j] += 1.0;
            }
            let mut expected = vec![n as f64 / (rings * sectors) as f64; rings * sectors];
            expected.push(0.0);
            eprintln!("  {deg}°: largest 1 − cos θ is {max_t} × 1 − cos α (rim allowance {rim:.2e})");
            assert_eq!(observed[rings * sectors], 0.0, "{deg}°: samples outside the cone");
            fam.check(&format!("disc {deg}°"), chi2_test(&observed, &expected, 5.0).p_value);
        }
        fam.finish();
    }

    #[test]
    fn pdf_li_integrates_to_one_and_matches_samples() {
        for deg in [0.27, 5.0, 45.0, 90.0] {
            let light = sun(deg);
            let omega = 2.0 * PI64 * (1.0 - f64::from(deg).to_radians().cos());
            assert!((f64::from(light.pdf) * omega - 1.0).abs() < 1e-5, "{deg}°");
            // Sampled directions are in the disc, and those in the disc are sampled with pdf_li.
            let mut s = Sampler::new(90, 0, 0);
            let mut outside = 0;
            for _ in 0..10_000 {
                let li = light.sample_li(Vec3::ONE, s.next_2d()).unwrap();
                assert!((li.wi.length() - 1.0).abs() < 1e-6);
                if light.pdf_li(Vec3::ONE, li.wi) != li.pdf {
                    outside += 1;
                }
                assert_eq!(light.eval_escape(li.wi) == li.radiance, light.pdf_li(Vec3::ZERO, li.wi) > 0.0);
            }
            // Only rounding at the rim may put a sample outside.
            assert!(outside <= 2, "{deg}°: {outside} samples outside their own disc");
        }
        let light = sun(0.27);
        let axis = light.direction();
        let off = |deg: f32| {
            let t = deg.to_radians();
            axis * t.cos() + light.frame.x * t.sin()
        };
        assert!(light.pdf_li(Vec3::ZERO, off(0.265)) > 0.0);
        assert_eq!(light.pdf_li(Vec3::ZERO, off(0.275)), 0.0);
        assert_eq!(light.eval_escape(off(0.275)), Rgb::ZERO);
        assert_eq!(light.pdf_li(Vec3::ZERO, -axis), 0.0);
        assert_eq!(light.pdf_li(Vec3::ZERO, 3.0 * off(0.2)), light.pdf, "unnormalised directions");
    }

    /// Irradiance on a plane perpendicular to the light, ∫ eval_escape(d) cos θ dω, by the
    /// midpoint rule on 4000 rings × 64 sectors over θ ∈ [0, 1.5 α] (the disc's edge costs one
    /// ring, ≤ 1/2000 relative): equals `irradiance` to 1e-3. The radiance is the light's own
    /// (`eval_escape`), so this checks L = E / (π sin²α) end to end.
    #[test]
    fn perpendicular_irradiance_integrates_to_irradiance() {
        for deg in [0.27_f32, 3.0, 30.0, 60.0, 90.0] {
            let light = sun(deg);
            let theta_max = (1.5 * f64::from(deg)).min(180.0).to_radians();
            let (rings, sectors) = (4000, 64);
            let mut e = glam::DVec3::ZERO;
            for a in 0..rings {
                let theta = (f64::from(a) + 0.5) / f64::from(rings) * theta_max;
                let d_theta = theta_max / f64::from(rings);
                for b in 0..sectors {
                    let phi = (f64::from(b) + 0.5) / f64::from(sectors) * 2.0 * PI64;
                    let local =
                        glam::DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
                    let d = light.frame.to_world(local.as_vec3());
                    let d_omega = theta.sin() * d_theta * 2.0 * PI64 / f64::from(sectors);
                    e += light.eval_escape(d).as_dvec3() * theta.cos() * d_omega;
                }
            }
            let want = light.irradiance().as_dvec3();
            assert!((e - want).abs().max_element() < 1e-3 * want.max_element(), "{deg}°: {e} vs {want}");
        }
    }

    /// NEE's estimate of the irradiance on planes at angle ψ to the light, radiance · cos / pdf
    /// averaged over samples: a z-test against the closed form for a uniform disc on a plane
    /// it does not cross (E cos ψ: each direction of the cone at ψ + θ; the cone's mean of
    /// cos(ψ) cos θ − sin ψ sin θ cos φ is cos ψ · mean cos θ, and mean cos θ · L / pdf =
    /// E), and the limit α → 0: the estimate's every sample tends to the delta light's E cos ψ.
    #[test]
    fn nee_estimates_irradiance_and_tends_to_the_delta_light() {
        let psis = [0.0_f32, 40.0, 80.0];
        let mut fam = TestFamily::new(ALPHA, psis.len() * 2);
        for (k, &psi) in psis.iter().enumerate() {
            for (m, deg) in [0.27_f32, 5.0].into_iter().enumerate() {
                let light = sun(deg);
                let n = Frame::from_z(light.direction()).to_world(Vec3::new(
                    psi.to_radians().sin(),
                    0.0,
                    psi.to_radians().cos(),
                ));
                let mut mv = MeanVar::default();
                let mut s = Sampler::new(100 + (k * 2 + m) as u64, 0, 0);
                for _ in 0..20_000 {
                    let li = light.sample_li(Vec3::ZERO, s.next_2d()).unwrap();
                    let cos = f64::from(li.wi.dot(n));
                    assert!(cos > 0.0, "ψ + α < 90°: the plane sees the whole disc");
                    mv.push(f64::from(li.radiance.y) * cos / f64::from(li.pdf));
                }
                let want = f64::from(light.irradiance().y) * f64::from(psi.to_radians().cos());
                fam.check(
                    &format!("ψ {psi}° α {deg}°"),
                    z_test(mv.mean(), mv.std_error().max(1e-9 * want), want),
                );
            }
        }
        fam.finish();
        // The limit: per sample, L cos θ / pdf → E cos ψ as α → 0 (error O(α) from the tilt,
        // O(α²) from the cone), and every direction → the axis.
        let delta = DirectionalLight::new(Vec3::new(0.3, 0.9, -0.2), Rgb::new(3.0, 2.0, 1.0), 0.0).unwrap();
        let n = Vec3::new(1.0, 0.5, 0.2).normalize();
        let exact = f64::from(delta.irradiance().y) * f64::from(delta.direction().dot(n));
        let mut last_err = f64::INFINITY;
        for deg in [3.0_f32, 0.3, 0.03, MIN_ANGULAR_RADIUS_DEG] {
            let light = sun(deg);
            let mut worst: f64 = 0.0;
            let mut s = Sampler::new(7, 0, 0);
            for _ in 0..1000 {
                let li = light.sample_li(Vec3::ZERO, s.next_2d()).unwrap();
                let est = f64::from(li.radiance.y) * f64::from(li.wi.dot(n)) / f64::from(li.pdf);
                worst = worst.max((est - exact).abs() / exact);
            }
            let bound = 2.0 * f64::from(deg).to_radians();
            assert!(worst < bound, "{deg}°: worst relative error {worst} > {bound}");
            assert!(worst < last_err, "{deg}°: {worst} did not shrink from {last_err}");
            last_err = worst;
        }
    }

    #[test]
    fn power_is_pi_r2_e() {
        let light = sun(0.0);
        let want = PI64 * 4.0 * (0.2126 * 3.0 + 0.7152 * 2.0 + 0.0722);
        assert!((f64::from(light.power(2.0)) - want).abs() < 1e-5 * want);
        assert_eq!(sun(0.27).power(2.0), light.power(2.0));
    }

    #[test]
    fn bad_parameters_are_errors() {
        let d = Vec3::Y;
        let e = DirectionalLight::new(Vec3::ZERO, Rgb::ONE, 0.0).unwrap_err();
        assert_eq!(e, LightError::ZeroDirection { parameter: "direction" });
        let e = DirectionalLight::new(Vec3::new(f32::NAN, 1.0, 0.0), Rgb::ONE, 0.0).unwrap_err();
        assert!(matches!(e, LightError::NotFinite { parameter: "direction", .. }));
        for bad in [Rgb::ZERO, Rgb::new(-1.0, 1.0, 1.0)] {
            let e = DirectionalLight::new(d, bad, 0.27).unwrap_err();
            assert_eq!(e, LightError::NoPower { parameter: "irradiance", value: bad });
            assert!(e.to_string().contains("zero or negative power"));
        }
        let e = DirectionalLight::new(d, Rgb::splat(f32::NAN), 0.0).unwrap_err();
        assert!(matches!(e, LightError::NotFinite { parameter: "irradiance", .. }));
        for deg in [-0.1, 1e-4, 0.0099, 90.5, 180.0] {
            let e = DirectionalLight::new(d, Rgb::ONE, deg).unwrap_err();
            assert!(
                matches!(e, LightError::AngleOutOfRange { parameter: "angular_radius_deg", .. }),
                "{deg}: {e}"
            );
        }
        let e = DirectionalLight::new(d, Rgb::ONE, f32::NAN).unwrap_err();
        assert!(matches!(e, LightError::NotFinite { parameter: "angular_radius_deg", .. }));
        assert!(DirectionalLight::new(d, Rgb::ONE, MIN_ANGULAR_RADIUS_DEG).is_ok());
        assert!(DirectionalLight::new(d, Rgb::ONE, 90.0).is_ok());
    }
}
