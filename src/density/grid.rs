//! A dense voxel grid of non-negative f32 values, x fastest.

use thiserror::Error;

/// Largest voxel count Kiri accepts (2³¹ ≈ 8 GiB of f32): beyond it a request is almost
/// certainly a typo, and failing clearly beats exhausting memory.
pub const MAX_VOXELS: usize = 1 << 31;

/// What was wrong with grid data.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum GridError {
    /// A zero or absurd resolution.
    #[error(
        "grid resolution {0:?} is invalid: every axis needs 1 or more voxels and at most {MAX_VOXELS} voxels in all"
    )]
    BadResolution([usize; 3]),
    /// The data does not have res.x · res.y · res.z values.
    #[error("grid of resolution {res:?} needs {expected} values, got {got}")]
    SizeMismatch {
        /// Declared resolution.
        res: [usize; 3],
        /// Values needed.
        expected: usize,
        /// Values supplied.
        got: usize,
    },
    /// A NaN, infinite or negative value.
    #[error("voxel ({x}, {y}, {z}) holds {value}: densities must be finite and non-negative")]
    BadValue {
        /// Voxel x index.
        x: usize,
        /// Voxel y index.
        y: usize,
        /// Voxel z index.
        z: usize,
        /// The offending value.
        value: f32,
    },
}

/// Voxel values on a regular grid over the medium's box, cell-centred (Mitsuba 3's
/// convention): voxel (i, j, k) is centred at ((i + ½)/nx, (j + ½)/ny, (k + ½)/nz) in box-local
/// coordinates. Stored as one contiguous `Vec<f32>`, x fastest, so that the two x-neighbours a
/// trilinear lookup reads share a cache line.
#[derive(Clone, Debug, PartialEq)]
pub struct VoxelGrid {
    res: [usize; 3],
    data: Vec<f32>,
    max: f32,
}

impl VoxelGrid {
    /// Wraps `data` (x fastest) after checking the size and that every value is finite and ≥ 0.
    pub fn new(res: [usize; 3], data: Vec<f32>) -> Result<Self, GridError> {
        let expected = checked_voxel_count(res)?;
        if data.len() != expected {
            return Err(GridError::SizeMismatch { res, expected, got: data.len() });
        }
        let mut max = 0.0f32;
        for (i, &value) in data.iter().enumerate() {
            if !(value.is_finite() && value >= 0.0) {
                let (x, y, z) = (i % res[0], (i / res[0]) % res[1], i / (res[0] * res[1]));
                return Err(GridError::BadValue { x, y, z, value });
            }
            max = max.max(value);
        }
        Ok(Self { res, data, max })
    }

    /// Voxels per axis.
    pub fn res(&self) -> [usize; 3] {
        self.res
    }

    /// The values, x fastest.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Largest value.
    pub fn max(&self) -> f32 {
        self.max
    }

    /// Bytes of voxel storage.
    pub fn bytes(&self) -> usize {
        self.data.len() * std::mem::size_of::<f32>()
    }

    /// The value of voxel (x, y, z).
    #[inline(always)]
    pub fn at(&self, x: usize, y: usize, z: usize) -> f32 {
        self.data[x + self.res[0] * (y + self.res[1] * z)]
    }

    /// Largest value over the inclusive voxel index box `lo ..= hi` (already clamped).
    pub fn max_in(&self, lo: [usize; 3], hi: [usize; 3]) -> f32 {
        let mut m = 0.0f32;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = self.res[0] * (y + self.res[1] * z);
                m = self.data[row + lo[0]..=row + hi[0]].iter().fold(m, |m, &v| m.max(v));
            }
        }
        m
    }
}

impl VoxelGrid {
    /// The smallest value in the inclusive voxel range `[lo, hi]`.
    pub fn min_in(&self, lo: [usize; 3], hi: [usize; 3]) -> f32 {
        let mut m = f32::INFINITY;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = self.res[0] * (y + self.res[1] * z);
                m = self.data[row + lo[0]..=row + hi[0]].iter().fold(m, |m, &v| m.min(v));
            }
        }
        m
    }
}

/// nx · ny · nz, or an error when an axis is zero or the product is absurd.
pub fn checked_voxel_count(res: [usize; 3]) -> Result<usize, GridError> {
    res.iter()
        .try_fold(1usize, |n, &r| if r == 0 { None } else { n.checked_mul(r) })
        .filter(|&n| n <= MAX_VOXELS)
        .ok_or(GridError::BadResolution(res))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_input_with_its_location() {
        assert_eq!(VoxelGrid::new([0, 1, 1], vec![]).unwrap_err(), GridError::BadResolution([0, 1, 1]));
        assert_eq!(
            VoxelGrid::new([1 << 20, 1 << 20, 1 << 20], vec![]).unwrap_err(),
            GridError::BadResolution([1 << 20, 1 << 20, 1 << 20])
        );
        assert!(matches!(
            VoxelGrid::new([2, 2, 2], vec![0.0; 7]),
            Err(GridError::SizeMismatch { expected: 8, got: 7, .. })
        ));
        let mut data = vec![0.5; 8];
        data[5] = f32::NAN;
        match VoxelGrid::new([2, 2, 2], data).unwrap_err() {
            GridError::BadValue { x: 1, y: 0, z: 1, value } => assert!(value.is_nan()),
            e => panic!("wrong error {e}"),
        }
        let mut data = vec![0.5; 8];
        data[2] = -1.0;
        assert!(matches!(VoxelGrid::new([2, 2, 2], data), Err(GridError::BadValue { x: 0, y: 1, z: 0, .. })));
    }

    #[test]
    fn max_in_box() {
        let data: Vec<f32> = (0..27).map(|i| i as f32).collect();
        let g = VoxelGrid::new([3, 3, 3], data).unwrap();
        assert_eq!(g.max(), 26.0);
        assert_eq!(g.max_in([0, 0, 0], [1, 1, 1]), g.at(1, 1, 1));
        assert_eq!(g.max_in([2, 0, 0], [2, 0, 0]), 2.0);
    }
}
