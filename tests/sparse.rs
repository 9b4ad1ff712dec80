//! Sparse media: region bounds bound every lookup (property test, fixed seed); every structure
//! builds over a sparse field without a majorant violation; the same density as a dense grid
//! and as a sparse field renders the same image (bit for bit with the same seed, and per pixel
//! in distribution with independent seeds); a rotated (or affinely placed) medium seen from the
//! camera rotated with it renders as the unrotated one (Šidák-corrected z-tests).

use std::sync::Arc;

use glam::{DAffine3, DQuat, DVec3, IVec3};
use kiri::camera::{Camera, Projection};
use kiri::color::Rgb;
use kiri::density::field::DensitySource;
use kiri::density::sparse::tree_from_dense;
use kiri::density::voxel_tree::{LEAF_VOXELS, Leaf, Tile, VoxelTree};
use kiri::density::{DensityField, Lookup, SparseGrid, VoxelGrid};
use kiri::film::Film;
use kiri::free_path::{FirstFlight, FreePathModel};
use kiri::geometry::{Aabb, LocalFrame, Vec3};
use kiri::integrator::{IntegratorKind, PathOptions, RenderSettings, StopCondition, render};
use kiri::light::Light;
use kiri::majorant::{MajorantKind, MajorantSpec};
use kiri::phase::PhaseFunction;
use kiri::scene::Scene;
use kiri::stats::{TestFamily, z_test};
use kiri::tracking::Medium;
use kiri::tracking::TrackedMedium;
use proptest::prelude::*;

use crate::common::noise_field;

/// A random sparse tree: a few leaves of random values with random masks, a few tiles (leaf
/// sized and 128³, active or not), a random background.
fn random_tree(seed: u64) -> VoxelTree {
    let mut s = kiri::sampler::Sampler::new(seed, 1, 0);
    let mut u = move || s.next_f32();
    let background = if u() < 0.5 { 0.0 } else { u() };
    let mut leaves = Vec::new();
    let mut tiles = Vec::new();
    let mut used = std::collections::HashSet::new();
    for _ in 0..1 + (u() * 6.0) as usize {
        let origin = IVec3::new((u() * 6.0) as i32 - 3, (u() * 4.0) as i32 - 2, (u() * 5.0) as i32) * 8;
        if !used.insert(origin) {
            continue;
        }
        if u() < 0.3 {
            tiles.push(Tile { origin, size: 8, value: 3.0 * u(), active: u() < 0.7 });
        } else {
            let values = Box::new(std::array::from_fn::<f32, LEAF_VOXELS, _>(|_| 4.0 * u() * u()));
            let active = std::array::from_fn(|_| if u() < 0.5 { u64::MAX } else { (u() * 1e9) as u64 });
            leaves.push(Leaf { origin, values, active });
        }
    }
    if u() < 0.4 {
        // A big tile beside the leaves (they all have x < 24 ≤ 128).
        tiles.push(Tile { origin: IVec3::new(128, 0, 0), size: 128, value: u(), active: u() < 0.5 });
    }
    VoxelTree { name: "density".into(), background, leaves, tiles, index_to_world: DAffine3::IDENTITY }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 300,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x7370_6172),
        ..ProptestConfig::default()
    })]

    /// τ_min_in ≤ τ(p) ≤ τ_max_in for every point p of the region, both lookups.
    #[test]
    fn region_bounds_bound_every_lookup(
        seed in 0u64..100_000,
        trilinear in any::<bool>(),
        a in (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0),
        b in (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0),
        us in prop::collection::vec((0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0), 32),
    ) {
        let tree = random_tree(seed);
        let Ok(grid) = SparseGrid::from_tree(&tree) else {
            // Only a tree with nothing active is refused.
            prop_assert_eq!(tree.active_voxel_count(), 0);
            return Ok(());
        };
        let lookup = if trilinear { Lookup::Trilinear } else { Lookup::Nearest };
        let bounds = Aabb::new(Vec3::new(-1.0, 0.5, 0.0), Vec3::new(2.0, 1.0, 3.5));
        let f = DensityField::sparse(bounds, 1.3, Arc::new(grid), lookup).unwrap();
        let (a, b) = (Vec3::new(a.0, a.1, a.2), Vec3::new(b.0, b.1, b.2));
        let (lo, hi) = (a.min(b), a.max(b));
        let (max, min) = (f.tau_max_in(lo, hi), f.tau_min_in(lo, hi));
        for u in us {
            let p = bounds.min + (lo + Vec3::new(u.0, u.1, u.2) * (hi - lo)) * bounds.extent();
            let tau = f.tau(p);
            prop_assert!(tau <= max && tau >= min, "τ({}) = {} outside [{}, {}] over {} .. {}", p, tau, min, max, lo, hi);
        }
    }
}

/// The test noise medium's voxels with a zero shell, as a dense field and as a sparse one over
/// the same box: lookups and bounds agree bit for bit (see the unit tests of `density::sparse`).
fn dense_and_sparse(lookup: Lookup) -> (DensityField, DensityField) {
    let noisy = noise_field(lookup);
    let DensitySource::Grid { grid, .. } = noisy.source() else { panic!("the noise field is a grid") };
    let res = grid.res();
    let data = (0..grid.data().len())
        .map(|i| {
            let c = [i % res[0], i / res[0] % res[1], i / (res[0] * res[1])];
            let shell = (0..3).any(|a| c[a] == 0 || c[a] == res[a] - 1);
            if shell { 0.0 } else { grid.data()[i] }
        })
        .collect();
    let shelled = VoxelGrid::new(res, data).unwrap();
    let tree = tree_from_dense(&shelled, IVec3::new(-5, 3, 11), 0.0, DAffine3::IDENTITY);
    let sparse = Arc::new(SparseGrid::from_tree(&tree).unwrap());
    let scale = 1.5 * noisy.scale();
    let b = noisy.bounds();
    (
        DensityField::grid(b, scale, shelled, lookup).unwrap(),
        DensityField::sparse(b, scale, sparse, lookup).unwrap(),
    )
}

fn settings(spp: u32, seed: u64) -> RenderSettings {
    RenderSettings {
        stop: StopCondition::Spp(spp),
        seed,
        threads: 0,
        integrator: IntegratorKind::VolPath,
        path: PathOptions { max_depth: u32::MAX, russian_roulette: true },
    }
}

fn scene(camera: Camera, medium: Medium, light: Light) -> Scene {
    Scene::box_medium(
        camera,
        TrackedMedium::around(medium),
        Rgb::new(0.9, 0.7, 0.5),
        PhaseFunction::HenyeyGreenstein { g: 0.3 },
        light,
    )
}

fn look_at(origin: Vec3, target: Vec3, up: Vec3) -> Camera {
    Camera::look_at(origin, target, up, Projection::Perspective { fov_deg: 30.0 }, 6, 5).unwrap()
}

/// A gradient sky, so directions matter where the scene is not rotated with the camera.
fn sky() -> Light {
    use kiri::image_io::RgbImage;
    use kiri::light::{EnvMapping, Envmap};
    let (w, h) = (16, 8);
    let texels =
        (0..w * h).map(|i| Rgb::new(0.2 + (i % w) as f32 / 16.0, 0.3, 0.5 + (i / w) as f32 / 8.0)).collect();
    let map =
        Envmap::new(RgbImage { width: w, height: h, texels }, EnvMapping::Equirectangular, 1.0, 0.0).unwrap();
    Light::Envmap(Box::new(map))
}

/// Per-pixel, per-channel two-sample z-tests of `a` against `b`.
fn compare_films(family: &mut TestFamily, name: &str, a: &Film, b: &Film) {
    for (i, (pa, pb)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        let (ma, mb) = (pa.mean(), pb.mean());
        let (va, vb) = (pa.variance_of_mean(), pb.variance_of_mean());
        for k in 0..3 {
            family.check(
                &format!("{name} pixel {i} ch {k}: {:.4} vs {:.4}", ma[k], mb[k]),
                z_test(ma[k] - mb[k], (va[k] + vb[k]).sqrt(), 0.0),
            );
        }
    }
}

fn camera_for(b: Aabb) -> Camera {
    let c = 0.5 * (b.min + b.max);
    look_at(c + Vec3::new(0.3, 0.4, 3.0), c, Vec3::Y)
}

#[test]
fn every_structure_builds_over_a_sparse_field_without_violations() {
    let (_, sparse) = dense_and_sparse(Lookup::Trilinear);
    let mut kinds = MajorantKind::ALL.to_vec();
    kinds.push(MajorantKind::Auto);
    for kind in kinds {
        let m = Medium::new(
            sparse.clone(),
            FreePathModel::Gamma2,
            FirstFlight::Reciprocal,
            MajorantSpec::new(kind).with_res([5, 7, 6]),
        )
        .unwrap();
        let r = render(&scene(camera_for(sparse.bounds()), m, sky()), &settings(16, 3)).unwrap();
        assert_eq!(r.stats.majorant_violations, 0, "{kind}");
        assert!(r.stats.lookups > 0, "{kind}: the medium was never entered");
    }
}

#[test]
fn dense_and_sparse_storage_render_the_same_image() {
    let pixels = 6 * 5 * 3;
    let kinds = [MajorantKind::GridA, MajorantKind::AdaptiveBDirect];
    let mut family = TestFamily::new(0.01, 2 * kinds.len() * pixels);
    for lookup in [Lookup::Nearest, Lookup::Trilinear] {
        let (dense, sparse) = dense_and_sparse(lookup);
        let cam = camera_for(dense.bounds());
        for kind in kinds {
            let spec = MajorantSpec::new(kind).with_res([5, 7, 6]);
            let medium = |f: &DensityField| {
                Medium::new(f.clone(), FreePathModel::Gamma2, FirstFlight::Reciprocal, spec).unwrap()
            };
            let (d, s) = (scene(cam, medium(&dense), sky()), scene(cam, medium(&sparse), sky()));
            // Same seed: the same voxels, bounds and structure make the same image bit for bit.
            let (a, b) = (render(&d, &settings(64, 5)).unwrap(), render(&s, &settings(64, 5)).unwrap());
            assert_eq!(a.film.pixels, b.film.pixels, "{lookup} {kind}");
            assert_eq!(a.stats, b.stats);
            // Independent seeds: the per-pixel z-tests of the distribution.
            let (a, b) = (render(&d, &settings(1024, 6)).unwrap(), render(&s, &settings(1024, 7)).unwrap());
            assert_eq!(b.stats.majorant_violations, 0);
            compare_films(&mut family, &format!("dense vs sparse {lookup} {kind}"), &a.film, &b.film);
        }
    }
    family.finish();
}

/// A sparse medium from a tree whose index space maps to the world by `file` and then `scene`.
fn placed(scene_map: DAffine3, file: DAffine3, kind: MajorantKind) -> (Medium, Aabb, Option<LocalFrame>) {
    let (_, sparse) = dense_and_sparse(Lookup::Trilinear);
    let DensitySource::Sparse { grid, .. } = sparse.source() else { unreachable!() };
    let tree = tree_from_dense(&grid.to_dense().unwrap(), IVec3::new(-5, 3, 11), 0.0, file);
    let grid = Arc::new(SparseGrid::from_tree(&tree).unwrap());
    let (field, frame) =
        DensityField::placed_sparse(grid, scene_map, sparse.scale(), Lookup::Trilinear).unwrap();
    let b = field.bounds();
    let spec = MajorantSpec::new(kind).with_res([5, 7, 6]);
    let m = Medium::new(field, FreePathModel::Gamma2, FirstFlight::Reciprocal, spec).unwrap().placed(frame);
    (m, b, frame)
}

#[test]
fn a_rotated_medium_renders_as_the_unrotated_one_from_the_rotated_camera() {
    let pixels = 6 * 5 * 3;
    let files = [
        // A similarity (uniform voxels): tracked in world units rotated back.
        DAffine3::from_scale_rotation_translation(
            DVec3::splat(0.1),
            DQuat::IDENTITY,
            DVec3::new(0.2, -0.4, 0.1),
        ),
        // Anisotropic voxels: rotated, tracked in index space (|d| ≠ 1 there).
        DAffine3::from_scale_rotation_translation(
            DVec3::new(0.12, 0.08, 0.1),
            DQuat::IDENTITY,
            DVec3::new(0.2, -0.4, 0.1),
        ),
    ];
    let kinds = [MajorantKind::GridA, MajorantKind::GridBDirect];
    let mut family = TestFamily::new(0.01, files.len() * kinds.len() * pixels);
    let rotation = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 0.9);
    let r = rotation.as_quat();
    // A constant sky: rotating the camera with the medium leaves the whole scene unchanged.
    let light = Light::Constant(Rgb::new(1.0, 0.8, 0.6));
    for (fi, file) in files.into_iter().enumerate() {
        for kind in kinds {
            let (flat, b, frame) = placed(DAffine3::IDENTITY, file, kind);
            assert!(frame.is_none(), "an axis-aligned file transform needs no frame");
            let cam = camera_for(b);
            let c = 0.5 * (b.min + b.max);
            let (rotated, _, frame) = placed(DAffine3::from_quat(rotation), file, kind);
            assert!(frame.is_some());
            let rcam = look_at(r * (c + Vec3::new(0.3, 0.4, 3.0)), r * c, r * Vec3::Y);
            let a = render(&scene(cam, flat, light.clone()), &settings(1024, 21)).unwrap();
            let b2 = render(&scene(rcam, rotated, light.clone()), &settings(1024, 22)).unwrap();
            assert_eq!(b2.stats.majorant_violations, 0);
            assert!(b2.stats.lookups > 0);
            compare_films(&mut family, &format!("rotated vs flat, file {fi} {kind}"), &a.film, &b2.film);
        }
    }
    family.finish();
}
