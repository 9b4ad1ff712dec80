//! What a ray meets on a surface, and how rays leave it again without meeting it twice.
//!
//! Every hit carries a conservative bound of the rounding error in its point (`p_error`) and
//! in its ray parameter (`t_error`), in the manner of pbrt-v4 (Pharr, Jakob, Humphreys,
//! *Physically Based Rendering*, 4th ed., §6.8): a spawned ray starts from a point pushed off
//! the surface along the normal by at least the point's error, so the surface it left lies
//! behind it; a ray that continues straight on (an index-matched boundary) restarts past the
//! hit's t by its error bound, so neither the surface nor a neighbouring triangle sharing the
//! crossing is found again.

use glam::{Vec2, Vec3};

use crate::geometry::Ray;

/// The unit roundoff of f32, 2⁻²⁴.
pub(crate) const UNIT_ROUNDOFF: f32 = f32::EPSILON * 0.5;

/// γₙ = n·u / (1 − n·u): bounds the relative error of n chained f32 operations (Higham).
#[inline(always)]
pub(crate) const fn gamma(n: i32) -> f32 {
    (n as f32 * UNIT_ROUNDOFF) / (1.0 - n as f32 * UNIT_ROUNDOFF)
}

/// How much shorter than the distance to its target [`SurfaceHit::spawn_ray_to`] stops
/// (relative): the target is itself a rounded surface point, often on an emitter that must
/// not occlude itself. pbrt-v4's `ShadowEpsilon`.
pub const SHADOW_EPSILON: f32 = 1e-4;

/// A ray's closest crossing with a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    /// Ray parameter of the hit: a world distance.
    pub t: f32,
    /// Index of the shape in its [`super::Shapes`].
    pub shape: u32,
    /// Triangle index within a mesh; 0 for analytic shapes.
    pub prim: u32,
    /// The hit point in world space.
    pub p: Vec3,
    /// Conservative bound of |p − exact point| per axis.
    pub p_error: Vec3,
    /// Unit geometric normal in world space, oriented as the shape defines it (outward for
    /// closed analytic shapes, e1 × e2 for triangles), never flipped towards the ray.
    pub n: Vec3,
    /// Unit shading normal: interpolated vertex normals where the mesh has them, else `n`;
    /// always in `n`'s hemisphere.
    pub ns: Vec3,
    /// Surface parameterization (see [`super::Shape`] for each shape's).
    pub uv: Vec2,
    /// Conservative bound of |t − exact t|. Zero for an axis-aligned cuboid, whose exact
    /// boundary is defined as `Aabb::intersect`'s (the medium's own box test).
    pub t_error: f32,
}

/// `p` pushed off the surface with normal `n` and error `p_error`, to the side `w` points to,
/// and rounded away from the surface: the offset is at least the error's extent along the
/// normal, so the exact surface lies strictly behind the returned origin.
#[inline]
pub(crate) fn offset_origin(p: Vec3, p_error: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let d = n.abs().dot(p_error);
    let side = if w.dot(n) < 0.0 { -1.0 } else { 1.0 };
    let offset = n * (d * side);
    let mut po = p + offset;
    // Round away from the surface on every axis the normal has a component along (also when
    // the offset itself is 0: an exactly known point on a plane still leaves it).
    for i in 0..3 {
        let s = n[i] * side;
        if s > 0.0 {
            po[i] = po[i].next_up();
        } else if s < 0.0 {
            po[i] = po[i].next_down();
        }
    }
    po
}

impl SurfaceHit {
    /// A ray leaving the surface towards `d` (any length, normalized here), its origin offset
    /// off the surface to the side `d` points to: reflection and transmission alike start
    /// clear of the surface they leave.
    pub fn spawn_ray(&self, d: Vec3) -> Ray {
        Ray { o: offset_origin(self.p, self.p_error, self.n, d), d: d.normalize() }
    }

    /// A ray from this surface towards the point `p`, and the `t_max` that stops just short of
    /// `p` (by [`SHADOW_EPSILON`] of the distance), for shadow rays to a point on an emitter.
    pub fn spawn_ray_to(&self, p: Vec3) -> (Ray, f32) {
        let o = offset_origin(self.p, self.p_error, self.n, p - self.p);
        let d = p - o;
        let dist = d.length();
        (Ray { o, d: d / dist }, dist * (1.0 - SHADOW_EPSILON))
    }

    /// The `t_min` with which the same ray continues past this surface (an index-matched
    /// pass-through) without finding it again, nor, on a closed mesh, a neighbouring triangle
    /// that the ray crosses at the shared edge or vertex.
    ///
    /// A neighbour's t is within its own error bound of the same exact crossing, which is
    /// within ours of our t: twice our bound (one ulp up) covers neighbours whose bound is no
    /// larger than ours — in practice every neighbour, as the bounds overestimate the actual
    /// rounding by orders of magnitude. With `t_error = 0` (an axis-aligned cuboid) this is
    /// exactly `t`, so continuing finds the far face bit-exactly where the medium's box test
    /// does.
    pub fn continue_past(&self) -> f32 {
        if self.t_error == 0.0 { self.t } else { (self.t + 2.0 * self.t_error).next_up() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_origin_leaves_to_the_side_of_the_direction() {
        let p = Vec3::new(1.0, 2.0, 3.0);
        let n = Vec3::Z;
        let up = offset_origin(p, Vec3::ZERO, n, Vec3::new(0.3, 0.0, 0.1));
        assert!(up.z > 3.0 && up.x == 1.0 && up.y == 2.0);
        let down = offset_origin(p, Vec3::splat(1e-3), n, Vec3::new(0.3, 0.0, -0.1));
        assert!(down.z <= 3.0 - 1e-3);
        assert!(gamma(3) > 3.0 * UNIT_ROUNDOFF);
    }
}
