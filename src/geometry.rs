//! Rays, axis-aligned boxes, media's local frames and orthonormal shading frames: the
//! geometry every layer shares (surfaces themselves are [`crate::shape`]'s).

pub use glam::Vec3;

/// A ray `o + t·d`. Kiri keeps `d` normalized in world space so that the ray parameter `t` is a
/// distance in world units — the age `s` of a non-exponential flight is measured in those
/// units. A ray mapped into a medium's [`LocalFrame`] keeps the world's `t` and so has a
/// direction of any length there; everything that walks rays (box intersection, the DDA,
/// tracking) works in `t` and never assumes |d| = 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin.
    pub o: Vec3,
    /// Direction: unit length in world space (see above).
    pub d: Vec3,
}

impl Ray {
    /// A ray from `o` towards `d`; `d` is normalized here (it must be finite and non-zero).
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Self { o, d: d.normalize() }
    }

    /// The point at parameter `t`.
    #[inline(always)]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// An orthonormal frame whose z axis is a given unit vector (a surface normal): materials
/// work in it, with cos θ = z. Built branch-free after Duff et al., "Building an Orthonormal
/// Basis, Revisited" (JCGT 2017), which stays orthonormal to rounding for every input, n = −z
/// included.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// First tangent.
    pub x: Vec3,
    /// Second tangent.
    pub y: Vec3,
    /// The normal.
    pub z: Vec3,
}

impl Frame {
    /// The frame about the unit vector `n`.
    #[inline]
    pub fn from_z(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let x = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let y = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Self { x, y, z: n }
    }

    /// World vector → frame coordinates.
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.x), v.dot(self.y), v.dot(self.z))
    }

    /// Frame coordinates → world vector.
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.x * v.x + self.y * v.y + self.z * v.z
    }
}

/// What is wrong with a box given as input.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum BoxError {
    /// A corner has a NaN or infinite coordinate.
    #[error("box corners must be finite, got {min} .. {max}")]
    NotFinite {
        /// Minimum corner.
        min: Vec3,
        /// Maximum corner.
        max: Vec3,
    },
    /// `min < max` fails on some axis.
    #[error("box must have positive extent on every axis, got min {min} max {max}")]
    Empty {
        /// Minimum corner.
        min: Vec3,
        /// Maximum corner.
        max: Vec3,
    },
    /// The extent or the diagonal is beyond f32 (distances inside could not be represented).
    #[error("box {min} .. {max} is too large: its diagonal exceeds the largest f32")]
    TooLarge {
        /// Minimum corner.
        min: Vec3,
        /// Maximum corner.
        max: Vec3,
    },
}

/// An axis-aligned box `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
}

/// |v|, without the overflow of its f32 squares: a box wider than ~1.8·10¹⁹ has a finite
/// diagonal whose square is not, and an infinite diagonal made method B's age bins infinitely
/// wide and every bound NaN — a flight that never ended (fuzz finding scene #9982). Lengths
/// whose squares fit are computed as before, bit for bit.
pub fn scaled_length(v: Vec3) -> f32 {
    let plain = v.length();
    if plain.is_finite() {
        return plain;
    }
    let largest = v.abs().max_element();
    largest * (v / largest).length()
}

impl Aabb {
    /// The unit cube `[0, 1]³`.
    pub const UNIT: Aabb = Aabb { min: Vec3::ZERO, max: Vec3::ONE };

    /// A box from its corners; `min < max` on every axis is checked by the callers that accept
    /// user input (see [`Aabb::validate`]).
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    /// Checks that the box is finite with positive extent on every axis.
    pub fn validate(&self) -> Result<(), BoxError> {
        if !(self.min.is_finite() && self.max.is_finite()) {
            return Err(BoxError::NotFinite { min: self.min, max: self.max });
        }
        if !(self.max.cmpgt(self.min).all()) {
            return Err(BoxError::Empty { min: self.min, max: self.max });
        }
        if !self.diagonal().is_finite() {
            return Err(BoxError::TooLarge { min: self.min, max: self.max });
        }
        Ok(())
    }

    /// Edge lengths.
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }

    /// Length of the main diagonal: the longest distance a straight ray can travel inside.
    pub fn diagonal(&self) -> f32 {
        scaled_length(self.extent())
    }

    /// Maps a world point to box-local coordinates in `[0, 1]³` (outside the box, beyond it).
    #[inline(always)]
    pub fn to_local(&self, p: Vec3) -> Vec3 {
        (p - self.min) / self.extent()
    }

    /// Whether `p` lies in the closed box.
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// The parameter interval where the ray is inside the box, clipped to `[t_min, t_max]`;
    /// `None` when it misses. Slab test; `1/d` of a zero (or −0.0) component is ±∞, and the
    /// `max`/`min` ordering below makes the resulting NaN-free comparisons do the right thing
    /// for axis-parallel rays (a ray in a slab's plane is inside it iff its origin is).
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
        let mut t0 = t_min;
        let mut t1 = t_max;
        for axis in 0..3 {
            let o = ray.o[axis];
            let d = ray.d[axis];
            if d == 0.0 {
                // Handle rays parallel to the slab: no crossing, inside or out for all t.
                if o < self.min[axis] || o > self.max[axis] {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / d;
            let mut near = (self.min[axis] - o) * inv;
            let mut far = (self.max[axis] - o) * inv;
            if near > far {
                std::mem::swap(&mut near, &mut far);
            }
            t0 = t0.max(near);
            t1 = t1.min(far);
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }
}

/// A medium's own frame, in which its box is axis-aligned: a world ray is mapped into it with
/// its direction mapped as a vector and *not* renormalized, so that the ray parameter — and the
/// age s of a flight — stays the world distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFrame {
    to_local: glam::Affine3A,
}

/// What is wrong with a placement.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum PlacementError {
    /// The map is singular, or not finite.
    #[error("the transform is singular or not finite")]
    Singular,
}

impl LocalFrame {
    /// The world → local map.
    pub fn to_local(&self) -> glam::Affine3A {
        self.to_local
    }

    /// The ray in the local frame, with the same parameter t.
    #[inline(always)]
    pub fn ray_to_local(&self, ray: &Ray) -> Ray {
        Ray { o: self.to_local.transform_point3(ray.o), d: self.to_local.transform_vector3(ray.d) }
    }
}

/// Places the box `[lo, hi]` of a source space (a volume's index space) in the world by the
/// affine map `to_world`: the box the medium fills in its frame, and the frame (None: the
/// world's own). An axis-aligned map with positive scales needs no frame — the box is mapped
/// into the world and tracked there, as every analytic medium is. A similarity (rotation or
/// reflection times a uniform scale c) is tracked in the world's units rotated back, where the
/// box is c·[lo, hi], so cell sizes in the majorant structures' cost models are world lengths.
/// Any other affine map (shear, non-uniform scale under a rotation) is tracked in the source
/// space itself: exact still, since t stays the world distance, only the cost models see
/// distorted cells.
pub fn place_box(
    to_world: glam::DAffine3,
    lo: glam::DVec3,
    hi: glam::DVec3,
) -> Result<(Aabb, Option<LocalFrame>), PlacementError> {
    let a = to_world.matrix3;
    let det = a.determinant();
    if !(det.is_finite() && det != 0.0 && to_world.translation.is_finite()) {
        return Err(PlacementError::Singular);
    }
    let to_f32 = |v: glam::DVec3| v.as_vec3();
    let diagonal = a.x_axis.y == 0.0
        && a.x_axis.z == 0.0
        && a.y_axis.x == 0.0
        && a.y_axis.z == 0.0
        && a.z_axis.x == 0.0
        && a.z_axis.y == 0.0;
    if diagonal && a.x_axis.x > 0.0 && a.y_axis.y > 0.0 && a.z_axis.z > 0.0 {
        let b = Aabb::new(to_f32(to_world.transform_point3(lo)), to_f32(to_world.transform_point3(hi)));
        return Ok((b, None));
    }
    let gram = a.transpose() * a;
    let c2 = gram.x_axis.x;
    let similar = (gram - glam::DMat3::from_diagonal(glam::DVec3::splat(c2)))
        .to_cols_array()
        .iter()
        .all(|e| e.abs() <= 1e-9 * c2);
    let (local_from_source, world_to_local) = if similar {
        // to_world = t + c·Q: local = Qᵀ(x − t) = c·source.
        let c = c2.sqrt();
        let q = a * (1.0 / c);
        let to_local = glam::DAffine3::from_mat3(q.transpose())
            * glam::DAffine3::from_translation(-to_world.translation);
        (c, to_local)
    } else {
        (1.0, to_world.inverse())
    };
    // The local box is centred on the origin, so that f32 coordinates keep their precision even
    // for a volume far from its index origin.
    let centre = (lo + hi) * (0.5 * local_from_source);
    let world_to_local = glam::DAffine3::from_translation(-centre) * world_to_local;
    let b = Aabb::new(to_f32(lo * local_from_source - centre), to_f32(hi * local_from_source - centre));
    let m = world_to_local.matrix3.as_mat3();
    let to_local = glam::Affine3A::from_mat3_translation(m, to_f32(world_to_local.translation));
    Ok((b, Some(LocalFrame { to_local })))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intersect_axis_parallel_and_negative_zero() {
        let b = Aabb::UNIT;
        let r = Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::new(-0.0, 0.0, 1.0));
        assert_eq!(b.intersect(&r, 0.0, f32::INFINITY), Some((1.0, 2.0)));
        let miss = Ray::new(Vec3::new(1.5, 0.5, -1.0), Vec3::new(-0.0, 0.0, 1.0));
        assert_eq!(b.intersect(&miss, 0.0, f32::INFINITY), None);
        let inside = Ray::new(Vec3::splat(0.5), Vec3::new(1.0, 1.0, 0.0));
        let (t0, t1) = b.intersect(&inside, 0.0, f32::INFINITY).unwrap();
        assert_eq!(t0, 0.0);
        assert!((t1 - 0.5f32.hypot(0.5)).abs() < 1e-6);
    }

    #[test]
    fn placements_keep_the_ray_parameter_a_world_distance() {
        use glam::{DAffine3, DQuat, DVec3};
        let (lo, hi) = (DVec3::new(-0.5, 2.5, 0.5), DVec3::new(9.5, 4.5, 3.5));
        let axis_aligned =
            DAffine3::from_scale_rotation_translation(DVec3::new(0.1, 0.2, 0.1), DQuat::IDENTITY, DVec3::X);
        let (b, frame) = place_box(axis_aligned, lo, hi).unwrap();
        assert!(frame.is_none());
        assert!((b.min - Vec3::new(0.95, 0.5, 0.05)).abs().max_element() < 1e-6, "{b:?}");
        let rot = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
        for scale in [DVec3::splat(0.1), DVec3::new(0.1, 0.3, 0.2)] {
            let map = DAffine3::from_scale_rotation_translation(scale, rot, DVec3::new(1.0, -2.0, 0.5));
            let (b, frame) = place_box(map, lo, hi).unwrap();
            let frame = frame.unwrap();
            // A world ray through the box's source-space centre: its local image hits the local
            // box at the same t, and the point at t maps back to the world point at t.
            let centre = map.transform_point3((lo + hi) / 2.0).as_vec3();
            let ray = Ray::new(centre - 3.0 * Vec3::new(0.6, 0.0, 0.8), Vec3::new(0.6, 0.0, 0.8));
            let local = frame.ray_to_local(&ray);
            let (t0, t1) = b.intersect(&local, 0.0, f32::INFINITY).unwrap();
            assert!(t0 < 3.0 && t1 > 3.0);
            let back = map.inverse().transform_point3(ray.at(2.5).as_dvec3());
            let centre = (lo + hi) / 2.0;
            let via_local = local.at(2.5).as_dvec3() / if scale.x == scale.y { 0.1 } else { 1.0 } + centre;
            assert!((back - via_local).abs().max_element() < 1e-4, "{back} vs {via_local}");
        }
        assert_eq!(
            place_box(DAffine3::from_scale(DVec3::new(1.0, 0.0, 1.0)), lo, hi),
            Err(PlacementError::Singular)
        );
    }

    #[test]
    fn frames_are_orthonormal_and_round_trip() {
        let mut s = crate::sampler::Sampler::new(9, 0, 0);
        let mut normals = vec![Vec3::Z, -Vec3::Z, Vec3::X, -Vec3::Y];
        normals.extend((0..200).map(|_| crate::sampling::sample_uniform_sphere(s.next_2d())));
        for n in normals {
            let f = Frame::from_z(n);
            for (a, b) in [(f.x, f.y), (f.y, f.z), (f.z, f.x)] {
                assert!(a.dot(b).abs() < 1e-5, "{n}: not orthogonal");
            }
            assert!((f.x.cross(f.y) - f.z).length() < 1e-5, "{n}: not right-handed");
            let v = Vec3::new(0.3, -0.5, 0.8);
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
            assert!((f.to_local(n) - Vec3::Z).length() < 1e-5);
        }
    }

    #[test]
    fn intersect_clips_to_interval() {
        let r = Ray::new(Vec3::new(-1.0, 0.5, 0.5), Vec3::X);
        assert_eq!(Aabb::UNIT.intersect(&r, 0.0, 1.5), Some((1.0, 1.5)));
        assert_eq!(Aabb::UNIT.intersect(&r, 0.0, 0.5), None);
    }

    #[test]
    fn huge_boxes_have_finite_diagonals_or_are_rejected() {
        // Squares overflow f32 past ~1.8e19; the diagonal itself does not until ~2e38.
        let huge = Aabb::new(Vec3::new(-1.0, -0.5, -1.0), Vec3::splat(1e30));
        let d = huge.diagonal();
        assert!(d.is_finite() && (d / (1e30 * 3f32.sqrt()) - 1.0).abs() < 1e-6, "{d}");
        assert_eq!(huge.validate(), Ok(()));
        assert_eq!(Aabb::UNIT.diagonal(), Vec3::ONE.length(), "small boxes: unchanged, bit for bit");
        let beyond = Aabb::new(Vec3::splat(-3e38), Vec3::splat(3e38));
        assert!(matches!(beyond.validate(), Err(BoxError::TooLarge { .. })));
    }
}
