//! Triangle meshes in their own object space.

use glam::{Vec2, Vec3};

/// An indexed triangle mesh in object space, validated: finite vertices, indices in range,
/// no degenerate (zero-area) triangles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Per-vertex shading normals (same length as `positions`), if the file has them.
    pub normals: Option<Vec<Vec3>>,
    /// Per-vertex texture coordinates (same length as `positions`), if the file has them.
    pub uvs: Option<Vec<Vec2>>,
    /// Triangles as vertex indices; counter-clockwise seen from the side the geometric normal
    /// (e1 × e2) points to.
    pub triangles: Vec<[u32; 3]>,
}
