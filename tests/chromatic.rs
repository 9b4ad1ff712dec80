//! Chromatic extinction: hero-channel flights follow each channel's own law, all channels'
//! transmittances are ratio-tracked at once, and a chromatic render equals, channel by
//! channel and pixel by pixel, three grey renders whose scale is that channel's — the exact
//! reference, since a grey medium is what each channel is on its own.

use kiri::color::Rgb;
use kiri::density::{DensityField, Lookup};
use kiri::free_path::{FirstFlight, FreePathModel};
use kiri::geometry::Ray;
use kiri::integrator::{RenderSettings, StopCondition, render};
use kiri::majorant::MajorantKind;
use kiri::sampler::Sampler;
use kiri::scene_file::{self, SceneDoc};
use kiri::stats::{MeanVar, TestFamily, ks_test, z_test};
use kiri::tracking::{FlightEvent, FlightStart, HeroPath, Medium, TrackStats, TrackingOptions};

use crate::common::{self, MODELS, reference::OpticalDepth, starts, test_rays};

/// Channels ten times apart: the spread where hero sampling without MIS misbehaves.
const RATIOS: [f32; 3] = [1.0, 0.35, 0.1];

fn chromatic(field: &DensityField, model: FreePathModel, kind: MajorantKind, two_stage: bool) -> Medium {
    common::staged_medium(field, model, FirstFlight::Reciprocal, kind, two_stage)
        .with_channels(Some(Rgb::from(RATIOS)))
}

/// The field of one channel: the largest's scaled by its ratio.
fn channel_field(field: &DensityField, ratio: f32) -> DensityField {
    DensityField::new(field.bounds(), field.scale() * ratio, field.source().clone()).unwrap()
}

/// With hero h, real collisions are channel h's: its free paths follow the reference CDF of
/// the grey medium at channel h's τ (KS on the randomized probability integral transform),
/// through every structure, with and without two-stage thinning.
#[test]
fn hero_flights_follow_their_channels_law() {
    let fields =
        [DensityField::constant(common::test_box(), 2.0).unwrap(), common::noise_field(Lookup::Trilinear)];
    let kinds = [
        MajorantKind::Global,
        MajorantKind::GridA,
        MajorantKind::GridB,
        MajorantKind::AdaptiveBDirect,
        MajorantKind::GridAge,
    ];
    let rays = test_rays();
    let cases = fields.len() * MODELS.len() * kinds.len() * 2 * rays.len() * 3 * 2;
    let mut family = TestFamily::new(0.01, cases);
    let n = 4000u64;
    for field in &fields {
        for model in MODELS {
            for kind in kinds {
                for two_stage in [false, true] {
                    let m = chromatic(field, model, kind, two_stage);
                    for (r, ray) in rays.iter().enumerate() {
                        for (hero, &ratio) in RATIOS.iter().enumerate() {
                            for start in
                                [FlightStart::Scattered { s0: 0.0 }, FlightStart::Uncorrelated { s0: 0.0 }]
                            {
                                let (t0, t1) = field.bounds().intersect(ray, 0.0, f32::INFINITY).unwrap();
                                let (law, s_offset) = m.flight_law(start, t0);
                                let od = OpticalDepth::new(
                                    &channel_field(field, ratio),
                                    law,
                                    *ray,
                                    t0,
                                    t1,
                                    s_offset,
                                );
                                let escape = od.cdf(od.t1);
                                let mut stats = TrackStats::default();
                                let path = HeroPath::new((hero as f32 + 0.5) / 3.0);
                                assert_eq!(path.hero, hero);
                                let mut u: Vec<f64> = (0..n)
                                    .map(|i| {
                                        let mut sampler = Sampler::new(17 + r as u64, i, hero as u64);
                                        let mut pdfs = Rgb::ONE;
                                        let ev = m.sample_flight_hero_between(
                                            ray,
                                            0.0,
                                            f32::INFINITY,
                                            start,
                                            &path,
                                            &mut pdfs,
                                            &mut sampler,
                                            &mut stats,
                                            || {},
                                        );
                                        assert!(pdfs.is_finite() && pdfs.min_element() >= 0.0);
                                        match ev {
                                            FlightEvent::Collision { t, .. } => od.cdf(t as f64),
                                            FlightEvent::Escaped => {
                                                let v = Sampler::new(99, i, hero as u64).next_f32() as f64;
                                                escape + v * (1.0 - escape)
                                            }
                                        }
                                    })
                                    .collect();
                                assert_eq!(stats.majorant_violations, 0);
                                let p = ks_test(&mut u, |x| x.clamp(0.0, 1.0)).p_value;
                                family.check(
                                    &format!(
                                        "{model} {kind} two_stage={two_stage} ray{r} hero {hero} {start:?}"
                                    ),
                                    p,
                                );
                            }
                        }
                    }
                }
            }
        }
    }
    family.finish();
}

/// Every channel's ratio-tracked transmittance, plain and residual, against the channel's
/// own closed form or quadrature (z-tests).
#[test]
fn every_channels_transmittance_is_unbiased() {
    let fields = [
        ("constant", DensityField::constant(common::test_box(), 2.0).unwrap()),
        ("trilinear", common::noise_field(Lookup::Trilinear)),
    ];
    let kinds = [MajorantKind::Global, MajorantKind::GridA, MajorantKind::GridB];
    let rays = test_rays();
    let cases = fields.len() * MODELS.len() * kinds.len() * 2 * rays.len() * starts().len() * 3;
    let mut family = TestFamily::new(0.01, cases);
    let n = 6000u64;
    for (name, field) in &fields {
        for model in MODELS {
            for kind in kinds {
                for residual in [false, true] {
                    let m = chromatic(field, model, kind, false)
                        .with_tracking(TrackingOptions { two_stage: false, residual });
                    for (r, ray) in rays.iter().enumerate() {
                        for start in starts() {
                            let (t0, t1) = field.bounds().intersect(ray, 0.0, f32::INFINITY).unwrap();
                            let t_max = t0 + 0.7 * (t1 - t0);
                            let (law, s_offset) = m.flight_law(start, t0);
                            let mut stats = TrackStats::default();
                            let mut est = [MeanVar::default(), MeanVar::default(), MeanVar::default()];
                            for j in 0..n {
                                let mut s = Sampler::new(r as u64, j, 7);
                                let tr =
                                    m.transmittance_rgb_between(ray, 0.0, t_max, start, &mut s, &mut stats);
                                for k in 0..3 {
                                    est[k].push(tr[k] as f64);
                                }
                            }
                            assert_eq!(stats.majorant_violations, 0);
                            for (k, e) in est.iter().enumerate() {
                                let cf = channel_field(field, RATIOS[k]);
                                let expected =
                                    (-OpticalDepth::new(&cf, law, *ray, t0, t_max, s_offset).total()).exp();
                                let p = if e.std_error() == 0.0 {
                                    f64::from((e.mean() - expected).abs() <= 1e-5 * expected.max(1e-12))
                                } else {
                                    z_test(e.mean(), e.std_error(), expected)
                                };
                                family.check(
                                    &format!(
                                        "{name} {model} {kind} residual={residual} ray{r} {start:?} ch {k}: {:.5} vs {expected:.5}",
                                        e.mean()
                                    ),
                                    p,
                                );
                            }
                        }
                    }
                }
            }
        }
    }
    family.finish();
}

fn load(text: &str) -> kiri::scene::Scene {
    let file = scene_file::parse(text, "test scene").unwrap();
    SceneDoc { file, dir: std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")), name: "test scene".into() }
        .build()
        .unwrap_or_else(|e| panic!("{e}: {:?}", std::error::Error::source(&e)))
        .scene
}

/// A noisy medium in a box on a diffuse floor, lit by a point light and a sky, its extinction
/// `scale` (a number or `[r, g, b]`) under `model` and `first_flight`, tracked by `structure`.
fn world(scale: &str, model: &str, first_flight: &str, structure: &str) -> String {
    format!(
        "[render]\nmax_depth = 64\n\
         [camera]\ntype = \"perspective\"\norigin = [0.0, 1.2, 3.5]\ntarget = [0.0, 0.5, 0.0]\nfov = 40.0\nwidth = 8\nheight = 6\n\
         [[material]]\nname = \"floor\"\ntype = \"diffuse\"\nreflectance = [0.7, 0.6, 0.5]\n\
         [[shape]]\ntype = \"rectangle\"\nmaterial = \"floor\"\n\
         transform = {{ rotate = {{ axis = [1.0, 0.0, 0.0], degrees = -90.0 }}, scale = 3.0 }}\n\
         [[medium]]\nname = \"fog\"\nbox_min = [-0.7, 0.05, -0.7]\nbox_max = [0.7, 1.2, 0.7]\n\
         albedo = [0.9, 0.8, 0.95]\nscale = {scale}\nfirst_flight = \"{first_flight}\"\n\
         [medium.density]\ntype = \"noise\"\nK = 4.0\nE = 2.0\nres = 12\n\
         [medium.model]\n{model}\n[medium.majorant]\nstructure = \"{structure}\"\n\
         [[light]]\ntype = \"point\"\nposition = [1.5, 2.5, 1.0]\nintensity = 6.0\n\
         [[light]]\ntype = \"constant\"\nradiance = [0.3, 0.35, 0.4]\n"
    )
}

/// A chromatic render, channel by channel and pixel by pixel, against three grey renders each
/// at that channel's scale (two-sample z-tests), for every law, both integrators' worth of
/// structures (the named global and `auto`, which adds two-stage thinning, residual shadow rays
/// and the camera's frustum) and the reciprocal first flight; channels ten times apart.
#[test]
fn a_chromatic_render_equals_three_grey_renders_per_channel() {
    let scales = [3.0, 1.05, 0.3];
    let rgb = format!("[{:.2}, {:.2}, {:.2}]", scales[0], scales[1], scales[2]);
    let models = ["type = \"exponential\"", "type = \"gamma2\"", "type = \"davis\"\na = 2.5"];
    let structures = ["global", "auto"];
    let pixels = 8 * 6;
    let mut family = TestFamily::new(0.01, models.len() * structures.len() * pixels * 3);
    let settings =
        |spp, seed| RenderSettings { stop: StopCondition::Spp(spp), seed, ..RenderSettings::default() };
    for model in models {
        for structure in structures {
            let scene = load(&world(&rgb, model, "reciprocal", structure));
            assert!(scene.is_chromatic());
            let colour = render(&scene, &settings(1024, 3)).unwrap();
            assert_eq!(colour.stats.majorant_violations, 0);
            for (k, scale) in scales.iter().enumerate() {
                let grey = load(&world(&format!("{scale:.2}"), model, "reciprocal", structure));
                assert!(!grey.is_chromatic());
                let reference = render(&grey, &settings(1024, 40 + k as u64)).unwrap();
                for (i, (pc, pg)) in colour.film.pixels.iter().zip(&reference.film.pixels).enumerate() {
                    let (mc, mg) = (pc.mean()[k], pg.mean()[k]);
                    let se = (pc.variance_of_mean()[k] + pg.variance_of_mean()[k]).sqrt();
                    family.check(
                        &format!("{model} {structure} pixel {i} ch {k}: {mc:.4} vs grey {mg:.4}"),
                        z_test(mc - mg, se, 0.0),
                    );
                }
            }
        }
    }
    family.finish();
}

/// The MIS weight a path carries through its flights is at most 3 in every channel, however
/// the channels differ: along random flights through a medium with channels 10× apart, the
/// throughput a hero path settles never exceeds it.
#[test]
fn hero_weights_stay_bounded_when_channels_differ_tenfold() {
    let field = common::noise_field(Lookup::Trilinear);
    let mut largest = 0.0f32;
    for model in MODELS {
        let m = chromatic(&field, model, MajorantKind::GridA, false);
        for hero in 0..3 {
            for i in 0..2000u64 {
                let mut path = HeroPath::new((hero as f32 + 0.5) / 3.0);
                let mut sampler = Sampler::new(5, i, hero as u64);
                let mut beta = Rgb::ONE;
                let mut stats = TrackStats::default();
                // A chain of flights from scattering points, as a path makes them.
                let mut ray = Ray::new(
                    kiri::geometry::Vec3::new(0.2, 0.6, 0.8),
                    kiri::geometry::Vec3::new(0.3, -0.2, 0.9),
                );
                for _ in 0..20 {
                    let mut pdfs = Rgb::ONE;
                    let ev = m.sample_flight_hero_between(
                        &ray,
                        0.0,
                        f32::INFINITY,
                        FlightStart::Scattered { s0: 0.0 },
                        &path,
                        &mut pdfs,
                        &mut sampler,
                        &mut stats,
                        || {},
                    );
                    path.apply(pdfs, &mut beta);
                    largest = largest.max(beta.max_element());
                    let FlightEvent::Collision { t, .. } = ev else { break };
                    let u = sampler.next_2d();
                    let d = kiri::sampling::sample_uniform_sphere(u);
                    ray = Ray::new(ray.at(t), d);
                }
            }
        }
    }
    assert!(largest <= 3.0 * (1.0 + 1e-5), "a channel's weight reached {largest}");
    assert!(largest > 1.0, "the channels differ, so some weight exceeds 1 ({largest})");
}

/// A chromatic medium whose densest channel is absurdly thick is a clear error at load (its
/// thinner channels' flights would take ~10¹² null collisions of the shared majorant), not a
/// render that never ends — a fuzz finding; a grey one of the same density renders.
#[test]
fn an_absurdly_thick_chromatic_medium_is_a_clear_error() {
    let text = world("[4294967296.0, 1.0, 1.0]", "type = \"exponential\"", "reciprocal", "global");
    let file = scene_file::parse(&text, "test scene").unwrap();
    let err = SceneDoc { file, dir: std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")), name: "t".into() }
        .build()
        .expect_err("refused");
    let mut message = format!("{err}");
    let mut source = std::error::Error::source(&err);
    while let Some(e) = source {
        message += &format!(": {e}");
        source = e.source();
    }
    assert!(message.contains("optical thickness") && message.contains("densest channel"), "{message}");
    let grey = load(&world("4294967296.0", "type = \"exponential\"", "reciprocal", "global"));
    assert!(!grey.is_chromatic());
}

/// The analog walk (no NEE, light found by escaping) tracks chromatic flights with the same hero
/// and weights: under the sky alone it agrees with the path tracer per pixel and channel.
#[test]
fn the_analog_walk_agrees_with_the_path_tracer_on_a_chromatic_world() {
    let text = world("[3.0, 1.05, 0.3]", "type = \"gamma2\"", "reciprocal", "grid-a")
        .replace("[[light]]\ntype = \"point\"\nposition = [1.5, 2.5, 1.0]\nintensity = 6.0\n", "");
    assert!(!text.contains("\"point\""), "the point light is gone (the analog walk cannot find it)");
    let scene = load(&text);
    assert!(scene.is_chromatic());
    let run = |integrator, spp, seed| {
        let settings =
            RenderSettings { stop: StopCondition::Spp(spp), seed, integrator, ..RenderSettings::default() };
        render(&scene, &settings).unwrap()
    };
    let fast = run(kiri::integrator::IntegratorKind::VolPath, 512, 8);
    let analog = run(kiri::integrator::IntegratorKind::Analog, 2048, 9);
    let mut family = TestFamily::new(0.01, fast.film.pixels.len() * 3);
    for (i, (a, b)) in fast.film.pixels.iter().zip(&analog.film.pixels).enumerate() {
        for k in 0..3 {
            let se = (a.variance_of_mean()[k] + b.variance_of_mean()[k]).sqrt();
            family.check(
                &format!("pixel {i} ch {k}: volpath {:.4} analog {:.4}", a.mean()[k], b.mean()[k]),
                z_test(a.mean()[k] - b.mean()[k], se, 0.0),
            );
        }
    }
    family.finish();
}
