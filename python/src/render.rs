//! `kiri.render`: the render loop of `kiri render`, with the GIL released while it runs.
//! Between passes it takes the GIL back for a moment to report progress and to check for
//! Ctrl-C; a pending KeyboardInterrupt (or an exception raised by the progress callback) stops
//! the render at that pass boundary and is raised once every worker has finished.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use kiri::film::Film;
use kiri::film::merge::{MergeError, merge_files, ranges};
use kiri::integrator::identity::provenance;
use kiri::integrator::{Checkpointing, Progress, RenderControl, RenderError, render_with};
use numpy::IntoPyArray;
use numpy::ndarray::Array3;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{chain, kiri_error, scene_error};
use crate::scene::{Scene, overrides};
use crate::stats::{bad_samples, track_stats};

/// The film's per-pixel means as a float32 (height, width, 3) array, row 0 at the top (the
/// PNG's orientation).
pub fn image<'py>(py: Python<'py>, film: &Film) -> Bound<'py, PyAny> {
    let data: Vec<f32> = film.means().iter().flat_map(|c| [c.x, c.y, c.z]).collect();
    to_array(py, film, data)
}

/// The variance of each pixel's mean (the squared standard error), shaped as [`image`].
pub fn variance<'py>(py: Python<'py>, film: &Film) -> Bound<'py, PyAny> {
    let data: Vec<f32> = film
        .pixels
        .iter()
        .flat_map(|p| p.variance_of_mean().map(|v| v.min(f32::MAX as f64) as f32))
        .collect();
    to_array(py, film, data)
}

fn to_array<'py>(py: Python<'py>, film: &Film, data: Vec<f32>) -> Bound<'py, PyAny> {
    let shape = (film.height as usize, film.width as usize, 3);
    Array3::from_shape_vec(shape, data).expect("one RGB triple per pixel").into_pyarray(py).into_any()
}

fn progress_dict<'py>(py: Python<'py>, p: &Progress) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("fraction", p.fraction())?;
    d.set_item("spp", p.spp)?;
    d.set_item("first_pass", p.first_pass)?;
    d.set_item("next_pass", p.next_pass)?;
    d.set_item("end_pass", p.end_pass)?;
    d.set_item("paths", p.paths)?;
    d.set_item("paths_per_second", p.paths_per_second())?;
    d.set_item("elapsed", p.elapsed.as_secs_f64())?;
    Ok(d)
}

/// Renders `scene`; see `kiri.render` in `kiri/__init__.py` for the arguments.
#[pyfunction]
#[pyo3(signature = (scene, progress = None, info = false, checkpoint = None, checkpoint_interval = 60.0, resume = None, partial = None, **overrides_kw))]
#[allow(clippy::too_many_arguments)]
pub fn render<'py>(
    py: Python<'py>,
    scene: &Scene,
    progress: Option<Py<PyAny>>,
    info: bool,
    checkpoint: Option<PathBuf>,
    checkpoint_interval: f64,
    resume: Option<&Bound<'py, PyAny>>,
    partial: Option<PathBuf>,
    overrides_kw: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let o = overrides(overrides_kw, true)?;
    let settings = scene.settings_with(&o)?;
    let first_pass = o.passes.as_ref().map_or(0, |p| p.start);
    let loaded = scene.loaded.clone();
    let resume = Resume::parse(resume, checkpoint.is_some())?;
    if !(checkpoint_interval.is_finite() && checkpoint_interval >= 0.0) {
        return Err(scene_error(format!(
            "checkpoint_interval must be a non-negative number of seconds, got {checkpoint_interval}"
        )));
    }
    // What the film files say they were rendered from; computing it digests the scene's bulk
    // data, so only when a file is written.
    let provenance = (checkpoint.is_some() || partial.is_some())
        .then(|| py.detach(|| provenance(&loaded.scene, &settings, loaded.exposure)));
    let resumed = match (&checkpoint, &provenance) {
        (Some(path), Some(p)) if resume.applies(path)? => {
            Some(py.detach(|| p.resume_from(path, first_pass)).map_err(film_error)?)
        }
        _ => None,
    };
    let checkpointing = match (&checkpoint, &provenance) {
        (Some(path), Some(p)) => Some(Checkpointing {
            path: path.clone(),
            interval: Duration::from_secs_f64(checkpoint_interval),
            provenance: p.clone(),
        }),
        _ => None,
    };

    let interrupt = AtomicBool::new(false);
    let failure: Mutex<Option<PyErr>> = Mutex::new(None);
    let report = |p: &Progress| {
        Python::attach(|py| {
            let outcome = py.check_signals().and_then(|()| match &progress {
                Some(callback) => callback.call1(py, (progress_dict(py, p)?,)).map(drop),
                None => Ok(()),
            });
            if let Err(e) = outcome {
                failure.lock().expect("no panic holds it").get_or_insert(e);
                interrupt.store(true, Ordering::SeqCst);
            }
        })
    };
    let result = py.detach(|| {
        let control = RenderControl {
            resume: resumed,
            first_pass,
            interrupt: Some(&interrupt),
            progress: Some(&report),
            checkpoint: checkpointing,
        };
        render_with(&loaded.scene, &settings, control)
    });
    if let Some(e) = failure.into_inner().expect("no panic holds it") {
        return Err(e);
    }
    let result = result.map_err(|e| match e {
        RenderError::Checkpoint(e) => kiri_error("FilmError", chain(&e)),
        e => kiri_error("RenderError", chain(&e)),
    })?;
    if let (Some(path), Some(p)) = (&partial, &provenance) {
        py.detach(|| p.save_atomically(&result.film, path))
            .map_err(|e| kiri_error("FilmError", chain(&e)))?;
    }
    let img = image(py, &result.film);
    if !info {
        return Ok(img);
    }
    let details = PyDict::new(py);
    details.set_item("variance", variance(py, &result.film))?;
    details.set_item("spp", result.spp)?;
    details.set_item("passes", (result.film.passes.start, result.film.passes.end))?;
    details.set_item("wall_seconds", result.wall.as_secs_f64())?;
    let counters = track_stats(py, &result.stats)?;
    counters.set_item("paths", result.paths)?;
    counters.set_item("paths_per_second", result.paths_per_second())?;
    counters.set_item("bad_samples", bad_samples(py, &result.film.bad)?)?;
    details.set_item("counters", counters)?;
    details.set_item("summary", result.summary())?;
    details.set_item("resumed_passes", result.resumed_passes)?;
    details.set_item("checkpoints", result.checkpoints.writes)?;
    Ok((img, details).into_pyobject(py)?.into_any())
}

/// Whether a render continues its checkpoint: never, always (the file must exist), or when
/// the file exists (a rerun of a job that may not have saved one yet).
#[derive(Clone, Copy, PartialEq)]
enum Resume {
    No,
    Always,
    IfExists,
}

impl Resume {
    fn parse(value: Option<&Bound<'_, PyAny>>, has_checkpoint: bool) -> PyResult<Resume> {
        let resume = match value {
            None => Resume::No,
            Some(v) => match (v.extract::<bool>(), v.extract::<String>()) {
                (Ok(false), _) => Resume::No,
                (Ok(true), _) => Resume::Always,
                (_, Ok(s)) if s == "if-exists" => Resume::IfExists,
                _ => {
                    return Err(scene_error(format!("resume must be False, True or \"if-exists\", got {v}")));
                }
            },
        };
        if resume != Resume::No && !has_checkpoint {
            return Err(scene_error("resume needs the checkpoint file: pass checkpoint=PATH".into()));
        }
        Ok(resume)
    }

    /// Whether to read the checkpoint at `path`: only a missing file starts afresh under
    /// `"if-exists"`; anything there is read, and refused if it is not this render's.
    fn applies(self, path: &Path) -> PyResult<bool> {
        match self {
            Resume::No => Ok(false),
            Resume::Always => Ok(true),
            Resume::IfExists => match std::fs::symlink_metadata(path) {
                Ok(_) => Ok(true),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
                Err(e) => Err(kiri_error(
                    "FilmError",
                    format!("cannot look for the checkpoint {}: {e}", path.display()),
                )),
            },
        }
    }
}

/// A film file that cannot be read, or is not this render's.
fn film_error(e: MergeError) -> PyErr {
    match e {
        MergeError::Read(e) => kiri_error("FilmError", chain(&e)),
        e => kiri_error("RenderError", chain(&e)),
    }
}

/// Merges partial renders (film files of one scene's pass ranges) into one image.
#[pyfunction]
#[pyo3(signature = (parts, allow_gaps = false, partial = None))]
pub fn merge<'py>(
    py: Python<'py>,
    parts: Vec<PathBuf>,
    allow_gaps: bool,
    partial: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let merged = py.detach(|| merge_files(&parts, allow_gaps)).map_err(|e| match e {
        MergeError::Read(e) => kiri_error("FilmError", chain(&e)),
        e => kiri_error("RenderError", chain(&e)),
    })?;
    if let Some(path) = &partial {
        if merged.gaps.iter().any(|g| g.start > 0) {
            return Err(kiri_error(
                "RenderError",
                format!(
                    "a partial film needs parts covering one unbroken range; passes {} are missing",
                    ranges(&merged.gaps)
                ),
            ));
        }
        py.detach(|| merged.file.save_atomically(path)).map_err(|e| kiri_error("FilmError", chain(&e)))?;
    }
    let film = &merged.file.film;
    let details = PyDict::new(py);
    details.set_item("variance", variance(py, film))?;
    details.set_item("spp", merged.spp)?;
    details.set_item("passes", (film.passes.start, film.passes.end))?;
    details.set_item("gaps", merged.gaps.iter().map(|g| (g.start, g.end)).collect::<Vec<_>>())?;
    details.set_item("parts", merged.parts)?;
    details.set_item("bad_samples", bad_samples(py, &film.bad)?)?;
    Ok((image(py, film), details))
}

/// Lets a [`kiri::Renderer`] hold the built scene shared with the Python `Scene` object.
struct SharedScene(std::sync::Arc<kiri::scene_file::LoadedScene>);

impl std::borrow::Borrow<kiri::Scene> for SharedScene {
    fn borrow(&self) -> &kiri::Scene {
        &self.0.scene
    }
}

/// A render advanced a few passes at a time from Python (a notebook showing the image as it
/// converges): it shares the scene, so it outlives the call that made it.
#[pyclass(module = "kiri")]
pub struct Renderer {
    inner: kiri::Renderer<SharedScene>,
    settings: kiri::RenderSettings,
    exposure: f32,
    pool: Option<rayon::ThreadPool>,
}

#[pymethods]
impl Renderer {
    /// An empty render of `scene` with its settings and the render-time overrides (`seed`,
    /// `threads`, `integrator`; `passes=(a, b)` starts at pass `a`).
    #[new]
    #[pyo3(signature = (scene, **overrides_kw))]
    fn new(scene: &Scene, overrides_kw: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let o = overrides(overrides_kw, true)?;
        let settings = scene.settings_with(&o)?;
        let pool = match settings.threads {
            0 => None,
            n => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| kiri_error("RenderError", chain(&e)))?,
            ),
        };
        let first_pass = o.passes.as_ref().map_or(0, |p| p.start);
        let inner = kiri::Renderer::starting_at(SharedScene(scene.loaded.clone()), &settings, first_pass);
        Ok(Self { inner, settings, exposure: scene.loaded.exposure, pool })
    }

    /// Renders `passes` more samples per pixel, with the GIL released; Ctrl-C stops after the
    /// pass in progress and raises KeyboardInterrupt (the passes done are kept).
    #[pyo3(signature = (passes = 1))]
    fn advance(&mut self, py: Python<'_>, passes: u32) -> PyResult<()> {
        for _ in 0..passes {
            let (inner, pool) = (&mut self.inner, &self.pool);
            py.detach(|| match pool {
                Some(pool) => pool.install(|| inner.pass()),
                None => inner.pass(),
            });
            py.check_signals()?;
        }
        Ok(())
    }

    /// Samples per pixel so far.
    #[getter]
    fn spp(&self) -> u32 {
        self.inner.spp()
    }

    /// The image so far: float32 (height, width, 3).
    fn image<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        image(py, self.inner.film())
    }

    /// The variance of each pixel's mean so far, shaped as the image.
    fn variance<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        variance(py, self.inner.film())
    }

    /// The tracking counters of the passes so far.
    fn counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = track_stats(py, self.inner.stats())?;
        c.set_item("paths", self.inner.paths())?;
        c.set_item("bad_samples", bad_samples(py, &self.inner.film().bad)?)?;
        Ok(c)
    }

    /// Saves the film (exact sums, pass range, scene identity) as a film file, for
    /// `kiri.merge` or for `kiri.render(..., checkpoint=path, resume=True)` to continue.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let (inner, settings, exposure) = (&self.inner, &self.settings, self.exposure);
        py.detach(|| provenance(inner.scene(), settings, exposure).save_atomically(inner.film(), &path))
            .map(drop)
            .map_err(|e| kiri_error("FilmError", chain(&e)))
    }
}
