//! The renderer: white furnace (exact with the analog walk, z-tested with NEE + MIS), the fast
//! integrator against the reference integrator and every structure against `global` per pixel
//! (Šidák-corrected z-tests), and bit-identical images at any thread count.

use kiri::camera::{Camera, Projection};
use kiri::color::Rgb;
use kiri::density::{DensityField, Lookup};
use kiri::film::Film;
use kiri::free_path::FirstFlight;
use kiri::geometry::Vec3;
use kiri::image_io::RgbImage;
use kiri::integrator::{IntegratorKind, PathOptions, RenderSettings, StopCondition, render};
use kiri::light::{EnvMapping, Envmap, Light};
use kiri::majorant::{MajorantKind, MajorantSpec};
use kiri::phase::PhaseFunction;
use kiri::scene::Scene;
use kiri::stats::{MeanVar, TestFamily, z_test};
use kiri::tracking::TrackedMedium;
use kiri::tracking::TrackingOptions;

use crate::common::{MODELS, medium, noise_field};

fn camera(w: u32, h: u32) -> Camera {
    let b = crate::common::test_box();
    let c = 0.5 * (b.min + b.max);
    Camera::look_at(c + Vec3::new(0.3, 0.4, 3.0), c, Vec3::Y, Projection::Perspective { fov_deg: 30.0 }, w, h)
        .unwrap()
}

/// A small map with a hot spot and a coloured gradient: exercises importance sampling. The
/// spot is kept moderate (4 + background): the analog reference must find it by phase
/// sampling alone, and a brighter one makes its per-pixel variance estimates unreliable
/// (heavy tails), which a z-test cannot tolerate.
fn test_envmap() -> Light {
    let (w, h) = (16, 8);
    let texels = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let hot = if (x, y) == (5, 2) { 4.0 } else { 0.0 };
            Rgb::new(0.2 + hot + x as f32 / 16.0, 0.3 + hot, 0.5 + y as f32 / 8.0)
        })
        .collect();
    let map = Envmap::new(RgbImage { width: w, height: h, texels }, EnvMapping::Equirectangular, 1.0, 30.0)
        .unwrap();
    Light::Envmap(Box::new(map))
}

fn settings(integrator: IntegratorKind, spp: u32, rr: bool) -> RenderSettings {
    RenderSettings {
        stop: StopCondition::Spp(spp),
        seed: 11,
        threads: 0,
        integrator,
        path: PathOptions { max_depth: u32::MAX, russian_roulette: rr },
    }
}

/// Albedo 1 in a uniform environment of radiance 1.
fn furnace(
    model: kiri::free_path::FreePathModel,
    ff: FirstFlight,
    kind: MajorantKind,
    phase: PhaseFunction,
) -> Scene {
    Scene::box_medium(
        camera(4, 4),
        TrackedMedium::around(medium(&noise_field(Lookup::Trilinear), model, ff, kind)),
        Rgb::ONE,
        phase,
        Light::Constant(Rgb::ONE),
    )
}

#[test]
fn white_furnace_is_exact_with_the_analog_walk() {
    for model in MODELS {
        for ff in FirstFlight::ALL {
            for kind in MajorantKind::ALL {
                let scene = furnace(model, ff, kind, PhaseFunction::HenyeyGreenstein { g: 0.4 });
                let r = render(&scene, &settings(IntegratorKind::Analog, 16, false)).unwrap();
                assert!(r.stats.real_collisions > 0, "the furnace must scatter");
                for p in &r.film.pixels {
                    assert_eq!(p.mean(), [1.0; 3], "{} {} {kind}", model, ff);
                    assert_eq!(p.variance_of_mean(), [0.0; 3], "every sample must be exactly 1");
                }
            }
        }
    }
}

#[test]
fn white_furnace_with_nee_and_mis_has_mean_one() {
    let mut cases = Vec::new();
    for model in MODELS {
        for ff in FirstFlight::ALL {
            for kind in MajorantKind::ALL {
                for rr in [false, true] {
                    cases.push((model, ff, kind, rr));
                }
            }
        }
    }
    let mut family = TestFamily::new(0.01, cases.len());
    for (model, ff, kind, rr) in cases {
        let scene = furnace(model, ff, kind, PhaseFunction::Isotropic);
        let r = render(&scene, &settings(IntegratorKind::VolPath, 64, rr)).unwrap();
        assert_eq!(r.stats.majorant_violations, 0);
        // Pixels are independent: pool their samples (each pixel mean is over 64 samples).
        let all: MeanVar = r.film.pixels.iter().map(|p| p.mean()[0]).collect();
        let p = z_test(all.mean(), all.std_error(), 1.0);
        family.check(&format!("furnace volpath {} {} {kind} rr={rr}: mean {:.5}", model, ff, all.mean()), p);
    }
    family.finish();
}

/// Per-pixel, per-channel two-sample z-tests of `a` against `b`, into `family`.
fn compare_films(family: &mut TestFamily, name: &str, a: &Film, b: &Film) {
    for (i, (pa, pb)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        let (ma, mb) = (pa.mean(), pb.mean());
        let (va, vb) = (pa.variance_of_mean(), pb.variance_of_mean());
        for k in 0..3 {
            let se = (va[k] + vb[k]).sqrt();
            family.check(
                &format!("{name} pixel {i} ch {k}: {:.4} vs {:.4}", ma[k], mb[k]),
                z_test(ma[k] - mb[k], se, 0.0),
            );
        }
    }
}

fn lit_scene(model: kiri::free_path::FreePathModel, kind: MajorantKind) -> Scene {
    let mut field = noise_field(Lookup::Trilinear);
    field = DensityField::new(field.bounds(), field.scale() * 1.5, field.source().clone()).unwrap();
    Scene::box_medium(
        camera(6, 5),
        TrackedMedium::around(medium(&field, model, FirstFlight::Reciprocal, kind)),
        Rgb::new(0.9, 0.7, 0.5),
        PhaseFunction::HenyeyGreenstein { g: 0.3 },
        test_envmap(),
    )
}

#[test]
fn volpath_agrees_with_the_analog_reference_per_pixel() {
    let pixels = 6 * 5 * 3;
    let mut family = TestFamily::new(0.01, MODELS.len() * pixels);
    for model in MODELS {
        let scene = lit_scene(model, MajorantKind::GridA);
        let fast = render(&scene, &settings(IntegratorKind::VolPath, 512, true)).unwrap();
        let reference = render(&scene, &settings(IntegratorKind::Analog, 4096, false)).unwrap();
        compare_films(&mut family, &format!("volpath vs analog {}", model), &fast.film, &reference.film);
    }
    family.finish();
}

#[test]
fn every_structure_agrees_with_global_per_pixel() {
    let pixels = 6 * 5 * 3;
    let others = &MajorantKind::ALL[1..];
    assert_eq!(MajorantKind::ALL[0], MajorantKind::Global);
    let mut family = TestFamily::new(0.01, MODELS.len() * others.len() * pixels);
    for model in MODELS {
        let base = lit_scene(model, MajorantKind::Global);
        let mut s = settings(IntegratorKind::VolPath, 1024, true);
        let global = render(&base, &s).unwrap();
        for &kind in others {
            let scene = base.with_majorant(MajorantSpec::new(kind).with_res([5, 7, 6])).unwrap();
            s.seed += 1; // independent samples
            let r = render(&scene, &s).unwrap();
            assert_eq!(r.stats.majorant_violations, 0);
            compare_films(&mut family, &format!("{kind} vs global {}", model), &r.film, &global.film);
        }
    }
    family.finish();
}

/// Residual ratio tracking of shadow rays renders the image plain ratio tracking renders, in
/// distribution: per pixel against `global` (one-stage, plain), every grid that keeps minima.
#[test]
fn residual_tracking_agrees_with_global_per_pixel() {
    let pixels = 6 * 5 * 3;
    let kinds = [MajorantKind::GridA, MajorantKind::GridBDirect];
    let mut family = TestFamily::new(0.01, MODELS.len() * kinds.len() * pixels);
    for model in MODELS {
        let base = lit_scene(model, MajorantKind::Global);
        let mut s = settings(IntegratorKind::VolPath, 1024, true);
        s.seed += 100;
        let global = render(&base, &s).unwrap();
        for kind in kinds {
            let scene = base
                .with_majorant(MajorantSpec::new(kind).with_res([5, 7, 6]))
                .unwrap()
                .with_tracking(TrackingOptions { two_stage: false, residual: true });
            s.seed += 1;
            let r = render(&scene, &s).unwrap();
            assert_eq!(r.stats.majorant_violations, 0);
            compare_films(&mut family, &format!("{kind}+residual vs global {model}"), &r.film, &global.film);
        }
    }
    family.finish();
}

/// Primary rays tracked down the camera's frustum structure render the image `global` renders,
/// per pixel: on its own over a grid, and as `auto` builds it (two-stage, residual shadow rays).
#[test]
fn camera_frustum_agrees_with_global_per_pixel() {
    let pixels = 6 * 5 * 3;
    let mut family = TestFamily::new(0.01, MODELS.len() * 2 * pixels);
    for model in MODELS {
        let base = lit_scene(model, MajorantKind::Global);
        let mut s = settings(IntegratorKind::VolPath, 1024, true);
        s.seed += 200;
        let global = render(&base, &s).unwrap();
        let grid = base.with_majorant(MajorantSpec::new(MajorantKind::GridA).with_res([5, 7, 6])).unwrap();
        let auto = base.with_majorant(MajorantSpec::new(MajorantKind::Auto)).unwrap();
        assert!(auto.media[0].tracked.flights.camera_majorant().is_some(), "auto bounds the primary rays");
        for (name, scene) in [("grid-a+frustum", with_camera_majorant(&grid)), ("auto", auto)] {
            assert!(scene.media[0].tracked.flights.camera_majorant().is_some());
            s.seed += 1;
            let r = render(&scene, &s).unwrap();
            assert_eq!(r.stats.majorant_violations, 0);
            compare_films(&mut family, &format!("{name} vs global {model}"), &r.film, &global.film);
        }
    }
    family.finish();
}

/// Two-stage thinning only skips lookups whose outcome the bound already decides, from the same
/// random numbers: whole images must come out bit-identical, with fewer lookups — against the
/// segments' own τ_max and against a finer point bound.
#[test]
fn two_stage_renders_the_same_image_bit_for_bit() {
    for model in MODELS {
        for kind in MajorantKind::ALL {
            let base = lit_scene(model, kind);
            let one = base.with_majorant(MajorantSpec::new(kind).with_res([5, 7, 6])).unwrap();
            let two = base
                .with_majorant(MajorantSpec::new(kind).with_res([5, 7, 6]))
                .unwrap()
                .with_tracking(TrackingOptions { two_stage: true, residual: false });
            let s = settings(IntegratorKind::VolPath, 256, true);
            let (r1, r2) = (render(&one, &s).unwrap(), render(&two, &s).unwrap());
            assert_eq!(r1.film.pixels, r2.film.pixels, "{kind} {}", model);
            // Against a point bound finer than the grid (cells aligned with neither the grid nor
            // the voxels), with residual shadow rays too: still the same image.
            let residual = TrackingOptions { two_stage: true, residual: true };
            let pointed = two.with_tracking(residual).with_point_bound_at([11, 9, 13]);
            let r3 = render(&pointed, &s).unwrap();
            let plain =
                render(&one.with_tracking(TrackingOptions { two_stage: false, residual: true }), &s).unwrap();
            assert_eq!(r3.film.pixels, plain.film.pixels, "{kind} {} with a point bound", model);
            assert!(r3.stats.lookups <= plain.stats.lookups);
            assert_eq!(r1.stats.tentative_collisions, r2.stats.tentative_collisions);
            assert!(r2.stats.lookups <= r1.stats.lookups);
            if kind.is_age_exact() {
                // The age-exact bound is already the pointwise bound: nothing left to skip.
                assert_eq!(r2.stats.lookups, r1.stats.lookups, "{kind} {}", model);
            } else if model != kiri::free_path::FreePathModel::Exponential {
                assert!(r2.stats.lookups < r1.stats.lookups, "{kind} {}: no lookup skipped", model);
            }
        }
    }
}

#[test]
fn images_are_bit_identical_at_any_thread_count() {
    let scene = lit_scene(kiri::free_path::FreePathModel::Gamma2, MajorantKind::GridB);
    let mut s = settings(IntegratorKind::VolPath, 8, true);
    s.threads = 1;
    let one = render(&scene, &s).unwrap();
    s.threads = 3;
    let three = render(&scene, &s).unwrap();
    assert_eq!(one.film.pixels, three.film.pixels);
    assert_eq!(one.stats, three.stats);
}

#[test]
fn time_limit_stops_at_a_whole_pass() {
    let scene = lit_scene(kiri::free_path::FreePathModel::Gamma2, MajorantKind::GridA);
    let mut s = settings(IntegratorKind::VolPath, 1, true);
    s.stop = StopCondition::TimeLimit { seconds: 0.2, max_spp: 1_000_000 };
    let r = render(&scene, &s).unwrap();
    assert!(r.spp >= 1);
    assert!(r.film.pixels.iter().all(|p| p.count() == r.spp as u64), "every pixel has the same count");
    assert_eq!(r.paths, 30 * r.spp as u64);
    assert_eq!(r.progress.len(), r.spp as usize);
}

/// `scene` with bounds along its camera's frustum for the primary rays, whatever its structure.
fn with_camera_majorant(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    let flights = s.media[0].tracked.flights.clone().with_camera(s.camera.pinhole());
    s.media[0].tracked = TrackedMedium::around(flights);
    s
}
