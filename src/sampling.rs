//! Warps from uniform numbers to directions, in one place (pbrt-v4's `util/sampling.h` is the
//! model, `mmp/pbrt-v4: src/pbrt/util/sampling.h`).
//!
//! Every warp takes its uniforms `u ∈ [0, 1)ⁿ` — never a random stream — so that it is
//! deterministic and can be inverted: a warp comes as `sample_*` with its density and an
//! `invert_*` that returns the `u` a direction came from, and the tests check the round trip
//! and, by χ², that the samples follow the stated density.
//!
//! | warp | density per sr | inverse |
//! |------|----------------|---------|
//! | [`sample_uniform_sphere`] | [`UNIFORM_SPHERE_PDF`] = 1/(4π) | [`invert_uniform_sphere`] |
//! | [`direction_about_axis`] (cos θ given, φ = 2πu) | p(cos θ)/(2π) | [`invert_direction_about_axis`] |

use glam::Vec3;
use std::f32::consts::PI;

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

/// The unit direction at polar cosine `cos_theta` from the unit `axis` and azimuth φ = 2πu
/// about it, φ measured in the frame `(b₁, b₂) = axis.any_orthonormal_pair()`: the second half
/// of every sampler that draws cos θ by its own law and φ uniformly (the phase functions).
///
/// Since dω = d(cos θ) dφ = 2π d(cos θ) du, a density p(cos θ) of the polar cosine becomes
/// p(cos θ)/(2π) per steradian. The result is normalised because the frame's rounding leaves
/// it a few ulp off unit length.
#[inline]
pub fn direction_about_axis(axis: Vec3, cos_theta: f32, u: f32) -> Vec3 {
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let (sin_phi, cos_phi) = (2.0 * PI * u).sin_cos();
    let (b1, b2) = axis.any_orthonormal_pair();
    (b1 * (sin_theta * cos_phi) + b2 * (sin_theta * sin_phi) + axis * cos_theta).normalize()
}

/// The `u ∈ [0, 1)` of the azimuth of `dir` about `axis`, in the frame of
/// [`direction_about_axis`] (whose cos θ is simply `axis · dir`). The azimuth is arbitrary
/// when `dir = ±axis`.
#[inline]
pub fn invert_direction_about_axis(axis: Vec3, dir: Vec3) -> f32 {
    let (b1, b2) = axis.any_orthonormal_pair();
    let phi = dir.dot(b2).atan2(dir.dot(b1)) / (2.0 * PI);
    let u = if phi < 0.0 { phi + 1.0 } else { phi };
    u.min(1.0_f32.next_down())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;
    use crate::stats::TestFamily;
    use crate::stats::sphere::{SphereGrid, chi2_sphere};

    /// Axes used by the frame tests: axis-aligned (including −Z, a special case of glam's
    /// frame) and not.
    fn axes() -> [Vec3; 4] {
        [Vec3::Z, Vec3::NEG_Z, Vec3::new(0.3, -0.5, 0.8).normalize(), Vec3::new(-1.0, 0.2, 0.01).normalize()]
    }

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

    /// χ² of uniform-sphere samples in a (θ, φ) grid about +Y, α = 0.01.
    #[test]
    fn chi2_uniform_sphere() {
        let mut fam = TestFamily::new(0.01, 1);
        let grid = SphereGrid::new(Vec3::Y, 16, 32);
        let p = chi2_sphere(
            &grid,
            1_000_000,
            21,
            |u| Some(sample_uniform_sphere(u)),
            |_| f64::from(UNIFORM_SPHERE_PDF),
        );
        fam.check("uniform sphere", p);
        fam.finish();
    }

    #[test]
    fn direction_about_axis_round_trip() {
        let mut s = Sampler::new(4, 0, 0);
        for axis in axes() {
            for _ in 0..10_000 {
                let [u0, u] = s.next_2d();
                let cos_theta = 2.0 * u0 - 1.0;
                let d = direction_about_axis(axis, cos_theta, u);
                assert!((d.length() - 1.0).abs() < 1e-5, "{axis}: |d| = {}", d.length());
                assert!((axis.dot(d) - cos_theta).abs() < 1e-5, "{axis}: {} vs {cos_theta}", axis.dot(d));
                if 1.0 - cos_theta * cos_theta > 1e-3 {
                    let du = (invert_direction_about_axis(axis, d) - u).abs();
                    assert!(du.min(1.0 - du) < 1e-4, "{axis}: u = {u}, du = {du}");
                }
            }
        }
    }

    /// With cos θ = 2u₀ − 1 uniform, [`direction_about_axis`] is uniform on the sphere whatever
    /// the axis: χ² on a (θ, φ) grid about an unrelated axis, α = 0.01 for the family.
    #[test]
    fn chi2_direction_about_axis() {
        let mut fam = TestFamily::new(0.01, axes().len());
        let grid = SphereGrid::new(Vec3::new(0.2, 1.0, -0.4), 16, 32);
        for (i, axis) in axes().into_iter().enumerate() {
            let p = chi2_sphere(
                &grid,
                200_000,
                40 + i as u64,
                |[u0, u]| Some(direction_about_axis(axis, 2.0 * u0 - 1.0, u)),
                |_| f64::from(UNIFORM_SPHERE_PDF),
            );
            fam.check(&format!("axis {axis}"), p);
        }
        fam.finish();
    }
}
