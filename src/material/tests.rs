//! Tests across all BSDFs: χ² of `sample` against `pdf`, weight = eval/pdf, reciprocity, the
//! white furnace, sidedness, the interface, validation and the scene-file form.

use super::*;
use crate::sampler::Sampler;
use crate::sampling::{UNIFORM_SPHERE_PDF, sample_uniform_sphere};
use crate::stats::sphere::{PolarBins, SphereGrid, chi2_with_probabilities};
use crate::stats::{MeanVar, TestFamily, z_test};

/// wo at polar angle `deg` from +z (exterior) or from −z (interior), azimuth 30°.
fn wo_at(deg: f32, interior: bool) -> Vec3 {
    let (s, c) = deg.to_radians().sin_cos();
    let (sp, cp) = 30.0_f32.to_radians().sin_cos();
    Vec3::new(s * cp, s * sp, if interior { -c } else { c })
}

/// The wo of every test: normal, 45° and grazing 85°.
const ANGLES: [f32; 3] = [0.0, 45.0, 85.0];

/// The roughnesses tested: nearly smooth, medium, rough.
const ALPHAS: [f32; 3] = [0.05, 0.3, 0.7];

/// The index ratios tested: glass in air and an air pocket in glass.
const ETAS: [f32; 2] = [1.5, 1.0 / 1.5];

/// A coloured metal (roughly copper).
fn copper(alpha: f32) -> Bsdf {
    Bsdf::RoughConductor { eta: Rgb::new(0.2, 0.9, 1.1), k: Rgb::new(3.9, 2.5, 2.4), alpha }
}

/// Every non-delta material with the sides it is tested from: diffuse and rough conductor
/// from the exterior (and two-sided from the interior), rough dielectric from both sides.
fn non_delta_cases() -> Vec<(Material, Vec3)> {
    let mut cases = Vec::new();
    let diffuse = Bsdf::Diffuse { reflectance: Rgb::new(0.9, 0.5, 0.1) };
    for deg in ANGLES {
        cases.push((Material::new(diffuse.clone()), wo_at(deg, false)));
        cases.push((Material { bsdf: diffuse.clone(), two_sided: true }, wo_at(deg, true)));
    }
    for alpha in ALPHAS {
        for deg in ANGLES {
            cases.push((Material::new(copper(alpha)), wo_at(deg, false)));
        }
        cases.push((Material { bsdf: copper(alpha), two_sided: true }, wo_at(45.0, true)));
    }
    for eta in ETAS {
        for alpha in ALPHAS {
            for interior in [false, true] {
                for deg in ANGLES {
                    cases.push((Material::new(Bsdf::RoughDielectric { eta, alpha }), wo_at(deg, interior)));
                }
            }
        }
    }
    cases
}

/// Draws a sample with `u_lobe` from a second stream (the χ² harness hands out only `u`).
fn sampler_with_lobe(
    material: &Material,
    wo: Vec3,
    seed: u64,
) -> impl FnMut([f32; 2]) -> Option<BsdfSample> + '_ {
    let mut lobe = Sampler::new(seed, 1, 0);
    move |u| material.sample(wo, lobe.next_f32(), u)
}

/// χ² of sampled directions on a 36 × 72 grid in θ about the normal (the horizon is a row
/// boundary), expected counts by quadrature of `pdf` (4 × 4 sub-cells of 5 × 5
/// Gauss–Legendre nodes each), failed samples as one more cell. 5·10⁵ samples per case; the
/// family-wise false-alarm rate is 0.01 (Šidák over all 54 cases).
#[test]
fn chi2_sample_matches_pdf() {
    let cases = non_delta_cases();
    let mut fam = TestFamily::new(0.01, cases.len());
    for (i, (material, wo)) in cases.iter().enumerate() {
        let grid = SphereGrid::with_bins(Vec3::Z, 36, 72, PolarBins::Theta);
        let probs = grid.cell_probabilities(|wi| f64::from(material.pdf(*wo, wi)), 4, 4);
        let seed = 100 + i as u64;
        let mut draw = sampler_with_lobe(material, *wo, seed);
        let p = chi2_with_probabilities(&grid, &probs, 500_000, seed, |u| draw(u).map(|s| s.wi));
        fam.check(&format!("{material:?}, wo = {wo}"), p);
    }
    fam.finish();
}

/// For non-delta samples, `weight` = eval/pdf and `pdf` = `Material::pdf` (relative 1e-4;
/// both are computed in f32 from the same direction), with unit, finite `wi`.
#[test]
fn sample_weight_is_eval_over_pdf() {
    let mut s = Sampler::new(7, 0, 0);
    for (material, wo) in non_delta_cases() {
        for _ in 0..20_000 {
            let Some(smp) = material.sample(wo, s.next_f32(), s.next_2d()) else { continue };
            assert!(!smp.delta && (smp.wi.length() - 1.0).abs() < 1e-5, "{material:?}: {smp:?}");
            let pdf = material.pdf(wo, smp.wi);
            let eval = material.eval(wo, smp.wi);
            assert!(pdf > 0.0 && (smp.pdf - pdf).abs() <= 1e-4 * pdf, "{material:?}: {} vs {pdf}", smp.pdf);
            let want = eval / pdf;
            assert!(
                (smp.weight - want).abs().max_element() <= 1e-4 * want.max_element().max(1e-6),
                "{material:?}, wo = {wo}, wi = {}: weight {} vs eval/pdf {want}",
                smp.wi,
                smp.weight
            );
            assert_eq!(smp.transmitted, smp.wi.z * wo.z < 0.0);
        }
    }
}

/// f(wo, wi) = f(wi, wo) for reflection (eval divided by |cos θᵢ|), relative 1e-4.
#[test]
fn reflection_is_reciprocal() {
    let mut s = Sampler::new(9, 0, 0);
    for (material, _) in non_delta_cases() {
        for _ in 0..5000 {
            let (a, b) = (sample_uniform_sphere(s.next_2d()), sample_uniform_sphere(s.next_2d()));
            if a.z * b.z <= 0.0 || a.z.abs() < 1e-3 || b.z.abs() < 1e-3 {
                continue;
            }
            let fab = material.eval(a, b) / b.z.abs();
            let fba = material.eval(b, a) / a.z.abs();
            assert!((fab - fba).abs().max_element() <= 1e-4 * fab.max_element().max(1e-6), "{material:?}");
        }
    }
}

/// White furnace of the diffuse BSDF with reflectance 1, from both estimators: the sample
/// weight (exactly 1 per sample) and eval / (1/4π) over uniform directions, whose mean is 1
/// (z-test, family α = 0.01 over the three angles).
#[test]
fn furnace_diffuse() {
    let white = Material::new(Bsdf::Diffuse { reflectance: Rgb::ONE });
    let mut fam = TestFamily::new(0.01, ANGLES.len());
    let mut s = Sampler::new(21, 0, 0);
    for deg in ANGLES {
        let wo = wo_at(deg, false);
        let mut by_eval = MeanVar::default();
        for _ in 0..200_000 {
            let smp = white.sample(wo, s.next_f32(), s.next_2d()).unwrap();
            assert_eq!(smp.weight, Rgb::ONE);
            let wi = sample_uniform_sphere(s.next_2d());
            by_eval.push(f64::from(white.eval(wo, wi).x / UNIFORM_SPHERE_PDF));
        }
        eprintln!("diffuse furnace at {deg}°: by eval {:.5} ± {:.5}", by_eval.mean(), by_eval.std_error());
        fam.check(
            &format!("diffuse furnace by eval at {deg}°"),
            z_test(by_eval.mean(), by_eval.std_error(), 1.0),
        );
    }
    fam.finish();
}

/// Fresnel reflectance from Snell's law in the sine/tangent form, in f64 — independent of
/// [`fresnel::fresnel_dielectric`]. n_o on the side of the incident direction.
fn fresnel_reference(cos_o: f64, n_o: f64, n_i: f64) -> f64 {
    let th_o = cos_o.abs().acos();
    let sin_t = n_o / n_i * th_o.sin();
    if sin_t >= 1.0 {
        return 1.0;
    }
    let th_t = sin_t.asin();
    if th_o == 0.0 {
        return ((n_i - n_o) / (n_i + n_o)).powi(2);
    }
    let r_s = ((th_o - th_t).sin() / (th_o + th_t).sin()).powi(2);
    let r_p = ((th_o - th_t).tan() / (th_o + th_t).tan()).powi(2);
    0.5 * (r_s + r_p)
}

/// Smooth dielectric: energy is conserved sample by sample (weight 1 for a reflection,
/// (n_o/n_i)² for a refraction, i.e. 1 once the radiance factor is removed), and the
/// reflected fraction is the Fresnel reflectance (z-test, family α = 0.01 over 12 cases:
/// η ∈ {1.5, 1/1.5} × three angles × both sides; cases in total internal reflection must
/// reflect every sample).
#[test]
fn furnace_smooth_dielectric() {
    let mut fam = TestFamily::new(0.01, 12);
    let mut s = Sampler::new(23, 0, 0);
    for eta in [1.5_f32, 1.0 / 1.5] {
        for interior in [false, true] {
            for deg in ANGLES {
                let m = Material::new(Bsdf::Dielectric { eta });
                let wo = wo_at(deg, interior);
                let (n_o, n_i) = if interior { (f64::from(eta), 1.0) } else { (1.0, f64::from(eta)) };
                let r_want = fresnel_reference(f64::from(wo.z), n_o, n_i);
                let (mut reflected, mut energy) = (MeanVar::default(), MeanVar::default());
                for _ in 0..100_000 {
                    let smp = m.sample(wo, s.next_f32(), s.next_2d()).unwrap();
                    assert!(smp.delta && m.eval(wo, smp.wi) == Rgb::ZERO && m.pdf(wo, smp.wi) == 0.0);
                    let removed = if smp.transmitted { (n_i / n_o) as f32 * (n_i / n_o) as f32 } else { 1.0 };
                    let e = smp.weight.x * removed;
                    assert!((e - 1.0).abs() < 1e-5, "η = {eta}, wo = {wo}: energy {e}");
                    energy.push(f64::from(e));
                    reflected.push(if smp.transmitted { 0.0 } else { 1.0 });
                }
                let name =
                    format!("dielectric η = {eta}, wo = {wo}: R = {:.5} vs {r_want:.5}", reflected.mean());
                eprintln!("{name}, energy {:.6}", energy.mean());
                if r_want == 1.0 {
                    assert_eq!(reflected.mean(), 1.0, "{name}: total internal reflection");
                    fam.check(&name, 1.0);
                } else {
                    fam.check(&name, z_test(reflected.mean(), reflected.std_error(), r_want));
                }
            }
        }
    }
    fam.finish();
}

#[test]
fn two_sided_diffuse() {
    let r = Rgb::new(0.7, 0.4, 0.2);
    let one = Material::new(Bsdf::Diffuse { reflectance: r });
    let two = Material { two_sided: true, ..one.clone() };
    let wo = Vec3::new(0.3, -0.2, 0.8).normalize();
    let wi = Vec3::new(-0.5, 0.1, 0.6).normalize();
    let (wo_b, wi_b) = (flip_z(wo), flip_z(wi));
    assert_eq!(two.eval(wo_b, wi_b), one.eval(wo, wi));
    assert_eq!(two.pdf(wo_b, wi_b), one.pdf(wo, wi));
    assert_eq!(two.eval(wo, wi), one.eval(wo, wi));
    assert_eq!(one.eval(wo_b, wi_b), Rgb::ZERO);
    assert_eq!(one.pdf(wo_b, wi_b), 0.0);
    // From below, a two-sided reflector still does not transmit.
    assert_eq!(two.eval(wo_b, wi), Rgb::ZERO);
    let u = [0.3, 0.6];
    let front = one.sample(wo, 0.5, u).unwrap();
    let back = two.sample(wo_b, 0.5, u).unwrap();
    assert_eq!(back.wi, flip_z(front.wi));
    assert_eq!((back.weight, back.pdf, back.transmitted), (front.weight, front.pdf, false));
    assert!(one.sample(wo_b, 0.5, u).is_none());
}

#[test]
fn interface_passes_through() {
    let m = Material::new(Bsdf::Interface);
    assert!(m.is_interface() && !m.has_non_delta());
    let mut s = Sampler::new(3, 0, 0);
    for _ in 0..1000 {
        let wo = sample_uniform_sphere(s.next_2d());
        let smp = m.sample(wo, s.next_f32(), s.next_2d()).unwrap();
        assert_eq!(smp, BsdfSample { wi: -wo, weight: Rgb::ONE, pdf: 1.0, delta: true, transmitted: true });
        assert_eq!((m.eval(wo, -wo), m.pdf(wo, -wo)), (Rgb::ZERO, 0.0));
    }
    assert!(!Material::new(Bsdf::Dielectric { eta: 1.5 }).is_interface());
}

#[test]
fn validate_names_the_parameter() {
    let bad = |m: Material, words: &[&str]| {
        let msg = m.validate().unwrap_err().to_string();
        for w in words {
            assert!(msg.contains(w), "{msg:?} should mention {w:?}");
        }
    };
    assert!(Material::new(Bsdf::Diffuse { reflectance: Rgb::splat(0.5) }).validate().is_ok());
    assert!(Material { bsdf: Bsdf::Diffuse { reflectance: Rgb::ONE }, two_sided: true }.validate().is_ok());
    assert!(Material::new(Bsdf::Dielectric { eta: 1.0 / 1.33 }).validate().is_ok());
    assert!(Material::new(Bsdf::Interface).validate().is_ok());
    for r in [Rgb::new(1.1, 0.0, 0.0), Rgb::new(0.5, -0.1, 0.5), Rgb::new(0.5, f32::NAN, 0.5)] {
        bad(Material::new(Bsdf::Diffuse { reflectance: r }), &["reflectance"]);
    }
    for eta in [0.0, -1.5, f32::NAN, f32::INFINITY] {
        bad(Material::new(Bsdf::Dielectric { eta }), &["dielectric", "eta", &format!("{eta}")]);
    }
    bad(Material { bsdf: Bsdf::Dielectric { eta: 1.5 }, two_sided: true }, &["two_sided", "dielectric"]);
    bad(Material { bsdf: Bsdf::Interface, two_sided: true }, &["two_sided", "interface"]);
}

#[test]
fn scene_file_form() {
    let m: Material =
        toml::from_str("type = \"diffuse\"\nreflectance = [0.8, 0.5, 0.2]\ntwo_sided = true").unwrap();
    assert_eq!(m, Material { bsdf: Bsdf::Diffuse { reflectance: Rgb::new(0.8, 0.5, 0.2) }, two_sided: true });
    let m: Material = toml::from_str("type = \"dielectric\"\neta = 1.5").unwrap();
    assert_eq!(m, Material::new(Bsdf::Dielectric { eta: 1.5 }));
    let m: Material = toml::from_str("type = \"interface\"").unwrap();
    assert!(m.is_interface());
    let err = toml::from_str::<Material>("type = \"dielectric\"\neta = 1.5\nalbedo = 1").unwrap_err();
    assert!(err.to_string().contains("albedo"), "{err}");
    let err = toml::from_str::<Material>("type = \"plastic\"").unwrap_err();
    assert!(err.to_string().contains("plastic"), "{err}");
    // Round trip.
    let text = toml::to_string(&m).unwrap();
    assert_eq!(toml::from_str::<Material>(&text).unwrap(), m);
}

/// Transmission obeys the generalized reciprocity of radiance transport,
/// f(wi, wo) = (n_i/n_o)² f(wo, wi) with n_o, n_i the indices on the sides of wo and wi
/// (eval divided by |cos θᵢ|), relative 1e-3 (the f32 half-vector of near-grazing pairs).
#[test]
fn transmission_generalized_reciprocity() {
    let mut s = Sampler::new(13, 0, 0);
    for eta in ETAS {
        for alpha in ALPHAS {
            let m = Material::new(Bsdf::RoughDielectric { eta, alpha });
            let mut nonzero = 0;
            for _ in 0..20_000 {
                let (a, b) = (sample_uniform_sphere(s.next_2d()), sample_uniform_sphere(s.next_2d()));
                if a.z * b.z >= 0.0 || a.z.abs() < 1e-2 || b.z.abs() < 1e-2 {
                    continue;
                }
                let index = |v: Vec3| if v.z > 0.0 { 1.0 } else { eta };
                let fab = m.eval(a, b).x / b.z.abs();
                let fba = m.eval(b, a).x / a.z.abs();
                let want = (index(b) / index(a)).powi(2) * fab;
                assert!(
                    (fba - want).abs() <= 1e-3 * want.max(1e-6),
                    "η = {eta}, α = {alpha}: {fba} vs {want}"
                );
                nonzero += usize::from(fab > 0.0);
            }
            assert!(nonzero > 1000, "η = {eta}, α = {alpha}: only {nonzero} pairs transmit");
        }
    }
}

/// The albedo ∫ f |cos θᵢ| dωᵢ of `m` at `wo` by two estimators: the mean sample weight
/// (`n_sample` samples) and the mean of eval / (1/4π) over `n_uniform` uniform directions.
/// `removed` undoes the radiance factor of a transmission: (n_i/n_o)² at the pair's sides.
fn albedo(
    m: &Material,
    wo: Vec3,
    n_sample: usize,
    n_uniform: usize,
    seed: u64,
    removed: impl Fn(Vec3, Vec3) -> f32,
) -> (MeanVar, MeanVar) {
    let mut s = Sampler::new(seed, 0, 0);
    let (mut by_sample, mut by_eval) = (MeanVar::default(), MeanVar::default());
    for _ in 0..n_sample {
        let w = m.sample(wo, s.next_f32(), s.next_2d()).map_or(0.0, |smp| smp.weight.x * removed(wo, smp.wi));
        by_sample.push(f64::from(w));
    }
    for _ in 0..n_uniform {
        let wi = sample_uniform_sphere(s.next_2d());
        by_eval.push(f64::from(m.eval(wo, wi).x * removed(wo, wi) / UNIFORM_SPHERE_PDF));
    }
    (by_sample, by_eval)
}

/// p-value of the difference of two independent means.
fn two_sample_z(a: &MeanVar, b: &MeanVar) -> f64 {
    z_test(a.mean() - b.mean(), a.std_error().hypot(b.std_error()), 0.0)
}

/// Rough conductor with F = 1 (η = 0, k = 1): the albedo E(wo) is the GGX single-scattering
/// energy, below 1 by what multiple scattering between facets would add. Reference E by
/// Gauss–Legendre quadrature of eval in f64 on a grid about the mirror direction; both
/// estimators (2·10⁵ samples, 10⁶ uniform directions) z-tested against it, family α = 0.01
/// over 24 tests. Deterministic checks: every weight ≤ 1; E ≤ 1 + 1e-4; E decreases with α;
/// E > 0.99 at α = 0.05 for θ_o ≤ 45°; and at α = 1, θ_o = 0 the closed form E = 1 − ln 2:
/// there D(m) cos θ_m = cos θ_m / π, so with u = cos²θ_m uniform, wi at 2θ_m is below the
/// horizon for u < 1/2 and G1(wi) = 2 cos θᵢ / (1 + cos θᵢ) = (2u − 1)/u otherwise, whose
/// integral over u ∈ [1/2, 1] is 1 − ln 2 = 0.30685.
#[test]
fn furnace_rough_conductor() {
    let alphas = [0.05_f32, 0.3, 0.7, 1.0];
    let mut fam = TestFamily::new(0.01, 2 * alphas.len() * ANGLES.len());
    for deg in ANGLES {
        let wo = wo_at(deg, false);
        let mut previous = f64::INFINITY;
        for (i, alpha) in alphas.into_iter().enumerate() {
            let m = Material::new(Bsdf::RoughConductor { eta: Rgb::ZERO, k: Rgb::ONE, alpha });
            let grid = SphereGrid::with_bins(Vec3::new(-wo.x, -wo.y, wo.z), 120, 16, PolarBins::Theta);
            let e: f64 = grid.cell_probabilities(|wi| f64::from(m.eval(wo, wi).x), 8, 4).iter().sum();
            if alpha == 1.0 && deg == 0.0 {
                let exact = 1.0 - std::f64::consts::LN_2;
                assert!((e - exact).abs() < 1e-4, "E = {e}, closed form {exact}");
            }
            let (by_sample, by_eval) = albedo(&m, wo, 200_000, 1_000_000, 40 + i as u64, |_, _| 1.0);
            eprintln!(
                "conductor F = 1, α = {alpha}, θo = {deg}°: E = {e:.5} (quadrature), {:.5} ± {:.5} (sampling), \
                 {:.4} ± {:.4} (eval, uniform)",
                by_sample.mean(),
                by_sample.std_error(),
                by_eval.mean(),
                by_eval.std_error()
            );
            assert!(e <= 1.0 + 1e-4 && e < previous + 1e-6, "α = {alpha}, θo = {deg}°: E = {e}");
            if alpha == 0.05 && deg <= 45.0 {
                assert!(e > 0.99, "α = {alpha}, θo = {deg}°: E = {e}");
            }
            previous = e;
            let name = format!("conductor α = {alpha}, θo = {deg}°");
            fam.check(&format!("{name}: sampling"), z_test(by_sample.mean(), by_sample.std_error(), e));
            fam.check(&format!("{name}: eval"), z_test(by_eval.mean(), by_eval.std_error(), e));
        }
    }
    let m = Material::new(Bsdf::RoughConductor { eta: Rgb::ZERO, k: Rgb::ONE, alpha: 0.7 });
    let mut s = Sampler::new(41, 0, 0);
    for _ in 0..10_000 {
        let wo = sample_uniform_sphere(s.next_2d()) * Vec3::new(1.0, 1.0, 1.0);
        if let Some(smp) = m.sample(Vec3::new(wo.x, wo.y, wo.z.abs()), 0.5, s.next_2d()) {
            assert!(smp.weight.max_element() <= 1.0);
        }
    }
    fam.finish();
}

/// Rough dielectric, radiance factor removed: R + T ≤ 1 (every weight is G1 ≤ 1), ≈ 1 for
/// small α away from grazing (> 0.98 at α = 0.05, θ_o ≤ 45°, exterior), and the two
/// estimators (2·10⁵ samples, 5·10⁵ uniform directions) agree by a two-sample z-test, family
/// α = 0.01 over all 36 cases.
#[test]
fn furnace_rough_dielectric() {
    let mut fam = TestFamily::new(0.01, ETAS.len() * ALPHAS.len() * 2 * ANGLES.len());
    let mut seed = 60;
    for eta in ETAS {
        let index = |v: Vec3| if v.z > 0.0 { 1.0 } else { eta };
        let removed = |wo: Vec3, wi: Vec3| (index(wi) / index(wo)).powi(2);
        for alpha in ALPHAS {
            let m = Material::new(Bsdf::RoughDielectric { eta, alpha });
            for interior in [false, true] {
                for deg in ANGLES {
                    let wo = wo_at(deg, interior);
                    seed += 1;
                    let (by_sample, by_eval) = albedo(&m, wo, 200_000, 500_000, seed, removed);
                    let name = format!("dielectric η = {eta}, α = {alpha}, wo = {wo}");
                    eprintln!(
                        "{name}: R + T = {:.5} ± {:.5} (sampling), {:.4} ± {:.4} (eval, uniform)",
                        by_sample.mean(),
                        by_sample.std_error(),
                        by_eval.mean(),
                        by_eval.std_error()
                    );
                    assert!(by_sample.mean() <= 1.0 + 1e-9, "{name}");
                    if alpha == 0.05 && deg <= 45.0 && !interior && eta > 1.0 {
                        assert!(by_sample.mean() > 0.98, "{name}: R + T = {}", by_sample.mean());
                    }
                    fam.check(&name, two_sample_z(&by_sample, &by_eval));
                }
            }
        }
    }
    fam.finish();
}

#[test]
fn validate_rough() {
    let ok = |b: Bsdf| assert!(Material::new(b.clone()).validate().is_ok(), "{b:?}");
    ok(Bsdf::RoughDielectric { eta: 1.5, alpha: 0.05 });
    ok(Bsdf::RoughDielectric { eta: 1.0 / 1.5, alpha: 2.0 });
    ok(Bsdf::RoughConductor { eta: Rgb::ZERO, k: Rgb::ONE, alpha: 0.3 });
    ok(Bsdf::RoughConductor { eta: Rgb::splat(1.5), k: Rgb::ZERO, alpha: 0.3 });
    assert!(Material { bsdf: copper(0.3), two_sided: true }.validate().is_ok());
    let err = |b: Bsdf, two_sided: bool| Material { bsdf: b, two_sided }.validate().unwrap_err().to_string();
    for alpha in [0.0, -0.1, 1e-5, f32::NAN, f32::INFINITY] {
        let msg = err(Bsdf::RoughDielectric { eta: 1.5, alpha }, false);
        assert!(msg.contains("roughdielectric") && msg.contains("alpha"), "{msg}");
        let msg = err(Bsdf::RoughConductor { eta: Rgb::ONE, k: Rgb::ONE, alpha }, false);
        assert!(msg.contains("roughconductor") && msg.contains("alpha"), "{msg}");
    }
    assert!(err(Bsdf::RoughDielectric { eta: 1.0, alpha: 0.1 }, false).contains("differ from 1"));
    assert!(err(Bsdf::RoughDielectric { eta: -1.5, alpha: 0.1 }, false).contains("eta"));
    assert!(err(Bsdf::RoughDielectric { eta: 1.5, alpha: 0.1 }, true).contains("two_sided"));
    for (eta, k) in
        [(Rgb::ZERO, Rgb::new(1.0, 0.0, 1.0)), (Rgb::splat(-0.1), Rgb::ONE), (Rgb::ONE, Rgb::splat(f32::NAN))]
    {
        let msg = err(Bsdf::RoughConductor { eta, k, alpha: 0.1 }, false);
        assert!(msg.contains("eta") && msg.contains(" k"), "{msg}");
    }
}

#[test]
fn scene_file_rough() {
    let m: Material = toml::from_str("type = \"roughconductor\"\nalpha = 0.2").unwrap();
    assert_eq!(m.bsdf, Bsdf::RoughConductor { eta: Rgb::ZERO, k: Rgb::ONE, alpha: 0.2 });
    let m: Material =
        toml::from_str("type = \"roughconductor\"\neta = [0.2, 0.9, 1.1]\nk = [3.9, 2.5, 2.4]\nalpha = 0.2\ntwo_sided = true")
            .unwrap();
    assert_eq!(m, Material { bsdf: copper(0.2), two_sided: true });
    let m: Material = toml::from_str("type = \"roughdielectric\"\neta = 1.5\nalpha = 0.1").unwrap();
    assert_eq!(m.bsdf, Bsdf::RoughDielectric { eta: 1.5, alpha: 0.1 });
    assert!(
        toml::from_str::<Material>("type = \"roughdielectric\"\neta = 1.5").is_err(),
        "alpha is required"
    );
}

/// Every material, at random and adversarial directions (poles, the horizon, tiny z): samples
/// are unit, finite, with positive pdf and non-negative weight; eval and pdf are finite and
/// non-negative everywhere.
#[test]
fn finite_everywhere() {
    let mut materials: Vec<Material> = non_delta_cases().into_iter().map(|(m, _)| m).collect();
    for eta in ETAS {
        materials.push(Material::new(Bsdf::Dielectric { eta }));
        materials.push(Material::new(Bsdf::RoughDielectric { eta, alpha: MIN_ALPHA }));
        materials.push(Material::new(Bsdf::RoughDielectric { eta, alpha: 5.0 }));
    }
    materials.push(Material::new(Bsdf::RoughConductor { eta: Rgb::ZERO, k: Rgb::ONE, alpha: MIN_ALPHA }));
    materials.push(Material::new(Bsdf::Interface));
    let mut s = Sampler::new(17, 0, 0);
    let mut dirs = vec![Vec3::Z, Vec3::NEG_Z, Vec3::X, Vec3::new(0.6, 0.8, 1e-7), Vec3::new(0.6, 0.8, -1e-7)];
    dirs.extend((0..300).map(|_| sample_uniform_sphere(s.next_2d())));
    for m in &materials {
        for &wo in &dirs {
            for _ in 0..20 {
                if let Some(smp) = m.sample(wo, s.next_f32(), s.next_2d()) {
                    assert!((smp.wi.length() - 1.0).abs() < 1e-4, "{m:?} {wo}: {smp:?}");
                    assert!(smp.pdf.is_finite() && smp.pdf > 0.0, "{m:?} {wo}: {smp:?}");
                    assert!(smp.weight.is_finite() && smp.weight.min_element() >= 0.0, "{m:?} {wo}: {smp:?}");
                }
                let wi = sample_uniform_sphere(s.next_2d());
                for (a, b) in [(wo, wi), (wo, -wo), (wo, flip_z(wo)), (wo, dielectric::reflect(wo))] {
                    let (f, p) = (m.eval(a, b), m.pdf(a, b));
                    assert!(
                        f.is_finite() && f.min_element() >= 0.0 && p.is_finite() && p >= 0.0,
                        "{m:?} {a} {b}"
                    );
                }
            }
        }
    }
}
