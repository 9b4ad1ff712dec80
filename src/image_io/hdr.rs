//! Radiance RGBE (`.hdr`): read as linear f32 RGB (environment maps).

use super::{DecodeFailure, RgbImage};
use crate::color::Rgb;
use std::io::Cursor;

/// Decodes an RGBE file with the `image` crate's decoder; sizes are checked by the caller
/// ([`RgbImage::check`]).
pub(super) fn decode_hdr(bytes: &[u8]) -> Result<RgbImage, DecodeFailure> {
    let reader = image::ImageReader::with_format(Cursor::new(bytes), image::ImageFormat::Hdr);
    let decoded = reader.decode().map_err(|e| DecodeFailure::Message(e.to_string()))?;
    let rgb = decoded.into_rgb32f();
    let (width, height) = (rgb.width() as usize, rgb.height() as usize);
    let texels = rgb.pixels().map(|p| Rgb::new(p.0[0], p.0[1], p.0[2])).collect();
    Ok(RgbImage { width, height, texels })
}

#[cfg(test)]
mod tests {
    use super::super::testing::{image, tmp_path};
    use super::*;

    #[test]
    fn hdr_round_trip_within_rgbe_precision() {
        let path = tmp_path("round-trip.hdr");
        let img = image(9, 4, |x, y| Rgb::new(0.1 + x as f32, 1.0 + y as f32 * 10.0, 0.5));
        let pixels: Vec<image::Rgb<f32>> = img.texels.iter().map(|c| image::Rgb([c.x, c.y, c.z])).collect();
        let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        image::codecs::hdr::HdrEncoder::new(file).encode(&pixels, img.width, img.height).unwrap();
        let read = RgbImage::read(&path).unwrap();
        assert_eq!((read.width, read.height), (9, 4));
        for y in 0..4 {
            for x in 0..9 {
                let (a, b) = (read.texels[y * 9 + x], img.texels[y * 9 + x]);
                // RGBE keeps 8 mantissa bits of the largest channel.
                assert!((a - b).abs().max_element() <= b.max_element() / 128.0, "({x}, {y}): {a} vs {b}");
            }
        }
        std::fs::remove_file(&path).unwrap();
    }
}
