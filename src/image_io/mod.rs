//! Reading and writing image files: one reader per format, called from everywhere.
//!
//! | format | file | read | write |
//! |--------|------|------|-------|
//! | OpenEXR | `exr.rs` | [`RgbImage::read`]: first RGB layer, as f32 | [`write_exr`]: f32 RGB, lossless |
//! | Radiance RGBE | `hdr.rs` | [`RgbImage::read`] | — |
//! | PNG | `png.rs` | — | [`write_png`]: 8-bit sRGB, for a quick look |
//!
//! Images are linear RGB ([`RgbImage`], row-major from the top-left texel). Environment maps
//! are read here and the film is written here, so neither the lights nor the film know a file
//! format. Reading never panics on a bad file: every failure is an [`ImageError`] that names
//! the file and says what was wrong with it.

mod exr;
mod hdr;
mod png;

pub use self::exr::write_exr;
pub use self::png::{srgb8, write_png};

use crate::color::Rgb;
use std::path::{Path, PathBuf};

/// Most texels an image may have (2²⁸, 3 GiB of f32 RGB): a guard against corrupt headers.
pub const MAX_TEXELS: usize = 1 << 28;

/// What is wrong with the size or the texel buffer of an image.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ImageProblem {
    /// Width or height is 0.
    #[error("the image is empty ({width} × {height} texels)")]
    ZeroSize {
        /// Width in texels.
        width: usize,
        /// Height in texels.
        height: usize,
    },
    /// The texel buffer does not hold width × height texels.
    #[error("{width} × {height} image has {len} texels")]
    LengthMismatch {
        /// Width in texels.
        width: usize,
        /// Height in texels.
        height: usize,
        /// Length of the texel buffer.
        len: usize,
    },
    /// The image has more texels than Kiri will allocate.
    #[error("the image is too large ({width} × {height} texels; at most {MAX_TEXELS})")]
    TooLarge {
        /// Width in texels.
        width: usize,
        /// Height in texels.
        height: usize,
    },
}

/// Why an image file could not be read or written. Every variant names the file, and the
/// messages begin with it so that a caller can prefix what the file was for ("environment
/// map …").
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// The file extension is neither `.exr` nor `.hdr`.
    #[error("{}: unsupported file type {ext:?} (expected .exr or .hdr)", path.display())]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
        /// Its extension ("" if none).
        ext: String,
    },
    /// The file could not be read (missing, permissions…).
    #[error("{}: cannot read the file: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        error: std::io::Error,
    },
    /// The file is not a valid image of its format.
    #[error("{}: not a valid {format} image: {message}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// "OpenEXR" or "Radiance HDR".
        format: &'static str,
        /// The decoder's message.
        message: String,
    },
    /// The image read from, or to be written to, the file has an unusable size or buffer.
    #[error("{}: {problem}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: ImageProblem,
    },
    /// Writing the file failed.
    #[error("cannot write image {}: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Image file formats an [`RgbImage`] can be read from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileFormat {
    /// OpenEXR: the first layer with R, G and B channels (any sample type, read as f32; alpha
    /// is ignored, not multiplied in).
    Exr,
    /// Radiance RGBE (`.hdr`).
    Hdr,
}

impl FileFormat {
    /// The format named by the extension of `path` (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self, ImageError> {
        let ext = path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default();
        match ext.to_ascii_lowercase().as_str() {
            "exr" => Ok(FileFormat::Exr),
            "hdr" => Ok(FileFormat::Hdr),
            _ => Err(ImageError::UnsupportedFormat { path: path.to_owned(), ext }),
        }
    }

    fn name(self) -> &'static str {
        match self {
            FileFormat::Exr => "OpenEXR",
            FileFormat::Hdr => "Radiance HDR",
        }
    }
}

/// A linear RGB f32 image, row-major from the top-left texel.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Width in texels.
    pub width: usize,
    /// Height in texels.
    pub height: usize,
    /// `width × height` texels; texel `(x, y)` is `texels[y·width + x]`.
    pub texels: Vec<Rgb>,
}

impl RgbImage {
    /// Reads an image from `path`, the format chosen by the extension ([`FileFormat::from_path`]).
    /// Errors (never panics) for an unknown extension, an unreadable, corrupt or empty file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, ImageError> {
        let path = path.as_ref();
        let format = FileFormat::from_path(path)?;
        let bytes = std::fs::read(path).map_err(|error| ImageError::Io { path: path.to_owned(), error })?;
        Self::decode(&bytes, format, path)
    }

    /// Decodes an image held in memory (e.g. a map bundled with `include_bytes!`); `path` only
    /// names it in errors.
    pub fn decode(bytes: &[u8], format: FileFormat, path: &Path) -> Result<Self, ImageError> {
        let decode_error =
            |message: String| ImageError::Decode { path: path.to_owned(), format: format.name(), message };
        // Decoders of untrusted files have had panicking bugs; a corrupt map must be an error,
        // not a crash of the whole render.
        let decoded = std::panic::catch_unwind(|| match format {
            FileFormat::Exr => exr::decode_exr(bytes),
            FileFormat::Hdr => hdr::decode_hdr(bytes),
        })
        .map_err(|_| decode_error("the decoder panicked (corrupt file?)".to_owned()))?;
        let image = decoded.map_err(|e| match e {
            DecodeFailure::Message(m) => decode_error(m),
            DecodeFailure::Problem(problem) => ImageError::Invalid { path: path.to_owned(), problem },
        })?;
        image.check().map_err(|problem| ImageError::Invalid { path: path.to_owned(), problem })?;
        Ok(image)
    }

    /// Checks that the image is non-empty, not too large, and its buffer has the right length.
    pub fn check(&self) -> Result<(), ImageProblem> {
        check_size(self.width, self.height, self.texels.len())
    }

    /// Box-filters the image by an integer `factor`: each output texel is the plain mean of the
    /// (up to) `factor × factor` input texels it covers, so the output is `⌈W/f⌉ × ⌈H/f⌉` and
    /// partial boxes at the right and bottom edges average the texels they have. The mean is
    /// unweighted: for an equirectangular map the rows of one box differ in solid angle, which
    /// matters only in the rows next to the poles. `factor ≤ 1` returns a copy.
    pub fn downsample(&self, factor: usize) -> RgbImage {
        if factor <= 1 {
            return self.clone();
        }
        let (w, h) = (self.width.div_ceil(factor), self.height.div_ceil(factor));
        let mut texels = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let mut sum = glam::DVec3::ZERO;
                let mut count = 0usize;
                for yy in y * factor..((y + 1) * factor).min(self.height) {
                    for xx in x * factor..((x + 1) * factor).min(self.width) {
                        sum += self.texels[yy * self.width + xx].as_dvec3();
                        count += 1;
                    }
                }
                texels.push((sum / count as f64).as_vec3());
            }
        }
        RgbImage { width: w, height: h, texels }
    }
}

/// [`RgbImage::check`] of a `width × height` image held in a buffer of `len` texels: what the
/// writers check before they index the buffer.
fn check_size(width: usize, height: usize, len: usize) -> Result<(), ImageProblem> {
    if width == 0 || height == 0 {
        return Err(ImageProblem::ZeroSize { width, height });
    }
    if width.checked_mul(height).is_none_or(|n| n > MAX_TEXELS) {
        return Err(ImageProblem::TooLarge { width, height });
    }
    if len != width * height {
        return Err(ImageProblem::LengthMismatch { width, height, len });
    }
    Ok(())
}

/// How a decoder failed: its own message, or a problem with the size the file announced.
enum DecodeFailure {
    Message(String),
    Problem(ImageProblem),
}

/// Helpers for tests that build images and write files.
#[cfg(test)]
pub(crate) mod testing {
    use super::RgbImage;
    use crate::color::Rgb;
    use std::path::PathBuf;

    /// A `width × height` image whose texel `(x, y)` is `f(x, y)`.
    pub fn image(width: usize, height: usize, f: impl Fn(usize, usize) -> Rgb) -> RgbImage {
        let texels = (0..width * height).map(|i| f(i % width, i / width)).collect();
        RgbImage { width, height, texels }
    }

    /// A file path in the temp dir unique to this process and `name`.
    pub fn tmp_path(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("kiri-image-{}-{name}", std::process::id()))
    }
}

#[cfg(test)]
mod tests {
    use super::testing::{image, tmp_path};
    use super::*;

    #[test]
    fn check_rejects_bad_sizes() {
        assert_eq!(image(3, 2, |_, _| Rgb::ONE).check(), Ok(()));
        assert_eq!(image(0, 4, |_, _| Rgb::ONE).check(), Err(ImageProblem::ZeroSize { width: 0, height: 4 }));
        assert_eq!(
            RgbImage { width: 2, height: 2, texels: vec![Rgb::ONE; 3] }.check(),
            Err(ImageProblem::LengthMismatch { width: 2, height: 2, len: 3 })
        );
        let huge = RgbImage { width: 1 << 15, height: (1 << 13) + 1, texels: Vec::new() };
        assert!(matches!(huge.check(), Err(ImageProblem::TooLarge { .. })));
        let overflow = RgbImage { width: usize::MAX, height: 2, texels: Vec::new() };
        assert!(matches!(overflow.check(), Err(ImageProblem::TooLarge { .. })));
    }

    #[test]
    fn loader_errors_name_the_file() {
        let missing = tmp_path("does-not-exist.exr");
        let e = RgbImage::read(&missing).unwrap_err();
        eprintln!("{e}");
        assert!(matches!(e, ImageError::Io { .. }) && e.to_string().contains("does-not-exist.exr"), "{e}");

        for ext in ["exr", "hdr", "EXR"] {
            let text = tmp_path(&format!("text.{ext}"));
            std::fs::write(&text, "this is not an image\n").unwrap();
            let e = RgbImage::read(&text).unwrap_err();
            eprintln!("{e}");
            assert!(
                matches!(e, ImageError::Decode { .. }) && e.to_string().contains(&format!("text.{ext}")),
                "{e}"
            );
            std::fs::remove_file(&text).unwrap();
        }

        for name in ["map.png", "map", "map.exr.txt"] {
            let e = RgbImage::read(tmp_path(name)).unwrap_err();
            eprintln!("{e}");
            assert!(matches!(e, ImageError::UnsupportedFormat { .. }) && e.to_string().contains(name), "{e}");
        }

        // A Radiance header announcing a 0 × 0 image.
        let empty = tmp_path("empty.hdr");
        std::fs::write(&empty, "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 0\n").unwrap();
        let e = RgbImage::read(&empty).unwrap_err();
        eprintln!("{e}");
        assert!(e.to_string().contains("empty.hdr"), "{e}");
        std::fs::remove_file(&empty).unwrap();

        // A truncated EXR.
        let path = tmp_path("truncated.exr");
        let img = image(64, 32, |x, y| Rgb::new(x as f32, y as f32, 0.5));
        write_exr(&path, img.width, img.height, &img.texels).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        let e = RgbImage::read(&path).unwrap_err();
        eprintln!("{e}");
        assert!(matches!(e, ImageError::Decode { .. }) && e.to_string().contains("truncated.exr"), "{e}");
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn downsample_box_filters() {
        let img = image(5, 3, |x, y| Rgb::splat((x + 10 * y) as f32));
        let small = img.downsample(2);
        assert_eq!((small.width, small.height), (3, 2));
        assert_eq!(small.texels[0], Rgb::splat((0.0 + 1.0 + 10.0 + 11.0) / 4.0));
        assert_eq!(small.texels[2], Rgb::splat((4.0 + 14.0) / 2.0), "partial box at the right edge");
        assert_eq!(small.texels[5], Rgb::splat(24.0), "corner box with one texel");
        assert_eq!(img.downsample(1), img);
        // The mean radiance is preserved when the factor divides the size.
        let img = image(8, 4, |x, y| Rgb::splat((x * y) as f32));
        let mean =
            |i: &RgbImage| i.texels.iter().map(|c| f64::from(c.x)).sum::<f64>() / i.texels.len() as f64;
        assert!((mean(&img.downsample(4)) - mean(&img)).abs() < 1e-9);
    }
}
