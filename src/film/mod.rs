//! The film: per-pixel sums of samples, and the images written from them — linear float
//! OpenEXR (the result; optionally its per-pixel variance) and an exposed sRGB PNG for a quick
//! look. The image file formats are [`crate::image_io`]'s; the film's own file, a checkpoint
//! or a partial render, is [`file`](mod@file)'s.
//!
//! # Exact, order-free accumulation
//!
//! A render may be stopped and resumed, or split into pass ranges rendered on different
//! machines and merged ([`Film::absorb`]); the result must be the same image bit for bit
//! whatever the split. Floating-point addition is not associative, so the film does not add
//! floats: each f32 sample `v` is converted once to fixed point, `q = round(v · 2^64)` as an
//! `i128` (exact: `v as f64` is exact, the product by a power of two is exact, and for
//! |v| ≥ 2^−41 it is already an integer — an f32 has 24 significant bits — so only samples
//! below 4.5·10⁻¹³ are rounded at all, a quantization of 5.4·10⁻²⁰ absolute, far below f32's
//! own rounding of any sample that matters). The square is `round((v as f64)² · 2^64)`
//! (`(v as f64)²` is exact in f64: 48 significant bits). Integer addition is associative and
//! commutative, so any split, any order and any thread count give the same sums; the mean is
//! computed from them only when an image is written, `sum as f64 / 2^64 / n` (each step
//! rounded to nearest, deterministically). The images did not change with this: the f64 sums of f32
//! samples were exact too wherever it was checked (`tools/image_hashes.sh`; the seed scenes at
//! 256 spp); integer sums are exact at any spp, and in any split.
//!
//! # Ranges
//!
//! A sample is accepted if every channel is finite with |v| ≤ [`MAX_SAMPLE`] = 2^31, so that
//! one square is at most 2^126 units. The sums are added with `checked_add`: with samples of
//! about 1 they overflow i128 after ~2^63 ≈ 9·10¹⁸ samples per pixel; with samples of 10⁴ the
//! squares overflow after ~10¹¹. A sample that would overflow a sum is rejected as out of
//! range, exactly like a NaN: never wrapped, never partly added.
//!
//! # Bad samples
//!
//! A NaN, infinite or out-of-range sample never reaches the pixel: it is dropped with its
//! weight, so the pixel's count `n` counts accepted samples only and its mean stays an unbiased
//! estimate of the mean of the finite samples (dividing by every sample taken would bias the
//! pixel towards 0 by the rejected fraction). The film counts the rejections by kind
//! ([`BadSamples`]), the render summary reports them, and merging adds them up. This is what
//! Mitsuba and pbrt do (drop the sample, warn), with the count kept.

pub mod file;
pub mod merge;

use std::ops::{AddAssign, Range};
use std::path::Path;

use anyhow::Result;

use crate::color::Rgb;
use crate::image_io;

/// Bits below the binary point of the film's fixed-point sums: a sample `v` is added as the
/// integer `round(v · 2^FIXED_POINT_BITS)`.
pub const FIXED_POINT_BITS: u32 = 64;

/// `2^FIXED_POINT_BITS` as f64 (exact).
const SCALE: f64 = (1u128 << FIXED_POINT_BITS) as f64;

/// The largest |channel| of an accepted sample, 2^31: its square is at most 2^62 · 2^64 =
/// 2^126 units, so one sample alone can never overflow an i128 sum.
pub const MAX_SAMPLE: f32 = 2_147_483_648.0;

/// Why a sample was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BadSample {
    /// A channel was NaN.
    NaN,
    /// A channel was ±∞.
    Infinite,
    /// A channel was beyond ±[`MAX_SAMPLE`], or adding it would overflow the pixel's sums.
    OutOfRange,
}

/// Dropped samples by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BadSamples {
    /// Samples with a NaN channel.
    pub nan: u64,
    /// Samples with an infinite channel (and no NaN).
    pub infinite: u64,
    /// Finite samples beyond ±[`MAX_SAMPLE`], or whose addition would overflow a sum.
    pub out_of_range: u64,
}

impl BadSamples {
    /// Counts one.
    pub fn count(&mut self, bad: BadSample) {
        match bad {
            BadSample::NaN => self.nan += 1,
            BadSample::Infinite => self.infinite += 1,
            BadSample::OutOfRange => self.out_of_range += 1,
        }
    }

    /// All kinds together.
    pub fn total(&self) -> u64 {
        self.nan + self.infinite + self.out_of_range
    }
}

impl AddAssign for BadSamples {
    fn add_assign(&mut self, o: Self) {
        self.nan += o.nan;
        self.infinite += o.infinite;
        self.out_of_range += o.out_of_range;
    }
}

impl std::fmt::Display for BadSamples {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} (nan={} inf={} out_of_range={})",
            self.total(),
            self.nan,
            self.infinite,
            self.out_of_range
        )
    }
}

/// One sample's channels and squares in fixed point, or why it cannot be added.
#[inline]
fn to_fixed(c: Rgb) -> Result<([i128; 3], [i128; 3]), BadSample> {
    let v = c.to_array();
    // One test for the common case: NaN fails every comparison, ±∞ exceeds the bound.
    if !v.iter().all(|x| x.abs() <= MAX_SAMPLE) {
        return Err(if v.iter().any(|x| x.is_nan()) {
            BadSample::NaN
        } else if v.iter().any(|x| x.is_infinite()) {
            BadSample::Infinite
        } else {
            BadSample::OutOfRange
        });
    }
    let x = v.map(f64::from);
    Ok((x.map(fixed), x.map(|x| fixed(x * x))))
}

/// `round(x · 2^64)` (half away from zero) for |x| ≤ 2^62, exactly, from the f64's bits with
/// integer shifts only: `(x * 2^64).round() as i128` gives the same integer but goes through
/// two library calls, which made adding a sample ~20x slower.
#[inline]
fn fixed(x: f64) -> i128 {
    let bits = x.to_bits();
    let exponent = ((bits >> 52) & 0x7ff) as i32;
    if exponent == 0 {
        // Zero or subnormal: below 2^-1022, rounds to 0.
        return 0;
    }
    // x = ±m · 2^(exponent − 1075) with the implicit bit, so x · 2^64 = ±m · 2^shift.
    let m = ((bits & ((1 << 52) - 1)) | (1 << 52)) as i128;
    let shift = exponent - 1075 + FIXED_POINT_BITS as i32;
    let magnitude = match shift {
        0.. => m << shift,
        // m < 2^53: from 54 places down, m · 2^shift < 1/2 rounds to 0.
        -53..0 => (m + (1 << (-shift - 1))) >> -shift,
        _ => 0,
    };
    if bits >> 63 == 1 { -magnitude } else { magnitude }
}

/// Exact sums of one pixel's accepted samples, in units of 2^−[`FIXED_POINT_BITS`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelStats {
    sum: [i128; 3],
    sum_sq: [i128; 3],
    n: u64,
}

impl PixelStats {
    /// Sums as stored: `(sum, sum of squares, accepted samples)`, in fixed point.
    pub fn raw(&self) -> ([i128; 3], [i128; 3], u64) {
        (self.sum, self.sum_sq, self.n)
    }

    /// A pixel from stored sums (the inverse of [`raw`](Self::raw)).
    pub fn from_raw(sum: [i128; 3], sum_sq: [i128; 3], n: u64) -> Self {
        Self { sum, sum_sq, n }
    }

    /// Adds one sample, or leaves the pixel untouched and says why not (see the module doc:
    /// the caller counts it in [`BadSamples`]).
    #[inline]
    pub fn add(&mut self, c: Rgb) -> Option<BadSample> {
        let (q, q2) = match to_fixed(c) {
            Ok(q) => q,
            Err(bad) => return Some(bad),
        };
        let (mut sum, mut sum_sq, mut overflow) = (self.sum, self.sum_sq, false);
        for k in 0..3 {
            let (s, o) = sum[k].overflowing_add(q[k]);
            let (s2, o2) = sum_sq[k].overflowing_add(q2[k]);
            (sum[k], sum_sq[k], overflow) = (s, s2, overflow | o | o2);
        }
        if overflow {
            return Some(BadSample::OutOfRange);
        }
        (self.sum, self.sum_sq, self.n) = (sum, sum_sq, self.n + 1);
        None
    }

    /// The sums of both pixels' samples, or `None` if a sum would overflow.
    pub fn plus(&self, o: &Self) -> Option<Self> {
        let mut r = *self;
        for k in 0..3 {
            r.sum[k] = r.sum[k].checked_add(o.sum[k])?;
            r.sum_sq[k] = r.sum_sq[k].checked_add(o.sum_sq[k])?;
        }
        r.n = r.n.checked_add(o.n)?;
        Some(r)
    }

    /// Samples accepted.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// The pixel estimate (mean of its accepted samples; 0 without any).
    pub fn mean(&self) -> [f64; 3] {
        let n = self.n.max(1) as f64;
        self.sum.map(|s| s as f64 / SCALE / n)
    }

    /// Variance of the pixel estimate, i.e. the sample variance divided by the sample count:
    /// what a z-test of this pixel against another image needs.
    pub fn variance_of_mean(&self) -> [f64; 3] {
        if self.n < 2 {
            return [f64::INFINITY; 3];
        }
        let n = self.n as f64;
        std::array::from_fn(|k| {
            let mean = self.sum[k] as f64 / SCALE / n;
            let mean_sq = self.sum_sq[k] as f64 / SCALE / n;
            ((mean_sq - mean * mean).max(0.0) * n / (n - 1.0)) / n
        })
    }
}

/// Why two films cannot be added.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum AbsorbError {
    /// Different image sizes.
    #[error("image sizes differ: {0}x{1} and {2}x{3}")]
    Size(u32, u32, u32, u32),
    /// A pixel's sums would overflow.
    #[error("pixel ({x}, {y}): the summed samples overflow the film's 128-bit sums")]
    Overflow {
        /// Column.
        x: u32,
        /// Row.
        y: u32,
    },
}

/// An image being accumulated, row-major from the top-left pixel, with the sample passes it
/// holds (pass `i` is the `i`-th sample of every pixel, drawn from the streams
/// `Sampler::new(seed, pixel, i)`).
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// One entry per pixel, row-major.
    pub pixels: Vec<PixelStats>,
    /// The passes accumulated, `[first, end)`.
    pub passes: Range<u32>,
    /// Samples dropped (see the module doc), over every pixel.
    pub bad: BadSamples,
}

impl Film {
    /// An empty film whose first pass will be pass 0.
    pub fn new(width: u32, height: u32) -> Self {
        Self::starting_at(width, height, 0)
    }

    /// An empty film whose first pass will be `first_pass` (a partial render's range start).
    pub fn starting_at(width: u32, height: u32, first_pass: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![PixelStats::default(); width as usize * height as usize],
            passes: first_pass..first_pass,
            bad: BadSamples::default(),
        }
    }

    /// The pixel at (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> &PixelStats {
        &self.pixels[(y * self.width + x) as usize]
    }

    /// Adds `other`'s samples to this film's (exactly: the result does not depend on the
    /// order films are absorbed in). Pass ranges are the caller's to check and set; on an
    /// error this film is unchanged.
    pub fn absorb(&mut self, other: &Film) -> Result<(), AbsorbError> {
        if (self.width, self.height) != (other.width, other.height) {
            return Err(AbsorbError::Size(self.width, self.height, other.width, other.height));
        }
        let summed: Option<Vec<PixelStats>> =
            self.pixels.iter().zip(&other.pixels).map(|(a, b)| a.plus(b)).collect();
        let Some(summed) = summed else {
            let i = self.pixels.iter().zip(&other.pixels).position(|(a, b)| a.plus(b).is_none());
            let i = i.expect("some pixel overflowed") as u32;
            return Err(AbsorbError::Overflow { x: i % self.width, y: i / self.width });
        };
        self.pixels = summed;
        self.bad += other.bad;
        Ok(())
    }

    /// Mean of every pixel, as f32 RGB, row-major.
    pub fn means(&self) -> Vec<Rgb> {
        self.pixels.iter().map(|p| Rgb::from(p.mean().map(|v| v as f32))).collect()
    }

    /// Writes the linear image as float OpenEXR.
    pub fn write_exr(&self, path: &Path) -> Result<()> {
        image_io::write_exr(path, self.width as usize, self.height as usize, &self.means())
            .map_err(Into::into)
    }

    /// Writes the per-pixel variance of the estimate as float OpenEXR.
    pub fn write_variance_exr(&self, path: &Path) -> Result<()> {
        let var: Vec<Rgb> = self
            .pixels
            .iter()
            .map(|p| Rgb::from(p.variance_of_mean().map(|v| v.min(f32::MAX as f64) as f32)))
            .collect();
        image_io::write_exr(path, self.width as usize, self.height as usize, &var).map_err(Into::into)
    }

    /// Writes an 8-bit sRGB PNG ([`image_io::write_png`]) of the linear image scaled by
    /// `exposure` stops (2^exposure); values above 1 after that are clipped.
    pub fn write_png(&self, path: &Path, exposure: f32) -> Result<()> {
        let gain = exposure.exp2();
        let exposed: Vec<Rgb> = self.means().into_iter().map(|c| c * gain).collect();
        image_io::write_png(path, self.width as usize, self.height as usize, &exposed).map_err(Into::into)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_variance_of_mean() {
        let mut p = PixelStats::default();
        for v in [1.0f32, 2.0, 3.0, 4.0] {
            assert_eq!(p.add(Rgb::splat(v)), None);
        }
        assert_eq!(p.mean(), [2.5; 3]);
        // Sample variance 5/3, divided by n = 4.
        assert!((p.variance_of_mean()[0] - 5.0 / 12.0).abs() < 1e-12);
    }

    #[test]
    fn sums_do_not_depend_on_order_or_grouping() {
        // Values spanning 17 orders of magnitude, whose f64 sums depend on the order.
        let values: Vec<f32> = (0..200)
            .map(|i| {
                let sign = if i % 3 == 0 { -1.0 } else { 1.0 };
                sign * ((i * 7919 % 200) as f64 * 0.2 - 25.0).exp() as f32 * 1.37
            })
            .collect();
        let forward = values.iter().fold(0.0f64, |a, &v| a + v as f64);
        let backward = values.iter().rev().fold(0.0f64, |a, &v| a + v as f64);
        assert_ne!(forward, backward, "the values must show f64 addition's order dependence");
        let add_all = |vs: &[f32]| {
            let mut p = PixelStats::default();
            vs.iter().for_each(|&v| assert_eq!(p.add(Rgb::new(v, -v, 0.5 * v)), None));
            p
        };
        let whole = add_all(&values);
        let reversed: Vec<f32> = values.iter().rev().copied().collect();
        assert_eq!(add_all(&reversed), whole);
        for split in [1, 17, 100, 199] {
            let (a, b) = values.split_at(split);
            assert_eq!(add_all(b).plus(&add_all(a)), Some(whole));
        }
    }

    #[test]
    fn fixed_point_is_exact_above_the_rounding_floor() {
        for v in [1.0f32, 0.1, 3.0e-9, 2.0f32.powi(-41), 1234.567, MAX_SAMPLE, -MAX_SAMPLE] {
            let mut p = PixelStats::default();
            assert_eq!(p.add(Rgb::splat(v)), None, "{v}");
            assert_eq!(p.mean()[0], v as f64, "{v}");
            // Squares are exact down to |v| = 2^-9 (their 48 bits then reach 2^-64).
            if v.abs() >= 2.0f32.powi(-9) {
                assert_eq!(p.raw().1[0] as f64 / SCALE, (v as f64) * (v as f64), "{v}");
            }
        }
        // Below 2^-65 a sample rounds to zero, an absolute error of at most 2^-65.
        let mut p = PixelStats::default();
        assert_eq!(p.add(Rgb::splat(2.0f32.powi(-66))), None);
        assert_eq!(p.mean(), [0.0; 3]);
    }

    #[test]
    fn bit_conversion_equals_rounding_the_scaled_float() {
        let reference = |x: f64| (x * SCALE).round() as i128;
        let mut s = crate::sampler::Sampler::new(1, 2, 3);
        let mut values =
            vec![0.0, -0.0, 1.0, -1.0, 2.0f64.powi(62), -(2.0f64.powi(62)), f64::MIN_POSITIVE, 5e-324];
        // Exact halves and their neighbours at the rounding floor, and every binade in range.
        for k in 1..=70 {
            let half = 2.0f64.powi(-64 - k);
            values.extend([
                half,
                3.0 * half,
                -3.0 * half,
                half * (1.0 + f64::EPSILON),
                half * (1.0 - f64::EPSILON / 2.0),
            ]);
        }
        for e in -130..62 {
            for _ in 0..20 {
                let v = (1.0 + s.next_f32() as f64) * 2.0f64.powi(e);
                values.extend([v, -v]);
                if e < 31 {
                    values.push((v as f32) as f64 * (v as f32) as f64);
                }
            }
        }
        for x in values {
            assert_eq!(fixed(x), reference(x), "{x:e}");
        }
    }

    #[test]
    fn bad_samples_are_dropped_with_their_weight() {
        let mut p = PixelStats::default();
        p.add(Rgb::splat(2.0));
        assert_eq!(p.add(Rgb::new(1.0, f32::NAN, f32::INFINITY)), Some(BadSample::NaN));
        assert_eq!(p.add(Rgb::new(f32::NEG_INFINITY, 0.0, 0.0)), Some(BadSample::Infinite));
        assert_eq!(p.add(Rgb::new(0.0, 0.0, 2.0 * MAX_SAMPLE)), Some(BadSample::OutOfRange));
        assert_eq!((p.count(), p.mean()), (1, [2.0; 3]));
    }

    #[test]
    fn an_overflowing_sample_is_out_of_range_never_wrapped() {
        // A pixel one sample from overflow: the squares' sum is near i128::MAX.
        let mut p = PixelStats::from_raw([0; 3], [i128::MAX - 10; 3], 7);
        let before = p;
        assert_eq!(p.add(Rgb::splat(1.0)), Some(BadSample::OutOfRange));
        assert_eq!(p, before);
        let mut a = Film::new(2, 1);
        let mut b = Film::new(2, 1);
        a.pixels[1] = before;
        b.pixels[1] = PixelStats::from_raw([0; 3], [11; 3], 1);
        assert_eq!(a.absorb(&b), Err(AbsorbError::Overflow { x: 1, y: 0 }));
        assert_eq!(a.pixels[1], before);
        assert!(matches!(a.absorb(&Film::new(1, 2)), Err(AbsorbError::Size(2, 1, 1, 2))));
    }

    #[test]
    fn bad_sample_counts_add_up() {
        let mut bad = BadSamples::default();
        bad.count(BadSample::NaN);
        bad.count(BadSample::NaN);
        bad.count(BadSample::OutOfRange);
        let mut total = bad;
        total += bad;
        assert_eq!((total.nan, total.infinite, total.out_of_range, total.total()), (4, 0, 2, 6));
        assert_eq!(bad.to_string(), "3 (nan=2 inf=0 out_of_range=1)");
    }
}
