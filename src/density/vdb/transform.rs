//! OpenVDB's linear index-to-world maps (`math/Maps.h`), read into one affine map.
//!
//! OpenVDB multiplies row vectors by its 4×4 matrices (world = index · M, translation in the
//! last row); glam multiplies column vectors, so the file's rows become glam's columns. The
//! scale maps store derived values after the scale (voxel size, inverse scale, …) that are
//! read and checked for finiteness but not used: the scale and translation define the map.

use std::fmt;

use glam::{DAffine3, DMat3, DVec3};

use super::cursor::Cursor;
use super::error::Malformed;

/// A grid's transform: the map's type name in the file and the affine map it defines.
#[derive(Clone, Debug, PartialEq)]
pub struct GridTransform {
    /// OpenVDB's map type, e.g. `UniformScaleTranslateMap`.
    pub map: String,
    /// Index space → world space.
    pub index_to_world: DAffine3,
}

impl fmt::Display for GridTransform {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = self.index_to_world.matrix3;
        let t = self.index_to_world.translation;
        write!(
            f,
            "{}: world = [{} {} {}; {} {} {}; {} {} {}] · index + ({}, {}, {})",
            self.map,
            m.x_axis.x,
            m.y_axis.x,
            m.z_axis.x,
            m.x_axis.y,
            m.y_axis.y,
            m.z_axis.y,
            m.x_axis.z,
            m.y_axis.z,
            m.z_axis.z,
            t.x,
            t.y,
            t.z
        )
    }
}

/// Reads a transform: the map's type name, then its data.
pub(crate) fn read_transform(cur: &mut Cursor) -> Result<GridTransform, Malformed> {
    let start = cur.pos();
    let map = cur.string("transform map type")?;
    let finite = |v: [f64; 3], what: &str, at: usize| -> Result<DVec3, Malformed> {
        let v = DVec3::from(v);
        if v.is_finite() { Ok(v) } else { Err(Malformed::at(at, format!("{map}: {what} is not finite"))) }
    };
    let data_at = cur.pos();
    let scale_map = |cur: &mut Cursor| -> Result<DVec3, Malformed> {
        let scale = finite(cur.vec3d("map scale")?, "scale", data_at)?;
        for what in ["voxel size", "inverse scale", "inverse scale squared", "inverse twice scale"] {
            finite(cur.vec3d(what)?, what, data_at)?;
        }
        Ok(scale)
    };
    let index_to_world = match map.as_str() {
        "ScaleMap" | "UniformScaleMap" => DAffine3::from_scale(scale_map(cur)?),
        "ScaleTranslateMap" | "UniformScaleTranslateMap" => {
            let translation = finite(cur.vec3d("map translation")?, "translation", data_at)?;
            let scale = scale_map(cur)?;
            DAffine3::from_scale_rotation_translation(scale, glam::DQuat::IDENTITY, translation)
        }
        "TranslationMap" => {
            DAffine3::from_translation(finite(cur.vec3d("map translation")?, "translation", data_at)?)
        }
        "AffineMap" | "UnitaryMap" => {
            let mut m = [0.0f64; 16];
            for v in &mut m {
                *v = cur.f64("map matrix")?;
            }
            if m.iter().any(|v| !v.is_finite()) {
                return Err(Malformed::at(data_at, format!("{map}: matrix is not finite")));
            }
            if m[3] != 0.0 || m[7] != 0.0 || m[11] != 0.0 || m[15] != 1.0 {
                return Err(Malformed::at(data_at, format!("{map}: matrix is projective, not affine")));
            }
            let row = |r: usize| DVec3::new(m[4 * r], m[4 * r + 1], m[4 * r + 2]);
            DAffine3::from_mat3_translation(DMat3::from_cols(row(0), row(1), row(2)), row(3))
        }
        "NonlinearFrustumMap" => {
            return Err(Malformed::at(
                start,
                "the frustum map (NonlinearFrustumMap) is not supported: Kiri needs a linear map",
            ));
        }
        other => return Err(Malformed::at(start, format!("unknown transform map type '{other}'"))),
    };
    let det = index_to_world.matrix3.determinant();
    if det == 0.0 || !det.is_finite() {
        return Err(Malformed::at(data_at, format!("{map}: the map is singular (determinant {det})")));
    }
    Ok(GridTransform { map, index_to_world })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bytes(name: &str, values: &[f64]) -> Vec<u8> {
        let mut b = (name.len() as u32).to_le_bytes().to_vec();
        b.extend(name.as_bytes());
        for v in values {
            b.extend(v.to_le_bytes());
        }
        b
    }

    #[test]
    fn affine_rows_become_columns_and_bad_maps_are_refused() {
        // Row-vector convention: index (1, 0, 0) lands on the first row plus the last row.
        let m = [0.0, 2.0, 0.0, 0.0, -3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0, 0.0, 10.0, 20.0, 30.0, 1.0];
        let b = bytes("AffineMap", &m);
        let t = read_transform(&mut Cursor::new(&b, 0)).unwrap();
        assert_eq!(t.index_to_world.transform_point3(DVec3::X), DVec3::new(10.0, 22.0, 30.0));
        assert_eq!(t.index_to_world.transform_point3(DVec3::Y), DVec3::new(7.0, 20.0, 30.0));
        let mut singular = m;
        singular[10] = 0.0;
        assert!(read_transform(&mut Cursor::new(&bytes("AffineMap", &singular), 0)).is_err());
        let e = read_transform(&mut Cursor::new(&bytes("PolarMap", &[]), 0)).unwrap_err();
        assert!(e.problem.contains("unknown transform map type 'PolarMap'"));
    }
}
