//! A render's or a sampler's counters as a Python dict, under the names `kiri render` prints.

use kiri::film::BadSamples;
use kiri::tracking::TrackStats;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The tracking counters, totals over `paths` paths (or flights).
pub fn track_stats<'py>(py: Python<'py>, s: &TrackStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("flights", s.flights)?;
    d.set_item("transmittance_calls", s.transmittance_calls)?;
    d.set_item("lookups", s.lookups)?;
    d.set_item("tentative_collisions", s.tentative_collisions)?;
    d.set_item("null_collisions", s.null_collisions)?;
    d.set_item("real_collisions", s.real_collisions)?;
    d.set_item("shadow_points", s.shadow_points)?;
    d.set_item("segments", s.segments)?;
    d.set_item("surface_hits", s.surface_hits)?;
    d.set_item("pass_throughs", s.pass_throughs)?;
    d.set_item("majorant_violations", s.majorant_violations)?;
    Ok(d)
}

/// Dropped samples by kind.
pub fn bad_samples<'py>(py: Python<'py>, b: &BadSamples) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("nan", b.nan)?;
    d.set_item("infinite", b.infinite)?;
    d.set_item("out_of_range", b.out_of_range)?;
    d.set_item("total", b.total())?;
    Ok(d)
}
