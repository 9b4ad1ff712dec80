//! A test and benchmark mesh: the icosahedron subdivided `n` times onto the unit sphere
//! (20·4ⁿ triangles, 10·4ⁿ + 2 vertices), closed and wound outward, optionally displaced
//! along the radius by a smooth deterministic noise — a lumpy, star-shaped blob.

use std::collections::HashMap;

use glam::Vec3;

use super::mesh::{TriangleMesh, area_weighted_normals};

/// The most subdivisions [`icosphere`] accepts (20·4¹⁰ ≈ 21 M triangles).
pub const MAX_SUBDIVISIONS: u32 = 10;

/// Radial displacement of an [`icosphere`]: the vertex at unit direction p moves to
/// p · (1 + amplitude · noise(frequency · p)), the noise smooth, in [−1, 1] and a function of
/// `seed`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Displacement {
    /// Relative radial amplitude, in [0, 1) so the surface stays star-shaped around the
    /// origin (and so closed, non-self-intersecting and outward).
    pub amplitude: f32,
    /// Spatial frequency of the noise's lowest octave, in radians per unit length.
    pub frequency: f32,
    /// Chooses the noise.
    pub seed: u64,
}

/// The icosahedron subdivided `subdivisions` times (each triangle into four, midpoints pushed
/// onto the unit sphere), with per-vertex normals (the sphere's, or area-weighted when
/// displaced). Builds in O(triangles): each edge's midpoint is made once and looked up by the
/// edge's two vertices.
///
/// # Panics
///
/// If `subdivisions` exceeds [`MAX_SUBDIVISIONS`], or the displacement's amplitude is not in
/// [0, 1) or its frequency is not finite.
pub fn icosphere(subdivisions: u32, displacement: Option<Displacement>) -> TriangleMesh {
    assert!(subdivisions <= MAX_SUBDIVISIONS, "at most {MAX_SUBDIVISIONS} subdivisions, not {subdivisions}");
    let (mut positions, mut triangles) = icosahedron();
    let final_vertices = 10 * 4usize.pow(subdivisions) + 2;
    positions.reserve_exact(final_vertices - positions.len());
    for _ in 0..subdivisions {
        let mut midpoint: HashMap<u64, u32> = HashMap::with_capacity(triangles.len() * 3 / 2);
        let mut split = |a: u32, b: u32, positions: &mut Vec<Vec3>| -> u32 {
            let key = (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
            *midpoint.entry(key).or_insert_with(|| {
                let m = (positions[a as usize] + positions[b as usize]).normalize();
                positions.push(m);
                (positions.len() - 1) as u32
            })
        };
        let mut finer = Vec::with_capacity(triangles.len() * 4);
        for &[a, b, c] in &triangles {
            let ab = split(a, b, &mut positions);
            let bc = split(b, c, &mut positions);
            let ca = split(c, a, &mut positions);
            // Same winding as the parent.
            finer.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = finer;
    }
    debug_assert_eq!(positions.len(), final_vertices);

    let normals = match displacement {
        None => positions.clone(),
        Some(d) => {
            assert!(
                (0.0..1.0).contains(&d.amplitude),
                "displacement amplitude {} is not in [0, 1)",
                d.amplitude
            );
            assert!(d.frequency.is_finite(), "displacement frequency {} is not finite", d.frequency);
            let noise = Noise::new(d.seed);
            for p in &mut positions {
                *p *= 1.0 + d.amplitude * noise.at(d.frequency * *p);
            }
            area_weighted_normals(&positions, &triangles)
        }
    };
    TriangleMesh { positions, normals: Some(normals), uvs: None, triangles }
}

/// The regular icosahedron on the unit sphere, faces counter-clockwise seen from outside.
fn icosahedron() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let positions = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .map(|(x, y, z)| Vec3::new(x, y, z).normalize());
    let triangles = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    (positions.to_vec(), triangles)
}

/// A sum of four plane waves along seeded directions with seeded phases, relative frequencies
/// f = 1, 1.9, 3.7, 7.1 and weights 1/f, scaled into [−1, 1]: smooth (C∞) and cheap.
struct Noise {
    waves: [(Vec3, f32, f32, f32); 4],
}

impl Noise {
    fn new(seed: u64) -> Self {
        let mut state = seed;
        let mut next = || {
            // splitmix64, to [0, 1)
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
        };
        let octaves = [1.0f32, 1.9, 3.7, 7.1];
        let waves = octaves.map(|f| {
            // A uniform direction on the sphere, and a phase.
            let z = 2.0 * next() - 1.0;
            let phi = std::f32::consts::TAU * next();
            let r = (1.0 - z * z).max(0.0).sqrt();
            let direction = Vec3::new(r * phi.cos(), r * phi.sin(), z);
            (direction, f, 1.0 / f, std::f32::consts::TAU * next())
        });
        Noise { waves }
    }

    fn at(&self, p: Vec3) -> f32 {
        let total: f32 = self.waves.iter().map(|w| w.2).sum();
        self.waves.iter().map(|&(d, f, weight, phase)| weight * (f * d.dot(p) + phase).sin()).sum::<f32>()
            / total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_closed_and_outward() {
        for n in 0..=4 {
            let mesh = icosphere(n, None);
            assert_eq!(mesh.triangles.len(), 20 * 4usize.pow(n));
            assert_eq!(mesh.positions.len(), 10 * 4usize.pow(n) + 2);
            let edges = mesh.edge_counts();
            assert!(edges.is_closed(), "level {n}: {edges:?}");
            for &[a, b, c] in &mesh.triangles {
                let [p0, p1, p2] = [a, b, c].map(|i| mesh.positions[i as usize]);
                assert!((p1 - p0).cross(p2 - p0).dot(p0 + p1 + p2) > 0.0, "level {n}: a face looks inward");
            }
        }
    }

    #[test]
    fn volume_approaches_the_ball() {
        let ball = 4.0 * std::f64::consts::PI / 3.0;
        let mut previous = 0.0;
        for n in 0..=5 {
            let v = icosphere(n, None).signed_volume();
            assert!(v > previous && v < ball, "level {n}: volume {v}");
            previous = v;
        }
        assert!((previous - ball).abs() / ball < 2e-3, "level 5: {previous} vs {ball}");
    }

    #[test]
    fn a_valid_mesh_and_deterministic_displacement() {
        let d = Displacement { amplitude: 0.3, frequency: 3.0, seed: 7 };
        let mesh = icosphere(3, Some(d));
        assert!(mesh == icosphere(3, Some(d)), "same seed, same mesh");
        assert!(mesh != icosphere(3, Some(Displacement { seed: 8, ..d })));
        let (checked, report) = TriangleMesh::new(
            mesh.positions.clone(),
            mesh.normals.clone(),
            mesh.uvs.clone(),
            mesh.triangles.clone(),
        )
        .unwrap();
        assert!(checked.positions == mesh.positions && checked.triangles == mesh.triangles);
        let normals = checked.normals.iter().flatten().zip(mesh.normals.iter().flatten());
        assert!(normals.into_iter().all(|(a, b)| (*a - *b).length() < 1e-6));
        assert!(report.is_closed() && report.degenerate_skipped == 0 && report.normals_repaired == 0);
        assert!(mesh.signed_volume() > 0.0);
        let radii: Vec<f32> = mesh.positions.iter().map(|p| p.length()).collect();
        let (lo, hi) = radii.iter().fold((f32::MAX, 0f32), |(lo, hi), &r| (lo.min(r), hi.max(r)));
        assert!(lo >= 0.7 - 1e-5 && hi <= 1.3 + 1e-5 && hi - lo > 0.2, "radii {lo}..{hi}");
    }

    #[test]
    #[cfg_attr(debug_assertions, ignore = "1.3 M triangles: a release-build test")]
    fn a_million_triangles_in_well_under_two_seconds() {
        let start = std::time::Instant::now();
        let mesh = icosphere(8, None);
        let seconds = start.elapsed().as_secs_f64();
        assert_eq!(mesh.triangles.len(), 1_310_720);
        assert!(seconds < 2.0, "icosphere(8) took {seconds:.2} s");
        assert!(mesh.is_closed());
    }
}
