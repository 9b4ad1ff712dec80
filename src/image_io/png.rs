//! PNG: 8-bit sRGB, written for a quick look at a render (the result itself is the EXR).
//!
//! The sRGB transfer curve belongs to the encoding, not to the film: 8-bit PNGs are sRGB by
//! convention, so whoever writes one must apply it. What to show — the exposure — is the
//! caller's choice, made on the linear values before they reach [`write_png`].

use super::{ImageError, check_size};
use crate::color::Rgb;
use std::path::Path;

/// Writes a `width × height` linear RGB image (row-major from the top-left) as an 8-bit sRGB
/// PNG: every channel is clamped to [0, 1] (non-finite values become 0), encoded with the sRGB
/// transfer curve and rounded to the nearest of 256 levels.
pub fn write_png(
    path: impl AsRef<Path>,
    width: usize,
    height: usize,
    texels: &[Rgb],
) -> Result<(), ImageError> {
    let path = path.as_ref();
    check_size(width, height, texels.len())
        .map_err(|problem| ImageError::Invalid { path: path.to_owned(), problem })?;
    // Checked: width and height are at most MAX_TEXELS = 2²⁸ each, so the casts are exact.
    let mut img = image::RgbImage::new(width as u32, height as u32);
    for (px, c) in img.pixels_mut().zip(texels) {
        *px = image::Rgb([srgb8(c.x), srgb8(c.y), srgb8(c.z)]);
    }
    img.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| ImageError::Write { path: path.to_owned(), message: e.to_string() })
}

/// A linear value in [0, 1] (clamped; NaN and ±∞ are 0) → 8-bit sRGB (IEC 61966-2-1: linear
/// below 0.0031308, a 1/2.4 power above), rounded to nearest.
pub fn srgb8(v: f32) -> u8 {
    let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 };
    let s = if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::super::testing::tmp_path;
    use super::*;

    #[test]
    fn srgb_endpoints() {
        assert_eq!(srgb8(0.0), 0);
        assert_eq!(srgb8(1.0), 255);
        assert_eq!(srgb8(f32::NAN), 0);
        assert_eq!(srgb8(0.5), 188);
    }

    /// What is read back is exactly the 8-bit encoding of each texel, in row-major order.
    #[test]
    fn png_round_trip_is_the_srgb_encoding() {
        let path = tmp_path("quick-look.png");
        let texels: Vec<Rgb> = (0..6)
            .map(|i| Rgb::new(i as f32 / 5.0, 0.002 * i as f32, if i == 4 { f32::NAN } else { 2.0 }))
            .collect();
        write_png(&path, 3, 2, &texels).unwrap();
        let read = image::open(&path).unwrap().into_rgb8();
        assert_eq!(read.dimensions(), (3, 2));
        for (i, px) in read.pixels().enumerate() {
            let c = texels[i];
            assert_eq!(px.0, [srgb8(c.x), srgb8(c.y), srgb8(c.z)], "texel {i}");
        }
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn png_errors_name_the_file() {
        let e = write_png(tmp_path("empty.png"), 0, 3, &[]).unwrap_err();
        assert!(matches!(e, ImageError::Invalid { .. }) && e.to_string().contains("empty.png"), "{e}");
        let e = write_png(tmp_path("no-such-dir").join("out.png"), 1, 1, &[Rgb::ONE]).unwrap_err();
        eprintln!("{e}");
        assert!(matches!(e, ImageError::Write { .. }) && e.to_string().contains("out.png"), "{e}");
    }
}
