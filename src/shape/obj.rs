//! Wavefront OBJ meshes, read with `tobj`: every object and group merged into one mesh,
//! polygons fan-triangulated, positions with normals and uvs when every face corner has them
//! (one index per vertex: a corner's position, uv and normal become one vertex). Points,
//! lines and materials are ignored; `mtllib` files are not opened.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use glam::{Vec2, Vec3};
use tobj::LoadError;

use super::mesh::{MAX_VERTICES, MeshError, MeshReport, TriangleMesh};

/// Reads an OBJ file into one validated mesh (see [`TriangleMesh::new`]).
pub fn read_obj(path: impl AsRef<Path>) -> Result<(TriangleMesh, MeshReport), MeshError> {
    let path = path.as_ref();
    let file = std::fs::File::open(path).map_err(|source| MeshError::Read { path: path.into(), source })?;
    let mut reader = LineCounter { inner: BufReader::new(file), newlines: 0, ended_without_newline: false };
    let options =
        tobj::LoadOptions { single_index: true, triangulate: true, ignore_points: true, ignore_lines: true };
    let parse = |line: Option<usize>, message: String| MeshError::Parse { path: path.into(), line, message };
    // tobj has had arithmetic-overflow panics on absurd indices (in debug builds); a corrupt
    // file must be an error, not a crash.
    let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut reader, &options, |_| Err(LoadError::OpenFileFailed))
    }))
    .map_err(|_| parse(None, "the OBJ parser panicked (corrupt file?)".into()))?;
    let line = reader.line();
    let models = match loaded {
        Ok((models, _materials)) => models,
        Err(e) => return Err(load_error(e, line, path)),
    };

    // Merge the models
    let vertices: usize = models.iter().map(|m| m.mesh.positions.len() / 3).sum();
    if vertices > MAX_VERTICES {
        return Err(MeshError::TooLarge {
            path: Some(path.into()),
            what: "vertices",
            count: vertices as u64,
            limit: format!("more than the limit of {MAX_VERTICES}"),
        });
    }
    let with_normals: usize = models.iter().map(|m| m.mesh.normals.len() / 3).sum();
    let with_uvs: usize = models.iter().map(|m| m.mesh.texcoords.len() / 2).sum();
    let mut positions = Vec::with_capacity(vertices);
    let mut normals = Vec::with_capacity(if with_normals == vertices { vertices } else { 0 });
    let mut uvs = Vec::with_capacity(if with_uvs == vertices { vertices } else { 0 });
    let mut triangles = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let offset = positions.len() as u32;
        // Per model, tobj's arrays line up only if every corner has the attribute.
        if m.normals.len() != m.positions.len() && !m.normals.is_empty() {
            return Err(mismatch(path, "normals", m.normals.len() / 3, m.positions.len() / 3, &model.name));
        }
        if m.texcoords.len() / 2 != m.positions.len() / 3 && !m.texcoords.is_empty() {
            return Err(mismatch(path, "uvs", m.texcoords.len() / 2, m.positions.len() / 3, &model.name));
        }
        positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        normals.extend(m.normals.chunks_exact(3).map(|n| Vec3::new(n[0], n[1], n[2])));
        uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], t[1])));
        triangles.extend(m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]].map(|i| i + offset)));
    }
    // Some objects with normals (or uvs), others without: the merged mesh cannot have them.
    for (attribute, count) in [("normals", normals.len()), ("uvs", uvs.len())] {
        if count != 0 && count != positions.len() {
            return Err(MeshError::CountMismatch {
                path: Some(path.into()),
                attribute,
                count,
                vertices: positions.len(),
            });
        }
    }
    let normals = (!normals.is_empty()).then_some(normals);
    let uvs = (!uvs.is_empty()).then_some(uvs);
    TriangleMesh::new(positions, normals, uvs, triangles).map_err(|e| e.in_file(path))
}

fn mismatch(path: &Path, attribute: &'static str, count: usize, vertices: usize, object: &str) -> MeshError {
    MeshError::Parse {
        path: path.into(),
        line: None,
        message: format!(
            "object or group '{object}': {count} of its {vertices} face corners have {attribute} \
             (every corner needs one, or none)"
        ),
    }
}

/// tobj's error, with the line it stopped at where that is the culprit: syntax errors stop at
/// their own line, but index errors are found when an object ends (at the next `o`, `g` or
/// `usemtl` line, or the end of the file).
fn load_error(e: LoadError, line: usize, path: &Path) -> MeshError {
    let (line, message) = match e {
        LoadError::FaceVertexOutOfBounds
        | LoadError::FaceTexCoordOutOfBounds
        | LoadError::FaceNormalOutOfBounds
        | LoadError::FaceColorOutOfBounds
        | LoadError::InvalidPolygon => {
            (None, format!("{e} (in the object or group that ends at line {line})"))
        }
        LoadError::ReadError => (Some(line), format!("{e} (not UTF-8 text?)")),
        _ => (Some(line), e.to_string()),
    };
    MeshError::Parse { path: path.into(), line, message }
}

/// A `BufRead` that counts the newlines consumed, so that a parser that stops after a line
/// tells (by the count) which line it stopped at.
struct LineCounter<R> {
    inner: R,
    newlines: usize,
    ended_without_newline: bool,
}

impl<R: BufRead> LineCounter<R> {
    /// The 1-based number of the last line read.
    fn line(&self) -> usize {
        self.newlines + usize::from(self.ended_without_newline)
    }
}

impl<R: BufRead> Read for LineCounter<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.newlines += buf[..n].iter().filter(|&&b| b == b'\n').count();
        Ok(n)
    }
}

impl<R: BufRead> BufRead for LineCounter<R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        self.inner.fill_buf()
    }

    fn consume(&mut self, amt: usize) {
        if let Ok(buf) = self.inner.fill_buf() {
            let taken = &buf[..amt.min(buf.len())];
            self.newlines += taken.iter().filter(|&&b| b == b'\n').count();
            if let Some(&last) = taken.last() {
                self.ended_without_newline = last != b'\n';
            }
        }
        self.inner.consume(amt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("kiri-obj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

    #[test]
    fn a_quad_is_two_triangles() {
        let (mesh, report) = read_obj(write("quad.obj", &format!("{QUAD}f 1 2 3 4\n"))).unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!((mesh.normals, mesh.uvs), (None, None));
        assert_eq!(report.open_edges, 4);
    }

    #[test]
    fn syntax_errors_name_their_line() {
        let e = read_obj(write("bad.obj", &format!("{QUAD}# fine\nvn 0 0 x\nf 1 2 3\n"))).unwrap_err();
        let message = e.to_string();
        assert!(message.contains("bad.obj, line 6: normal parse error"), "{message}");
        let e = read_obj(write("bad2.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 q")).unwrap_err();
        assert!(e.to_string().contains("line 4: face parse error"), "{e}");
    }

    #[test]
    fn index_errors_name_the_object() {
        let e = read_obj(write("far.obj", &format!("{QUAD}f 1 2 9\ng next\nf 1 2 3\n"))).unwrap_err();
        assert!(e.to_string().contains("out of bounds (in the object or group that ends at line 6)"), "{e}");
        let e = read_obj(write("zero.obj", &format!("{QUAD}vt 0 0\nf 1/1 2/0 3/1\n"))).unwrap_err();
        assert!(e.to_string().contains("zero.obj"), "{e}");
    }

    #[test]
    fn corners_without_normals_beside_corners_with_them_are_an_error() {
        let e = read_obj(write("mixed.obj", &format!("{QUAD}vn 0 0 1\nf 1//1 2//1 3//1\nf 1 3 4\n")))
            .unwrap_err();
        assert!(e.to_string().contains("3 of its 6 face corners have normals"), "{e}");
    }
}
