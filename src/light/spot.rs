//! A spot light: Mitsuba 3's `spot` emitter (`mitsuba-renderer/mitsuba3: src/emitters/spot.cpp`,
//! `SpotLight::falloff_curve`), a point light whose intensity is scaled by a falloff that
//! depends on the angle θ between the spot's axis and the direction of emission:
//!
//! ```text
//! falloff(θ) = 1                   θ ≤ β           (cos θ ≥ cos β)
//!            = (γ − θ) / (γ − β)   β < θ < γ
//!            = 0                   θ ≥ γ           (cos θ ≤ cos γ)
//! ```
//!
//! with γ = `cutoff_angle` and β = `beam_width` (both half-angles from the axis, in degrees in
//! the scene file). The ramp is **linear in the angle θ** (Mitsuba evaluates `acos(cos θ)`), not
//! in cos θ and not a smoothstep as in pbrt-v4's `SpotLight::I` (`mmp/pbrt-v4:
//! src/pbrt/lights.cpp`); the boundary cases follow Mitsuba's comparisons (`cos θ ≥ cos β` is
//! full intensity, `cos θ > cos γ` is lit). Mitsuba's defaults are γ = 20° and β = ¾ γ.
//!
//! | parameter | unit | default in Mitsuba |
//! |-----------|------|--------------------|
//! | `position` | world units | origin |
//! | `direction` (or `target`) | unit vector along the axis (a point on it) | +Z |
//! | `intensity` | W sr⁻¹ per channel, on the axis | 1 |
//! | `cutoff_angle` | degrees, (0, 180] | 20 |
//! | `beam_width` | degrees, [0, `cutoff_angle`] | ¾ `cutoff_angle` |
//!
//! **Power.** Φ = ∫ I·falloff(θ) dω = 2π I [(1 − cos β) + ∫_β^γ (γ − θ)/(γ − β) sin θ dθ], and
//! integrating by parts, ∫_β^γ (γ − θ) sin θ dθ = (γ − β) cos β − (sin γ − sin β), so
//! Φ = 2π I [1 − (sin γ − sin β)/(γ − β)] = 2π I [1 − cos((γ+β)/2) · sinc((γ−β)/2)], the last
//! form free of the 0/0 at γ = β (where it is the hard-edged cone's 2π I (1 − cos γ)).

use super::li::{LightError, LightLi, finite_angle, finite_point, positive_power, sinc, unit_direction};
use crate::color::{Rgb, luminance};
use glam::Vec3;

/// Mitsuba 3's default `cutoff_angle` (degrees).
pub const DEFAULT_CUTOFF_ANGLE_DEG: f32 = 20.0;

/// A spot light at `position` shining along `direction`, with on-axis radiant intensity
/// `intensity` (W sr⁻¹ per channel) and Mitsuba's linear falloff between `beam_width` and
/// `cutoff_angle` (radians, from the axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLight {
    position: Vec3,
    direction: Vec3,
    intensity: Rgb,
    /// γ (radians).
    cutoff: f32,
    /// β (radians).
    beam_width: f32,
    cos_cutoff: f32,
    cos_beam_width: f32,
    /// 1/(γ − β), or 0 when γ = β (the ramp is then empty and never evaluated).
    inv_transition_width: f32,
}

impl SpotLight {
    /// A spot light at `position` (finite) whose axis is `direction` (finite, non-zero; need
    /// not be unit), of on-axis intensity `intensity` (W sr⁻¹; ≥ 0 per channel, > 0 in one),
    /// dark beyond `cutoff_angle_deg` ∈ (0°, 180°] from the axis, at full intensity within
    /// `beam_width_deg` ∈ [0°, `cutoff_angle_deg`] (`None`: Mitsuba's default, ¾ of the
    /// cutoff).
    pub fn new(
        position: Vec3,
        direction: Vec3,
        intensity: Rgb,
        cutoff_angle_deg: f32,
        beam_width_deg: Option<f32>,
    ) -> Result<Self, LightError> {
        let position = finite_point("position", position)?;
        let direction = unit_direction("direction", direction)?;
        let intensity = positive_power("intensity", intensity)?;
        let cutoff_deg = finite_angle("cutoff_angle", cutoff_angle_deg)?;
        if !(cutoff_deg > 0.0 && cutoff_deg <= 180.0) {
            return Err(LightError::AngleOutOfRange {
                parameter: "cutoff_angle",
                value_deg: cutoff_deg,
                range: "(0°, 180°]",
            });
        }
        let beam_deg = finite_angle("beam_width", beam_width_deg.unwrap_or(cutoff_deg * 0.75))?;
        if !(0.0..=cutoff_deg).contains(&beam_deg) {
            return Err(LightError::AngleOutOfRange {
                parameter: "beam_width",
                value_deg: beam_deg,
                range: "[0°, cutoff_angle]",
            });
        }
        let (cutoff, beam_width) = (cutoff_deg.to_radians(), beam_deg.to_radians());
        let width = cutoff - beam_width;
        Ok(Self {
            position,
            direction,
            intensity,
            cutoff,
            beam_width,
            cos_cutoff: cutoff.cos(),
            cos_beam_width: beam_width.cos(),
            inv_transition_width: if width > 0.0 { 1.0 / width } else { 0.0 },
        })
    }

    /// [`new`](Self::new) with the axis pointing from `position` towards `target` (Mitsuba's
    /// `lookat` transform; its `up` vector does not matter without a projected texture).
    pub fn look_at(
        position: Vec3,
        target: Vec3,
        intensity: Rgb,
        cutoff_angle_deg: f32,
        beam_width_deg: Option<f32>,
    ) -> Result<Self, LightError> {
        let position = finite_point("position", position)?;
        let target = finite_point("target", target)?;
        let direction = unit_direction("target", target - position)?;
        Self::new(position, direction, intensity, cutoff_angle_deg, beam_width_deg)
    }

    /// Position (world units).
    pub fn position(&self) -> Vec3 {
        self.position
    }

    /// Unit axis, the direction of full emission (pointing away from the light).
    pub fn direction(&self) -> Vec3 {
        self.direction
    }

    /// On-axis radiant intensity (W sr⁻¹ per channel).
    pub fn intensity(&self) -> Rgb {
        self.intensity
    }

    /// Cutoff angle γ (degrees from the axis).
    pub fn cutoff_angle_deg(&self) -> f32 {
        self.cutoff.to_degrees()
    }

    /// Beam width β (degrees from the axis).
    pub fn beam_width_deg(&self) -> f32 {
        self.beam_width.to_degrees()
    }

    /// The falloff factor in [0, 1] of emission at angle θ from the axis, given cos θ
    /// (Mitsuba's `falloff_curve`, see the module doc).
    #[inline]
    pub fn falloff(&self, cos_theta: f32) -> f32 {
        if cos_theta <= self.cos_cutoff {
            0.0
        } else if cos_theta >= self.cos_beam_width {
            1.0
        } else {
            (self.cutoff - cos_theta.acos()) * self.inv_transition_width
        }
    }

    /// The light as seen from `p`: direction, intensity × falloff / dist² and distance (`u` is
    /// unused: nothing is sampled). `None` when `p` is outside the cone (falloff 0), at the
    /// light, or so close that the irradiance overflows.
    #[inline]
    pub fn sample_li(&self, p: Vec3, _u: [f32; 2]) -> Option<LightLi> {
        let to_light = self.position - p;
        let dist2 = to_light.length_squared();
        // At the light (or from a NaN point) there is no direction.
        if dist2.is_nan() || dist2 <= 0.0 {
            return None;
        }
        let dist = dist2.sqrt();
        let wi = to_light / dist;
        // Emission leaves the light along −wi.
        let falloff = self.falloff(-wi.dot(self.direction));
        let radiance = self.intensity * (falloff / dist2);
        if !(falloff > 0.0 && radiance.is_finite()) {
            return None;
        }
        Some(LightLi { wi, radiance, pdf: 1.0, dist, delta: true })
    }

    /// 0: no direction sampled by another strategy ever reaches a point.
    #[inline]
    pub fn pdf_li(&self, _p: Vec3, _wi: Vec3) -> f32 {
        0.0
    }

    /// Luminance of the total emitted power, Φ = 2π · luminance(I) · [1 − (sin γ − sin β)/(γ − β)]
    /// (W; derived in the module doc); `scene_radius` is unused.
    pub fn power(&self, _scene_radius: f32) -> f32 {
        let (gamma, beta) = (f64::from(self.cutoff), f64::from(self.beam_width));
        let cone = 1.0 - ((gamma + beta) / 2.0).cos() * sinc((gamma - beta) / 2.0);
        (2.0 * std::f64::consts::PI * f64::from(luminance(self.intensity)) * cone) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::sphere::GAUSS_LEGENDRE_5;
    use std::f64::consts::PI;

    /// Mitsuba 3's spot falloff, written out independently from `SpotLight::falloff_curve` in
    /// `mitsuba-renderer/mitsuba3: src/emitters/spot.cpp`:
    /// `select(cos θ > cos γ, select(cos θ ≥ cos β, 1, (γ − acos cos θ) / (γ − β)), 0)`,
    /// here in f64 and in the angle itself.
    fn mitsuba_falloff(theta_deg: f64, cutoff_deg: f64, beam_deg: f64) -> f64 {
        if theta_deg >= cutoff_deg {
            0.0
        } else if theta_deg <= beam_deg {
            1.0
        } else {
            (cutoff_deg - theta_deg) / (cutoff_deg - beam_deg)
        }
    }

    /// A point at angle `theta_deg` from the spot's axis, at distance `r`, seen from which the
    /// spot's emission direction makes that angle.
    fn point_at(light: &SpotLight, theta_deg: f64, r: f32) -> Vec3 {
        let axis = light.direction();
        let (b1, _) = axis.any_orthonormal_pair();
        let t = theta_deg.to_radians() as f32;
        light.position() + (axis * t.cos() + b1 * t.sin()) * r
    }

    #[test]
    fn falloff_matches_mitsuba() {
        let i = Rgb::new(4.0, 2.0, 1.0);
        // (cutoff, beam): Mitsuba's default beam, a hard edge, a ramp from the axis, a wide spot.
        for (cutoff, beam) in [(20.0, None), (30.0, Some(30.0)), (40.0, Some(0.0)), (150.0, Some(60.0))] {
            let light = SpotLight::new(Vec3::new(1.0, -2.0, 0.5), Vec3::new(0.2, -1.0, 0.3), i, cutoff, beam)
                .unwrap();
            let beam = f64::from(beam.unwrap_or(cutoff * 0.75));
            let cutoff = f64::from(cutoff);
            let mut thetas: Vec<f64> = (0..=36).map(|k| f64::from(k) * 5.0).collect();
            // Inside the ramp, just off both of its ends.
            thetas.extend([beam + 0.01, beam + 0.5 * (cutoff - beam), cutoff - 0.01, cutoff + 0.01]);
            // A hard edge (γ = β) is a jump: its exact position is f32 rounding's to decide.
            let on_jump = |t: f64| cutoff == beam && (t - cutoff).abs() < 1e-3;
            for theta in thetas.into_iter().filter(|&t| (0.0..=180.0).contains(&t) && !on_jump(t)) {
                let want = mitsuba_falloff(theta, cutoff, beam);
                let r = 2.0;
                let p = point_at(&light, theta, r);
                let got = light.sample_li(p, [0.5; 2]).map_or(0.0, |li| {
                    assert_eq!((li.pdf, li.delta), (1.0, true));
                    assert!((li.dist - r).abs() < 1e-5);
                    f64::from(li.radiance.x) * f64::from(r * r) / 4.0
                });
                // f32 positions and acos: the angle is off by ≲ 1e-6 rad, the ramp by that over
                // its width (≥ 10° here) — except within ~0.02° (√(2·2⁻²⁴) rad) of the axis,
                // where f32 cos θ rounds to 1 (as in Mitsuba's f32 variants): a ramp starting
                // at β = 0 reads θ = 0 there.
                let tol = 2e-4 + if theta < 0.03 { 0.03 / (cutoff - beam) } else { 0.0 };
                assert!((got - want).abs() < tol, "γ {cutoff} β {beam} θ {theta}: {got} vs {want}");
                if theta >= cutoff + 0.01 {
                    assert_eq!(light.sample_li(p, [0.5; 2]), None, "θ {theta} beyond the cutoff");
                }
            }
        }
    }

    #[test]
    fn falloff_boundaries_follow_mitsuba_comparisons() {
        let light = SpotLight::new(Vec3::ZERO, Vec3::Z, Rgb::ONE, 30.0, Some(10.0)).unwrap();
        let (cg, cb) = (30.0_f32.to_radians().cos(), 10.0_f32.to_radians().cos());
        assert_eq!(light.falloff(cg), 0.0);
        assert_eq!(light.falloff(cb), 1.0);
        assert_eq!(light.falloff(1.0), 1.0);
        assert_eq!(light.falloff(-1.0), 0.0);
        // A hard edge has no ramp and no NaN.
        let hard = SpotLight::new(Vec3::ZERO, Vec3::Z, Rgb::ONE, 30.0, Some(30.0)).unwrap();
        assert_eq!(hard.falloff(cg.next_up()), 1.0);
        assert_eq!(hard.falloff(cg), 0.0);
        // Behind the light, and at it.
        assert_eq!(light.sample_li(Vec3::new(0.0, 0.0, -1.0), [0.0; 2]), None);
        assert_eq!(light.sample_li(Vec3::ZERO, [0.0; 2]), None);
        assert_eq!(light.pdf_li(Vec3::Z, Vec3::NEG_Z), 0.0);
    }

    /// Φ against ∫ luminance(I · falloff) dω over the sphere, by 5-point Gauss–Legendre on 2000
    /// θ panels (the integrand's kinks at β and γ cost O(panel²) there); the falloff is read
    /// from `sample_li` at unit distance, so the closed form is checked against the light.
    #[test]
    fn power_is_the_integral_of_intensity() {
        let i = Rgb::new(1.0, 3.0, 0.5);
        for (cutoff, beam) in
            [(20.0, None), (45.0, Some(45.0)), (60.0, Some(0.0)), (180.0, Some(90.0)), (180.0, Some(180.0))]
        {
            let light = SpotLight::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), i, cutoff, beam).unwrap();
            let panels = 2000;
            let mut integral = 0.0;
            for k in 0..panels {
                for &(x, w) in &GAUSS_LEGENDRE_5 {
                    let theta = (f64::from(k) + x) / f64::from(panels) * PI;
                    let p = point_at(&light, theta.to_degrees(), 1.0);
                    let lum =
                        light.sample_li(p, [0.0; 2]).map_or(0.0, |li| f64::from(luminance(li.radiance)));
                    // dω = 2π sin θ dθ (the light is symmetric about its axis).
                    integral += lum * 2.0 * PI * theta.sin() * w * PI / f64::from(panels);
                }
            }
            let power = f64::from(light.power(1.0));
            assert!((power - integral).abs() < 1e-4 * integral, "γ {cutoff}: Φ = {power}, ∫ = {integral}");
        }
        // The full sphere at full intensity is a point light.
        let full = SpotLight::new(Vec3::ZERO, Vec3::Z, i, 180.0, Some(180.0)).unwrap();
        assert!((full.power(1.0) - 4.0 * std::f32::consts::PI * luminance(i)).abs() < 1e-5 * full.power(1.0));
    }

    #[test]
    fn look_at_aims_at_the_target() {
        let light = SpotLight::look_at(Vec3::ONE, Vec3::new(1.0, 3.0, 1.0), Rgb::ONE, 20.0, None).unwrap();
        assert!((light.direction() - Vec3::Y).length() < 1e-6);
        assert!((light.beam_width_deg() - 15.0).abs() < 1e-4);
        assert!((light.cutoff_angle_deg() - DEFAULT_CUTOFF_ANGLE_DEG).abs() < 1e-4);
        let li = light.sample_li(Vec3::new(1.0, 5.0, 1.0), [0.0; 2]).unwrap();
        assert!((li.radiance - Rgb::splat(1.0 / 16.0)).abs().max_element() < 1e-6);
    }

    #[test]
    fn bad_parameters_are_errors() {
        let ok = |c: f32, b: Option<f32>| SpotLight::new(Vec3::ZERO, Vec3::Z, Rgb::ONE, c, b);
        let angle = |e: LightError| match e {
            LightError::AngleOutOfRange { parameter, .. } => parameter,
            other => panic!("{other}"),
        };
        assert!(ok(180.0, Some(0.0)).is_ok() && ok(1e-3, None).is_ok());
        for c in [0.0, -5.0, 180.5] {
            assert_eq!(angle(ok(c, None).unwrap_err()), "cutoff_angle", "cutoff {c}");
        }
        for b in [-1.0, 20.5] {
            assert_eq!(angle(ok(20.0, Some(b)).unwrap_err()), "beam_width", "beam {b}");
        }
        assert!(matches!(ok(f32::NAN, None), Err(LightError::NotFinite { parameter: "cutoff_angle", .. })));
        assert!(matches!(
            ok(20.0, Some(f32::NAN)),
            Err(LightError::NotFinite { parameter: "beam_width", .. })
        ));
        let e = SpotLight::new(Vec3::ZERO, Vec3::ZERO, Rgb::ONE, 20.0, None).unwrap_err();
        assert_eq!(e, LightError::ZeroDirection { parameter: "direction" });
        let e = SpotLight::look_at(Vec3::ONE, Vec3::ONE, Rgb::ONE, 20.0, None).unwrap_err();
        assert_eq!(e, LightError::ZeroDirection { parameter: "target" });
        let e = SpotLight::look_at(Vec3::ONE, Vec3::splat(f32::INFINITY), Rgb::ONE, 20.0, None).unwrap_err();
        assert!(matches!(e, LightError::NotFinite { parameter: "target", .. }));
        let e = SpotLight::new(Vec3::splat(f32::NAN), Vec3::Z, Rgb::ONE, 20.0, None).unwrap_err();
        assert!(matches!(e, LightError::NotFinite { parameter: "position", .. }));
        let e = SpotLight::new(Vec3::ZERO, Vec3::Z, Rgb::new(0.0, -1.0, 2.0), 20.0, None).unwrap_err();
        assert!(matches!(e, LightError::NoPower { parameter: "intensity", .. }));
    }
}
