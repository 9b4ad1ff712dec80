//! The fuzz campaign (issue 12): mutated valid inputs of every file parser, a fixed seed and a
//! bounded number of inputs, CI-sized. Each input must give a clear error naming the file or a
//! valid result: no panic, no hang, no single allocation beyond what the file can justify (see
//! `common::fuzz` for how each is caught). Valid scenes are also rendered (8 × 8, 1 spp).
//!
//! Adding a parser is one line in [`targets`] plus, if it needs them, its seeds.
//!
//! Reproduce a finding: it names the target and input index and writes the input's bytes to
//! `target/tmp/fuzz-findings/<target>-<index>.bin`; `KIRI_FUZZ_INPUT=exr:4540` runs
//! that one input alone (unguarded, for a debugger) and `KIRI_FUZZ_SCALE=0.01` a 1 % campaign.

use std::path::{Path, PathBuf};
use std::time::Duration;

use exr::prelude::{
    Blocks, Compression, Encoding, Image, Layer, LayerAttributes, LineOrder, SpecificChannels, Vec2,
    WritableImage, f16,
};
use kiri::color::Rgb;
use kiri::density::grid::MAX_VOXELS;
use kiri::density::vdb::read_grid;
use kiri::density::{VoxelGrid, read_vol, write_vol};
use kiri::image_io::write_exr;
use kiri::integrator::{StopCondition, render};
use kiri::light::{EnvMapping, Envmap};
use kiri::scene_file::{self, CameraSection, DensitySection};
use kiri::shape::TriangleMesh;
use kiri::shape::mesh::{MeshError, MeshReport, write_ply_binary};
use kiri::shape::obj::read_obj;
use kiri::shape::ply::read_ply;

use crate::common::fuzz::{Outcome, Scratch, Target, hex_head, run_campaign, run_one};
use crate::common::mutate::{Field, Shape};

const CAMPAIGN_SEED: u64 = 0x6b69_7269_6675_7a7a;

/// The largest procedural density grid a campaign input builds (bytes of f32 voxels).
const CAMPAIGN_GRID_BYTES: u128 = 64 << 20;

/// The most voxel-octaves of procedural noise a campaign input sums (255³ voxels of 2 octaves,
/// the most the one-medium seeds reach in one mutation: about 2.5 s of one core). scene #15885
/// (cornell-fog's noise, 6 octaves by default, at `res = 255`: 7.6 s of one core) ran past the
/// 20 s budget on a loaded machine: slow, not hung.
const CAMPAIGN_NOISE_WORK: u128 = 1 << 25;

/// The most majorant cells a campaign input builds (128³).
const CAMPAIGN_MAJORANT_CELLS: u128 = 1 << 21;

/// The parsers under fuzz, with their seeds and input counts (about 185,000 inputs in all).
fn targets(scratch: &Path, scale: f64) -> Vec<Target> {
    let n = |count: f64| (count * scale).ceil() as u64;
    let exr_seeds = exr_seeds(scratch);
    let exr_shape = Shape::Binary {
        fields: exr_seeds.iter().flat_map(|s| exr_header_fields(s)).collect(),
        f32_data_from: None,
    };
    vec![
        Target::new("vol", vol_seeds(scratch), vol_shape(), n(30_000.0), run_vol),
        Target::new("exr", exr_seeds, exr_shape, n(25_000.0), run_exr),
        Target::new("hdr", hdr_seeds(), Shape::Text, n(25_000.0), run_hdr),
        Target::new("scene", scene_seeds(), Shape::Text, n(25_000.0), run_scene),
        Target::new("vdb", vdb_seeds(), vdb_shape(), n(10_000.0), run_vdb),
        Target {
            fixup: Some(film_fixup),
            ..Target::new("film", film_seeds(), film_shape(), n(10_000.0), run_film)
        },
        Target::new(
            "obj",
            mesh_seeds(&["cube.obj", "dodecahedron.obj", "icosphere_trimesh.obj"]),
            Shape::Text,
            n(20_000.0),
            run_obj,
        ),
        Target::new(
            "ply",
            mesh_seeds(&["cube_ascii.ply", "dodecahedron_ascii.ply", "icosphere_trimesh_ascii.ply"]),
            Shape::Text,
            n(20_000.0),
            run_ply,
        ),
        Target {
            fixup: Some(ply_header_counts),
            ..Target::new(
                "plybin",
                ply_binary_seeds(scratch),
                ply_binary_shape(scratch),
                n(20_000.0),
                run_ply,
            )
        },
    ]
}

fn run_vol(bytes: &[u8], scratch: &Scratch) -> Outcome {
    match read_vol(&scratch.write_input("vol", bytes)) {
        Ok(_) => Outcome::Valid,
        Err(e) => Outcome::Rejected(e.to_string()),
    }
}

/// An environment map file as scenes load it: decoded, then the map (with its sampling
/// distribution) built, as equirectangular and, when square, as angular.
fn run_envmap(bytes: &[u8], scratch: &Scratch, ext: &str) -> Outcome {
    let path = scratch.write_input(ext, bytes);
    let mut outcome = Outcome::Valid;
    for mapping in [EnvMapping::Equirectangular, EnvMapping::Angular] {
        match Envmap::load(&path, mapping, 1.0, 30.0) {
            Ok(map) => {
                assert!(map.size()[0] > 0);
            }
            Err(e) => {
                let message = e.to_string();
                if mapping == EnvMapping::Equirectangular || !message.contains("square") {
                    outcome = Outcome::Rejected(message);
                }
            }
        }
    }
    outcome
}

fn run_exr(bytes: &[u8], scratch: &Scratch) -> Outcome {
    run_envmap(bytes, scratch, "exr")
}

fn run_hdr(bytes: &[u8], scratch: &Scratch) -> Outcome {
    run_envmap(bytes, scratch, "hdr")
}

/// A scene file: read, built at its own settings, then rendered at 8 × 8 and 1 spp. Every
/// medium's grids are checked against the campaign's limits, not only the first's.
fn run_scene(bytes: &[u8], scratch: &Scratch) -> Outcome {
    let path = scratch.write_input("toml", bytes);
    let mut doc = match scene_file::read(Some(&path)) {
        Ok(doc) => doc,
        Err(e) => return Outcome::Rejected(e.to_string()),
    };
    for m in doc.file.medium.iter() {
        if let DensitySection::Noise { res, octaves, .. } = &m.density {
            // A noise grid is what the file asks for, not what it holds: within Kiri's limit
            // (MAX_VOXELS, 8 GiB) it is valid however large, but not built here; nor one whose
            // octaves take seconds to sum.
            let voxels = res.axes().iter().try_fold(1u128, |n, &r| n.checked_mul(r as u128));
            if voxels.is_some_and(|v| {
                v <= MAX_VOXELS as u128
                    && (4 * v > CAMPAIGN_GRID_BYTES || v * u128::from(*octaves) > CAMPAIGN_NOISE_WORK)
            }) {
                return Outcome::Skipped;
            }
        }
        // Likewise majorant grids (1–1024 cells per axis is valid; the adaptive partition keeps
        // 32 bytes per coarse cell, method B a row of age bins per cell).
        let cells = m.majorant.res.axes().iter().try_fold(1u128, |n, &r| n.checked_mul(r as u128));
        if cells.is_some_and(|c| c <= 1 << 30 && c > CAMPAIGN_MAJORANT_CELLS) {
            return Outcome::Skipped;
        }
    }
    let mut loaded = match doc.build() {
        Ok(loaded) => loaded,
        Err(e) => return Outcome::Rejected(e.to_string()),
    };
    match &mut doc.file.camera {
        CameraSection::Perspective { width, height, .. }
        | CameraSection::Orthographic { width, height, .. } => {
            (*width, *height) = (8, 8);
        }
    }
    loaded.scene.camera = doc.file.camera.build().expect("the camera built at its own size");
    loaded.settings.stop = StopCondition::Spp(1);
    loaded.settings.threads = 1;
    let result = render(&loaded.scene, &loaded.settings).expect("a one-thread pool");
    assert_eq!(result.spp, 1);
    Outcome::Valid
}

fn run_film(bytes: &[u8], scratch: &Scratch) -> Outcome {
    match kiri::film::file::FilmFile::read(&scratch.write_input("kfilm", bytes)) {
        Ok(_) => Outcome::Valid,
        Err(e) => Outcome::Rejected(e.to_string()),
    }
}

/// Checkpoint and partial films as `kiri render` writes them: small films with samples (one
/// with a bad-sample count and an empty pixel), an identity of a few entries.
fn film_seeds() -> Vec<Vec<u8>> {
    use kiri::film::Film;
    use kiri::film::file::{Identity, Provenance};
    [(3u32, 2u32, 0u32, 4u32), (1, 1, 5, 6), (4, 3, 2, 2)]
        .into_iter()
        .map(|(w, h, first, end)| {
            let mut film = Film::starting_at(w, h, first);
            film.passes = first..end;
            for (i, px) in film.pixels.iter_mut().enumerate().skip(1) {
                for k in first..end {
                    px.add(Rgb::new(0.25 * i as f32, 1.5, k as f32));
                }
            }
            let mut identity = Identity::new();
            identity.push("scene", "fuzz seed");
            identity.push("seed", format!("{w}"));
            let provenance =
                Provenance { kiri_version: env!("CARGO_PKG_VERSION").into(), identity, exposure: 0.0 };
            let mut bytes = Vec::new();
            provenance.write_to(&film, &mut bytes).expect("writing to memory");
            bytes
        })
        .collect()
}

/// The header's version, length, header length and size fields; the pixel records are reached
/// by the byte mutations and by aligned words set to extreme values.
fn film_shape() -> Shape {
    Shape::Binary {
        fields: vec![Field::I32(8), Field::U64(12), Field::I32(20), Field::I32(28), Field::I32(32)],
        f32_data_from: Some(24),
    }
}

/// Rewrites a mutated film's total length (bytes 12..20) and trailing SHA-256, so that most
/// inputs reach the header and pixel parsers behind the integrity check.
// The signature is `Target::fixup`'s, shared with fixups that change an input's length.
#[allow(clippy::ptr_arg)]
fn film_fixup(bytes: &mut Vec<u8>) {
    use sha2::{Digest, Sha256};
    if bytes.len() < 20 + 32 {
        return;
    }
    let len = bytes.len() as u64;
    bytes[12..20].copy_from_slice(&len.to_le_bytes());
    let body = bytes.len() - 32;
    let digest = Sha256::digest(&bytes[..body]);
    bytes[body..].copy_from_slice(&digest);
}

/// A mesh file read and validated; a valid mesh is checked to be what `TriangleMesh::new`
/// promises.
fn run_mesh(read: fn(&Path) -> Result<(TriangleMesh, MeshReport), MeshError>, path: &Path) -> Outcome {
    match read(path) {
        Ok((mesh, _)) => {
            let n = mesh.positions.len();
            assert!(!mesh.triangles.is_empty(), "a valid mesh has a triangle");
            assert!(mesh.positions.iter().all(|p| p.is_finite()));
            assert!(
                mesh.normals.as_ref().is_none_or(|v| v.len() == n && v.iter().all(|x| x.is_normalized()))
            );
            assert!(mesh.uvs.as_ref().is_none_or(|v| v.len() == n && v.iter().all(|x| x.is_finite())));
            assert!(mesh.triangles.iter().flatten().all(|&i| (i as usize) < n));
            let _ = mesh.edge_counts();
            Outcome::Valid
        }
        Err(e) => Outcome::Rejected(e.to_string()),
    }
}

fn run_obj(bytes: &[u8], scratch: &Scratch) -> Outcome {
    run_mesh(|p| read_obj(p), &scratch.write_input("obj", bytes))
}

fn run_ply(bytes: &[u8], scratch: &Scratch) -> Outcome {
    run_mesh(|p| read_ply(p), &scratch.write_input("ply", bytes))
}

/// Mesh files the reference implementations wrote (tests/data/meshes, see
/// tools/make_mesh_fixtures.py).
fn mesh_seeds(names: &[&str]) -> Vec<Vec<u8>> {
    names
        .iter()
        .map(|name| {
            let path = data_file(&format!("meshes/{name}"));
            std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        })
        .collect()
}

/// Binary PLY files by plyfile (both byte orders, extra properties and elements), trimesh and
/// Mitsuba 3, and one Kiri wrote (normals, uint indices).
fn ply_binary_seeds(scratch: &Path) -> Vec<Vec<u8>> {
    let mut seeds = mesh_seeds(&[
        "cube_le.ply",
        "cube_be.ply",
        "cube_mitsuba.ply",
        "dodecahedron_le.ply",
        "dodecahedron_be.ply",
        "icosphere_trimesh_le.ply",
        "icosphere_mitsuba.ply",
    ]);
    let path = scratch.join("seed.ply");
    write_ply_binary(&kiri::shape::icosphere::icosphere(1, None), &path).unwrap();
    seeds.push(std::fs::read(&path).unwrap());
    seeds
}

/// The first vertices' float properties become extreme floats, the first faces' corner counts
/// and indices (where the layout makes them a byte and 4-byte words) extreme integers; the
/// rest (and big-endian values) is reached by the byte mutations.
fn ply_binary_shape(scratch: &Path) -> Shape {
    let mut fields = Vec::new();
    for seed in ply_binary_seeds(scratch) {
        let Some(layout) = BinaryPly::of(&seed) else { continue };
        let mut at = layout.vertices_at;
        for _ in 0..layout.vertices.min(16) {
            for &(bytes, float) in &layout.vertex_properties {
                if float && bytes == 4 {
                    fields.push(Field::F32(at));
                }
                at += bytes;
            }
        }
        let mut at = layout.faces_at;
        let (count_bytes, index_bytes) = layout.face_list;
        for _ in 0..layout.faces.min(24) {
            if count_bytes == 1 {
                fields.push(Field::U8(at));
            }
            let corners = if count_bytes == 1 { seed[at] as usize } else { 3 };
            at += count_bytes;
            for _ in 0..corners {
                if index_bytes == 4 {
                    fields.push(Field::I32(at));
                }
                at += index_bytes;
            }
        }
    }
    Shape::Binary { fields, f32_data_from: None }
}

/// Where the parts of a binary PLY file of one vertex and one face element are (what the shape
/// and the fixup need).
struct BinaryPly {
    /// The header's text.
    header: String,
    /// The payload's first byte.
    vertices_at: usize,
    vertices: usize,
    /// Bytes and float-ness of each vertex property.
    vertex_properties: Vec<(usize, bool)>,
    faces_at: usize,
    faces: usize,
    /// Bytes of the face list's count and of each index.
    face_list: (usize, usize),
}

impl BinaryPly {
    fn of(bytes: &[u8]) -> Option<BinaryPly> {
        let end = bytes.windows(11).position(|w| w == b"end_header\n")? + 11;
        let header = String::from_utf8(bytes[..end].to_vec()).ok()?;
        let size = |t: &str| match t {
            "char" | "uchar" | "int8" | "uint8" => 1,
            "short" | "ushort" | "int16" | "uint16" => 2,
            "double" | "float64" => 8,
            _ => 4,
        };
        let (mut element, mut vertices, mut faces, mut face_list) = ("", 0, 0, (0, 0));
        let mut vertex_properties = Vec::new();
        for line in header.lines() {
            let w: Vec<&str> = line.split_whitespace().collect();
            match w.as_slice() {
                ["element", name, count] => {
                    element = name;
                    let count = count.parse().ok()?;
                    if *name == "vertex" {
                        vertices = count;
                    } else if *name == "face" {
                        faces = count;
                    }
                }
                ["property", "list", c, i, _] if element == "face" => face_list = (size(c), size(i)),
                ["property", t, _] if element == "vertex" => {
                    vertex_properties.push((size(t), t.starts_with("float") || *t == "double"))
                }
                _ => {}
            }
        }
        let vertex_bytes: usize = vertex_properties.iter().map(|p| p.0).sum();
        Some(BinaryPly {
            header,
            vertices_at: end,
            vertices,
            vertex_properties,
            faces_at: end + vertices * vertex_bytes,
            faces,
            face_list,
        })
    }
}

/// A third of the binary PLY inputs (chosen by a hash of the input, so that input `i` stays a
/// function of `i`) get a vertex or face count in the header replaced by a lie: one more or
/// one less, zero, a huge or an absurd count. Byte mutations alone rarely hit those digits.
// The signature is `Target::fixup`'s, shared with fixups that change an input's length.
#[allow(clippy::ptr_arg)]
fn ply_header_counts(bytes: &mut Vec<u8>) {
    let hash =
        bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3));
    if hash % 3 != 0 {
        return;
    }
    let Some(layout) = BinaryPly::of(bytes) else { return };
    let element = if hash & 8 == 0 { "element vertex " } else { "element face " };
    let Some(at) = layout.header.find(element) else { return };
    let digits = at + element.len();
    let len = layout.header[digits..].bytes().take_while(u8::is_ascii_digit).count();
    let Ok(count) = layout.header[digits..digits + len].parse::<u64>() else { return };
    let lies =
        [count + 1, count.saturating_sub(1), 0, 2 * count, 1 << 28, (1 << 28) + 1, 4_000_000_000, u64::MAX];
    let lie = lies[((hash >> 4) % lies.len() as u64) as usize].to_string();
    bytes.splice(digits..digits + len, lie.into_bytes());
}

fn run_vdb(bytes: &[u8], scratch: &Scratch) -> Outcome {
    match read_grid(&scratch.write_input("vdb", bytes), "density") {
        Ok(_) => Outcome::Valid,
        Err(e) => Outcome::Rejected(e.to_string()),
    }
}

/// The header's version fields and grid-offsets flag; the rest (metadata, transform, tree
/// topology and leaf buffers, compressed or not) is reached by the byte mutations and by
/// aligned words set to extreme floats.
fn vdb_shape() -> Shape {
    Shape::Binary {
        fields: vec![Field::I32(8), Field::I32(12), Field::I32(16), Field::U8(20)],
        f32_data_from: Some(24),
    }
}

/// OpenVDB-written files (tests/data/vdb): uncompressed-mask, zip and blosc leaves, f16 and
/// f32, tiles, a non-trivial map.
fn vdb_seeds() -> Vec<Vec<u8>> {
    ["map_translation", "small_zip_f16", "small_blosc_f32", "small_mask_f16", "sparse_tiles"]
        .map(|name| {
            let path = data_file(&format!("vdb/{name}.vdb"));
            std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        })
        .into()
}

fn vol_shape() -> Shape {
    let mut fields = vec![Field::U8(3)];
    fields.extend((4..24).step_by(4).map(Field::I32));
    fields.extend((24..48).step_by(4).map(Field::F32));
    Shape::Binary { fields, f32_data_from: Some(48) }
}

fn vol_seeds(scratch: &Path) -> Vec<Vec<u8>> {
    let mut seeds =
        vec![std::fs::read(data_file("mitsuba-3x4x5.vol")).expect("tests/data/mitsuba-3x4x5.vol")];
    for res in [[1, 1, 1], [4, 3, 2], [8, 8, 8]] {
        let count = res.iter().product::<usize>();
        let data = (0..count).map(|i| (i % 7) as f32 * 0.5).collect();
        let path = scratch.join("seed.vol");
        write_vol(&path, &VoxelGrid::new(res, data).unwrap(), [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]).unwrap();
        seeds.push(std::fs::read(&path).unwrap());
    }
    seeds
}

fn data_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

fn texel(x: usize, y: usize) -> (f32, f32, f32) {
    (x as f32 * 0.25, y as f32 * 0.5 + 0.1, 1.0 / (1.0 + x as f32 + y as f32))
}

/// EXRs as Kiri writes them and as other tools do: every lossless compression, f16 and f32,
/// scan lines and tiles, wide and square.
fn exr_seeds(scratch: &Path) -> Vec<Vec<u8>> {
    let path = scratch.join("seed.exr");
    let texels: Vec<Rgb> = (0..16 * 8).map(|i| Rgb::from(<[f32; 3]>::from(texel(i % 16, i / 16)))).collect();
    write_exr(&path, 16, 8, &texels).unwrap();
    let mut seeds = vec![std::fs::read(&path).unwrap()];
    let encodings = [
        (Compression::RLE, Blocks::ScanLines, false, (16, 8)),
        (Compression::ZIP16, Blocks::ScanLines, false, (8, 8)),
        (Compression::ZIP1, Blocks::Tiles(Vec2(8, 4)), true, (16, 8)),
        (Compression::PIZ, Blocks::ScanLines, true, (16, 8)),
        (Compression::PXR24, Blocks::Tiles(Vec2(4, 4)), false, (8, 8)),
        (Compression::B44, Blocks::ScanLines, true, (16, 8)),
    ];
    for (compression, blocks, half, (w, h)) in encodings {
        let encoding = Encoding { compression, blocks, line_order: LineOrder::Increasing };
        let mut out = std::io::Cursor::new(Vec::new());
        if half {
            let channels = SpecificChannels::rgb(|Vec2(x, y)| {
                let (r, g, b) = texel(x, y);
                (f16::from_f32(r), f16::from_f32(g), f16::from_f32(b))
            });
            let layer = Layer::new((w, h), LayerAttributes::named("rgb"), encoding, channels);
            Image::from_layer(layer).write().to_buffered(&mut out).unwrap();
        } else {
            let channels = SpecificChannels::rgb(|Vec2(x, y)| texel(x, y));
            let layer = Layer::new((w, h), LayerAttributes::named("rgb"), encoding, channels);
            Image::from_layer(layer).write().to_buffered(&mut out).unwrap();
        }
        seeds.push(out.into_inner());
    }
    seeds
}

/// Offsets of the integer, float and enum fields of an EXR header (the attributes' values, the
/// channel list, the chunk offset table and the first chunk's own header), found by walking the
/// attributes of a valid file.
fn exr_header_fields(bytes: &[u8]) -> Vec<Field> {
    let mut fields = vec![Field::U8(4), Field::U8(5)];
    let cstr = |at: usize| -> Option<(&[u8], usize)> {
        let len = bytes[at..].iter().position(|&b| b == 0)?;
        Some((&bytes[at..at + len], at + len + 1))
    };
    let int = |at: usize| i32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    let mut at = 8;
    loop {
        let (name, next) = cstr(at).expect("a valid EXR header");
        if name.is_empty() {
            at = next;
            break;
        }
        let (kind, next) = cstr(next).unwrap();
        let size = int(next) as usize;
        let value = next + 4;
        fields.push(Field::I32(next));
        match kind {
            b"box2i" => fields.extend((0..4).map(|i| Field::I32(value + 4 * i))),
            b"int" => fields.push(Field::I32(value)),
            b"float" => fields.push(Field::F32(value)),
            b"v2f" => fields.extend([Field::F32(value), Field::F32(value + 4)]),
            b"compression" | b"lineOrder" => fields.push(Field::U8(value)),
            b"tiledesc" => fields.extend([Field::I32(value), Field::I32(value + 4), Field::U8(value + 8)]),
            b"chlist" => {
                let mut c = value;
                while let Some((channel, after)) = cstr(c) {
                    if channel.is_empty() {
                        break;
                    }
                    fields.extend([
                        Field::I32(after),
                        Field::U8(after + 4),
                        Field::I32(after + 8),
                        Field::I32(after + 12),
                    ]);
                    c = after + 16;
                }
            }
            _ => {}
        }
        at = value + size;
    }
    // The offset table, and the first chunk's coordinates and size.
    fields.extend((0..4).map(|i| Field::U64(at + 8 * i)));
    let first = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
    fields.extend((0..5).map(|i| Field::I32(first + 4 * i)));
    fields
}

/// Radiance files: run-length encoded (what `image` writes for widths 8 to 32767) and flat.
fn hdr_seeds() -> Vec<Vec<u8>> {
    let mut seeds = Vec::new();
    for (w, h) in [(16, 8), (8, 8), (4, 2)] {
        let pixels: Vec<image::Rgb<f32>> = (0..w * h)
            .map(|i| {
                let (r, g, b) = texel(i % w, i / w);
                image::Rgb([r, g, b])
            })
            .collect();
        let mut out = Vec::new();
        image::codecs::hdr::HdrEncoder::new(&mut out).encode(&pixels, w, h).unwrap();
        seeds.push(out);
    }
    seeds
}

/// Scene files covering every section and variant, small enough to build and render in
/// milliseconds: four of one medium in a box, one of every world key, and the repository's world
/// scenes; they use the companion files of [`write_companions`].
fn scene_seeds() -> Vec<Vec<u8>> {
    let camera = "[camera]\ntype = \"perspective\"\norigin = [0.0, 1.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 40.0\nwidth = 8\nheight = 8\n";
    let scenes = [
        format!(
            "[render]\nspp = 2\nseed = 3\n\n{camera}\n[medium]\nbox_min = [-1.0, -1.0, -1.0]\nbox_max = [1.0, 1.0, 1.0]\nalbedo = 0.9\nfirst_flight = \"reciprocal\"\n\n[medium.density]\ntype = \"noise\"\nK = 4.0\nE = 2.0\nres = 8\noctaves = 2\nseed = 1\n\n[medium.model]\ntype = \"gamma2\"\n\n[medium.majorant]\nstructure = \"grid-a\"\nres = 4\n\n[light]\ntype = \"envmap\"\npath = \"env.exr\"\nrotation = 20.0\n"
        ),
        "[render]\nspp = 1\nintegrator = \"analog\"\nmax_depth = 8\nrussian_roulette = false\n\n[camera]\ntype = \"orthographic\"\norigin = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nview_width = 3.0\nwidth = 6\nheight = 4\n\n[medium]\nbox_min = [-1.0, -0.5, -1.0]\nbox_max = [1.0, 0.5, 1.0]\nscale = 2.0\nlookup = \"nearest\"\nalbedo = [0.8, 0.9, 1.0]\nfirst_flight = \"entry\"\n\n[medium.density]\ntype = \"constant\"\nvalue = 1.5\n\n[medium.phase]\ntype = \"hg\"\ng = 0.5\n\n[medium.model]\ntype = \"davis\"\na = 2.0\n\n[medium.majorant]\nstructure = \"grid-b\"\nres = [2, 3, 4]\n\n[light]\ntype = \"constant\"\nradiance = [1.0, 0.5, 0.25]\n".to_owned(),
        format!(
            "{camera}\n[medium]\nbox_min = [0.0, 0.0, 0.0]\nbox_max = [1.0, 2.0, 1.0]\nalbedo = 0.5\nfirst_flight = \"origin\"\n\n[medium.density]\ntype = \"vol\"\npath = \"grid.vol\"\n\n[medium.model]\ntype = \"exponential\"\n\n[medium.majorant]\nstructure = \"adaptive-b-direct\"\nres = 2\n\n[medium.tracking]\ntwo_stage = true\nresidual = true\n\n[light]\ntype = \"envmap\"\npath = \"probe.exr\"\nmapping = \"angular\"\nscale = 2.0\n"
        ),
        format!(
            "[render]\ntime_limit = 5.0\nspp = 1\nexposure = 1.0\nvariance = true\noutput = \"x.exr\"\nthreads = 1\n\n{camera}\n[medium]\nbox_min = [-1.0, -1.0, -1.0]\nbox_max = [1.0, 1.0, 1.0]\nalbedo = 1.0\n\n[medium.density]\ntype = \"noise\"\nK = 2.0\nE = 1.0\nres = [4, 5, 6]\noctaves = 1\nbase_frequency = 2.0\n\n[medium.majorant]\nstructure = \"grid-age\"\nres = 3\n\n[light]\ntype = \"envmap\"\npath = \"env.hdr\"\n"
        ),
    ];
    let mut seeds: Vec<Vec<u8>> = scenes.into_iter().map(String::into_bytes).collect();
    seeds.push(WORLD_SEED.as_bytes().to_vec());
    // The repository's world scenes, made cheap to build (milk-glass keeps `auto`, whose pilot
    // flights cost 0.1 s on the others): a coarser noise grid, a tiny VDB, a small map for the
    // bundled one.
    let fog_majorant = "type = \"gamma2\"\n\n[medium.majorant]\nstructure = \"grid-b-direct\"\nres = 4";
    seeds.push(repository_scene(
        "cornell-fog",
        &[("res = 64", "res = 8"), ("type = \"gamma2\"", fog_majorant)],
    ));
    seeds.push(repository_scene("milk-glass", &[]));
    seeds.push(repository_scene(
        "cloud-sun",
        &[
            ("\"../target/cloud.vdb\"", "\"cloud.vdb\""),
            ("structure = \"auto\"", "structure = \"grid-age\"\nres = 4"),
            ("type = \"bundled\"", "type = \"envmap\"\npath = \"env.exr\""),
        ],
    ));
    seeds
}

/// `scenes/<name>.toml` with each `(from, to)` replaced once; the companions it names are
/// written by [`write_companions`].
fn repository_scene(name: &str, replace: &[(&str, &str)]) -> Vec<u8> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(format!("{name}.toml"));
    let mut text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    for (from, to) in replace {
        assert_eq!(text.matches(from).count(), 1, "{name}.toml has `{from}` once");
        text = text.replace(from, to);
    }
    text.into_bytes()
}

/// One scene of every world key: each shape type (meshes from OBJ and PLY, transforms of every
/// form), each material type, named media nested by interior and exterior with the camera in
/// one, an area light on each side of a disk, and point, spot, delta and disc directional
/// lights beside the environment.
const WORLD_SEED: &str = r#"[render]
spp = 1
max_depth = 12

[camera]
type = "perspective"
origin = [0.0, 0.5, 2.5]
target = [0.0, 0.0, -1.0]
fov = 60.0
width = 8
height = 8
medium = "air"

[[material]]
name = "white"
type = "diffuse"
reflectance = 0.7

[[material]]
name = "glass"
type = "dielectric"
eta = 1.5

[[material]]
name = "frosted"
type = "roughdielectric"
eta = 1.3
alpha = 0.2

[[material]]
name = "gold"
type = "roughconductor"
eta = [0.2, 0.9, 1.1]
k = [3.9, 2.4, 2.2]
alpha = 0.3
two_sided = true

[[material]]
name = "boundary"
type = "interface"

# The room: an index-matched box of air around everything.
[[shape]]
type = "box"
min = [-3.0, -3.0, -3.0]
max = [3.0, 3.0, 3.0]
interior = "air"

[[shape]]
type = "rectangle"
material = "white"
interior = "air"
exterior = "air"
transform = { translate = [0.0, -1.0, -1.0], rotate = { axis = [1.0, 0.0, 0.0], degrees = -90.0 }, scale = [2.0, 1.5, 1.0] }

[[shape]]
type = "sphere"
center = [-1.0, 0.0, -1.0]
radius = 0.5
material = "glass"
interior = "fog"
exterior = "air"

[[shape]]
type = "box"
min = [0.4, -0.5, -1.5]
max = [1.2, 0.3, -0.7]
material = "frosted"
interior = "smoke"
exterior = "air"

[[shape]]
type = "mesh"
path = "meshes/cube.obj"
material = "gold"
exterior = "air"
transform = { translate = [0.0, -0.6, -2.0], rotate = [{ axis = [0.0, 1.0, 0.0], degrees = 30.0 }, { axis = [1.0, 0.0, 0.0], degrees = 10.0 }], scale = 0.2 }

[[shape]]
type = "mesh"
path = "meshes/dodecahedron.ply"
material = "boundary"
interior = "inner"
exterior = "air"
transform = { matrix = [0.3, 0.0, 0.0, 1.5, 0.0, 0.3, 0.0, 1.0, 0.0, 0.0, 0.3, -1.5, 0.0, 0.0, 0.0, 1.0] }

[[shape]]
type = "disk"
material = "white"
interior = "air"
exterior = "air"
emission = [2.0, 2.0, 1.0]
two_sided_emission = true
transform = { translate = [0.0, 2.0, -1.0], rotate = { axis = [1.0, 0.0, 0.0], degrees = 90.0 }, scale = 0.5 }

[[medium]]
name = "air"
albedo = 0.5

[medium.density]
type = "constant"
value = 0.05

[medium.model]
type = "exponential"

[medium.majorant]
structure = "global"

[[medium]]
name = "fog"
albedo = [0.9, 0.8, 0.7]
first_flight = "origin"

[medium.density]
type = "noise"
K = 3.0
E = 1.0
res = 4
octaves = 1

[medium.phase]
type = "hg"
g = 0.3

[medium.model]
type = "gamma2"

[medium.majorant]
structure = "grid-a"
res = 2

[[medium]]
name = "smoke"
lookup = "nearest"
albedo = 0.8
first_flight = "entry"

[medium.density]
type = "vol"
path = "grid.vol"

[medium.model]
type = "davis"
a = 3.0

[medium.majorant]
structure = "grid-b"
res = 2

[medium.tracking]
two_stage = true
residual = true

[[medium]]
name = "inner"
scale = 0.5
albedo = 0.95

[medium.density]
type = "constant"
value = 2.0

[medium.model]
type = "davis"
a = 2.0

[medium.majorant]
structure = "adaptive-a"
res = 2

[[light]]
type = "constant"
radiance = 0.2

[[light]]
type = "point"
position = [0.0, 2.0, 0.0]
intensity = 1.0

[[light]]
type = "spot"
position = [1.0, 2.0, 1.0]
target = [0.0, 0.0, -1.0]
intensity = [5.0, 4.0, 3.0]
cutoff_angle = 30.0
beam_width = 20.0

[[light]]
type = "directional"
direction = [0.0, -1.0, -0.2]
irradiance = 1.0

[[light]]
type = "directional"
direction = [0.3, -1.0, 0.0]
irradiance = [1.0, 0.9, 0.8]
angular_radius = 0.5
"#;

/// The companion files the scene seeds name, written into the scratch folder: a `.vol` grid,
/// environment maps, meshes (`meshes/`: OBJ and PLY fixtures and the milk glass's) and a small
/// VDB standing in for the cloud.
fn write_companions(scratch: &Path) {
    write_vol(
        &scratch.join("grid.vol"),
        &VoxelGrid::new([3, 4, 5], (0..60).map(|i| (i % 5) as f32).collect()).unwrap(),
        [0.0; 6],
    )
    .unwrap();
    let square: Vec<Rgb> = (0..64).map(|i| Rgb::from(<[f32; 3]>::from(texel(i % 8, i / 8)))).collect();
    write_exr(scratch.join("probe.exr"), 8, 8, &square).unwrap();
    let wide: Vec<Rgb> = (0..128).map(|i| Rgb::from(<[f32; 3]>::from(texel(i % 16, i / 16)))).collect();
    write_exr(scratch.join("env.exr"), 16, 8, &wide).unwrap();
    std::fs::write(scratch.join("env.hdr"), &hdr_seeds()[0]).unwrap();
    let meshes = scratch.join("meshes");
    std::fs::create_dir_all(&meshes).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (from, to) in [
        ("tests/data/meshes/cube.obj", "cube.obj"),
        ("tests/data/meshes/dodecahedron_le.ply", "dodecahedron.ply"),
        ("scenes/meshes/tumbler.ply", "tumbler.ply"),
        ("scenes/meshes/milk.ply", "milk.ply"),
    ] {
        std::fs::copy(root.join(from), meshes.join(to)).unwrap_or_else(|e| panic!("{from}: {e}"));
    }
    std::fs::copy(data_file("vdb/map_translation.vdb"), scratch.join("cloud.vdb")).unwrap();
}

#[test]
fn fuzz_campaign_finds_no_panic_hang_or_oversized_allocation() {
    let scale = match std::env::var("KIRI_FUZZ_SCALE") {
        Ok(s) => s.parse::<f64>().expect("KIRI_FUZZ_SCALE is a number"),
        Err(_) => 1.0,
    };
    let scratch = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-scratch");
    let findings_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-findings");
    std::fs::create_dir_all(&scratch).unwrap();
    write_companions(&scratch);
    let mut targets = targets(&scratch, scale);
    if let Ok(names) = std::env::var("KIRI_FUZZ_TARGETS") {
        // A subset while chasing a finding: KIRI_FUZZ_TARGETS=scene,vol.
        targets.retain(|t| names.split(',').any(|n| n == t.name));
    }
    if let Ok(which) = std::env::var("KIRI_FUZZ_INPUT") {
        // Reproduce one input, outside the campaign's guards: KIRI_FUZZ_INPUT=exr:4540.
        let (name, index) = which.split_once(':').expect("KIRI_FUZZ_INPUT is TARGET:INDEX");
        let target = targets.iter().find(|t| t.name == name).expect("a target of that name");
        let input = target.input(CAMPAIGN_SEED, index.parse().expect("an input index"));
        std::fs::create_dir_all(&findings_dir).unwrap();
        let file = findings_dir.join(format!("{name}-{index}.bin"));
        std::fs::write(&file, &input).unwrap();
        eprintln!("fuzz: {which} written to {} ({})", file.display(), hex_head(&input));
        let s = Scratch { dir: scratch.clone(), worker: 0 };
        let (outcome, largest) = run_one(input, file, |input| (target.run)(input, &s));
        match outcome {
            Outcome::Valid => eprintln!("fuzz: {which} is valid; largest allocation {largest} bytes"),
            Outcome::Rejected(e) => {
                eprintln!("fuzz: {which} rejected: {e}; largest allocation {largest} bytes")
            }
            Outcome::Skipped => eprintln!("fuzz: {which} asks for a grid too large to build in the campaign"),
        }
        return;
    }
    // The seeds themselves must be valid, or the campaign would only mutate garbage.
    for t in &targets {
        for (i, seed) in t.seeds.iter().enumerate() {
            let s = Scratch { dir: scratch.clone(), worker: 99 };
            match (t.run)(seed, &s) {
                Outcome::Valid => {}
                Outcome::Rejected(e) => panic!("seed {i} of {} is not valid: {e}", t.name),
                Outcome::Skipped => panic!("seed {i} of {} is too large to build", t.name),
            }
        }
    }
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).min(4);
    let report =
        run_campaign(targets, CAMPAIGN_SEED, &scratch, &findings_dir, workers, Duration::from_secs(20));
    let total: u64 = report.counts.iter().map(|(_, c)| c.inputs).sum();
    eprintln!(
        "fuzz: {total} inputs in {:.1} s on {workers} threads (seed {CAMPAIGN_SEED:#x})",
        report.seconds
    );
    for (name, c) in &report.counts {
        eprintln!(
            "fuzz: {name:>6}: {:>6} inputs, {:>6} valid, {:>6} rejected, {} too large to build, {} panics contained by the library, largest allocation {} bytes",
            c.inputs, c.valid, c.rejected, c.skipped, c.contained_panics, c.largest_allocation
        );
    }
    for f in &report.findings {
        let input = std::fs::read(&f.file).unwrap_or_default();
        eprintln!(
            "fuzz FINDING {} #{}: {}\n  input {} ({})",
            f.target,
            f.index,
            f.problem,
            f.file.display(),
            hex_head(&input)
        );
    }
    assert!(report.findings.is_empty(), "{} fuzz findings (above)", report.findings.len());
    if scale >= 1.0 && std::env::var("KIRI_FUZZ_TARGETS").is_err() {
        assert!(total >= 100_000, "only {total} inputs ran");
    }
    for (name, c) in &report.counts {
        assert!(
            c.valid > 0 && c.rejected > 0,
            "{name}: mutations should give both valid and rejected inputs"
        );
    }
}

/// Findings of the campaign, rebuilt from valid files (not from the campaign's generator, so
/// they stay checked if the mutations change): each must be rejected or read within the
/// allocation limit.
#[test]
fn fuzz_findings_stay_fixed() {
    let scratch = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-regressions");
    std::fs::create_dir_all(&scratch).unwrap();
    // exr #4540: a ZIP16 file whose dataWindow claims x from 16777216 to 7 (134 M texels)
    // once made the reader allocate 1.6 GB before the first chunk failed to inflate.
    let zip16 = exr_seeds(&scratch).swap_remove(2);
    let window = find(&zip16, b"dataWindow\0box2i\0") + b"dataWindow\0box2i\0".len() + 4;
    let mut huge = zip16.clone();
    huge[window..window + 4].copy_from_slice(&16_777_216i32.to_le_bytes());
    let mut tall = zip16;
    tall[window + 12..window + 16].copy_from_slice(&(i32::MAX - 1).to_le_bytes());
    for (name, bytes) in [("exr-huge-window", huge), ("exr-tall-window", tall)] {
        let limit = Target::allocation_limit(bytes.len());
        let file = scratch.join(format!("{name}.bin"));
        let s = Scratch { dir: scratch.clone(), worker: 0 };
        let (outcome, largest) = run_one(bytes, file, |b| run_exr(b, &s));
        assert!(matches!(outcome, Outcome::Rejected(_)), "{name} was read as valid");
        assert!(largest <= limit, "{name}: allocated {largest} bytes (limit {limit})");
    }
}

/// scene #9982: the second seed scene with `box_max = [1e30, 1e30, 1e30]`. Squaring the box's
/// extent overflowed f32, method B's age bins became infinitely wide and every bound NaN, and
/// the first flight never ended. It must now render (at its own 6 × 4, 1 spp) in moments.
#[test]
fn fuzz_finding_huge_box_renders() {
    let scratch = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-regressions");
    std::fs::create_dir_all(&scratch).unwrap();
    let text = String::from_utf8(scene_seeds().swap_remove(1)).unwrap();
    let huge = text.replace("box_max = [1.0, 0.5, 1.0]", "box_max = [1e30, 1e30, 1e30]");
    assert_ne!(huge, text, "the seed has the box the finding changed");
    let (done, finished) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let s = Scratch { dir: scratch, worker: 98 };
        let valid = matches!(run_scene(huge.as_bytes(), &s), Outcome::Valid);
        let _ = done.send(valid);
    });
    match finished.recv_timeout(Duration::from_secs(20)) {
        Ok(valid) => assert!(valid, "the huge box is a valid scene"),
        Err(_) => panic!("the huge-box scene still renders after 20 s: the flight does not end"),
    }
}

fn find(haystack: &[u8], needle: &[u8]) -> usize {
    haystack.windows(needle.len()).position(|w| w == needle).expect("the seed has the attribute")
}
