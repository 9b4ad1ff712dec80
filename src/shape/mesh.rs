//! Triangle meshes in their own object space: validation ([`TriangleMesh::new`]), what was
//! repaired or skipped ([`MeshReport`]), closedness ([`TriangleMesh::edge_counts`]), the errors
//! of the mesh readers ([`MeshError`]), the reader that picks the format by extension
//! ([`read_mesh`]) and a binary PLY writer ([`write_ply_binary`]).
//!
//! What validation decides, once, for every reader:
//!
//! | input | outcome |
//! | --- | --- |
//! | a NaN or infinite position or uv | error naming the vertex |
//! | an index ≥ the vertex count | error naming the face, the index and the vertex count |
//! | a repeated index, or e1 × e2 that cannot be normalized in f32 (zero area, or so tiny or huge that its length under- or overflows) | triangle skipped, counted in [`MeshReport::degenerate_skipped`] |
//! | no triangle left | error |
//! | a NaN, infinite or zero shading normal | replaced by the area-weighted geometric normal of the vertex's triangles, counted in [`MeshReport::normals_repaired`] |
//! | normals or uvs not one per vertex | error |
//! | more than [`MAX_VERTICES`] vertices or [`MAX_TRIANGLES`] triangles | error |
//!
//! Shading normals are stored normalized (to within a few ulps: unit ones are kept as they are). Closedness is judged on positions, not indices:
//! vertices at bit-identical positions are one vertex for [`TriangleMesh::edge_counts`], so a
//! cube with split normals (24 vertices) is as closed as one with 8.

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use thiserror::Error;

/// The most vertices a mesh may have (2²⁸: 3 GiB of positions). A file claiming more is
/// rejected before anything is allocated for it.
pub const MAX_VERTICES: usize = 1 << 28;

/// The most triangles a mesh may have (2²⁸: 3 GiB of indices).
pub const MAX_TRIANGLES: usize = 1 << 28;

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

/// What [`TriangleMesh::new`] skipped or repaired, and how the surface is connected.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MeshReport {
    /// Triangles (or, from a PLY file, faces of fewer than three corners) left out: a
    /// repeated index, or a geometric normal that cannot be computed in f32.
    pub degenerate_skipped: usize,
    /// Undirected edges used by exactly one triangle ([`EdgeCounts::open`]).
    pub open_edges: usize,
    /// Undirected edges used by three or more triangles ([`EdgeCounts::non_manifold`]).
    pub non_manifold_edges: usize,
    /// Edges shared by two triangles that run it the same way ([`EdgeCounts::misoriented`]).
    pub misoriented_edges: usize,
    /// Shading normals that were NaN, infinite or zero, replaced by geometric ones.
    pub normals_repaired: usize,
}

impl MeshReport {
    /// Every edge shared by exactly two triangles running it in opposite directions: the mesh
    /// bounds a volume, consistently oriented.
    pub fn is_closed(&self) -> bool {
        self.open_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }
}

/// How the undirected edges of a mesh are shared, vertices welded by position.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EdgeCounts {
    /// Edges used by exactly one triangle: a hole or a border.
    pub open: usize,
    /// Edges used by three or more triangles.
    pub non_manifold: usize,
    /// Edges used by exactly two triangles in the same direction: the two are wound
    /// inconsistently (one of them faces the other way).
    pub misoriented: usize,
}

impl EdgeCounts {
    /// No open, non-manifold or misoriented edge.
    pub fn is_closed(&self) -> bool {
        *self == Self::default()
    }
}

/// A mesh that could not be read or is not a valid triangle mesh. Every message names the file
/// (or says the mesh was built in memory) and what is wrong where.
#[derive(Debug, Error)]
pub enum MeshError {
    /// The file could not be opened or read (missing, unreadable); the OS error is the source.
    #[error("cannot read mesh file {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The extension names no format Kiri reads.
    #[error("mesh file {}: unknown extension (supported: .obj, .ply)", path.display())]
    UnknownExtension {
        /// The file.
        path: PathBuf,
    },
    /// The file is not valid OBJ or PLY, or is cut short; the line is given where known.
    #[error("mesh file {}{}: {message}", path.display(), line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The 1-based line (of a text file, or of a binary file's header), where known.
        line: Option<usize>,
        /// What the parser found wrong.
        message: String,
    },
    /// More vertices or triangles than Kiri accepts, or than the file can hold: refused before
    /// allocating.
    #[error("{}: {count} {what}: {limit}", origin(path))]
    TooLarge {
        /// The file, or `None` for a mesh built in memory.
        path: Option<PathBuf>,
        /// What is counted ("vertices", "triangles", "faces").
        what: &'static str,
        /// How many were claimed.
        count: u64,
        /// The bound that was exceeded, in words.
        limit: String,
    },
    /// A vertex attribute is NaN or infinite.
    #[error("{}: vertex {vertex} has a non-finite {attribute} {value:?}", origin(path))]
    NonFinite {
        /// The file, or `None` for a mesh built in memory.
        path: Option<PathBuf>,
        /// "position" or "uv".
        attribute: &'static str,
        /// The 0-based vertex number.
        vertex: usize,
        /// Its value (a uv's third component is 0).
        value: [f32; 3],
    },
    /// A face refers to a vertex that does not exist.
    #[error(
        "{}: face {face} refers to vertex {index}, but there are {vertices} vertices (numbered from 0)",
        origin(path)
    )]
    IndexOutOfRange {
        /// The file, or `None` for a mesh built in memory.
        path: Option<PathBuf>,
        /// The 0-based face (a PLY face before triangulation; a triangle otherwise).
        face: usize,
        /// The offending index, 0-based.
        index: i64,
        /// How many vertices there are.
        vertices: usize,
    },
    /// Normals or uvs are given, but not one per vertex.
    #[error(
        "{}: {count} {attribute} for {vertices} vertices (there must be one per vertex or none)",
        origin(path)
    )]
    CountMismatch {
        /// The file, or `None` for a mesh built in memory.
        path: Option<PathBuf>,
        /// "normals" or "uvs".
        attribute: &'static str,
        /// How many were given.
        count: usize,
        /// How many vertices there are.
        vertices: usize,
    },
    /// Not one triangle remains once degenerate ones are skipped.
    #[error("{}: no valid triangle ({faces} faces, {degenerate} of them degenerate)", origin(path))]
    NoTriangles {
        /// The file, or `None` for a mesh built in memory.
        path: Option<PathBuf>,
        /// Faces (or triangles) in the input.
        faces: usize,
        /// Of which degenerate.
        degenerate: usize,
    },
}

fn origin(path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!("mesh file {}", p.display()),
        None => "mesh (built in memory)".to_owned(),
    }
}

impl MeshError {
    /// The same error, attributed to the file `path` (readers validate through
    /// [`TriangleMesh::new`], which knows no file).
    pub fn in_file(mut self, file: &Path) -> Self {
        match &mut self {
            MeshError::TooLarge { path, .. }
            | MeshError::NonFinite { path, .. }
            | MeshError::IndexOutOfRange { path, .. }
            | MeshError::CountMismatch { path, .. }
            | MeshError::NoTriangles { path, .. } => *path = Some(file.to_owned()),
            MeshError::Read { .. } | MeshError::UnknownExtension { .. } | MeshError::Parse { .. } => {}
        }
        self
    }
}

impl TriangleMesh {
    /// Validates a mesh (see the [module](self) doc for what is rejected, skipped and
    /// repaired) and reports how its edges are shared.
    pub fn new(
        positions: Vec<Vec3>,
        normals: Option<Vec<Vec3>>,
        uvs: Option<Vec<Vec2>>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<(TriangleMesh, MeshReport), MeshError> {
        // Sizes and counts
        let n = positions.len();
        if n > MAX_VERTICES {
            return Err(too_large("vertices", n as u64, MAX_VERTICES));
        }
        if triangles.len() > MAX_TRIANGLES {
            return Err(too_large("triangles", triangles.len() as u64, MAX_TRIANGLES));
        }
        for (attribute, count) in
            [("normals", normals.as_ref().map(Vec::len)), ("uvs", uvs.as_ref().map(Vec::len))]
        {
            if let Some(count) = count.filter(|&c| c != n) {
                return Err(MeshError::CountMismatch { path: None, attribute, count, vertices: n });
            }
        }

        // Finite attributes
        if let Some(vertex) = positions.iter().position(|p| !p.is_finite()) {
            let value = positions[vertex].to_array();
            return Err(MeshError::NonFinite { path: None, attribute: "position", vertex, value });
        }
        if let Some(vertex) = uvs.as_ref().and_then(|uv| uv.iter().position(|t| !t.is_finite())) {
            let t = uvs.as_ref().expect("checked")[vertex];
            return Err(MeshError::NonFinite { path: None, attribute: "uv", vertex, value: [t.x, t.y, 0.0] });
        }

        // Indices in range; degenerate triangles out
        let faces = triangles.len();
        let mut kept = triangles;
        let mut out_of_range = None;
        let mut face = 0;
        kept.retain(|tri| {
            let this = face;
            face += 1;
            if out_of_range.is_some() {
                return false;
            }
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= n) {
                out_of_range = Some((this, index));
                return false;
            }
            geometric_normal(&positions, *tri).is_some()
        });
        if let Some((face, index)) = out_of_range {
            return Err(MeshError::IndexOutOfRange { path: None, face, index: index.into(), vertices: n });
        }
        let degenerate_skipped = faces - kept.len();
        if kept.is_empty() {
            return Err(MeshError::NoTriangles { path: None, faces, degenerate: degenerate_skipped });
        }

        // Shading normals: normalized, bad ones replaced by geometric ones
        let mut normals_repaired = 0;
        let normals = normals.map(|mut normals| {
            let mut bad = Vec::new();
            for (i, nrm) in normals.iter_mut().enumerate() {
                // Unit to within a few ulps stays as it is, so that normalized meshes round-trip
                // bit for bit.
                if (nrm.length_squared() - 1.0).abs() <= 1e-6 {
                    continue;
                }
                match unit(*nrm) {
                    Some(unit) => *nrm = unit,
                    None => bad.push(i),
                }
            }
            if !bad.is_empty() {
                normals_repaired = bad.len();
                let geometric = area_weighted_normals(&positions, &kept);
                for i in bad {
                    normals[i] = geometric[i];
                }
            }
            normals
        });

        let mesh = TriangleMesh { positions, normals, uvs, triangles: kept };
        let edges = mesh.edge_counts();
        let report = MeshReport {
            degenerate_skipped,
            open_edges: edges.open,
            non_manifold_edges: edges.non_manifold,
            misoriented_edges: edges.misoriented,
            normals_repaired,
        };
        Ok((mesh, report))
    }

    /// How the mesh's undirected edges are shared, vertices at bit-identical positions (−0
    /// and +0 alike) taken as one. Sorting the 3·T directed edges makes it O(T log T). For
    /// meshes of at most [`MAX_VERTICES`] vertices (as [`TriangleMesh::new`] makes them).
    pub fn edge_counts(&self) -> EdgeCounts {
        assert!(self.positions.len() <= MAX_VERTICES, "edge ids are packed in 28 bits");
        let weld = self.welded_ids();
        // Each directed edge as one u64: low id (28 bits) << 29 | high id << 1 | direction.
        let mut edges: Vec<u64> = Vec::with_capacity(3 * self.triangles.len());
        for tri in &self.triangles {
            let ids = tri.map(|i| weld[i as usize]);
            for k in 0..3 {
                let (a, b) = (ids[k], ids[(k + 1) % 3]);
                let (lo, hi, forward) = if a < b { (a, b, 1) } else { (b, a, 0) };
                edges.push((u64::from(lo) << 29) | (u64::from(hi) << 1) | forward);
            }
        }
        edges.sort_unstable();
        let mut counts = EdgeCounts::default();
        for run in edges.chunk_by(|x, y| x >> 1 == y >> 1) {
            let forward = run.iter().filter(|&&e| e & 1 == 1).count();
            match run.len() {
                1 => counts.open += 1,
                2 if forward != 1 => counts.misoriented += 1,
                2 => {}
                _ => counts.non_manifold += 1,
            }
        }
        counts
    }

    /// Every edge shared by exactly two oppositely wound triangles ([`edge_counts`](Self::edge_counts)).
    pub fn is_closed(&self) -> bool {
        self.edge_counts().is_closed()
    }

    /// The signed volume enclosed, Σ p0 · (p1 × p2) / 6 over the triangles (in f64): positive
    /// for a closed mesh wound outward.
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize].as_dvec3());
                a.dot(b.cross(c))
            })
            .sum::<f64>()
            / 6.0
    }

    /// For each vertex, the id of the first vertex at the same position (by sorting, which
    /// is faster than hashing here).
    fn welded_ids(&self) -> Vec<u32> {
        // + 0.0 turns −0 into +0, so the two weld.
        let key = |p: Vec3| (p + Vec3::ZERO).to_array().map(f32::to_bits);
        let mut order: Vec<u32> = (0..self.positions.len() as u32).collect();
        order.sort_unstable_by_key(|&i| (key(self.positions[i as usize]), i));
        let mut weld = vec![0u32; self.positions.len()];
        for run in order.chunk_by(|&a, &b| key(self.positions[a as usize]) == key(self.positions[b as usize]))
        {
            for &i in run {
                weld[i as usize] = run[0];
            }
        }
        weld
    }
}

/// The unit geometric normal of a triangle, `None` if an index repeats or e1 × e2 cannot be
/// normalized plainly in f32 (so that code downstream may normalize it without care: the
/// normal of every triangle kept is finite).
fn geometric_normal(positions: &[Vec3], [a, b, c]: [u32; 3]) -> Option<Vec3> {
    if a == b || b == c || a == c {
        return None;
    }
    let [p0, p1, p2] = [a, b, c].map(|i| positions[i as usize]);
    (p1 - p0).cross(p2 - p0).try_normalize()
}

/// Area-weighted vertex normals (the sum of e1 × e2 of the triangles around each vertex),
/// normalized; +z for a vertex in no triangle or whose sum vanishes.
pub(crate) fn area_weighted_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut sum = vec![Vec3::ZERO; positions.len()];
    for &[a, b, c] in triangles {
        let [p0, p1, p2] = [a, b, c].map(|i| positions[i as usize]);
        let area_normal = (p1 - p0).cross(p2 - p0);
        for i in [a, b, c] {
            sum[i as usize] += area_normal;
        }
    }
    sum.into_iter().map(|s| unit(s).unwrap_or(Vec3::Z)).collect()
}

/// `v` normalized, also when its squared length under- or overflows f32 (a normal of 10⁻²⁰ or
/// 10²⁰): scaled by its largest component first. `None` if zero or not finite.
fn unit(v: Vec3) -> Option<Vec3> {
    let largest = v.abs().max_element();
    if !(largest > 0.0 && largest.is_finite()) {
        return None;
    }
    (v / largest).try_normalize()
}

/// Reads a mesh file, the format chosen by the extension (any case): `.obj`
/// ([`read_obj`](super::obj::read_obj)) or `.ply` ([`read_ply`](super::ply::read_ply)).
pub fn read_mesh(path: impl AsRef<Path>) -> Result<(TriangleMesh, MeshReport), MeshError> {
    let path = path.as_ref();
    match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("obj") => super::obj::read_obj(path),
        Some("ply") => super::ply::read_ply(path),
        _ => Err(MeshError::UnknownExtension { path: path.into() }),
    }
}

fn too_large(what: &'static str, count: u64, max: usize) -> MeshError {
    MeshError::TooLarge { path: None, what, count, limit: format!("more than the limit of {max}") }
}

/// Writes `mesh` as a binary little-endian PLY file: float x, y, z, then nx, ny, nz and u, v
/// when the mesh has them; faces as `list uchar uint vertex_indices`.
pub fn write_ply_binary(mesh: &TriangleMesh, path: impl AsRef<Path>) -> std::io::Result<()> {
    let file = std::fs::File::create(path)?;
    let mut out = std::io::BufWriter::new(file);
    let mut header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment written by Kiri\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n",
        mesh.positions.len()
    );
    if mesh.normals.is_some() {
        header.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    if mesh.uvs.is_some() {
        header.push_str("property float u\nproperty float v\n");
    }
    header.push_str(&format!(
        "element face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        mesh.triangles.len()
    ));
    out.write_all(header.as_bytes())?;
    let mut record = Vec::with_capacity(32);
    for (i, p) in mesh.positions.iter().enumerate() {
        record.clear();
        let mut floats = p.to_array().to_vec();
        if let Some(n) = &mesh.normals {
            floats.extend(n[i].to_array());
        }
        if let Some(uv) = &mesh.uvs {
            floats.extend(uv[i].to_array());
        }
        for f in floats {
            record.extend_from_slice(&f.to_le_bytes());
        }
        out.write_all(&record)?;
    }
    for tri in &mesh.triangles {
        let mut record = [0u8; 13];
        record[0] = 3;
        for (k, i) in tri.iter().enumerate() {
            record[1 + 4 * k..5 + 4 * k].copy_from_slice(&i.to_le_bytes());
        }
        out.write_all(&record)?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetrahedron() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        // Outward: each face counter-clockwise seen from outside.
        let t = vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        (p, t)
    }

    #[test]
    fn a_tetrahedron_is_closed_and_outward() {
        let (p, t) = tetrahedron();
        let (mesh, report) = TriangleMesh::new(p, None, None, t).unwrap();
        assert!(report.is_closed() && mesh.is_closed(), "{report:?}");
        assert!((mesh.signed_volume() - 1.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn open_flipped_and_non_manifold_edges_are_counted() {
        let (p, mut t) = tetrahedron();
        t.pop();
        let (_, open) = TriangleMesh::new(p.clone(), None, None, t.clone()).unwrap();
        assert_eq!((open.open_edges, open.non_manifold_edges, open.misoriented_edges), (3, 0, 0));
        t.push([1, 3, 2]); // the missing face, wound inward
        let (_, flipped) = TriangleMesh::new(p.clone(), None, None, t.clone()).unwrap();
        assert_eq!((flipped.open_edges, flipped.misoriented_edges), (0, 3));
        t.push([1, 2, 3]);
        let (_, fin) = TriangleMesh::new(p, None, None, t).unwrap();
        assert_eq!((fin.open_edges, fin.non_manifold_edges), (0, 3));
    }

    #[test]
    fn split_vertices_weld_by_position() {
        let (mut p, t) = tetrahedron();
        // Vertex 4 duplicates vertex 3 (and −0 = +0); the last face uses it.
        p.push(Vec3::new(-0.0, 0.0, 1.0));
        let t = vec![t[0], t[1], t[2], [1, 2, 4]];
        let (_, report) = TriangleMesh::new(p, None, None, t).unwrap();
        assert!(report.is_closed(), "{report:?}");
    }

    #[test]
    fn degenerate_triangles_are_skipped_and_counted() {
        let (mut p, mut t) = tetrahedron();
        p.push(Vec3::new(2.0, 0.0, 0.0)); // collinear with 0 and 1
        p.push(Vec3::splat(1e-30)); // e1 × e2 underflows against vertex 0 and a tiny neighbour
        p.push(Vec3::new(1e-30, 2e-30, 0.0));
        t.extend([[0, 1, 4], [0, 0, 1], [0, 5, 6], [2, 2, 2]]);
        let (mesh, report) = TriangleMesh::new(p, None, None, t).unwrap();
        assert_eq!(report.degenerate_skipped, 4);
        assert_eq!(mesh.triangles.len(), 4);
        assert!(report.is_closed());
    }

    #[test]
    fn bad_input_names_what_and_where() {
        let (p, t) = tetrahedron();
        let message = |r: Result<(TriangleMesh, MeshReport), MeshError>| r.unwrap_err().to_string();
        let mut nan = p.clone();
        nan[2].y = f32::NAN;
        assert!(
            message(TriangleMesh::new(nan, None, None, t.clone()))
                .contains("vertex 2 has a non-finite position")
        );
        let mut far = t.clone();
        far[3][1] = 4;
        assert!(
            message(TriangleMesh::new(p.clone(), None, None, far))
                .contains("face 3 refers to vertex 4, but there are 4 vertices")
        );
        let e = message(TriangleMesh::new(p.clone(), Some(vec![Vec3::Z; 3]), None, t.clone()));
        assert!(e.contains("3 normals for 4 vertices"), "{e}");
        let e = message(TriangleMesh::new(p.clone(), None, Some(vec![Vec2::ZERO; 5]), t.clone()));
        assert!(e.contains("5 uvs for 4 vertices"), "{e}");
        let mut uvs = vec![Vec2::ZERO; 4];
        uvs[1].x = f32::INFINITY;
        let e = message(TriangleMesh::new(p.clone(), None, Some(uvs), t.clone()));
        assert!(e.contains("vertex 1 has a non-finite uv"), "{e}");
        let e = message(TriangleMesh::new(p.clone(), None, None, vec![[0, 1, 1]]));
        assert!(
            e.contains("no valid triangle (1 faces, 1 of them degenerate)") && e.contains("in memory"),
            "{e}"
        );
        let e = MeshError::NoTriangles { path: None, faces: 0, degenerate: 0 }.in_file(Path::new("/a/b.ply"));
        assert!(e.to_string().starts_with("mesh file /a/b.ply: "), "{e}");
    }

    #[test]
    fn bad_shading_normals_are_replaced_by_geometric_ones() {
        let (p, t) = tetrahedron();
        let mut n = vec![Vec3::new(0.0, 0.0, 2.0); 4];
        n[0] = Vec3::ZERO;
        n[1] = Vec3::NAN;
        let (mesh, report) = TriangleMesh::new(p, Some(n), None, t).unwrap();
        assert_eq!(report.normals_repaired, 2);
        let n = mesh.normals.unwrap();
        assert_eq!(n[3], Vec3::Z, "good normals are normalized");
        // Vertex 0 sits at the corner: its three faces' normals are −x, −y, −z, equal areas.
        assert!((n[0] - Vec3::splat(-1.0).normalize()).length() < 1e-6, "{}", n[0]);
        assert!(n[1].is_normalized() && n[1].x > 0.0);
    }

    #[test]
    fn tiny_and_huge_shading_normals_are_normalized_exactly() {
        let (p, t) = tetrahedron();
        let n = vec![Vec3::new(0.0, -1e-21, 0.0), Vec3::new(3e-44, 0.0, 4e-44), Vec3::splat(1e30), Vec3::Z];
        let (mesh, report) = TriangleMesh::new(p, Some(n), None, t).unwrap();
        assert_eq!(report.normals_repaired, 0);
        let n = mesh.normals.unwrap();
        assert!(n.iter().all(|n| (n.length() - 1.0).abs() < 1e-6), "{n:?}");
        assert_eq!(n[0], -Vec3::Y);
    }

    #[test]
    fn binary_ply_is_written_as_documented() {
        let (p, t) = tetrahedron();
        let (mesh, _) = TriangleMesh::new(p, Some(vec![Vec3::Z; 4]), Some(vec![Vec2::ONE; 4]), t).unwrap();
        let path = std::env::temp_dir().join(format!("kiri-mesh-{}-w.ply", std::process::id()));
        write_ply_binary(&mesh, &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let header_end = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        assert_eq!(bytes.len() - header_end, 4 * 8 * 4 + 4 * 13);
        assert!(String::from_utf8_lossy(&bytes[..header_end]).contains("element face 4\n"));
    }
}

/// The readers on files written by reference implementations (`tools/make_mesh_fixtures.py`:
/// plyfile, trimesh, Mitsuba 3, and OBJ text), and on bad files made from them.
#[cfg(test)]
mod fixture_tests {
    use std::collections::BTreeMap;

    use super::*;

    #[derive(serde::Deserialize)]
    struct Expected {
        mesh: Vec<Group>,
    }

    /// Files holding one mesh, and what the reference readers read from them.
    #[derive(serde::Deserialize)]
    struct Group {
        name: String,
        files: Vec<String>,
        vertices: usize,
        triangles: usize,
        normals: bool,
        uvs: bool,
        closed: bool,
        volume: f64,
        mitsuba_faces: BTreeMap<String, usize>,
        vertex: Vec<VertexSample>,
        triangle: Vec<TriangleSample>,
    }

    #[derive(serde::Deserialize)]
    struct VertexSample {
        index: usize,
        position: [f32; 3],
        normal: Option<[f32; 3]>,
        uv: Option<[f32; 2]>,
    }

    #[derive(serde::Deserialize)]
    struct TriangleSample {
        index: usize,
        indices: [u32; 3],
    }

    fn fixtures() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes")
    }

    fn fixture(name: &str) -> Vec<u8> {
        let path = fixtures().join(name);
        std::fs::read(&path).unwrap_or_else(|e| panic!("fixture {} is missing: {e}", path.display()))
    }

    fn expected() -> Expected {
        let text = String::from_utf8(fixture("expected.toml")).unwrap();
        toml::from_str(&text).expect("expected.toml as make_mesh_fixtures.py writes it")
    }

    fn scratch(name: &str, bytes: &[u8]) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("kiri-mesh-fixtures-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    /// `bytes` with the first `from` replaced by `to` (which must occur).
    fn replace(bytes: &[u8], from: &str, to: &str) -> Vec<u8> {
        let at = bytes
            .windows(from.len())
            .position(|w| w == from.as_bytes())
            .unwrap_or_else(|| panic!("no '{from}'"));
        [&bytes[..at], to.as_bytes(), &bytes[at + from.len()..]].concat()
    }

    fn header_end(bytes: &[u8]) -> usize {
        bytes.windows(11).position(|w| w == b"end_header\n").expect("a PLY header") + 11
    }

    #[test]
    fn every_format_reads_the_same_mesh_as_the_references_wrote_it() {
        let expected = expected();
        let mut listed = 0;
        for group in &expected.mesh {
            let mut first: Option<(String, TriangleMesh)> = None;
            for file in &group.files {
                listed += 1;
                let what = format!("{} ({file})", group.name);
                let (mesh, report) =
                    read_mesh(fixtures().join(file)).unwrap_or_else(|e| panic!("{what}: {e}"));
                assert_eq!(report.degenerate_skipped, 0, "{what}");
                assert_eq!(
                    (mesh.positions.len(), mesh.triangles.len()),
                    (group.vertices, group.triangles),
                    "{what}"
                );
                assert_eq!(
                    (mesh.normals.is_some(), mesh.uvs.is_some()),
                    (group.normals, group.uvs),
                    "{what}"
                );
                for v in &group.vertex {
                    assert_eq!(mesh.positions[v.index].to_array(), v.position, "{what}: vertex {}", v.index);
                    let normal = mesh.normals.as_ref().map(|n| n[v.index].to_array());
                    assert_eq!(normal, v.normal, "{what}: normal {}", v.index);
                    assert_eq!(
                        mesh.uvs.as_ref().map(|t| t[v.index].to_array()),
                        v.uv,
                        "{what}: uv {}",
                        v.index
                    );
                }
                for t in &group.triangle {
                    assert_eq!(mesh.triangles[t.index], t.indices, "{what}: triangle {}", t.index);
                }
                assert_eq!(report.is_closed(), group.closed, "{what}: {report:?}");
                let volume = mesh.signed_volume();
                assert!(
                    (volume - group.volume).abs() <= 1e-5 * group.volume.abs(),
                    "{what}: volume {volume}"
                );
                if let Some(&faces) = group.mitsuba_faces.get(file) {
                    assert_eq!(mesh.triangles.len(), faces, "{what}: Mitsuba 3 reads {faces} triangles");
                }
                match &first {
                    None => first = Some((file.clone(), mesh)),
                    Some((name, reference)) => {
                        assert!(mesh == *reference, "{what} differs from {name}");
                    }
                }
            }
        }
        let on_disk = std::fs::read_dir(fixtures())
            .unwrap()
            .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "obj" || x == "ply"))
            .count();
        assert_eq!(listed, on_disk, "every mesh fixture belongs to a group of expected.toml");
        assert!(expected.mesh.iter().any(|g| g.mitsuba_faces.len() >= 2), "Mitsuba 3 read some fixtures");
    }

    /// Every error variant, from a real bad file; each message names the file.
    #[test]
    fn bad_files_name_the_file_and_the_problem() {
        let cube_le = fixture("cube_le.ply");
        let cube_be = fixture("cube_be.ply");
        let cube_obj = fixture("cube.obj");
        let dodeca = fixture("dodecahedron_ascii.ply");
        let body = header_end(&cube_le);
        let mut nan_vertex = cube_le.clone();
        nan_vertex[body + 32 * 3..body + 32 * 3 + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        // Vertex 1 of the dodecahedron's first face line (the first line after 20 vertices).
        let dodeca_text = String::from_utf8(dodeca.clone()).unwrap();
        let first_face = dodeca_text.lines().skip_while(|l| *l != "end_header").nth(21).unwrap().to_owned();
        let mut corners: Vec<&str> = first_face.split_whitespace().collect();
        corners[2] = "20";
        let far_face = dodeca_text.replacen(&first_face, &corners.join(" "), 1);
        let cases: Vec<(&str, Vec<u8>, &str)> = vec![
            ("nan.ply", nan_vertex, "vertex 3 has a non-finite position [NaN, -0.5, 0.0]"),
            ("nan.obj", replace(&cube_obj, "v -1 -0.5 0", "v nan -0.5 0"), "has a non-finite position [NaN"),
            ("far.ply", far_face.into_bytes(), "face 0 refers to vertex 20, but there are 20 vertices"),
            ("far.obj", replace(&cube_obj, "f 5/1/1", "f 99/1/1"), "face vertex index out of bounds"),
            ("cut.ply", cube_be[..cube_be.len() - 7].to_vec(), "ends after 5 of the 6 faces"),
            (
                "cut_vertices.ply",
                cube_le[..body + 100].to_vec(),
                "24 vertices: the header's counts need at least 768 bytes",
            ),
            (
                "lying.ply",
                replace(&cube_le, "element face 6", "element face 4000000000"),
                "4000000000 faces: more than the limit",
            ),
            (
                "lying_more.ply",
                replace(&cube_le, "element vertex 24", "element vertex 2400"),
                "2400 vertices: the header's counts need",
            ),
            (
                "lying_faces.ply",
                replace(&cube_le, "element face 6", "element face 7"),
                "ends after 6 of the 7 faces",
            ),
            (
                "lying_less.ply",
                replace(&dodeca, "element vertex 20", "element vertex 19"),
                "face 10 refers to vertex 19, but there are 19 vertices",
            ),
            ("notply.ply", replace(&cube_le, "ply", "plx"), "line 1: bad PLY header"),
            ("syntax.obj", replace(&cube_obj, "vn -1 0 0", "vn -1 0 zero"), "line 20: normal parse error"),
            ("cube.stl", cube_obj.clone(), "unknown extension (supported: .obj, .ply)"),
            (
                "mixed.obj",
                b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\no a\nf 1//1 2//1 3//1\no b\nf 1 3 2\n".to_vec(),
                "3 normals for 6 vertices",
            ),
            (
                "flat.ply",
                replace(&replace(&dodeca, "\n5 ", "\n2 "), "element face 12", "element face 1"),
                "no valid triangle (1 faces, 1 of them degenerate)",
            ),
        ];
        for (name, bytes, needle) in cases {
            let path = scratch(name, &bytes);
            let Err(e) = read_mesh(&path) else { panic!("{name} was read as valid") };
            let message = e.to_string();
            assert!(message.contains(needle), "{name}: expected '{needle}' in '{message}'");
            assert!(
                message.contains(&path.display().to_string()),
                "{name}: the message names the file: {message}"
            );
        }
        let missing = fixtures().join("no-such-mesh.ply");
        match read_mesh(&missing) {
            Err(MeshError::Read { path, source }) => {
                assert_eq!(path, missing);
                assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
            }
            other => panic!("a missing file: {other:?}"),
        }
        let e = read_mesh(&missing).unwrap_err().to_string();
        assert!(e.starts_with("cannot read mesh file ") && e.contains("no-such-mesh.ply"), "{e}");
    }

    #[test]
    fn degenerate_faces_are_counted_and_skipped() {
        let cube_obj = String::from_utf8(fixture("cube.obj")).unwrap();
        // A repeated corner, and a face through two box corners and the midpoint of their edge.
        let extra = format!("{cube_obj}v 0.5 -0.5 0\nf 1/1/1 1/1/1 2/1/1\nf 1/1/1 9/1/1 2/1/1\n");
        let (mesh, report) = read_mesh(scratch("degenerate.obj", extra.as_bytes())).unwrap();
        assert_eq!((report.degenerate_skipped, mesh.triangles.len()), (2, 12));
        assert!(report.is_closed(), "{report:?}");
        let dodeca = fixture("dodecahedron_ascii.ply");
        let text = String::from_utf8(dodeca).unwrap().replace("element face 12", "element face 14");
        let (mesh, report) =
            read_mesh(scratch("degenerate.ply", format!("{text}2 0 1\n3 4 4 5\n").as_bytes())).unwrap();
        assert_eq!((report.degenerate_skipped, mesh.triangles.len()), (2, 36));
    }
}
