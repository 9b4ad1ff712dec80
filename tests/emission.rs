//! Glowing media against closed forms: with no scattering and a uniform emission L_e, a ray
//! through a medium of constant τ over a length d sees L_e (1 − T(d)) when the particles glow
//! (T the flight's own survival: each law under each first-flight convention) and
//! L_e ∫₀^d T dt from a source independent of the particles — also where there are no
//! particles at all (a flame without smoke); the same through a slab between index-matched
//! planes, whose flights start at the surface.

use kiri::integrator::{RenderSettings, StopCondition, render};
use kiri::scene_file::{self, SceneDoc};
use kiri::stats::{TestFamily, z_test};

fn load(text: &str) -> kiri::scene::Scene {
    let file = scene_file::parse(text, "test scene").unwrap();
    SceneDoc { file, dir: std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")), name: "test scene".into() }
        .build()
        .unwrap_or_else(|e| panic!("{e}: {:?}", std::error::Error::source(&e)))
        .scene
}

/// A box z ∈ [0, d] of constant τ, albedo 0, emitting `le` from `source`, seen along −z by an
/// orthographic camera at z = 3 under a black sky; `slab`: bounded by two index-matched planes
/// instead of its own box.
fn scene(model: &str, first_flight: &str, tau: f32, d: f32, source: &str, slab: bool) -> String {
    let medium = format!(
        "albedo = 0.0\nfirst_flight = \"{first_flight}\"\n[medium.density]\ntype = \"constant\"\nvalue = {tau}\n\
         [medium.model]\n{model}\n[medium.emission]\nsource = \"{source}\"\nradiance = [2.0, 1.0, 0.5]\n"
    );
    let camera = "[render]\nmax_depth = 8\n[camera]\ntype = \"orthographic\"\norigin = [0.0, 0.0, 3.0]\n\
                  target = [0.0, 0.0, 0.0]\nview_width = 1.0\nwidth = 3\nheight = 3\n\
                  [light]\ntype = \"constant\"\nradiance = 0.0\n";
    if slab {
        format!(
            "{camera}[[medium]]\nname = \"slab\"\nbox_min = [-5.0, -5.0, 0.0]\nbox_max = [5.0, 5.0, {d}]\n{medium}\
             [[shape]]\ntype = \"rectangle\"\ninterior = \"slab\"\ntransform = {{ translate = [0.0, 0.0, {d}], scale = [5.0, 5.0, 1.0] }}\n\
             [[shape]]\ntype = \"rectangle\"\nexterior = \"slab\"\ntransform = {{ scale = [5.0, 5.0, 1.0] }}\n"
        )
    } else {
        format!("{camera}[medium]\nbox_min = [-2.0, -2.0, 0.0]\nbox_max = [2.0, 2.0, {d}]\n{medium}")
    }
}

/// Survival at constant τ after a flight of length t that starts at age s0, by law and
/// convention (`reciprocal`: T_u from the entry).
fn survival(model: &str, ff: &str, tau: f64, t: f64, s0: f64) -> f64 {
    let t_of = |s: f64| match model {
        "exponential" => (-tau * s).exp(),
        "gamma2" => (1.0 + tau * s) * (-tau * s).exp(),
        _ => unreachable!(),
    };
    match (model, ff) {
        ("gamma2", "reciprocal") => (1.0 + 0.5 * tau * t) * (-tau * t).exp(),
        (_, "origin") => t_of(s0 + t) / t_of(s0),
        _ => t_of(t),
    }
}

fn check(family: &mut TestFamily, text: &str, expected: [f64; 3], name: &str) {
    let scene = load(text);
    let r = render(&scene, &RenderSettings { stop: StopCondition::Spp(2048), seed: 5, ..Default::default() })
        .unwrap();
    let n = r.film.pixels.len() as f64;
    for (k, &expected) in expected.iter().enumerate() {
        let (mut sum, mut var) = (0.0, 0.0);
        for p in &r.film.pixels {
            sum += p.mean()[k];
            var += p.variance_of_mean()[k];
        }
        let (mean, se) = (sum / n, var.sqrt() / n);
        let p = if se == 0.0 {
            f64::from((mean - expected).abs() <= 1e-5 * expected)
        } else {
            z_test(mean, se, expected)
        };
        family.check(&format!("{name} ch {k}: {mean:.5} vs {expected:.5} (±{se:.5})"), p);
    }
}

#[test]
fn uniform_emission_without_scattering_has_its_closed_form() {
    let (tau, d) = (1.5f64, 0.8f64);
    let le = [2.0, 1.0, 0.5];
    let cases =
        [("exponential", "reciprocal"), ("gamma2", "reciprocal"), ("gamma2", "entry"), ("gamma2", "origin")];
    let mut family = TestFamily::new(1e-3, (cases.len() * 4 + 1) * 3);
    for (model, ff) in cases {
        let law = format!("type = \"{model}\"");
        // The camera is 3 − d above the box's top: that is the age at entry under `origin`.
        let s0 = 3.0 - d;
        let t_end = survival(model, ff, tau, d, s0);
        // ∫₀^d T dt by Simpson's rule on 2,000 intervals (T is smooth).
        let m = 2000;
        let h = d / m as f64;
        let integral: f64 = (0..=m)
            .map(|i| {
                let w = if i == 0 || i == m {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * survival(model, ff, tau, i as f64 * h, s0)
            })
            .sum::<f64>()
            * h
            / 3.0;
        for slab in [false, true] {
            let name = format!("{model} {ff} {}", if slab { "slab" } else { "box" });
            // From vacuum the camera ray crosses the top plane as it is, so `origin` ages it
            // from the camera in both worlds.
            let text = scene(&law, ff, tau as f32, d as f32, "particles", slab);
            check(&mut family, &text, le.map(|l| l * (1.0 - t_end)), &format!("particles {name}"));
            let text = scene(&law, ff, tau as f32, d as f32, "independent", slab);
            check(&mut family, &text, le.map(|l| l * integral), &format!("independent {name}"));
        }
    }
    // A flame without smoke: no particles, an independent source, L = L_e d exactly.
    let text = scene("type = \"exponential\"", "reciprocal", 0.0, d as f32, "independent", false);
    check(&mut family, &text, le.map(|l| l * d), "independent, no particles");
    family.finish();
}
