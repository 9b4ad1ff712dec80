//! `kiri.Scene`: a scene read from a file or a dict through the scene format, with its
//! overrides applied, validated and built — the same steps `kiri render` takes.

use std::path::PathBuf;
use std::sync::Arc;

use kiri::integrator::{IntegratorKind, RenderSettings};
use kiri::majorant::MajorantKind;
use kiri::scene_file::{self, LoadedScene, Overrides, SceneDoc};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{attach_arrays, parse_scene, scene_value};
use crate::errors::{from_scene_file, scene_error};

/// A built scene: its world, its `[render]` settings, and the parsed document it came from
/// (kept so that render-time overrides are validated by the same code as the file's own).
#[pyclass(frozen, module = "kiri")]
pub struct Scene {
    pub(crate) doc: SceneDoc,
    pub(crate) loaded: Arc<LoadedScene>,
}

#[pymethods]
impl Scene {
    /// Image width in pixels.
    #[getter]
    fn width(&self) -> u32 {
        self.loaded.scene.camera.width
    }

    /// Image height in pixels.
    #[getter]
    fn height(&self) -> u32 {
        self.loaded.scene.camera.height
    }

    /// The media's names, in scene order.
    #[getter]
    fn media(&self) -> Vec<String> {
        self.loaded.scene.media.iter().map(|m| m.name.clone()).collect()
    }

    /// Samples per pixel the scene asks for (its cap under a time limit).
    #[getter]
    fn spp(&self) -> u32 {
        match self.loaded.settings.stop {
            kiri::integrator::StopCondition::Spp(n) => n,
            kiri::integrator::StopCondition::TimeLimit { max_spp, .. } => max_spp,
        }
    }

    /// Warnings the build raised (clamped environment-map texels and the like).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.loaded.warnings.clone()
    }

    /// How errors and film files name the scene: its path, or what it was built from.
    #[getter]
    fn name(&self) -> String {
        self.doc.name.clone()
    }

    /// The same scene rebuilt with more overrides (the keywords of `load_file`).
    #[pyo3(signature = (**overrides))]
    fn with_overrides(&self, py: Python<'_>, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Scene> {
        build(py, self.doc.clone(), overrides)
    }

    fn __repr__(&self) -> String {
        format!(
            "kiri.Scene({}, {}x{}, {} medium(s), {} shape(s))",
            self.doc.name,
            self.width(),
            self.height(),
            self.loaded.scene.media.len(),
            self.doc.file.shape.len()
        )
    }
}

impl Scene {
    /// The scene's settings with render-time overrides (spp, seed, …) applied through the
    /// scene format, so they are checked exactly as the file's own values are.
    pub(crate) fn settings_with(&self, o: &Overrides) -> PyResult<RenderSettings> {
        if *o == Overrides::default() {
            return Ok(self.loaded.settings);
        }
        let mut file = self.doc.file.clone();
        o.apply(&mut file);
        file.render
            .settings()
            .map_err(|e| scene_error(format!("{}: {}", self.doc.name, crate::errors::chain(&e))))
    }
}

/// A closed set's value from its scene-format name, so that Python spells it as files do.
pub fn parse_name<T: serde::de::DeserializeOwned>(value: &str, key: &str) -> PyResult<T> {
    T::deserialize(toml::Value::String(value.to_owned()))
        .map_err(|e| scene_error(format!("{key} = {value:?}: {e}")))
}

/// The keyword overrides `load_file` and `Scene.with_overrides` take.
pub fn overrides(kw: Option<&Bound<'_, PyDict>>, allowed_render_only: bool) -> PyResult<Overrides> {
    let mut o = Overrides::default();
    let Some(kw) = kw else { return Ok(o) };
    for (k, v) in kw.iter() {
        let key: String = k.extract()?;
        if v.is_none() {
            continue;
        }
        let bad = |what: &str| scene_error(format!("override {key}: {what}"));
        match key.as_str() {
            "spp" => o.spp = Some(v.extract().map_err(|_| bad("expected a whole number of samples"))?),
            "time_limit" => o.time_limit = Some(v.extract().map_err(|_| bad("expected seconds"))?),
            "seed" => o.seed = Some(v.extract().map_err(|_| bad("expected a whole number"))?),
            "threads" => {
                o.threads = Some(v.extract().map_err(|_| bad("expected a whole number (0 = all cores)"))?)
            }
            "integrator" => {
                let s: String = v.extract().map_err(|_| bad("expected a name"))?;
                o.integrator = Some(parse_name::<IntegratorKind>(&s, &key)?);
            }
            "passes" => {
                let (a, b): (u32, u32) =
                    v.extract().map_err(|_| bad("expected a pair (A, B) of pass indices"))?;
                if a >= b {
                    return Err(bad(&format!("the pass range ({a}, {b}) is empty: A must be less than B")));
                }
                o.passes = Some(a..b);
            }
            _ if allowed_render_only => {
                return Err(scene_error(format!(
                    "unknown render override {key:?}: render takes spp, time_limit, seed, threads, integrator and passes \
                     (rebuild the scene with Scene.with_overrides for the others)"
                )));
            }
            "res" => {
                let (w, h): (u32, u32) = v.extract().map_err(|_| bad("expected a pair (width, height)"))?;
                o.res = Some((w, h));
            }
            "majorant" => {
                let s: String = v.extract().map_err(|_| bad("expected a name"))?;
                o.majorant = Some(parse_name::<MajorantKind>(&s, &key)?);
            }
            "majorant_res" => {
                o.majorant_res = Some(if let Ok(n) = v.extract::<usize>() {
                    [n; 3]
                } else {
                    let (x, y, z): (usize, usize, usize) =
                        v.extract().map_err(|_| bad("expected N or a triple (NX, NY, NZ)"))?;
                    [x, y, z]
                });
            }
            "two_stage" => o.two_stage = Some(v.extract().map_err(|_| bad("expected True or False"))?),
            "residual" => o.residual = Some(v.extract().map_err(|_| bad("expected True or False"))?),
            "output" => o.output = Some(v.extract::<PathBuf>().map_err(|_| bad("expected a path"))?),
            "variance" => o.variance = v.extract().map_err(|_| bad("expected True or False"))?,
            _ => {
                return Err(scene_error(format!(
                    "unknown override {key:?}: the overrides are spp, time_limit, passes, seed, threads, integrator, res, \
                     majorant, majorant_res, two_stage, residual, output and variance"
                )));
            }
        }
    }
    Ok(o)
}

/// Applies the overrides to the document and builds it, with the GIL released (a large grid
/// takes seconds to read and to build majorants over).
fn build(py: Python<'_>, mut doc: SceneDoc, kw: Option<&Bound<'_, PyDict>>) -> PyResult<Scene> {
    overrides(kw, false)?.apply(&mut doc.file);
    let loaded = py.detach(|| doc.build()).map_err(from_scene_file)?;
    Ok(Scene { doc, loaded: Arc::new(loaded) })
}

/// Reads, overrides and builds the scene file at `path`.
#[pyfunction]
#[pyo3(signature = (path, **overrides))]
pub fn load_file(py: Python<'_>, path: PathBuf, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Scene> {
    let doc = scene_file::read(Some(&path)).map_err(from_scene_file)?;
    build(py, doc, overrides)
}

/// The built-in default scene, overridden.
#[pyfunction]
#[pyo3(signature = (**overrides))]
pub fn default_scene(py: Python<'_>, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Scene> {
    let doc = scene_file::read(None).map_err(from_scene_file)?;
    build(py, doc, overrides)
}

/// Builds a scene from a dict of the scene format (the TOML file's tables as dicts, its arrays
/// of tables as lists); relative paths resolve against `base_dir` (default: the working folder).
#[pyfunction]
#[pyo3(signature = (d, base_dir = None, **overrides))]
pub fn load_dict(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    base_dir: Option<PathBuf>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Scene> {
    let name = "the scene dict".to_owned();
    let value = scene_value(d)?;
    let mut file = parse_scene(value.value, &name)?;
    attach_arrays(&mut file, value.arrays);
    let doc = SceneDoc { file, dir: base_dir.unwrap_or_else(|| PathBuf::from(".")), name };
    build(py, doc, overrides)
}
