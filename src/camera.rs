//! Cameras: look-at pinhole (perspective, horizontal field of view) and orthographic, both
//! with Mitsuba 3's conventions so scenes render the same in both renderers: the image's +x
//! is the camera's right, cross(forward, up), and its +y runs downwards.

use crate::geometry::{Ray, Vec3};

/// Largest image side Kiri accepts: beyond it a request is a typo, not a render.
pub const MAX_IMAGE_SIDE: u32 = 16_384;
/// Largest pixel count (2²⁶ ≈ 67 M, a 3.8 GB film of f64 sums): beyond it the film would not
/// fit a workstation's memory and the render would abort instead of failing clearly.
pub const MAX_PIXELS: u64 = 1 << 26;

/// What makes a camera request degenerate.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum CameraError {
    /// NaN or infinite origin, target or up.
    #[error("camera origin, target and up must be finite")]
    NotFinite,
    /// A side of the image is 0 or absurdly large.
    #[error("image size {width}x{height} is invalid: each side must be 1 to {MAX_IMAGE_SIDE}")]
    ImageSide {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// More pixels than a film can hold.
    #[error("image size {width}x{height} is too large: at most {MAX_PIXELS} pixels")]
    TooManyPixels {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// No view direction.
    #[error("camera origin and target coincide at {0}")]
    OriginIsTarget(Vec3),
    /// Up cannot orient the image.
    #[error("camera up {up} is zero or parallel to the view direction {forward}")]
    BadUp {
        /// The up vector given.
        up: Vec3,
        /// The view direction.
        forward: Vec3,
    },
    /// Field of view outside (0°, 180°).
    #[error("camera fov must be in (0, 180) degrees, got {0}")]
    Fov(f32),
    /// Orthographic view width not finite and positive.
    #[error("orthographic view width must be finite and > 0, got {0}")]
    ViewWidth(f32),
}

/// The projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Pinhole with horizontal field of view `fov_deg` in (0°, 180°).
    Perspective {
        /// Horizontal field of view, degrees.
        fov_deg: f32,
    },
    /// Parallel projection showing `view_width` world units horizontally.
    Orthographic {
        /// Width of the view, world units.
        view_width: f32,
    },
}

/// A perspective camera reduced to what structures built along its frustum need
/// ([`FrustumMajorant`](crate::majorant::FrustumMajorant)): primary rays are
/// `normalize(forward + sx · half_w · right + sy · half_h · up)` from `apex`, with
/// sx = 2x/width − 1 and sy = 1 − 2y/height at image position (x, y) in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    /// The rays' common origin.
    pub apex: Vec3,
    /// Unit view axis.
    pub forward: Vec3,
    /// Unit image x axis, orthogonal to `forward`.
    pub right: Vec3,
    /// Unit image y axis (up), orthogonal to both.
    pub up: Vec3,
    /// Half the image plane's width at unit depth.
    pub half_w: f32,
    /// Half its height at unit depth.
    pub half_h: f32,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl Pinhole {
    /// The direction (not normalized) through image position (x, y), in f64 for building.
    pub fn plane_point(&self, x: f64, y: f64) -> [f64; 3] {
        let sx = (2.0 * x / f64::from(self.width) - 1.0) * f64::from(self.half_w);
        let sy = (1.0 - 2.0 * y / f64::from(self.height)) * f64::from(self.half_h);
        let (f, r, u) = (self.forward.as_dvec3(), self.right.as_dvec3(), self.up.as_dvec3());
        (f + sx * r + sy * u).to_array()
    }

    /// Image position (x, y) in pixels of the direction `d`, and d · forward; None behind the
    /// apex or parallel to the image plane.
    #[inline(always)]
    pub fn image_position(&self, d: Vec3) -> Option<(f32, f32, f32)> {
        let cos = d.dot(self.forward);
        // (Also rejects NaN.)
        if cos.is_nan() || cos <= 0.0 {
            return None;
        }
        let inv = 1.0 / cos;
        let x = (d.dot(self.right) * inv / self.half_w + 1.0) * (0.5 * self.width as f32);
        let y = (1.0 - d.dot(self.up) * inv / self.half_h) * (0.5 * self.height as f32);
        Some((x, y, cos))
    }
}

/// A camera with its image size, ready to generate rays.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    origin: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    projection: Projection,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    half_w: f32,
    half_h: f32,
}

impl Camera {
    /// A look-at camera; returns a message naming what is degenerate.
    pub fn look_at(
        origin: Vec3,
        target: Vec3,
        up: Vec3,
        projection: Projection,
        width: u32,
        height: u32,
    ) -> Result<Self, CameraError> {
        if !(origin.is_finite() && target.is_finite() && up.is_finite()) {
            return Err(CameraError::NotFinite);
        }
        if !(1..=MAX_IMAGE_SIDE).contains(&width) || !(1..=MAX_IMAGE_SIDE).contains(&height) {
            return Err(CameraError::ImageSide { width, height });
        }
        if width as u64 * height as u64 > MAX_PIXELS {
            return Err(CameraError::TooManyPixels { width, height });
        }
        let dir = target - origin;
        if dir.length_squared() <= 1e-20 {
            return Err(CameraError::OriginIsTarget(origin));
        }
        let forward = dir.normalize();
        let right = forward.cross(up);
        if right.length_squared() <= 1e-12 * up.length_squared().max(1e-30) || up.length_squared() == 0.0 {
            return Err(CameraError::BadUp { up, forward });
        }
        let right = right.normalize();
        let true_up = right.cross(forward);
        let aspect = height as f32 / width as f32;
        let half_w = match projection {
            Projection::Perspective { fov_deg } => {
                if !(fov_deg > 0.0 && fov_deg < 180.0) {
                    return Err(CameraError::Fov(fov_deg));
                }
                (0.5 * fov_deg.to_radians()).tan()
            }
            Projection::Orthographic { view_width } => {
                if !(view_width.is_finite() && view_width > 0.0) {
                    return Err(CameraError::ViewWidth(view_width));
                }
                0.5 * view_width
            }
        };
        Ok(Self {
            origin,
            forward,
            right,
            up: true_up,
            projection,
            width,
            height,
            half_w,
            half_h: half_w * aspect,
        })
    }

    /// Where the camera is (an orthographic camera's view-plane centre).
    pub fn position(&self) -> Vec3 {
        self.origin
    }

    /// The camera as a pinhole, for structures built along its frustum; None for an
    /// orthographic camera, whose rays share no apex.
    pub fn pinhole(&self) -> Option<Pinhole> {
        match self.projection {
            Projection::Perspective { .. } => Some(Pinhole {
                apex: self.origin,
                forward: self.forward,
                right: self.right,
                up: self.up,
                half_w: self.half_w,
                half_h: self.half_h,
                width: self.width,
                height: self.height,
            }),
            Projection::Orthographic { .. } => None,
        }
    }

    /// The primary ray through image position (`x`, `y`) in pixels (continuous: pixel (i, j)
    /// covers [i, i + 1) × [j, j + 1)).
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let sx = (2.0 * x / self.width as f32 - 1.0) * self.half_w;
        let sy = (1.0 - 2.0 * y / self.height as f32) * self.half_h;
        match self.projection {
            Projection::Perspective { .. } => {
                Ray::new(self.origin, self.forward + sx * self.right + sy * self.up)
            }
            Projection::Orthographic { .. } => {
                Ray { o: self.origin + sx * self.right + sy * self.up, d: self.forward }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_looks_at_target_and_right_is_right() {
        let c = Camera::look_at(
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            Projection::Perspective { fov_deg: 90.0 },
            200,
            100,
        )
        .unwrap();
        let centre = c.ray(100.0, 50.0);
        assert!((centre.d - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
        // Right edge at 45° to the right (+x), top edge towards +y at half the angle's tangent.
        let right = c.ray(200.0, 50.0);
        assert!((right.d - Vec3::new(1.0, 0.0, -1.0).normalize()).length() < 1e-6);
        let top = c.ray(100.0, 0.0);
        assert!((top.d - Vec3::new(0.0, 0.5, -1.0).normalize()).length() < 1e-6);
    }

    #[test]
    fn orthographic_rays_are_parallel() {
        let c = Camera::look_at(
            Vec3::Z,
            Vec3::ZERO,
            Vec3::Y,
            Projection::Orthographic { view_width: 2.0 },
            10,
            10,
        )
        .unwrap();
        let a = c.ray(0.0, 0.0);
        let b = c.ray(10.0, 10.0);
        assert_eq!(a.d, b.d);
        assert!((a.o - Vec3::new(-1.0, 1.0, 1.0)).length() < 1e-6);
        assert!((b.o - Vec3::new(1.0, -1.0, 1.0)).length() < 1e-6);
    }

    #[test]
    fn degenerate_cameras_are_rejected() {
        let p = Projection::Perspective { fov_deg: 40.0 };
        let bad_fov = Projection::Perspective { fov_deg: 180.0 };
        let cases = [
            ((Vec3::ONE, Vec3::ONE, Vec3::Y, p, 8, 8), CameraError::OriginIsTarget(Vec3::ONE)),
            ((Vec3::Y, Vec3::ZERO, Vec3::Y, p, 8, 8), CameraError::BadUp { up: Vec3::Y, forward: -Vec3::Y }),
            (
                (Vec3::Z, Vec3::ZERO, Vec3::ZERO, p, 8, 8),
                CameraError::BadUp { up: Vec3::ZERO, forward: -Vec3::Z },
            ),
            ((Vec3::Z, Vec3::ZERO, Vec3::Y, p, 0, 8), CameraError::ImageSide { width: 0, height: 8 }),
            (
                (Vec3::Z, Vec3::ZERO, Vec3::Y, p, 16_384, 16_384),
                CameraError::TooManyPixels { width: 16_384, height: 16_384 },
            ),
            ((Vec3::Z, Vec3::ZERO, Vec3::Y, bad_fov, 8, 8), CameraError::Fov(180.0)),
        ];
        for ((origin, target, up, projection, w, h), want) in cases {
            assert_eq!(Camera::look_at(origin, target, up, projection, w, h).unwrap_err(), want);
        }
    }
}
