//! OpenVDB `.vdb` files, as OpenVDB 10–12 write them (file format 222–225), read into a
//! [`VoxelTree`]: float grids (`Tree_float_5_4_3`) saved as 32-bit or half floats, with no
//! codec, zlib or Blosc, and OpenVDB's per-node inactive-value compression.
//!
//! Kiri reads the format itself rather than through the `vdb-rs` crate: that crate panics on
//! transforms other than the uniform-scale ones (`panic!`/`todo!` in its reader), unwraps
//! inside its parser, and pins an older glam. The layout, from OpenVDB's `io/Archive.cc`,
//! `io/File.cc` and `io/GridDescriptor.cc`:
//!
//! - header: magic `0x56444220` (8 bytes), file format version, library major and minor
//!   version, a byte saying whether grid offsets are stored, a 36-character UUID;
//! - the file's metadata (a `MetaMap`, skipped by `read_metadata`), the grid count;
//! - per grid: a descriptor (unique name, tree type — with `_HalfFloat` appended for half
//!   storage — instance parent, and three `i64` offsets: grid start, buffers start, grid end),
//!   then at the grid start: compression flags, the grid's metadata, its transform, the tree's
//!   topology and its buffers.
//!
//! Every length and count is checked against the bytes left before anything is allocated, and
//! every problem is a [`VdbError`] naming the file, the grid and the byte offset.

mod blosc;
mod codec;
mod cursor;
mod error;
mod transform;
mod tree;

use std::path::Path;

use glam::{DVec3, IVec3};

pub use codec::{Compression, NODE_CASES};
pub use error::VdbError;
pub use transform::GridTransform;
pub use tree::TileCounts;

use cursor::Cursor;
use error::Malformed;

use super::voxel_tree::VoxelTree;

/// OpenVDB's magic number, the first 8 bytes of every file.
const MAGIC: i64 = 0x5644_4220;
/// The oldest file format read: 222 stores compression per grid (OpenVDB ≥ 3.0).
pub const MIN_FILE_VERSION: u32 = 222;
/// The newest file format read (OpenVDB 11 and 12 write 225, OpenVDB 10 writes 224).
pub const MAX_FILE_VERSION: u32 = 225;
/// The tree type of a float grid.
pub const FLOAT_TREE: &str = "Tree_float_5_4_3";
const HALF_SUFFIX: &str = "_HalfFloat";
/// Separates a grid's name from the number OpenVDB appends to make duplicate names unique.
const UNIQUE_NAME_SEPARATOR: char = '\u{1e}';

/// What a file holds in one grid.
#[derive(Clone, Debug, PartialEq)]
pub struct GridInfo {
    /// The grid's name (without OpenVDB's uniqueness suffix).
    pub name: String,
    /// The tree type, e.g. `Tree_float_5_4_3`.
    pub tree_type: String,
    /// Whether values are stored as 16-bit half floats.
    pub half: bool,
    /// The grid's compression flags (codec and active-mask compression).
    pub compression: Compression,
    /// The grid's transform.
    pub transform: GridTransform,
    /// The grid whose tree this one shares, when it is an instance.
    pub instance_of: Option<String>,
    /// The tree's contents: `None` for grids Kiri cannot read (other value types, instances).
    pub contents: Option<TreeSummary>,
}

/// A float tree's contents.
#[derive(Clone, Debug, PartialEq)]
pub struct TreeSummary {
    /// The value of every voxel outside leaves and tiles.
    pub background: f32,
    /// Active voxels, in leaves and active tiles.
    pub active_voxels: u64,
    /// 8³ leaves.
    pub leaves: u64,
    /// Tiles kept per level (active, or inactive with a value other than the background).
    pub tiles: TileCounts,
    /// Inclusive index bounds of the active voxels.
    pub index_bounds: Option<(IVec3, IVec3)>,
    /// World-space box around the eight corners of the index bounds (voxel centres).
    pub world_bounds: Option<(DVec3, DVec3)>,
    /// Smallest and largest active value.
    pub value_range: Option<(f32, f32)>,
    /// Nodes (internal and leaf) per per-node compression case, indexed like [`NODE_CASES`].
    pub node_cases: [u64; 7],
}

/// Reads the float grid named `name` (`density` by default in Kiri's scenes).
pub fn read_grid(path: &Path, name: &str) -> Result<VoxelTree, VdbError> {
    let bytes = std::fs::read(path).map_err(|source| VdbError::Io { path: path.into(), source })?;
    read_grid_from_bytes(&bytes, path, name)
}

/// Lists every grid of the file; float grids are read in full to count and bound them.
pub fn list_grids(path: &Path) -> Result<Vec<GridInfo>, VdbError> {
    let bytes = std::fs::read(path).map_err(|source| VdbError::Io { path: path.into(), source })?;
    list_grids_from_bytes(&bytes, path)
}

/// [`read_grid`] on a file already in memory; `path` only names it in errors.
pub fn read_grid_from_bytes(bytes: &[u8], path: &Path, name: &str) -> Result<VoxelTree, VdbError> {
    let file = parse_file(bytes).map_err(|m| m.into_error(path, None))?;
    let Some(grid) = file.grids.iter().find(|g| g.name == name) else {
        return Err(VdbError::GridNotFound {
            path: path.into(),
            name: name.into(),
            available: file.grids.iter().map(|g| format!("'{}' ({})", g.name, g.tree_type)).collect(),
        });
    };
    let (tree, _) = read_contents(bytes, grid).map_err(|e| e.into_error(path, &grid.name))?;
    Ok(tree)
}

/// [`list_grids`] on a file already in memory; `path` only names it in errors.
pub fn list_grids_from_bytes(bytes: &[u8], path: &Path) -> Result<Vec<GridInfo>, VdbError> {
    let file = parse_file(bytes).map_err(|m| m.into_error(path, None))?;
    let mut infos = Vec::with_capacity(file.grids.len());
    for grid in &file.grids {
        let contents = match read_contents(bytes, grid) {
            Ok((tree, summary)) => Some(summarize(&tree, summary, &grid.transform)),
            Err(ContentError::Unsupported(_)) => None,
            Err(e @ ContentError::Malformed(_)) => return Err(e.into_error(path, &grid.name)),
        };
        infos.push(GridInfo {
            name: grid.name.clone(),
            tree_type: grid.tree_type.clone(),
            half: grid.half,
            compression: grid.compression,
            transform: grid.transform.clone(),
            instance_of: grid.instance_of.clone(),
            contents,
        });
    }
    Ok(infos)
}

/// A grid's descriptor and everything before its tree.
struct GridHeader {
    name: String,
    tree_type: String,
    half: bool,
    instance_of: Option<String>,
    compression: Compression,
    transform: GridTransform,
    /// Where the tree's topology starts.
    tree_pos: usize,
    /// Where the buffers start and the grid ends, when the file stores offsets.
    block_pos: Option<usize>,
    end_pos: Option<usize>,
}

struct ParsedFile {
    grids: Vec<GridHeader>,
}

/// Parses the header and every grid's descriptor, metadata and transform.
fn parse_file(bytes: &[u8]) -> Result<ParsedFile, Malformed> {
    let mut cur = Cursor::new(bytes, 0);
    let magic = cur.i64("magic number").map_err(|_| Malformed::at(0, "too short to be an OpenVDB file"))?;
    if magic != MAGIC {
        return Err(Malformed::at(0, "wrong magic number: not an OpenVDB file"));
    }
    let version = cur.u32("file format version")?;
    if !(MIN_FILE_VERSION..=MAX_FILE_VERSION).contains(&version) {
        return Err(Malformed::at(
            8,
            format!(
                "file format version {version} is not supported (Kiri reads {MIN_FILE_VERSION}-{MAX_FILE_VERSION}, \
                 as written by OpenVDB 3 to 12)"
            ),
        ));
    }
    let _library_major = cur.u32("library major version")?;
    let _library_minor = cur.u32("library minor version")?;
    let has_offsets = match cur.u8("grid offsets flag")? {
        0 => false,
        1 => true,
        b => return Err(Malformed::at(cur.pos() - 1, format!("grid offsets flag is {b}, not 0 or 1"))),
    };
    cur.take(36, "file UUID")?;
    read_metadata(&mut cur, "file metadata")?;
    let count = cur.i32("grid count")?;
    if count < 0 {
        return Err(Malformed::at(cur.pos() - 4, format!("negative grid count {count}")));
    }
    // A descriptor is at least three empty strings and three offsets.
    cur.check_fits(count as u64, 36, "grid descriptors")?;
    let mut grids = Vec::with_capacity(count as usize);
    for _ in 0..count {
        let descriptor_at = cur.pos();
        let unique_name = cur.string("grid name")?;
        let name = unique_name.split(UNIQUE_NAME_SEPARATOR).next().unwrap_or_default().to_owned();
        let mut tree_type = cur.string("grid type")?;
        let half = tree_type.ends_with(HALF_SUFFIX);
        if half {
            tree_type.truncate(tree_type.len() - HALF_SUFFIX.len());
        }
        let parent = cur.string("instance parent name")?;
        let instance_of = (!parent.is_empty())
            .then(|| parent.split(UNIQUE_NAME_SEPARATOR).next().unwrap_or_default().to_owned());
        let offsets = [cur.i64("grid offset")?, cur.i64("buffers offset")?, cur.i64("grid end offset")?];
        let positions = if has_offsets {
            let mut p = offsets.map(|o| usize::try_from(o).ok().filter(|&o| o <= bytes.len()));
            if instance_of.is_some() {
                // An instance has no buffers; OpenVDB leaves its buffer offset at 0.
                p[1] = p[2];
            }
            match p {
                [Some(g), Some(b), Some(e)] if g == cur.pos() && g <= b && b <= e => Some((b, e)),
                _ => {
                    return Err(Malformed::at(
                        descriptor_at,
                        format!(
                            "grid '{name}': offsets {offsets:?} do not fit the file's {} bytes",
                            bytes.len()
                        ),
                    ));
                }
            }
        } else {
            None
        };
        let in_grid = |m: Malformed| Malformed::at(m.offset, format!("grid '{name}': {}", m.problem));
        let flags_at = cur.pos();
        let compression = Compression::checked(cur.u32("compression flags").map_err(in_grid)?, flags_at)
            .map_err(in_grid)?;
        read_metadata(&mut cur, "grid metadata").map_err(in_grid)?;
        let transform = transform::read_transform(&mut cur).map_err(in_grid)?;
        let header = GridHeader {
            name: name.clone(),
            tree_type,
            half,
            instance_of,
            compression,
            transform,
            tree_pos: cur.pos(),
            block_pos: positions.map(|p| p.0),
            end_pos: positions.map(|p| p.1),
        };
        match header.end_pos {
            Some(end) => cur = Cursor::new(bytes, end),
            None if header.instance_of.is_some() => {}
            None if header.tree_type == FLOAT_TREE => {
                // Without offsets the next grid starts where this tree ends.
                tree::read_tree(&mut cur, compression, half, None).map_err(in_grid)?;
            }
            None => {
                return Err(Malformed::at(
                    header.tree_pos,
                    format!(
                        "grid '{name}' of type {} cannot be skipped in a file without grid offsets",
                        header.tree_type
                    ),
                ));
            }
        }
        grids.push(header);
    }
    Ok(ParsedFile { grids })
}

/// Skips a `MetaMap`: a count, then per entry a name, a type name and a sized value.
fn read_metadata(cur: &mut Cursor, what: &str) -> Result<(), Malformed> {
    let count = cur.u32(&format!("{what} count"))?;
    // Each entry is at least two empty strings and a value size.
    cur.check_fits(count as u64, 12, what)?;
    for _ in 0..count {
        cur.string(&format!("{what} name"))?;
        cur.string(&format!("{what} type"))?;
        let size = cur.u32(&format!("{what} value size"))? as usize;
        cur.take(size, &format!("{what} value"))?;
    }
    Ok(())
}

enum ContentError {
    Unsupported(String),
    Malformed(Malformed),
}

impl ContentError {
    fn into_error(self, path: &Path, grid: &str) -> VdbError {
        match self {
            ContentError::Unsupported(problem) => {
                VdbError::Unsupported { path: path.into(), grid: grid.into(), problem }
            }
            ContentError::Malformed(m) => m.into_error(path, Some(grid)),
        }
    }
}

/// Reads a grid's tree, when it is a float tree of its own.
fn read_contents(bytes: &[u8], grid: &GridHeader) -> Result<(VoxelTree, Extra), ContentError> {
    if let Some(parent) = &grid.instance_of {
        return Err(ContentError::Unsupported(format!(
            "an instance sharing the tree of grid '{parent}' (instanced grids are not supported; read '{parent}')"
        )));
    }
    if grid.tree_type != FLOAT_TREE {
        return Err(ContentError::Unsupported(format!(
            "tree type {} is not supported: a density must be a float grid ({FLOAT_TREE})",
            grid.tree_type
        )));
    }
    let mut cur = Cursor::new(bytes, grid.tree_pos);
    let read = tree::read_tree(&mut cur, grid.compression, grid.half, grid.block_pos)
        .map_err(ContentError::Malformed)?;
    if let Some(end) = grid.end_pos
        && cur.pos() != end
    {
        return Err(ContentError::Malformed(
            cur.error(format!("grid's buffers end here but its descriptor says the grid ends at {end}")),
        ));
    }
    let tree = VoxelTree {
        name: grid.name.clone(),
        background: read.background,
        leaves: read.leaves,
        tiles: read.tiles,
        index_to_world: grid.transform.index_to_world,
    };
    Ok((tree, Extra { tiles: read.tile_counts, node_cases: read.node_cases }))
}

struct Extra {
    tiles: TileCounts,
    node_cases: [u64; 7],
}

fn summarize(tree: &VoxelTree, extra: Extra, transform: &GridTransform) -> TreeSummary {
    let index_bounds = tree.active_index_bounds();
    let world_bounds = index_bounds.map(|(lo, hi)| {
        let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
        let mut wlo = DVec3::splat(f64::INFINITY);
        let mut whi = DVec3::splat(f64::NEG_INFINITY);
        for corner in 0..8 {
            let c = DVec3::new(
                if corner & 1 == 0 { lo.x } else { hi.x },
                if corner & 2 == 0 { lo.y } else { hi.y },
                if corner & 4 == 0 { lo.z } else { hi.z },
            );
            let w = transform.index_to_world.transform_point3(c);
            wlo = wlo.min(w);
            whi = whi.max(w);
        }
        (wlo, whi)
    });
    let mut range: Option<(f32, f32)> = None;
    let mut widen = |v: f32| range = Some(range.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))));
    for leaf in &tree.leaves {
        for (offset, &v) in leaf.values.iter().enumerate() {
            if leaf.is_active(offset) {
                widen(v);
            }
        }
    }
    for tile in tree.tiles.iter().filter(|t| t.active) {
        widen(tile.value);
    }
    TreeSummary {
        background: tree.background,
        active_voxels: tree.active_voxel_count(),
        leaves: tree.leaves.len() as u64,
        tiles: extra.tiles,
        index_bounds,
        world_bounds,
        value_range: range,
        node_cases: extra.node_cases,
    }
}
