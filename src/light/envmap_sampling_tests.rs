//! Statistical tests of the environment-map sampler: χ² of [`Envmap::sample`] against
//! [`Envmap::pdf`] in image space and on the sphere, the normalization of the pdf, and the
//! consistency of `sample` with `eval` and `pdf`, on adversarial maps (one hot texel, 1 × 1 and
//! 2 × 2 maps, black maps, rotated noise) and on the bundled sunset probe.
//!
//! They need only the map's public interface and, with their image-space χ² harness, are about
//! as long as the code they test, so they live in a file of their own rather than at the
//! bottom of `envmap.rs`.

use super::envmap::Envmap;
use super::mapping::EnvMapping;
use super::mapping::reference::{reference_direction, reference_st, rotate_y};
use crate::color::Rgb;
use crate::image_io::RgbImage;
use crate::image_io::testing::image;
use crate::sampler::Sampler;
use crate::sampling::sample_uniform_sphere;
use crate::stats::sphere::{GAUSS_LEGENDRE_5, SphereGrid, chi2_with_probabilities};
use crate::stats::{TestFamily, z_test};
use glam::{DVec3, Vec3};
use std::f64::consts::PI as PI64;
use std::path::Path;

/// The bundled copy of the sunset probe (1024 × 512, the map `kiri render` uses by default).
fn sunset() -> RgbImage {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/envmaps/sunset.exr");
    RgbImage::read(&path).unwrap_or_else(|e| panic!("the bundled probe must load: {e}"))
}

fn map(img: RgbImage, mapping: EnvMapping, rotation_deg: f32) -> Envmap {
    Envmap::new(img, mapping, 1.0, rotation_deg).unwrap()
}

/// A χ² grid in the map's image space: `cols × rows` cells over `(s, t) ∈ [0, 1)²`, each a
/// block of whole texels or a texel split evenly, so that the pdf is smooth inside every
/// (cell ∩ half texel) — the filter's kinks run through the texel centres — and the expected
/// counts can be integrated exactly. For an
/// equirectangular map this *is* a (θ, φ) grid in the map frame (θ = πt, φ = 2πs); for an
/// angular map it is a grid on the probe image.
struct ImageGrid {
    cols: usize,
    rows: usize,
}

impl ImageGrid {
    fn for_map(env: &Envmap) -> Self {
        let fit = |n: usize, target: usize| {
            if n.is_multiple_of(target) { target } else { n * target.div_ceil(n) }
        };
        let [w, h] = env.size();
        Self { cols: fit(w, 32), rows: fit(h, 16) }
    }

    fn cells(&self) -> usize {
        self.cols * self.rows
    }

    /// The cell of a world direction, found with the reference inverse mapping.
    fn cell(&self, env: &Envmap, d: Vec3) -> usize {
        let m = rotate_y(d.as_dvec3().normalize(), -f64::from(env.rotation_deg()));
        let [s, t] = reference_st(env.mapping(), m);
        let i = ((s * self.cols as f64) as usize).min(self.cols - 1);
        let j = ((t * self.rows as f64) as usize).min(self.rows - 1);
        j * self.cols + i
    }
}

/// ∫ `env.pdf` dω over every cell of `grid`: Gauss–Legendre (5 × 5, exact for the bilinear
/// image-space density) on every rectangle cell ∩ half texel with the reference mapping and
/// Jacobian; angular texels that straddle the rim (where the integrand jumps to 0) by the
/// midpoint rule on a fine sub-grid instead.
fn image_cell_probabilities(env: &Envmap, grid: &ImageGrid) -> Vec<f64> {
    let [w, h] = env.size();
    // Rectangles: the common refinement of the half-texel and cell grids.
    let lcm = |a: usize, b: usize| {
        let gcd = (1..=a.min(b)).rev().find(|&d| a.is_multiple_of(d) && b.is_multiple_of(d)).unwrap_or(1);
        a / gcd * b
    };
    let (nx, ny) = (lcm(2 * w, grid.cols), lcm(2 * h, grid.rows));
    let rot = f64::from(env.rotation_deg());
    let mut probs = vec![0.0; grid.cells()];
    for b in 0..ny {
        for a in 0..nx {
            let (s0, t0) = (a as f64 / nx as f64, b as f64 / ny as f64);
            let (ds, dt) = (1.0 / nx as f64, 1.0 / ny as f64);
            let cell = (b * grid.rows / ny) * grid.cols + a * grid.cols / nx;
            let mut integrate = |s: f64, t: f64, weight: f64| {
                if let Some((m, jac)) = reference_direction(env.mapping(), s, t) {
                    probs[cell] += f64::from(env.pdf(rotate_y(m, rot).as_vec3())) * jac * weight;
                }
            };
            let far = (2.0 * s0 - 1.0)
                .abs()
                .max((2.0 * (s0 + ds) - 1.0).abs())
                .hypot((2.0 * t0 - 1.0).abs().max((2.0 * (t0 + dt) - 1.0).abs()));
            if env.mapping() == EnvMapping::Angular && far > 1.0 {
                let k = (4096 / nx).max(4);
                for i in 0..k {
                    for j in 0..k {
                        let (s, t) =
                            (s0 + ds * (i as f64 + 0.5) / k as f64, t0 + dt * (j as f64 + 0.5) / k as f64);
                        integrate(s, t, ds * dt / (k * k) as f64);
                    }
                }
            } else {
                for &(xa, wa) in &GAUSS_LEGENDRE_5 {
                    for &(xb, wb) in &GAUSS_LEGENDRE_5 {
                        integrate(s0 + ds * xa, t0 + dt * xb, ds * dt * wa * wb);
                    }
                }
            }
        }
    }
    probs
}

/// χ² of `env.sample` against `env.pdf` on the map's [`ImageGrid`], 10⁶ samples; failed
/// samples (pdf 0) are a cell of their own, expected with the mass the pdf lacks.
fn chi2_image_grid(env: &Envmap, seed: u64) -> f64 {
    let grid = ImageGrid::for_map(env);
    let probs = image_cell_probabilities(env, &grid);
    let n = 1_000_000;
    let mut observed = vec![0.0; grid.cells() + 1];
    let mut s = Sampler::new(seed, 0, 0);
    for _ in 0..n {
        let smp = env.sample(s.next_2d());
        let cell = if smp.pdf > 0.0 { grid.cell(env, smp.wi) } else { grid.cells() };
        observed[cell] += 1.0;
    }
    let total: f64 = probs.iter().sum();
    let missing = (1.0 - total).max(0.0);
    let mut expected: Vec<f64> = probs.iter().map(|p| p * n as f64).collect();
    expected.push(missing * n as f64);
    let r = crate::stats::chi2_test(&observed, &expected, 5.0);
    eprintln!(
        "  image grid {}x{}: X² = {:.1}, dof = {}, pooled {}, failed {} (expected {:.1})",
        grid.cols,
        grid.rows,
        r.statistic,
        r.dof,
        r.cells_pooled,
        observed[grid.cells()],
        missing * n as f64
    );
    r.p_value
}

/// Probability of every cell of a world `grid` under `env.pdf`, by the midpoint rule on
/// ≥ 1024 × 1024 points in image space (≥ 2 per texel), binned by their reference direction.
/// Accurate only where the pdf varies little across the sub-steps at cell edges, i.e. for
/// smooth maps.
fn world_cell_probabilities(env: &Envmap, grid: &SphereGrid) -> Vec<f64> {
    let [w, h] = env.size();
    let (ns, nt) = (w * 1024_usize.div_ceil(w).max(2), h * 1024_usize.div_ceil(h).max(2));
    let mut probs = vec![0.0; grid.cells()];
    for b in 0..nt {
        let t = (b as f64 + 0.5) / nt as f64;
        for a in 0..ns {
            let s = (a as f64 + 0.5) / ns as f64;
            let Some((m, jac)) = reference_direction(env.mapping(), s, t) else { continue };
            let d = rotate_y(m, f64::from(env.rotation_deg()));
            probs[grid.cell(d)] += f64::from(env.pdf(d.as_vec3())) * jac / (ns * nt) as f64;
        }
    }
    probs
}

/// Maps every adversarial and realistic case is run on, with a name.
fn test_maps() -> Vec<(String, Envmap)> {
    use EnvMapping::{Angular, Equirectangular};
    let mut maps = Vec::new();
    let hot = |w, h, x0, y0| {
        image(w, h, move |x, y| if (x, y) == (x0, y0) { Rgb::new(5.0, 1.0, 0.5) } else { Rgb::ZERO })
    };
    maps.push(("equirect hot texel 8x4".to_owned(), map(hot(8, 4, 5, 1), Equirectangular, 0.0)));
    maps.push(("angular hot texel 8x8".to_owned(), map(hot(8, 8, 2, 5), Angular, 0.0)));
    maps.push(("angular hot rim texel 8x8".to_owned(), map(hot(8, 8, 0, 3), Angular, 0.0)));
    maps.push(("equirect 1x1".to_owned(), map(image(1, 1, |_, _| Rgb::ONE), Equirectangular, 0.0)));
    maps.push((
        "equirect 2x1".to_owned(),
        map(image(2, 1, |x, _| if x == 0 { Rgb::ONE } else { Rgb::splat(3.0) }), Equirectangular, 0.0),
    ));
    maps.push(("angular 1x1".to_owned(), map(image(1, 1, |_, _| Rgb::ONE), Angular, 0.0)));
    maps.push((
        "angular 2x2".to_owned(),
        map(image(2, 2, |x, y| Rgb::splat((1 + x + 2 * y) as f32)), Angular, 0.0),
    ));
    maps.push(("equirect black 16x8".to_owned(), map(image(16, 8, |_, _| Rgb::ZERO), Equirectangular, 0.0)));
    maps.push(("angular black 8x8".to_owned(), map(image(8, 8, |_, _| Rgb::ZERO), Angular, 0.0)));
    let noise = |w: usize, h: usize, seed| {
        let mut s = Sampler::new(seed, 0, 0);
        let texels = (0..w * h)
            .map(|_| Rgb::splat((8.0 * s.next_f32()).exp2() - 1.0) * Rgb::new(1.0, s.next_f32(), 0.5))
            .collect();
        RgbImage { width: w, height: h, texels }
    };
    maps.push((
        "equirect noise 32x16 rotated -120".to_owned(),
        map(noise(32, 16, 1), Equirectangular, -120.0),
    ));
    maps.push(("angular noise 16x16 rotated 200".to_owned(), map(noise(16, 16, 2), Angular, 200.0)));
    // The real map is equirectangular; its central square doubles as a realistic angular
    // probe (the content does not matter, only its dynamic range).
    let img = sunset();
    let side = img.height;
    let x0 = (img.width - side) / 2;
    let square = image(side, side, |x, y| img.texels[y * img.width + x0 + x]);
    maps.push(("sunset.exr".to_owned(), map(img.clone(), Equirectangular, 0.0)));
    maps.push((
        "sunset.exr rotated 37, scale 2".to_owned(),
        Envmap::new(img, Equirectangular, 2.0, 37.0).unwrap(),
    ));
    maps.push(("sunset.exr square as angular".to_owned(), map(square, Angular, 0.0)));
    maps
}

/// χ² of `sample` against `pdf` on the image-space grid (for equirectangular maps a
/// (θ, φ) grid in the map frame) for every map of [`test_maps`]; α = 0.01 for the family.
#[test]
fn chi2_sample_matches_pdf() {
    let maps = test_maps();
    let mut fam = TestFamily::new(0.01, maps.len());
    for (i, (name, env)) in maps.iter().enumerate() {
        eprintln!("{name}:");
        fam.check(name, chi2_image_grid(env, 100 + i as u64));
    }
    fam.finish();
}

/// The same on a 16 × 32 (θ, φ) grid about world +Y, which does not know the map's
/// parametrization or rotation (they enter only through the reference mapping used for the
/// quadrature). Binning quadrature points into cells is exact only up to a sub-step at the
/// cell edges, so this is run on the maps that are smooth on that scale; α = 0.01.
#[test]
fn chi2_world_grid() {
    const SMOOTH: [&str; 9] = [
        "equirect 1x1",
        "equirect 2x1",
        "angular 1x1",
        "angular 2x2",
        "equirect black 16x8",
        "angular black 8x8",
        "sunset.exr",
        "sunset.exr rotated 37, scale 2",
        "sunset.exr square as angular",
    ];
    let maps: Vec<_> = test_maps().into_iter().filter(|(n, _)| SMOOTH.contains(&n.as_str())).collect();
    let mut fam = TestFamily::new(0.01, maps.len());
    let grid = SphereGrid::new(Vec3::Y, 16, 32);
    for (i, (name, env)) in maps.iter().enumerate() {
        eprintln!("{name}:");
        let probs = world_cell_probabilities(env, &grid);
        let p = chi2_with_probabilities(&grid, &probs, 1_000_000, 200 + i as u64, |u| {
            let s = env.sample(u);
            (s.pdf > 0.0).then_some(s.wi)
        });
        fam.check(&format!("{name} (world grid)"), p);
    }
    fam.finish();
}

/// A map with one bright texel is sampled only where the filter spreads it: within one texel
/// of its centre (across the seam of an equirectangular map), never where it is black.
#[test]
fn hot_texel_is_the_only_one_sampled() {
    for (name, env) in test_maps().iter().filter(|(n, _)| n.contains("hot")) {
        let [w, h] = env.size();
        let [x, y] = (0..h)
            .flat_map(|y| (0..w).map(move |x| [x, y]))
            .find(|&[x, y]| env.texel(x, y) != Rgb::ZERO)
            .unwrap();
        let centre = [(x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64];
        let mut s = Sampler::new(9, 0, 0);
        for _ in 0..100_000 {
            let smp = env.sample(s.next_2d());
            if smp.pdf > 0.0 {
                let m = rotate_y(smp.wi.as_dvec3(), -f64::from(env.rotation_deg()));
                let st = reference_st(env.mapping(), m);
                let mut ds = (st[0] - centre[0]).abs();
                if env.mapping() == EnvMapping::Equirectangular {
                    ds = ds.min(1.0 - ds);
                }
                let dt = (st[1] - centre[1]).abs();
                assert!(
                    ds <= 1.0001 / w as f64 && dt <= 1.0001 / h as f64,
                    "{name}: {st:?} far from {centre:?}"
                );
                assert!(smp.radiance != Rgb::ZERO, "{name}");
            }
        }
    }
}

#[test]
fn sample_radiance_and_pdf_equal_eval_and_pdf() {
    for (name, env) in test_maps() {
        let mut s = Sampler::new(10, 0, 0);
        for _ in 0..20_000 {
            let smp = env.sample(s.next_2d());
            assert!((smp.wi.length() - 1.0).abs() < 1e-5, "{name}");
            assert!(smp.pdf.is_finite() && smp.pdf >= 0.0, "{name}");
            if smp.pdf > 0.0 {
                // The same filtered function, evaluated after the round trip image point →
                // direction → image point in f32: equal up to that rounding.
                // (Relative to the brightest channel: a faint channel beside a bright one can
                // move more in relative terms.)
                let (radiance, pdf) = env.eval_pdf(smp.wi);
                assert!((smp.pdf - pdf).abs() <= 1e-3 * smp.pdf.max(pdf), "{name}: pdf {} vs {pdf}", smp.pdf);
                let scale = smp.radiance.max_element().max(radiance.max_element());
                assert!(
                    (smp.radiance - radiance).abs().max_element() <= 1e-3 * scale,
                    "{name}: {:?} vs {radiance:?}",
                    smp.radiance
                );
            } else {
                assert_eq!(smp.radiance, Rgb::ZERO, "{name}");
            }
        }
    }
}

/// ∫ pdf dω over the sphere by the midpoint rule on a 1024 × 2048 (θ, φ) grid about +Y
/// (independent of the map's parametrization) equals 1 minus the failure rate of `sample`,
/// estimated from 10⁶ samples (0 for equirectangular maps, a few % for angular ones). The
/// tolerance is the midpoint rule's error at texel edges (≤ 2e-3 seen, on the 512² angular
/// map) with margin, plus 4 binomial standard errors; [`pdf_normalization_z_test`] is the
/// sharp version.
#[test]
fn pdf_integrates_to_one_minus_failures() {
    for (name, env) in test_maps() {
        // In θ (not cos θ) about the axis where the pdf is singular — ±Y for an
        // equirectangular map (pdf ∝ 1/sin θ), the rotated +Z for an angular one
        // (pdf ∝ θ'/sin θ') — so that the integrand pdf · sin θ stays bounded.
        let (nt, np) = (1024, 2048);
        let axis = match env.mapping() {
            EnvMapping::Equirectangular => Vec3::Y,
            EnvMapping::Angular => rotate_y(DVec3::Z, f64::from(env.rotation_deg())).as_vec3(),
        };
        let grid = SphereGrid::new(axis, 1, 1);
        let mut integral = 0.0;
        for i in 0..nt {
            let theta = PI64 * (i as f64 + 0.5) / nt as f64;
            let mut ring = 0.0;
            for j in 0..np {
                let phi = 2.0 * PI64 * (j as f64 + 0.5) / np as f64;
                ring += f64::from(env.pdf(grid.direction(theta.cos(), phi).as_vec3()));
            }
            integral += ring * theta.sin();
        }
        integral *= 2.0 * PI64 * PI64 / (nt * np) as f64;
        let n = 1_000_000;
        let mut s = Sampler::new(11, 0, 0);
        let failed = (0..n).filter(|_| env.sample(s.next_2d()).pdf == 0.0).count() as f64 / n as f64;
        let tol = 4e-3 + 4.0 * (failed * (1.0 - failed) / n as f64).sqrt();
        eprintln!("{name}: ∫pdf dω = {integral:.5}, failure rate {failed:.5}");
        assert!((integral - (1.0 - failed)).abs() < tol, "{name}: ∫pdf dω = {integral}, failures {failed}");
        if env.mapping() == EnvMapping::Equirectangular {
            assert!(failed < 1e-5, "{name}: {failed}");
        }
    }
}

/// The same normalization as a z-test of the Monte Carlo estimator pdf(ω)/p_uniform with
/// uniform directions, which has no texel-edge bias (α = 0.01).
#[test]
fn pdf_normalization_z_test() {
    let maps = test_maps();
    let mut fam = TestFamily::new(0.01, maps.len());
    for (name, env) in &maps {
        let n = 1_000_000;
        let mut s = Sampler::new(12, 0, 0);
        let mut stats = crate::stats::MeanVar::default();
        for _ in 0..n {
            let d = sample_uniform_sphere(s.next_2d());
            stats.push(f64::from(env.pdf(d)) * 4.0 * PI64);
        }
        let mut s = Sampler::new(13, 0, 0);
        let failed = (0..n).filter(|_| env.sample(s.next_2d()).pdf == 0.0).count() as f64 / n as f64;
        let se = (stats.std_error().powi(2) + failed * (1.0 - failed) / n as f64).sqrt();
        fam.check(
            &format!("{name} normalization (mean {:.5}, failures {failed:.5})", stats.mean()),
            z_test(stats.mean(), se, 1.0 - failed),
        );
    }
    fam.finish();
}
