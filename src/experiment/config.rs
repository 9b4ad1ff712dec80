//! The experiment file format (TOML, unknown keys are errors). See `experiments/README.md`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use serde::Deserialize;

use crate::integrator::IntegratorKind;
use crate::majorant::{MajorantKind, MajorantSpec};
use crate::scene_file::{self, DensitySection, Resolution, SceneDoc};
use crate::tracking::TrackingOptions;

use super::frameworks::FrameworkVariant;

/// A whole experiment file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentFile {
    /// Short name; the run folder is `<date>-<name>`.
    pub name: String,
    /// What it reproduces.
    #[serde(default)]
    pub description: String,
    /// The base scene file, relative to the experiment file.
    pub scene: PathBuf,
    /// Further base scenes, measured one after another like `scene` (framework comparisons).
    #[serde(default)]
    pub scenes: Vec<PathBuf>,
    /// `[[framework]]`: variants of every scene's media under the two frameworks (see
    /// [`frameworks`](super::frameworks)); with them, each (variant, method) pair is measured.
    #[serde(default)]
    pub framework: Vec<FrameworkVariant>,
    /// `[run]`: the full-size run.
    pub run: RunConfig,
    /// `[quick]`: overrides for `--quick` (under two minutes).
    #[serde(default)]
    pub quick: QuickOverrides,
}

/// How to run.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Image width (overrides the scene's).
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Methods, `structure` or `structure@N` / `structure@NX,NY,NZ`; the first is the baseline.
    pub methods: Vec<String>,
    /// Values of E to sweep (with `k`); empty: the scene's own medium.
    #[serde(default, rename = "E")]
    pub e: Vec<f32>,
    /// Values of K to sweep.
    #[serde(default, rename = "K")]
    pub k: Vec<f32>,
    /// Interleaved slices per repeat.
    pub slices: usize,
    /// Passes (samples per pixel) per method and slice, at least.
    #[serde(default = "one")]
    pub passes_per_slice: u32,
    /// Each method's slice goes on with whole passes until it has lasted this long (seconds;
    /// 0: exactly `passes_per_slice`). Equal-time slices keep cheap media (a few ms per pass)
    /// from being measured in bursts short enough for one hiccup of the machine to skew a
    /// ratio, and give every method the same exposure to drift.
    #[serde(default)]
    pub min_slice_seconds: f64,
    /// Independent repeats (fresh renders, other seeds); ratios are reported over them.
    pub repeats: usize,
    /// Samples per pixel of the reference image for error curves; 0: no error curves.
    #[serde(default)]
    pub reference_spp: u32,
    /// The method that renders the reference.
    #[serde(default = "reference")]
    pub reference: String,
    /// The integrator, `volpath` or `analog`, replacing the scene's (None: the scene's).
    #[serde(default)]
    pub integrator: Option<IntegratorKind>,
    /// Plots to draw.
    #[serde(default)]
    pub plots: Vec<PlotKind>,
}

/// The plots an experiment can ask for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlotKind {
    /// Constructed paths vs each method's render time, per point (Fig. 4).
    PathsVsTime,
    /// RMSE against the reference vs render time, per point (needs `reference_spp`).
    Convergence,
    /// Speed-up over the baseline on the E × K grid, one heat map per method (Fig. 5).
    SpeedupHeatmap,
    /// Speed-up vs K, one line per E, one plot per method (Fig. 5).
    SpeedupLines,
    /// Speed-up bars per point, median with min–max (Fig. 6).
    SpeedupBars,
    /// Speed-up vs majorant grid resolution, one line per point.
    Resolution,
    /// The seed paper's Fig. 3: the scene without the medium, every method's equal-time image
    /// (its last repeat) and the reference, side by side in one labelled PNG, EXRs beside it
    /// (needs `reference_spp`).
    ImageSheet,
    /// The `[[framework]]` variants' images side by side with signed difference images, one PNG
    /// per scene.
    FrameworkSheet,
    /// Mean radiance vs distance from the image centre, one curve per `[[framework]]` variant.
    RadialProfile,
}

fn one() -> u32 {
    1
}
fn reference() -> String {
    "grid-a".into()
}

/// `[quick]`: any `[run]` key, replacing it under `--quick`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuickOverrides {
    width: Option<u32>,
    height: Option<u32>,
    methods: Option<Vec<String>>,
    #[serde(rename = "E")]
    e: Option<Vec<f32>>,
    #[serde(rename = "K")]
    k: Option<Vec<f32>>,
    slices: Option<usize>,
    passes_per_slice: Option<u32>,
    min_slice_seconds: Option<f64>,
    repeats: Option<usize>,
    reference_spp: Option<u32>,
}

/// The method suffix that turns on two-stage thinning.
pub const TWO_STAGE_SUFFIX: &str = "+two-stage";
/// The method suffix that turns it off where it is the structure's default (`auto+one-stage`:
/// every tentative collision looked up, and no point bound built).
pub const ONE_STAGE_SUFFIX: &str = "+one-stage";
/// The method suffix that turns on residual ratio tracking of shadow rays (after `+two-stage`
/// when both are given).
pub const RESIDUAL_SUFFIX: &str = "+residual";
/// The method suffix that turns it off where it is the structure's default (`auto+ratio`:
/// shadow rays plain ratio-tracked, through [`shadow_medium`](crate::tracking::shadow_medium)).
pub const RATIO_SUFFIX: &str = "+ratio";

/// One method: a label, the structure it builds and how it tracks.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodSpec {
    /// As written in the file (`grid-a@16`).
    pub label: String,
    /// The structure.
    pub spec: MajorantSpec,
    /// The tracking options.
    pub tracking: TrackingOptions,
}

/// `s` without a trailing `on` or `off` suffix, and which one it had (None: neither).
fn strip_switch<'a>(s: &'a str, on: &str, off: &str) -> (&'a str, Option<bool>) {
    if let Some(base) = s.strip_suffix(on) {
        (base, Some(true))
    } else if let Some(base) = s.strip_suffix(off) {
        (base, Some(false))
    } else {
        (s, None)
    }
}

impl MethodSpec {
    /// Parses `structure`, `structure@N` or `structure@NX,NY,NZ`, each optionally followed by
    /// `+two-stage` or `+one-stage` (two-stage thinning on or off, [`TrackingOptions::two_stage`])
    /// and/or `+residual` or `+ratio` (residual or plain ratio tracking of shadow rays,
    /// [`TrackingOptions::residual`]); an option not given is the structure's default
    /// ([`TrackingOptions::default_for`]).
    pub fn parse(s: &str) -> Result<Self> {
        let (base, residual) = strip_switch(s, RESIDUAL_SUFFIX, RATIO_SUFFIX);
        let (base, two_stage) = strip_switch(base, TWO_STAGE_SUFFIX, ONE_STAGE_SUFFIX);
        let (kind, res) = match base.split_once('@') {
            Some((k, r)) => (k, Some(Resolution::parse(r).map_err(|e| anyhow!("method '{s}': {e}"))?)),
            None => (base, None),
        };
        let kind: MajorantKind = kind.parse().map_err(|e| anyhow!("method '{s}': {e}"))?;
        let mut spec = MajorantSpec::new(kind);
        if let Some(res) = res {
            spec.res = res;
        }
        let default = TrackingOptions::default_for(kind);
        let tracking = TrackingOptions {
            two_stage: two_stage.unwrap_or(default.two_stage),
            residual: residual.unwrap_or(default.residual),
        };
        Ok(Self { label: s.to_string(), spec, tracking })
    }
}

impl ExperimentFile {
    /// Reads an experiment file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read experiment {}", path.display()))?;
        toml::from_str(&text).map_err(|e| anyhow!("{}: {e}", path.display()))
    }

    /// The run configuration, with `[quick]` applied when `quick`; validated.
    pub fn run_config(&self, quick: bool) -> Result<RunConfig> {
        let mut r = self.run.clone();
        if quick {
            let q = &self.quick;
            macro_rules! take {
                ($($f:ident),*) => { $(if let Some(v) = q.$f.clone() { r.$f = v; })* };
            }
            take!(
                width,
                height,
                methods,
                e,
                k,
                slices,
                passes_per_slice,
                min_slice_seconds,
                repeats,
                reference_spp
            );
        }
        if r.methods.len() < 2 {
            bail!("methods: need a baseline and at least one method to compare, got {:?}", r.methods);
        }
        if r.slices == 0 || r.repeats == 0 || r.passes_per_slice == 0 {
            bail!("slices, repeats and passes_per_slice must be at least 1");
        }
        if !(r.min_slice_seconds.is_finite() && (0.0..=3600.0).contains(&r.min_slice_seconds)) {
            bail!("min_slice_seconds must be in [0, 3600], got {}", r.min_slice_seconds);
        }
        if r.e.is_empty() != r.k.is_empty() {
            bail!("E and K sweep together: give both or neither");
        }
        Ok(r)
    }

    /// The base scene, read by the one scene reader; `experiment_path` is this file's path
    /// (the scene's path is relative to it).
    pub fn base_scene(&self, experiment_path: &Path) -> Result<SceneDoc> {
        let dir = experiment_path.parent().unwrap_or(Path::new("."));
        scene_file::read(Some(&dir.join(&self.scene))).context("scene")
    }

    /// `scene` and then `scenes`, read as [`base_scene`](Self::base_scene) reads the first.
    pub fn base_scenes(&self, experiment_path: &Path) -> Result<Vec<SceneDoc>> {
        let dir = experiment_path.parent().unwrap_or(Path::new("."));
        std::iter::once(&self.scene)
            .chain(&self.scenes)
            .map(|s| scene_file::read(Some(&dir.join(s))).with_context(|| format!("scene {}", s.display())))
            .collect()
    }
}

impl RunConfig {
    /// The methods, parsed.
    pub fn methods(&self) -> Result<Vec<MethodSpec>> {
        self.methods.iter().map(|m| MethodSpec::parse(m)).collect()
    }

    /// The (E, K) points to run: the sweep's product, or `None` for the scene's own medium.
    pub fn points(&self) -> Vec<Option<(f32, f32)>> {
        if self.e.is_empty() {
            return vec![None];
        }
        self.e.iter().flat_map(|&e| self.k.iter().map(move |&k| Some((e, k)))).collect()
    }

    /// The base scene with this run's image size and integrator and, for a sweep point, its
    /// E and K.
    pub fn scene_for(&self, base: &SceneDoc, point: Option<(f32, f32)>) -> Result<SceneDoc> {
        let mut doc = base.clone();
        let f = &mut doc.file;
        let (width, height) = f.camera.size_mut();
        (*width, *height) = (self.width, self.height);
        if let Some(integrator) = self.integrator {
            f.render.integrator = integrator;
        }
        if let Some((e_new, k_new)) = point {
            let one = f.medium.len() == 1;
            match f.medium.first_mut().map(|m| &mut m.density) {
                Some(DensitySection::Noise { k, e, .. }) if one => (*k, *e) = (k_new, e_new),
                _ => bail!(
                    "an E/K sweep needs a scene of one medium whose [medium.density] is of type \"noise\""
                ),
            }
        }
        Ok(doc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
name = "t"
scene = "../scenes/default.toml"
[run]
width = 8
height = 8
methods = ["global", "grid-a@16"]
E = [1.0, 10.0]
K = [5.0]
slices = 3
passes_per_slice = 2
min_slice_seconds = 0.5
repeats = 2
plots = ["speedup-lines"]
[quick]
slices = 1
min_slice_seconds = 0.0
"#;

    fn parse(text: &str) -> Result<ExperimentFile> {
        toml::from_str(text).map_err(|e| anyhow!("{e}"))
    }

    #[test]
    fn quick_overrides_and_sweep_points() {
        let f = parse(BASE).unwrap();
        let run = f.run_config(false).unwrap();
        assert_eq!((run.slices, run.passes_per_slice, run.min_slice_seconds), (3, 2, 0.5));
        assert_eq!(run.points(), vec![Some((1.0, 5.0)), Some((10.0, 5.0))]);
        let methods = run.methods().unwrap();
        assert_eq!(methods[1].spec.res, [16, 16, 16]);
        let quick = f.run_config(true).unwrap();
        assert_eq!((quick.slices, quick.min_slice_seconds, quick.repeats), (1, 0.0, 2));
    }

    #[test]
    fn method_labels_name_structure_resolution_and_two_stage() {
        let m = MethodSpec::parse("grid-b-direct@8,4,2+two-stage").unwrap();
        assert_eq!(m.spec, MajorantSpec::new(MajorantKind::GridBDirect).with_res([8, 4, 2]));
        assert!(m.tracking.two_stage);
        assert_eq!(m.label, "grid-b-direct@8,4,2+two-stage");
        let g = MethodSpec::parse("global+two-stage").unwrap();
        assert_eq!((g.spec, g.tracking.two_stage), (MajorantSpec::new(MajorantKind::Global), true));
        assert!(!MethodSpec::parse("grid-a@16").unwrap().tracking.two_stage);
        // `auto` thins in two stages unless told otherwise.
        assert!(MethodSpec::parse("auto").unwrap().tracking.two_stage);
        let one = MethodSpec::parse("auto+one-stage").unwrap().tracking;
        assert!(!one.two_stage && one.residual);
        for bad in ["grid-a+two-stage@16", "grid-a@16+three-stage", "+two-stage"] {
            assert!(MethodSpec::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn shadow_ray_suffixes_override_the_structures_default() {
        let residual = |s: &str| MethodSpec::parse(s).unwrap().tracking.residual;
        // `auto` tracks shadow rays by residual ratio tracking unless told otherwise; the named
        // structures by plain ratio tracking.
        assert!(residual("auto"));
        assert!(!residual("auto+ratio"));
        assert!(!residual("grid-a@16"));
        assert!(residual("grid-a@16+residual"));
        assert!(residual("auto+two-stage+residual"));
        assert!(!residual("grid-b-direct@8+two-stage+ratio"));
    }

    #[test]
    fn bad_files_are_errors_that_say_what_is_wrong() {
        let cases = [
            ("min_slice_seconds = 0.5", "min_slice_seconds = -1.0", "min_slice_seconds"),
            ("min_slice_seconds = 0.5", "min_slice_seconds = nan", "min_slice_seconds"),
            ("slices = 3", "slices = 0", "at least 1"),
            (r#"methods = ["global", "grid-a@16"]"#, r#"methods = ["global"]"#, "baseline"),
            (r#"methods = ["global", "grid-a@16"]"#, r#"methods = ["global", "grid-z"]"#, "grid-z"),
            ("K = [5.0]", "", "E and K"),
            (r#"plots = ["speedup-lines"]"#, r#"plots = ["pie"]"#, "unknown variant `pie`"),
            ("repeats = 2", "repeats = 2\nintegrator = \"bdpt\"", "unknown integrator 'bdpt'"),
        ];
        for (from, to, want) in cases {
            let text = BASE.replacen(from, to, 1);
            let err = parse(&text)
                .and_then(|f| f.run_config(false).and_then(|r| r.methods().map(|_| ())))
                .expect_err(&text);
            assert!(format!("{err:#}").contains(want), "{to}: {err:#}");
        }
        let unknown = BASE.replacen("repeats = 2", "repeats = 2\nrepats = 3", 1);
        assert!(format!("{:#}", parse(&unknown).unwrap_err()).contains("repats"));
    }
}
