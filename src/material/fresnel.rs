//! Fresnel reflectance of a smooth boundary: between two dielectrics, and from a dielectric
//! onto a conductor (complex index of refraction η + ik). Unpolarized light throughout.

use crate::color::Rgb;

/// The outcome of light meeting a smooth dielectric boundary at incidence cosine `cos_i`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DielectricFresnel {
    /// Reflectance R ∈ [0, 1]; 1 under total internal reflection. The transmittance is 1 − R.
    pub r: f32,
    /// Cosine of the refracted direction, signed opposite to `cos_i` (it lies on the other
    /// side); 0 under total internal reflection.
    pub cos_t: f32,
    /// n_incident / n_transmitted: the factor by which the tangential part of the direction
    /// shrinks on refraction, and whose square scales transported radiance.
    pub eta_ti: f32,
}

/// Fresnel reflectance of a dielectric boundary for unpolarized light.
///
/// `cos_i` is the cosine between the incident direction (pointing away from the surface) and
/// the normal n that points to the exterior: positive when the light meets the boundary from
/// the exterior. `eta` = n_interior / n_exterior, as everywhere in [`crate::material`].
///
/// R = (r_s² + r_p²)/2 with the amplitude ratios r_s = (n_i cos_i − n_t cos_t)/(n_i cos_i +
/// n_t cos_t) and r_p = (n_t cos_i − n_i cos_t)/(n_t cos_i + n_i cos_t), written with the
/// relative index so that only one division by η occurs.
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> DielectricFresnel {
    // Relative index as seen by the incident light: n_t / n_i.
    let eta_it = if cos_i >= 0.0 { eta } else { 1.0 / eta };
    let eta_ti = 1.0 / eta_it;
    let ci = cos_i.abs().min(1.0);
    // Snell: sin²θ_t = sin²θ_i · (n_i/n_t)².
    let cos_t_sq = 1.0 - (1.0 - ci * ci) * eta_ti * eta_ti;
    if cos_t_sq <= 0.0 {
        return DielectricFresnel { r: 1.0, cos_t: 0.0, eta_ti };
    }
    let ct = cos_t_sq.sqrt();
    // Dividing both amplitudes by n_i: r_s = (ci − η ct)/(ci + η ct), r_p = (η ci − ct)/(η ci + ct).
    let r_s = (ci - eta_it * ct) / (ci + eta_it * ct);
    let r_p = (eta_it * ci - ct) / (eta_it * ci + ct);
    let r = (0.5 * (r_s * r_s + r_p * r_p)).clamp(0.0, 1.0);
    DielectricFresnel { r, cos_t: -ct.copysign(cos_i), eta_ti }
}

/// Fresnel reflectance of a conductor with complex relative index η + ik, per RGB channel,
/// for light arriving at incidence cosine `cos_i` ∈ [0, 1] from the dielectric side.
///
/// The exact unpolarized form with a² + b² = |η̃² − sin²θ| and a = Re √(η̃² − sin²θ), where
/// η̃ = η + ik (Born & Wolf's notation as in pbrt-v3's `FrConductor`):
///
/// R_s = (a² + b² − 2a cos θ + cos²θ) / (a² + b² + 2a cos θ + cos²θ),
/// R_p = R_s · (cos²θ (a² + b²) − 2a cos θ sin²θ + sin⁴θ) / (cos²θ (a² + b²) + 2a cos θ sin²θ + sin⁴θ),
/// R = (R_s + R_p)/2. With η = 0, k = 1 (Mitsuba's `none` preset) R = 1 at every angle.
#[inline]
pub fn fresnel_conductor(cos_i: f32, eta: Rgb, k: Rgb) -> Rgb {
    Rgb::new(
        fresnel_conductor_1(cos_i, eta.x, k.x),
        fresnel_conductor_1(cos_i, eta.y, k.y),
        fresnel_conductor_1(cos_i, eta.z, k.z),
    )
}

/// [`fresnel_conductor`] for one channel.
#[inline]
fn fresnel_conductor_1(cos_i: f32, eta: f32, k: f32) -> f32 {
    let c = cos_i.clamp(0.0, 1.0);
    let c2 = c * c;
    let s2 = 1.0 - c2;
    let t = eta * eta - k * k - s2;
    let a2b2 = (t * t + 4.0 * eta * eta * k * k).max(0.0).sqrt();
    let a = (0.5 * (a2b2 + t)).max(0.0).sqrt();
    let (num_s, den_s) = (a2b2 + c2 - 2.0 * a * c, a2b2 + c2 + 2.0 * a * c);
    let r_s = if den_s > 0.0 { num_s / den_s } else { 1.0 };
    let (num_p, den_p) = (c2 * a2b2 + s2 * s2 - 2.0 * a * c * s2, c2 * a2b2 + s2 * s2 + 2.0 * a * c * s2);
    let r_p = if den_p > 0.0 { r_s * num_p / den_p } else { r_s };
    (0.5 * (r_s + r_p)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Complex numbers in f64, for an independent conductor Fresnel in the tests.
    #[derive(Clone, Copy)]
    struct C(f64, f64);
    impl C {
        fn add(self, o: C) -> C {
            C(self.0 + o.0, self.1 + o.1)
        }
        fn sub(self, o: C) -> C {
            C(self.0 - o.0, self.1 - o.1)
        }
        fn mul(self, o: C) -> C {
            C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
        }
        fn div(self, o: C) -> C {
            let d = o.0 * o.0 + o.1 * o.1;
            C((self.0 * o.0 + self.1 * o.1) / d, (self.1 * o.0 - self.0 * o.1) / d)
        }
        fn norm2(self) -> f64 {
            self.0 * self.0 + self.1 * self.1
        }
        /// Principal square root.
        fn sqrt(self) -> C {
            let r = self.norm2().sqrt();
            let re = ((r + self.0) / 2.0).max(0.0).sqrt();
            let im = ((r - self.0) / 2.0).max(0.0).sqrt().copysign(self.1);
            C(re, im)
        }
    }

    /// R from the complex amplitude ratios with cos θ_t = √(1 − sin²θ/η̃²) (pbrt-v4's form).
    fn conductor_reference(cos_i: f64, eta: f64, k: f64) -> f64 {
        let n = C(eta, k);
        let ci = C(cos_i, 0.0);
        let sin2 = C(1.0 - cos_i * cos_i, 0.0);
        let ct = C(1.0, 0.0).sub(sin2.div(n.mul(n))).sqrt();
        let r_parl = n.mul(ci).sub(ct).div(n.mul(ci).add(ct));
        let r_perp = ci.sub(n.mul(ct)).div(ci.add(n.mul(ct)));
        0.5 * (r_parl.norm2() + r_perp.norm2())
    }

    #[test]
    fn dielectric_normal_incidence_and_symmetry() {
        for eta in [1.5_f32, 1.0 / 1.5, 1.33, 2.4, 1.0] {
            let f = fresnel_dielectric(1.0, eta);
            let r0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
            assert!((f.r - r0).abs() < 1e-6, "η = {eta}: R(0°) = {} vs {r0}", f.r);
            assert_eq!(f.cos_t, -1.0);
            // From inside at normal incidence the same reflectance.
            assert!((fresnel_dielectric(-1.0, eta).r - r0).abs() < 1e-6);
        }
        // Reciprocity: R is the same seen from either side along a refracted pair.
        for cos_i in [0.9_f32, 0.5, 0.2, 0.05] {
            let f = fresnel_dielectric(cos_i, 1.5);
            let back = fresnel_dielectric(f.cos_t, 1.5);
            assert!((f.r - back.r).abs() < 1e-5, "{} vs {}", f.r, back.r);
            assert!((back.cos_t - cos_i).abs() < 1e-5);
        }
        // Grazing: everything reflects.
        assert!((fresnel_dielectric(0.0, 1.5).r - 1.0).abs() < 1e-6);
    }

    #[test]
    fn total_internal_reflection() {
        let eta = 1.5_f32;
        // Critical angle from inside: sin θ_c = 1/η.
        let cos_c = (1.0 - 1.0 / (eta * eta)).sqrt();
        let inside = fresnel_dielectric(-(cos_c - 1e-3), eta);
        assert_eq!((inside.r, inside.cos_t), (1.0, 0.0));
        let just_below = fresnel_dielectric(-(cos_c + 1e-3), eta);
        assert!(just_below.r < 1.0 && just_below.cos_t > 0.0);
        // Same with eta < 1 (a bubble): TIR for light arriving from the exterior.
        let bubble = fresnel_dielectric(0.5, 1.0 / eta);
        assert_eq!(bubble.r, 1.0);
    }

    #[test]
    fn conductor_matches_complex_arithmetic() {
        let cases = [(0.2, 3.9), (1.5, 7.6), (0.05, 5.3), (0.0, 1.0), (1.5, 0.0), (2.0, 0.5)];
        for (eta, k) in cases {
            for cos_i in [1.0, 0.9, 0.5, 0.2, 0.05, 0.001] {
                let got = f64::from(fresnel_conductor_1(cos_i as f32, eta as f32, k as f32));
                let want = conductor_reference(cos_i, eta, k);
                assert!((got - want).abs() < 2e-5, "η = {eta}, k = {k}, cos = {cos_i}: {got} vs {want}");
            }
            // Normal incidence: ((η − 1)² + k²) / ((η + 1)² + k²).
            let r0 = ((eta - 1.0_f64).powi(2) + k * k) / ((eta + 1.0).powi(2) + k * k);
            assert!((f64::from(fresnel_conductor_1(1.0, eta as f32, k as f32)) - r0).abs() < 1e-6);
        }
        // k = 0 is a dielectric seen from outside.
        for cos_i in [1.0, 0.7, 0.3] {
            let c = fresnel_conductor_1(cos_i, 1.5, 0.0);
            assert!((c - fresnel_dielectric(cos_i, 1.5).r).abs() < 1e-5);
        }
        assert_eq!(fresnel_conductor(0.3, Rgb::ZERO, Rgb::ONE), Rgb::ONE);
    }
}
