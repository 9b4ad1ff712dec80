//! Image-based environment lights, importance-sampled by luminance × solid angle.
//!
//! In a scene file (`docs/scene-format.md`):
//!
//! ```toml
//! [light]
//! type = "envmap"
//! path = "sky.exr"
//! mapping = "equirectangular"
//! scale = 1.0
//! rotation = 0.0
//! ```
//!
//! | key        | meaning                                                              | default |
//! |------------|----------------------------------------------------------------------|---------|
//! | `path`     | `.exr` (first RGB(A) layer) or Radiance `.hdr`, relative to the scene file | — |
//! | `mapping`  | `"equirectangular"` or `"angular"` ([`EnvMapping`])                  | equirectangular |
//! | `scale`    | multiplies every texel (unitless, ≥ 0)                               | 1 |
//! | `rotation` | rotation of the map about +Y, in degrees (see [`Envmap::new`])       | 0 |
//!
//! The format is chosen by the extension, case-insensitively ([`RgbImage::read`]).
//!
//! **Lookup** is bilinear between texel centres ([`super::bilinear`]), as Mitsuba 3 filters
//! its environment maps: a 1024 × 512 probe seen behind a 256-pixel-wide camera no longer shows
//! its texels as blocks. The longitude of an equirectangular map wraps across the seam; the
//! half texel at the poles (and at an angular map's image edges) keeps the edge texel.
//!
//! **Mappings** from directions to image coordinates `(s, t)`, their Jacobians `dω/(ds dt)` and
//! the texels' solid-angle factors are derived in [`super::mapping`].
//!
//! **Sampling** follows the filtered map. Every texel carries a weight, its luminance × the
//! mapping's solid-angle factor (sin θ at the texel centre for equirectangular maps, `sin(πr)/r`
//! at the centre for interior texels of angular maps), and the weights are interpolated like the
//! colours; [`FilteredImage`] draws image points with density exactly that interpolated weight
//! over its integral, `pdf_st`, and a point maps to a direction with density per solid angle
//! `pdf_st / (dω/ds dt)`. [`Envmap::pdf`] evaluates the same interpolant at any direction, so a
//! light sample and a path that escapes in the same direction see the same density (up to the
//! f32 rounding of the direction ↔ image round trip, ~10⁻⁶ relative).
//! Angular texels that straddle the rim of the disc are weighted by their solid angle inside
//! the disc (by quadrature); a point drawn outside the disc is not a direction, and
//! [`Envmap::sample`] then returns `pdf = 0` (a failed sample). The Jacobian vanishes at the
//! rim, so the rim weighs little and failures shrink fast with resolution. So an angular map's
//! pdf integrates to 1 minus the failure rate, and every estimator that skips failed samples
//! stays unbiased. Texels entirely outside the disc are black and have weight 0. A map that is
//! black everywhere is sampled by solid angle alone (≈ uniformly over the sphere).

use super::LightSample;
use super::bilinear::FilteredImage;
use super::mapping::{EnvMapping, solid_angle_factors, texel_index};
use crate::color::{Rgb, luminance};
use crate::image_io::{ImageError, ImageProblem, RgbImage};
use glam::Vec3;
use std::path::{Path, PathBuf};

/// What is wrong with an image given to [`Envmap::new`], or with the map's parameters.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EnvmapProblem {
    /// The image is unusable whatever it maps (empty, too large, a buffer of the wrong length).
    #[error(transparent)]
    Image(#[from] ImageProblem),
    /// An angular map must be square.
    #[error("an angular map must be square, got {width} × {height} texels")]
    AngularNotSquare {
        /// Width in texels.
        width: usize,
        /// Height in texels.
        height: usize,
    },
    /// The scale must be finite and non-negative.
    #[error("scale must be finite and ≥ 0, got {0}")]
    InvalidScale(f32),
    /// The rotation must be finite.
    #[error("rotation must be a finite number of degrees, got {0}")]
    InvalidRotation(f32),
}

/// Why an environment map could not be loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum EnvmapError {
    /// The image file could not be read; the [`ImageError`] names the file and says why.
    // Not `#[source]`: the message already contains the image error's, and a source would
    // print it twice in an error chain.
    #[error("environment map {0}")]
    Read(ImageError),
    /// The image was read but cannot be used as a map.
    #[error("environment map {}: {problem}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: EnvmapProblem,
    },
}

/// An image that cannot be read is a map that cannot be loaded: what `?` on [`RgbImage::read`]
/// or [`RgbImage::decode`] gives in a map loader (written out, not derived with `#[from]`,
/// which would also make the image error the source; see [`EnvmapError::Read`]).
impl From<ImageError> for EnvmapError {
    fn from(error: ImageError) -> Self {
        EnvmapError::Read(error)
    }
}

/// An environment map: radiance from every direction looked up in an image, with a sampling
/// distribution proportional to luminance × solid angle over its texels.
#[derive(Clone, Debug)]
pub struct Envmap {
    mapping: EnvMapping,
    width: usize,
    height: usize,
    scale: f32,
    rotation_deg: f32,
    cos_rot: f32,
    sin_rot: f32,
    /// The sanitised, unscaled texels (invalid values and texels outside an angular disc set
    /// to 0), filtered bilinearly, with the sampler that follows the filtered weights.
    filtered: FilteredImage,
    invalid_texels: usize,
}

impl Envmap {
    /// A map from `image` covering the sphere with `mapping`, radiance multiplied by `scale`.
    ///
    /// `rotation_deg` rotates the map about +Y, right-handed (counter-clockwise seen from
    /// above, +Z towards +X): what the unrotated map shows in map direction `m` is seen in
    /// world direction `R_y(rotation)·m`. With 90°, the map's +Z appears at +X and its −Z (the
    /// left edge of an equirectangular image) at −X.
    ///
    /// Texels with a NaN, infinite or negative channel have those channels set to 0; their
    /// number is [`invalid_texels`](Self::invalid_texels), for the caller to warn about.
    pub fn new(
        image: RgbImage,
        mapping: EnvMapping,
        scale: f32,
        rotation_deg: f32,
    ) -> Result<Self, EnvmapProblem> {
        image.check()?;
        let RgbImage { width, height, mut texels } = image;
        if mapping == EnvMapping::Angular && width != height {
            return Err(EnvmapProblem::AngularNotSquare { width, height });
        }
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(EnvmapProblem::InvalidScale(scale));
        }
        if !rotation_deg.is_finite() {
            return Err(EnvmapProblem::InvalidRotation(rotation_deg));
        }

        // Sanitise texels.
        let mut invalid_texels = 0;
        for t in &mut texels {
            let valid = |c: f32| c.is_finite() && c >= 0.0;
            if !(valid(t.x) && valid(t.y) && valid(t.z)) {
                invalid_texels += 1;
                *t = Rgb::from_array(t.to_array().map(|c| if valid(c) { c } else { 0.0 }));
            }
        }

        // Solid-angle factor per texel; 0 marks angular texels outside the disc, made black.
        let factor = solid_angle_factors(mapping, width, height);
        for (t, &f) in texels.iter_mut().zip(&factor) {
            if f == 0.0 {
                *t = Rgb::ZERO;
            }
        }
        let mut weights: Vec<f32> = texels.iter().zip(&factor).map(|(&t, &f)| luminance(t) * f).collect();
        if weights.iter().all(|&w| w == 0.0) {
            // Black map: sample by solid angle, not uniformly over texels (which would pick an
            // angular map's outside texels).
            weights = factor;
        }
        let filtered =
            FilteredImage::new(&texels, &weights, width, height, mapping == EnvMapping::Equirectangular);
        let (sin_rot, cos_rot) = f64::from(rotation_deg).to_radians().sin_cos();
        Ok(Self {
            mapping,
            width,
            height,
            scale,
            rotation_deg,
            cos_rot: cos_rot as f32,
            sin_rot: sin_rot as f32,
            filtered,
            invalid_texels,
        })
    }

    /// Reads the image at `path` ([`RgbImage::read`]) and builds the map ([`Envmap::new`]).
    /// Check [`invalid_texels`](Self::invalid_texels) afterwards to warn about clamped texels.
    pub fn load(
        path: impl AsRef<Path>,
        mapping: EnvMapping,
        scale: f32,
        rotation_deg: f32,
    ) -> Result<Self, EnvmapError> {
        let path = path.as_ref();
        let image = RgbImage::read(path)?;
        Self::new(image, mapping, scale, rotation_deg)
            .map_err(|problem| EnvmapError::Invalid { path: path.to_owned(), problem })
    }

    /// Number of texels that had a NaN, infinite or negative channel and were clamped to 0.
    pub fn invalid_texels(&self) -> usize {
        self.invalid_texels
    }

    /// The mapping.
    pub fn mapping(&self) -> EnvMapping {
        self.mapping
    }

    /// Image size `[width, height]` in texels.
    pub fn size(&self) -> [usize; 2] {
        [self.width, self.height]
    }

    /// Radiance multiplier.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// Rotation about +Y in degrees.
    pub fn rotation_deg(&self) -> f32 {
        self.rotation_deg
    }

    /// Unscaled, sanitised texel `(x, y)` (`(0, 0)` is the top-left).
    pub fn texel(&self, x: usize, y: usize) -> Rgb {
        self.filtered.texel(x, y)
    }

    /// World direction → map direction: R_y(−rotation).
    #[inline]
    fn to_map(&self, d: Vec3) -> Vec3 {
        Vec3::new(d.x * self.cos_rot - d.z * self.sin_rot, d.y, d.x * self.sin_rot + d.z * self.cos_rot)
    }

    /// Map direction → world direction: R_y(rotation).
    #[inline]
    fn to_world(&self, m: Vec3) -> Vec3 {
        Vec3::new(m.x * self.cos_rot + m.z * self.sin_rot, m.y, -m.x * self.sin_rot + m.z * self.cos_rot)
    }

    /// The texel `[x, y]` whose area the world direction `dir` falls in (the one whose centre
    /// [`eval`](Self::eval)'s filter weighs most).
    #[inline]
    pub fn lookup(&self, dir: Vec3) -> [usize; 2] {
        let st = self.mapping.direction_to_st(self.to_map(dir));
        [texel_index(st[0], self.width), texel_index(st[1], self.height)]
    }

    /// Radiance arriving from world direction `dir` (unit, towards the sky): scale × the
    /// bilinearly filtered map.
    #[inline]
    pub fn eval(&self, dir: Vec3) -> Rgb {
        self.eval_pdf(dir).0
    }

    /// Density per solid angle (1/sr) with which [`sample`](Self::sample) returns `dir`.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        self.eval_pdf(dir).1
    }

    /// [`eval`](Self::eval) and [`pdf`](Self::pdf) together — what an escaping path needs for
    /// MIS — from one mapping and one filtered read.
    #[inline]
    pub fn eval_pdf(&self, dir: Vec3) -> (Rgb, f32) {
        let m = self.to_map(dir);
        let value = self.filtered.eval(self.mapping.direction_to_st(m));
        let pdf = self.solid_angle_pdf(value.pdf, m);
        (value.rgb * self.scale, pdf)
    }

    /// pdf per solid angle from the image-space pdf at map direction `m`: pdf_st / (dω/ds dt).
    #[inline]
    fn solid_angle_pdf(&self, pdf_st: f32, m: Vec3) -> f32 {
        if pdf_st == 0.0 {
            return 0.0;
        }
        let jacobian = self.mapping.jacobian(m);
        let pdf = pdf_st / jacobian;
        // At the poles (equirectangular) or the rim (angular) the Jacobian vanishes: a
        // measure-zero set of directions, reported as "cannot be sampled".
        if jacobian > 0.0 && pdf.is_finite() { pdf } else { 0.0 }
    }

    /// Starts loading the texel record that [`sample`](Self::sample)`(u)` reads first.
    #[inline]
    pub fn prefetch(&self, u: [f32; 2]) {
        self.filtered.prefetch(u);
    }

    /// Samples a direction with density ∝ the filtered luminance × solid angle from
    /// `u ∈ [0, 1)²`. `radiance` and `pdf` are the filtered map's at the drawn image point,
    /// which [`eval`](Self::eval) and [`pdf`](Self::pdf) reproduce at the returned `wi` up to the
    /// rounding of the round trip; `pdf == 0` marks a failed sample (see the module docs), whose
    /// `wi` is an arbitrary unit vector and `radiance` 0.
    #[inline]
    pub fn sample(&self, u: [f32; 2]) -> LightSample {
        let drawn = self.filtered.sample(u);
        let Some(m) = self.mapping.st_to_direction(drawn.st) else {
            return LightSample { wi: Vec3::Y, radiance: Rgb::ZERO, pdf: 0.0 };
        };
        let pdf = self.solid_angle_pdf(drawn.value.pdf, m);
        let radiance = if pdf > 0.0 { drawn.value.rgb * self.scale } else { Rgb::ZERO };
        LightSample { wi: self.to_world(m).normalize(), radiance, pdf }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_io::testing::{image, tmp_path};
    use crate::image_io::write_exr;
    use crate::light::mapping::reference::rotate_y;
    use crate::sampler::Sampler;
    use crate::sampling::sample_uniform_sphere;

    fn map(img: RgbImage, mapping: EnvMapping, rotation_deg: f32) -> Envmap {
        Envmap::new(img, mapping, 1.0, rotation_deg).unwrap()
    }

    #[test]
    fn equirect_convention() {
        // 5 × 3 texels so that the axes fall inside texels, not on their edges.
        let env =
            map(image(5, 3, |x, y| Rgb::new(x as f32, y as f32, 1.0)), EnvMapping::Equirectangular, 0.0);
        assert_eq!(env.lookup(Vec3::NEG_Z), [0, 1], "−Z is the left edge, s = 0");
        assert_eq!(env.lookup(Vec3::X), [1, 1], "+X is s = 1/4");
        assert_eq!(env.lookup(Vec3::Z), [2, 1], "+Z is the centre column, s = 1/2");
        assert_eq!(env.lookup(Vec3::NEG_X), [3, 1], "−X is s = 3/4");
        assert_eq!(
            env.lookup(Vec3::new(-0.01, 0.0, -1.0).normalize()),
            [4, 1],
            "just left of −Z wraps to the right edge"
        );
        assert_eq!(env.lookup(Vec3::Y)[1], 0, "+Y is the top row");
        assert_eq!(env.lookup(Vec3::NEG_Y)[1], 2, "−Y is the bottom row");
        // +X is s = 1/4, a quarter texel left of texel 1's centre (s = 0.3): the filter mixes
        // texels 0 and 1 as 1/4 : 3/4.
        assert_eq!(env.eval(Vec3::X), Rgb::new(0.75, 1.0, 1.0));
        // Left half red, right half green: pure at the texel centres, mixed at the seam.
        let rg =
            map(image(2, 1, |x, _| if x == 0 { Rgb::X } else { Rgb::Y }), EnvMapping::Equirectangular, 0.0);
        assert_eq!(rg.eval(Vec3::X), Rgb::X);
        assert_eq!(rg.eval(Vec3::NEG_X), Rgb::Y);
        let seam = rg.eval(Vec3::NEG_Z);
        assert!((seam - Rgb::new(0.5, 0.5, 0.0)).abs().max_element() < 1e-6, "{seam:?}");
        let past = rg.eval(Vec3::new(-0.01, 0.0, -1.0).normalize());
        assert!(past.y > past.x && past.x > 0.49, "just left of −Z, across the seam: {past:?}");
        // Scale multiplies.
        let scaled =
            Envmap::new(image(2, 1, |_, _| Rgb::ONE), EnvMapping::Equirectangular, 2.5, 0.0).unwrap();
        assert_eq!(scaled.eval(Vec3::X), Rgb::splat(2.5));
    }

    #[test]
    fn angular_convention() {
        let env = map(image(5, 5, |x, y| Rgb::new(x as f32, y as f32, 1.0)), EnvMapping::Angular, 0.0);
        assert_eq!(env.lookup(Vec3::NEG_Z), [2, 2], "−Z is the centre");
        assert_eq!(env.lookup(Vec3::X), [3, 2], "+X is right of the centre, r = 1/2");
        assert_eq!(env.lookup(Vec3::NEG_X), [1, 2]);
        assert_eq!(env.lookup(Vec3::Y), [2, 1], "+Y is up");
        assert_eq!(env.lookup(Vec3::NEG_Y), [2, 3]);
        assert_eq!(env.lookup(Vec3::Z), [4, 2], "+Z is on the rim");
        let e = 1e-3_f32;
        assert_eq!(env.lookup(Vec3::new(0.0, e.sin(), e.cos())), [2, 0], "near +Z from +Y: top rim");
        assert_eq!(env.lookup(Vec3::new(-e.sin(), 0.0, e.cos())), [0, 2], "near +Z from −X: left rim");
        // 45° from −Z towards +X+Y lands at r = 1/4 on the diagonal.
        let d = Vec3::new(1.0, 1.0, -2.0_f32.sqrt()).normalize();
        let st = EnvMapping::Angular.direction_to_st(d);
        // (u, v) = (1, 1)/√2 · r with r = 1/4, and s = (1 + u)/2, t = (1 − v)/2.
        let uv = 0.25 / 2.0_f64.sqrt();
        let (s, t) = ((1.0 + uv) / 2.0, (1.0 - uv) / 2.0);
        assert!((f64::from(st[0]) - s).abs() < 1e-6 && (f64::from(st[1]) - t).abs() < 1e-6, "{st:?}");
        // Texels entirely outside the disc are black and never sampled.
        let env = map(image(8, 8, |_, _| Rgb::ONE), EnvMapping::Angular, 0.0);
        assert_eq!(env.texel(0, 0), Rgb::ZERO);
        assert_eq!(env.texel(7, 7), Rgb::ZERO);
        assert_eq!(env.texel(0, 3), Rgb::ONE, "a rim texel is kept");
        assert!(matches!(
            Envmap::new(image(4, 2, |_, _| Rgb::ONE), EnvMapping::Angular, 1.0, 0.0),
            Err(EnvmapProblem::AngularNotSquare { width: 4, height: 2 })
        ));
    }

    #[test]
    fn rotation_convention() {
        let img = image(5, 3, |x, y| Rgb::new(x as f32, y as f32, 1.0));
        let base = map(img.clone(), EnvMapping::Equirectangular, 0.0);
        let rot = map(img, EnvMapping::Equirectangular, 90.0);
        // R_y(90°): +Z → +X, −Z → −X.
        let rot90 = |m: Vec3| Vec3::new(m.z, m.y, -m.x);
        assert_eq!((rot90(Vec3::Z), rot90(Vec3::NEG_Z)), (Vec3::X, Vec3::NEG_X));
        // Directions a little off the axes, so that none sits on the s = 0 seam.
        let near = |d: Vec3| (d + Vec3::new(0.1, 0.05, 0.1)).normalize();
        assert_eq!(base.lookup(near(Vec3::NEG_Z)), [0, 1]);
        assert_eq!(rot.lookup(near(Vec3::X)), base.lookup(Vec3::Z), "90°: the map's +Z appears at +X");
        for m in [Vec3::Z, Vec3::NEG_Z, Vec3::X, Vec3::NEG_X].map(near) {
            assert_eq!(
                rot.lookup(rot90(m)),
                base.lookup(m),
                "90°: map direction {m} appears at {}",
                rot90(m)
            );
        }
        for (mapping, deg) in [(EnvMapping::Equirectangular, 37.0), (EnvMapping::Angular, -200.0)] {
            let img = image(16, 16, |x, y| Rgb::new(x as f32, y as f32, 1.0));
            let (base, rot) = (map(img.clone(), mapping, 0.0), map(img, mapping, deg));
            let mut s = Sampler::new(14, 0, 0);
            let n = 10_000;
            let same = (0..n)
                .filter(|_| {
                    let m = sample_uniform_sphere(s.next_2d());
                    let d = rotate_y(m.as_dvec3(), f64::from(deg)).as_vec3();
                    (rot.eval(d) - base.eval(m)).abs().max_element() <= 1e-4 * 16.0
                })
                .count();
            // The filtered map is continuous, so the rotation's rounding moves the value by
            // ~10⁻⁶ of its range; only an angular map's rim (where +Z spans the whole circle)
            // may differ more.
            assert!(same >= n - 10, "{mapping:?}: {same} of {n}");
        }
    }

    #[test]
    fn invalid_texels_are_clamped_and_counted() {
        let mut img = image(4, 2, |_, _| Rgb::ONE);
        img.texels[1] = Rgb::new(f32::NAN, 1.0, 1.0);
        img.texels[2] = Rgb::new(1.0, -2.0, f32::INFINITY);
        img.texels[5] = Rgb::new(1.0, 1.0, f32::NEG_INFINITY);
        let env = map(img, EnvMapping::Equirectangular, 0.0);
        assert_eq!(env.invalid_texels(), 3);
        assert_eq!(env.texel(1, 0), Rgb::new(0.0, 1.0, 1.0));
        assert_eq!(env.texel(2, 0), Rgb::new(1.0, 0.0, 0.0));
        assert_eq!(env.texel(1, 1), Rgb::new(1.0, 1.0, 0.0));
        assert_eq!(env.texel(0, 0), Rgb::ONE);
        let smp = env.sample([0.3, 0.6]);
        assert!(smp.pdf.is_finite() && smp.radiance.is_finite());
    }

    #[test]
    fn invalid_parameters_are_errors() {
        let one = || image(2, 1, |_, _| Rgb::ONE);
        let eq = EnvMapping::Equirectangular;
        assert!(matches!(
            Envmap::new(image(0, 0, |_, _| Rgb::ONE), eq, 1.0, 0.0),
            Err(EnvmapProblem::Image(ImageProblem::ZeroSize { .. }))
        ));
        assert!(matches!(
            Envmap::new(RgbImage { width: 2, height: 2, texels: vec![Rgb::ONE; 3] }, eq, 1.0, 0.0),
            Err(EnvmapProblem::Image(ImageProblem::LengthMismatch { len: 3, .. }))
        ));
        assert!(matches!(Envmap::new(one(), eq, -1.0, 0.0), Err(EnvmapProblem::InvalidScale(_))));
        assert!(matches!(Envmap::new(one(), eq, f32::NAN, 0.0), Err(EnvmapProblem::InvalidScale(_))));
        assert!(matches!(Envmap::new(one(), eq, 1.0, f32::INFINITY), Err(EnvmapProblem::InvalidRotation(_))));
    }

    #[test]
    fn loader_errors_name_the_file() {
        // Read errors are the image reader's (tested in `image_io`), prefixed with what the
        // file was for.
        let missing = tmp_path("does-not-exist.exr");
        let e = Envmap::load(&missing, EnvMapping::Equirectangular, 1.0, 0.0).unwrap_err();
        eprintln!("{e}");
        assert!(matches!(e, EnvmapError::Read(ImageError::Io { .. })), "{e}");
        assert!(
            e.to_string().starts_with("environment map ") && e.to_string().contains("does-not-exist.exr"),
            "{e}"
        );
        let e = Envmap::load(tmp_path("map.png"), EnvMapping::Equirectangular, 1.0, 0.0).unwrap_err();
        assert!(matches!(e, EnvmapError::Read(ImageError::UnsupportedFormat { .. })), "{e}");
        assert!(e.to_string().contains("map.png"), "{e}");

        // A non-square file as an angular map.
        let path = tmp_path("wide.exr");
        write_exr(&path, 4, 2, &[Rgb::ONE; 8]).unwrap();
        let e = Envmap::load(&path, EnvMapping::Angular, 1.0, 0.0).unwrap_err();
        eprintln!("{e}");
        assert!(
            matches!(e, EnvmapError::Invalid { problem: EnvmapProblem::AngularNotSquare { .. }, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("wide.exr") && e.to_string().contains("square"), "{e}");
        std::fs::remove_file(&path).unwrap();
    }

    /// A map loaded from a file has the file's texels, sanitised.
    #[test]
    fn load_reads_and_sanitises_the_file() {
        let path = tmp_path("load.exr");
        let mut img = image(7, 3, |x, y| Rgb::new(x as f32 * 0.37, y as f32 + 1e-3, 1e4 / (1.0 + x as f32)));
        img.texels[4] = Rgb::new(-1.0, f32::NAN, 2.0);
        write_exr(&path, img.width, img.height, &img.texels).unwrap();
        let env = Envmap::load(&path, EnvMapping::Equirectangular, 1.0, 0.0).unwrap();
        assert_eq!(env.size(), [7, 3]);
        assert_eq!(env.invalid_texels(), 1);
        assert_eq!(env.texel(4, 0), Rgb::new(0.0, 0.0, 2.0));
        assert_eq!(env.texel(6, 2), img.texels[20]);
        std::fs::remove_file(&path).unwrap();
    }

    /// The four real probes kept beside the project (`../shared/data/envmaps`) all load as
    /// 1024 × 512 maps with finite, positive mean luminance. Missing maps fail the test rather
    /// than skip it: a test that passes without its data tests nothing.
    #[test]
    fn real_maps_load() {
        const MAPS: [&str; 4] = ["courtyard.exr", "forest.exr", "studio.exr", "sunset.exr"];
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/envmaps");
        assert!(
            dir.is_dir(),
            "{} is missing: it must hold the real probes {MAPS:?} this test reads",
            dir.display()
        );
        let missing: Vec<&str> = MAPS.iter().copied().filter(|name| !dir.join(name).is_file()).collect();
        assert!(missing.is_empty(), "{} lacks {missing:?} (expected all of {MAPS:?})", dir.display());
        for name in MAPS {
            let path = dir.join(name);
            let env = Envmap::load(&path, EnvMapping::Equirectangular, 1.0, 0.0).unwrap();
            let [w, h] = env.size();
            let mean: f64 = (0..w * h).map(|i| f64::from(luminance(env.texel(i % w, i / w)))).sum::<f64>()
                / (w * h) as f64;
            eprintln!(
                "{}: {:?}, {} invalid texels, mean luminance {mean:.4}",
                path.display(),
                env.size(),
                env.invalid_texels()
            );
            assert_eq!(env.size(), [1024, 512], "{name}");
            assert!(mean.is_finite() && mean > 0.0, "{name}: mean luminance {mean}");
        }
    }
}
