//! Two frameworks on one scene: each base scene's media rendered under the seed's σ(x, s)
//! model and under Bitterli et al. 2018's optical-depth family, every (variant, structure)
//! pair measured side by side like the methods of any experiment; then the images side by
//! side with signed difference images, radial profiles (mean radiance against distance from
//! the image centre, one curve per variant) and a table of how far each variant is from the
//! one it is matched `against`, in units of the images' own noise.
//!
//! ```toml
//! scenes = ["../scenes/cloud.toml"]      # further base scenes after `scene`
//! [[framework]]
//! label = "age gamma2"
//! framework = "age"
//! model = { type = "gamma2" }
//! [[framework]]
//! label = "od erlang"
//! framework = "optical-depth"
//! transmittance = { type = "erlang", rate = 1.0 }
//! against = "age gamma2"                 # draw and tabulate the difference to this one
//! density_factor = 1.0                   # multiplies every medium's scale (σ_t = factor · τ)
//! ```
//!
//! | key | meaning | default |
//! |---|---|---|
//! | `label` | the variant's name in tables and plots | — |
//! | `framework` | `age` or `optical-depth` | — |
//! | `model` | `[medium.model]` of every medium (`age`) | the scene's |
//! | `transmittance` | `[medium.transmittance]` of every medium (`optical-depth`) | — |
//! | `density_factor` | multiplies every medium's `scale` (> 0) | 1 |
//! | `against` | the label of the variant its difference is taken to | none |

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Result, anyhow, bail};
use serde::Deserialize;

use crate::color::Rgb;
use crate::film::Film;
use crate::free_path::{Family, FirstFlight, Framework, FreePathModel};
use crate::scene_file::{ScalarOrRgb, SceneDoc};

use super::config::{MethodSpec, PlotKind, RunConfig};
use super::measure::{PointResult, measure_scenes, slice_bar};
use super::plot::{LinePlot, Panel, Series, save, save_sheet};

/// One `[[framework]]` variant (module doc).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameworkVariant {
    /// Its name.
    pub label: String,
    /// `age` or `optical-depth`.
    pub framework: Framework,
    /// The seed's law for every medium (`age`; None: the scene's own).
    #[serde(default)]
    pub model: Option<FreePathModel>,
    /// Bitterli's family for every medium (`optical-depth`).
    #[serde(default)]
    pub transmittance: Option<Family>,
    /// Multiplies every medium's scale.
    #[serde(default = "unit")]
    pub density_factor: f32,
    /// The variant this one's difference is taken to.
    #[serde(default)]
    pub against: Option<String>,
}

fn unit() -> f32 {
    1.0
}

impl FrameworkVariant {
    /// Checks the keys belong together.
    pub fn validate(&self, all: &[FrameworkVariant]) -> Result<()> {
        let what = || format!("[[framework]] '{}'", self.label);
        match (self.framework, &self.model, &self.transmittance) {
            (Framework::Age, _, Some(_)) => {
                bail!("{}: transmittance belongs to framework = \"optical-depth\"", what())
            }
            (Framework::OpticalDepth, Some(_), _) => {
                bail!("{}: model belongs to framework = \"age\"", what())
            }
            (Framework::OpticalDepth, _, None) => {
                bail!("{}: framework = \"optical-depth\" needs a transmittance", what())
            }
            _ => {}
        }
        if !(self.density_factor.is_finite() && self.density_factor > 0.0) {
            bail!("{}: density_factor must be finite and > 0, got {}", what(), self.density_factor);
        }
        if let Some(a) = &self.against
            && !all.iter().any(|v| &v.label == a && v.label != self.label)
        {
            bail!("{}: against = '{a}' names no other variant", what());
        }
        if all.iter().filter(|v| v.label == self.label).count() > 1 {
            bail!("{}: two variants have this label", what());
        }
        Ok(())
    }

    /// `doc` with every medium under this variant.
    pub fn apply(&self, doc: &SceneDoc) -> SceneDoc {
        let mut doc = doc.clone();
        for m in doc.file.medium.iter_mut() {
            m.framework = self.framework;
            m.scale = match m.scale {
                ScalarOrRgb::Scalar(s) => ScalarOrRgb::Scalar(s * self.density_factor),
                ScalarOrRgb::Rgb(c) => ScalarOrRgb::Rgb(c.map(|s| s * self.density_factor)),
            };
            match self.framework {
                Framework::Age => {
                    if let Some(model) = self.model {
                        m.model = model;
                    }
                    m.transmittance = None;
                }
                Framework::OpticalDepth => {
                    // The age framework's keys are refused beside a family: back to defaults.
                    m.model = FreePathModel::default();
                    m.first_flight = FirstFlight::default();
                    m.transmittance = self.transmittance.clone();
                }
            }
        }
        doc
    }
}

/// A scene's name in labels: its file stem.
fn scene_label(doc: &SceneDoc) -> String {
    Path::new(&doc.name).file_stem().map_or_else(|| doc.name.clone(), |s| s.to_string_lossy().into_owned())
}

/// How far one variant is from the one it is matched against, from the two images (the first
/// structure's, last repeat of each).
#[derive(Clone, Debug)]
pub struct Difference {
    /// The scene.
    pub scene: String,
    /// The variant.
    pub variant: String,
    /// The one it is compared to.
    pub against: String,
    /// Image mean (all channels) of the variant over that of `against`.
    pub mean_ratio: f64,
    /// The difference of the image sums in standard errors.
    pub z_mean: f64,
    /// Standard deviation of the per-pixel z: 1 if the images differ by noise alone.
    pub z_sd: f64,
    /// RMS of the per-pixel difference over the mean of `against`.
    pub rel_rms: f64,
    /// The largest relative difference of the radial profiles, in bins with 1% or more of the
    /// profile's peak.
    pub profile_max_rel: f64,
}

/// Everything the framework comparison produced.
pub struct FrameworkOutcome {
    /// One point per scene (labels `scene: variant · structure`).
    pub points: Vec<PointResult>,
    /// Plot stems (sheets are PNG only, profiles SVG + PNG).
    pub plots: Vec<String>,
    /// The differences.
    pub differences: Vec<Difference>,
}

/// Radial bins of a profile.
const PROFILE_BINS: usize = 24;

/// Mean radiance (mean of the channels) against distance from the image centre over the
/// half-diagonal, in `PROFILE_BINS` rings: (ring centre, mean) for rings holding pixels.
pub fn radial_profile(film: &Film) -> Vec<(f64, f64)> {
    let (w, h) = (film.width as f64, film.height as f64);
    let half_diagonal = 0.5 * (w * w + h * h).sqrt();
    let mut sum = [0.0f64; PROFILE_BINS];
    let mut n = [0u64; PROFILE_BINS];
    for (k, p) in film.pixels.iter().enumerate() {
        let (x, y) = ((k % film.width as usize) as f64 + 0.5, (k / film.width as usize) as f64 + 0.5);
        let r = ((x - 0.5 * w).powi(2) + (y - 0.5 * h).powi(2)).sqrt() / half_diagonal;
        let bin = ((r * PROFILE_BINS as f64) as usize).min(PROFILE_BINS - 1);
        let m = p.mean();
        sum[bin] += (m[0] + m[1] + m[2]) / 3.0;
        n[bin] += 1;
    }
    (0..PROFILE_BINS)
        .filter(|&b| n[b] > 0)
        .map(|b| ((b as f64 + 0.5) / PROFILE_BINS as f64, sum[b] / n[b] as f64))
        .collect()
}

/// Compares image `a` with image `b` (same size).
fn compare(a: &Film, b: &Film) -> (f64, f64, f64, f64, f64) {
    let (mut sa, mut sb, mut var) = (0.0, 0.0, 0.0);
    let (mut z_sum, mut z_sq, mut nz) = (0.0, 0.0, 0u64);
    let mut sq = 0.0;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        let (ma, mb, va, vb) = (p.mean(), q.mean(), p.variance_of_mean(), q.variance_of_mean());
        for c in 0..3 {
            sa += ma[c];
            sb += mb[c];
            var += va[c] + vb[c];
            sq += (ma[c] - mb[c]).powi(2);
            if va[c] + vb[c] > 0.0 {
                let z = (ma[c] - mb[c]) / (va[c] + vb[c]).sqrt();
                z_sum += z;
                z_sq += z * z;
                nz += 1;
            }
        }
    }
    let n = (3 * a.pixels.len()).max(1) as f64;
    // Without a variance (one sample per pixel) there are no noise units.
    let z_mean = if var > 0.0 { (sa - sb) / var.sqrt() } else { f64::NAN };
    let zn = nz.max(1) as f64;
    let z_sd = (z_sq / zn - (z_sum / zn).powi(2)).max(0.0).sqrt();
    let rel_rms = (sq / n).sqrt() / (sb / n);
    let (pa, pb) = (radial_profile(a), radial_profile(b));
    let peak = pb.iter().fold(0.0f64, |m, p| m.max(p.1));
    let profile_max_rel = pa
        .iter()
        .zip(&pb)
        .filter(|(_, q)| q.1 >= 0.01 * peak)
        .map(|(p, q)| (p.1 / q.1 - 1.0).abs())
        .fold(0.0, f64::max);
    (sa / sb, z_mean, z_sd, rel_rms, profile_max_rel)
}

/// Signed difference a − b as a picture: red where a is brighter, blue where it is darker, at
/// a gain that maps the 99th percentile of |a − b| (mean of channels) to 1, which the label
/// states; returns the gain.
fn difference_panel(label: &str, a: &Film, b: &Film) -> (Panel, f32) {
    let d: Vec<f32> = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| {
            let (m, n) = (p.mean(), q.mean());
            ((m[0] - n[0] + m[1] - n[1] + m[2] - n[2]) / 3.0) as f32
        })
        .collect();
    let mut mags: Vec<f32> = d.iter().map(|x| x.abs()).filter(|x| x.is_finite()).collect();
    mags.sort_by(f32::total_cmp);
    let p99 = mags.get(mags.len() * 99 / 100).copied().unwrap_or(0.0);
    let gain = if p99 > 0.0 { 1.0 / p99 } else { 1.0 };
    let pixels = d.iter().map(|&x| Rgb::new((x * gain).max(0.0), 0.0, (-x * gain).max(0.0))).collect();
    let panel = Panel {
        label: format!("{label}, ×{gain:.2}"),
        width: a.width as usize,
        height: a.height as usize,
        pixels,
    };
    (panel, gain)
}

/// Runs every base scene under every variant with every structure of `cfg`, and draws the
/// sheets and profiles `cfg.plots` asks for into `out`.
pub fn run_frameworks(
    out: &Path,
    scenes: &[SceneDoc],
    variants: &[FrameworkVariant],
    cfg: &RunConfig,
    methods: &[MethodSpec],
) -> Result<FrameworkOutcome> {
    for v in variants {
        v.validate(variants)?;
    }
    let bar = slice_bar((scenes.len() * variants.len() * methods.len() * cfg.repeats * cfg.slices) as u64);
    let mut points = Vec::new();
    let mut plots = Vec::new();
    let mut differences = Vec::new();
    for base in scenes {
        let name = scene_label(base);
        bar.set_message(name.clone());
        let sized = cfg.scene_for(base, None)?;
        let mut runs = Vec::new();
        let mut settings = None;
        for v in variants {
            let loaded =
                v.apply(&sized).build().map_err(|e| anyhow!("{name}, variant '{}': {e}", v.label))?;
            for m in methods {
                let scene = loaded
                    .scene
                    .with_majorant(m.spec)
                    .map_err(|e| anyhow!("{name}, variant '{}', {}: {e}", v.label, m.label))?
                    .with_tracking(m.tracking);
                let mut spec = m.clone();
                spec.label = format!("{name}: {} · {}", v.label, m.label);
                runs.push((spec, scene));
            }
            settings.get_or_insert(loaded.settings);
        }
        let settings = settings.ok_or_else(|| anyhow!("no [[framework]] variants"))?;
        let point = measure_scenes(&runs, &settings, cfg, None, &bar)?;
        // The first structure's image of each variant.
        let film_of = |i: usize| point.methods[i * methods.len()].film.as_ref();
        let films: Vec<&Film> = (0..variants.len()).filter_map(film_of).collect();
        if films.len() != variants.len() {
            bail!("{name}: a variant rendered no image");
        }
        let index = |label: &str| variants.iter().position(|v| v.label == label);
        if cfg.plots.contains(&PlotKind::FrameworkSheet) {
            let mut panels: Vec<Panel> = variants
                .iter()
                .zip(&films)
                .map(|(v, f)| Panel {
                    label: v.label.clone(),
                    width: f.width as usize,
                    height: f.height as usize,
                    pixels: f.means(),
                })
                .collect();
            for (i, v) in variants.iter().enumerate() {
                if let Some(j) = v.against.as_deref().and_then(index) {
                    panels.push(
                        difference_panel(&format!("{} − {}", v.label, variants[j].label), films[i], films[j])
                            .0,
                    );
                }
            }
            let stem = format!("frameworks-{name}");
            for (v, f) in variants.iter().zip(&films) {
                let file: String = v
                    .label
                    .chars()
                    .map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' })
                    .collect();
                f.write_exr(&out.join(format!("{stem}-{file}.exr")))?;
            }
            let title = format!("{name}: the seed's σ(x, s) and Bitterli's optical-depth families");
            save_sheet(out, &stem, &title, &panels, 0.0)?;
            plots.push(stem);
        }
        if cfg.plots.contains(&PlotKind::RadialProfile) {
            let plot = LinePlot {
                title: format!("{name}: mean radiance vs distance from the image centre"),
                x_label: "distance from the centre / half-diagonal".into(),
                y_label: "mean radiance".into(),
                series: variants
                    .iter()
                    .zip(&films)
                    .map(|(v, f)| Series { name: v.label.clone(), points: radial_profile(f) })
                    .collect(),
                log_x: false,
                log_y: false,
            };
            let stem = format!("radial-profile-{name}");
            save(&plot, out, &stem)?;
            plots.push(stem);
        }
        for (i, v) in variants.iter().enumerate() {
            if let Some(j) = v.against.as_deref().and_then(index) {
                let (mean_ratio, z_mean, z_sd, rel_rms, profile_max_rel) = compare(films[i], films[j]);
                differences.push(Difference {
                    scene: name.clone(),
                    variant: v.label.clone(),
                    against: variants[j].label.clone(),
                    mean_ratio,
                    z_mean,
                    z_sd,
                    rel_rms,
                    profile_max_rel,
                });
            }
        }
        points.push(point);
    }
    bar.finish_and_clear();
    Ok(FrameworkOutcome { points, plots, differences })
}

/// The differences as a Markdown table.
pub fn difference_table(d: &[Difference]) -> String {
    let mut s = String::from(
        "| scene | variant | against | image mean ratio | z of the means | sd of per-pixel z | RMS diff / mean | radial profile max rel. diff |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in d {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.4} | {:+.1} | {:.2} | {:.3} | {:.3} |",
            r.scene, r.variant, r.against, r.mean_ratio, r.z_mean, r.z_sd, r.rel_rms, r.profile_max_rel
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn film(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> Film {
        let mut film = Film::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let v = f(x, y);
                let i = (y * w + x) as usize;
                // Two samples around the value: a known variance.
                film.pixels[i].add(Rgb::splat(v - 0.1));
                film.pixels[i].add(Rgb::splat(v + 0.1));
            }
        }
        film
    }

    #[test]
    fn radial_profile_of_a_ring_image_peaks_at_its_radius() {
        // Bright where the distance from the centre is ~0.5 of the half-diagonal.
        let (w, h) = (40u32, 30u32);
        let hd = 0.5 * ((w * w + h * h) as f32).sqrt();
        let f = film(w, h, |x, y| {
            let r = ((x as f32 + 0.5 - 20.0).powi(2) + (y as f32 + 0.5 - 15.0).powi(2)).sqrt() / hd;
            if (r - 0.5).abs() < 0.05 { 1.0 } else { 0.2 }
        });
        let p = radial_profile(&f);
        let peak = p.iter().copied().fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        assert!((peak.0 - 0.5).abs() < 0.05, "{p:?}");
        assert!(p.iter().all(|&(r, v)| (r - 0.5).abs() < 0.1 || (v - 0.2).abs() < 1e-6), "{p:?}");
    }

    #[test]
    fn comparison_measures_ratio_and_noise_units() {
        let a = film(8, 8, |_, _| 1.1);
        let b = film(8, 8, |_, _| 1.0);
        let (ratio, z_mean, z_sd, rel_rms, prof) = compare(&a, &b);
        // The film sums f32 samples in fixed point: equal to f32 precision.
        assert!((ratio - 1.1).abs() < 1e-5, "{ratio}");
        // Per pixel: var of mean = 0.01 each, so z = 0.1 / sqrt(0.02) everywhere, sd 0.
        assert!(z_mean > 0.0 && z_sd < 1e-4, "{z_mean} {z_sd}");
        assert!((rel_rms - 0.1).abs() < 1e-5 && (prof - 0.1).abs() < 1e-5, "{rel_rms} {prof}");
        let (same, z, _, rms, _) = compare(&b, &b);
        assert_eq!((same, z, rms), (1.0, 0.0, 0.0));
    }

    #[test]
    fn variants_that_mix_the_frameworks_keys_are_refused() {
        let parse = |t: &str| toml::from_str::<FrameworkVariant>(t).unwrap();
        let age = parse("label = \"a\"\nframework = \"age\"\nmodel = { type = \"gamma2\" }");
        let od = parse(
            "label = \"b\"\nframework = \"optical-depth\"\ntransmittance = { type = \"erlang\", rate = 1.0 }\nagainst = \"a\"",
        );
        assert!(od.validate(&[age.clone(), od.clone()]).is_ok());
        let cases = [
            ("label = \"c\"\nframework = \"optical-depth\"", "needs a transmittance"),
            ("label = \"c\"\nframework = \"age\"\ntransmittance = { type = \"erlang\" }", "optical-depth"),
            ("label = \"c\"\nframework = \"age\"\ndensity_factor = 0.0", "density_factor"),
            ("label = \"c\"\nframework = \"age\"\nagainst = \"zz\"", "zz"),
        ];
        for (text, want) in cases {
            let v = parse(text);
            let e = v.validate(&[age.clone(), v.clone()]).unwrap_err().to_string();
            assert!(e.contains(want), "{text}: {e}");
        }
        assert!(toml::from_str::<FrameworkVariant>("label = \"c\"\nframework = \"age\"\nmodle = 1").is_err());
    }

    /// The claim the comparison rests on: in a homogeneous medium the seed's `gamma2` and
    /// Bitterli's `erlang` at rate 1 (σ_t = τ) are one medium, so their images agree within
    /// noise (|z of the means| < 4: two-sided false-alarm rate 6·10⁻⁵ at this fixed seed), while
    /// erlang at rate 2 (medium mean free path halved) is told apart. Also: every structure ×
    /// variant is measured and the sheet and profile are written.
    #[test]
    fn matched_families_agree_in_a_homogeneous_medium_and_mismatched_ones_do_not() {
        let scene = r#"
[render]
spp = 1
seed = 5
[camera]
type = "orthographic"
origin = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
view_width = 1.4
width = 8
height = 8
[medium]
box_min = [-0.5, -0.5, -0.5]
box_max = [0.5, 0.5, 0.5]
albedo = 0.8
[medium.density]
type = "constant"
value = 2.5
[light]
type = "constant"
radiance = 1.0
"#;
        let doc = SceneDoc {
            file: crate::scene_file::parse(scene, "test").unwrap(),
            dir: ".".into(),
            name: "homogeneous.toml".into(),
        };
        let exp = r#"
name = "t"
scene = "unused.toml"
[run]
width = 10
height = 10
methods = ["global", "auto"]
slices = 2
passes_per_slice = 32
repeats = 1
plots = ["framework-sheet", "radial-profile"]
[[framework]]
label = "age gamma2"
framework = "age"
model = { type = "gamma2" }
[[framework]]
label = "od erlang 1"
framework = "optical-depth"
transmittance = { type = "erlang", rate = 1.0 }
against = "age gamma2"
[[framework]]
label = "od erlang 2"
framework = "optical-depth"
transmittance = { type = "erlang", rate = 2.0 }
against = "age gamma2"
"#;
        let exp: super::super::ExperimentFile = toml::from_str(exp).unwrap();
        let cfg = exp.run_config(false).unwrap();
        let methods = cfg.methods().unwrap();
        let out = std::env::temp_dir().join(format!("kiri-frameworks-{}", std::process::id()));
        std::fs::create_dir_all(&out).unwrap();
        let r = run_frameworks(&out, &[doc], &exp.framework, &cfg, &methods).unwrap();
        assert_eq!(r.points.len(), 1);
        assert_eq!(r.points[0].methods.len(), 3 * 2);
        assert!(r.points[0].methods.iter().all(|m| m.paths == 10 * 10 * 64));
        assert!(out.join("frameworks-homogeneous.png").is_file());
        assert!(out.join("radial-profile-homogeneous.svg").is_file());
        let (matched, mismatched) = (&r.differences[0], &r.differences[1]);
        eprintln!("{}", difference_table(&r.differences));
        assert!(matched.z_mean.abs() < 4.0, "{matched:?}");
        assert!(mismatched.z_mean.abs() > 8.0, "{mismatched:?}");
        std::fs::remove_dir_all(&out).unwrap();
    }
}
