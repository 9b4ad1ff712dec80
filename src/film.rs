//! The film: per-pixel mean and variance accumulated in f64, and the images written from it —
//! linear float OpenEXR (the result; optionally its per-pixel variance) and an exposed sRGB
//! PNG for a quick look. The file formats are [`crate::image_io`]'s; the film decides only
//! what goes into them.

use std::path::Path;

use anyhow::Result;

use crate::color::Rgb;
use crate::image_io;

/// Sums of one pixel's samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelStats {
    sum: [f64; 3],
    sum_sq: [f64; 3],
    n: u64,
}

impl PixelStats {
    /// Adds one sample.
    #[inline]
    pub fn add(&mut self, c: Rgb) {
        for k in 0..3 {
            let v = c[k] as f64;
            self.sum[k] += v;
            self.sum_sq[k] += v * v;
        }
        self.n += 1;
    }

    /// Samples taken.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// The pixel estimate (mean of its samples).
    pub fn mean(&self) -> [f64; 3] {
        let n = self.n.max(1) as f64;
        self.sum.map(|s| s / n)
    }

    /// Variance of the pixel estimate, i.e. the sample variance divided by the sample count:
    /// what a z-test of this pixel against another image needs.
    pub fn variance_of_mean(&self) -> [f64; 3] {
        if self.n < 2 {
            return [f64::INFINITY; 3];
        }
        let n = self.n as f64;
        std::array::from_fn(|k| {
            let mean = self.sum[k] / n;
            ((self.sum_sq[k] / n - mean * mean).max(0.0) * n / (n - 1.0)) / n
        })
    }
}

/// An image being accumulated, row-major from the top-left pixel.
#[derive(Clone, Debug)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// One entry per pixel, row-major.
    pub pixels: Vec<PixelStats>,
}

impl Film {
    /// An empty film.
    pub fn new(width: u32, height: u32) -> Self {
        Self { width, height, pixels: vec![PixelStats::default(); width as usize * height as usize] }
    }

    /// The pixel at (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> &PixelStats {
        &self.pixels[(y * self.width + x) as usize]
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
            p.add(Rgb::splat(v));
        }
        assert_eq!(p.mean(), [2.5; 3]);
        // Sample variance 5/3, divided by n = 4.
        assert!((p.variance_of_mean()[0] - 5.0 / 12.0).abs() < 1e-12);
    }
}
