//! OpenEXR: read as linear f32 RGB (environment maps), written as lossless f32 RGB (the film,
//! and maps prepared for bundling).

use super::{DecodeFailure, ImageError, ImageProblem, MAX_TEXELS, RgbImage, check_size};
use crate::color::Rgb;
use std::io::Cursor;
use std::path::Path;

/// Decodes the first layer with R, G and B channels of the largest resolution level; alpha is
/// ignored.
pub(super) fn decode_exr(bytes: &[u8]) -> Result<RgbImage, DecodeFailure> {
    use exr::prelude::*;
    // The size comes from the file header, which a corrupt file can set to anything: the
    // texels are allocated as decoded rows arrive (up to the row of each pixel), so memory
    // follows what the file holds, not what it claims (the fuzz campaign found a 630-byte file
    // claiming 134 M texels, 1.6 GB allocated before its first chunk failed to inflate).
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |size: Vec2<usize>, _: &RgbaChannels| (size.width(), size.height(), Vec::new()),
            |(width, height, texels): &mut (usize, usize, Vec<Rgb>),
             pos: Vec2<usize>,
             (r, g, b, _a): (f32, f32, f32, f32)| {
                let in_range = width.checked_mul(*height).is_some_and(|n| n <= MAX_TEXELS);
                if !in_range || pos.x() >= *width || pos.y() >= *height {
                    return;
                }
                let i = pos.y() * *width + pos.x();
                if i >= texels.len() {
                    texels.resize((pos.y() + 1) * *width, Rgb::ZERO);
                }
                texels[i] = Rgb::new(r, g, b);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| DecodeFailure::Message(e.to_string()))?;
    let (width, height, mut texels) = image.layer_data.channel_data.pixels;
    if width.checked_mul(height).is_none_or(|n| n > MAX_TEXELS) {
        return Err(DecodeFailure::Problem(ImageProblem::TooLarge { width, height }));
    }
    // Rows the decoder never delivered stay black, as they did when the buffer came first.
    texels.resize(width * height, Rgb::ZERO);
    Ok(RgbImage { width, height, texels })
}

/// Writes a `width × height` RGB image (row-major from the top-left, as [`RgbImage`]) as a
/// losslessly compressed f32 OpenEXR file: the film's result and variance, maps prepared for
/// bundling, and test images. Every f32 survives the round trip bit for bit, NaN included.
pub fn write_exr(
    path: impl AsRef<Path>,
    width: usize,
    height: usize,
    texels: &[Rgb],
) -> Result<(), ImageError> {
    let path = path.as_ref();
    check_size(width, height, texels.len())
        .map_err(|problem| ImageError::Invalid { path: path.to_owned(), problem })?;
    exr::prelude::write_rgb_file(path, width, height, |x, y| {
        let c = texels[y * width + x];
        (c.x, c.y, c.z)
    })
    .map_err(|e| ImageError::Write { path: path.to_owned(), message: e.to_string() })
}

#[cfg(test)]
mod tests {
    use super::super::testing::{image, tmp_path};
    use super::*;

    #[test]
    fn exr_round_trip_is_exact() {
        let path = tmp_path("round-trip.EXR");
        let mut img = image(7, 3, |x, y| Rgb::new(x as f32 * 0.37, y as f32 + 1e-3, 1e4 / (1.0 + x as f32)));
        img.texels[4] = Rgb::new(-1.0, f32::NAN, 2.0);
        write_exr(&path, img.width, img.height, &img.texels).unwrap();
        let read = RgbImage::read(&path).unwrap();
        assert_eq!((read.width, read.height), (7, 3));
        for (a, b) in read.texels.iter().zip(&img.texels) {
            assert!(a == b || (a.y.is_nan() && b.y.is_nan()), "{a} vs {b}");
        }
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn write_errors_name_the_file() {
        let e = write_exr(tmp_path("empty.exr"), 0, 0, &[]).unwrap_err();
        eprintln!("{e}");
        assert!(matches!(e, ImageError::Invalid { problem: ImageProblem::ZeroSize { .. }, .. }), "{e}");
        assert!(e.to_string().contains("empty.exr") && e.to_string().contains("empty"), "{e}");
        let e = write_exr(tmp_path("short.exr"), 2, 2, &[Rgb::ONE; 3]).unwrap_err();
        assert!(matches!(e, ImageError::Invalid { problem: ImageProblem::LengthMismatch { .. }, .. }), "{e}");
        let dir = tmp_path("no-such-dir").join("out.exr");
        let e = write_exr(&dir, 1, 1, &[Rgb::ONE]).unwrap_err();
        eprintln!("{e}");
        assert!(matches!(e, ImageError::Write { .. }) && e.to_string().contains("out.exr"), "{e}");
    }
}
