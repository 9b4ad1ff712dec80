//! Rays and axis-aligned boxes: the only geometry a medium-only renderer needs.

pub use glam::Vec3;

/// A ray `o + t·d`. Kiri keeps `d` normalized so that the ray parameter `t` is a distance in
/// world units — the age `s` of a non-exponential flight is measured in those units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin.
    pub o: Vec3,
    /// Unit direction.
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
