//! `kiri.render`: the render loop of `kiri render`, with the GIL released while it runs.
//! Between passes it takes the GIL back for a moment to report progress and to check for
//! Ctrl-C; a pending KeyboardInterrupt (or an exception raised by the progress callback) stops
//! the render at that pass boundary and is raised once every worker has finished.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use kiri::film::Film;
use kiri::integrator::{Progress, RenderControl, render_with};
use numpy::IntoPyArray;
use numpy::ndarray::Array3;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{chain, kiri_error};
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
#[pyo3(signature = (scene, progress = None, info = false, **overrides_kw))]
pub fn render<'py>(
    py: Python<'py>,
    scene: &Scene,
    progress: Option<Py<PyAny>>,
    info: bool,
    overrides_kw: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let o = overrides(overrides_kw, true)?;
    let settings = scene.settings_with(&o)?;
    let first_pass = o.passes.as_ref().map_or(0, |p| p.start);
    let loaded = scene.loaded.clone();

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
            first_pass,
            interrupt: Some(&interrupt),
            progress: Some(&report),
            ..Default::default()
        };
        render_with(&loaded.scene, &settings, control)
    });
    if let Some(e) = failure.into_inner().expect("no panic holds it") {
        return Err(e);
    }
    let result = result.map_err(|e| kiri_error("RenderError", chain(&e)))?;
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
    Ok((img, details).into_pyobject(py)?.into_any())
}
