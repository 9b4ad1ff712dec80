//! What the point, spot and directional lights share: the light sample [`LightLi`] that
//! next-event estimation consumes, and the [`LightError`] their constructors return, with the
//! parameter checks behind it.
//!
//! **Direction convention** (as for the environment light, [`super::Light`]): `wi` points from
//! the scene point towards the light.

use crate::color::Rgb;
use glam::Vec3;

/// One light sample seen from a scene point `p`: where the light is and what arrives from it.
///
/// What `radiance` holds depends on the light's measure, so that the estimator is always
/// `f(wo, wi) · radiance · |cos| / pdf` (times the transmittance over `dist`):
///
/// | light | `radiance` | `pdf` | `delta` |
/// |-------|------------|-------|---------|
/// | point, spot | intensity × falloff / dist² (W m⁻²) | 1 | true |
/// | directional, angular radius 0 | irradiance (W m⁻²) | 1 | true |
/// | directional sun disc | radiance (W m⁻² sr⁻¹) | 1/solid angle (1/sr) | false |
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightLi {
    /// Unit direction from the scene point towards the light.
    pub wi: Vec3,
    /// What arrives at the scene point along −`wi` (per channel; see the table above for its
    /// units).
    pub radiance: Rgb,
    /// Density of `wi` per unit solid angle (1/sr); 1.0 for a delta light, whose direction is
    /// determined by `p` and not sampled.
    pub pdf: f32,
    /// Distance from the scene point to the light (world units), for the shadow ray;
    /// `f32::INFINITY` for a directional light.
    pub dist: f32,
    /// Whether the light is a delta distribution in direction as seen from `p` (a point, a
    /// spot, a sun of angular radius 0): no path can hit it, so it takes no MIS weight.
    pub delta: bool,
}

/// What is wrong with a light's parameters. Every variant names the parameter, spelled as in
/// the scene file (Mitsuba 3's names where Mitsuba has the parameter).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum LightError {
    /// A position, direction, colour or angle has a NaN or infinite component.
    #[error("light parameter `{parameter}` must be finite, got {value}")]
    NotFinite {
        /// The parameter.
        parameter: &'static str,
        /// Its value (an angle or a scalar is repeated in all three components).
        value: Vec3,
    },
    /// An intensity or irradiance with a negative channel, or all channels zero.
    #[error(
        "a light with zero or negative power: `{parameter}` must be ≥ 0 in every channel and > 0 in one, got {value}"
    )]
    NoPower {
        /// The parameter.
        parameter: &'static str,
        /// Its value.
        value: Rgb,
    },
    /// A direction of zero length (or, for a spot aimed at a target, a target at the light's
    /// own position).
    #[error("light parameter `{parameter}` must give a direction, got a zero vector")]
    ZeroDirection {
        /// The parameter.
        parameter: &'static str,
    },
    /// An angle outside its range.
    #[error("light parameter `{parameter}` must be in {range}, got {value_deg}°")]
    AngleOutOfRange {
        /// The parameter.
        parameter: &'static str,
        /// Its value (degrees).
        value_deg: f32,
        /// The allowed range, as text.
        range: &'static str,
    },
}

/// `v`, if every component is finite.
pub(super) fn finite_point(parameter: &'static str, v: Vec3) -> Result<Vec3, LightError> {
    if v.is_finite() { Ok(v) } else { Err(LightError::NotFinite { parameter, value: v }) }
}

/// `c`, if it is a power: finite, ≥ 0 in every channel and > 0 in one (then its luminance, all
/// of whose weights are positive, is > 0 too).
pub(super) fn positive_power(parameter: &'static str, c: Rgb) -> Result<Rgb, LightError> {
    if !c.is_finite() {
        return Err(LightError::NotFinite { parameter, value: c });
    }
    if c.min_element() < 0.0 || c.max_element() <= 0.0 {
        return Err(LightError::NoPower { parameter, value: c });
    }
    Ok(c)
}

/// `v` normalised, if it is finite and not zero.
pub(super) fn unit_direction(parameter: &'static str, v: Vec3) -> Result<Vec3, LightError> {
    let v = finite_point(parameter, v)?;
    // `try_normalize` also refuses a vector so short (or long) that its length is 0 (or ∞).
    v.try_normalize().ok_or(LightError::ZeroDirection { parameter })
}

/// `deg`, if it is finite.
pub(super) fn finite_angle(parameter: &'static str, deg: f32) -> Result<f32, LightError> {
    if deg.is_finite() { Ok(deg) } else { Err(LightError::NotFinite { parameter, value: Vec3::splat(deg) }) }
}

/// `sin x / x`, accurate near 0 (where the quotient is 0/0).
pub(super) fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 { 1.0 - x * x / 6.0 } else { x.sin() / x }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_accept_good_values_and_name_the_parameter() {
        assert_eq!(positive_power("intensity", Rgb::new(1.0, 0.0, 0.0)), Ok(Rgb::new(1.0, 0.0, 0.0)));
        let e = positive_power("intensity", Rgb::ZERO).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("a light with zero or negative power") && msg.contains("`intensity`"), "{msg}");
        assert_eq!(unit_direction("direction", Vec3::new(0.0, 3.0, 0.0)), Ok(Vec3::Y));
        assert_eq!(
            unit_direction("direction", Vec3::ZERO),
            Err(LightError::ZeroDirection { parameter: "direction" })
        );
        assert!(matches!(
            unit_direction("d", Vec3::new(f32::NAN, 0.0, 1.0)),
            Err(LightError::NotFinite { .. })
        ));
        assert!(matches!(
            finite_angle("a", f32::INFINITY),
            Err(LightError::NotFinite { parameter: "a", .. })
        ));
    }

    #[test]
    fn sinc_is_continuous_at_the_switch() {
        for x in [0.0, 1e-6, 9.99e-5, 1e-4, 1.01e-4, 0.5, 2.0] {
            let want = if x == 0.0 { 1.0 } else { f64::sin(x) / x };
            assert!((sinc(x) - want).abs() < 1e-15, "{x}");
        }
    }
}
