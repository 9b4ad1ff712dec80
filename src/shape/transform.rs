//! Object → world placements of shapes.
//!
//! A [`Transform`] keeps its map and the inverse in f64: analytic shapes are intersected in
//! object space in f64, so that mapping a world ray into a shape placed far from the origin
//! costs no precision that the error bounds would have to pay for. Meshes map the ray once per
//! instance and round it to f32 for the triangle loop.

use glam::{DAffine3, DMat3, DVec3, Mat4, Vec3};

/// What is wrong with a placement.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum TransformError {
    /// A matrix entry is NaN or infinite, or the inverse overflows.
    #[error("the transform is not finite")]
    NotFinite,
    /// The linear part has determinant 0: the shape would be flattened.
    #[error("the transform is singular")]
    Singular,
    /// The bottom row of the 4×4 matrix is not (0, 0, 0, 1): a projective map is no placement.
    #[error("the transform is not affine (bottom row must be 0 0 0 1)")]
    NotAffine,
}

/// How special the linear part is: decides which shortcuts are exact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum LinearKind {
    /// Identity linear part: a pure translation.
    Translation,
    /// Diagonal with positive entries (translation + positive per-axis scale): an axis-aligned
    /// box stays an axis-aligned box.
    AxisScale,
    /// `c·Q` with `Q` orthogonal (rotation or reflection) and `c > 0`: spheres stay spheres.
    Similarity {
        /// The uniform scale `c`.
        scale: f64,
    },
    /// Any other invertible map (non-uniform scale under a rotation, shear).
    General,
}

/// An object → world affine map with its inverse. Built only through the checked constructors,
/// so every `Transform` is finite and invertible.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    to_world: DAffine3,
    to_object: DAffine3,
    /// `(M⁻¹)ᵀ`: maps object normals to world normals (unnormalized).
    normal_to_world: DMat3,
    /// |M| entry-wise, for error propagation.
    abs_linear: DMat3,
    det: f64,
    kind: LinearKind,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// The identity: object space is world space.
    pub const IDENTITY: Transform = Transform {
        to_world: DAffine3::IDENTITY,
        to_object: DAffine3::IDENTITY,
        normal_to_world: DMat3::IDENTITY,
        abs_linear: DMat3::IDENTITY,
        det: 1.0,
        kind: LinearKind::Translation,
    };

    /// A placement from an f64 affine map; rejects singular and non-finite maps.
    pub fn from_affine(to_world: DAffine3) -> Result<Self, TransformError> {
        let m = to_world.matrix3;
        if !(m.is_finite() && to_world.translation.is_finite()) {
            return Err(TransformError::NotFinite);
        }
        let det = m.determinant();
        if !det.is_finite() {
            return Err(TransformError::NotFinite);
        }
        // Singular also when the determinant is negligible against the entries' scale: the
        // inverse would be dominated by rounding. (Scale-free test: det / ‖M‖³.)
        let norm = m.x_axis.abs().max(m.y_axis.abs()).max(m.z_axis.abs()).max_element();
        if det == 0.0 || norm == 0.0 || (det / norm).abs() / (norm * norm) < 1e-12 {
            return Err(TransformError::Singular);
        }
        let to_object = to_world.inverse();
        if !(to_object.matrix3.is_finite() && to_object.translation.is_finite()) {
            return Err(TransformError::NotFinite);
        }
        let off_diagonal = [m.x_axis.y, m.x_axis.z, m.y_axis.x, m.y_axis.z, m.z_axis.x, m.z_axis.y];
        let diagonal = off_diagonal.iter().all(|&e| e == 0.0);
        let kind = if m == DMat3::IDENTITY {
            LinearKind::Translation
        } else if diagonal && m.x_axis.x > 0.0 && m.y_axis.y > 0.0 && m.z_axis.z > 0.0 {
            LinearKind::AxisScale
        } else {
            let gram = m.transpose() * m;
            let c2 = gram.x_axis.x;
            let similar = (gram - DMat3::from_diagonal(DVec3::splat(c2)))
                .to_cols_array()
                .iter()
                .all(|e| e.abs() <= 1e-12 * c2);
            if similar { LinearKind::Similarity { scale: c2.sqrt() } } else { LinearKind::General }
        };
        let abs_linear = DMat3::from_cols(m.x_axis.abs(), m.y_axis.abs(), m.z_axis.abs());
        Ok(Self {
            to_world,
            to_object,
            normal_to_world: to_object.matrix3.transpose(),
            abs_linear,
            det,
            kind,
        })
    }

    /// A placement from a 4×4 matrix acting on column vectors (`Mat4::from_translation` etc.);
    /// the bottom row must be (0, 0, 0, 1).
    pub fn from_matrix(m: Mat4) -> Result<Self, TransformError> {
        if !m.is_finite() {
            return Err(TransformError::NotFinite);
        }
        if m.row(3) != glam::Vec4::W {
            return Err(TransformError::NotAffine);
        }
        Self::from_affine(DAffine3::from_mat4(m.as_dmat4()))
    }

    /// A pure translation.
    pub fn translation(v: Vec3) -> Result<Self, TransformError> {
        Self::from_affine(DAffine3::from_translation(v.as_dvec3()))
    }

    /// A per-axis scale (negative entries reflect; zero is singular).
    pub fn scaling(s: Vec3) -> Result<Self, TransformError> {
        Self::from_affine(DAffine3::from_scale(s.as_dvec3()))
    }

    /// A rotation by `angle` radians about `axis` (any non-zero length).
    pub fn rotation(axis: Vec3, angle: f32) -> Result<Self, TransformError> {
        let axis = axis.as_dvec3();
        if !(axis.is_finite() && axis.length() > 0.0 && angle.is_finite()) {
            return Err(TransformError::NotFinite);
        }
        Self::from_affine(DAffine3::from_axis_angle(axis.normalize(), angle as f64))
    }

    /// `self` followed by `then` (world = then ∘ self).
    pub fn then(&self, then: &Transform) -> Result<Self, TransformError> {
        Self::from_affine(then.to_world * self.to_world)
    }

    /// `self`, then a translation by `v`.
    pub fn translate(&self, v: Vec3) -> Result<Self, TransformError> {
        self.then(&Self::translation(v)?)
    }

    /// `self`, then a per-axis scale about the world origin.
    pub fn scale(&self, s: Vec3) -> Result<Self, TransformError> {
        self.then(&Self::scaling(s)?)
    }

    /// `self`, then a rotation about the world origin.
    pub fn rotate(&self, axis: Vec3, angle: f32) -> Result<Self, TransformError> {
        self.then(&Self::rotation(axis, angle)?)
    }

    /// The object → world map.
    pub fn to_world(&self) -> DAffine3 {
        self.to_world
    }

    /// The world → object map.
    pub fn to_object(&self) -> DAffine3 {
        self.to_object
    }

    /// The determinant of the linear part (negative for a reflection).
    pub fn determinant(&self) -> f64 {
        self.det
    }

    /// Whether the map is the identity.
    pub fn is_identity(&self) -> bool {
        self.kind == LinearKind::Translation && self.to_world.translation == DVec3::ZERO
    }

    pub(crate) fn kind(&self) -> LinearKind {
        self.kind
    }

    /// The uniform scale of a similarity (translation, rotation, reflection, uniform scale).
    pub(crate) fn similarity_scale(&self) -> Option<f64> {
        match self.kind {
            LinearKind::Translation => Some(1.0),
            LinearKind::Similarity { scale } => Some(scale),
            LinearKind::AxisScale => {
                let d = DVec3::new(
                    self.to_world.matrix3.x_axis.x,
                    self.to_world.matrix3.y_axis.y,
                    self.to_world.matrix3.z_axis.z,
                );
                (d.x == d.y && d.y == d.z).then_some(d.x)
            }
            LinearKind::General => None,
        }
    }

    /// Object point → world point, in f64.
    #[inline]
    pub(crate) fn point_to_world(&self, p: DVec3) -> DVec3 {
        self.to_world.transform_point3(p)
    }

    /// Object normal → world normal (unnormalized): `(M⁻¹)ᵀ n`. Keeps an outward normal
    /// outward under reflections too.
    #[inline]
    pub(crate) fn normal_to_world(&self, n: DVec3) -> DVec3 {
        self.normal_to_world * n
    }

    /// World normal → object normal (unnormalized): `Mᵀ n`.
    #[inline]
    pub(crate) fn normal_to_object(&self, n: DVec3) -> DVec3 {
        self.to_world.matrix3.transpose() * n
    }

    /// World point → object point, in f64.
    #[inline]
    pub(crate) fn point_to_object(&self, p: DVec3) -> DVec3 {
        self.to_object.transform_point3(p)
    }

    /// World vector → object vector, in f64 (not renormalized: t stays the world distance).
    #[inline]
    pub(crate) fn vector_to_object(&self, v: DVec3) -> DVec3 {
        self.to_object.matrix3 * v
    }

    /// |M| · v entry-wise: the world error that an object-space error `v` becomes.
    #[inline]
    pub(crate) fn abs_linear_times(&self, v: DVec3) -> DVec3 {
        self.abs_linear * v
    }

    /// The world-space magnitudes a mapped object point is made of, |M|·|p| + |T|: the scale
    /// of the rounding in `point_to_world`.
    #[inline]
    pub(crate) fn point_magnitude(&self, p_object: DVec3) -> DVec3 {
        self.abs_linear * p_object.abs() + self.to_world.translation.abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_singular_non_finite_and_projective_maps() {
        assert_eq!(Transform::scaling(Vec3::new(1.0, 0.0, 1.0)), Err(TransformError::Singular));
        assert_eq!(Transform::translation(Vec3::new(f32::NAN, 0.0, 0.0)), Err(TransformError::NotFinite));
        assert_eq!(
            Transform::translation(Vec3::new(f32::INFINITY, 0.0, 0.0)),
            Err(TransformError::NotFinite)
        );
        let mut m = Mat4::IDENTITY;
        m.x_axis.w = 0.5;
        assert_eq!(Transform::from_matrix(m), Err(TransformError::NotAffine));
        let flat = Mat4::from_cols_array(&[
            1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ]);
        assert_eq!(Transform::from_matrix(flat), Err(TransformError::Singular));
        assert_eq!(Transform::rotation(Vec3::ZERO, 1.0), Err(TransformError::NotFinite));
        // Huge and tiny scales are fine.
        assert!(Transform::scaling(Vec3::splat(1e6)).is_ok());
        assert!(Transform::scaling(Vec3::splat(1e-6)).is_ok());
    }

    #[test]
    fn kinds_and_composition() {
        let t = Transform::scaling(Vec3::new(1.0, 2.0, 3.0)).unwrap().translate(Vec3::X).unwrap();
        assert_eq!(t.kind(), LinearKind::AxisScale);
        assert_eq!(t.point_to_world(DVec3::ONE), DVec3::new(2.0, 2.0, 3.0));
        let r = t.rotate(Vec3::new(1.0, 1.0, 0.0), 0.3).unwrap();
        assert_eq!(r.kind(), LinearKind::General);
        let s = Transform::scaling(Vec3::splat(2.0)).unwrap().rotate(Vec3::Z, 1.0).unwrap();
        assert!(matches!(s.kind(), LinearKind::Similarity { scale } if (scale - 2.0).abs() < 1e-12));
        assert_eq!(Transform::scaling(Vec3::splat(-1.0)).unwrap().similarity_scale(), Some(1.0));
        let p = DVec3::new(0.3, -0.2, 0.9);
        assert!((r.point_to_object(r.point_to_world(p)) - p).length() < 1e-12);
    }
}
