//! The OpenVDB reader against files OpenVDB wrote (`tools/make_vdb_fixtures.py`): every grid's
//! counts, bounds, range, transform and sampled voxel values must equal what OpenVDB's own
//! accessor read back from the same file, exactly. The committed fixtures are in
//! `tests/data/vdb/`; `KIRI_VDB_FIXTURES=<dir>` points the same checks at freshly written ones
//! (CI does this after regenerating them with Debian's python3-openvdb).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{DVec3, IVec3};
use kiri::density::VoxelTree;
use kiri::density::vdb::{self, GridInfo, NODE_CASES, VdbError};
use rand::{RngExt, SeedableRng};

/// The fixtures every run must find (a missing one fails, never skips).
const FIXTURES: &[&str] = &[
    "small_none_f32",
    "small_none_f16",
    "small_mask_f32",
    "small_mask_f16",
    "small_zip_f32",
    "small_zip_f16",
    "small_zipnomask_f32",
    "small_zipnomask_f16",
    "small_blosc_f32",
    "small_blosc_f16",
    "small_bloscnomask_f32",
    "small_bloscnomask_f16",
    "sparse_tiles",
    "multi",
    "instanced",
    "map_uniform_scale",
    "map_uniform_scale_translate",
    "map_scale",
    "map_scale_translate",
    "map_translation",
    "map_affine",
    "map_frustum",
];

fn fixture_dir() -> PathBuf {
    match std::env::var_os("KIRI_VDB_FIXTURES") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/vdb"),
    }
}

fn fixture(name: &str) -> PathBuf {
    let path = fixture_dir().join(format!("{name}.vdb"));
    assert!(path.is_file(), "fixture {} is missing (run tools/make_vdb_fixtures.py)", path.display());
    path
}

/// What OpenVDB read back from one grid (see the format in `tools/make_vdb_fixtures.py`).
#[derive(Default, Debug)]
struct Expected {
    name: String,
    tree_type: String,
    half: bool,
    map: String,
    world: Vec<(IVec3, DVec3)>,
    background: Option<f64>,
    active_voxels: Option<u64>,
    leaves: Option<u64>,
    bbox: Option<(IVec3, IVec3)>,
    range: Option<(f64, f64)>,
    voxels: Vec<(IVec3, f64, bool)>,
}

fn expected(name: &str) -> Vec<Expected> {
    let path = fixture_dir().join(format!("{name}.expected.txt"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut grids: Vec<Expected> = Vec::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        let int = |i: usize| f[i].parse::<i32>().unwrap();
        let real = |i: usize| f[i].parse::<f64>().unwrap();
        let ivec = |i: usize| IVec3::new(int(i), int(i + 1), int(i + 2));
        if f[0] == "grid" {
            grids.push(Expected {
                name: f[1].into(),
                tree_type: f[2].into(),
                half: f[3] == "1",
                ..Default::default()
            });
            continue;
        }
        let g = grids.last_mut().expect("a grid line comes first");
        match f[0] {
            "map" => g.map = f[1].into(),
            "world" => g.world.push((ivec(1), DVec3::new(real(4), real(5), real(6)))),
            "background" => g.background = Some(real(1)),
            "active_voxels" => g.active_voxels = Some(f[1].parse().unwrap()),
            "leaves" => g.leaves = Some(f[1].parse().unwrap()),
            "bbox" => g.bbox = Some((ivec(1), ivec(4))),
            "range" => g.range = Some((real(1), real(2))),
            "voxel" => g.voxels.push((ivec(1), real(4), f[5] == "1")),
            other => panic!("{}: unknown record {other}", path.display()),
        }
    }
    assert!(!grids.is_empty(), "{} lists no grid", path.display());
    grids
}

/// The value and active state of voxel `p` in a tree, looked up the slow, obvious way.
struct Probe<'a> {
    tree: &'a VoxelTree,
    leaves: HashMap<IVec3, usize>,
}

impl<'a> Probe<'a> {
    fn new(tree: &'a VoxelTree) -> Self {
        Self { tree, leaves: tree.leaves.iter().enumerate().map(|(i, l)| (l.origin, i)).collect() }
    }

    fn at(&self, p: IVec3) -> (f32, bool) {
        let origin = p & IVec3::splat(!7);
        if let Some(&i) = self.leaves.get(&origin) {
            let leaf = &self.tree.leaves[i];
            let d = p - origin;
            let offset = (d.x * 64 + d.y * 8 + d.z) as usize;
            return (leaf.values[offset], leaf.is_active(offset));
        }
        let inside = |t: &&kiri::density::Tile| {
            (p - t.origin).cmpge(IVec3::ZERO).all() && (p - t.origin).cmplt(IVec3::splat(t.size)).all()
        };
        match self.tree.tiles.iter().find(inside) {
            Some(t) => (t.value, t.active),
            None => (self.tree.background, false),
        }
    }
}

fn close(a: DVec3, b: DVec3) -> bool {
    (a - b).abs().max_element() <= 1e-12 * (1.0 + b.abs().max_element())
}

fn check_grid(file: &str, info: &GridInfo, want: &Expected) {
    let ctx = format!("{file}, grid '{}'", want.name);
    assert_eq!(info.name, want.name, "{ctx}");
    assert_eq!(info.tree_type, want.tree_type, "{ctx}");
    assert_eq!(info.half, want.half, "{ctx}");
    assert_eq!(info.transform.map, want.map, "{ctx}");
    assert_eq!(want.world.len(), 4, "{ctx}");
    for (index, world) in &want.world {
        let got = info.transform.index_to_world.transform_point3(index.as_dvec3());
        assert!(close(got, *world), "{ctx}: index {index} maps to {got}, OpenVDB says {world}");
    }
    if want.tree_type != vdb::FLOAT_TREE {
        assert!(info.contents.is_none(), "{ctx}");
        return;
    }
    let c = info.contents.as_ref().unwrap_or_else(|| panic!("{ctx}: no contents"));
    assert_eq!(Some(c.background as f64), want.background, "{ctx}");
    assert_eq!(Some(c.active_voxels), want.active_voxels, "{ctx}");
    assert_eq!(Some(c.leaves), want.leaves, "{ctx}");
    assert_eq!(c.index_bounds, want.bbox, "{ctx}");
    assert_eq!(c.value_range.map(|(a, b)| (a as f64, b as f64)), want.range, "{ctx}");
    let path = fixture(file);
    let tree = vdb::read_grid(&path, &want.name).unwrap_or_else(|e| panic!("{ctx}: {e}"));
    assert_eq!(tree.name, want.name);
    assert_eq!(tree.active_voxel_count(), c.active_voxels, "{ctx}");
    assert_eq!(tree.index_to_world, info.transform.index_to_world, "{ctx}");
    let probe = Probe::new(&tree);
    assert!(want.voxels.len() >= 40, "{ctx}: only {} sampled voxels", want.voxels.len());
    for &(p, value, active) in &want.voxels {
        let (got, got_active) = probe.at(p);
        assert_eq!((got as f64, got_active), (value, active), "{ctx}: voxel {p}");
    }
}

#[test]
fn every_grid_matches_what_openvdb_reads_back() {
    for &file in FIXTURES {
        let path = fixture(file);
        let want = expected(file);
        if want[0].map == "NonlinearFrustumMap" {
            continue; // checked by unsupported_grids_and_maps_are_clear_errors
        }
        let infos = vdb::list_grids(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(infos.len(), want.len(), "{file}");
        // OpenVDB lists grids sorted by name; the file keeps the order they were written in.
        for want in &want {
            let info = infos
                .iter()
                .find(|i| i.name == want.name)
                .unwrap_or_else(|| panic!("{file}: no grid {}", want.name));
            if want.name == "density_instance" {
                assert_eq!(info.instance_of.as_deref(), Some("density"));
                continue;
            }
            check_grid(file, info, want);
        }
    }
}

#[test]
fn every_codec_and_precision_decodes_to_the_same_tree() {
    for precision in ["f32", "f16"] {
        let reference = vdb::read_grid(&fixture(&format!("small_blosc_{precision}")), "density").unwrap();
        for codec in ["none", "mask", "zip", "zipnomask", "bloscnomask"] {
            let name = format!("small_{codec}_{precision}");
            let infos = vdb::list_grids(&fixture(&name)).unwrap();
            let want_codec = match codec {
                "none" | "mask" => "none",
                "zip" | "zipnomask" => "zip",
                _ => "blosc",
            };
            assert_eq!(infos[0].compression.codec(), want_codec, "{name}");
            assert_eq!(infos[0].half, precision == "f16", "{name}");
            let tree = vdb::read_grid(&fixture(&name), "density").unwrap();
            assert_eq!(tree, reference, "{name} differs from small_blosc_{precision}");
        }
    }
    // Half values are the float values rounded to half: the two precisions differ.
    let f32 = vdb::read_grid(&fixture("small_zip_f32"), "density").unwrap();
    let f16 = vdb::read_grid(&fixture("small_zip_f16"), "density").unwrap();
    assert_ne!(f32.leaves, f16.leaves);
}

#[test]
fn the_fixtures_exercise_every_per_node_compression_case() {
    for name in ["small_mask_f32", "small_zip_f16", "small_blosc_f32", "small_blosc_f16"] {
        let info = &vdb::list_grids(&fixture(name)).unwrap()[0];
        let cases = info.contents.as_ref().unwrap().node_cases;
        for (case, count) in NODE_CASES.iter().zip(cases) {
            assert!(count > 0, "{name}: no node used {case}: {cases:?}");
        }
    }
    // Without active-mask compression OpenVDB stores every value (case 6) in every node.
    for name in ["small_none_f32", "small_zipnomask_f16", "small_bloscnomask_f32"] {
        let info = &vdb::list_grids(&fixture(name)).unwrap()[0];
        let cases = info.contents.as_ref().unwrap().node_cases;
        assert_eq!(cases[..6], [0; 6], "{name}");
        assert!(cases[6] > 0, "{name}");
    }
}

#[test]
fn tiles_at_every_level_and_both_states() {
    let tree = vdb::read_grid(&fixture("sparse_tiles"), "density").unwrap();
    for size in [4096, 128, 8] {
        for active in [true, false] {
            assert!(
                tree.tiles.iter().any(|t| t.size == size && t.active == active),
                "no {} tile of size {size}",
                if active { "active" } else { "inactive" }
            );
        }
    }
    let info = &vdb::list_grids(&fixture("sparse_tiles")).unwrap()[0];
    let c = info.contents.as_ref().unwrap();
    assert_eq!(c.tiles.root + c.tiles.upper + c.tiles.lower, tree.tiles.len() as u64);
    assert!(c.index_bounds.unwrap().0.cmplt(IVec3::ZERO).all(), "a leaf at negative coordinates");
}

#[test]
fn grids_are_selected_by_name_and_the_world_box_follows_the_map() {
    let multi = fixture("multi");
    let temperature = vdb::read_grid(&multi, "temperature").unwrap();
    assert_eq!(temperature.background, 300.0);
    assert_eq!(temperature.active_voxel_count(), 1000);
    let density = vdb::read_grid(&multi, "density").unwrap();
    assert_eq!(density.background, 0.125);
    match vdb::read_grid(&multi, "smoke") {
        Err(e @ VdbError::GridNotFound { .. }) => {
            let msg = e.to_string();
            for name in
                ["'smoke'", "'temperature'", "'density'", "'velocity' (Tree_vec3s_5_4_3)", "multi.vdb"]
            {
                assert!(msg.contains(name), "{msg}");
            }
        }
        other => panic!("expected GridNotFound, got {other:?}"),
    }
    // The world box of the affine fixture is the box around its index box's eight corners.
    let info = &vdb::list_grids(&fixture("map_affine")).unwrap()[0];
    let c = info.contents.as_ref().unwrap();
    let (lo, hi) = c.index_bounds.unwrap();
    let (wlo, whi) = c.world_bounds.unwrap();
    for corner in 0..8 {
        let p = IVec3::new(
            if corner & 1 == 0 { lo.x } else { hi.x },
            if corner & 2 == 0 { lo.y } else { hi.y },
            if corner & 4 == 0 { lo.z } else { hi.z },
        );
        let w = info.transform.index_to_world.transform_point3(p.as_dvec3());
        assert!(w.cmpge(wlo - 1e-9).all() && w.cmple(whi + 1e-9).all());
    }
    assert!(info.transform.index_to_world.matrix3.x_axis.z != 0.0, "the affine fixture rotates");
}

#[test]
fn unsupported_grids_and_maps_are_clear_errors() {
    let cases: &[(&str, &str, &[&str])] = &[
        ("multi", "velocity", &["multi.vdb", "'velocity'", "Tree_vec3s_5_4_3", "float grid"]),
        ("instanced", "density_instance", &["instanced.vdb", "'density_instance'", "instance", "'density'"]),
        ("map_frustum", "density", &["map_frustum.vdb", "'density'", "NonlinearFrustumMap", "byte offset"]),
    ];
    for (file, grid, needles) in cases {
        let e = vdb::read_grid(&fixture(file), grid).expect_err(file);
        let msg = e.to_string();
        for n in *needles {
            assert!(msg.contains(n), "{file}: {msg:?} lacks {n:?}");
        }
    }
    assert!(vdb::read_grid(&fixture("instanced"), "density").is_ok());
}

/// A file header followed by `rest`: magic, format `version`, library 10.0, offsets, UUID.
fn header(version: u32, rest: &[u8]) -> Vec<u8> {
    let mut b = 0x5644_4220i64.to_le_bytes().to_vec();
    b.extend(version.to_le_bytes());
    b.extend(10u32.to_le_bytes());
    b.extend(0u32.to_le_bytes());
    b.push(1);
    b.extend([b'0'; 36]);
    b.extend(rest);
    b
}

fn write_tmp(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kiri-vdb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn bad_headers_and_absurd_sizes_are_errors_naming_the_field() {
    let mut count_then_grids = 0u32.to_le_bytes().to_vec();
    count_then_grids.extend(i32::MAX.to_le_bytes());
    let mut huge_string = 0u32.to_le_bytes().to_vec();
    huge_string.extend(1i32.to_le_bytes());
    huge_string.extend(u32::MAX.to_le_bytes());
    huge_string.extend([0; 40]);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.vdb", vec![], "too short to be an OpenVDB file"),
        ("magic.vdb", b"VDB\0\0\0\0\0rest of it".to_vec(), "wrong magic number"),
        ("old.vdb", header(220, &[]), "file format version 220 is not supported"),
        ("future.vdb", header(300, &[]), "file format version 300 is not supported"),
        ("metadata.vdb", header(224, &u32::MAX.to_le_bytes()), "file metadata"),
        ("grids.vdb", header(224, &count_then_grids), "grid descriptors"),
        ("name.vdb", header(224, &huge_string), "grid name needs 4294967295 bytes"),
    ];
    for (name, bytes, needle) in cases {
        let path = write_tmp(name, &bytes);
        let msg = vdb::list_grids(&path).expect_err(name).to_string();
        assert!(msg.contains(needle) && msg.contains(name), "{name}: {msg}");
        assert!(msg.contains("byte offset"), "{name}: {msg}");
    }
    let missing = vdb::read_grid(Path::new("no/such/file.vdb"), "density").unwrap_err();
    assert!(matches!(missing, VdbError::Io { .. }) && missing.to_string().contains("no/such/file.vdb"));
}

#[test]
fn truncated_and_bit_flipped_fixtures_never_panic() {
    // Truncation at any offset must fail (the descriptors' offsets and every field are
    // checked); a flipped bit may still be a valid file (a value changed), but never a panic.
    // In memory: the binary's handling of broken files is checked below.
    let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
    for name in
        ["small_zip_f32", "small_blosc_f16", "small_mask_f32", "small_none_f16", "sparse_tiles", "multi"]
    {
        let path = fixture(name);
        let bytes = std::fs::read(&path).unwrap();
        for n in (0..bytes.len()).filter(|&n| n < 2000 || n % 7 == 0) {
            let e = vdb::list_grids_from_bytes(&bytes[..n], &path).expect_err(&format!("{name} cut at {n}"));
            assert!(e.to_string().contains(&format!("{name}.vdb")), "{e}");
        }
        for _ in 0..2000 {
            let mut flipped = bytes.clone();
            let at = rng.random_range(0..bytes.len());
            flipped[at] ^= 1 << rng.random_range(0..8);
            let _ = vdb::list_grids_from_bytes(&flipped, &path);
            let _ = vdb::read_grid_from_bytes(&flipped, &path, "density");
        }
    }
}

fn kiri_info(path: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_kiri")).arg("info").arg(path).output().expect("kiri runs")
}

#[test]
fn kiri_info_describes_vdb_and_vol_files() {
    let o = kiri_info(&fixture("multi"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    for needle in [
        "3 grid(s)",
        "grid 'temperature'",
        "grid 'density'",
        "Tree_float_5_4_3 (32-bit)",
        "codec       blosc + active mask",
        "active      4196088 voxels",
        "index box   [2, 0, 0] .. [255, 255, 127]",
        "value range [350, 1000]",
        "Tree_vec3s_5_4_3",
        "memory",
    ] {
        assert!(out.contains(needle), "{needle:?} missing from:\n{out}");
    }
    let vol = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba-3x4x5.vol");
    let o = kiri_info(&vol);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("3 x 4 x 5 = 60") && out.contains("memory      240 bytes"), "{out}");
}

#[test]
fn kiri_info_on_broken_files_fails_cleanly() {
    let bytes = std::fs::read(fixture("small_zip_f16")).unwrap();
    let mut flipped = bytes.clone();
    flipped[9] ^= 0x40; // the file format version
    let cases = [
        write_tmp("broken-cut.vdb", &bytes[..bytes.len() / 2]),
        write_tmp("broken-head.vdb", &bytes[..20]),
        write_tmp("broken-version.vdb", &flipped),
        write_tmp("broken-text.vdb", b"not a volume at all"),
        PathBuf::from("no-such-file.vdb"),
    ];
    for path in &cases {
        let o = kiri_info(path);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{}: accepted", path.display());
        assert!(err.starts_with("error: ") && !err.contains("panicked"), "{}: {err}", path.display());
        let file_name = path.file_name().unwrap().to_str().unwrap();
        assert!(err.contains(file_name), "{err}");
    }
    // Truncations spread over the file always fail; bit flips may pass (a value changed) but
    // the process ends by itself either way, with an error message when it fails.
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    for k in 1..16 {
        let path = write_tmp("broken-many.vdb", &bytes[..bytes.len() * k / 16]);
        let o = kiri_info(&path);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            o.status.code() == Some(1) && err.starts_with("error: ") && !err.contains("panicked"),
            "cut {k}/16: {err}"
        );
    }
    for _ in 0..15 {
        let mut flipped = bytes.clone();
        let at = rng.random_range(0..bytes.len());
        flipped[at] ^= 1 << rng.random_range(0..8);
        let o = kiri_info(&write_tmp("broken-flip.vdb", &flipped));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.code().is_some() && !err.contains("panicked"), "flip at {at}: {err}");
        assert!(o.status.success() || err.starts_with("error: "), "flip at {at}: {err}");
    }
}

/// A one-leaf file written by hand, without grid offsets (so grids are read in sequence):
/// zlib + active-mask compression, a fully active leaf at the origin whose zlib chunk holds
/// `leaf_values` floats where OpenVDB would write 512.
fn one_leaf_file(leaf_values: usize) -> Vec<u8> {
    use std::io::Write;
    let zlib = |bytes: &[u8]| {
        let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        e.write_all(bytes).unwrap();
        let z = e.finish().unwrap();
        let mut chunk = (z.len() as i64).to_le_bytes().to_vec();
        chunk.extend(z);
        chunk
    };
    let string = |b: &mut Vec<u8>, s: &str| {
        b.extend((s.len() as u32).to_le_bytes());
        b.extend(s.as_bytes());
    };
    let mut b = 0x5644_4220i64.to_le_bytes().to_vec();
    for v in [224u32, 10, 0] {
        b.extend(v.to_le_bytes());
    }
    b.push(0); // no grid offsets
    b.extend([b'0'; 36]);
    b.extend(0u32.to_le_bytes()); // file metadata
    b.extend(1i32.to_le_bytes()); // grid count
    string(&mut b, "density");
    string(&mut b, "Tree_float_5_4_3");
    string(&mut b, "");
    b.extend([0u8; 24]); // offsets, unused
    b.extend(3u32.to_le_bytes()); // zip + active mask
    b.extend(0u32.to_le_bytes()); // grid metadata
    string(&mut b, "UniformScaleMap");
    for _ in 0..15 {
        b.extend(1.0f64.to_le_bytes());
    }
    b.extend(1i32.to_le_bytes()); // buffer count
    b.extend(0.0f32.to_le_bytes()); // background
    b.extend(0u32.to_le_bytes()); // root tiles
    b.extend(1u32.to_le_bytes()); // root children
    b.extend([0u8; 12]); // child origin
    for words in [512usize, 64] {
        // An internal node: child 0 present, no active tiles, no stored values.
        b.extend(1u64.to_le_bytes());
        b.extend(vec![0u8; 8 * (words - 1)]);
        b.extend(vec![0u8; 8 * words]);
        b.push(0);
        b.extend(zlib(&[]));
    }
    b.extend([0xffu8; 64]); // leaf topology: all active
    b.extend([0xffu8; 64]); // leaf buffer: its mask again
    b.push(0);
    let values: Vec<u8> = (0..leaf_values).flat_map(|i| (i as f32 * 0.5).to_le_bytes()).collect();
    b.extend(zlib(&values));
    b
}

#[test]
fn a_zlib_leaf_must_inflate_to_exactly_512_values() {
    let path = Path::new("one-leaf.vdb");
    let tree = vdb::read_grid_from_bytes(&one_leaf_file(512), path, "density").unwrap();
    assert_eq!(tree.leaves.len(), 1);
    assert_eq!(tree.leaves[0].values[511], 255.5);
    assert_eq!(tree.active_voxel_count(), 512);
    for (values, needle) in [
        (1024, "more than the 2048 bytes expected"),
        (4096 * 64, "more than"),
        (300, "1200 bytes where 2048"),
    ] {
        let e = vdb::read_grid_from_bytes(&one_leaf_file(values), path, "density").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains(needle) && msg.contains("one-leaf.vdb") && msg.contains("grid 'density'"),
            "{values}: {msg}"
        );
    }
}

/// The same density as a `.vdb` (this reader, sparse storage) and as a Mitsuba `.vol` (written
/// from the same voxels, read back by the `.vol` reader, dense storage), for a dense block and for
/// a sparse grid with tiles: lookups agree at random points — exactly for nearest; for trilinear
/// exactly away from the outer half voxel at the box faces, where the sparse grid blends towards
/// its background and the dense one clamps — and renders agree per pixel (Šidák z-tests,
/// α = 0.01 over both files).
#[test]
fn the_same_density_as_vol_and_vdb_agrees() {
    use kiri::camera::{Camera, Projection};
    use kiri::color::Rgb;
    use kiri::density::{DensityField, Lookup, SparseGrid, read_vol, write_vol};
    use kiri::free_path::{FirstFlight, FreePathModel};
    use kiri::geometry::{Aabb, Vec3};
    use kiri::integrator::{IntegratorKind, PathOptions, RenderSettings, StopCondition, render};
    use kiri::light::Light;
    use kiri::majorant::{MajorantKind, MajorantSpec};
    use kiri::phase::PhaseFunction;
    use kiri::scene::Scene;
    use kiri::stats::{TestFamily, z_test};
    use kiri::tracking::Medium;
    use kiri::tracking::TrackedMedium;
    use std::sync::Arc;

    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-vol-vs-vdb");
    std::fs::create_dir_all(&dir).unwrap();
    let (side, spp) = (8u32, 256u32);
    let names = ["small_zip_f32", "sparse_tiles"];
    let mut family = TestFamily::new(0.01, names.len() * (side * side) as usize * 3);
    for name in names {
        // The fixtures hold a signed test function; a density is its magnitude.
        let mut tree = vdb::read_grid(&fixture(name), "density").unwrap();
        tree.background = tree.background.abs();
        tree.leaves.iter_mut().for_each(|l| l.values.iter_mut().for_each(|v| *v = v.abs()));
        tree.tiles.iter_mut().for_each(|t| t.value = t.value.abs());
        // A 4096³ root tile is beyond the sparse grid's flat table (and a dense copy): keep
        // the tiles of 8³ and 128³.
        tree.tiles.retain(|t| t.size < 4096);
        if name == "sparse_tiles" {
            assert!(tree.tiles.iter().any(|t| t.size == 128 && t.active), "{name} keeps a 128³ tile");
        }
        let sparse = Arc::new(SparseGrid::from_tree(&tree).unwrap());
        let (sparse_field, frame) =
            DensityField::placed_sparse(sparse.clone(), glam::DAffine3::IDENTITY, 1.0, Lookup::Nearest)
                .unwrap();
        assert!(frame.is_none(), "{name}: the fixtures' maps are axis-aligned");
        let b = sparse_field.bounds();
        let vol_path = dir.join(format!("{name}.vol"));
        let bbox = [b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z];
        write_vol(&vol_path, &sparse.to_dense().unwrap(), bbox).unwrap();
        let vol = Arc::new(read_vol(&vol_path).unwrap());
        let res = vol.res();
        let voxel = b.extent() / Vec3::new(res[0] as f32, res[1] as f32, res[2] as f32);
        let fields = |lookup| {
            let s = DensityField::sparse(b, 1.0, sparse.clone(), lookup).unwrap();
            let d = DensityField::grid(b, 1.0, (*vol).clone(), lookup).unwrap();
            (s, d)
        };
        // Lookups.
        let mut rng = rand_pcg::Pcg32::seed_from_u64(5);
        for lookup in [Lookup::Nearest, Lookup::Trilinear] {
            let (s, d) = fields(lookup);
            let inner = Aabb::new(b.min + voxel, b.max - voxel);
            for _ in 0..20_000 {
                let u = Vec3::new(rng.random(), rng.random(), rng.random());
                let p = if lookup == Lookup::Nearest {
                    b.min + u * b.extent()
                } else {
                    inner.min + u * inner.extent()
                };
                assert_eq!(s.tau(p), d.tau(p), "{name} {lookup} at {p}");
            }
        }
        // Renders: the medium seen whole, under a constant sky.
        let c = 0.5 * (b.min + b.max);
        let camera = Camera::look_at(
            c + Vec3::new(0.3, 0.4, 3.0) * b.extent().max_element(),
            c,
            Vec3::Y,
            Projection::Perspective { fov_deg: 25.0 },
            side,
            side,
        )
        .unwrap();
        let (s, d) = fields(Lookup::Trilinear);
        // Optical thickness of a few across the box, whatever its size and values.
        let k = 3.0 / (d.tau_max().max(1e-6) * b.extent().max_element());
        let scene = |f: &DensityField| {
            let f = DensityField::new(f.bounds(), k, f.source().clone()).unwrap();
            let spec = MajorantSpec::new(MajorantKind::GridA);
            Scene::box_medium(
                camera,
                TrackedMedium::around(
                    Medium::new(f, FreePathModel::Gamma2, FirstFlight::Reciprocal, spec).unwrap(),
                ),
                Rgb::splat(0.8),
                PhaseFunction::HenyeyGreenstein { g: 0.0 },
                Light::Constant(Rgb::ONE),
            )
        };
        let settings = |seed| RenderSettings {
            stop: StopCondition::Spp(spp),
            seed,
            threads: 0,
            integrator: IntegratorKind::VolPath,
            path: PathOptions::default(),
        };
        let a = render(&scene(&s), &settings(1)).unwrap();
        let z = render(&scene(&d), &settings(2)).unwrap();
        for (i, (pa, pz)) in a.film.pixels.iter().zip(&z.film.pixels).enumerate() {
            let (ma, mz, va, vz) = (pa.mean(), pz.mean(), pa.variance_of_mean(), pz.variance_of_mean());
            for ch in 0..3 {
                family.check(
                    &format!("{name} pixel {i} ch {ch}: {:.4} vs {:.4}", ma[ch], mz[ch]),
                    z_test(ma[ch] - mz[ch], (va[ch] + vz[ch]).sqrt(), 0.0),
                );
            }
        }
    }
    family.finish();
}
