//! χ² tests of direction samplers on a grid over the sphere, in the spirit of Mitsuba 3's
//! `chi2.py`, shared by the tests of the sampling warps, the lights and the phase functions.
//! The expected count of every cell is the integral of the sampler's claimed `pdf` over the
//! cell, computed here by quadrature independently of the sampler, so the test checks that
//! `sample` and `pdf` agree.
//!
//! A sampler under test is a closure from uniforms to `Option<Vec3>` (`None` for a failed
//! sample), so this harness knows nothing of the types it tests and stays at the bottom of the
//! crate with the rest of [`crate::stats`]; it draws its uniforms from [`Sampler`], which
//! depends on nothing in Kiri.

use super::chi2_test;
use crate::sampler::Sampler;
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// How the polar angle is cut into cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolarBins {
    /// Equal steps in θ ∈ [0, π].
    Theta,
    /// Equal steps in cos θ ∈ [−1, 1] (equal solid angle per row).
    CosTheta,
}

/// A grid of `n_polar × n_phi` cells over the sphere, in spherical coordinates about `axis`.
#[derive(Clone, Copy, Debug)]
pub struct SphereGrid {
    axis: DVec3,
    b1: DVec3,
    b2: DVec3,
    /// Number of polar rows.
    pub n_polar: usize,
    /// Number of azimuthal columns.
    pub n_phi: usize,
    /// How the rows are spaced.
    pub polar: PolarBins,
}

impl SphereGrid {
    /// A grid with rows equally spaced in θ about `axis`.
    pub fn new(axis: Vec3, n_polar: usize, n_phi: usize) -> Self {
        Self::with_bins(axis, n_polar, n_phi, PolarBins::Theta)
    }

    /// A grid about `axis` with the given row spacing. The azimuth frame is built here (not with
    /// the renderer's frame code) so that a sampler's φ is checked against an unrelated frame.
    pub fn with_bins(axis: Vec3, n_polar: usize, n_phi: usize, polar: PolarBins) -> Self {
        let axis = axis.as_dvec3().normalize();
        let helper = if axis.x.abs() < 0.6 { DVec3::X } else { DVec3::Z };
        let b1 = axis.cross(helper).normalize();
        let b2 = axis.cross(b1);
        Self { axis, b1, b2, n_polar, n_phi, polar }
    }

    /// Total number of cells.
    pub fn cells(&self) -> usize {
        self.n_polar * self.n_phi
    }

    /// The cell of a direction (need not be normalised).
    pub fn cell(&self, d: DVec3) -> usize {
        let d = d.normalize();
        let c = d.dot(self.axis);
        let s = d.cross(self.axis).length();
        let row = match self.polar {
            PolarBins::Theta => s.atan2(c) / PI,
            PolarBins::CosTheta => (1.0 - c.clamp(-1.0, 1.0)) / 2.0,
        };
        let mut phi = d.dot(self.b2).atan2(d.dot(self.b1)) / (2.0 * PI);
        if phi < 0.0 {
            phi += 1.0;
        }
        let i = ((row * self.n_polar as f64) as usize).min(self.n_polar - 1);
        let j = ((phi * self.n_phi as f64) as usize).min(self.n_phi - 1);
        i * self.n_phi + j
    }

    /// Direction of local spherical coordinates about the axis.
    pub fn direction(&self, cos_theta: f64, phi: f64) -> DVec3 {
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        self.axis * cos_theta + (self.b1 * phi.cos() + self.b2 * phi.sin()) * sin_theta
    }

    /// Probability of each cell under `pdf` (per solid angle), by Gauss–Legendre quadrature on
    /// `sub_polar × sub_phi` sub-cells of every cell (in the grid's own polar variable, so the
    /// quadrature is exact in the cell boundaries).
    pub fn cell_probabilities(
        &self,
        pdf: impl Fn(Vec3) -> f64,
        sub_polar: usize,
        sub_phi: usize,
    ) -> Vec<f64> {
        let (np, nf) = (self.n_polar * sub_polar, self.n_phi * sub_phi);
        let mut probs = vec![0.0; self.cells()];
        for a in 0..np {
            for &(xa, wa) in &GAUSS_LEGENDRE_5 {
                let t = (a as f64 + xa) / np as f64;
                // Polar variable t ∈ [0, 1] → cos θ and the Jacobian of dω = |dcosθ| dφ.
                let (cos_theta, jac) = match self.polar {
                    PolarBins::Theta => ((PI * t).cos(), PI * (PI * t).sin()),
                    PolarBins::CosTheta => (1.0 - 2.0 * t, 2.0),
                };
                let row = a / sub_polar;
                for b in 0..nf {
                    for &(xb, wb) in &GAUSS_LEGENDRE_5 {
                        let phi = 2.0 * PI * (b as f64 + xb) / nf as f64;
                        let d = self.direction(cos_theta, phi).as_vec3();
                        let w = wa * wb * jac * 2.0 * PI / (np * nf) as f64;
                        probs[row * self.n_phi + b / sub_phi] += pdf(d) * w;
                    }
                }
            }
        }
        probs
    }
}

/// 5-point Gauss–Legendre nodes and weights on [0, 1].
pub const GAUSS_LEGENDRE_5: [(f64, f64); 5] = [
    (0.046_910_077_030_668, 0.118_463_442_528_095),
    (0.230_765_344_947_158, 0.239_314_335_249_683),
    (0.5, 0.284_444_444_444_444),
    (0.769_234_655_052_842, 0.239_314_335_249_683),
    (0.953_089_922_969_332, 0.118_463_442_528_095),
];

/// Draws `n` samples with `sample` (which returns `None` for a failed sample, e.g. one with
/// pdf 0) from the stream `(seed, 0, 0)`, bins them, and returns the χ² p-value against the
/// cell probabilities `probs`. Failed samples form one extra cell whose expected probability
/// is whatever mass `probs` lacks, 1 − Σ probs: a sampler whose pdf integrates to less than 1
/// must fail exactly that often.
pub fn chi2_with_probabilities(
    grid: &SphereGrid,
    probs: &[f64],
    n: usize,
    seed: u64,
    mut sample: impl FnMut([f32; 2]) -> Option<Vec3>,
) -> f64 {
    assert_eq!(probs.len(), grid.cells());
    let mut observed = vec![0.0; grid.cells() + 1];
    let mut s = Sampler::new(seed, 0, 0);
    for _ in 0..n {
        match sample(s.next_2d()) {
            Some(d) => observed[grid.cell(d.as_dvec3())] += 1.0,
            None => observed[grid.cells()] += 1.0,
        }
    }
    let total: f64 = probs.iter().sum();
    // Quadrature noise can make the sum exceed 1 by a hair: then no failures are expected. A
    // tiny positive remainder is harmless: `chi2_test` pools it with other small cells.
    let missing = (1.0 - total).max(0.0);
    let mut expected: Vec<f64> = probs.iter().map(|p| p.max(0.0) * n as f64).collect();
    expected.push(missing * n as f64);
    let r = chi2_test(&observed, &expected, 5.0);
    eprintln!(
        "  chi2: X² = {:.1}, dof = {}, pooled {}, failed samples {} (expected {:.1}), Σp = {:.6}",
        r.statistic,
        r.dof,
        r.cells_pooled,
        observed[grid.cells()],
        missing * n as f64,
        total
    );
    r.p_value
}

/// χ² test of a sampler against its own pdf (per solid angle), with the expected counts from
/// [`SphereGrid::cell_probabilities`] on 8 × 8 sub-cells: for smooth pdfs. `sample` returns
/// `None` for a failed sample, as in [`chi2_with_probabilities`].
pub fn chi2_sphere(
    grid: &SphereGrid,
    n: usize,
    seed: u64,
    sample: impl FnMut([f32; 2]) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f64,
) -> f64 {
    let probs = grid.cell_probabilities(pdf, 8, 8);
    chi2_with_probabilities(grid, &probs, n, seed, sample)
}
