//! The sparse grid against the dense one over the same voxels: lookups and region bounds, with
//! leaves only and with tiles at every level; bad trees are errors naming what is wrong.

use std::sync::Arc;

use glam::{DAffine3, IVec3};

use super::*;
use crate::density::voxel_tree::{LEAF_VOXELS, Leaf, Tile, VoxelTree};
use crate::density::{DensityField, Lookup, VoxelGrid};
use crate::geometry::{Aabb, Vec3};
use crate::sampler::Sampler;

/// A dense block with random values inside and a zero shell (its outermost voxels), so that the
/// dense grid's clamp at the faces and the sparse grid's background ring read the same zeros.
fn shelled_block(res: [usize; 3], seed: u64) -> VoxelGrid {
    let mut s = Sampler::new(seed, 0, 0);
    let n = res[0] * res[1] * res[2];
    let data = (0..n)
        .map(|i| {
            let c = [i % res[0], i / res[0] % res[1], i / (res[0] * res[1])];
            let shell = (0..3).any(|a| c[a] == 0 || c[a] == res[a] - 1);
            let v = 2.0 * s.next_f32();
            // Some exact zeros and a flat patch, as clouds have.
            if shell || v < 0.3 {
                0.0
            } else if c[0] < 4 {
                1.25
            } else {
                v
            }
        })
        .collect();
    VoxelGrid::new(res, data).unwrap()
}

fn random_point(s: &mut Sampler, b: Aabb) -> Vec3 {
    let u = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32());
    // A few points exactly on faces and corners, where clamping and rounding matter.
    let u = match (s.next_f32() * 8.0) as u32 {
        0 => u.round(),
        1 => Vec3::new(u.x.round(), u.y, u.z),
        _ => u,
    };
    b.min + u * b.extent()
}

#[test]
fn leaves_only_lookups_and_bounds_are_bit_identical_to_the_dense_grid() {
    let res = [21, 13, 30];
    let dense = shelled_block(res, 5);
    // An unaligned origin: leaves straddle the block's faces.
    let tree = tree_from_dense(&dense, IVec3::new(-13, 5, 250), 0.0, DAffine3::IDENTITY);
    let sparse = Arc::new(SparseGrid::from_tree(&tree).unwrap());
    assert_eq!(sparse.res(), res);
    let b = Aabb::new(Vec3::new(-1.0, 0.5, 2.0), Vec3::new(1.1, 1.8, 5.0));
    let mut s = Sampler::new(9, 0, 0);
    for lookup in [Lookup::Nearest, Lookup::Trilinear] {
        let d = DensityField::grid(b, 1.5, dense.clone(), lookup).unwrap();
        let f = DensityField::sparse(b, 1.5, sparse.clone(), lookup).unwrap();
        for _ in 0..20_000 {
            let p = random_point(&mut s, b);
            assert_eq!(d.tau(p).to_bits(), f.tau(p).to_bits(), "{lookup} at {p}");
        }
        for _ in 0..2_000 {
            let (p, q) = (random_point(&mut s, Aabb::UNIT), random_point(&mut s, Aabb::UNIT));
            let (lo, hi) = (p.min(q), p.max(q));
            assert_eq!(d.tau_max_in(lo, hi), f.tau_max_in(lo, hi), "{lookup} max over {lo} {hi}");
            assert_eq!(d.tau_min_in(lo, hi), f.tau_min_in(lo, hi), "{lookup} min over {lo} {hi}");
        }
        assert_eq!(d.tau_max(), f.tau_max());
    }
}

/// The truth of the tiled tree below, voxel by voxel.
fn tiled_value(i: IVec3) -> f32 {
    let inside = |lo: IVec3, size: i32| i.cmpge(lo).all() && i.cmplt(lo + IVec3::splat(size)).all();
    if inside(IVec3::new(128, 0, 0), 8) {
        1.1 // active leaf-sized tile
    } else if inside(IVec3::new(128, 8, 0), 8) {
        0.9 // a uniform leaf
    } else if inside(IVec3::new(128, 0, 8), 8) || inside(IVec3::new(128, 120, 120), 8) {
        // leaves with a value ramp
        0.01 * (i.x + 2 * i.y + 3 * i.z).rem_euclid(97) as f32
    } else if inside(IVec3::ZERO, 128) {
        0.7 // active 128³ tile
    } else if inside(IVec3::new(-4096, 0, 0), 4096) {
        0.3 // inactive root-level tile beside the active region
    } else {
        0.05 // background
    }
}

fn tiled_tree() -> VoxelTree {
    let leaf = |origin: IVec3, active: [u64; 8]| {
        let mut values = Box::new([0.0; LEAF_VOXELS]);
        for (o, v) in values.iter_mut().enumerate() {
            let o = o as i32;
            *v = tiled_value(origin + IVec3::new(o >> 6, (o >> 3) & 7, o & 7));
        }
        Leaf { origin, values, active }
    };
    let mut half = [0u64; 8];
    half[..4].fill(u64::MAX); // x < 4 active
    VoxelTree {
        name: "density".into(),
        background: 0.05,
        leaves: vec![
            leaf(IVec3::new(128, 8, 0), [u64::MAX; 8]),
            leaf(IVec3::new(128, 0, 8), half),
            leaf(IVec3::new(128, 120, 120), [u64::MAX; 8]),
        ],
        tiles: vec![
            Tile { origin: IVec3::new(128, 0, 0), size: 8, value: 1.1, active: true },
            Tile { origin: IVec3::ZERO, size: 128, value: 0.7, active: true },
            Tile { origin: IVec3::new(-4096, 0, 0), size: 4096, value: 0.3, active: false },
        ],
        index_to_world: DAffine3::IDENTITY,
    }
}

#[test]
fn tiles_at_every_level_read_as_the_dense_grid_with_its_ring() {
    let sparse = Arc::new(SparseGrid::from_tree(&tiled_tree()).unwrap());
    let res = sparse.res();
    assert_eq!(res, [136, 128, 128]);
    assert_eq!(sparse.active_lo(), IVec3::ZERO);
    // Bricks: the background, the three tile values and the uniform leaf are shared
    // constants; only the two ramp leaves are stored.
    assert_eq!(sparse.slot_counts(), (5, 2));
    // The dense comparison grid holds the ring too: virtual voxels −1 ..= res.
    let padded = res.map(|r| r + 2);
    let mut data = Vec::with_capacity(padded.iter().product());
    for z in -1..=res[2] as i32 {
        for y in -1..=res[1] as i32 {
            for x in -1..=res[0] as i32 {
                data.push(tiled_value(IVec3::new(x, y, z)));
            }
        }
    }
    let dense = VoxelGrid::new(padded, data).unwrap();
    // Every voxel, and max / min over index boxes, exactly.
    let mut s = Sampler::new(3, 0, 0);
    for _ in 0..3_000 {
        let n = IVec3::new(
            (s.next_f32() * (res[0] + 2) as f32) as i32 - 1,
            (s.next_f32() * (res[1] + 2) as f32) as i32 - 1,
            (s.next_f32() * (res[2] + 2) as f32) as i32 - 1,
        );
        assert_eq!(sparse.at(n), tiled_value(n), "voxel {n}");
        let m = (n + IVec3::new(1 + (s.next_f32() * 40.0) as i32, 3, (s.next_f32() * 9.0) as i32))
            .min(IVec3::from(res.map(|r| r as i32)));
        let (lo, hi) = (n.min(m), n.max(m));
        let (dlo, dhi) = ((lo + 1).as_uvec3(), (hi + 1).as_uvec3());
        let (dlo, dhi) = (dlo.to_array().map(|v| v as usize), dhi.to_array().map(|v| v as usize));
        assert_eq!(sparse.max_in(lo, hi), dense.max_in(dlo, dhi), "max {lo} {hi}");
        assert_eq!(sparse.min_in(lo, hi), dense.min_in(dlo, dhi), "min {lo} {hi}");
    }
    // Lookups against the padded dense grid over the widened box: the same voxels and weights
    // up to the rounding of the two boxes' coordinate maps.
    let b = Aabb::new(Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.36, 1.28, 1.28));
    let voxel = b.extent() / Vec3::new(136.0, 128.0, 128.0);
    let wide = Aabb::new(b.min - voxel, b.max + voxel);
    for lookup in [Lookup::Nearest, Lookup::Trilinear] {
        let d = DensityField::grid(wide, 1.0, dense.clone(), lookup).unwrap();
        let f = DensityField::sparse(b, 1.0, sparse.clone(), lookup).unwrap();
        for _ in 0..20_000 {
            // Nearest lookups near voxel faces may round to either side: keep clear of them.
            let p = random_point(&mut s, b);
            let g = (p - b.min) / voxel;
            if lookup == Lookup::Nearest && (g - g.round()).abs().min_element() < 1e-3 {
                continue;
            }
            let (a, c) = (d.tau(p), f.tau(p));
            assert!((a - c).abs() <= 1e-5, "{lookup} at {p}: dense {a} sparse {c}");
        }
    }
    // The ring is read at the faces: halfway between the last centre and the face, trilinear
    // gives ¾ of the tile and ¼ of the root tile beyond x = −1.
    let f = DensityField::sparse(b, 1.0, sparse.clone(), Lookup::Trilinear).unwrap();
    let p = Vec3::new(0.25 * voxel.x, 0.5 * 1.28, 0.5 * 1.28);
    assert!((f.tau(p) - (0.75 * 0.7 + 0.25 * 0.3)).abs() < 1e-5, "{}", f.tau(p));
}

#[test]
fn memory_follows_the_leaves_not_the_box() {
    let sparse = SparseGrid::from_tree(&tiled_tree()).unwrap();
    // 7 bricks of 2 KiB, a table of 19·18·18 blocks (−1 ..= 17 in x), and small change.
    let bricks = 7 * 2048 + 7 * 8;
    let table = 19 * 18 * 18 * 4;
    assert!(sparse.bytes() >= bricks + table && sparse.bytes() < bricks + table + 512, "{}", sparse.bytes());
    assert_eq!(sparse.active_voxels(), 128u64.pow(3) + 512 + 512 + 256 + 512);
}

#[test]
fn bad_trees_are_errors_naming_what_is_wrong() {
    let base = tiled_tree();
    let err = |t: &VoxelTree| SparseGrid::from_tree(t).unwrap_err().to_string();

    let mut t = base.clone();
    t.leaves[1].values[64 + 8 + 3] = f32::NAN; // voxel (129, 1, 11)
    assert!(err(&t).contains("voxel (129, 1, 11) holds NaN"), "{}", err(&t));
    let mut t = base.clone();
    t.tiles[1].value = -1.0;
    assert!(err(&t).contains("voxel (0, 0, 0) holds -1"), "{}", err(&t));
    let mut t = base.clone();
    t.background = f32::INFINITY;
    assert!(err(&t).contains("background inf"), "{}", err(&t));
    let mut t = base.clone();
    t.leaves.clear();
    t.tiles.retain(|t| !t.active);
    assert_eq!(err(&t), "grid 'density' has no active voxels: the medium would be empty");
    let mut t = base.clone();
    t.tiles.push(Tile { origin: IVec3::new(1 << 20, 1 << 20, 0), size: 8, value: 1.0, active: true });
    assert!(err(&t).contains("more than the 67108864 Kiri stores"), "{}", err(&t));
    // An active voxel at the edge of index space: its ring would not fit in i32.
    let mut t = base.clone();
    t.tiles.clear();
    t.leaves.truncate(1);
    t.leaves[0].origin = IVec3::new(i32::MIN, 0, 0);
    assert!(err(&t).contains("Kiri stores"), "{}", err(&t));
    let mut t = base.clone();
    t.leaves[0].origin = IVec3::new(129, 8, 0);
    assert!(err(&t).contains("leaf at [129, 8, 0] is not aligned"), "{}", err(&t));
    let mut t = base.clone();
    t.leaves[0].origin = IVec3::new(8, 8, 0); // inside the 128³ tile
    assert!(err(&t).contains("overlaps"), "{}", err(&t));
    let mut t = base.clone();
    t.tiles[0].size = 12;
    assert!(err(&t).contains("not an aligned multiple of 8"), "{}", err(&t));
    let mut t = base;
    t.index_to_world = DAffine3::from_scale(glam::DVec3::new(1.0, 0.0, 1.0));
    assert!(err(&t).contains("singular"), "{}", err(&t));
}

#[test]
fn to_dense_keeps_every_voxel_of_the_active_box() {
    let dense = shelled_block([9, 17, 5], 2);
    let tree = tree_from_dense(&dense, IVec3::new(3, -20, 7), 0.0, DAffine3::IDENTITY);
    assert_eq!(SparseGrid::from_tree(&tree).unwrap().to_dense().unwrap(), dense);
}
