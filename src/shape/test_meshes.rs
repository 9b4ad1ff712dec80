//! Closed meshes for the tests: a subdivided icosahedron with shared vertices (every edge
//! shared by exactly two triangles, counter-clockwise seen from outside) and a cube.

use std::collections::HashMap;

use glam::Vec3;

use super::mesh::TriangleMesh;

/// The icosahedron subdivided `levels` times (20·4^levels triangles), vertices on the unit
/// sphere, each moved radially by `bump(vertex)` (0: none).
pub(crate) fn icosphere(levels: u32, bump: impl Fn(Vec3) -> f32) -> TriangleMesh {
    let mut mesh = super::icosphere::icosphere(levels, None);
    for p in &mut mesh.positions {
        *p *= 1.0 + bump(*p);
    }
    // Flat triangles: the tests compare geometric normals.
    mesh.normals = None;
    mesh
}

/// The cube [−1, 1]³ as 12 triangles, normals outward.
pub(crate) fn cube() -> TriangleMesh {
    let positions = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            )
        })
        .collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let triangles = quads.iter().flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]]).collect();
    TriangleMesh { positions, normals: None, uvs: None, triangles }
}

#[test]
fn meshes_are_closed_and_outward() {
    for mesh in [icosphere(2, |_| 0.0), cube()] {
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &mesh.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            assert!((b - a).cross(c - a).dot(a + b + c) > 0.0, "outward");
        }
        for (&(a, b), &n) in &edges {
            assert_eq!(n, 1);
            assert_eq!(edges.get(&(b, a)), Some(&1), "each directed edge has its twin");
        }
    }
}
