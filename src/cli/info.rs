//! `kiri info FILE`: what a volume file holds and what Kiri will spend on it — grids, value
//! type, codec, active voxels, index and world bounds, value range and memory — for OpenVDB
//! `.vdb` and Mitsuba `.vol` files. `--bench` measures the `.vdb` load rate.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::density::vdb::{self, GridInfo, NODE_CASES};
use crate::density::{VoxelTree, read_vol};

/// Arguments of `kiri info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// An OpenVDB (`.vdb`) or Mitsuba 3 (`.vol`) volume file.
    pub file: PathBuf,
    /// Also measure reading the grid named by `--grid` (best of `--repeats`): active voxels
    /// per second and file megabytes per second.
    #[arg(long)]
    pub bench: bool,
    /// The grid `--bench` reads.
    #[arg(long, default_value = "density")]
    pub grid: String,
    /// How many times `--bench` reads the grid.
    #[arg(long, default_value_t = 5)]
    pub repeats: u32,
}

/// Runs the subcommand.
pub fn run(args: InfoArgs) -> Result<()> {
    match args.file.extension().and_then(|e| e.to_str()) {
        Some("vol") => vol_info(&args.file),
        Some("vdb") => {
            vdb_info(&args.file)?;
            if args.bench {
                bench(&args.file, &args.grid, args.repeats)?;
            }
            Ok(())
        }
        _ => bail!("{}: expected a .vdb (OpenVDB) or .vol (Mitsuba 3) file", args.file.display()),
    }
}

fn vol_info(path: &Path) -> Result<()> {
    let grid = read_vol(path)?;
    let [x, y, z] = grid.res();
    let min = grid.data().iter().copied().fold(f32::INFINITY, f32::min);
    println!("{}: Mitsuba 3 volume, float32, 1 channel", path.display());
    println!("  voxels      {x} x {y} x {z} = {} (dense: all are stored)", x * y * z);
    println!("  value range [{min}, {}]", grid.max());
    println!("  memory      {} bytes (Kiri's dense grid)", grid.bytes());
    Ok(())
}

fn vdb_info(path: &Path) -> Result<()> {
    let grids = vdb::list_grids(path)?;
    println!("{}: OpenVDB, {} grid(s)", path.display(), grids.len());
    for grid in &grids {
        print_grid(grid);
    }
    Ok(())
}

fn print_grid(g: &GridInfo) {
    let precision = if g.half { "16-bit half" } else { "32-bit" };
    println!("grid '{}'", g.name);
    println!("  type        {} ({precision})", g.tree_type);
    println!("  codec       {}", g.compression);
    println!("  transform   {}", g.transform);
    if let Some(parent) = &g.instance_of {
        println!("  instance of '{parent}' (shares its tree; not readable by Kiri)");
    }
    let Some(c) = &g.contents else {
        if g.instance_of.is_none() {
            println!("  (not a float grid: not readable as a density)");
        }
        return;
    };
    println!("  background  {}", c.background);
    println!("  active      {} voxels", c.active_voxels);
    println!("  leaves      {}", c.leaves);
    println!(
        "  tiles       {} root (4096^3), {} of 128^3, {} of 8^3",
        c.tiles.root, c.tiles.upper, c.tiles.lower
    );
    match (c.index_bounds, c.world_bounds) {
        (Some((lo, hi)), Some((wlo, whi))) => {
            println!("  index box   [{}, {}, {}] .. [{}, {}, {}]", lo.x, lo.y, lo.z, hi.x, hi.y, hi.z);
            println!("  world box   [{}, {}, {}] .. [{}, {}, {}]", wlo.x, wlo.y, wlo.z, whi.x, whi.y, whi.z);
        }
        _ => println!("  index box   (no active voxels)"),
    }
    if let Some((lo, hi)) = c.value_range {
        println!("  value range [{lo}, {hi}] (active voxels)");
    }
    let cases: Vec<String> = c
        .node_cases
        .iter()
        .zip(NODE_CASES)
        .filter(|(n, _)| **n > 0)
        .map(|(n, name)| format!("{name} x{n}"))
        .collect();
    println!("  node values {}", cases.join(", "));
    let bytes = sparse_bytes_estimate(c.leaves, c.tiles.root + c.tiles.upper + c.tiles.lower);
    println!(
        "  memory      ~{bytes} bytes (estimate: leaves and tiles as read; sparse storage not yet wired)"
    );
}

/// Memory of the grid in Kiri, estimated from the leaf and tile counts as the [`VoxelTree`]
/// holds them (a boxed 8³ value array plus mask and origin per leaf, one record per tile).
///
/// The lead replaces this with `SparseGrid::from_tree(&tree).bytes()` once the sparse storage
/// lands (it needs the tree: `vdb::read_grid`).
fn sparse_bytes_estimate(leaves: u64, tiles: u64) -> u64 {
    let per_leaf = std::mem::size_of::<crate::density::Leaf>() + std::mem::size_of::<[f32; 512]>();
    leaves * per_leaf as u64 + tiles * std::mem::size_of::<crate::density::Tile>() as u64
}

fn bench(path: &Path, grid: &str, repeats: u32) -> Result<()> {
    if repeats == 0 {
        bail!("--repeats must be positive");
    }
    // Best of `repeats` for the whole read and, separately, for its two parts: reading the
    // bytes (from the page cache after the first time) and decoding them.
    let (mut whole, mut load, mut decode) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut tree: Option<VoxelTree> = None;
    for _ in 0..repeats {
        let start = Instant::now();
        tree = Some(vdb::read_grid(path, grid)?);
        whole = whole.min(start.elapsed().as_secs_f64());
        let start = Instant::now();
        let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        load = load.min(start.elapsed().as_secs_f64());
        let start = Instant::now();
        vdb::read_grid_from_bytes(&bytes, path, grid)?;
        decode = decode.min(start.elapsed().as_secs_f64());
    }
    let tree = tree.expect("repeats > 0");
    let file_mb = std::fs::metadata(path)?.len() as f64 / 1e6;
    let active = tree.active_voxel_count() as f64;
    let leaf_voxels = (tree.leaves.len() * 512) as f64;
    println!(
        "bench read_grid('{grid}'), best of {repeats}, {} threads: {:.1} ms = {:.1} M active voxels/s \
         ({:.1} M leaf voxels/s, {:.0} MB/s of file); of which reading the file {:.1} ms, decoding {:.1} ms \
         ({:.1} M leaf voxels/s)",
        rayon::current_num_threads(),
        whole * 1e3,
        active / whole / 1e6,
        leaf_voxels / whole / 1e6,
        file_mb / whole,
        load * 1e3,
        decode * 1e3,
        leaf_voxels / decode / 1e6,
    );
    Ok(())
}
