//! Stanford PLY meshes (ASCII, binary little and big endian), read with `ply-rs-bw`.
//!
//! | element | properties read | notes |
//! | --- | --- | --- |
//! | `vertex` (required) | `x`, `y`, `z` (any scalar type) | |
//! | | `nx`, `ny`, `nz` | all three, or the normals are ignored |
//! | | `u`, `v` or `s`, `t` or `texture_u`, `texture_v` or `texture_s`, `texture_t` | the first pair present |
//! | `face` (required) | `vertex_indices` or `vertex_index`: a list of any integer type | polygons fan-triangulated (0, k, k+1) |
//!
//! Other elements and properties are read past and ignored. Before anything is allocated, the
//! header's counts are checked against [`MAX_VERTICES`], [`MAX_TRIANGLES`] and against what the
//! rest of the file can hold, so a header claiming four billion faces is an error, not an
//! allocation or a long loop.

use std::io::{BufRead, BufReader, Seek};
use std::path::Path;

use glam::{Vec2, Vec3};
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    BeginList, ElementDef, Encoding, Header, PropertyAccess, PropertyAccessResult, PropertyType, ScalarType,
};

use super::mesh::{MAX_TRIANGLES, MAX_VERTICES, MeshError, MeshReport, TriangleMesh};

/// The names texture coordinates go by, in the order they are looked for.
const UV_NAMES: [(&str, &str); 4] =
    [("u", "v"), ("s", "t"), ("texture_u", "texture_v"), ("texture_s", "texture_t")];

/// The names of the face's index list.
const INDEX_NAMES: [&str; 2] = ["vertex_indices", "vertex_index"];

/// Reads a PLY file into one validated mesh (see [`TriangleMesh::new`]); faces of fewer than
/// three corners count as degenerate.
pub fn read_ply(path: impl AsRef<Path>) -> Result<(TriangleMesh, MeshReport), MeshError> {
    let path = path.as_ref();
    let read_error = |source| MeshError::Read { path: path.into(), source };
    let file = std::fs::File::open(path).map_err(read_error)?;
    let file_len = file.metadata().map_err(read_error)?.len();
    let mut reader = Reader::new(BufReader::new(file));
    let parse = |line: Option<usize>, message: String| MeshError::Parse { path: path.into(), line, message };

    // Header
    let header = Parser::<Skip>::new()
        .read_header(&mut reader)
        .map_err(|e| parse(e.line(), format!("bad PLY header: {}", message_of(&e))))?;
    let header_lines = reader.line().saturating_sub(1);
    let payload_bytes = file_len.saturating_sub(reader.get_mut().stream_position().map_err(read_error)?);
    let layout = Layout::of(&header).map_err(|m| parse(None, m))?;
    check_counts(&header, payload_bytes).map_err(|e| e.in_file(path))?;

    // Payload, element by element in file order
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut short_faces = 0;
    let mut elements = ElementReader { header: &header, reader, line: header_lines, path };
    for (name, def) in &header.elements {
        if name == "vertex" {
            positions.reserve_exact(def.count);
            if layout.normals {
                normals.reserve_exact(def.count);
            }
            if layout.uvs.is_some() {
                uvs.reserve_exact(def.count);
            }
            elements.each::<VertexRecord>(def, "vertices", |_, rec: VertexRecord| {
                positions.push(Vec3::from(rec.p.map(|c| c as f32)));
                if layout.normals {
                    normals.push(Vec3::from(rec.n.map(|c| c as f32)));
                }
                if let Some(k) = layout.uvs {
                    uvs.push(Vec2::from(rec.uv[k].map(|c| c as f32)));
                }
                Ok(())
            })?;
        } else if name == "face" {
            let vertices = header.elements["vertex"].count;
            elements.each::<FaceRecord>(def, "faces", |face, rec: FaceRecord| {
                let indices = rec.indices();
                if indices.len() < 3 {
                    short_faces += 1;
                    return Ok(());
                }
                if let Some(&index) = indices.iter().find(|&&i| i < 0 || i as usize >= vertices) {
                    return Err(MeshError::IndexOutOfRange {
                        path: Some(path.into()),
                        face,
                        index,
                        vertices,
                    });
                }
                if triangles.len() + indices.len() - 2 > MAX_TRIANGLES {
                    return Err(MeshError::TooLarge {
                        path: Some(path.into()),
                        what: "triangles",
                        count: (triangles.len() + indices.len() - 2) as u64,
                        limit: format!("more than the limit of {MAX_TRIANGLES}"),
                    });
                }
                let corner = |k: usize| indices[k] as u32;
                triangles.extend((1..indices.len() - 1).map(|k| [corner(0), corner(k), corner(k + 1)]));
                Ok(())
            })?;
        } else {
            elements.each::<Skip>(def, "elements", |_, _| Ok(()))?;
        }
    }

    let normals = layout.normals.then_some(normals);
    let uvs = layout.uvs.is_some().then_some(uvs);
    let (mesh, mut report) = TriangleMesh::new(positions, normals, uvs, triangles).map_err(|e| match e {
        MeshError::NoTriangles { degenerate, .. } => MeshError::NoTriangles {
            path: Some(path.into()),
            faces: header.elements["face"].count,
            degenerate: degenerate + short_faces,
        },
        e => e.in_file(path),
    })?;
    report.degenerate_skipped += short_faces;
    Ok((mesh, report))
}

/// ply-rs-bw's message without its own "Line N: " prefix (the line is reported separately).
fn message_of(e: &ply_rs_bw::parser::ParseError) -> String {
    let message = e.to_string();
    match e.line() {
        Some(line) => message.strip_prefix(&format!("Line {line}: ")).map(str::to_owned).unwrap_or(message),
        None => message,
    }
    .replace("\n\t", "; ")
}

/// Which optional attributes the header declares, checked to be usable.
struct Layout {
    normals: bool,
    /// Which of [`UV_NAMES`] holds the uvs.
    uvs: Option<usize>,
}

impl Layout {
    fn of(header: &Header) -> Result<Layout, String> {
        let vertex = header.elements.get("vertex").ok_or("no 'vertex' element")?;
        let face = header.elements.get("face").ok_or("no 'face' element")?;
        let scalar = |name: &str| matches!(vertex.properties.get(name), Some(p) if matches!(p.data_type, PropertyType::Scalar(_)));
        for axis in ["x", "y", "z"] {
            if !scalar(axis) {
                return Err(format!("the 'vertex' element has no scalar property '{axis}'"));
            }
        }
        let normals = ["nx", "ny", "nz"].iter().all(|n| scalar(n));
        let uvs = UV_NAMES.iter().position(|(u, v)| scalar(u) && scalar(v));
        let list = INDEX_NAMES
            .iter()
            .find_map(|n| face.properties.get(*n))
            .ok_or("the 'face' element has no 'vertex_indices' (or 'vertex_index') property")?;
        let integer = |t: &ScalarType| !matches!(t, ScalarType::Float | ScalarType::Double);
        match &list.data_type {
            PropertyType::List(count, item) if integer(count) && integer(item) => {}
            other => {
                return Err(format!("the face's '{}' must be a list of integers, not {other:?}", list.name));
            }
        }
        Ok(Layout { normals, uvs })
    }
}

/// Refuses counts above Kiri's limits or above what `payload_bytes` can hold at the fewest
/// bytes an element can take (binary: its scalars and list lengths; ASCII: one character and a
/// separator per property), before anything is allocated or looped over.
fn check_counts(header: &Header, payload_bytes: u64) -> Result<(), MeshError> {
    let too_large = |what, count: usize, limit: String| MeshError::TooLarge {
        path: None,
        what,
        count: count as u64,
        limit,
    };
    let vertices = header.elements["vertex"].count;
    if vertices > MAX_VERTICES {
        return Err(too_large("vertices", vertices, format!("more than the limit of {MAX_VERTICES}")));
    }
    let faces = header.elements["face"].count;
    if faces > MAX_TRIANGLES {
        return Err(too_large("faces", faces, format!("more than the limit of {MAX_TRIANGLES}")));
    }
    let mut needed: u128 = 0;
    for def in header.elements.values() {
        let least = least_bytes(def, header.encoding);
        needed += def.count as u128 * least as u128;
        // + 1: the last line of an ASCII file may lack its newline.
        if needed > payload_bytes as u128 + 1 {
            let what = match def.name.as_str() {
                "vertex" => "vertices",
                "face" => "faces",
                _ => "elements",
            };
            return Err(too_large(
                what,
                def.count,
                format!(
                    "the header's counts need at least {needed} bytes after the header (up to element '{}'), \
                     the file has {payload_bytes}",
                    def.name
                ),
            ));
        }
    }
    Ok(())
}

/// The fewest bytes one element of `def` takes in the payload (at least 1, so that an element
/// without properties still counts).
fn least_bytes(def: &ElementDef, encoding: Encoding) -> u64 {
    let size = |t: &ScalarType| match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    };
    let bytes = match encoding {
        Encoding::Ascii => 2 * def.properties.len() as u64,
        Encoding::BinaryLittleEndian | Encoding::BinaryBigEndian => def
            .properties
            .values()
            .map(|p| match &p.data_type {
                PropertyType::Scalar(t) | PropertyType::List(t, _) => size(t),
            })
            .sum(),
    };
    bytes.max(1)
}

/// Reads elements one at a time from the payload, keeping the line count for errors.
struct ElementReader<'a> {
    header: &'a Header,
    reader: Reader<BufReader<std::fs::File>>,
    /// Lines read so far (ASCII), or the header's lines (binary).
    line: usize,
    path: &'a Path,
}

impl ElementReader<'_> {
    /// Reads the `def.count` elements of `def` into `E`, handing each to `take` with its index.
    fn each<E: PropertyAccess>(
        &mut self,
        def: &ElementDef,
        plural: &str,
        mut take: impl FnMut(usize, E) -> Result<(), MeshError>,
    ) -> Result<(), MeshError> {
        let parser = Parser::<E>::new();
        let mut text = String::new();
        for i in 0..def.count {
            let element = match self.header.encoding {
                Encoding::Ascii => {
                    text.clear();
                    let read = self.reader.get_mut().read_line(&mut text);
                    self.line += 1;
                    match read {
                        Ok(0) => return Err(self.truncated(def, plural, i, "")),
                        Ok(_) => parser.read_ascii_element(&text, def).map_err(|e| {
                            self.error(Some(self.line), format!("{} {i}: {}", def.name, message_of(&e)))
                        })?,
                        Err(e) => return Err(self.error(Some(self.line), format!("{e} (not UTF-8 text?)"))),
                    }
                }
                encoding => {
                    let read = if encoding == Encoding::BinaryBigEndian {
                        parser.read_big_endian_element(self.reader.get_mut(), def)
                    } else {
                        parser.read_little_endian_element(self.reader.get_mut(), def)
                    };
                    match read {
                        Ok(e) => e,
                        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                            return Err(self.truncated(def, plural, i, &message_of(&e)));
                        }
                        Err(e) => {
                            return Err(self.error(None, format!("{} {i}: {}", def.name, message_of(&e))));
                        }
                    }
                }
            };
            take(i, element)?;
        }
        Ok(())
    }

    fn truncated(&self, def: &ElementDef, plural: &str, i: usize, detail: &str) -> MeshError {
        let line = (self.header.encoding == Encoding::Ascii).then_some(self.line);
        let detail = if detail.is_empty() { String::new() } else { format!(" ({detail})") };
        self.error(
            line,
            format!(
                "the file ends after {i} of the {} {plural} the header announces for element '{}'{detail}",
                def.count, def.name
            ),
        )
    }

    fn error(&self, line: Option<usize>, message: String) -> MeshError {
        MeshError::Parse { path: self.path.into(), line, message }
    }
}

/// A vertex as read: position, normal and uv in f64 (whatever the file's types).
#[derive(Default)]
struct VertexRecord {
    p: [f64; 3],
    n: [f64; 3],
    /// One pair per name pair of [`UV_NAMES`].
    uv: [[f64; 2]; 4],
}

impl VertexRecord {
    fn set(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        let slot = match name {
            "x" => &mut self.p[0],
            "y" => &mut self.p[1],
            "z" => &mut self.p[2],
            "nx" => &mut self.n[0],
            "ny" => &mut self.n[1],
            "nz" => &mut self.n[2],
            "u" => &mut self.uv[0][0],
            "v" => &mut self.uv[0][1],
            "s" => &mut self.uv[1][0],
            "t" => &mut self.uv[1][1],
            "texture_u" => &mut self.uv[2][0],
            "texture_v" => &mut self.uv[2][1],
            "texture_s" => &mut self.uv[3][0],
            "texture_t" => &mut self.uv[3][1],
            _ => return PropertyAccessResult::Ignored,
        };
        *slot = value;
        PropertyAccessResult::Set
    }
}

impl PropertyAccess for VertexRecord {
    fn new() -> Self {
        Self::default()
    }
    fn set_char(&mut self, name: &str, value: i8) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_uchar(&mut self, name: &str, value: u8) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_short(&mut self, name: &str, value: i16) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_ushort(&mut self, name: &str, value: u16) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_int(&mut self, name: &str, value: i32) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_uint(&mut self, name: &str, value: u32) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_float(&mut self, name: &str, value: f32) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_double(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        self.set(name, value)
    }
}

/// A face's index list, in the integer type the file declares.
#[derive(Default)]
struct FaceRecord {
    i8s: Vec<i8>,
    u8s: Vec<u8>,
    i16s: Vec<i16>,
    u16s: Vec<u16>,
    i32s: Vec<i32>,
    u32s: Vec<u32>,
}

impl FaceRecord {
    /// The indices, widened (only one of the lists is ever filled).
    fn indices(&self) -> Vec<i64> {
        let mut all: Vec<i64> = Vec::new();
        all.extend(self.i8s.iter().map(|&i| i64::from(i)));
        all.extend(self.u8s.iter().map(|&i| i64::from(i)));
        all.extend(self.i16s.iter().map(|&i| i64::from(i)));
        all.extend(self.u16s.iter().map(|&i| i64::from(i)));
        all.extend(self.i32s.iter().map(|&i| i64::from(i)));
        all.extend(self.u32s.iter().map(|&i| i64::from(i)));
        all
    }
}

macro_rules! fill_indices {
    ($method:ident, $field:ident, $t:ty) => {
        fn $method(&mut self, name: &str, _len: usize) -> BeginList<'_, $t> {
            if INDEX_NAMES.contains(&name) { BeginList::Fill(&mut self.$field) } else { BeginList::UseSetter }
        }
    };
}

impl PropertyAccess for FaceRecord {
    fn new() -> Self {
        Self::default()
    }
    fill_indices!(begin_list_char, i8s, i8);
    fill_indices!(begin_list_uchar, u8s, u8);
    fill_indices!(begin_list_short, i16s, i16);
    fill_indices!(begin_list_ushort, u16s, u16);
    fill_indices!(begin_list_int, i32s, i32);
    fill_indices!(begin_list_uint, u32s, u32);
}

/// An element read past: every property ignored.
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("kiri-ply-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    const HEAD: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    const VERTS: &str = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n";

    #[test]
    fn an_ascii_quad_is_fan_triangulated() {
        let (mesh, report) =
            read_ply(write("quad.ply", format!("{HEAD}{VERTS}4 0 1 2 3\n").as_bytes())).unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(mesh.positions[2], Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(report.open_edges, 4);
    }

    #[test]
    fn ascii_errors_name_their_line() {
        let e =
            read_ply(write("badline.ply", format!("{HEAD}0 0 0\n1 0 0\n1 x 0\n0 1 0\n3 0 1 2\n").as_bytes()))
                .unwrap_err();
        assert!(e.to_string().contains("badline.ply, line 12: vertex 2:"), "{e}");
        let long = "0.00000 0.00000 0.00000\n".repeat(4);
        let e = read_ply(write("short.ply", format!("{HEAD}{long}").as_bytes())).unwrap_err();
        assert!(e.to_string().contains("ends after 0 of the 1 faces"), "{e}");
    }

    #[test]
    fn headers_are_checked_before_the_payload() {
        let cases = [
            (
                HEAD.replace("element face 1", "element face 4000000000"),
                "4000000000 faces: more than the limit of 268435456",
            ),
            (
                HEAD.replace("element face 1", "element face 100"),
                "100 faces: the header's counts need at least",
            ),
            (HEAD.replace("property float z\n", ""), "no scalar property 'z'"),
            (HEAD.replace("vertex_indices", "corners"), "no 'vertex_indices'"),
            (HEAD.replace("uchar int", "uchar float"), "must be a list of integers"),
            (HEAD.replace("ply\n", "plx\n"), "line 1"),
        ];
        for (i, (head, needle)) in cases.iter().enumerate() {
            let e = read_ply(write(&format!("h{i}.ply"), format!("{head}{VERTS}3 0 1 2\n").as_bytes()))
                .unwrap_err();
            assert!(
                e.to_string().contains(needle) && e.to_string().contains(&format!("h{i}.ply")),
                "{needle}: {e}"
            );
        }
    }

    #[test]
    fn polygons_of_any_size_and_short_faces() {
        let head = HEAD.replace("element face 1", "element face 3").replace("uchar int", "int ushort");
        let (mesh, report) =
            read_ply(write("mixed.ply", format!("{head}{VERTS}4 0 1 2 3\n2 0 1\n3 3 2 1\n").as_bytes()))
                .unwrap();
        assert_eq!(mesh.triangles.len(), 3);
        assert_eq!(report.degenerate_skipped, 1);
        let e = read_ply(write("neg.ply", format!("{HEAD}{VERTS}3 0 -1 2\n").as_bytes())).unwrap_err();
        assert!(e.to_string().contains("face 0 refers to vertex -1, but there are 4 vertices"), "{e}");
    }

    #[test]
    fn what_kiri_writes_it_reads_back() {
        let sphere = crate::shape::icosphere::icosphere(2, None);
        let path = write("sphere.ply", b"");
        crate::shape::mesh::write_ply_binary(&sphere, &path).unwrap();
        let (mesh, report) = read_ply(&path).unwrap();
        assert!(mesh == sphere, "the icosphere changed in a binary PLY round trip");
        assert!(report.is_closed());
    }

    /// fuzz plybin #1383: a trimesh PLY whose shading normal (0, −10⁻²¹, 0) has a subnormal
    /// squared length came out 0.6 % too long from a plain normalization.
    #[test]
    fn fuzz_finding_a_tiny_normal_is_normalized() {
        let fixture =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes/icosphere_trimesh_le.ply");
        let mut bytes = std::fs::read(&fixture).expect("the trimesh fixture");
        let body = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        for (k, c) in [0.0f32, -1e-21, 0.0].into_iter().enumerate() {
            bytes[body + 12 + 4 * k..body + 16 + 4 * k].copy_from_slice(&c.to_le_bytes());
        }
        let (mesh, report) = read_ply(write("tiny-normal.ply", &bytes)).unwrap();
        assert_eq!(mesh.normals.unwrap()[0], -Vec3::Y);
        assert_eq!(report.normals_repaired, 0);
    }
}
