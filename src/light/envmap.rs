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
//! **Lookup** is nearest-texel: the map is piecewise constant over texels, and the sampling
//! distribution is built over exactly the same texels, so [`Envmap::pdf`] is proportional to
//! luminance inside every texel (up to the mapping's Jacobian) and [`Envmap::sample`] can return
//! the radiance and pdf of precisely the texel its direction looks up.
//!
//! **Mappings.** Both are functions from a unit direction `d` in *map space* (towards the sky,
//! +Y up) to normalised image coordinates `(s, t) ∈ [0, 1]²`, `s` to the right and `t` down,
//! texel `(⌊s·W⌋, ⌊t·H⌋)`:
//!
//! * Equirectangular (latitude–longitude, Mitsuba 3's convention): `s = atan2(d.x, −d.z)/(2π)
//!   mod 1`, `t = arccos(d.y)/π`. The left edge (`s = 0`) is −Z, `s = 1/4` is +X, the centre
//!   column `s = 1/2` is +Z and `s = 3/4` is −X; the top row is +Y. The inverse is
//!   `d = (sin φ sin θ, cos θ, −cos φ sin θ)` with `φ = 2πs`, `θ = πt`, and the solid angle of
//!   an image element is `dω = 2π² sin θ ds dt`.
//! * Angular map (Debevec's light probes): a square image whose inscribed disc shows the whole
//!   sphere, the probe looking along −Z with +Y up. With `θ' = arccos(−d.z)` the angle from −Z,
//!   `(u, v) = (d.x, d.y) · θ' / (π sin θ')` ∈ the unit disc (so `|(u, v)| = θ'/π`), and
//!   `s = (u + 1)/2`, `t = (1 − v)/2`. −Z is the centre, +X the right, +Y the top, and +Z the
//!   whole rim. In polar coordinates `(r, α)` of the disc, `d = (sin πr cos α, sin πr sin α,
//!   −cos πr)`, so `dω = sin θ' dθ' dα = π sin(πr) dr dα = π sin(πr)/r du dv`, and with
//!   `du dv = 4 ds dt`, **`dω = 4π sin(πr)/r ds dt`** (→ 4π² at the centre, 0 at the rim).
//!
//! **Sampling.** A [`Distribution2D`] over texels with weight luminance × the mapping's
//! solid-angle factor (sin θ at the texel centre for equirectangular maps, `sin(πr)/r` at the
//! centre for interior texels of angular maps) picks a texel and a point uniformly in it; the
//! point is mapped to a direction, and the density per solid angle is `pdf_st / (dω/ds dt)`.
//! Angular texels that straddle the rim of the disc are weighted by their solid angle inside
//! the disc (by quadrature); a point drawn in their outside part is not a direction, and
//! [`Envmap::sample`] then returns `pdf = 0` (a failed sample). The Jacobian vanishes at the
//! rim, so these texels weigh little and failures shrink fast with resolution: 1.3 % of the
//! samples of a black 8 × 8 map, 0.3 % for 16 × 16 noise, ~10⁻⁶ for a 512 × 512 probe (21 % for
//! a 1 × 1 map, the disc's complement). So an angular map's pdf integrates to 1 minus the
//! failure rate, and every estimator that skips failed samples stays unbiased. Texels entirely
//! outside the disc are black and never sampled. A map that is black everywhere is sampled by
//! solid angle alone (≈ uniformly over the sphere).

use super::LightSample;
use super::distribution::Distribution2D;
use crate::color::{Rgb, luminance};
use crate::image_io::{ImageError, ImageProblem, RgbImage};
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::f32::consts::PI;
use std::path::{Path, PathBuf};

/// How an image covers the sphere of directions (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnvMapping {
    /// Latitude–longitude map, `W = 2H` usually, +Y up, −Z at the left edge.
    #[default]
    Equirectangular,
    /// Debevec's angular light probe: the disc inscribed in a square image, centre = −Z.
    Angular,
}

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
    /// The sampling distribution over texels, each cell carrying its sanitised, unscaled
    /// texel (invalid values and texels outside an angular disc set to 0): a draw, and a
    /// lookup of radiance and density together, read one record.
    distribution: Distribution2D<Rgb>,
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
        let distribution = Distribution2D::with_payload(&weights, width, height, texels);
        let (sin_rot, cos_rot) = f64::from(rotation_deg).to_radians().sin_cos();
        Ok(Self {
            mapping,
            width,
            height,
            scale,
            rotation_deg,
            cos_rot: cos_rot as f32,
            sin_rot: sin_rot as f32,
            distribution,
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
        let image = RgbImage::read(path).map_err(EnvmapError::Read)?;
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
        *self.distribution.payload(x, y)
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

    /// The texel `[x, y]` that [`eval`](Self::eval) reads for the world direction `dir`.
    #[inline]
    pub fn lookup(&self, dir: Vec3) -> [usize; 2] {
        let st = self.mapping.direction_to_st(self.to_map(dir));
        [texel_index(st[0], self.width), texel_index(st[1], self.height)]
    }

    /// Radiance arriving from world direction `dir` (unit, towards the sky): scale × the
    /// nearest texel.
    #[inline]
    pub fn eval(&self, dir: Vec3) -> Rgb {
        self.eval_pdf(dir).0
    }

    /// Density per solid angle (1/sr) with which [`sample`](Self::sample) returns `dir`.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        self.eval_pdf(dir).1
    }

    /// [`eval`](Self::eval) and [`pdf`](Self::pdf) together — what an escaping path needs for
    /// MIS — from one mapping and one read of the texel's record.
    #[inline]
    pub fn eval_pdf(&self, dir: Vec3) -> (Rgb, f32) {
        let m = self.to_map(dir);
        let st = self.mapping.direction_to_st(m);
        let (texel, pdf_st) = self.distribution.lookup(st).unwrap_or((Rgb::ZERO, 0.0));
        (texel * self.scale, self.solid_angle_pdf(pdf_st, m))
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
        self.distribution.prefetch(u);
    }

    /// Samples a direction with density ∝ luminance (per solid angle, up to the nearest-texel
    /// structure) from `u ∈ [0, 1)²`. `radiance` and `pdf` are bit for bit those of
    /// [`eval`](Self::eval) and [`pdf`](Self::pdf) at the returned `wi`; `pdf == 0` marks a
    /// failed sample (see the module docs), whose `wi` is an arbitrary unit vector and
    /// `radiance` 0.
    pub fn sample(&self, u: [f32; 2]) -> LightSample {
        let (sample, texel) = self.distribution.sample(u);
        let [x, y] = sample.index;
        let centre = [(x as f32 + 0.5) / self.width as f32, (y as f32 + 0.5) / self.height as f32];
        // Rounding in the mapping can carry a point drawn next to a texel edge into the
        // neighbouring texel, whose radiance and pdf differ (it may be black, with pdf 0). Then
        // nudge the point towards its texel's centre until the returned direction looks up the
        // texel that was drawn. This is needed for about one sample in a million and moves it
        // by at most 5 % of a texel, within its texel: the distribution is unchanged.
        for nudge in [0.0, 1e-3, 1e-2, 0.1] {
            let st = [0, 1].map(|k| sample.p[k] + (centre[k] - sample.p[k]) * nudge);
            let Some(m) = self.mapping.st_to_direction(st) else {
                return LightSample { wi: Vec3::Y, radiance: Rgb::ZERO, pdf: 0.0 };
            };
            let wi = self.to_world(m).normalize();
            // What `eval(wi)` and `pdf(wi)` compute, reusing the drawn texel's image-space pdf
            // (the same expression as `Distribution2D::pdf` for that texel).
            let m_back = self.to_map(wi);
            if (nudge == 0.0 && self.round_trip_is_safe(st, sample.index))
                || self.lookup_map(m_back) == sample.index
            {
                let pdf = self.solid_angle_pdf(sample.pdf, m_back);
                let radiance = if pdf > 0.0 { texel * self.scale } else { Rgb::ZERO };
                return LightSample { wi, radiance, pdf };
            }
        }
        // Not reached in practice; stay consistent with eval/pdf anyway.
        let wi = self.mapping.st_to_direction(sample.p).map_or(Vec3::Y, |m| self.to_world(m).normalize());
        let pdf = self.pdf(wi);
        LightSample { wi, radiance: if pdf > 0.0 { self.eval(wi) } else { Rgb::ZERO }, pdf }
    }
}

impl Envmap {
    /// Texel of a map-space direction, as [`lookup`](Self::lookup) computes it.
    #[inline]
    fn lookup_map(&self, m: Vec3) -> [usize; 2] {
        let st = self.mapping.direction_to_st(m);
        [texel_index(st[0], self.width), texel_index(st[1], self.height)]
    }

    /// Whether the point `st`, drawn in texel `index` of an equirectangular map, is so far from
    /// the texel's edges and from the poles that mapping it to a direction and back cannot
    /// leave the texel — so [`sample`](Self::sample) may skip the check (an `atan2` and an
    /// `acos`). The round trip (sin/cos, rotation, normalisation, rotation back, atan2, acos)
    /// moves s by ≲ 10⁻⁷/sin θ and t by ≲ 2·10⁻⁷/(π sin θ) in f32; away from the poles
    /// (t ∈ [0.02, 0.98], sin θ ≥ 0.06) that is < 2·10⁻⁶, and the margin is 2·10⁻⁵ — ten
    /// times more. Angular maps always check.
    #[inline]
    fn round_trip_is_safe(&self, st: [f32; 2], index: [usize; 2]) -> bool {
        const MARGIN: f32 = 2e-5;
        if self.mapping != EnvMapping::Equirectangular || !(0.02..=0.98).contains(&st[1]) {
            return false;
        }
        let inside = |x: f32, i: usize, n: usize| {
            let (lo, hi) = (i as f32 / n as f32, (i + 1) as f32 / n as f32);
            x - lo >= MARGIN && hi - x >= MARGIN
        };
        inside(st[0], index[0], self.width) && inside(st[1], index[1], self.height)
    }
}

/// `⌊x·n⌋` clamped to `n − 1`: the same expression as
/// [`Distribution2D::pdf`](super::Distribution2D::pdf), so lookup and pdf always pick the same
/// texel.
#[inline]
fn texel_index(x: f32, n: usize) -> usize {
    ((x * n as f32) as usize).min(n - 1)
}

impl EnvMapping {
    /// Normalised image coordinates `[s, t] ∈ [0, 1]²` of a unit map-space direction.
    #[inline]
    pub fn direction_to_st(self, d: Vec3) -> [f32; 2] {
        match self {
            EnvMapping::Equirectangular => {
                let s = d.x.atan2(-d.z) * (0.5 / PI);
                let s = s - s.floor();
                let t = d.y.clamp(-1.0, 1.0).acos() * (1.0 / PI);
                [s.clamp(0.0, 1.0), t.clamp(0.0, 1.0)]
            }
            EnvMapping::Angular => {
                // θ' = angle from −Z; atan2 keeps it accurate near both poles, where arccos is
                // not.
                let sin_theta = (d.x * d.x + d.y * d.y).sqrt();
                let theta = sin_theta.atan2(-d.z);
                let (u, v) = if sin_theta > 0.0 {
                    let k = theta / (PI * sin_theta);
                    (d.x * k, d.y * k)
                } else if d.z <= 0.0 {
                    (0.0, 0.0)
                } else {
                    // Exactly +Z is the whole rim; pick its point on +X.
                    (1.0, 0.0)
                };
                [((u + 1.0) * 0.5).clamp(0.0, 1.0), ((1.0 - v) * 0.5).clamp(0.0, 1.0)]
            }
        }
    }

    /// The unit map-space direction at image coordinates `st`; `None` outside an angular map's
    /// disc.
    #[inline]
    pub fn st_to_direction(self, st: [f32; 2]) -> Option<Vec3> {
        match self {
            EnvMapping::Equirectangular => {
                let (sin_phi, cos_phi) = (2.0 * PI * st[0]).sin_cos();
                let (sin_theta, cos_theta) = (PI * st[1]).sin_cos();
                Some(Vec3::new(sin_phi * sin_theta, cos_theta, -cos_phi * sin_theta))
            }
            EnvMapping::Angular => {
                let (u, v) = (2.0 * st[0] - 1.0, 1.0 - 2.0 * st[1]);
                let r = (u * u + v * v).sqrt();
                if r > 1.0 {
                    return None;
                }
                if r == 0.0 {
                    return Some(Vec3::NEG_Z);
                }
                let (sin_theta, cos_theta) = (PI * r).sin_cos();
                Some(Vec3::new(sin_theta * u / r, sin_theta * v / r, -cos_theta))
            }
        }
    }

    /// dω / (ds dt) at the unit map-space direction `d` (sr per unit image area), computed from
    /// the direction so that it is accurate where it vanishes: 2π² sin θ (equirectangular),
    /// 4π sin(πr)/r = 4π² sin θ'/θ' (angular).
    #[inline]
    pub fn jacobian(self, d: Vec3) -> f32 {
        match self {
            EnvMapping::Equirectangular => 2.0 * PI * PI * (d.x * d.x + d.z * d.z).sqrt(),
            EnvMapping::Angular => {
                let sin_theta = (d.x * d.x + d.y * d.y).sqrt();
                let theta = sin_theta.atan2(-d.z);
                if theta > 0.0 { 4.0 * PI * PI * sin_theta / theta } else { 4.0 * PI * PI }
            }
        }
    }
}

/// Per-texel solid-angle factor of the sampling weights (any positive multiple of the texel's
/// solid angle would do; the pdf is exact whatever the weights). 0 for angular texels wholly
/// outside the disc, which are then black and never sampled.
fn solid_angle_factors(mapping: EnvMapping, width: usize, height: usize) -> Vec<f32> {
    match mapping {
        EnvMapping::Equirectangular => {
            // The exact solid angle of row j, (2π/W)(cos θ_j − cos θ_{j+1}), is proportional to
            // sin θ at the row centre.
            (0..height)
                .flat_map(|j| {
                    let f = (PI * (j as f32 + 0.5) / height as f32).sin();
                    std::iter::repeat_n(f, width)
                })
                .collect()
        }
        EnvMapping::Angular => {
            let n = width as f64;
            let jac = |u: f64, v: f64| {
                let r = (u * u + v * v).sqrt();
                if r == 0.0 { std::f64::consts::PI } else { (std::f64::consts::PI * r).sin() / r }
            };
            let mut factors = Vec::with_capacity(width * height);
            for j in 0..height {
                for i in 0..width {
                    // Texel bounds in disc coordinates (u right, v up).
                    let (u0, u1) = (2.0 * i as f64 / n - 1.0, 2.0 * (i + 1) as f64 / n - 1.0);
                    let (v0, v1) = (1.0 - 2.0 * (j + 1) as f64 / n, 1.0 - 2.0 * j as f64 / n);
                    let far = u0.abs().max(u1.abs()).hypot(v0.abs().max(v1.abs()));
                    let near_u = if u0 <= 0.0 && u1 >= 0.0 { 0.0 } else { u0.abs().min(u1.abs()) };
                    let near_v = if v0 <= 0.0 && v1 >= 0.0 { 0.0 } else { v0.abs().min(v1.abs()) };
                    let f = if far <= 1.0 {
                        jac((u0 + u1) / 2.0, (v0 + v1) / 2.0)
                    } else if near_u.hypot(near_v) >= 1.0 {
                        0.0
                    } else {
                        // Straddles the rim: mean of sin(πr)/r over the part inside the disc,
                        // by the midpoint rule on 16 × 16 sub-texels.
                        const K: usize = 16;
                        let mut sum = 0.0;
                        for a in 0..K {
                            for b in 0..K {
                                let u = u0 + (u1 - u0) * (a as f64 + 0.5) / K as f64;
                                let v = v0 + (v1 - v0) * (b as f64 + 0.5) / K as f64;
                                if u.hypot(v) < 1.0 {
                                    sum += jac(u, v);
                                }
                            }
                        }
                        sum / (K * K) as f64
                    };
                    factors.push(f as f32);
                }
            }
            factors
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_io::testing::{image, tmp_path};
    use crate::image_io::write_exr;
    use crate::sampler::Sampler;
    use crate::stats::sphere::{SphereGrid, chi2_with_probabilities};
    use crate::stats::{TestFamily, z_test};
    use glam::DVec3;
    use std::f64::consts::PI as PI64;

    /// The bundled copy of the sunset probe (1024 × 512, the map `kiri render` uses by default).
    fn sunset() -> RgbImage {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/envmaps/sunset.exr");
        RgbImage::read(&path).unwrap_or_else(|e| panic!("the bundled probe must load: {e}"))
    }

    fn map(img: RgbImage, mapping: EnvMapping, rotation_deg: f32) -> Envmap {
        Envmap::new(img, mapping, 1.0, rotation_deg).unwrap()
    }

    /// The mapping formulas of the module docs, re-implemented independently in f64: map-space
    /// direction and dω/(ds dt) at image coordinates (s, t), `None` outside an angular map's
    /// disc.
    fn reference_direction(mapping: EnvMapping, s: f64, t: f64) -> Option<(DVec3, f64)> {
        match mapping {
            EnvMapping::Equirectangular => {
                let (phi, theta) = (2.0 * PI64 * s, PI64 * t);
                let d = DVec3::new(phi.sin() * theta.sin(), theta.cos(), -phi.cos() * theta.sin());
                Some((d, 2.0 * PI64 * PI64 * theta.sin()))
            }
            EnvMapping::Angular => {
                let (u, v) = (2.0 * s - 1.0, 1.0 - 2.0 * t);
                let r = u.hypot(v);
                if r > 1.0 {
                    return None;
                }
                let theta = PI64 * r;
                let k = if r > 0.0 { theta.sin() / r } else { PI64 };
                Some((DVec3::new(k * u, k * v, -theta.cos()), 4.0 * PI64 * k))
            }
        }
    }

    /// R_y(α) in f64: right-handed about +Y.
    fn rotate_y(d: DVec3, deg: f64) -> DVec3 {
        let (s, c) = deg.to_radians().sin_cos();
        DVec3::new(d.x * c + d.z * s, d.y, -d.x * s + d.z * c)
    }

    /// The reference inverse of [`reference_direction`]: image coordinates of a map-space
    /// direction.
    fn reference_st(mapping: EnvMapping, m: DVec3) -> [f64; 2] {
        match mapping {
            EnvMapping::Equirectangular => {
                let s = m.x.atan2(-m.z) / (2.0 * PI64);
                [s - s.floor(), m.y.clamp(-1.0, 1.0).acos() / PI64]
            }
            EnvMapping::Angular => {
                let sin_theta = m.x.hypot(m.y);
                let theta = sin_theta.atan2(-m.z);
                let k = if sin_theta > 0.0 { theta / (PI64 * sin_theta) } else { 0.0 };
                [(1.0 + k * m.x) / 2.0, (1.0 - k * m.y) / 2.0]
            }
        }
    }

    /// A χ² grid in the map's image space: `cols × rows` cells over `(s, t) ∈ [0, 1)²`, each a
    /// block of whole texels or a texel split evenly, so that the pdf is smooth inside every
    /// (cell ∩ texel) and the expected counts can be integrated exactly. For an
    /// equirectangular map this *is* a (θ, φ) grid in the map frame (θ = πt, φ = 2πs); for an
    /// angular map it is a grid on the probe image.
    struct ImageGrid {
        cols: usize,
        rows: usize,
    }

    impl ImageGrid {
        fn for_map(env: &Envmap) -> Self {
            let fit = |n: usize, target: usize| {
                if n.is_multiple_of(target) { target } else { n * target.div_ceil(n) }
            };
            let [w, h] = env.size();
            Self { cols: fit(w, 32), rows: fit(h, 16) }
        }

        fn cells(&self) -> usize {
            self.cols * self.rows
        }

        /// The cell of a world direction, found with the reference inverse mapping.
        fn cell(&self, env: &Envmap, d: Vec3) -> usize {
            let m = rotate_y(d.as_dvec3().normalize(), -f64::from(env.rotation_deg()));
            let [s, t] = reference_st(env.mapping(), m);
            let i = ((s * self.cols as f64) as usize).min(self.cols - 1);
            let j = ((t * self.rows as f64) as usize).min(self.rows - 1);
            j * self.cols + i
        }
    }

    /// ∫ `env.pdf` dω over every cell of `grid`: Gauss–Legendre (5 × 5) on every rectangle
    /// cell ∩ texel with the reference mapping and Jacobian; angular texels that straddle the
    /// rim (where the integrand jumps to 0) by the midpoint rule on a fine sub-grid instead.
    fn image_cell_probabilities(env: &Envmap, grid: &ImageGrid) -> Vec<f64> {
        use crate::stats::sphere::GAUSS_LEGENDRE_5 as GL;
        let [w, h] = env.size();
        // Rectangles: the common refinement of the texel and cell grids.
        let (nx, ny) = (w.max(grid.cols), h.max(grid.rows));
        let rot = f64::from(env.rotation_deg());
        let mut probs = vec![0.0; grid.cells()];
        for b in 0..ny {
            for a in 0..nx {
                let (s0, t0) = (a as f64 / nx as f64, b as f64 / ny as f64);
                let (ds, dt) = (1.0 / nx as f64, 1.0 / ny as f64);
                let cell = (b * grid.rows / ny) * grid.cols + a * grid.cols / nx;
                let mut integrate = |s: f64, t: f64, weight: f64| {
                    if let Some((m, jac)) = reference_direction(env.mapping(), s, t) {
                        probs[cell] += f64::from(env.pdf(rotate_y(m, rot).as_vec3())) * jac * weight;
                    }
                };
                let far = (2.0 * s0 - 1.0)
                    .abs()
                    .max((2.0 * (s0 + ds) - 1.0).abs())
                    .hypot((2.0 * t0 - 1.0).abs().max((2.0 * (t0 + dt) - 1.0).abs()));
                if env.mapping() == EnvMapping::Angular && far > 1.0 {
                    let k = (4096 / nx).max(4);
                    for i in 0..k {
                        for j in 0..k {
                            let (s, t) = (
                                s0 + ds * (i as f64 + 0.5) / k as f64,
                                t0 + dt * (j as f64 + 0.5) / k as f64,
                            );
                            integrate(s, t, ds * dt / (k * k) as f64);
                        }
                    }
                } else {
                    for &(xa, wa) in &GL {
                        for &(xb, wb) in &GL {
                            integrate(s0 + ds * xa, t0 + dt * xb, ds * dt * wa * wb);
                        }
                    }
                }
            }
        }
        probs
    }

    /// χ² of `env.sample` against `env.pdf` on the map's [`ImageGrid`], 10⁶ samples; failed
    /// samples (pdf 0) are a cell of their own, expected with the mass the pdf lacks.
    fn chi2_image_grid(env: &Envmap, seed: u64) -> f64 {
        let grid = ImageGrid::for_map(env);
        let probs = image_cell_probabilities(env, &grid);
        let n = 1_000_000;
        let mut observed = vec![0.0; grid.cells() + 1];
        let mut s = Sampler::new(seed, 0, 0);
        for _ in 0..n {
            let smp = env.sample(s.next_2d());
            let cell = if smp.pdf > 0.0 { grid.cell(env, smp.wi) } else { grid.cells() };
            observed[cell] += 1.0;
        }
        let total: f64 = probs.iter().sum();
        let missing = (1.0 - total).max(0.0);
        let mut expected: Vec<f64> = probs.iter().map(|p| p * n as f64).collect();
        expected.push(missing * n as f64);
        let r = crate::stats::chi2_test(&observed, &expected, 5.0);
        eprintln!(
            "  image grid {}x{}: X² = {:.1}, dof = {}, pooled {}, failed {} (expected {:.1})",
            grid.cols,
            grid.rows,
            r.statistic,
            r.dof,
            r.cells_pooled,
            observed[grid.cells()],
            missing * n as f64
        );
        r.p_value
    }

    /// Probability of every cell of a world `grid` under `env.pdf`, by the midpoint rule on
    /// ≥ 1024 × 1024 points in image space (≥ 2 per texel), binned by their reference direction.
    /// Accurate only where the pdf varies little across the sub-steps at cell edges, i.e. for
    /// smooth maps.
    fn world_cell_probabilities(env: &Envmap, grid: &SphereGrid) -> Vec<f64> {
        let [w, h] = env.size();
        let (ns, nt) = (w * 1024_usize.div_ceil(w).max(2), h * 1024_usize.div_ceil(h).max(2));
        let mut probs = vec![0.0; grid.cells()];
        for b in 0..nt {
            let t = (b as f64 + 0.5) / nt as f64;
            for a in 0..ns {
                let s = (a as f64 + 0.5) / ns as f64;
                let Some((m, jac)) = reference_direction(env.mapping(), s, t) else { continue };
                let d = rotate_y(m, f64::from(env.rotation_deg()));
                probs[grid.cell(d)] += f64::from(env.pdf(d.as_vec3())) * jac / (ns * nt) as f64;
            }
        }
        probs
    }

    /// Maps every adversarial and realistic case is run on, with a name.
    fn test_maps() -> Vec<(String, Envmap)> {
        use EnvMapping::{Angular, Equirectangular};
        let mut maps = Vec::new();
        let hot = |w, h, x0, y0| {
            image(w, h, move |x, y| if (x, y) == (x0, y0) { Rgb::new(5.0, 1.0, 0.5) } else { Rgb::ZERO })
        };
        maps.push(("equirect hot texel 8x4".to_owned(), map(hot(8, 4, 5, 1), Equirectangular, 0.0)));
        maps.push(("angular hot texel 8x8".to_owned(), map(hot(8, 8, 2, 5), Angular, 0.0)));
        maps.push(("angular hot rim texel 8x8".to_owned(), map(hot(8, 8, 0, 3), Angular, 0.0)));
        maps.push(("equirect 1x1".to_owned(), map(image(1, 1, |_, _| Rgb::ONE), Equirectangular, 0.0)));
        maps.push((
            "equirect 2x1".to_owned(),
            map(image(2, 1, |x, _| if x == 0 { Rgb::ONE } else { Rgb::splat(3.0) }), Equirectangular, 0.0),
        ));
        maps.push(("angular 1x1".to_owned(), map(image(1, 1, |_, _| Rgb::ONE), Angular, 0.0)));
        maps.push((
            "angular 2x2".to_owned(),
            map(image(2, 2, |x, y| Rgb::splat((1 + x + 2 * y) as f32)), Angular, 0.0),
        ));
        maps.push((
            "equirect black 16x8".to_owned(),
            map(image(16, 8, |_, _| Rgb::ZERO), Equirectangular, 0.0),
        ));
        maps.push(("angular black 8x8".to_owned(), map(image(8, 8, |_, _| Rgb::ZERO), Angular, 0.0)));
        let noise = |w: usize, h: usize, seed| {
            let mut s = Sampler::new(seed, 0, 0);
            let texels = (0..w * h)
                .map(|_| Rgb::splat((8.0 * s.next_f32()).exp2() - 1.0) * Rgb::new(1.0, s.next_f32(), 0.5))
                .collect();
            RgbImage { width: w, height: h, texels }
        };
        maps.push((
            "equirect noise 32x16 rotated -120".to_owned(),
            map(noise(32, 16, 1), Equirectangular, -120.0),
        ));
        maps.push(("angular noise 16x16 rotated 200".to_owned(), map(noise(16, 16, 2), Angular, 200.0)));
        // The real map is equirectangular; its central square doubles as a realistic angular
        // probe (the content does not matter, only its dynamic range).
        let img = sunset();
        let side = img.height;
        let x0 = (img.width - side) / 2;
        let square = image(side, side, |x, y| img.texels[y * img.width + x0 + x]);
        maps.push(("sunset.exr".to_owned(), map(img.clone(), Equirectangular, 0.0)));
        maps.push((
            "sunset.exr rotated 37, scale 2".to_owned(),
            Envmap::new(img, Equirectangular, 2.0, 37.0).unwrap(),
        ));
        maps.push(("sunset.exr square as angular".to_owned(), map(square, Angular, 0.0)));
        maps
    }

    /// χ² of `sample` against `pdf` on the image-space grid (for equirectangular maps a
    /// (θ, φ) grid in the map frame) for every map of [`test_maps`]; α = 0.01 for the family.
    #[test]
    fn chi2_sample_matches_pdf() {
        let maps = test_maps();
        let mut fam = TestFamily::new(0.01, maps.len());
        for (i, (name, env)) in maps.iter().enumerate() {
            eprintln!("{name}:");
            fam.check(name, chi2_image_grid(env, 100 + i as u64));
        }
        fam.finish();
    }

    /// The same on a 16 × 32 (θ, φ) grid about world +Y, which does not know the map's
    /// parametrization or rotation (they enter only through the reference mapping used for the
    /// quadrature). Binning quadrature points into cells is exact only up to a sub-step at the
    /// cell edges, so this is run on the maps that are smooth on that scale; α = 0.01.
    #[test]
    fn chi2_world_grid() {
        const SMOOTH: [&str; 9] = [
            "equirect 1x1",
            "equirect 2x1",
            "angular 1x1",
            "angular 2x2",
            "equirect black 16x8",
            "angular black 8x8",
            "sunset.exr",
            "sunset.exr rotated 37, scale 2",
            "sunset.exr square as angular",
        ];
        let maps: Vec<_> = test_maps().into_iter().filter(|(n, _)| SMOOTH.contains(&n.as_str())).collect();
        let mut fam = TestFamily::new(0.01, maps.len());
        let grid = SphereGrid::new(Vec3::Y, 16, 32);
        for (i, (name, env)) in maps.iter().enumerate() {
            eprintln!("{name}:");
            let probs = world_cell_probabilities(env, &grid);
            let p = chi2_with_probabilities(&grid, &probs, 1_000_000, 200 + i as u64, |u| {
                let s = env.sample(u);
                (s.pdf > 0.0).then_some(s.wi)
            });
            fam.check(&format!("{name} (world grid)"), p);
        }
        fam.finish();
    }

    #[test]
    fn hot_texel_is_the_only_one_sampled() {
        for (name, env) in test_maps().iter().filter(|(n, _)| n.contains("hot")) {
            let hot = (0..env.size()[1])
                .flat_map(|y| (0..env.size()[0]).map(move |x| [x, y]))
                .find(|&[x, y]| env.texel(x, y) != Rgb::ZERO)
                .unwrap();
            let mut s = Sampler::new(9, 0, 0);
            for _ in 0..100_000 {
                let smp = env.sample(s.next_2d());
                if smp.pdf > 0.0 {
                    assert_eq!(env.lookup(smp.wi), hot, "{name}");
                    assert!(smp.radiance != Rgb::ZERO, "{name}");
                }
            }
        }
    }

    #[test]
    fn sample_radiance_and_pdf_equal_eval_and_pdf() {
        for (name, env) in test_maps() {
            let mut s = Sampler::new(10, 0, 0);
            for _ in 0..20_000 {
                let smp = env.sample(s.next_2d());
                assert!((smp.wi.length() - 1.0).abs() < 1e-5, "{name}");
                assert!(smp.pdf.is_finite() && smp.pdf >= 0.0, "{name}");
                if smp.pdf > 0.0 {
                    assert_eq!(smp.radiance, env.eval(smp.wi), "{name}");
                    assert_eq!(smp.pdf, env.pdf(smp.wi), "{name}");
                } else {
                    assert_eq!(smp.radiance, Rgb::ZERO, "{name}");
                }
            }
        }
    }

    /// The shortcut in `sample`: wherever `round_trip_is_safe` holds, the full round trip
    /// st → direction → st lands in the same texel — checked at 2·10⁶ random points of maps
    /// from 64 × 32 to 8192 × 4096 under several rotations (the shortcut must never differ
    /// from the check it skips, or sample's radiance and pdf would not be eval's and pdf's).
    #[test]
    fn round_trip_shortcut_is_exact() {
        let mut s = Sampler::new(21, 0, 0);
        let mut safe = 0usize;
        for (w, h) in [(64, 32), (1024, 512), (8192, 4096)] {
            for rot in [0.0, 37.0, 160.0, 271.5] {
                let env = map(image(1, 1, |_, _| Rgb::ONE), EnvMapping::Equirectangular, rot);
                // The shortcut depends only on the mapping, rotation and resolution: check it
                // on a map with the resolution's texel grid.
                let env = Envmap { width: w, height: h, ..env };
                for _ in 0..2_000_000 / 12 {
                    let st = s.next_2d();
                    let index = [texel_index(st[0], w), texel_index(st[1], h)];
                    if !env.round_trip_is_safe(st, index) {
                        continue;
                    }
                    safe += 1;
                    let m = env.mapping.st_to_direction(st).unwrap();
                    let wi = env.to_world(m).normalize();
                    assert_eq!(env.lookup_map(env.to_map(wi)), index, "{w}x{h} rot {rot}: {st:?}");
                }
            }
        }
        assert!(safe > 1_000_000, "{safe}");
    }

    /// ∫ pdf dω over the sphere by the midpoint rule on a 1024 × 2048 (θ, φ) grid about +Y
    /// (independent of the map's parametrization) equals 1 minus the failure rate of `sample`,
    /// estimated from 10⁶ samples (0 for equirectangular maps, a few % for angular ones). The
    /// tolerance is the midpoint rule's error at texel edges (≤ 2e-3 seen, on the 512² angular
    /// map) with margin, plus 4 binomial standard errors; [`pdf_normalization_z_test`] is the
    /// sharp version.
    #[test]
    fn pdf_integrates_to_one_minus_failures() {
        for (name, env) in test_maps() {
            // In θ (not cos θ) about the axis where the pdf is singular — ±Y for an
            // equirectangular map (pdf ∝ 1/sin θ), the rotated +Z for an angular one
            // (pdf ∝ θ'/sin θ') — so that the integrand pdf · sin θ stays bounded.
            let (nt, np) = (1024, 2048);
            let axis = match env.mapping() {
                EnvMapping::Equirectangular => Vec3::Y,
                EnvMapping::Angular => rotate_y(DVec3::Z, f64::from(env.rotation_deg())).as_vec3(),
            };
            let grid = SphereGrid::new(axis, 1, 1);
            let mut integral = 0.0;
            for i in 0..nt {
                let theta = PI64 * (i as f64 + 0.5) / nt as f64;
                let mut ring = 0.0;
                for j in 0..np {
                    let phi = 2.0 * PI64 * (j as f64 + 0.5) / np as f64;
                    ring += f64::from(env.pdf(grid.direction(theta.cos(), phi).as_vec3()));
                }
                integral += ring * theta.sin();
            }
            integral *= 2.0 * PI64 * PI64 / (nt * np) as f64;
            let n = 1_000_000;
            let mut s = Sampler::new(11, 0, 0);
            let failed = (0..n).filter(|_| env.sample(s.next_2d()).pdf == 0.0).count() as f64 / n as f64;
            let tol = 4e-3 + 4.0 * (failed * (1.0 - failed) / n as f64).sqrt();
            eprintln!("{name}: ∫pdf dω = {integral:.5}, failure rate {failed:.5}");
            assert!(
                (integral - (1.0 - failed)).abs() < tol,
                "{name}: ∫pdf dω = {integral}, failures {failed}"
            );
            if env.mapping() == EnvMapping::Equirectangular {
                assert!(failed < 1e-5, "{name}: {failed}");
            }
        }
    }

    /// The same normalization as a z-test of the Monte Carlo estimator pdf(ω)/p_uniform with
    /// uniform directions, which has no texel-edge bias (α = 0.01).
    #[test]
    fn pdf_normalization_z_test() {
        let maps = test_maps();
        let mut fam = TestFamily::new(0.01, maps.len());
        for (name, env) in &maps {
            let n = 1_000_000;
            let mut s = Sampler::new(12, 0, 0);
            let mut stats = crate::stats::MeanVar::default();
            for _ in 0..n {
                let d = crate::sampling::sample_uniform_sphere(s.next_2d());
                stats.push(f64::from(env.pdf(d)) * 4.0 * PI64);
            }
            let mut s = Sampler::new(13, 0, 0);
            let failed = (0..n).filter(|_| env.sample(s.next_2d()).pdf == 0.0).count() as f64 / n as f64;
            let se = (stats.std_error().powi(2) + failed * (1.0 - failed) / n as f64).sqrt();
            fam.check(
                &format!("{name} normalization (mean {:.5}, failures {failed:.5})", stats.mean()),
                z_test(stats.mean(), se, 1.0 - failed),
            );
        }
        fam.finish();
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
        assert_eq!(env.eval(Vec3::X), Rgb::new(1.0, 1.0, 1.0));
        // Left half red, right half green.
        let rg =
            map(image(2, 1, |x, _| if x == 0 { Rgb::X } else { Rgb::Y }), EnvMapping::Equirectangular, 0.0);
        assert_eq!(rg.eval(Vec3::X), Rgb::X);
        assert_eq!(rg.eval(Vec3::new(0.01, 0.0, -1.0).normalize()), Rgb::X);
        assert_eq!(rg.eval(Vec3::NEG_X), Rgb::Y);
        assert_eq!(rg.eval(Vec3::new(-0.01, 0.0, -1.0).normalize()), Rgb::Y);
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
                    let m = crate::sampling::sample_uniform_sphere(s.next_2d());
                    let d = rotate_y(m.as_dvec3(), f64::from(deg)).as_vec3();
                    rot.eval(d) == base.eval(m)
                })
                .count();
            // Directions within rounding of a texel edge may differ.
            assert!(same >= n - 10, "{mapping:?}: {same} of {n}");
        }
    }

    #[test]
    fn mapping_matches_reference_and_round_trips() {
        let mut s = Sampler::new(15, 0, 0);
        for mapping in [EnvMapping::Equirectangular, EnvMapping::Angular] {
            for _ in 0..10_000 {
                let [a, b] = s.next_2d();
                // Stay off the poles / rim where φ or the direction of approach is ill-defined.
                let st = [0.01 + 0.98 * a, 0.01 + 0.98 * b];
                let Some((reference, jac_ref)) =
                    reference_direction(mapping, f64::from(st[0]), f64::from(st[1]))
                else {
                    assert!(mapping.st_to_direction(st).is_none());
                    continue;
                };
                let d = mapping.st_to_direction(st).unwrap();
                assert!((d.as_dvec3() - reference).length() < 1e-5, "{mapping:?} {st:?}: {d} vs {reference}");
                let back = mapping.direction_to_st(d);
                assert!(
                    (back[0] - st[0]).abs() < 1e-5 && (back[1] - st[1]).abs() < 1e-5,
                    "{mapping:?}: {st:?} -> {back:?}"
                );
                let jac = f64::from(mapping.jacobian(d));
                assert!(
                    (jac - jac_ref).abs() < 1e-4 * jac_ref.max(1.0),
                    "{mapping:?} {st:?}: {jac} vs {jac_ref}"
                );
                // And the Jacobian is that of the implementation's own map: |∂d/∂s × ∂d/∂t|,
                // by central differences (away from the angular rim, where d is not smooth).
                let h = 1e-3_f32;
                let f = |ds: f32, dt: f32| mapping.st_to_direction([st[0] + ds, st[1] + dt]);
                if let (Some(sp), Some(sm), Some(tp), Some(tm)) =
                    (f(h, 0.0), f(-h, 0.0), f(0.0, h), f(0.0, -h))
                {
                    let numeric = ((sp - sm) / (2.0 * h)).cross((tp - tm) / (2.0 * h)).length();
                    assert!(
                        (f64::from(numeric) - jac).abs() < 2e-2 * jac.max(1.0),
                        "{mapping:?} {st:?}: {numeric} vs {jac}"
                    );
                }
            }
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
