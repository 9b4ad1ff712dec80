//! Ray intersection of the analytic shapes in their object space, in f64.
//!
//! The world ray (f32) is mapped into object space in f64, where the quadratic of a sphere
//! and the slabs of a box lose nothing noticeable even for a shape far from the origin or a
//! ray that starts a rounding error off its surface: f64's 53 bits leave the f32 result's
//! rounding as the dominant error, which keeps the bounds tight. The one exception is the
//! axis-aligned cuboid, intersected in world space by the medium's own box test
//! ([`crate::geometry::Aabb::intersect`]) so that surfaces and media agree bit for bit on
//! where a box begins and ends.

use glam::{DVec3, Vec2, Vec3};

use crate::geometry::{Aabb, Ray};

/// Relative rounding allowance of the f64 computations here (a few hundred f64 ulps: the
/// operation counts are small, so this is generous).
pub(crate) const F64_SLACK: f64 = 1e-13;

/// An analytic hit in object space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LocalHit {
    /// Ray parameter (a world distance).
    pub t: f64,
    /// Bound of the error of `t` from the f64 arithmetic.
    pub t_error: f64,
    /// Object-space point, exactly on the surface up to f64 rounding.
    pub p: DVec3,
    /// Object-space unit normal.
    pub n: DVec3,
    /// Surface parameterization.
    pub uv: Vec2,
}

/// `u ∈ [0, 1)` of the azimuth of (x, y).
#[inline]
fn azimuth_u(x: f64, y: f64) -> f32 {
    let phi = y.atan2(x);
    let u = if phi < 0.0 { phi + std::f64::consts::TAU } else { phi } / std::f64::consts::TAU;
    (u as f32).min(1.0f32.next_down())
}

/// The nearest root of the sphere `|p| = r` on the ray `o + t·d` that `accept` takes
/// (accept gets t and its error bound; it decides the interval, in f32 as the caller reports).
pub(crate) fn sphere(o: DVec3, d: DVec3, r: f64, accept: impl Fn(f64, f64) -> bool) -> Option<LocalHit> {
    let a = d.length_squared();
    let b = o.dot(d); // half of the usual b
    // (b² − ac)/a as r² − |f|², f the foot of the perpendicular from the centre on the line:
    // no cancellation between two large squares when the origin is far away.
    let f = o - d * (b / a);
    let f2 = f.length_squared();
    let disc = r * r - f2;
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let c = o.length_squared() - r * r;
    let sqrt_disc = (a * disc).sqrt();
    let q = -(b + sqrt_disc.copysign(b));
    let (mut t0, mut t1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    // Error: the f64 rounding of |f|² and of the roots; a grazing ray's roots move by the
    // square root of the discriminant's error.
    let scale = o.length() + r;
    let delta_disc = F64_SLACK * scale * scale;
    let graze = delta_disc / ((disc + delta_disc).sqrt() + disc.sqrt()) / a.sqrt();
    let t_error = F64_SLACK * scale / a.sqrt() + graze;
    for t in [t0, t1] {
        if accept(t, t_error) {
            let p = o + d * t;
            // Re-project onto the sphere: the point's error becomes f64 rounding alone.
            let p = p * (r / p.length());
            let n = p / r;
            let v = ((n.z.clamp(-1.0, 1.0)).acos() / std::f64::consts::PI) as f32;
            return Some(LocalHit { t, t_error, p, n, uv: Vec2::new(azimuth_u(p.x, p.y), v) });
        }
    }
    None
}

/// The hit of the plane z = 0 inside the square [−1, 1]² (`disk`: the unit disk).
pub(crate) fn planar(o: DVec3, d: DVec3, disk: bool, accept: impl Fn(f64, f64) -> bool) -> Option<LocalHit> {
    if d.z == 0.0 {
        return None;
    }
    let t = -o.z / d.z;
    let t_error = F64_SLACK * t.abs();
    if !accept(t, t_error) {
        return None;
    }
    let mut p = o + d * t;
    p.z = 0.0;
    let uv = if disk {
        let r2 = p.x * p.x + p.y * p.y;
        if r2 > 1.0 {
            return None;
        }
        Vec2::new(azimuth_u(p.x, p.y), r2.sqrt() as f32)
    } else {
        if p.x.abs() > 1.0 || p.y.abs() > 1.0 {
            return None;
        }
        Vec2::new(((p.x + 1.0) * 0.5) as f32, ((p.y + 1.0) * 0.5) as f32)
    };
    Some(LocalHit { t, t_error, p, n: DVec3::Z, uv })
}

/// The face point of a hit on the cube [−1, 1]³ at `t` on face `axis` with outward sign `sign`.
fn cube_face(o: DVec3, d: DVec3, t: f64, t_error: f64, axis: usize, sign: f64) -> LocalHit {
    let mut p = (o + d * t).clamp(DVec3::NEG_ONE, DVec3::ONE);
    p[axis] = sign;
    let mut n = DVec3::ZERO;
    n[axis] = sign;
    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
    let uv = Vec2::new(((p[a] + 1.0) * 0.5) as f32, ((p[b] + 1.0) * 0.5) as f32);
    LocalHit { t, t_error, p, n, uv }
}

/// The entering or, failing that, the exiting hit of the cube [−1, 1]³.
pub(crate) fn cube(o: DVec3, d: DVec3, accept: impl Fn(f64, f64) -> bool) -> Option<LocalHit> {
    let (mut near, mut far) = (f64::NEG_INFINITY, f64::INFINITY);
    let (mut near_axis, mut far_axis) = (0, 0);
    for axis in 0..3 {
        if d[axis] == 0.0 {
            if o[axis].abs() > 1.0 {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[axis];
        let (mut t0, mut t1) = ((-1.0 - o[axis]) * inv, (1.0 - o[axis]) * inv);
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        if t0 > near {
            near = t0;
            near_axis = axis;
        }
        if t1 < far {
            far = t1;
            far_axis = axis;
        }
    }
    if near.is_nan() || far.is_nan() || near > far {
        return None;
    }
    let t_error = F64_SLACK * (o.abs().max_element() + 1.0) / d.length();
    if near.is_finite() && accept(near, t_error) {
        return Some(cube_face(o, d, near, t_error, near_axis, -d[near_axis].signum()));
    }
    if far.is_finite() && accept(far, t_error) {
        return Some(cube_face(o, d, far, t_error, far_axis, d[far_axis].signum()));
    }
    None
}

/// A hit on an axis-aligned box found by [`Aabb::intersect`] itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BoxHit {
    pub t: f32,
    pub axis: usize,
    /// Outward normal sign on `axis`.
    pub sign: f32,
}

/// The entering hit of `b` when its t lies in (t_min, t_max), else the exiting one: exactly
/// the t values `Aabb::intersect` computes.
pub(crate) fn aligned_box(b: &Aabb, ray: &Ray, t_min: f32, t_max: f32) -> Option<BoxHit> {
    // `Aabb::intersect`'s slab test in one pass, remembering which slab set each end: the same
    // arithmetic per axis, and max/min are exact whatever their order, so t is bit for bit
    // what the medium's own box test computes. The first axis that attains an end names it.
    // Plain arrays (not glam's indexing) let the three axes unroll.
    let (o, d) = (ray.o.to_array(), ray.d.to_array());
    let (lo, hi) = (b.min.to_array(), b.max.to_array());
    let (mut t0, mut t1) = (t_min, t_max);
    // The axis that set each end (3: none yet) and whether the ray runs towards −axis there.
    let (mut near_axis, mut far_axis) = (3usize, 3usize);
    let (mut near_neg, mut far_neg) = (false, false);
    for axis in 0..3 {
        if d[axis] == 0.0 {
            if o[axis] < lo[axis] || o[axis] > hi[axis] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[axis];
        let (mut near, mut far) = ((lo[axis] - o[axis]) * inv, (hi[axis] - o[axis]) * inv);
        let neg = near > far;
        if neg {
            std::mem::swap(&mut near, &mut far);
        }
        if near > t0 {
            t0 = near;
            near_axis = axis;
            near_neg = neg;
        }
        if far < t1 {
            t1 = far;
            far_axis = axis;
            far_neg = neg;
        }
        if t0 > t1 {
            return None;
        }
    }
    // Entering across the near slab's face: its outward normal points against the ray.
    if t0 > t_min && t0 < t_max && near_axis < 3 {
        return Some(BoxHit { t: t0, axis: near_axis, sign: if near_neg { 1.0 } else { -1.0 } });
    }
    if t1 < t_max && t1 > t_min && far_axis < 3 {
        return Some(BoxHit { t: t1, axis: far_axis, sign: if far_neg { -1.0 } else { 1.0 } });
    }
    None
}

/// The world point and its error bound of a hit `h` on the axis-aligned box `b` of `ray`.
pub(crate) fn aligned_box_point(b: &Aabb, ray: &Ray, h: &BoxHit) -> (Vec3, Vec3) {
    use super::hit::gamma;
    let dt = ray.d * h.t;
    let mut p = (ray.o + dt).clamp(b.min, b.max);
    p[h.axis] = if h.sign > 0.0 { b.max[h.axis] } else { b.min[h.axis] };
    // o + d·t: t carries γ₃ relative error from the slab (two roundings and a reciprocal),
    // the product and sum two more; the face coordinate is exact.
    let mut err = (ray.o.abs() + dt.abs()) * gamma(5);
    err[h.axis] = 0.0;
    (p, err)
}

/// The uv of a point on face `axis` of the box `b`.
pub(crate) fn aligned_box_uv(b: &Aabb, p: Vec3, axis: usize) -> Vec2 {
    let l = b.to_local(p);
    Vec2::new(l[(axis + 1) % 3], l[(axis + 2) % 3])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn any(t: f64, e: f64) -> bool {
        t > e
    }

    #[test]
    fn sphere_roots_match_closed_form() {
        let o = DVec3::new(0.0, 0.0, -5.0);
        let h = sphere(o, DVec3::Z, 2.0, any).unwrap();
        assert!((h.t - 3.0).abs() < 1e-12 && (h.p - DVec3::new(0.0, 0.0, -2.0)).length() < 1e-12);
        assert_eq!(h.n, DVec3::new(0.0, 0.0, -1.0));
        // From inside: the far root.
        let h = sphere(DVec3::ZERO, DVec3::X * 2.0, 1.0, any).unwrap();
        assert!((h.t - 0.5).abs() < 1e-12);
        // A far origin loses nothing: the hit is at 1e6 − 1.
        let h = sphere(DVec3::new(0.3, 0.0, -1e6), DVec3::Z, 1.0, any).unwrap();
        assert!((h.t - (1e6 - (1.0f64 - 0.09).sqrt())).abs() < 1e-8, "{}", h.t);
        assert!(sphere(DVec3::new(1.5, 0.0, -5.0), DVec3::Z, 1.0, any).is_none());
    }

    #[test]
    fn planar_and_cube_match_closed_form() {
        let h = planar(DVec3::new(0.5, -0.5, 2.0), DVec3::new(0.0, 0.0, -2.0), false, any).unwrap();
        assert_eq!((h.t, h.p), (1.0, DVec3::new(0.5, -0.5, 0.0)));
        assert!(planar(DVec3::new(0.8, 0.8, 2.0), -DVec3::Z, true, any).is_none(), "outside the disk");
        assert!(planar(DVec3::new(0.8, 0.8, 2.0), -DVec3::Z, false, any).is_some(), "inside the square");
        let h = cube(DVec3::new(0.2, 0.1, -3.0), DVec3::Z, any).unwrap();
        assert_eq!((h.t, h.n), (2.0, DVec3::NEG_Z));
        let h = cube(DVec3::ZERO, DVec3::new(-1.0, 0.0, 0.0), any).unwrap();
        assert_eq!((h.t, h.n), (1.0, DVec3::NEG_X));
    }

    #[test]
    fn aligned_box_equals_aabb_intersect_bit_for_bit() {
        let b = Aabb::new(Vec3::new(-0.3, 1.1, 2.0), Vec3::new(0.7, 1.9, 3.3));
        let mut s = crate::sampler::Sampler::new(11, 0, 0);
        let mut hits = 0;
        for _ in 0..20_000 {
            let o = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 6.0 - 2.0;
            let ray = Ray::new(o, crate::sampling::sample_uniform_sphere(s.next_2d()));
            let Some((t0, t1)) = b.intersect(&ray, 0.0, f32::INFINITY) else {
                assert!(aligned_box(&b, &ray, 0.0, f32::INFINITY).is_none());
                continue;
            };
            let h = aligned_box(&b, &ray, 0.0, f32::INFINITY).unwrap();
            if t0 > 0.0 {
                assert_eq!(h.t.to_bits(), t0.to_bits());
                let far = aligned_box(&b, &ray, h.t, f32::INFINITY).unwrap();
                assert_eq!(far.t.to_bits(), t1.to_bits(), "continuing at t finds the far face");
                hits += 1;
            } else {
                assert_eq!(h.t.to_bits(), t1.to_bits());
            }
        }
        assert!(hits > 300, "{hits}");
    }
}
