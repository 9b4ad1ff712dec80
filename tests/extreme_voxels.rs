//! Extreme but valid voxels: a speck of τ = 10⁴…10³⁸ in an ordinary grid. The uniform grids
//! refine its cell along the ray, so flights through it stay exact (KS against the reference
//! optical depth, for every model, lookup and grid rule) and bounded (a render of a 10³⁸ speck
//! finishes; the bound is a hang guard, not a timing), and the image of an opaque speck does not
//! depend on how extreme it is (per-pixel z-tests against a speck of 10³, which needs no
//! refinement).

use std::time::{Duration, Instant};

use kiri::camera::{Camera, Projection};
use kiri::color::Rgb;
use kiri::density::{DensityField, Lookup, VoxelGrid};
use kiri::free_path::{FirstFlight, FreePathModel};
use kiri::geometry::{Aabb, Ray, Vec3};
use kiri::integrator::{IntegratorKind, PathOptions, RenderSettings, StopCondition, render};
use kiri::light::Light;
use kiri::majorant::{MajorantGrid, MajorantKind, MajorantSpec};
use kiri::phase::PhaseFunction;
use kiri::scene::Scene;
use kiri::stats::{TestFamily, z_test};
use kiri::tracking::TrackedMedium;
use kiri::tracking::{FlightStart, Medium};

use crate::common::{MODELS, flight_ks_p};

/// Voxel of the speck in the 16³ grid.
const SPECK: [usize; 3] = [9, 6, 7];

/// A 16³ grid of smooth ordinary values over the unit box, with `speck` at [`SPECK`].
fn speck_field(speck: f32, lookup: Lookup) -> DensityField {
    let n = 16;
    let data = (0..n * n * n)
        .map(|i| {
            let (x, y, z) = (i % n, i / n % n, i / (n * n));
            if [x, y, z] == SPECK { speck } else { 1.0 + ((x + 2 * y + 3 * z) % 5) as f32 * 0.5 }
        })
        .collect();
    DensityField::grid(Aabb::UNIT, 1.0, VoxelGrid::new([n; 3], data).unwrap(), lookup).unwrap()
}

/// The centre of the speck voxel, world coordinates.
fn speck_centre() -> Vec3 {
    (Vec3::new(SPECK[0] as f32, SPECK[1] as f32, SPECK[2] as f32) + Vec3::splat(0.5)) / 16.0
}

#[test]
fn extreme_cells_are_found_and_named() {
    let field = speck_field(1e38, Lookup::Trilinear);
    let grid = MajorantGrid::new(&field, [16; 3]);
    let worst = grid.extreme_cells().expect("a 1e38 speck is extreme");
    assert_eq!(worst.voxel, Some(SPECK));
    assert_eq!(worst.tau_max, 1e38);
    // Trilinear reads the speck from its neighbours' cells too.
    assert!(worst.count >= 1, "{worst:?}");
    assert!(MajorantGrid::new(&speck_field(1e3, Lookup::Trilinear), [16; 3]).extreme_cells().is_none());
    assert!(MajorantGrid::new(&speck_field(3.0, Lookup::Nearest), [16; 3]).extreme_cells().is_none());
}

/// Flights past and into a speck of 2·10⁴ (refined: τ·diagonal ≈ 2000) follow the reference
/// distribution exactly: KS of the PIT, every model × lookup × uniform grid rule, rays that
/// miss the speck by a fraction of a voxel, graze its support and hit it; α = 0.01 overall.
#[test]
fn refined_flights_follow_the_reference_distribution() {
    let c = speck_centre();
    let rays = [
        Ray::new(c + Vec3::new(-2.0, 0.3 / 16.0, 0.0), Vec3::X),
        Ray::new(c + Vec3::new(-2.0, 0.9 / 16.0, 0.6 / 16.0), Vec3::new(1.0, 0.01, -0.02).normalize()),
        Ray::new(c + Vec3::new(1.5, 1.2, -1.0), Vec3::new(-1.5, -1.2, 1.0).normalize()),
    ];
    // Every rule through nearest grids; under trilinear (whose reference optical depth, an
    // adaptive quadrature of the speck's ramp, is the slow part) the two constant-rate rules.
    let cases = [
        (Lookup::Nearest, &[MajorantKind::GridA, MajorantKind::GridBDirect, MajorantKind::GridAge][..]),
        (Lookup::Trilinear, &[MajorantKind::GridA, MajorantKind::GridBDirect][..]),
    ];
    let tests: usize = cases.iter().map(|(_, k)| MODELS.len() * k.len() * rays.len()).sum();
    let mut family = TestFamily::new(0.01, tests);
    let mut seed = 0;
    for (lookup, kinds) in cases {
        let field = speck_field(2e4, lookup);
        for model in MODELS {
            for &kind in kinds {
                let spec = MajorantSpec::new(kind).with_res([8; 3]);
                let m = Medium::new(field.clone(), model, FirstFlight::Reciprocal, spec).unwrap();
                for ray in &rays {
                    seed += 1;
                    let (p, stats) = flight_ks_p(&m, ray, FlightStart::Scattered { s0: 0.1 }, 3000, seed);
                    assert_eq!(stats.majorant_violations, 0, "{lookup} {model} {kind}");
                    // Bounded work: a few dozen pieces per flight, not τ · chord; and as many
                    // nulls, except under method A's age-free bound for a law whose σ saturates
                    // in τ (davis), loose by the age factor whatever the partition.
                    let per = |x: u64| x as f64 / stats.flights as f64;
                    assert!(per(stats.segments) < 300.0, "{lookup} {model} {kind}: {stats:?}");
                    if !(kind == MajorantKind::GridA && matches!(model, FreePathModel::Davis { .. })) {
                        assert!(per(stats.null_collisions) < 50.0, "{lookup} {model} {kind}: {stats:?}");
                    }
                    family.check(&format!("{lookup} {model} {kind} ray {ray:?}"), p);
                }
            }
        }
    }
    family.finish();
}

/// Image side in pixels; the view spans about ±2.5 voxels around the speck, 0.25 voxel a pixel.
const SIDE: u32 = 20;

fn camera() -> Camera {
    let c = speck_centre();
    Camera::look_at(
        c + Vec3::new(0.0, 0.0, 0.9),
        c,
        Vec3::Y,
        Projection::Perspective { fov_deg: 20.0 },
        SIDE,
        SIDE,
    )
    .unwrap()
}

fn scene(speck: f32, lookup: Lookup) -> Scene {
    let medium = Medium::new(
        speck_field(speck, lookup),
        FreePathModel::Gamma2,
        FirstFlight::Reciprocal,
        MajorantSpec::new(MajorantKind::Auto),
    )
    .unwrap();
    Scene::box_medium(
        camera(),
        TrackedMedium::around(medium),
        Rgb::splat(0.8),
        PhaseFunction::HenyeyGreenstein { g: 0.0 },
        Light::Constant(Rgb::ONE),
    )
}

/// The pixels where specks of 10³ and more look the same: all of them for nearest lookup (an
/// opaque cube either way); for trilinear, those whose central ray passes outside the speck's
/// 2-voxel support — not its rim, where a 10³ speck's ramp is shallower than a 10³⁸ one's, nor
/// its face, whose shading a 10³⁸ speck has only to f32 resolution (grid.rs's module docs).
fn comparable_pixels(lookup: Lookup) -> Vec<usize> {
    let (cam, c) = (camera(), speck_centre());
    (0..(SIDE * SIDE) as usize)
        .filter(|&i| {
            if lookup == Lookup::Nearest {
                return true;
            }
            let ray = cam.ray(i as f32 % SIDE as f32 + 0.5, (i / SIDE as usize) as f32 + 0.5);
            let p = ray.at((c.z - ray.o.z) / ray.d.z);
            let off = ((p - c) * 16.0).abs().max_element();
            off > 1.25
        })
        .collect()
}

/// A speck of 10⁹ or 10³⁸ renders in bounded time, and its image agrees per pixel with one of
/// 10³ (opaque too, and fast without any refinement) wherever both are opaque; α = 0.01 overall.
#[test]
fn an_opaque_speck_renders_fast_and_as_any_opaque_speck() {
    let settings = |seed| RenderSettings {
        stop: StopCondition::Spp(256),
        seed,
        threads: 0,
        integrator: IntegratorKind::VolPath,
        path: PathOptions::default(),
    };
    let lookups = [Lookup::Nearest, Lookup::Trilinear];
    let tests: usize = lookups.iter().map(|&l| 2 * 3 * comparable_pixels(l).len()).sum();
    let mut family = TestFamily::new(0.01, tests);
    for lookup in lookups {
        let reference = render(&scene(1e3, lookup), &settings(1)).unwrap();
        assert!(reference.film.pixels.iter().all(|p| p.count() == 256));
        for speck in [1e9, 1e38] {
            let started = Instant::now();
            let r = render(&scene(speck, lookup), &settings(2)).unwrap();
            let took = started.elapsed();
            assert!(took < Duration::from_secs(60), "{lookup} speck {speck}: {took:?} (hang guard)");
            assert_eq!(r.stats.majorant_violations, 0);
            eprintln!("{lookup} speck {speck:e}: {took:?}, {}", r.summary());
            for i in comparable_pixels(lookup) {
                let (a, b) = (&r.film.pixels[i], &reference.film.pixels[i]);
                let (ma, mb) = (a.mean(), b.mean());
                let (va, vb) = (a.variance_of_mean(), b.variance_of_mean());
                for k in 0..3 {
                    family.check(
                        &format!("{lookup} speck {speck:e} pixel {i} ch {k}: {:.4} vs {:.4}", ma[k], mb[k]),
                        z_test(ma[k] - mb[k], (va[k] + vb[k]).sqrt(), 0.0),
                    );
                }
            }
        }
    }
    family.finish();
}

/// Through the real binary, as the mutation campaign that found the hangs ran it: a `.vol` whose
/// one voxel is 10³⁸ renders an 8 × 8 image at 1 spp with the scene's default structure, says
/// what it found, and finishes (the hang guard is generous; it used to take forever).
#[test]
fn a_vol_with_a_speck_renders_through_the_binary_and_says_so() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-extreme-voxels");
    std::fs::create_dir_all(&dir).unwrap();
    let mut data = vec![0.5f32; 16 * 16 * 16];
    data[9 + 16 * (6 + 16 * 7)] = 1e38;
    let grid = VoxelGrid::new([16; 3], data).unwrap();
    kiri::density::write_vol(&dir.join("speck.vol"), &grid, [-1.0, -1.0, -1.0, 1.0, 1.0, 1.0]).unwrap();
    std::fs::write(
        dir.join("speck.toml"),
        "[render]\nspp = 1\n\n[camera]\ntype = \"perspective\"\norigin = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n\
         fov = 40.0\nwidth = 8\nheight = 8\n\n[medium]\nbox_min = [-1.0, -1.0, -1.0]\nbox_max = [1.0, 1.0, 1.0]\n\
         albedo = 0.8\n\n[medium.density]\ntype = \"vol\"\npath = \"speck.vol\"\n\n[light]\ntype = \"constant\"\nradiance = 1.0\n",
    )
    .unwrap();
    let started = Instant::now();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_kiri"))
        .args(["render", "--quiet", "-o"])
        .arg(dir.join("speck.exr"))
        .arg(dir.join("speck.toml"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(started.elapsed() < Duration::from_secs(60), "hang guard: {:?}", started.elapsed());
    assert!(stderr.contains("extreme voxels") && stderr.contains("at voxel (9, 6, 7)"), "{stderr}");
}
