//! How an environment map's image covers the sphere of directions: the mappings between unit
//! directions and image coordinates, their Jacobians, and the per-texel solid-angle factors the
//! sampling weights are built from ([`super::envmap`] does the lookup and the sampling).
//!
//! Both mappings are functions from a unit direction `d` in *map space* (towards the sky,
//! +Y up) to normalised image coordinates `(s, t) ∈ [0, 1]²`, `s` to the right and `t` down,
//! texel `(⌊s·W⌋, ⌊t·H⌋)`:
//!
//! * Equirectangular (latitude–longitude, Mitsuba 3's convention): `s = atan2(d.x, −d.z)/(2π)
//!   mod 1`, `t = arccos(d.y)/π`. The left edge (`s = 0`) is −Z, `s = 1/4` is +X, the centre
//!   column `s = 1/2` is +Z and `s = 3/4` is −X; the top row is +Y. The inverse is
//!   `d = (sin φ sin θ, cos θ, −cos φ sin θ)` with `φ = 2πs`, `θ = πt`, and the solid angle of
//!   an image element is `dω = 2π² sin θ ds dt`.
//! * Angular map (Debevec's light probes): a square image whose inscribed disc shows the whole
//!   sphere, the probe looking along −Z with +Y up. With `θ' = arccos(−d.z)` the angle from −Z,
//!   `(u, v) = (d.x, d.y) · θ' / (π sin θ')` ∈ the unit disc (so `|(u, v)| = θ'/π`), and
//!   `s = (u + 1)/2`, `t = (1 − v)/2`. −Z is the centre, +X the right, +Y the top, and +Z the
//!   whole rim. In polar coordinates `(r, α)` of the disc, `d = (sin πr cos α, sin πr sin α,
//!   −cos πr)`, so `dω = sin θ' dθ' dα = π sin(πr) dr dα = π sin(πr)/r du dv`, and with
//!   `du dv = 4 ds dt`, **`dω = 4π sin(πr)/r ds dt`** (→ 4π² at the centre, 0 at the rim).
//!
//! Every formula is written so that it stays accurate where it degenerates: the Jacobians are
//! computed from the direction (not from `t` or `r`) so that they vanish exactly at the poles and
//! the rim, and the angular mapping measures θ' with `atan2`, accurate near both −Z and +Z.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::f32::consts::PI;

/// How an image covers the sphere of directions (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnvMapping {
    /// Latitude–longitude map, `W = 2H` usually, +Y up, −Z at the left edge.
    #[default]
    Equirectangular,
    /// Debevec's angular light probe: the disc inscribed in a square image, centre = −Z.
    Angular,
}

/// `⌊x·n⌋` clamped to `n − 1`: the same expression as
/// [`Distribution2D::pdf`](super::Distribution2D::pdf), so lookup and pdf always pick the same
/// texel.
#[inline]
pub(super) fn texel_index(x: f32, n: usize) -> usize {
    ((x * n as f32) as usize).min(n - 1)
}

/// atan2(y, x) ∈ [−π, π] to within 4·10⁻⁷ rad (under two f32 ulps of π), without a libm call:
/// every escaping path maps its direction to the image, so this runs once per path.
///
/// The octant reduction leaves a = min(|x|, |y|) / max(|x|, |y|) ∈ [0, 1], where
/// atan(a) = a·P(a²) with P of degree 7, fitted for the least maximum error on [0, 1]
/// (Lawson-weighted least squares on Chebyshev nodes; 4·10⁻⁸ in exact arithmetic, 1.4·10⁻⁷
/// evaluated in f32); the reflections π/2 − r, π − r and −r then put it in its octant.
/// atan2(±0, ±0) is 0 (libm's sign conventions for zeros do not matter to a texel).
#[inline]
pub fn atan2(y: f32, x: f32) -> f32 {
    const P: [f32; 8] = [
        0.999_999_34,
        -0.333_298_6,
        0.199_465_66,
        -0.139_086_29,
        0.096_421_97,
        -0.055_912_327,
        0.021_862_958,
        -0.004_054_567,
    ];
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    let a = if hi > 0.0 { lo / hi } else { 0.0 };
    let s = a * a;
    let p = P[7];
    let p = p * s + P[6];
    let p = p * s + P[5];
    let p = p * s + P[4];
    let p = p * s + P[3];
    let p = p * s + P[2];
    let p = p * s + P[1];
    let p = p * s + P[0];
    let r = p * a;
    let r = if ay > ax { std::f32::consts::FRAC_PI_2 - r } else { r };
    let r = if x < 0.0 { PI - r } else { r };
    if y < 0.0 { -r } else { r }
}

impl EnvMapping {
    /// Normalised image coordinates `[s, t] ∈ [0, 1]²` of a unit map-space direction.
    #[inline]
    pub fn direction_to_st(self, d: Vec3) -> [f32; 2] {
        match self {
            EnvMapping::Equirectangular => {
                // atan2 ∈ [−π, π], so s ∈ [−½, ½]: one add folds it into [0, 1) (the same
                // float as s − ⌊s⌋, without a libm floor).
                let s = atan2(d.x, -d.z) * (0.5 / PI);
                let s = if s < 0.0 { s + 1.0 } else { s };
                // θ = atan2(sin θ, cos θ) rather than arccos(d.y): one routine for both
                // angles, and accurate near the poles, where arccos loses half its digits.
                let t = atan2((d.x * d.x + d.z * d.z).sqrt(), d.y) * (1.0 / PI);
                [s.clamp(0.0, 1.0), t.clamp(0.0, 1.0)]
            }
            EnvMapping::Angular => {
                // θ' = angle from −Z; atan2 keeps it accurate near both poles, where arccos is
                // not.
                let sin_theta = (d.x * d.x + d.y * d.y).sqrt();
                let theta = atan2(sin_theta, -d.z);
                let (u, v) = if sin_theta > 0.0 {
                    let k = theta / (PI * sin_theta);
                    (d.x * k, d.y * k)
                } else if d.z <= 0.0 {
                    (0.0, 0.0)
                } else {
                    // Exactly +Z is the whole rim; pick its point on +X.
                    (1.0, 0.0)
                };
                [((u + 1.0) * 0.5).clamp(0.0, 1.0), ((1.0 - v) * 0.5).clamp(0.0, 1.0)]
            }
        }
    }

    /// The unit map-space direction at image coordinates `st`; `None` outside an angular map's
    /// disc.
    #[inline]
    pub fn st_to_direction(self, st: [f32; 2]) -> Option<Vec3> {
        match self {
            EnvMapping::Equirectangular => {
                let (sin_phi, cos_phi) = (2.0 * PI * st[0]).sin_cos();
                let (sin_theta, cos_theta) = (PI * st[1]).sin_cos();
                Some(Vec3::new(sin_phi * sin_theta, cos_theta, -cos_phi * sin_theta))
            }
            EnvMapping::Angular => {
                let (u, v) = (2.0 * st[0] - 1.0, 1.0 - 2.0 * st[1]);
                let r = (u * u + v * v).sqrt();
                if r > 1.0 {
                    return None;
                }
                if r == 0.0 {
                    return Some(Vec3::NEG_Z);
                }
                let (sin_theta, cos_theta) = (PI * r).sin_cos();
                Some(Vec3::new(sin_theta * u / r, sin_theta * v / r, -cos_theta))
            }
        }
    }

    /// dω / (ds dt) at the unit map-space direction `d` (sr per unit image area), computed from
    /// the direction so that it is accurate where it vanishes: 2π² sin θ (equirectangular),
    /// 4π sin(πr)/r = 4π² sin θ'/θ' (angular).
    #[inline]
    pub fn jacobian(self, d: Vec3) -> f32 {
        match self {
            EnvMapping::Equirectangular => 2.0 * PI * PI * (d.x * d.x + d.z * d.z).sqrt(),
            EnvMapping::Angular => {
                let sin_theta = (d.x * d.x + d.y * d.y).sqrt();
                let theta = sin_theta.atan2(-d.z);
                if theta > 0.0 { 4.0 * PI * PI * sin_theta / theta } else { 4.0 * PI * PI }
            }
        }
    }
}

/// Per-texel solid-angle factor of the sampling weights (any positive multiple of the texel's
/// solid angle would do; the pdf is exact whatever the weights). 0 for angular texels wholly
/// outside the disc, which are then black and never sampled.
pub(super) fn solid_angle_factors(mapping: EnvMapping, width: usize, height: usize) -> Vec<f32> {
    match mapping {
        EnvMapping::Equirectangular => {
            // The exact solid angle of row j, (2π/W)(cos θ_j − cos θ_{j+1}), is proportional to
            // sin θ at the row centre.
            (0..height)
                .flat_map(|j| {
                    let f = (PI * (j as f32 + 0.5) / height as f32).sin();
                    std::iter::repeat_n(f, width)
                })
                .collect()
        }
        EnvMapping::Angular => {
            let n = width as f64;
            let jac = |u: f64, v: f64| {
                let r = (u * u + v * v).sqrt();
                if r == 0.0 { std::f64::consts::PI } else { (std::f64::consts::PI * r).sin() / r }
            };
            let mut factors = Vec::with_capacity(width * height);
            for j in 0..height {
                for i in 0..width {
                    // Texel bounds in disc coordinates (u right, v up).
                    let (u0, u1) = (2.0 * i as f64 / n - 1.0, 2.0 * (i + 1) as f64 / n - 1.0);
                    let (v0, v1) = (1.0 - 2.0 * (j + 1) as f64 / n, 1.0 - 2.0 * j as f64 / n);
                    let far = u0.abs().max(u1.abs()).hypot(v0.abs().max(v1.abs()));
                    let near_u = if u0 <= 0.0 && u1 >= 0.0 { 0.0 } else { u0.abs().min(u1.abs()) };
                    let near_v = if v0 <= 0.0 && v1 >= 0.0 { 0.0 } else { v0.abs().min(v1.abs()) };
                    let f = if far <= 1.0 {
                        jac((u0 + u1) / 2.0, (v0 + v1) / 2.0)
                    } else if near_u.hypot(near_v) >= 1.0 {
                        0.0
                    } else {
                        // Straddles the rim: mean of sin(πr)/r over the part inside the disc,
                        // by the midpoint rule on 16 × 16 sub-texels.
                        const K: usize = 16;
                        let mut sum = 0.0;
                        for a in 0..K {
                            for b in 0..K {
                                let u = u0 + (u1 - u0) * (a as f64 + 0.5) / K as f64;
                                let v = v0 + (v1 - v0) * (b as f64 + 0.5) / K as f64;
                                if u.hypot(v) < 1.0 {
                                    sum += jac(u, v);
                                }
                            }
                        }
                        sum / (K * K) as f64
                    };
                    factors.push(f as f32);
                }
            }
            factors
        }
    }
}

/// Independent f64 re-implementations of the mappings, for tests of the mapping itself and of
/// everything that samples through it.
#[cfg(test)]
pub(super) mod reference {
    use super::EnvMapping;
    use glam::DVec3;
    use std::f64::consts::PI as PI64;

    /// The mapping formulas of the module docs, re-implemented independently in f64: map-space
    /// direction and dω/(ds dt) at image coordinates (s, t), `None` outside an angular map's
    /// disc.
    pub fn reference_direction(mapping: EnvMapping, s: f64, t: f64) -> Option<(DVec3, f64)> {
        match mapping {
            EnvMapping::Equirectangular => {
                let (phi, theta) = (2.0 * PI64 * s, PI64 * t);
                let d = DVec3::new(phi.sin() * theta.sin(), theta.cos(), -phi.cos() * theta.sin());
                Some((d, 2.0 * PI64 * PI64 * theta.sin()))
            }
            EnvMapping::Angular => {
                let (u, v) = (2.0 * s - 1.0, 1.0 - 2.0 * t);
                let r = u.hypot(v);
                if r > 1.0 {
                    return None;
                }
                let theta = PI64 * r;
                let k = if r > 0.0 { theta.sin() / r } else { PI64 };
                Some((DVec3::new(k * u, k * v, -theta.cos()), 4.0 * PI64 * k))
            }
        }
    }

    /// R_y(α) in f64: right-handed about +Y.
    pub fn rotate_y(d: DVec3, deg: f64) -> DVec3 {
        let (s, c) = deg.to_radians().sin_cos();
        DVec3::new(d.x * c + d.z * s, d.y, -d.x * s + d.z * c)
    }

    /// The reference inverse of [`reference_direction`]: image coordinates of a map-space
    /// direction.
    pub fn reference_st(mapping: EnvMapping, m: DVec3) -> [f64; 2] {
        match mapping {
            EnvMapping::Equirectangular => {
                let s = m.x.atan2(-m.z) / (2.0 * PI64);
                [s - s.floor(), m.y.clamp(-1.0, 1.0).acos() / PI64]
            }
            EnvMapping::Angular => {
                let sin_theta = m.x.hypot(m.y);
                let theta = sin_theta.atan2(-m.z);
                let k = if sin_theta > 0.0 { theta / (PI64 * sin_theta) } else { 0.0 };
                [(1.0 + k * m.x) / 2.0, (1.0 - k * m.y) / 2.0]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::reference::reference_direction;
    use super::*;
    use crate::sampler::Sampler;

    #[test]
    fn fast_atan2_is_within_4e_7_of_f64_everywhere() {
        // Random points of every octant and scale, the axes, the diagonals and the zeros.
        let mut rng = Sampler::new(7, 0, 0);
        let mut cases: Vec<(f32, f32)> = vec![
            (0.0, 1.0),
            (1.0, 0.0),
            (0.0, -1.0),
            (-1.0, 0.0),
            (1.0, 1.0),
            (-1.0, 1.0),
            (1.0, -1.0),
            (-1.0, -1.0),
            (1e-30, 1.0),
            (1.0, 1e-30),
            (3.0, -1e-20),
            (0.0, 0.0),
        ];
        for _ in 0..200_000 {
            let [u, v] = rng.next_2d();
            let [w, z] = rng.next_2d();
            let scale = 10f32.powf(12.0 * w - 6.0);
            cases.push(((2.0 * u - 1.0) * scale, (2.0 * v - 1.0) * scale * (4.0 * z)));
        }
        let mut worst = 0.0f64;
        for (y, x) in cases {
            let exact = f64::from(y).atan2(f64::from(x));
            worst = worst.max((f64::from(atan2(y, x)) - exact).abs());
        }
        assert!(worst < 4e-7, "largest error {worst:e} rad");
    }

    #[test]
    fn mapping_matches_reference_and_round_trips() {
        let mut s = Sampler::new(15, 0, 0);
        for mapping in [EnvMapping::Equirectangular, EnvMapping::Angular] {
            for _ in 0..10_000 {
                let [a, b] = s.next_2d();
                // Stay off the poles / rim where φ or the direction of approach is ill-defined.
                let st = [0.01 + 0.98 * a, 0.01 + 0.98 * b];
                let Some((reference, jac_ref)) =
                    reference_direction(mapping, f64::from(st[0]), f64::from(st[1]))
                else {
                    assert!(mapping.st_to_direction(st).is_none());
                    continue;
                };
                let d = mapping.st_to_direction(st).unwrap();
                assert!((d.as_dvec3() - reference).length() < 1e-5, "{mapping:?} {st:?}: {d} vs {reference}");
                let back = mapping.direction_to_st(d);
                assert!(
                    (back[0] - st[0]).abs() < 1e-5 && (back[1] - st[1]).abs() < 1e-5,
                    "{mapping:?}: {st:?} -> {back:?}"
                );
                let jac = f64::from(mapping.jacobian(d));
                assert!(
                    (jac - jac_ref).abs() < 1e-4 * jac_ref.max(1.0),
                    "{mapping:?} {st:?}: {jac} vs {jac_ref}"
                );
                // And the Jacobian is that of the implementation's own map: |∂d/∂s × ∂d/∂t|,
                // by central differences (away from the angular rim, where d is not smooth).
                let h = 1e-3_f32;
                let f = |ds: f32, dt: f32| mapping.st_to_direction([st[0] + ds, st[1] + dt]);
                if let (Some(sp), Some(sm), Some(tp), Some(tm)) =
                    (f(h, 0.0), f(-h, 0.0), f(0.0, h), f(0.0, -h))
                {
                    let numeric = ((sp - sm) / (2.0 * h)).cross((tp - tm) / (2.0 * h)).length();
                    assert!(
                        (f64::from(numeric) - jac).abs() < 2e-2 * jac.max(1.0),
                        "{mapping:?} {st:?}: {numeric} vs {jac}"
                    );
                }
            }
        }
    }

    /// The factors are proportional to texel solid angles: summed with the mapping's constant
    /// (dω = 2π² · factor · ds dt equirectangular, 4π · factor · ds dt angular) they cover the
    /// sphere, 4π, up to the midpoint rule's error (a row's sin θ at its centre; sub-texel
    /// quadrature at the angular rim), which shrinks with the resolution.
    #[test]
    fn solid_angle_factors_cover_the_sphere() {
        let sphere = 4.0 * std::f64::consts::PI;
        for (mapping, w, h, tol) in [
            (EnvMapping::Equirectangular, 64, 32, 1e-3),
            (EnvMapping::Angular, 64, 64, 1e-3),
            (EnvMapping::Angular, 7, 7, 2e-2),
        ] {
            let factors = solid_angle_factors(mapping, w, h);
            assert_eq!(factors.len(), w * h);
            assert!(factors.iter().all(|&f| f.is_finite() && f >= 0.0), "{mapping:?} {w}x{h}");
            let constant = match mapping {
                EnvMapping::Equirectangular => 2.0 * std::f64::consts::PI.powi(2),
                EnvMapping::Angular => 4.0 * std::f64::consts::PI,
            };
            let total: f64 = factors.iter().map(|&f| f64::from(f)).sum::<f64>() * constant / (w * h) as f64;
            eprintln!("{mapping:?} {w}x{h}: Σ dω = {total:.6} (4π = {sphere:.6})");
            assert!((total / sphere - 1.0).abs() < tol, "{mapping:?} {w}x{h}: {total} vs 4π");
        }
        // Angular corners lie wholly outside the disc; the centre texel of an odd map is r ≈ 0.
        let f = solid_angle_factors(EnvMapping::Angular, 8, 8);
        assert_eq!((f[0], f[7], f[56], f[63]), (0.0, 0.0, 0.0, 0.0));
        let f = solid_angle_factors(EnvMapping::Angular, 9, 9);
        assert!((f64::from(f[40]) - std::f64::consts::PI).abs() < 1e-2, "{}", f[40]);
    }
}
