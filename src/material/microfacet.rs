//! The isotropic GGX (Trowbridge–Reitz) microfacet distribution with Smith masking, and the
//! sampling of its visible normals, in Mitsuba 3's conventions (`microfacet.h`): roughness α
//! is the slope scale of the distribution (α = roughness² in Disney's parametrization), and
//! the two-direction masking–shadowing term is the *separable* product G1(wo)·G1(wi) that
//! Mitsuba 3 uses, not the height-correlated form of pbrt-v4.
//!
//! Microfacet normals m live in the upper hemisphere (m.z > 0); a direction v sees the front
//! of a facet when v·m has the sign of v.z.

use glam::Vec3;
use std::f32::consts::PI;

/// GGX with roughness α (isotropic).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ggx {
    /// Roughness α > 0 (Mitsuba's `alpha`): the width of D in slope space; α → 0 is a mirror.
    pub alpha: f32,
}

impl Ggx {
    /// The distribution of normals D(m) per steradian, normalized so that ∫ D(m) cos θ_m dm = 1:
    /// D = 1 / (π α² cos⁴θ (1 + tan²θ/α²)²) = 1 / (π α² (sin²θ/α² + cos²θ)²), the second form
    /// free of the tan θ that overflows near the horizon. 0 for m.z ≤ 0.
    #[inline]
    pub fn d(&self, m: Vec3) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let s = (m.x * m.x + m.y * m.y) / a2 + m.z * m.z;
        1.0 / (PI * a2 * s * s)
    }

    /// Smith's masking G1(v, m) = 2 / (1 + √(1 + α² tan²θ_v)), with |tan θ_v| so that v may
    /// lie on either side; 0 when v sees the back of the facet m (v·m and v.z of opposite sign).
    #[inline]
    pub fn g1(&self, v: Vec3, m: Vec3) -> f32 {
        if v.dot(m) * v.z <= 0.0 {
            return 0.0;
        }
        let xy2 = v.x * v.x + v.y * v.y;
        if xy2 == 0.0 {
            return 1.0;
        }
        let a2_tan2 = self.alpha * self.alpha * xy2 / (v.z * v.z);
        2.0 / (1.0 + (1.0 + a2_tan2).sqrt())
    }

    /// G(wo, wi, m) = G1(wo, m)·G1(wi, m) (separable, as Mitsuba 3).
    #[inline]
    pub fn g(&self, wo: Vec3, wi: Vec3, m: Vec3) -> f32 {
        self.g1(wo, m) * self.g1(wi, m)
    }

    /// Samples a normal m from the distribution of normals visible from `v` (v.z > 0),
    /// D_v(m) = G1(v, m) max(0, v·m) D(m) / v.z, by the spherical-cap method of Dupuy &
    /// Benyoub, "Sampling Visible GGX Normals with Spherical Caps" (2023): stretch v to the
    /// α = 1 configuration (a hemisphere of normals), where the visible normals are the
    /// half-vectors between v and directions uniform on the cap z > −v.z; then unstretch.
    #[inline]
    pub fn sample_visible(&self, v: Vec3, u: [f32; 2]) -> Vec3 {
        let a = self.alpha;
        let vs = Vec3::new(a * v.x, a * v.y, v.z).normalize();
        // A direction uniform on the cap of the unit sphere above z = −vs.z.
        let (sin_phi, cos_phi) = (2.0 * PI * u[0]).sin_cos();
        let z = (1.0 - u[1]) * (1.0 + vs.z) - vs.z;
        let sin_theta = (1.0 - z * z).max(0.0).sqrt();
        let h = Vec3::new(sin_theta * cos_phi, sin_theta * sin_phi, z) + vs;
        // Normals transform by the inverse transpose of the stretch: back with (α, α, 1).
        Vec3::new(a * h.x, a * h.y, h.z.max(0.0)).normalize()
    }

    /// The density D_v(m) per steradian of m with which [`sample_visible`](Self::sample_visible)
    /// returns `m`, for v.z > 0.
    #[inline]
    pub fn pdf_visible(&self, v: Vec3, m: Vec3) -> f32 {
        let vm = v.dot(m);
        if vm <= 0.0 || v.z <= 0.0 {
            return 0.0;
        }
        self.g1(v, m) * vm * self.d(m) / v.z
    }
}

/// Mirror reflection of `wo` about the unit normal `m` (either sign of wo·m).
#[inline]
pub fn reflect(wo: Vec3, m: Vec3) -> Vec3 {
    2.0 * wo.dot(m) * m - wo
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::TestFamily;
    use crate::stats::sphere::{PolarBins, SphereGrid, chi2_with_probabilities};

    const ALPHAS: [f32; 5] = [0.05, 0.1, 0.3, 0.7, 1.5];

    fn views() -> [Vec3; 4] {
        [
            Vec3::Z,
            Vec3::new(0.6, 0.3, 0.74).normalize(),
            Vec3::new(-0.99, 0.05, 0.087).normalize(),
            Vec3::new(0.3, -0.999, 0.01).normalize(),
        ]
    }

    /// ∫ D cos θ_m dm = 1 and ∫ D_v dm = 1 (the second is the Smith normalization
    /// ∫ G1(v) ⟨v·m⟩ D dm = v.z), by Gauss–Legendre quadrature on a 90 × 8 grid about z with
    /// 4 × 4 sub-cells; both within 2e-4 (f32 evaluation of a peak of width α = 0.05, and the
    /// kink of ⟨v·m⟩ across cells).
    #[test]
    fn normalized_by_quadrature() {
        let grid = SphereGrid::with_bins(Vec3::Z, 90, 8, PolarBins::Theta);
        for alpha in ALPHAS {
            let ggx = Ggx { alpha };
            let total: f64 =
                grid.cell_probabilities(|m| f64::from(ggx.d(m) * m.z.max(0.0)), 4, 4).iter().sum();
            assert!((total - 1.0).abs() < 2e-4, "α = {alpha}: ∫ D cos = {total}");
            for v in views() {
                let total: f64 =
                    grid.cell_probabilities(|m| f64::from(ggx.pdf_visible(v, m)), 4, 4).iter().sum();
                assert!((total - 1.0).abs() < 2e-4, "α = {alpha}, v = {v}: ∫ D_v = {total}");
            }
        }
    }

    /// χ² of `sample_visible` against `pdf_visible` on a 36 × 36 grid about z (4 × 4
    /// quadrature sub-cells); 5·10⁵ samples per case; family-wise α = 0.01 over 20 cases.
    #[test]
    fn chi2_visible_normals() {
        let cases: Vec<(f32, Vec3)> = ALPHAS.iter().flat_map(|&a| views().map(move |v| (a, v))).collect();
        let mut fam = TestFamily::new(0.01, cases.len());
        for (i, (alpha, v)) in cases.into_iter().enumerate() {
            let ggx = Ggx { alpha };
            let grid = SphereGrid::with_bins(Vec3::Z, 36, 36, PolarBins::Theta);
            let probs = grid.cell_probabilities(|m| f64::from(ggx.pdf_visible(v, m)), 4, 4);
            let p = chi2_with_probabilities(&grid, &probs, 500_000, 200 + i as u64, |u| {
                let m = ggx.sample_visible(v, u);
                (ggx.pdf_visible(v, m) > 0.0).then_some(m)
            });
            fam.check(&format!("GGX α = {alpha}, v = {v}"), p);
        }
        fam.finish();
    }

    #[test]
    fn masking_limits() {
        let ggx = Ggx { alpha: 0.5 };
        let m = Vec3::Z;
        assert_eq!(ggx.g1(Vec3::Z, m), 1.0);
        // From above, a facet tilted away by more than 90° from v shows its back.
        let v = Vec3::new(0.6, 0.0, 0.8);
        assert_eq!(ggx.g1(v, Vec3::new(-0.9, 0.0, 0.3).normalize()), 0.0);
        // From below the visible facets are those with v·m < 0, masked as seen from −v.
        assert_eq!(ggx.g1(Vec3::NEG_Z, m), 1.0);
        assert_eq!(ggx.g1(-v, m), ggx.g1(v, m));
        assert_eq!(ggx.g1(Vec3::new(0.6, 0.0, -0.8), Vec3::new(0.9, 0.0, 0.3).normalize()), 0.0);
        // tan θ = 0.75, α tan θ = 0.375: G1 = 2/(1 + √1.140625).
        assert!((ggx.g1(v, m) - 2.0 / (1.0 + 1.140625_f32.sqrt())).abs() < 1e-6);
        assert_eq!(ggx.d(Vec3::NEG_Z), 0.0);
        assert!((ggx.d(Vec3::Z) - 1.0 / (PI * 0.25)).abs() < 1e-5);
    }
}
