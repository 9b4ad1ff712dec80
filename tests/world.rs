//! The world: media bounded by shapes, surfaces and lights, through the scene format. Closed
//! forms for the non-exponential statistics at surfaces (a slab between index-matched planes,
//! for every law and convention, and the same slab split in two; also under the optical-depth
//! framework's families), white furnaces with surfaces,
//! the scene format's errors for bad worlds, and the pilot rays `auto` records from a world.

use kiri::integrator::{RenderSettings, StopCondition, render};
use kiri::scene_file::{self, SceneDoc};
use kiri::stats::{TestFamily, z_test};

/// Builds scene text (relative paths against the test folder).
fn load(text: &str) -> Result<kiri::scene_file::LoadedScene, kiri::scene_file::SceneFileError> {
    let file = scene_file::parse(text, "test scene")?;
    SceneDoc { file, dir: std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")), name: "test scene".into() }
        .build()
}

fn settings(spp: u32, seed: u64) -> RenderSettings {
    RenderSettings { stop: StopCondition::Spp(spp), seed, ..RenderSettings::default() }
}

/// A slab z ∈ [0, d] of constant τ between two index-matched planes (or, `split`, two media
/// meeting at an index-matched plane at z = d/2), seen along −z by an orthographic camera, no
/// scattering, under a constant sky of 1: every pixel is the slab's transmittance.
fn slab_scene(model: &str, first_flight: &str, tau: f32, d: f32, split: bool) -> String {
    let medium = |name: &str| {
        format!(
            "[[medium]]\nname = \"{name}\"\nalbedo = 0.0\nfirst_flight = \"{first_flight}\"\n\
             [medium.density]\ntype = \"constant\"\nvalue = {tau}\n[medium.model]\n{model}\n"
        )
    };
    // A rectangle facing +z at height z, `interior` below it (behind its normal).
    let plane = |z: f32, interior: &str, exterior: &str| {
        let side = |k: &str, m: &str| if m.is_empty() { String::new() } else { format!("{k} = \"{m}\"\n") };
        format!(
            "[[shape]]\ntype = \"rectangle\"\n{}{}transform = {{ translate = [0.0, 0.0, {z}], scale = [5.0, 5.0, 1.0] }}\n",
            side("interior", interior),
            side("exterior", exterior)
        )
    };
    let (media, planes) = if split {
        (
            medium("lower") + &medium("upper"),
            plane(d, "upper", "") + &plane(0.5 * d, "lower", "upper") + &plane(0.0, "", "lower"),
        )
    } else {
        (medium("slab"), plane(d, "slab", "") + &plane(0.0, "", "slab"))
    };
    format!(
        "[render]\nmax_depth = 8\n[camera]\ntype = \"orthographic\"\norigin = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n\
         view_width = 2.0\nwidth = 4\nheight = 4\n[light]\ntype = \"constant\"\nradiance = 1.0\n{media}{planes}"
    )
}

/// Survival over s of the laws at constant τ, and the mean-free-path-weighted (reciprocal) one.
fn survival(model: &str, tau: f64, s: f64, reciprocal: bool) -> f64 {
    match (model, reciprocal) {
        ("exponential", _) => (-tau * s).exp(),
        // Gamma(2, τ): T = (1 + τs) e^{−τs}; T_u = (1/μ) ∫ₛ^∞ T with μ = 2/τ.
        ("gamma2", false) => (1.0 + tau * s) * (-tau * s).exp(),
        ("gamma2", true) => (1.0 + 0.5 * tau * s) * (-tau * s).exp(),
        _ => unreachable!(),
    }
}

/// Runs a slab and z-tests its mean transmittance against `expected`.
fn check_slab(family: &mut TestFamily, text: &str, expected: f64, name: &str) {
    let loaded = load(text).unwrap_or_else(|e| panic!("{name}: {e}: {:?}", std::error::Error::source(&e)));
    let r = render(&loaded.scene, &settings(4096, 11)).unwrap();
    let (mut sum, mut var) = (0.0, 0.0);
    let n = r.film.pixels.len() as f64;
    for p in &r.film.pixels {
        sum += p.mean()[1];
        var += p.variance_of_mean()[1];
    }
    let (mean, se) = (sum / n, var.sqrt() / n);
    family.check(&format!("{name}: {mean:.5} vs {expected:.5} (±{se:.5})"), z_test(mean, se, expected));
    assert!(r.stats.pass_throughs > 0, "{name}: the planes were crossed");
}

/// A slab of a non-exponential medium between two index-matched planes, for every law and
/// convention: the first flight from the plane is uncorrelated (the reciprocal convention's
/// T_u, the entry convention's T, and the origin convention's T from the plane too, since the
/// camera's flight enters from vacuum with its origin 3 units away: aged by 3).
#[test]
fn a_slab_between_index_matched_planes_transmits_its_closed_form() {
    let (tau, d) = (1.5f64, 0.8f64);
    let cases =
        [("exponential", "reciprocal"), ("gamma2", "reciprocal"), ("gamma2", "entry"), ("gamma2", "origin")];
    let mut family = TestFamily::new(1e-3, cases.len() + 3);
    for (model, ff) in cases {
        let text = slab_scene(&format!("type = \"{model}\""), ff, tau as f32, d as f32, false);
        let expected = match ff {
            "reciprocal" => survival(model, tau, d, true),
            "entry" => survival(model, tau, d, false),
            // Age 3 at the top plane: T(3 + d) / T(3).
            "origin" => survival(model, tau, 3.0 - d + d, false) / survival(model, tau, 3.0 - d, false),
            _ => unreachable!(),
        };
        check_slab(&mut family, &text, expected, &format!("{model} {ff}"));
    }
    // Split in two media at an index-matched plane: the exponential law cannot tell; under
    // gamma2 the pass-through ends the correlation, so each half starts afresh.
    let exp_split = slab_scene("type = \"exponential\"", "reciprocal", tau as f32, d as f32, true);
    check_slab(&mut family, &exp_split, survival("exponential", tau, d, true), "exponential split");
    let g_split = slab_scene("type = \"gamma2\"", "reciprocal", tau as f32, d as f32, true);
    let half = survival("gamma2", tau, 0.5 * d, true);
    check_slab(&mut family, &g_split, half * half, "gamma2 reciprocal split");
    let g_entry = slab_scene("type = \"gamma2\"", "entry", tau as f32, d as f32, true);
    let half = survival("gamma2", tau, 0.5 * d, false);
    check_slab(&mut family, &g_entry, half * half, "gamma2 entry split");
    family.finish();
}

/// The white furnace with surfaces: a closed diffuse sphere of albedo 1 — alone, and holding a
/// scattering medium of albedo 1 behind an index-matched sphere inside it — under a uniform
/// environment of 1 is 1 in every pixel.
#[test]
fn a_white_diffuse_sphere_in_a_white_furnace_is_one_everywhere() {
    let base = "[render]\nmax_depth = 1000\n[camera]\ntype = \"perspective\"\norigin = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n\
                fov = 40.0\nwidth = 6\nheight = 6\n[light]\ntype = \"constant\"\nradiance = 1.0\n\
                [[material]]\nname = \"white\"\ntype = \"diffuse\"\nreflectance = 1.0\n\
                [[shape]]\ntype = \"sphere\"\nradius = 1.0\nmaterial = \"white\"\n";
    let with_medium = format!(
        "{base}[[shape]]\ntype = \"sphere\"\nradius = 2.0\ninterior = \"fog\"\n\
         [[medium]]\nname = \"fog\"\nalbedo = 1.0\n[medium.density]\ntype = \"noise\"\nK = 3.0\nE = 2.0\nres = 16\n\
         [medium.model]\ntype = \"gamma2\"\n"
    );
    // The fog's sphere holds the white one: its exterior must be the fog.
    let with_medium =
        with_medium.replacen("material = \"white\"\n", "material = \"white\"\nexterior = \"fog\"\n", 1);
    let mut family = TestFamily::new(1e-3, 2 * 36 * 3);
    for (name, text) in [("sphere", base.to_string()), ("sphere in fog", with_medium)] {
        let loaded = load(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let r = render(&loaded.scene, &settings(256, 5)).unwrap();
        for (i, p) in r.film.pixels.iter().enumerate() {
            let (m, v) = (p.mean(), p.variance_of_mean());
            for k in 0..3 {
                family.check(
                    &format!("{name} pixel {i} ch {k}: {:.4}", m[k]),
                    z_test(m[k], v[k].sqrt().max(1e-9), 1.0),
                );
            }
        }
        assert_eq!(r.stats.majorant_violations, 0);
        assert!(r.stats.surface_hits > 0, "{name}");
    }
    family.finish();
}

/// Bad worlds give errors that name the key and what is wrong.
#[test]
fn bad_worlds_are_clear_errors() {
    let head = "[camera]\ntype = \"perspective\"\norigin = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 40.0\nwidth = 4\nheight = 4\n\
                [light]\ntype = \"constant\"\nradiance = 1.0\n";
    let fog =
        "[[medium]]\nname = \"fog\"\nalbedo = 0.5\n[medium.density]\ntype = \"constant\"\nvalue = 1.0\n";
    let cases = [
        (
            format!("{head}[[shape]]\ntype = \"sphere\"\nmaterial = \"chalk\"\n"),
            "no [[material]] is named 'chalk'",
        ),
        (
            format!("{head}{fog}[[shape]]\ntype = \"sphere\"\ninterior = \"smoke\"\n"),
            "no [[medium]] is named 'smoke'",
        ),
        (format!("{head}[[shape]]\ntype = \"disk\"\nradius = 2.0\n"), "unknown key `radius`"),
        (
            format!(
                "{head}[[material]]\nname = \"w\"\ntype = \"diffuse\"\nreflectance = 0.5\n[[shape]]\ntype = \"sphere\"\nmaterial = \"w\"\nemission = 0.0\n"
            ),
            "not all 0",
        ),
        (format!("{head}[[shape]]\ntype = \"sphere\"\nradius = -1.0\n"), "radius"),
        (
            format!("{head}[[shape]]\ntype = \"mesh\"\npath = \"tests/data/no-such-mesh.obj\"\n"),
            "no-such-mesh.obj",
        ),
        // A sphere of fog inside another sphere of fog that claims vacuum outside.
        (
            format!(
                "{head}{fog}[[shape]]\ntype = \"sphere\"\nradius = 2.0\ninterior = \"fog\"\n\
                 [[shape]]\ntype = \"sphere\"\nradius = 0.5\ninterior = \"fog\"\n"
            ),
            "says its outside is vacuum, but the space around it is 'fog'",
        ),
        (
            "[camera]\ntype = \"perspective\"\norigin = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 40.0\nwidth = 4\nheight = 4\n\
                     [[light]]\ntype = \"point\"\nposition = [0.0, 1.0, 0.0]\nintensity = 0.0\n".to_string(),
            "intensity",
        ),
    ];
    for (text, want) in cases {
        let e = match load(&text) {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => format!(
                "{e}: {}",
                std::error::Error::source(&e).map_or(String::new(), |s| {
                    let mut m = s.to_string();
                    let mut cur = s.source();
                    while let Some(c) = cur {
                        m += &format!(": {c}");
                        cur = c.source();
                    }
                    m
                })
            ),
        };
        assert!(e.contains(want), "expected '{want}' in: {e}");
    }
}

/// A two-surface scene for reciprocity: a slab y ∈ [0, 1] of constant-τ medium between a
/// diffuse floor (y = 0) and an index-matched ceiling (y = 1), a point light of intensity 1 at
/// `light` above it in vacuum. Returns the scene text.
fn reciprocity_scene(model: &str, first_flight: &str, light: [f32; 3]) -> String {
    format!(
        "[render]\nrussian_roulette = false\n[camera]\ntype = \"perspective\"\norigin = [0.0, 3.0, 0.0]\n\
         target = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, 1.0]\nfov = 40.0\nwidth = 4\nheight = 4\n\
         [[light]]\ntype = \"point\"\nposition = {light:?}\nintensity = 1.0\n\
         [[material]]\nname = \"floor\"\ntype = \"diffuse\"\nreflectance = 0.7\n\
         [[medium]]\nname = \"slab\"\nalbedo = 0.9\nfirst_flight = \"{first_flight}\"\n\
         [medium.density]\ntype = \"constant\"\nvalue = 2.0\n[medium.model]\ntype = \"{model}\"\n\
         [[shape]]\ntype = \"rectangle\"\nmaterial = \"floor\"\nexterior = \"slab\"\n\
         transform = {{ rotate = {{ axis = [1.0, 0.0, 0.0], degrees = -90.0 }}, scale = [6.0, 6.0, 1.0] }}\n\
         [[shape]]\ntype = \"rectangle\"\ninterior = \"slab\"\n\
         transform = {{ translate = [0.0, 1.0, 0.0], rotate = {{ axis = [1.0, 0.0, 0.0], degrees = -90.0 }}, scale = [6.0, 6.0, 1.0] }}\n"
    )
}

/// The fluence at `sensor` (a point in vacuum that sees in every direction alike) from the
/// scene's light: 4π times the mean radiance over uniform directions, with its standard error.
fn fluence(scene: &kiri::scene::Scene, sensor: [f32; 3], paths: u64, seed: u64) -> (f64, f64) {
    use kiri::geometry::{Ray, Vec3};
    use kiri::integrator::PathOptions;
    use kiri::sampler::Sampler;
    use kiri::sampling::sample_uniform_sphere;
    use rayon::prelude::*;
    let opts = PathOptions { max_depth: 1000, russian_roulette: false };
    let (sum, sum2) = (0..paths)
        .into_par_iter()
        .map(|i| {
            let mut sampler = Sampler::new(seed, 0, i);
            let mut stats = kiri::tracking::TrackStats::default();
            let ray = Ray::new(Vec3::from(sensor), sample_uniform_sphere(sampler.next_2d()));
            let l = kiri::integrator::volpath::radiance(scene, ray, &opts, &mut sampler, &mut stats);
            let v = 4.0 * std::f64::consts::PI * l.y as f64;
            (v, v * v)
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    let n = paths as f64;
    let mean = sum / n;
    (mean, ((sum2 / n - mean * mean) / (n - 1.0)).max(0.0).sqrt())
}

/// Reciprocity (Bitterli et al. 2018): swapping a point light and a point sensor around a slab
/// of gamma2 medium between two surfaces gives the same fluence under the reciprocal
/// convention; the paths cross an index-matched surface, scatter in the medium and bounce off
/// a diffuse floor, so every kind of segment (surface–medium, medium–medium, medium–surface)
/// is on them. The entry and origin conventions are not reciprocal here: the test says by how
/// much, and requires that the difference be seen, so that the check has the power to tell.
#[test]
fn swapping_light_and_sensor_is_reciprocal_under_the_reciprocal_convention() {
    let (a, b) = ([-0.6f32, 1.6, 0.1], [0.5f32, 1.35, -0.2]);
    let paths = 600_000;
    let mut family = TestFamily::new(1e-3, 2);
    for (model, ff) in
        [("gamma2", "reciprocal"), ("exponential", "reciprocal"), ("gamma2", "entry"), ("gamma2", "origin")]
    {
        let at_a = load(&reciprocity_scene(model, ff, a)).unwrap();
        let at_b = load(&reciprocity_scene(model, ff, b)).unwrap();
        let (f_ab, se_ab) = fluence(&at_a.scene, b, paths, 13);
        let (f_ba, se_ba) = fluence(&at_b.scene, a, paths, 14);
        let se = (se_ab * se_ab + se_ba * se_ba).sqrt();
        let z = (f_ab - f_ba) / se;
        let name = format!(
            "{model} {ff}: light a → sensor b {f_ab:.6} ± {se_ab:.6}, b → a {f_ba:.6} ± {se_ba:.6}, \
             ratio {:.4}, z = {z:.2}",
            f_ab / f_ba
        );
        println!("{name}");
        if ff == "reciprocal" {
            family.check(&name, z_test(f_ab - f_ba, se, 0.0));
        } else {
            // Not reciprocal: the difference must show (p < 10⁻³ of being chance).
            assert!(z_test(f_ab - f_ba, se, 0.0) < 1e-3, "expected a visible asymmetry: {name}");
        }
    }
    family.finish();
}

/// A diffuse floor under a purely absorbing slab, lit by a directional light straight down and
/// seen straight down by an orthographic camera: the light crosses the slab twice, so every
/// pixel is (ρ/π)·E·T_u(d)² — the camera's flight from the top plane and the floor's shadow
/// ray both start uncorrelated (the reciprocal convention's T_u; for the exponential law T).
/// A ray leaving the floor must travel in the floor's exterior medium, the slab.
#[test]
fn a_floor_under_an_absorbing_slab_is_seen_through_it_both_ways() {
    let (tau, d, rho, e) = (1.2f64, 0.7f64, 0.6f64, 2.0f64);
    let mut family = TestFamily::new(1e-3, 2);
    for model in ["exponential", "gamma2"] {
        let text = format!(
            "[render]\nmax_depth = 4\n[camera]\ntype = \"orthographic\"\norigin = [0.0, 3.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\n\
             up = [0.0, 0.0, 1.0]\nview_width = 2.0\nwidth = 4\nheight = 4\n\
             [[light]]\ntype = \"directional\"\ndirection = [0.0, -1.0, 0.0]\nirradiance = {e}\n\
             [[material]]\nname = \"floor\"\ntype = \"diffuse\"\nreflectance = {rho}\n\
             [[medium]]\nname = \"slab\"\nalbedo = 0.0\nfirst_flight = \"reciprocal\"\n\
             [medium.density]\ntype = \"constant\"\nvalue = {tau}\n[medium.model]\ntype = \"{model}\"\n\
             [[shape]]\ntype = \"rectangle\"\nmaterial = \"floor\"\nexterior = \"slab\"\n\
             transform = {{ rotate = {{ axis = [1.0, 0.0, 0.0], degrees = -90.0 }}, scale = [5.0, 5.0, 1.0] }}\n\
             [[shape]]\ntype = \"rectangle\"\ninterior = \"slab\"\n\
             transform = {{ translate = [0.0, {d}, 0.0], rotate = {{ axis = [1.0, 0.0, 0.0], degrees = -90.0 }}, scale = [5.0, 5.0, 1.0] }}\n"
        );
        let t = survival(model, tau, d, true);
        check_slab(
            &mut family,
            &text,
            rho / std::f64::consts::PI * e * t * t,
            &format!("floor under {model}"),
        );
    }
    family.finish();
}

/// Flights that start on a surface, through the world's own walk (`trace::next_event`): a
/// diffuse disk inside a box of heterogeneous medium, flights leaving it upwards in fixed
/// directions, for every law and convention. The distance to the collision must follow the
/// convention's first-flight law aged from the surface (reciprocal: the mean-free-path-weighted
/// law; entry and origin: the correlated law from age 0, since the flight's ray starts on the
/// surface), against the optical depth integrated along the ray; flights that leave the box
/// are placed uniformly in the CDF's remaining mass. One-sample KS, Šidák-corrected at 1%.
#[test]
fn flights_from_surfaces_follow_the_first_flight_law_aged_from_the_surface() {
    use kiri::free_path::FirstFlight;
    use kiri::geometry::{Ray, Vec3};
    use kiri::integrator::trace::{Event, RayState, next_event};
    use kiri::sampler::Sampler;
    use kiri::stats::ks_test;
    use kiri::tracking::{FlightStart, TrackStats};

    let models = [
        ("exponential", "type = \"exponential\""),
        ("gamma2", "type = \"gamma2\""),
        ("davis", "type = \"davis\"\na = 2.5"),
    ];
    let conventions = [FirstFlight::Reciprocal, FirstFlight::Entry, FirstFlight::Origin];
    let directions = [Vec3::new(0.2, 1.0, -0.3), Vec3::new(-0.7, 0.4, 0.5)];
    let n = 20_000u64;
    let mut family = TestFamily::new(0.01, models.len() * conventions.len() * directions.len());
    for (name, model) in models {
        for ff in conventions {
            let text = format!(
                "[camera]\ntype = \"perspective\"\norigin = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 40.0\nwidth = 4\nheight = 4\n\
                 [[light]]\ntype = \"constant\"\nradiance = 1.0\n\
                 [[material]]\nname = \"floor\"\ntype = \"diffuse\"\nreflectance = 0.5\n\
                 [[medium]]\nname = \"fog\"\nalbedo = 0.8\nfirst_flight = \"{ff}\"\n\
                 [medium.density]\ntype = \"noise\"\nK = 4.0\nE = 2.0\nres = 12\n[medium.model]\n{model}\n\
                 [[shape]]\ntype = \"box\"\ninterior = \"fog\"\n\
                 [[shape]]\ntype = \"disk\"\nmaterial = \"floor\"\ninterior = \"fog\"\nexterior = \"fog\"\n\
                 transform = {{ translate = [0.0, -0.4, 0.0], rotate = {{ axis = [1.0, 0.0, 0.0], degrees = -90.0 }}, scale = 0.8 }}\n"
            );
            let loaded = load(&text).unwrap_or_else(|e| panic!("{name} {ff}: {e}"));
            let scene = &loaded.scene;
            let fog = &scene.media[0].tracked.flights;
            // The surface point: straight down onto the disk.
            let down = Ray::new(Vec3::new(0.1, 0.5, 0.05), Vec3::NEG_Y);
            let hit = scene.shapes.intersect(&down, 0.0, f32::INFINITY).expect("the disk is below");
            assert!(!scene.surface(&hit).pass_through, "{name} {ff}: found the disk, not the box");
            for (k, d) in directions.into_iter().enumerate() {
                let ray = hit.spawn_ray(d.normalize());
                let medium = scene.surface(&hit).medium_beyond(hit.n, ray.d);
                assert_eq!(medium, Some(0), "the disk's upper side is in the fog");
                let (_, t1) = fog.field().bounds().intersect(&ray, 0.0, f32::INFINITY).unwrap();
                let model = fog.model();
                let law = match ff {
                    FirstFlight::Reciprocal => model.first_flight_law(FirstFlight::Reciprocal),
                    _ => model.scatter_law(),
                };
                let od = crate::common::reference::OpticalDepth::new(fog.field(), law, ray, 0.0, t1, 0.0);
                let escape_cdf = od.cdf(t1 as f64);
                let mut u: Vec<f64> = (0..n)
                    .map(|i| {
                        let mut sampler = Sampler::new(17 + k as u64, i, 0);
                        let mut stats = TrackStats::default();
                        let mut state = RayState::new(ray, medium, FlightStart::Uncorrelated { s0: 0.0 });
                        match next_event(scene, &mut state, &mut sampler, &mut stats, || {}) {
                            Event::Collision(t) => {
                                assert_eq!(state.ray.o, ray.o, "collides on the ray it started on");
                                od.cdf(t as f64)
                            }
                            Event::Escape => {
                                let v = Sampler::new(99, i, k as u64).next_f32() as f64;
                                escape_cdf + v * (1.0 - escape_cdf)
                            }
                            Event::Surface(_) => panic!("no surface above the disk but the box"),
                        }
                    })
                    .collect();
                let p = ks_test(&mut u, |x| x.clamp(0.0, 1.0)).p_value;
                family.check(&format!("{name} {ff} direction {k} (escape mass {:.3})", 1.0 - escape_cdf), p);
            }
        }
    }
    family.finish();
}

/// Which media are alone in their box (the shortcut that spares flights a surface search):
/// a one-medium box world and cornell-fog's fog are; a box with a sphere inside it is not, nor
/// is a box whose face another shape touches. Only the one-box worlds are their box alone
/// (vacuum rays clipped against it, flights out of it escaped).
#[test]
fn media_alone_in_their_box_are_recognized() {
    let head = "[camera]\ntype = \"perspective\"\norigin = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 40.0\nwidth = 4\nheight = 4\n\
                [light]\ntype = \"constant\"\nradiance = 1.0\n";
    let fog = "[[medium]]\nname = \"fog\"\nalbedo = 0.5\n[medium.density]\ntype = \"constant\"\nvalue = 1.0\n\
               [[shape]]\ntype = \"box\"\ninterior = \"fog\"\n";
    let legacy = format!(
        "{head}[medium]\nbox_min = [-1.0, -1.0, -1.0]\nbox_max = [1.0, 1.0, 1.0]\nalbedo = 0.5\n\
         [medium.density]\ntype = \"constant\"\nvalue = 1.0\n"
    );
    let sphere_inside =
        format!("{head}{fog}[[shape]]\ntype = \"sphere\"\nradius = 0.5\nexterior = \"fog\"\n");
    let touching = format!(
        "{head}{fog}[[material]]\nname = \"w\"\ntype = \"diffuse\"\nreflectance = 0.5\n\
         [[shape]]\ntype = \"rectangle\"\nmaterial = \"w\"\ntransform = {{ translate = [0.0, 0.0, -1.0] }}\n"
    );
    let cornell =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell-fog.toml")).unwrap();
    // (name, text, alone in its box, the box is the whole world)
    for (name, text, want, sole) in [
        ("one medium in a box", legacy, true, true),
        ("a box of fog alone", format!("{head}{fog}"), true, true),
        ("a sphere inside the box", sphere_inside, false, false),
        ("a wall touching the box", touching, false, false),
        ("cornell-fog", cornell, true, false),
    ] {
        let loaded = load(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(loaded.scene.alone_in_box, vec![want], "{name}");
        assert_eq!(loaded.scene.sole_box_medium, sole.then_some(0), "{name}");
    }
}

/// A box of fog with a diffuse sphere inside, seen by a camera on +z; a diffuse wall between
/// them hides the fog's x < 0 half; a point light above.
fn pilot_world(structure: &str) -> String {
    format!(
        "[render]\nmax_depth = 16\n\
         [camera]\ntype = \"perspective\"\norigin = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 40.0\nwidth = 32\nheight = 32\n\
         [light]\ntype = \"point\"\nposition = [0.0, 3.0, 0.0]\nintensity = 10.0\n\
         [[material]]\nname = \"white\"\ntype = \"diffuse\"\nreflectance = 0.8\n\
         [[medium]]\nname = \"fog\"\nalbedo = 0.9\n[medium.density]\ntype = \"noise\"\nK = 2.0\nE = 2.0\nres = 8\n\
         [medium.model]\ntype = \"gamma2\"\n[medium.majorant]\nstructure = \"{structure}\"\n\
         [[shape]]\ntype = \"box\"\ninterior = \"fog\"\n\
         [[shape]]\ntype = \"sphere\"\nradius = 0.3\nmaterial = \"white\"\nexterior = \"fog\"\n\
         [[shape]]\ntype = \"rectangle\"\nmaterial = \"white\"\ntransform = {{ translate = [-1.0, 0.0, 2.0], scale = [1.0, 2.0, 1.0] }}\n"
    )
}

/// `auto`'s world pilots are the rays a render tracks through the medium: camera flights only
/// where the camera sees the medium (never behind the wall), flights from surfaces starting on
/// the sphere or the wall and heading into the fog, every flight and shadow piece ending at the
/// next surface, shadow rays from collisions towards the light; the same on every run, and
/// what `auto` priced.
#[test]
fn world_pilots_are_the_rays_a_render_tracks() {
    use kiri::geometry::Vec3;
    use kiri::integrator::IntegratorKind;
    use kiri::integrator::pilots::world_pilots;
    use kiri::tracking::{FlightStart, PilotRayKind};

    // Tracked through the structure `auto`'s world pilots are recorded through (a 16³ grid of
    // method B's direct bound): the same rays as `auto` records.
    let loaded = load(&pilot_world("grid-b-direct")).unwrap();
    let scene = &loaded.scene;
    let opts = loaded.settings.path;
    let pilots = world_pilots(scene, &opts, IntegratorKind::VolPath, &[true]);
    assert_eq!(pilots, world_pilots(scene, &opts, IntegratorKind::VolPath, &[true]), "seeded");
    let pilots = &pilots[0];
    let camera = Vec3::new(0.0, 0.0, 4.0);
    let light = Vec3::new(0.0, 3.0, 0.0);
    let inside = |p: Vec3| p.abs().max_element() <= 1.0 + 1e-4;
    let (mut from_camera, mut from_sphere, mut from_wall, mut scattered, mut shadow) = (0, 0, 0, 0, 0);
    for r in &pilots.rays {
        // Every stretch ends at the next surface along its ray: the sphere or the box's face
        // (a shadow ray's last piece ends at the light, before it).
        let next = scene.shapes.intersect(&r.ray, r.t_min, f32::INFINITY).map_or(f32::INFINITY, |h| h.t);
        if r.kind == PilotRayKind::Flight {
            assert_eq!(r.t_max, next, "{r:?}");
        } else {
            assert!(r.t_max <= next, "{r:?}");
        }
        // ... and crosses the fog.
        let fog = kiri::geometry::Aabb::new(Vec3::splat(-1.0), Vec3::ONE);
        assert!(fog.intersect(&r.ray, r.t_min, r.t_max).is_some(), "{r:?} misses the fog");
        let o = r.ray.o;
        match (r.kind, r.start) {
            (PilotRayKind::Flight, FlightStart::Uncorrelated { .. }) if o == camera => {
                // The wall covers x <= 0 at z = 2, so a visible entry point has x >= 0.
                assert!(r.ray.d.x >= 0.0, "a camera flight behind the wall: {r:?}");
                from_camera += 1;
            }
            (PilotRayKind::Flight, FlightStart::Uncorrelated { .. }) => {
                if (o.length() - 0.3).abs() < 1e-3 {
                    assert!(r.ray.d.dot(o) > 0.0, "a flight into the sphere: {r:?}");
                    from_sphere += 1;
                } else {
                    assert!((o.z - 2.0).abs() < 1e-3 && o.x <= 0.0, "not on a surface: {r:?}");
                    from_wall += 1;
                }
            }
            (PilotRayKind::Flight, FlightStart::Scattered { .. }) => {
                assert!(inside(o), "{r:?}");
                scattered += 1;
            }
            (PilotRayKind::Shadow, start) => {
                let towards = (light - o).normalize();
                assert!(r.ray.d.normalize().dot(towards) > 0.9999, "not towards the light: {r:?}");
                assert!(r.t_max <= (light - o).length() / r.ray.d.length() + 1e-4, "{r:?}");
                if matches!(start, FlightStart::Scattered { .. }) {
                    assert!(inside(o), "{r:?}");
                }
                shadow += 1;
            }
        }
    }
    println!(
        "{} paths: camera {from_camera}, sphere {from_sphere}, wall {from_wall}, scattered {scattered}, shadow {shadow}",
        pilots.paths
    );
    for (what, n) in
        [("camera", from_camera), ("sphere", from_sphere), ("scattered", scattered), ("shadow", shadow)]
    {
        assert!(n > 20, "{what}: {n}");
    }

    // `auto` prices the same rays, less the camera flights its frustum structure takes, and
    // chooses the same on every load.
    let a = load(&pilot_world("auto")).unwrap();
    let b = load(&pilot_world("auto")).unwrap();
    let choice = a.scene.media[0].tracked.auto_choice().expect("auto");
    assert_eq!(Some(choice), b.scene.media[0].tracked.auto_choice());
    let priced = pilots.rays.len() - from_camera;
    match choice.pilots {
        kiri::tracking::auto::PilotSummary::World { paths, flights, shadow: s } => {
            assert_eq!((paths, flights + s), (pilots.paths, priced), "{choice}");
        }
        other => panic!("priced on {other:?}"),
    }
}

/// The slab under Bitterli et al. 2018's framework (`framework = "optical-depth"`): a camera
/// flight enters from vacuum, uncorrelated, so the slab transmits the family's T_ss of its
/// optical depth τd; split at an index-matched plane, each half starts afresh: T_ss(τd/2)².
#[test]
fn an_optical_depth_slab_transmits_the_surface_survival() {
    let (tau, d) = (1.5f64, 0.8f64);
    let x = tau * d;
    let od = |text: String, family: &str| {
        text.replace("albedo = 0.0\n", "albedo = 0.0\nframework = \"optical-depth\"\n")
            .replace("[medium.model]\ntype = \"exponential\"", &format!("[medium.transmittance]\n{family}"))
    };
    /// T_ss of a family, as a function of the optical depth.
    type Survival = fn(f64) -> f64;
    let cases: [(&str, Survival); 3] = [
        ("type = \"erlang\"\nrate = 2.0", |x| (1.0 + x) * (-2.0 * x).exp()),
        ("type = \"quadratic\"\nmax_t = 2.0", |x| (1.0 - x / 2.0).powi(2)),
        ("type = \"double_exponential\"\nsigma_a = 1.0\nsigma_b = 10.0", |x| {
            0.5 * ((-x).exp() + (-10.0 * x).exp())
        }),
    ];
    let mut family = TestFamily::new(1e-3, 2 * cases.len());
    for (spec, t_ss) in cases {
        let whole = od(slab_scene("type = \"exponential\"", "reciprocal", tau as f32, d as f32, false), spec);
        check_slab(&mut family, &whole, t_ss(x), &format!("{} whole", spec.replace('\n', " ")));
        let split = od(slab_scene("type = \"exponential\"", "reciprocal", tau as f32, d as f32, true), spec);
        check_slab(&mut family, &split, t_ss(0.5 * x).powi(2), &format!("{} split", spec.replace('\n', " ")));
    }
    family.finish();
}
