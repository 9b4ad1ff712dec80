//! The smooth dielectric boundary (Mitsuba 3's `dielectric`): a delta reflection and a delta
//! refraction, one of them chosen with its Fresnel probability so that the path weight is 1
//! for a reflection and (n_o/n_i)² for a refraction — the radiance scaling of a camera path
//! that crosses from the side of `wo` (index n_o) into the side of `wi` (index n_i).

use super::BsdfSample;
use super::fresnel::fresnel_dielectric;
use crate::color::Rgb;
use glam::Vec3;

/// Mirror reflection about the local normal +z.
#[inline]
pub fn reflect(wo: Vec3) -> Vec3 {
    Vec3::new(-wo.x, -wo.y, wo.z)
}

/// Reflection with probability R(cos θ_o), else refraction by Snell's law (the tangential
/// part shrinks by n_o/n_i); `u_lobe` makes the choice. `None` only at exactly grazing `wo`.
///
/// `pdf` is the discrete probability of the chosen lobe (R or 1 − R), not a density.
#[inline]
pub fn sample(eta: f32, wo: Vec3, u_lobe: f32) -> Option<BsdfSample> {
    if wo.z == 0.0 {
        return None;
    }
    let f = fresnel_dielectric(wo.z, eta);
    if u_lobe < f.r {
        return Some(BsdfSample {
            wi: reflect(wo),
            weight: Rgb::ONE,
            pdf: f.r,
            delta: true,
            transmitted: false,
        });
    }
    // Refract: the tangential part is −wo's times n_o/n_i, the normal part is cos θ_t.
    let wi = Vec3::new(-f.eta_ti * wo.x, -f.eta_ti * wo.y, f.cos_t);
    Some(BsdfSample {
        wi,
        weight: Rgb::splat(f.eta_ti * f.eta_ti),
        pdf: 1.0 - f.r,
        delta: true,
        transmitted: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snell_and_tir() {
        for eta in [1.5_f32, 1.0 / 1.5, 1.33] {
            for &(x, z) in &[(0.0, 1.0), (0.5, 0.8), (0.9, 0.2), (0.3, -0.95), (0.6, -0.8), (0.99, -0.1)] {
                let wo = Vec3::new(x, 0.2 * x, z).normalize();
                // u_lobe = 1⁻ refracts whenever R < 1.
                let s = sample(eta, wo, 1.0_f32.next_down()).unwrap();
                let (n_o, n_i) = if wo.z > 0.0 { (1.0, eta) } else { (eta, 1.0) };
                let sin_o = (1.0 - wo.z * wo.z).sqrt();
                if n_o * sin_o >= n_i {
                    // Beyond the critical angle: total internal reflection, weight 1.
                    assert!(!s.transmitted && s.pdf == 1.0 && s.wi == reflect(wo), "η = {eta}, wo = {wo}");
                    continue;
                }
                assert!(s.transmitted && s.delta);
                assert!((s.wi.length() - 1.0).abs() < 1e-5);
                assert!(s.wi.z * wo.z < 0.0, "refraction crosses the surface");
                let sin_i = (1.0 - s.wi.z * s.wi.z).sqrt();
                assert!(
                    (n_o * sin_o - n_i * sin_i).abs() < 1e-5,
                    "Snell: η = {eta}, wo = {wo}, wi = {}",
                    s.wi
                );
                // wi lies in the plane of wo and n, on the opposite tangential side.
                assert!(wo.cross(Vec3::Z).dot(s.wi).abs() < 1e-5 && wo.x * s.wi.x <= 0.0);
                assert!((s.weight.x - (n_o / n_i).powi(2)).abs() < 1e-5);
                let r = sample(eta, wo, 0.0).unwrap();
                assert!(!r.transmitted && r.wi == reflect(wo) && r.weight == Rgb::ONE);
                assert!((r.pdf + s.pdf - 1.0).abs() < 1e-6);
            }
        }
        assert!(sample(1.5, Vec3::X, 0.5).is_none());
    }
}
