//! The typed TOML scene format. Every key, type, default and unit is documented in
//! `docs/scene-format.md`; unknown keys are errors (`deny_unknown_fields`), variants are
//! chosen by a `type` key, and every error names the file and the key.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use serde::Deserialize;

use crate::camera::{Camera, Projection};
use crate::color::Rgb;
use crate::density::{DensityField, Lookup, OctaveMedium, OctaveNoise, read_vol};
use crate::free_path::{FirstFlight, FreePathModel};
use crate::geometry::{Aabb, Vec3};
use crate::integrator::{IntegratorKind, PathOptions, RenderSettings, StopCondition};
use crate::light::{EnvMapping, Envmap, Light};
use crate::majorant::{DEFAULT_GRID_RES, MajorantKind, MajorantSpec};
use crate::phase::PhaseFunction;
use crate::tracking::Medium;

use super::Scene;
use super::default_scene::bundled_probe;

/// A whole scene file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// `[render]`: sampling, stopping and output.
    #[serde(default)]
    pub render: RenderSection,
    /// `[camera]`.
    pub camera: CameraSection,
    /// `[medium]`.
    pub medium: MediumSection,
    /// `[light]`.
    pub light: LightSection,
}

/// `[render]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderSection {
    /// Samples per pixel (with `time_limit`: the cap).
    pub spp: Option<u32>,
    /// Seconds; stop after the first whole pass past it.
    pub time_limit: Option<f64>,
    /// Seed of every pixel stream.
    #[serde(default = "one")]
    pub seed: u64,
    /// Worker threads, 0 = all cores.
    #[serde(default)]
    pub threads: usize,
    /// `volpath` or `analog`.
    #[serde(default = "volpath")]
    pub integrator: String,
    /// Maximum real scattering events per path.
    #[serde(default = "max_depth")]
    pub max_depth: u32,
    /// Russian roulette (volpath).
    #[serde(default = "yes")]
    pub russian_roulette: bool,
    /// Output EXR path (the PNG goes beside it), relative to the working directory.
    #[serde(default = "output")]
    pub output: PathBuf,
    /// Also write the per-pixel variance of the estimate as `<output>.variance.exr`.
    #[serde(default)]
    pub variance: bool,
    /// Exposure of the PNG in stops.
    #[serde(default)]
    pub exposure: f32,
}

impl Default for RenderSection {
    fn default() -> Self {
        toml::from_str("").expect("every [render] key has a default")
    }
}

fn one() -> u64 {
    1
}
fn volpath() -> String {
    "volpath".into()
}
fn max_depth() -> u32 {
    1000
}
fn yes() -> bool {
    true
}
fn output() -> PathBuf {
    "kiri.exr".into()
}
fn up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}

/// `[camera]`, chosen by `type`.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum CameraSection {
    /// Pinhole.
    Perspective {
        /// Eye position.
        origin: [f32; 3],
        /// Point looked at.
        target: [f32; 3],
        /// Up vector.
        #[serde(default = "up")]
        up: [f32; 3],
        /// Horizontal field of view, degrees.
        fov: f32,
        /// Image width, pixels.
        width: u32,
        /// Image height, pixels.
        height: u32,
    },
    /// Parallel projection.
    Orthographic {
        /// Centre of the view plane.
        origin: [f32; 3],
        /// Point looked at.
        target: [f32; 3],
        /// Up vector.
        #[serde(default = "up")]
        up: [f32; 3],
        /// Horizontal extent of the view, world units.
        view_width: f32,
        /// Image width, pixels.
        width: u32,
        /// Image height, pixels.
        height: u32,
    },
}

/// `[medium]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MediumSection {
    /// Box minimum corner.
    pub box_min: [f32; 3],
    /// Box maximum corner.
    pub box_max: [f32; 3],
    /// `[medium.density]`.
    pub density: DensitySection,
    /// Multiplier of the density values (1/length per unit value).
    #[serde(default = "unit")]
    pub scale: f32,
    /// `nearest` or `trilinear`.
    #[serde(default = "trilinear")]
    pub lookup: String,
    /// Single-scattering albedo: one number or `[r, g, b]`, each in [0, 1].
    pub albedo: ScalarOrRgb,
    /// `[medium.phase]`.
    #[serde(default)]
    pub phase: PhaseSection,
    /// `[medium.model]`.
    #[serde(default)]
    pub model: ModelSection,
    /// `reciprocal`, `entry` or `origin`.
    #[serde(default = "reciprocal")]
    pub first_flight: String,
    /// `[medium.majorant]`.
    #[serde(default)]
    pub majorant: MajorantSection,
}

fn unit() -> f32 {
    1.0
}
fn trilinear() -> String {
    "trilinear".into()
}
fn reciprocal() -> String {
    "reciprocal".into()
}

/// One number for all channels, or three.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(untagged, expecting = "a number or an array of three numbers [r, g, b]")]
pub enum ScalarOrRgb {
    /// Grey.
    Scalar(f32),
    /// Per channel.
    Rgb([f32; 3]),
}

impl ScalarOrRgb {
    fn rgb(self) -> Rgb {
        match self {
            ScalarOrRgb::Scalar(v) => Rgb::splat(v),
            ScalarOrRgb::Rgb(c) => Rgb::from(c),
        }
    }
}

/// A resolution: one number for all axes, or three.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(untagged, expecting = "a resolution: a whole number or an array of three [nx, ny, nz]")]
pub enum Resolution {
    /// All axes.
    Cube(usize),
    /// Per axis.
    Axes([usize; 3]),
}

impl Resolution {
    fn axes(self) -> [usize; 3] {
        match self {
            Resolution::Cube(n) => [n; 3],
            Resolution::Axes(a) => a,
        }
    }
}

/// `[medium.density]`, chosen by `type`.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum DensitySection {
    /// The same value everywhere.
    Constant {
        /// The value (times `scale`: τ in 1/length).
        value: f32,
    },
    /// The seed's octave-noise medium, τ = K·p^E (times `scale`).
    Noise {
        /// K > 0 (1/length).
        #[serde(rename = "K")]
        k: f32,
        /// E ≥ 1.
        #[serde(rename = "E")]
        e: f32,
        /// Voxels per axis.
        #[serde(default = "noise_res")]
        res: Resolution,
        /// Octaves (1–16).
        #[serde(default = "octaves")]
        octaves: u32,
        /// Noise seed.
        #[serde(default = "one")]
        seed: u64,
        /// Features per box side of the first octave.
        #[serde(default = "base_frequency")]
        base_frequency: f32,
    },
    /// A Mitsuba 3 `.vol` grid (float32, 1 channel); its bounding box is ignored.
    Vol {
        /// File, relative to the scene file.
        path: PathBuf,
    },
}

fn noise_res() -> Resolution {
    Resolution::Cube(128)
}
fn octaves() -> u32 {
    OctaveNoise::default().octaves
}
fn base_frequency() -> f32 {
    OctaveNoise::default().base_frequency
}

/// `[medium.phase]`, chosen by `type`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum PhaseSection {
    /// Isotropic.
    #[default]
    Isotropic,
    /// Henyey–Greenstein.
    Hg {
        /// Mean cosine, in (−1, 1).
        g: f32,
    },
}

/// `[medium.model]`, chosen by `type`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum ModelSection {
    /// σ = τ.
    Exponential,
    /// σ = τ² s / (τ s + 1).
    #[default]
    Gamma2,
    /// σ = τ / (1 + τ s / a).
    Davis {
        /// a > 0.
        a: f32,
    },
}

/// `[medium.majorant]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MajorantSection {
    /// `global`, `grid-a`, `grid-b` or `grid-b-direct`.
    #[serde(default = "grid_a")]
    pub structure: String,
    /// Cells per axis.
    #[serde(default = "majorant_res")]
    pub res: Resolution,
    /// Two-stage thinning (see `MajorantSpec::two_stage`).
    #[serde(default = "two_stage")]
    pub two_stage: bool,
}

impl Default for MajorantSection {
    fn default() -> Self {
        Self { structure: grid_a(), res: majorant_res(), two_stage: two_stage() }
    }
}

fn grid_a() -> String {
    "grid-a".into()
}
fn two_stage() -> bool {
    crate::majorant::DEFAULT_TWO_STAGE
}
fn majorant_res() -> Resolution {
    Resolution::Axes(DEFAULT_GRID_RES)
}

/// `[light]`, chosen by `type`.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum LightSection {
    /// Uniform radiance from every direction.
    Constant {
        /// Radiance: one number or `[r, g, b]`.
        radiance: ScalarOrRgb,
    },
    /// An HDR image.
    Envmap {
        /// `.exr` or `.hdr`, relative to the scene file.
        path: PathBuf,
        /// `equirectangular` or `angular`.
        #[serde(default)]
        mapping: EnvMapping,
        /// Radiance multiplier.
        #[serde(default = "unit")]
        scale: f32,
        /// Rotation about +Y, degrees.
        #[serde(default)]
        rotation: f32,
    },
    /// The light probe compiled into Kiri (see `assets/README.md`).
    Bundled {
        /// Radiance multiplier.
        #[serde(default = "unit")]
        scale: f32,
        /// Rotation about +Y, degrees.
        #[serde(default)]
        rotation: f32,
    },
}

/// A scene and the render settings its file asks for.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The scene.
    pub scene: Scene,
    /// `[render]` as settings.
    pub settings: RenderSettings,
    /// Where the EXR goes.
    pub output: PathBuf,
    /// Whether to write the variance EXR.
    pub variance: bool,
    /// PNG exposure in stops.
    pub exposure: f32,
    /// Warnings to show (clamped envmap texels…).
    pub warnings: Vec<String>,
}

/// Reads and builds the scene file at `path`.
pub fn load_scene(path: &Path) -> Result<LoadedScene> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read scene file {}", path.display()))?;
    let file: SceneFile = toml::from_str(&text).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    file.build(dir).with_context(|| format!("scene file {}", path.display()))
}

/// Parses an option with `FromStr` or names the key.
fn parse<T: std::str::FromStr<Err = String>>(key: &str, value: &str) -> Result<T> {
    value.parse().map_err(|e: String| anyhow!("{key}: {e}"))
}

fn vec3(a: [f32; 3]) -> Vec3 {
    Vec3::from(a)
}

impl SceneFile {
    /// Validates everything and builds the scene; relative paths are resolved against `dir`.
    pub fn build(&self, dir: &Path) -> Result<LoadedScene> {
        let mut warnings = Vec::new();
        let camera = self.camera.build().context("[camera]")?;
        let medium = self.medium.build(dir).context("[medium]")?;
        let albedo = self.medium.albedo.rgb();
        if !(albedo.is_finite() && albedo.cmpge(Rgb::ZERO).all() && albedo.cmple(Rgb::ONE).all()) {
            return Err(anyhow!("[medium] albedo: each channel must be in [0, 1], got {albedo}"));
        }
        let phase = match self.medium.phase {
            PhaseSection::Isotropic => PhaseFunction::Isotropic,
            PhaseSection::Hg { g } => PhaseFunction::HenyeyGreenstein { g },
        };
        phase.validate().map_err(|e| anyhow!("[medium.phase] {e}"))?;
        let light = self.light.build(dir, &mut warnings).context("[light]")?;
        let settings = self.render.settings().context("[render]")?;
        Ok(LoadedScene {
            scene: Scene { camera, medium, albedo, phase, light },
            settings,
            output: self.render.output.clone(),
            variance: self.render.variance,
            exposure: self.render.exposure,
            warnings,
        })
    }
}

impl RenderSection {
    /// The render settings (no progress bar: the CLI turns it on).
    pub fn settings(&self) -> Result<RenderSettings> {
        let stop = match (self.spp, self.time_limit) {
            (Some(0), _) => return Err(anyhow!("spp must be at least 1")),
            (_, Some(t)) if !(t.is_finite() && t > 0.0) => {
                return Err(anyhow!("time_limit must be a positive number of seconds, got {t}"));
            }
            (spp, Some(seconds)) => StopCondition::TimeLimit { seconds, max_spp: spp.unwrap_or(u32::MAX) },
            (Some(n), None) => StopCondition::Spp(n),
            (None, None) => StopCondition::Spp(64),
        };
        if self.max_depth == 0 {
            return Err(anyhow!("max_depth must be at least 1"));
        }
        if self.threads > 4096 {
            return Err(anyhow!("threads = {} is absurd (0 means all cores)", self.threads));
        }
        if !self.exposure.is_finite() {
            return Err(anyhow!("exposure must be finite"));
        }
        Ok(RenderSettings {
            stop,
            seed: self.seed,
            threads: self.threads,
            integrator: parse::<IntegratorKind>("integrator", &self.integrator)?,
            path: PathOptions { max_depth: self.max_depth, russian_roulette: self.russian_roulette },
            progress: false,
        })
    }
}

impl CameraSection {
    fn build(&self) -> Result<Camera> {
        let camera = match *self {
            CameraSection::Perspective { origin, target, up, fov, width, height } => Camera::look_at(
                vec3(origin),
                vec3(target),
                vec3(up),
                Projection::Perspective { fov_deg: fov },
                width,
                height,
            ),
            CameraSection::Orthographic { origin, target, up, view_width, width, height } => Camera::look_at(
                vec3(origin),
                vec3(target),
                vec3(up),
                Projection::Orthographic { view_width },
                width,
                height,
            ),
        };
        camera.map_err(anyhow::Error::msg)
    }
}

impl MediumSection {
    /// The box.
    pub fn bounds(&self) -> Result<Aabb> {
        let b = Aabb::new(vec3(self.box_min), vec3(self.box_max));
        b.validate().map_err(|e| anyhow!("box_min/box_max: {e}"))?;
        Ok(b)
    }

    fn build(&self, dir: &Path) -> Result<Medium> {
        let bounds = self.bounds()?;
        let lookup = parse::<Lookup>("lookup", &self.lookup)?;
        let field = match &self.density {
            DensitySection::Constant { value } => {
                DensityField::constant(bounds, *value).map_err(|e| anyhow!("[medium.density] {e}"))?
            }
            DensitySection::Noise { k, e, res, octaves, seed, base_frequency } => {
                let noise = OctaveNoise {
                    seed: *seed,
                    octaves: *octaves,
                    base_frequency: *base_frequency,
                    ..Default::default()
                };
                let m = OctaveMedium { k: *k, e: *e, res: res.axes(), noise };
                m.build(bounds, lookup).map_err(|e| anyhow!("[medium.density] {e}"))?
            }
            DensitySection::Vol { path } => {
                let grid = read_vol(&dir.join(path)).context("[medium.density]")?;
                DensityField::grid(bounds, 1.0, grid, lookup).map_err(|e| anyhow!("[medium.density] {e}"))?
            }
        };
        // `scale` multiplies every source; the noise medium's own K is applied first.
        let field = DensityField::new(bounds, field.scale() * self.scale, field.source().clone())
            .map_err(|e| anyhow!("scale: {e}"))?;
        let model = match self.model {
            ModelSection::Exponential => FreePathModel::Exponential,
            ModelSection::Gamma2 => FreePathModel::Gamma2,
            ModelSection::Davis { a } => FreePathModel::Davis { a },
        };
        let first_flight = parse::<FirstFlight>("first_flight", &self.first_flight)?;
        let kind = parse::<MajorantKind>("[medium.majorant] structure", &self.majorant.structure)?;
        let spec = MajorantSpec { kind, res: self.majorant.res.axes(), two_stage: self.majorant.two_stage };
        Medium::new(field, model, first_flight, spec).map_err(anyhow::Error::msg)
    }
}

impl LightSection {
    fn build(&self, dir: &Path, warnings: &mut Vec<String>) -> Result<Light> {
        let (map, what) = match self {
            LightSection::Constant { radiance } => {
                let c = radiance.rgb();
                if !(c.is_finite() && c.cmpge(Rgb::ZERO).all()) {
                    return Err(anyhow!("radiance must be finite and non-negative, got {c}"));
                }
                return Ok(Light::Constant(c));
            }
            LightSection::Envmap { path, mapping, scale, rotation } => {
                let full = dir.join(path);
                (Envmap::load(&full, *mapping, *scale, *rotation)?, full.display().to_string())
            }
            LightSection::Bundled { scale, rotation } => {
                (bundled_probe(*scale, *rotation)?, "the bundled probe".into())
            }
        };
        // The bundled probe's 5 clamped texels are known and documented in assets/README.md.
        if map.invalid_texels() > 0 && !matches!(self, LightSection::Bundled { .. }) {
            warnings.push(format!(
                "{what}: {} texels with NaN, infinite or negative values were set to 0",
                map.invalid_texels()
            ));
        }
        Ok(Light::Envmap(Box::new(map)))
    }
}
