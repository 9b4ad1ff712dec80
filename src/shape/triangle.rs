//! Watertight ray–triangle intersection (Woop, Benthin, Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2013, in the form pbrt-v4 uses, §6.5.3 and §6.8.7 of its book).
//!
//! The ray is made the +z axis of a sheared frame: its largest direction component becomes z,
//! and a shear sends the direction to (0, 0, 1). In that frame the hit test is three 2-D edge
//! functions at the origin, each computed from only the two vertices of its edge, so two
//! triangles sharing an edge evaluate that edge's function from the same two numbers, and a
//! ray can never slip between them. Edge values that come out exactly zero are recomputed in
//! f64, as f32 products may underflow to zero where the exact value is not.
//!
//! The permutation and shear depend only on the ray, so [`ShearedRay`] computes them once
//! per ray and mesh instance.

use glam::{DVec3, Vec3};

use super::hit::gamma;

/// A ray in the sheared frame of the watertight test.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ShearedRay {
    o: Vec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

/// A triangle hit in the ray's parameter and barycentrics (`b[i]` weights vertex `i`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TriangleHit {
    pub t: f32,
    pub b: [f32; 3],
    /// Conservative bound of |t − exact t| (pbrt's δt).
    pub t_error: f32,
}

impl ShearedRay {
    /// The sheared frame of the ray `o + t·d` (`d` need not be unit; t is kept).
    #[inline]
    pub(crate) fn new(o: Vec3, d: Vec3) -> Self {
        let a = d.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let mut kx = if kz == 2 { 0 } else { kz + 1 };
        let mut ky = if kx == 2 { 0 } else { kx + 1 };
        // A negative z would mirror the frame; swapping x and y keeps the winding.
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let dz = d[kz];
        Self { o, kx, ky, kz, sx: -d[kx] / dz, sy: -d[ky] / dz, sz: 1.0 / dz }
    }

    /// The hit with the triangle `p` at t ∈ (δt, t_max] (δt its error bound), or None.
    #[inline(always)]
    pub(crate) fn intersect(&self, p: &[Vec3; 3], t_max: f32) -> Option<TriangleHit> {
        // Translate to the ray origin, permute, shear x and y.
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let q0 = p[0] - self.o;
        let q1 = p[1] - self.o;
        let q2 = p[2] - self.o;
        let (mut z0, mut z1, mut z2) = (q0[kz], q1[kz], q2[kz]);
        let x0 = q0[kx] + self.sx * z0;
        let y0 = q0[ky] + self.sy * z0;
        let x1 = q1[kx] + self.sx * z1;
        let y1 = q1[ky] + self.sy * z1;
        let x2 = q2[kx] + self.sx * z2;
        let y2 = q2[ky] + self.sy * z2;

        // Edge functions: e_i belongs to the edge opposite vertex i.
        let mut e0 = x1 * y2 - y1 * x2;
        let mut e1 = x2 * y0 - y2 * x0;
        let mut e2 = x0 * y1 - y0 * x1;
        if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
            let edge =
                |xa: f32, ya: f32, xb: f32, yb: f32| (xa as f64 * yb as f64 - ya as f64 * xb as f64) as f32;
            e0 = edge(x1, y1, x2, y2);
            e1 = edge(x2, y2, x0, y0);
            e2 = edge(x0, y0, x1, y1);
        }
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 {
            return None;
        }

        // |Sx|, |Sy| ≤ 1 (z is the largest direction component), so the shear terms are at
        // most the unscaled |z|: the x, y error terms must use it, not the scaled z as pbrt does
        // — which is equivalent for unit directions only, and a mapped instance's direction is
        // any length (a mesh scaled by 10⁶ has |d| = 10⁻⁶ in object space and would lose every
        // hit to a bound 10¹² too large).
        let max_z_raw = z0.abs().max(z1.abs()).max(z2.abs());

        // Scaled distance, range-checked before the division.
        z0 *= self.sz;
        z1 *= self.sz;
        z2 *= self.sz;
        let t_scaled = e0 * z0 + e1 * z1 + e2 * z2;
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
            return None;
        }
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;

        // Reject hits not provably in front of the origin. The bound is built from pbrt-v4's
        // terms for the rounding of the sheared coordinates (δx, δy, δz) and of the edge
        // functions (δe), combined differently. t = Σ eᵢzᵢ / Σ eᵢ is a weighted mean of the zᵢ,
        // and an error δᵢ in eᵢ moves it by exactly Σ δᵢ (zᵢ − t) / Σ eᵢ: what multiplies δe
        // is how far the zᵢ lie from t — their spread over the triangle, widened by
        // (1 + ρ)/(1 − ρ), ρ = 3δe/|det|, in case the exact weights are not all positive (the
        // exact ray passing just outside) — not their size: pbrt multiplies by max |zᵢ|, which
        // makes the bound of a small triangle seen from afar larger than t itself. Errors in the
        // zᵢ move the mean by at most δz, and evaluating it in f32 adds γ₇ of max |zᵢ|. When
        // ρ ≥ ½ the edge functions are mostly rounding (the triangle is below the resolution of
        // the ray's frame) and pbrt's size-based bound is kept.
        let max_z = z0.abs().max(z1.abs()).max(z2.abs());
        let delta_z = gamma(3) * max_z;
        let max_x = x0.abs().max(x1.abs()).max(x2.abs());
        let max_y = y0.abs().max(y1.abs()).max(y2.abs());
        let delta_x = gamma(5) * (max_x + max_z_raw);
        let delta_y = gamma(5) * (max_y + max_z_raw);
        let delta_e = 2.0 * (gamma(2) * max_x * max_y + delta_y * max_x + delta_x * max_y);
        let rho = 3.0 * delta_e * inv_det.abs();
        let reach = if rho < 0.5 {
            (z0.max(z1).max(z2) - z0.min(z1).min(z2) + 2.0 * delta_z) * (1.0 + rho) / (1.0 - rho)
        } else {
            max_z
        };
        let t_error = (gamma(7) * max_z + delta_z + rho * reach) * (1.0 + gamma(4));
        if t <= t_error {
            return None;
        }
        Some(TriangleHit { t, b: [e0 * inv_det, e1 * inv_det, e2 * inv_det], t_error })
    }
}

/// The hit point from barycentrics and its error bound per axis (pbrt-v4: γ₇ Σ|bᵢ pᵢ|), in
/// the triangle's own space, in f64 (the bound covers the f32 barycentrics' errors).
#[inline]
pub(crate) fn barycentric_point(p: &[Vec3; 3], b: [f32; 3]) -> (DVec3, DVec3) {
    let w = |i: usize| p[i].as_dvec3() * b[i] as f64;
    let point = w(0) + w(1) + w(2);
    let abs_sum = w(0).abs() + w(1).abs() + w(2).abs();
    (point, abs_sum * gamma(7) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_inside_misses_outside_and_rejects_behind() {
        let tri = [Vec3::new(0.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 1.0), Vec3::new(0.0, 1.0, 1.0)];
        let r = ShearedRay::new(Vec3::new(0.25, 0.25, 0.0), Vec3::Z);
        let h = r.intersect(&tri, f32::INFINITY).unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!((h.b[0] - 0.5).abs() < 1e-6 && (h.b[1] - 0.25).abs() < 1e-6);
        assert!(h.t_error > 0.0 && h.t_error < 1e-5);
        assert!(r.intersect(&tri, 0.5).is_none(), "beyond t_max");
        let back = ShearedRay::new(Vec3::new(0.25, 0.25, 2.0), Vec3::Z);
        assert!(back.intersect(&tri, f32::INFINITY).is_none());
        let miss = ShearedRay::new(Vec3::new(0.75, 0.75, 0.0), Vec3::Z);
        assert!(miss.intersect(&tri, f32::INFINITY).is_none());
        // Either winding and a negative direction.
        let flipped = [tri[0], tri[2], tri[1]];
        let down = ShearedRay::new(Vec3::new(0.25, 0.25, 3.0), -Vec3::Z);
        assert!((down.intersect(&flipped, f32::INFINITY).unwrap().t - 2.0).abs() < 1e-6);
    }

    #[test]
    fn t_error_bounds_the_actual_error_and_direction_length_does_not_matter() {
        let mut s = crate::sampler::Sampler::new(8, 0, 0);
        let mut r = || s.next_f32();
        let (mut checked, mut loose) = (0, 0);
        for i in 0..20_000 {
            // Small triangles far from the ray origin and large ones near it.
            let far = if i % 2 == 0 { 1e4 } else { 1.0 };
            let c = Vec3::new(r(), r(), r()) * far;
            let size = if i % 3 == 0 { 1e-2 } else { 1.0 };
            let tri = [c, c + Vec3::new(r(), r(), r()) * size, c + Vec3::new(r(), r(), r()) * size];
            let o = Vec3::new(r(), r(), r()) * 0.1;
            let target = tri[0] * 0.3 + tri[1] * 0.3 + tri[2] * 0.4;
            let d = (target - o).normalize();
            let Some(h) = ShearedRay::new(o, d).intersect(&tri, f32::INFINITY) else { continue };
            // Exact t in f64 on the f32 data: the plane of the triangle.
            let [a, b, c] = tri.map(|v| v.as_dvec3());
            let n = (b - a).cross(c - a);
            let t = (a - o.as_dvec3()).dot(n) / d.as_dvec3().dot(n);
            assert!(
                (h.t as f64 - t).abs() <= h.t_error as f64,
                "t {} exact {t} bound {} tri {:?} o {:?} d {:?}",
                h.t,
                h.t_error,
                tri.map(|v| v.to_array()),
                o.to_array(),
                d.to_array()
            );
            // Grazing triangles have genuinely uncertain t; a centimetre triangle 10⁴ away is
            // below the resolution of the ray's frame.
            if h.t_error > 1e-3 * h.t.max(size) && !(far > 1.0 && size < 1.0) {
                loose += 1;
            }
            checked += 1;
            // The same ray with its direction scaled (a mapped instance): the same point. (Not
            // asked of a centimetre triangle 10⁴ away, where one ulp of the direction moves
            // the ray by a tenth of the triangle.)
            if far > 1.0 {
                continue;
            }
            for k in [1e-6f32, 1e6] {
                let hk = ShearedRay::new(o, d * k).intersect(&tri, f32::INFINITY).unwrap();
                assert!((hk.t * k - h.t).abs() <= h.t_error + hk.t_error * k, "{k}: {hk:?} vs {h:?}");
            }
        }
        assert!(checked > 15_000, "{checked}");
        assert!(loose * 33 < checked, "the bound should be useful: {loose} of {checked} loose");
    }

    #[test]
    fn shared_edge_is_hit_by_at_least_one_side() {
        // Two triangles sharing the diagonal of a quad; rays exactly through the diagonal.
        let a = Vec3::new(0.1, 0.3, 0.0);
        let b = Vec3::new(0.9, 0.7, 0.0);
        let t0 = [a, b, Vec3::new(0.0, 1.0, 0.0)];
        let t1 = [b, a, Vec3::new(1.0, 0.0, 0.0)];
        let mut s = crate::sampler::Sampler::new(3, 0, 0);
        for _ in 0..10_000 {
            let [u, v] = s.next_2d();
            let target = a + (b - a) * u;
            let o = Vec3::new(v * 4.0 - 2.0, s.next_f32() * 4.0 - 2.0, 1.0 + s.next_f32());
            let r = ShearedRay::new(o, target - o);
            let hits = [&t0, &t1].iter().filter(|t| r.intersect(t, f32::INFINITY).is_some()).count();
            assert!(hits >= 1, "ray through the shared edge at {target} slipped through");
        }
    }
}
