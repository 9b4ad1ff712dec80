//! The typed TOML scene format: serde structs only, one per section. Every key, type, default
//! and unit is documented in `docs/scene-format.md`; unknown keys are errors
//! (`deny_unknown_fields`), variants are chosen by a `type` key, and closed sets (lookup,
//! model, first flight, structure, integrator, phase) are the library's own enums, so a typo is
//! rejected while parsing and names the key. Turning a file into a scene is [`super::build`].

use std::path::PathBuf;
use std::sync::Arc;

use serde::{Deserialize, Deserializer, Serialize};

use crate::color::Rgb;
use crate::density::{Lookup, OctaveNoise, VoxelGrid};
use crate::free_path::{Family, FirstFlight, Framework, FreePathModel};
use crate::integrator::IntegratorKind;
use crate::light::EnvMapping;
use crate::majorant::{DEFAULT_GRID_RES, MajorantKind};
use crate::phase::PhaseFunction;

use super::error::ResolutionError;
use super::world::{LightList, MaterialSection, Media, ShapeSection};

/// A whole scene file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// `[render]`: sampling, stopping and output.
    #[serde(default)]
    pub render: RenderSection,
    /// `[camera]`.
    pub camera: CameraSection,
    /// `[medium]`, or `[[medium]]` entries.
    #[serde(default)]
    pub medium: Media,
    /// `[light]`, or `[[light]]` entries.
    #[serde(default)]
    pub light: LightList,
    /// `[[material]]` entries.
    #[serde(default)]
    pub material: Vec<MaterialSection>,
    /// `[[shape]]` entries.
    #[serde(default)]
    pub shape: Vec<ShapeSection>,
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
    #[serde(default)]
    pub integrator: IntegratorKind,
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
        /// The `[[medium]]` the camera sits in; unset, found from the surfaces around it.
        #[serde(default)]
        medium: Option<String>,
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
        /// The `[[medium]]` the camera sits in; unset, found from the surfaces around it.
        #[serde(default)]
        medium: Option<String>,
    },
}

/// `[medium]` or one `[[medium]]` entry.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MediumSection {
    /// The name shapes refer to it by (`[[medium]]`; `[medium]` is "medium").
    #[serde(default)]
    pub name: Option<String>,
    /// Box minimum corner (every density type but `vdb`, whose box comes from its file).
    #[serde(default)]
    pub box_min: Option<[f32; 3]>,
    /// Box maximum corner (as `box_min`).
    #[serde(default)]
    pub box_max: Option<[f32; 3]>,
    /// `[medium.density]`.
    pub density: DensitySection,
    /// Multiplier of the density values (1/length per unit value): one number, or `[r, g, b]`
    /// for chromatic extinction (each channel's τ is its scale times the density; one age, so
    /// each channel's σ follows the medium's law at its own τ).
    #[serde(default = "unit_rgb")]
    pub scale: ScalarOrRgb,
    /// `nearest` or `trilinear`.
    #[serde(default)]
    pub lookup: Lookup,
    /// Single-scattering albedo: one number or `[r, g, b]`, each in [0, 1].
    pub albedo: ScalarOrRgb,
    /// `[medium.phase]`.
    #[serde(default, deserialize_with = "strict_tagged")]
    pub phase: PhaseFunction,
    /// `[medium.model]`.
    #[serde(default, deserialize_with = "strict_tagged")]
    pub model: FreePathModel,
    /// `reciprocal`, `entry` or `origin`.
    #[serde(default)]
    pub first_flight: FirstFlight,
    /// `[medium.majorant]`.
    #[serde(default)]
    pub majorant: MajorantSection,
    /// `[medium.tracking]`.
    #[serde(default)]
    pub tracking: TrackingSection,
    /// `age` (default: σ(x, s) of `[medium.model]`) or `optical-depth` (Bitterli et al. 2018:
    /// the density is σ_t, `[medium.transmittance]` the family of its optical depth; model,
    /// `first_flight`, majorant and tracking sections are then not used).
    #[serde(default)]
    pub framework: Framework,
    /// `[medium.transmittance]`: the `optical-depth` framework's family, with Tungsten's type
    /// names and parameters (see [`Family`]).
    #[serde(default, deserialize_with = "strict_tagged_option")]
    pub transmittance: Option<Family>,
    /// `[medium.emission]`: what the medium emits, if it glows.
    #[serde(default)]
    pub emission: Option<EmissionSection>,
}

/// `[medium.emission]`: a constant `radiance`, or a grid (`path`, a `.vol` over the medium's
/// box or a `.vdb` grid placed by its file like the density) mapped linearly (`scale` radiance
/// per unit value) or, as temperatures in kelvin (times `kelvin_scale`), through Planck's law.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmissionSection {
    /// `particles` (the medium's particles glow, j = (1 − α) σ L_e) or `independent` (a source
    /// independent of them, j = L_e per unit length).
    #[serde(default)]
    pub source: crate::light::EmissionSource,
    /// A constant radiance (with no `path`).
    #[serde(default)]
    pub radiance: Option<ScalarOrRgb>,
    /// A grid file: `.vol`, or `.vdb` (then `grid` names the grid).
    #[serde(default)]
    pub path: Option<String>,
    /// The `.vdb` grid's name.
    #[serde(default)]
    pub grid: Option<String>,
    /// How grid values become radiance: `linear` (times `scale`) or `blackbody`.
    #[serde(default)]
    pub mapping: EmissionMapping,
    /// Radiance per unit value (`linear`), or of the normalised blackbody's peak (`blackbody`).
    #[serde(default = "unit_rgb")]
    pub scale: ScalarOrRgb,
    /// Kelvin per unit grid value (`blackbody`).
    #[serde(default = "unit")]
    pub kelvin_scale: f32,
}

/// How an emission grid's values become radiance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EmissionMapping {
    /// Radiance = `scale` × value.
    #[default]
    Linear,
    /// The value is a temperature: radiance = `scale` × the normalised blackbody colour.
    Blackbody,
}

fn unit() -> f32 {
    1.0
}

fn unit_rgb() -> ScalarOrRgb {
    ScalarOrRgb::Scalar(1.0)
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
    /// The colour.
    pub fn rgb(self) -> Rgb {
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
    /// Cells per axis.
    pub fn axes(self) -> [usize; 3] {
        match self {
            Resolution::Cube(n) => [n; 3],
            Resolution::Axes(a) => a,
        }
    }

    /// Parses the command line's and experiment labels' form: `N` (all axes) or `NX,NY,NZ`.
    pub fn parse(s: &str) -> Result<[usize; 3], ResolutionError> {
        let v: Vec<usize> = s
            .split(',')
            .map(|c| {
                c.trim().parse::<usize>().map_err(|_| ResolutionError::NotAWholeNumber {
                    part: c.to_string(),
                    text: s.to_string(),
                })
            })
            .collect::<Result<_, _>>()?;
        match v[..] {
            [n] => Ok([n; 3]),
            [x, y, z] => Ok([x, y, z]),
            _ => Err(ResolutionError::Axes(s.to_string())),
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
    /// One grid of an OpenVDB `.vdb` file, stored sparsely; the medium's box is its active
    /// voxels' bounding box, placed where the file's transform puts it, then by `transform`.
    Vdb {
        /// File, relative to the scene file.
        path: PathBuf,
        /// The grid's name in the file.
        #[serde(default = "density_grid")]
        grid: String,
        /// `[medium.density.transform]`: applied after the file's own transform.
        #[serde(default)]
        transform: Option<TransformSection>,
        /// Store the active box densely (a `VoxelGrid`) instead: for measuring what the sparse
        /// storage costs.
        #[serde(default)]
        dense: bool,
    },
    /// Voxels handed over in memory by the program that loads the scene (the Python package's
    /// numpy arrays), spread over the box like a `.vol` grid. A scene file can name this type
    /// but cannot hold the voxels, so a file that uses it is refused at build time.
    Array {
        /// The voxels, set by the caller after parsing (never read from the file).
        #[serde(skip)]
        grid: Option<Arc<VoxelGrid>>,
    },
}

fn density_grid() -> String {
    "density".into()
}

/// `[medium.density.transform]`: world = translate + rotate(scale · file-world).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformSection {
    /// Translation, world units.
    #[serde(default)]
    pub translate: [f32; 3],
    /// Uniform scale (> 0) about the file's origin.
    #[serde(default = "unit")]
    pub scale: f32,
    /// Rotation about an axis through the file's origin.
    #[serde(default)]
    pub rotate: Option<RotateSection>,
}

/// `rotate = { axis = [x, y, z], degrees = d }`: right-handed rotation by `degrees` about `axis`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotateSection {
    /// The axis (any non-zero length).
    pub axis: [f32; 3],
    /// The angle, degrees, counter-clockwise looking down the axis.
    pub degrees: f32,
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

/// `[medium.majorant]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MajorantSection {
    /// A structure name (`auto`, `global`, `grid-a`, …; see `MajorantKind`).
    #[serde(default = "auto")]
    pub structure: MajorantKind,
    /// Cells per axis.
    #[serde(default = "majorant_res")]
    pub res: Resolution,
}

impl Default for MajorantSection {
    fn default() -> Self {
        Self { structure: auto(), res: majorant_res() }
    }
}

fn auto() -> MajorantKind {
    MajorantKind::Auto
}
fn majorant_res() -> Resolution {
    Resolution::Axes(DEFAULT_GRID_RES)
}

/// `[medium.tracking]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackingSection {
    /// Two-stage thinning of free flights (see `TrackingOptions::two_stage`); unset, the
    /// structure's own default (`TrackingOptions::default_for`: on for `auto`).
    #[serde(default)]
    pub two_stage: Option<bool>,
    /// Residual ratio tracking of shadow rays (see `TrackingOptions::residual`); unset, the
    /// structure's own default (`TrackingOptions::default_for`: on for `auto`).
    #[serde(default)]
    pub residual: Option<bool>,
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
    /// An isotropic point light (Mitsuba 3's `point`).
    Point {
        /// Position.
        position: [f32; 3],
        /// Radiant intensity, W/sr: one number or [r, g, b].
        intensity: ScalarOrRgb,
    },
    /// A spot light (Mitsuba 3's `spot`): full intensity within `beam_width` of its axis,
    /// falling to 0 at `cutoff_angle`.
    Spot {
        /// Position.
        position: [f32; 3],
        /// Point the axis aims at.
        target: [f32; 3],
        /// On-axis radiant intensity, W/sr.
        intensity: ScalarOrRgb,
        /// Half-angle of the cone, degrees (default 20).
        #[serde(default = "cutoff")]
        cutoff_angle: f32,
        /// Half-angle of full intensity, degrees (default ¾ of the cutoff).
        #[serde(default)]
        beam_width: Option<f32>,
    },
    /// Light from one direction (Mitsuba 3's `directional`), or a sun disc of `angular_radius`.
    Directional {
        /// The direction the light travels (towards the scene), as Mitsuba writes it.
        direction: [f32; 3],
        /// Irradiance on a surface facing the light, W/m².
        irradiance: ScalarOrRgb,
        /// Angular radius of the disc, degrees (0: a delta direction; the sun is about 0.27).
        #[serde(default)]
        angular_radius: f32,
    },
}

fn cutoff() -> f32 {
    20.0
}

/// Reads a `type`-tagged section into the library's enum and rejects keys its variant does not
/// take. Serde's derive silently drops extra keys of a variant without fields (`type =
/// "gamma2"` with `a = 3`), so the section is read as a table, converted, and every key is
/// checked against what the converted value writes back.
fn strict_tagged_option<'de, D, T>(deserializer: D) -> Result<Option<T>, D::Error>
where
    D: Deserializer<'de>,
    T: Serialize + for<'a> Deserialize<'a>,
{
    strict_tagged(deserializer).map(Some)
}

fn strict_tagged<'de, D, T>(deserializer: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: Serialize + for<'a> Deserialize<'a>,
{
    use serde::de::Error;
    let table = toml::Table::deserialize(deserializer)?;
    let value = T::deserialize(table.clone()).map_err(|e| D::Error::custom(e.message()))?;
    let written = toml::Table::try_from(&value).map_err(D::Error::custom)?;
    if let Some(key) = table.keys().find(|k| !written.contains_key(*k)) {
        let kind = table.get("type").and_then(|t| t.as_str()).unwrap_or("?");
        return Err(D::Error::custom(format!("unknown key `{key}` for type \"{kind}\"")));
    }
    Ok(value)
}
