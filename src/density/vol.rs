//! Mitsuba 3's binary `.vol` grid format (float32, one channel), read and written.
//!
//! Layout, little endian: the bytes `VOL`, version byte 3, then int32 encoding (1 = float32),
//! int32 X, Y, Z, int32 channels, six float32 for the bounding box (min xyz, max xyz), then
//! X·Y·Z·channels float32 values with x fastest. As in Mitsuba, the file's bounding box is
//! ignored in favour of the scene's box; voxels are cell-centred over that box.

use std::path::{Path, PathBuf};

use thiserror::Error;

use super::{GridError, VoxelGrid};

const HEADER_BYTES: usize = 48;

/// What was wrong with a `.vol` file.
#[derive(Debug, Error)]
pub enum VolError {
    /// The file could not be read.
    #[error("cannot read volume file {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The header is malformed or unsupported.
    #[error("volume file {path}: {problem}")]
    Header {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The data does not match the header, or holds invalid densities.
    #[error("volume file {path}: {problem}")]
    Data {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: GridError,
    },
}

/// Reads a float32, single-channel `.vol` file.
pub fn read_vol(path: &Path) -> Result<VoxelGrid, VolError> {
    let bytes = std::fs::read(path).map_err(|source| VolError::Io { path: path.into(), source })?;
    parse_vol(&bytes).map_err(|e| match e {
        ParseError::Header(problem) => VolError::Header { path: path.into(), problem },
        ParseError::Data(problem) => VolError::Data { path: path.into(), problem },
    })
}

enum ParseError {
    Header(String),
    Data(GridError),
}

fn parse_vol(bytes: &[u8]) -> Result<VoxelGrid, ParseError> {
    let header = |p: String| ParseError::Header(p);
    if bytes.len() < HEADER_BYTES {
        return Err(header(format!("{} bytes is too short for the 48-byte header", bytes.len())));
    }
    if &bytes[0..3] != b"VOL" {
        return Err(header("does not start with 'VOL': not a Mitsuba volume file".into()));
    }
    if bytes[3] != 3 {
        return Err(header(format!("version {} is not supported (expected 3)", bytes[3])));
    }
    let int = |i: usize| i32::from_le_bytes(bytes[i..i + 4].try_into().expect("4 bytes"));
    let encoding = int(4);
    if encoding != 1 {
        return Err(header(format!("encoding {encoding} is not supported (only 1 = float32)")));
    }
    let dims = [int(8), int(12), int(16)];
    let channels = int(20);
    if channels != 1 {
        return Err(header(format!("{channels} channels: a density grid needs exactly 1")));
    }
    if dims.iter().any(|&d| d <= 0) {
        return Err(header(format!("resolution {dims:?} is invalid: every axis needs at least 1 voxel")));
    }
    let res = dims.map(|d| d as usize);
    let count = super::grid::checked_voxel_count(res).map_err(ParseError::Data)?;
    let expected = HEADER_BYTES + 4 * count;
    if bytes.len() != expected {
        return Err(header(format!(
            "size mismatch: a {}x{}x{} grid needs {expected} bytes, the file has {}",
            res[0],
            res[1],
            res[2],
            bytes.len()
        )));
    }
    let data = bytes[HEADER_BYTES..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
        .collect();
    VoxelGrid::new(res, data).map_err(ParseError::Data)
}

/// Writes `grid` as a float32 single-channel `.vol` file with the given bounding box.
pub fn write_vol(path: &Path, grid: &VoxelGrid, bbox: [f32; 6]) -> std::io::Result<()> {
    let mut out = Vec::with_capacity(HEADER_BYTES + grid.bytes());
    out.extend_from_slice(b"VOL");
    out.push(3);
    out.extend_from_slice(&1i32.to_le_bytes());
    for r in grid.res() {
        out.extend_from_slice(&(r as i32).to_le_bytes());
    }
    out.extend_from_slice(&1i32.to_le_bytes());
    for b in bbox {
        out.extend_from_slice(&b.to_le_bytes());
    }
    for v in grid.data() {
        out.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(path, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("kiri-vol-{}-{name}", std::process::id()))
    }

    #[test]
    fn round_trip() {
        let g = VoxelGrid::new([3, 2, 1], vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        let p = tmp("rt.vol");
        write_vol(&p, &g, [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]).unwrap();
        assert_eq!(read_vol(&p).unwrap(), g);
    }

    #[test]
    fn bad_files_name_the_problem() {
        let g = VoxelGrid::new([2, 2, 2], vec![1.0; 8]).unwrap();
        let p = tmp("bad.vol");
        write_vol(&p, &g, [0.0; 6]).unwrap();
        let good = std::fs::read(&p).unwrap();
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (good[..good.len() - 4].to_vec(), "size mismatch"),
            ([&good[..], &[0u8; 4]].concat(), "size mismatch"),
            (b"NOTAVOLUME".to_vec(), "too short"),
            ([b"XYZ", &good[3..]].concat(), "not a Mitsuba volume"),
            ([&good[..20], &2i32.to_le_bytes(), &good[24..]].concat(), "channels"),
            ([&good[..4], &3i32.to_le_bytes(), &good[8..]].concat(), "encoding 3"),
            (
                [&good[..HEADER_BYTES], &f32::NAN.to_le_bytes(), &good[HEADER_BYTES + 4..]].concat(),
                "voxel (0, 0, 0)",
            ),
            (
                [&good[..HEADER_BYTES + 4], &(-1.0f32).to_le_bytes(), &good[HEADER_BYTES + 8..]].concat(),
                "voxel (1, 0, 0)",
            ),
        ];
        for (bytes, needle) in cases {
            std::fs::write(&p, bytes).unwrap();
            let e = read_vol(&p).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("bad.vol"), "expected '{needle}' in '{e}'");
        }
        let missing = read_vol(Path::new("/nonexistent/x.vol")).unwrap_err().to_string();
        assert!(missing.contains("cannot read") && missing.contains("/nonexistent/x.vol"));
    }
}
