//! From a parsed scene file to what the renderer takes: the validated [`Scene`] and the
//! [`RenderSettings`] of its `[render]` section. The same conversion builds the medium that the
//! command line's medium flags describe ([`MediumSection::build`]), so a flag and a scene key
//! cannot mean different things.

use std::path::{Path, PathBuf};

use crate::camera::{Camera, Projection};
use crate::color::{BlackbodyTable, Rgb};
use std::sync::Arc;

use glam::{DAffine3, DQuat, DVec3};

use crate::camera::Pinhole;
use crate::density::field::DensitySource;
use crate::density::{DensityField, OctaveMedium, OctaveNoise, SparseGrid, VoxelTree, read_vol};
use crate::free_path::{Family, FirstFlight, Framework, FreePathModel};
use crate::geometry::{Aabb, LocalFrame, Vec3};
use crate::integrator::{PathOptions, RenderSettings, StopCondition};
use crate::light::{AnalyticLight, DirectionalLight, Envmap, Light, PointLight, SpotLight};
use crate::light::{EmissionRadiance, MediumEmission};
use crate::majorant::{MajorantKind, MajorantSpec};
use crate::scene::Scene;
use crate::tracking::{Medium, MediumError, MediumPlan, Pilots, TrackedMedium, TrackingOptions, resolve};

use super::default_scene::bundled_probe;
use super::error::{AtKey, KeyError, range};
use super::format::{
    CameraSection, DensitySection, EmissionMapping, LightSection, MediumSection, RenderSection, ScalarOrRgb,
    SceneFile, TransformSection,
};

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

fn vec3(a: [f32; 3]) -> Vec3 {
    Vec3::from(a)
}

impl SceneFile {
    /// Validates everything and builds the scene; relative paths are resolved against `dir`.
    pub fn build(&self, dir: &Path) -> Result<LoadedScene, KeyError> {
        let mut warnings = Vec::new();
        let camera = self.camera.build().at("[camera]")?;
        let settings = self.render.settings()?;
        let world = super::world_build::World::build(self, dir, &camera, &settings, &mut warnings)?;
        Ok(LoadedScene {
            scene: world,
            settings,
            output: self.render.output.clone(),
            variance: self.render.variance,
            exposure: self.render.exposure,
            warnings,
        })
    }
}

impl RenderSection {
    /// The render settings.
    pub fn settings(&self) -> Result<RenderSettings, KeyError> {
        let stop = match (self.spp, self.time_limit) {
            (Some(0), _) => return Err(range("[render] spp", "spp must be at least 1".into())),
            (_, Some(t)) if !(t.is_finite() && t > 0.0) => {
                return Err(range(
                    "[render] time_limit",
                    format!("time_limit must be a positive number of seconds, got {t}"),
                ));
            }
            (spp, Some(seconds)) => StopCondition::TimeLimit { seconds, max_spp: spp.unwrap_or(u32::MAX) },
            (Some(n), None) => StopCondition::Spp(n),
            (None, None) => StopCondition::Spp(64),
        };
        if self.max_depth == 0 {
            return Err(range("[render] max_depth", "max_depth must be at least 1".into()));
        }
        if self.threads > 4096 {
            return Err(range(
                "[render] threads",
                format!("threads = {} is absurd (0 means all cores)", self.threads),
            ));
        }
        if !self.exposure.is_finite() {
            return Err(range("[render] exposure", "exposure must be finite".into()));
        }
        Ok(RenderSettings {
            stop,
            seed: self.seed,
            threads: self.threads,
            integrator: self.integrator,
            path: PathOptions { max_depth: self.max_depth, russian_roulette: self.russian_roulette },
        })
    }
}

impl CameraSection {
    /// The camera.
    pub fn build(&self) -> Result<Camera, crate::camera::CameraError> {
        match *self {
            CameraSection::Perspective { origin, target, up, fov, width, height, .. } => Camera::look_at(
                vec3(origin),
                vec3(target),
                vec3(up),
                Projection::Perspective { fov_deg: fov },
                width,
                height,
            ),
            CameraSection::Orthographic { origin, target, up, view_width, width, height, .. } => {
                Camera::look_at(
                    vec3(origin),
                    vec3(target),
                    vec3(up),
                    Projection::Orthographic { view_width },
                    width,
                    height,
                )
            }
        }
    }

    /// The `[[medium]]` the camera is said to sit in.
    pub fn medium(&self) -> Option<&str> {
        match self {
            CameraSection::Perspective { medium, .. } | CameraSection::Orthographic { medium, .. } => {
                medium.as_deref()
            }
        }
    }

    /// The image size `(width, height)`, for overrides.
    pub fn size_mut(&mut self) -> (&mut u32, &mut u32) {
        match self {
            CameraSection::Perspective { width, height, .. }
            | CameraSection::Orthographic { width, height, .. } => (width, height),
        }
    }
}

impl MediumSection {
    /// The box: `box_min`/`box_max`, required for every density type but `vdb`.
    pub fn bounds(&self) -> Result<Aabb, KeyError> {
        const KEY: &str = "[medium] box_min/box_max";
        let (Some(min), Some(max)) = (self.box_min, self.box_max) else {
            return Err(range(KEY, "box_min and box_max are required (the medium's box)".into()));
        };
        let b = Aabb::new(vec3(min), vec3(max));
        b.validate().at(KEY)?;
        Ok(b)
    }

    /// The density field: `[medium.density]` over the box, times `scale`; a `.vol` path is
    /// resolved against `dir`.
    pub fn field(&self, dir: &Path) -> Result<DensityField, KeyError> {
        Ok(self.placed_field(dir)?.0)
    }

    /// The density field and the frame its box lives in (None: the world's; only a rotated or
    /// otherwise non-axis-aligned `vdb` medium has its own).
    pub fn placed_field(&self, dir: &Path) -> Result<(DensityField, Option<LocalFrame>), KeyError> {
        const KEY: &str = "[medium.density]";
        let bounds = || self.bounds();
        let field = match &self.density {
            DensitySection::Constant { value } => DensityField::constant(bounds()?, *value).at(KEY)?,
            DensitySection::Noise { k, e, res, octaves, seed, base_frequency } => {
                let noise = OctaveNoise {
                    seed: *seed,
                    octaves: *octaves,
                    base_frequency: *base_frequency,
                    ..Default::default()
                };
                let m = OctaveMedium { k: *k, e: *e, res: res.axes(), noise };
                m.build(bounds()?, self.lookup).at(KEY)?
            }
            DensitySection::Vol { path } => {
                let grid = read_vol(&dir.join(path)).at(KEY)?;
                DensityField::grid(bounds()?, 1.0, grid, self.lookup).at(KEY)?
            }
            DensitySection::Vdb { path, grid, transform, dense } => {
                return self.vdb_field(&dir.join(path), grid, transform.as_ref(), *dense);
            }
            DensitySection::Array { grid: Some(grid) } => DensityField::new(
                bounds()?,
                1.0,
                DensitySource::Grid { grid: grid.clone(), lookup: self.lookup },
            )
            .at(KEY)?,
            DensitySection::Array { grid: None } => {
                return Err(range(
                    KEY,
                    "type = \"array\" takes voxels handed over in memory (from Python: a numpy array \
                     under the density's \"data\" key); a scene file cannot hold them: use a vol or vdb file"
                        .into(),
                ));
            }
        };
        // `scale` multiplies every source; the noise medium's own K is applied first.
        let field =
            DensityField::new(field.bounds(), field.scale() * self.density_scale()?, field.source().clone())
                .at("[medium] scale")?;
        Ok((field, None))
    }

    /// A `vdb` medium: the grid `grid` of `path`, stored sparsely, placed by the file's
    /// transform and then `transform`.
    fn vdb_field(
        &self,
        path: &Path,
        grid: &str,
        transform: Option<&TransformSection>,
        dense: bool,
    ) -> Result<(DensityField, Option<LocalFrame>), KeyError> {
        if self.box_min.is_some() || self.box_max.is_some() {
            return Err(range(
                "[medium] box_min/box_max",
                "a vdb medium's box is its active voxels where the file puts them: drop box_min/box_max \
                 and move it with [medium.density.transform]"
                    .into(),
            ));
        }
        // The transform is checked before the (possibly large) file is read.
        if let Some(t) = transform {
            t.affine()?;
        }
        let tree = read_vdb(path, grid)?;
        self.vdb_from_tree(&tree, transform, dense)
    }

    /// The `vdb` medium's field over a tree already read: sparse, or densified over the same
    /// box (`dense`; its trilinear lookup then clamps at the box's faces instead of reading the
    /// background ring, the only difference).
    pub(crate) fn vdb_from_tree(
        &self,
        tree: &VoxelTree,
        transform: Option<&TransformSection>,
        dense: bool,
    ) -> Result<(DensityField, Option<LocalFrame>), KeyError> {
        let to_world = match transform {
            Some(t) => t.affine()?,
            None => DAffine3::IDENTITY,
        };
        let sparse = Arc::new(SparseGrid::from_tree(tree).at("[medium.density]")?);
        let (field, frame) =
            DensityField::placed_sparse(sparse.clone(), to_world, self.density_scale()?, self.lookup)
                .at("[medium] scale")?;
        if !dense {
            return Ok((field, frame));
        }
        let grid =
            sparse.to_dense().map_err(crate::density::FieldError::from).at("[medium.density] dense")?;
        Ok((
            DensityField::grid(field.bounds(), self.density_scale()?, grid, self.lookup)
                .at("[medium.density] dense")?,
            frame,
        ))
    }

    /// `[medium.emission]`, resolved against `dir`: None if the medium does not glow.
    pub fn emission(&self, dir: &Path) -> Result<Option<MediumEmission>, KeyError> {
        const KEY: &str = "[medium.emission]";
        let Some(e) = &self.emission else { return Ok(None) };
        if self.channel_scales().is_some() {
            return Err(range(
                KEY,
                "an emissive medium's extinction must be grey for now (one number as `scale`): \
                 emission along hero-channel flights is not implemented"
                    .into(),
            ));
        }
        let rgb_ok = |c: Rgb| c.is_finite() && c.min_element() >= 0.0;
        let (radiance, frame) = match (&e.radiance, &e.path) {
            (Some(r), None) => {
                let c = r.rgb();
                if !rgb_ok(c) {
                    return Err(range(
                        format!("{KEY} radiance"),
                        format!("must be finite and >= 0, got {c}"),
                    ));
                }
                (EmissionRadiance::Constant(c), None)
            }
            (None, Some(path)) => {
                let full = dir.join(path);
                let (field, frame) = if path.ends_with(".vdb") {
                    let grid = e.grid.as_deref().ok_or_else(|| {
                        range(format!("{KEY} grid"), "a .vdb emission needs `grid` (its grid's name)".into())
                    })?;
                    let to_world = match &self.density {
                        DensitySection::Vdb { transform: Some(t), .. } => t.affine()?,
                        _ => DAffine3::IDENTITY,
                    };
                    let tree = read_vdb(&full, grid)?;
                    let sparse = Arc::new(SparseGrid::from_tree(&tree).at(KEY)?);
                    DensityField::placed_sparse(sparse, to_world, 1.0, self.lookup).at(KEY)?
                } else {
                    let grid = read_vol(&full).at(KEY)?;
                    let bounds = match self.bounds() {
                        Ok(b) => b,
                        Err(_) => self.placed_field(dir)?.0.bounds(),
                    };
                    (DensityField::grid(bounds, 1.0, grid, self.lookup).at(KEY)?, None)
                };
                let scale = e.scale.rgb();
                if !rgb_ok(scale) {
                    return Err(range(
                        format!("{KEY} scale"),
                        format!("must be finite and >= 0, got {scale}"),
                    ));
                }
                let radiance = match e.mapping {
                    EmissionMapping::Linear => EmissionRadiance::Grid { field, scale },
                    EmissionMapping::Blackbody => {
                        let ScalarOrRgb::Scalar(scale) = e.scale else {
                            return Err(range(
                                format!("{KEY} scale"),
                                "a blackbody's scale is one number (the colour is the temperature's)".into(),
                            ));
                        };
                        if !(e.kelvin_scale.is_finite() && e.kelvin_scale > 0.0) {
                            return Err(range(
                                format!("{KEY} kelvin_scale"),
                                format!("must be finite and > 0, got {}", e.kelvin_scale),
                            ));
                        }
                        let field = DensityField::new(field.bounds(), e.kelvin_scale, field.source().clone())
                            .at(format!("{KEY} kelvin_scale"))?;
                        EmissionRadiance::Blackbody { field, scale, table: Arc::new(BlackbodyTable::new()) }
                    }
                };
                (radiance, frame)
            }
            _ => {
                return Err(range(
                    KEY,
                    "give either `radiance` (a constant) or `path` (a grid), not both".into(),
                ));
            }
        };
        Ok(Some(MediumEmission { source: e.source, radiance, frame }))
    }

    /// The majorant structure `[medium.majorant]` asks for.
    pub fn majorant_spec(&self) -> MajorantSpec {
        MajorantSpec { kind: self.majorant.structure, res: self.majorant.res.axes() }
    }

    /// What `[medium.majorant]` and `[medium.tracking]` ask of the medium's tracking.
    pub fn plan(&self) -> MediumPlan {
        if self.framework == Framework::OpticalDepth {
            // Its flights and shadow rays never read a majorant structure (regular tracking,
            // see `tracking::optical_depth`): the global one is the cheapest to build.
            return MediumPlan::new(MajorantSpec::new(MajorantKind::Global));
        }
        MediumPlan {
            spec: self.majorant_spec(),
            two_stage: self.tracking.two_stage,
            residual: self.tracking.residual,
        }
    }

    /// The tracking options `[medium.tracking]` asks for.
    pub fn tracking_options(&self) -> TrackingOptions {
        self.plan().tracking()
    }

    /// The medium, resolved for flights, shadow rays and the primary rays of `camera` (a
    /// pinhole, if the scene's camera is one); `auto` priced on synthetic pilot paths (a scene's
    /// media are priced on the world's, see `World::build`).
    pub fn build(&self, dir: &Path, camera: Option<Pinhole>) -> Result<TrackedMedium, KeyError> {
        let (field, frame) = self.placed_field(dir)?;
        if self.optical_depth_family()?.is_some() {
            // Its flights need no camera structure: they never read a majorant.
            return self
                .resolve(field, frame, &self.plan(), None, Pilots::Synthetic)
                .at("[medium.transmittance]");
        }
        self.resolve(field, frame, &self.plan(), camera, Pilots::Synthetic).at("[medium]")
    }

    /// This medium's model, convention, channels and framework over `field` (placed in
    /// `frame`), resolved under `plan` ([`resolve()`]). Under `optical-depth` the structures are
    /// built for the exponential law and never read: the family decides flights and shadow rays.
    pub fn resolve(
        &self,
        field: DensityField,
        frame: Option<LocalFrame>,
        plan: &MediumPlan,
        camera: Option<Pinhole>,
        pilots: Pilots<'_>,
    ) -> Result<TrackedMedium, MediumError> {
        if self.channel_scales().is_some() {
            crate::tracking::medium::check_chromatic_thickness(&field)?;
        }
        let family = match (self.framework, &self.transmittance) {
            (Framework::OpticalDepth, Some(f)) => Some(f.clone()),
            _ => None,
        };
        let (model, first_flight) = match family {
            Some(_) => (FreePathModel::Exponential, FirstFlight::Reciprocal),
            None => (self.model, self.first_flight),
        };
        let tracked = resolve(field, frame, model, first_flight, plan, camera, pilots)?
            .with_channels(self.channel_scales());
        match family {
            Some(f) => tracked.with_family(f),
            None => Ok(tracked),
        }
    }

    /// What multiplies the density: `scale`, or the largest of its channels when it is
    /// `[r, g, b]` (the others are then [`channel_scales`](Self::channel_scales) of it).
    pub fn density_scale(&self) -> Result<f32, KeyError> {
        const KEY: &str = "[medium] scale";
        let rgb = self.scale.rgb();
        if !(rgb.is_finite() && rgb.min_element() >= 0.0) {
            return Err(range(KEY, format!("every channel must be finite and >= 0, got {rgb}")));
        }
        if rgb.max_element() <= 0.0 {
            return Err(range(KEY, format!("at least one channel must be > 0, got {rgb}")));
        }
        Ok(rgb.max_element())
    }

    /// The channels' scales when `scale` is chromatic (`[r, g, b]`, not all equal): what makes
    /// the medium's extinction chromatic.
    pub fn channel_scales(&self) -> Option<Rgb> {
        match self.scale {
            ScalarOrRgb::Rgb(c) if c[0] != c[1] || c[1] != c[2] => Some(Rgb::from(c)),
            _ => None,
        }
    }

    /// The family of the `optical-depth` framework; None under `age`. Checks that the two
    /// frameworks' keys are not mixed, and that the medium is grey and does not glow (both are
    /// the age framework's for now).
    pub(super) fn optical_depth_family(&self) -> Result<Option<Family>, KeyError> {
        match (self.framework, &self.transmittance) {
            (Framework::Age, None) => Ok(None),
            (Framework::Age, Some(_)) => Err(range(
                "[medium.transmittance]",
                "a transmittance family belongs to framework = \"optical-depth\"; add it, or remove the section".into(),
            )),
            (Framework::OpticalDepth, None) => Err(range(
                "[medium.transmittance]",
                "framework = \"optical-depth\" needs a family, e.g. [medium.transmittance] type = \"erlang\"".into(),
            )),
            (Framework::OpticalDepth, Some(family)) => {
                if self.model != FreePathModel::default() {
                    return Err(range(
                        "[medium.model]",
                        "the age framework's law; under framework = \"optical-depth\" the family decides".into(),
                    ));
                }
                if self.first_flight != FirstFlight::default() {
                    return Err(range(
                        "[medium] first_flight",
                        "the age framework's convention; under framework = \"optical-depth\" flights from \
                         surfaces follow the family's uncorrelated (surface) law"
                            .into(),
                    ));
                }
                if self.channel_scales().is_some() {
                    return Err(range(
                        "[medium] scale",
                        "chromatic extinction is the age framework's for now: give one number under \
                         framework = \"optical-depth\""
                            .into(),
                    ));
                }
                if self.emission.is_some() {
                    return Err(range(
                        "[medium.emission]",
                        "emission is the age framework's for now: not under framework = \"optical-depth\"".into(),
                    ));
                }
                Ok(Some(family.clone()))
            }
        }
    }

    /// The flights' medium alone (no camera, no shadow structure): for the free-path sampler
    /// and the flight benchmarks.
    pub fn build_flights(&self, dir: &Path) -> Result<Medium, KeyError> {
        Ok(self.build(dir, None)?.flights)
    }
}

impl TransformSection {
    /// The map from the file's world space to the scene's: translate · rotate · scale.
    pub fn affine(&self) -> Result<DAffine3, KeyError> {
        const KEY: &str = "[medium.density.transform]";
        let t = DVec3::from(vec3(self.translate));
        if !t.is_finite() {
            return Err(range(KEY, format!("translate must be finite, got {t}")));
        }
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(range(KEY, format!("scale must be finite and > 0, got {}", self.scale)));
        }
        let rotation = match self.rotate {
            None => DQuat::IDENTITY,
            Some(r) => {
                let axis = DVec3::from(vec3(r.axis));
                if !(axis.is_finite() && axis.length() > 0.0 && r.degrees.is_finite()) {
                    return Err(range(
                        KEY,
                        format!(
                            "rotate needs a finite non-zero axis and finite degrees, got {axis} and {}",
                            r.degrees
                        ),
                    ));
                }
                DQuat::from_axis_angle(axis.normalize(), (r.degrees as f64).to_radians())
            }
        };
        Ok(DAffine3::from_scale_rotation_translation(DVec3::splat(self.scale as f64), rotation, t))
    }
}

/// The grid `grid` of the `.vdb` file at `path`, as OpenVDB's tree.
fn read_vdb(path: &Path, grid: &str) -> Result<VoxelTree, KeyError> {
    crate::density::vdb::read_grid(path, grid).at("[medium.density]")
}

impl LightSection {
    /// The environment this section describes; None for the other lights.
    pub(super) fn environment(
        &self,
        dir: &Path,
        warnings: &mut Vec<String>,
    ) -> Result<Option<Light>, KeyError> {
        if matches!(
            self,
            LightSection::Point { .. } | LightSection::Spot { .. } | LightSection::Directional { .. }
        ) {
            return Ok(None);
        }
        self.build(dir, warnings).map(Some)
    }

    /// The point, spot or directional light this section describes; None for an environment.
    pub(super) fn analytic(&self, key: String) -> Result<Option<AnalyticLight>, KeyError> {
        let light: AnalyticLight = match self {
            LightSection::Point { position, intensity } => {
                PointLight::new(vec3(*position), intensity.rgb()).at(key)?.into()
            }
            LightSection::Spot { position, target, intensity, cutoff_angle, beam_width } => {
                SpotLight::look_at(
                    vec3(*position),
                    vec3(*target),
                    intensity.rgb(),
                    *cutoff_angle,
                    *beam_width,
                )
                .at(key)?
                .into()
            }
            LightSection::Directional { direction, irradiance, angular_radius } => {
                DirectionalLight::radiating_along(vec3(*direction), irradiance.rgb(), *angular_radius)
                    .at(key)?
                    .into()
            }
            _ => return Ok(None),
        };
        Ok(Some(light))
    }

    fn build(&self, dir: &Path, warnings: &mut Vec<String>) -> Result<Light, KeyError> {
        const KEY: &str = "[light]";
        let (map, what) = match self {
            LightSection::Constant { radiance } => {
                let c = radiance.rgb();
                if !(c.is_finite() && c.cmpge(Rgb::ZERO).all()) {
                    return Err(range(
                        "[light] radiance",
                        format!("radiance must be finite and non-negative, got {c}"),
                    ));
                }
                return Ok(Light::Constant(c));
            }
            LightSection::Envmap { path, mapping, scale, rotation } => {
                let full = dir.join(path);
                (Envmap::load(&full, *mapping, *scale, *rotation).at(KEY)?, full.display().to_string())
            }
            LightSection::Bundled { scale, rotation } => {
                (bundled_probe(*scale, *rotation).at(KEY)?, "the bundled probe".into())
            }
            LightSection::Point { .. } | LightSection::Spot { .. } | LightSection::Directional { .. } => {
                unreachable!("not an environment: see `environment`")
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
