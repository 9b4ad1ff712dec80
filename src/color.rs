//! RGB colour: linear Rec. 709 primaries, as in Mitsuba 3's `rgb` variants.

/// Linear RGB radiance or reflectance.
pub type Rgb = glam::Vec3;

/// Rec. 709 luminance of linear RGB.
#[inline]
pub fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}
