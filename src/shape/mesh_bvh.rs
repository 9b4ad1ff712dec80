//! The bottom level of the two-level hierarchy: one mesh's triangles in BVH leaf order, shared
//! by every placement of that mesh.

use glam::Vec3;

use super::bvh::{BoxRay, Bvh};
use super::mesh::TriangleMesh;
use super::triangle::{ShearedRay, TriangleHit};
use crate::geometry::Aabb;

/// Triangles per leaf at most. Incoherent traversal waits on node loads far more than it
/// computes triangle tests, so leaves of up to 8 (about 6 with the SAH's costs) pay: a third of
/// the nodes of leaves of up to 4, 30 % less memory, as fast.
const MAX_LEAF: usize = 8;

/// A triangle in leaf order: its vertices and its index in the mesh, side by side so that the
/// winner's index comes with the vertices just tested instead of from a cache miss elsewhere.
#[derive(Clone, Copy, Debug)]
struct LeafTriangle {
    v: [Vec3; 3],
    index: u32,
}

/// A mesh's BVH with its triangles copied in leaf order (a cache line or two per leaf instead
/// of an index chase per vertex).
#[derive(Clone, Debug)]
pub(crate) struct MeshBvh {
    /// Its primitive order is dropped once `tris` holds it.
    bvh: Bvh,
    tris: Vec<LeafTriangle>,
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
        let mut bvh = Bvh::build(&boxes, MAX_LEAF);
        let tris: Vec<LeafTriangle> = std::mem::take(&mut bvh.order)
            .into_iter()
            .map(|index| LeafTriangle { v: corners(&mesh.triangles[index as usize]), index })
            .collect();
        // Read in random order by incoherent rays, like the nodes (`memory`).
        let tris = crate::memory::huge_page_copy(&tris);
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
        let prefetch =
            |first: usize, count: usize| crate::memory::prefetch_all(&self.tris[first..first + count]);
        self.bvh.traverse_prefetching(&boxes, t_min, &mut t_far, prefetch, |first, count, t_far| {
            for (k, tri) in self.tris[first..first + count].iter().enumerate() {
                if let Some(h) = sheared.intersect(&tri.v, *t_far)
                    && h.t > t_min
                    && h.t < *t_far
                {
                    *t_far = h.t;
                    best = Some((first + k, h));
                }
            }
        });
        best.map(|(k, h)| (self.tris[k].index, k, h))
    }

    /// The vertices of the triangle in leaf-order slot `k`.
    #[inline]
    pub(crate) fn vertices(&self, k: usize) -> &[Vec3; 3] {
        &self.tris[k].v
    }

    /// Memory in bytes.
    pub(crate) fn bytes(&self) -> usize {
        self.bvh.bytes() + self.tris.len() * size_of::<LeafTriangle>()
    }
}
