//! OpenVDB's `Tree_float_5_4_3` (`tree/RootNode.h`, `InternalNode.h`, `LeafNode.h`): a root
//! table of tiles and 32³ internal nodes (4096 voxels a side), each slot of which is a tile or
//! a 16³ internal node (128 a side), whose slots are tiles or 8³ leaves.
//!
//! The file stores the tree twice over: the *topology* (every node's masks and the internal
//! nodes' tile values, depth first) and then the *buffers* (each leaf's values, in the same
//! order, with the root's children sorted by origin as OpenVDB's `std::map` keeps them). Leaf
//! buffers are located sequentially — each compressed chunk is prefixed by its size — and
//! then decoded in parallel.

use glam::IVec3;
use rayon::prelude::*;

use super::codec::{self, Compression, NodeValues, Scratch};
use super::cursor::Cursor;
use super::error::Malformed;
use crate::density::voxel_tree::{LEAF_VOXELS, Leaf, Tile};

/// Voxels a side of a root-level tile (a 32³ node's extent).
pub const ROOT_TILE: i32 = 4096;
/// Voxels a side of a tile in a 32³ node (a 16³ node's extent).
pub const UPPER_TILE: i32 = 128;
/// Voxels a side of a tile in a 16³ node (a leaf's extent).
pub const LOWER_TILE: i32 = 8;

/// Tiles kept (active, or inactive with a value other than the background), per level.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TileCounts {
    /// Root-level tiles (4096³ voxels each).
    pub root: u64,
    /// Tiles of 32³ nodes (128³ voxels each).
    pub upper: u64,
    /// Tiles of 16³ nodes (8³ voxels each).
    pub lower: u64,
}

/// A tree as read: what [`crate::density::VoxelTree`] needs, and what the file's encoding was.
pub(crate) struct TreeRead {
    pub background: f32,
    pub leaves: Vec<Leaf>,
    pub tiles: Vec<Tile>,
    pub tile_counts: TileCounts,
    /// How many nodes (internal and leaf) used each per-node compression case.
    pub node_cases: [u64; 7],
}

struct LeafTopology {
    origin: IVec3,
    mask: [u64; 8],
}

struct Reader {
    compression: Compression,
    half: bool,
    background: f32,
    tiles: Vec<Tile>,
    tile_counts: TileCounts,
    node_cases: [u64; 7],
    scratch: Scratch,
}

/// Reads a float tree's topology and buffers. `block_pos`, when the file gives it, is where
/// the buffers must start.
pub(crate) fn read_tree(
    cur: &mut Cursor,
    compression: Compression,
    half: bool,
    block_pos: Option<usize>,
) -> Result<TreeRead, Malformed> {
    let buffers = cur.i32("tree buffer count")?;
    if buffers != 1 {
        return Err(Malformed::at(
            cur.pos() - 4,
            format!("tree buffer count {buffers} (only 1 is supported)"),
        ));
    }
    let background = cur.f32("background value")?;
    if !background.is_finite() {
        return Err(Malformed::at(cur.pos() - 4, format!("background value {background} is not finite")));
    }
    let mut r = Reader {
        compression,
        half,
        background,
        tiles: Vec::new(),
        tile_counts: TileCounts::default(),
        node_cases: [0; 7],
        scratch: Scratch::default(),
    };
    let num_tiles = cur.u32("root tile count")?;
    let num_children = cur.u32("root child count")?;
    cur.check_fits(num_tiles as u64, 17, "root tiles")?;
    cur.check_fits(num_children as u64, 12 + 2 * 4096, "root children")?;
    let mut keys = Vec::with_capacity((num_tiles + num_children) as usize);
    for _ in 0..num_tiles {
        let at = cur.pos();
        let origin = aligned(cur.coord("root tile origin")?, ROOT_TILE, at)?;
        let value = cur.f32("root tile value")?;
        let active = boolean(cur, "root tile active flag")?;
        keys.push(origin.to_array());
        r.tile(origin, ROOT_TILE, value, active, at)?;
    }
    let mut children: Vec<(IVec3, Vec<LeafTopology>)> = Vec::with_capacity(num_children as usize);
    for _ in 0..num_children {
        let at = cur.pos();
        let origin = aligned(cur.coord("root child origin")?, ROOT_TILE, at)?;
        keys.push(origin.to_array());
        let mut leaves = Vec::new();
        r.internal(cur, origin, 5, &mut leaves)?;
        children.push((origin, leaves));
    }
    keys.sort_unstable();
    if let Some(w) = keys.windows(2).find(|w| w[0] == w[1]) {
        return Err(cur.error(format!("two root entries at origin {:?}", w[0])));
    }
    if let Some(block) = block_pos
        && cur.pos() != block
    {
        return Err(
            cur.error(format!("topology ends here but the grid descriptor puts the buffers at {block}"))
        );
    }
    // OpenVDB writes (and reads) the buffers in the root table's order: sorted by origin.
    children.sort_by_key(|(origin, _)| origin.to_array());
    let topology: Vec<LeafTopology> = children.into_iter().flat_map(|(_, leaves)| leaves).collect();
    let mut located: Vec<(NodeValues, usize)> = Vec::with_capacity(topology.len());
    for leaf in &topology {
        cur.take(64, "leaf value mask")?;
        let at = cur.pos();
        let active = leaf.mask.iter().map(|w| w.count_ones() as usize).sum();
        let values = codec::locate(cur, compression, half, background, LEAF_VOXELS, active)?;
        r.node_cases[values.case as usize] += 1;
        located.push((values, at));
    }
    let leaves = topology
        .par_iter()
        .zip(located.par_iter())
        .map_init(Scratch::default, |scratch, (leaf, (values, at))| {
            let mut out = Box::new([0.0f32; LEAF_VOXELS]);
            values.decode(&leaf.mask, &mut out[..], scratch)?;
            if let Some(v) = out.iter().find(|v| !v.is_finite()) {
                return Err(Malformed::at(
                    *at,
                    format!("leaf at {} holds the non-finite value {v}", leaf.origin),
                ));
            }
            Ok(Leaf { origin: leaf.origin, values: out, active: leaf.mask })
        })
        .collect::<Result<Vec<Leaf>, Malformed>>()?;
    Ok(TreeRead { background, leaves, tiles: r.tiles, tile_counts: r.tile_counts, node_cases: r.node_cases })
}

impl Reader {
    /// Keeps a tile unless it is inactive background (which every unlisted voxel is anyway).
    fn tile(
        &mut self,
        origin: IVec3,
        size: i32,
        value: f32,
        active: bool,
        at: usize,
    ) -> Result<(), Malformed> {
        if !active && value.to_bits() == self.background.to_bits() {
            return Ok(());
        }
        if !value.is_finite() {
            return Err(Malformed::at(at, format!("tile at {origin} holds the non-finite value {value}")));
        }
        let count = match size {
            ROOT_TILE => &mut self.tile_counts.root,
            UPPER_TILE => &mut self.tile_counts.upper,
            _ => &mut self.tile_counts.lower,
        };
        *count += 1;
        self.tiles.push(Tile { origin, size, value, active });
        Ok(())
    }

    /// Reads the topology of an internal node of `2^log2dim` slots a side (5: 32³, 4: 16³).
    fn internal(
        &mut self,
        cur: &mut Cursor,
        origin: IVec3,
        log2dim: u32,
        leaves: &mut Vec<LeafTopology>,
    ) -> Result<(), Malformed> {
        let slots = 1usize << (3 * log2dim);
        let what = if log2dim == 5 { "32^3 node" } else { "16^3 node" };
        let child_mask = cur.mask(slots / 64, &format!("{what} child mask"))?;
        let value_mask = cur.mask(slots / 64, &format!("{what} value mask"))?;
        let at = cur.pos();
        let active = value_mask.iter().map(|w| w.count_ones() as usize).sum();
        let located = codec::locate(cur, self.compression, self.half, self.background, slots, active)?;
        self.node_cases[located.case as usize] += 1;
        let mut values = vec![0.0f32; slots];
        located.decode(&value_mask, &mut values, &mut self.scratch)?;
        let child_size = if log2dim == 5 { UPPER_TILE } else { LOWER_TILE };
        let bit = |mask: &[u64], n: usize| mask[n / 64] >> (n % 64) & 1 == 1;
        for (n, &value) in values.iter().enumerate() {
            let local = IVec3::new(
                (n >> (2 * log2dim)) as i32,
                ((n >> log2dim) & ((1 << log2dim) - 1)) as i32,
                (n & ((1 << log2dim) - 1)) as i32,
            );
            let slot_origin = origin + local * child_size;
            if !bit(&child_mask, n) {
                self.tile(slot_origin, child_size, value, bit(&value_mask, n), at)?;
            } else if log2dim == 5 {
                self.internal(cur, slot_origin, 4, leaves)?;
            } else {
                let mask = cur.mask(8, "leaf value mask")?;
                leaves.push(LeafTopology { origin: slot_origin, mask: mask.try_into().expect("8 words") });
            }
        }
        Ok(())
    }
}

fn aligned(c: [i32; 3], size: i32, at: usize) -> Result<IVec3, Malformed> {
    let v = IVec3::from(c);
    if c.iter().any(|x| x.rem_euclid(size) != 0) {
        return Err(Malformed::at(at, format!("origin {v} is not a multiple of {size}")));
    }
    Ok(v)
}

fn boolean(cur: &mut Cursor, what: &str) -> Result<bool, Malformed> {
    match cur.u8(what)? {
        0 => Ok(false),
        1 => Ok(true),
        b => Err(Malformed::at(cur.pos() - 1, format!("{what} is {b}, not 0 or 1"))),
    }
}
