//! The compiled half of the `kiri` Python package (`kiri._kiri`): scenes from files or dicts
//! through the renderer's own scene format, renders into numpy arrays with the GIL released,
//! free-path samples and transmittance estimates. `kiri/__init__.py` wraps it with progress
//! bars and docstrings users see; this crate only converts and delegates, so the library stays
//! the one place that knows the physics.

mod convert;
mod errors;
mod paths;
mod render;
mod scene;
mod stats;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _kiri(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scene::Scene>()?;
    m.add_class::<render::Renderer>()?;
    m.add_function(wrap_pyfunction!(scene::load_file, m)?)?;
    m.add_function(wrap_pyfunction!(scene::load_dict, m)?)?;
    m.add_function(wrap_pyfunction!(scene::default_scene, m)?)?;
    m.add_function(wrap_pyfunction!(render::render, m)?)?;
    m.add_function(wrap_pyfunction!(render::merge, m)?)?;
    m.add_function(wrap_pyfunction!(paths::sample_free_paths, m)?)?;
    m.add_function(wrap_pyfunction!(paths::transmittance, m)?)?;
    m.add_function(wrap_pyfunction!(closed_sets, m)?)?;
    Ok(())
}

/// Every closed set of names (majorant structures, integrators, lookups, first-flight
/// conventions, frameworks) and its members' names, as scene files and the CLI spell them.
#[pyfunction]
fn closed_sets() -> std::collections::BTreeMap<&'static str, Vec<&'static str>> {
    use kiri::closed_set::ClosedSet;
    fn names<T: ClosedSet>() -> Vec<&'static str> {
        T::VARIANTS.iter().map(|v| v.name()).collect()
    }
    [
        ("majorant", names::<kiri::majorant::MajorantKind>()),
        ("integrator", names::<kiri::integrator::IntegratorKind>()),
        ("lookup", names::<kiri::density::Lookup>()),
        ("first_flight", names::<kiri::free_path::FirstFlight>()),
        ("framework", names::<kiri::free_path::Framework>()),
    ]
    .into_iter()
    .collect()
}
