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
    check_claimed_size(bytes)?;
    // The size comes from the file header: check_claimed_size has refused sizes the file
    // cannot hold, and absurd ones are refused here before allocating.
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |size: Vec2<usize>, _: &RgbaChannels| {
                let (width, height) = (size.width(), size.height());
                let n = width.checked_mul(height).filter(|&n| n <= MAX_TEXELS);
                (width, height, vec![Rgb::ZERO; n.unwrap_or(0)])
            },
            |(width, _, texels): &mut (usize, usize, Vec<Rgb>),
             pos: Vec2<usize>,
             (r, g, b, _a): (f32, f32, f32, f32)| {
                if let Some(t) = texels.get_mut(pos.y() * *width + pos.x()) {
                    *t = Rgb::new(r, g, b);
                }
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| DecodeFailure::Message(e.to_string()))?;
    let (width, height, texels) = image.layer_data.channel_data.pixels;
    if texels.len() != width * height {
        return Err(DecodeFailure::Problem(ImageProblem::TooLarge { width, height }));
    }
    Ok(RgbImage { width, height, texels })
}

/// How many bytes of samples one byte of an EXR file may decode to. Deflate cannot exceed
/// 1032:1 and the other lossless codecs stay well below it; 8 KiB leaves room for DWA on flat
/// images while a header claiming gigabytes in a file of kilobytes is refused.
const MAX_EXPANSION: u128 = 8192;

/// Refuses a file whose layers claim more sample bytes than it can hold, before the decoder
/// allocates for them: the `exr` crate sizes each chunk's inflate buffer from the header (the
/// fuzz campaign's exr #4540, 630 bytes claiming 134 M texels, asked for 1.6 GB).
fn check_claimed_size(bytes: &[u8]) -> Result<(), DecodeFailure> {
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| DecodeFailure::Message(e.to_string()))?;
    for header in meta.headers.iter() {
        let size = header.layer_size;
        let per_texel: usize = header.channels.list.iter().map(|c| c.sample_type.bytes_per_sample()).sum();
        let claimed = size.width() as u128 * size.height() as u128 * per_texel as u128;
        if claimed > bytes.len() as u128 * MAX_EXPANSION {
            return Err(DecodeFailure::Message(format!(
                "the header claims {} × {} texels ({claimed} bytes of samples), more than a {}-byte file can hold",
                size.width(),
                size.height(),
                bytes.len()
            )));
        }
    }
    Ok(())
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
    use exr::prelude::WritableImage as _;
    // Compressed one block after another: the parallel writer puts the 64×64 tiles in the file
    // in the order they finish, so the same image would give different bytes from run to run.
    let channels = exr::prelude::SpecificChannels::rgb(|exr::math::Vec2(x, y): exr::math::Vec2<usize>| {
        let c = texels[y * width + x];
        (c.x, c.y, c.z)
    });
    exr::prelude::Image::from_channels((width, height), channels)
        .write()
        .non_parallel()
        .to_file(path)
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
