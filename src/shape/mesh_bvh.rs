//! The bottom level of the two-level hierarchy: one mesh's triangles in BVH leaf order, shared
//! by every placement of that mesh.

use glam::Vec3;

use super::bvh::{BoxRay, Bvh};
use super::mesh::TriangleMesh;
use super::triangle::{ShearedRay, TriangleHit};
use crate::geometry::Aabb;

/// Triangles per leaf at most.
const MAX_LEAF: usize = 4;

/// A mesh's BVH with its triangles' vertices copied in leaf order (one cache line or so per
/// leaf instead of an index chase per vertex).
#[derive(Clone, Debug)]
pub(crate) struct MeshBvh {
    bvh: Bvh,
    tris: Vec<[Vec3; 3]>,
}

impl MeshBvh {
    /// Builds the hierarchy over the mesh's triangles.
    pub(crate) fn build(mesh: &TriangleMesh) -> Self {
        let corners = |t: &[u32; 3]| t.map(|i| mesh.positions[i as usize]);
        let boxes: Vec<Aabb> = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = corners(t);
                Aabb::new(a.min(b).min(c), a.max(b).max(c))
            })
            .collect();
        let bvh = Bvh::build(&boxes, MAX_LEAF);
        let tris = bvh.order.iter().map(|&i| corners(&mesh.triangles[i as usize])).collect();
        Self { bvh, tris }
    }

    /// Object-space bounds (None for a mesh without triangles).
    pub(crate) fn bounds(&self) -> Option<Aabb> {
        self.bvh.bounds
    }

    /// The closest triangle hit with t ∈ (t_min, t_max) of the ray `o + t·d` (object space):
    /// the triangle's index in the mesh, its leaf-order slot and the hit.
    #[inline]
    pub(crate) fn intersect(
        &self,
        o: Vec3,
        d: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(u32, usize, TriangleHit)> {
        let sheared = ShearedRay::new(o, d);
        let boxes = BoxRay::new(o, d);
        let mut best: Option<(usize, TriangleHit)> = None;
        let mut t_far = t_max;
        self.bvh.traverse(&boxes, t_min, &mut t_far, |first, count, t_far| {
            for k in first..first + count {
                if let Some(h) = sheared.intersect(&self.tris[k], *t_far)
                    && h.t > t_min
                    && h.t < *t_far
                {
                    *t_far = h.t;
                    best = Some((k, h));
                }
            }
        });
        best.map(|(k, h)| (self.bvh.order[k], k, h))
    }

    /// The vertices of the triangle in leaf-order slot `k`.
    #[inline]
    pub(crate) fn vertices(&self, k: usize) -> &[Vec3; 3] {
        &self.tris[k]
    }

    /// Memory in bytes.
    pub(crate) fn bytes(&self) -> usize {
        self.bvh.bytes() + self.tris.len() * size_of::<[Vec3; 3]>()
    }
}
