//! The seed paper's medium: τ(x) = K · p(x)^E with p octave noise normalized to [0, 1].
//!
//! E ≥ 1 sets the contrast (larger E confines significant density to smaller regions), K > 0
//! the density (1/length). The grid stores p^E and the field's scale is K, so majorant bounds
//! of the interpolated field stay exact (interpolation commutes with the scale).

use rayon::prelude::*;

use crate::geometry::Aabb;

use super::grid::checked_voxel_count;
use super::{DensityField, FieldError, Lookup, OctaveNoise, VoxelGrid};

/// Parameters of the seed's octave-noise medium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OctaveMedium {
    /// K > 0: density multiplier, 1/length.
    pub k: f32,
    /// E ≥ 1: contrast exponent.
    pub e: f32,
    /// Voxels per axis of the sampled noise.
    pub res: [usize; 3],
    /// The noise itself.
    pub noise: OctaveNoise,
}

impl Default for OctaveMedium {
    /// The seed's headline medium, E = 10, K = 10, on a 128³ grid.
    fn default() -> Self {
        Self { k: 10.0, e: 10.0, res: [128; 3], noise: OctaveNoise::default() }
    }
}

impl OctaveMedium {
    /// Checks K, E, the resolution and the noise parameters.
    pub fn validate(&self) -> Result<(), FieldError> {
        if !(self.k.is_finite() && self.k > 0.0) {
            return Err(FieldError::K(self.k));
        }
        if !(self.e.is_finite() && self.e >= 1.0) {
            return Err(FieldError::E(self.e));
        }
        checked_voxel_count(self.res)?;
        Ok(self.noise.validate()?)
    }

    /// Samples the noise and builds the field over `bounds`.
    pub fn build(&self, bounds: Aabb, lookup: Lookup) -> Result<DensityField, FieldError> {
        self.validate()?;
        let mut p = self.noise.grid(self.res);
        p.par_iter_mut().for_each(|v| *v = v.powf(self.e));
        let grid = VoxelGrid::new(self.res, p)?;
        DensityField::grid(bounds, self.k, grid, lookup)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builds_k_times_p_to_the_e() {
        let m = OctaveMedium { res: [8, 8, 8], ..Default::default() };
        let f = m.build(Aabb::UNIT, Lookup::Nearest).unwrap();
        assert!((f.tau_max() - 10.0).abs() < 1e-5, "max p is 1, so max τ is K");
        let raw = m.noise.grid(m.res);
        let centre = glam::Vec3::splat(0.5 / 8.0);
        assert!((f.tau(centre) - 10.0 * raw[0].powf(10.0)).abs() < 1e-5);
    }

    #[test]
    fn rejects_bad_parameters() {
        let bad = [
            OctaveMedium { k: 0.0, ..Default::default() },
            OctaveMedium { k: f32::NAN, ..Default::default() },
            OctaveMedium { e: 0.5, ..Default::default() },
            OctaveMedium { res: [0, 4, 4], ..Default::default() },
        ];
        for m in bad {
            assert!(m.build(Aabb::UNIT, Lookup::Trilinear).is_err(), "{m:?}");
        }
    }
}
