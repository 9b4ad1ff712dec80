//! `kiri.sample_free_paths` and `kiri.transmittance`: the trackers alone, on one medium given
//! as a `[medium]` table of the scene format, for studying free-path distributions and
//! transmittance estimators from Python.

use std::path::PathBuf;
use std::sync::Arc;

use kiri::geometry::{Ray, Vec3};
use kiri::sampler::Sampler;
use kiri::scene_file::{DensitySection, MediumSection};
use kiri::tracking::{FlightStart, Medium, TrackStats};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use serde::Deserialize as _;

use crate::convert::scene_value;
use crate::errors::{from_key_error, scene_error};
use crate::stats::track_stats;

/// Builds the flights' medium of one `[medium]` table (a numpy density included).
fn medium(py: Python<'_>, table: &Bound<'_, PyDict>, base_dir: Option<PathBuf>) -> PyResult<Medium> {
    let wrapper = PyDict::new(py);
    wrapper.set_item("medium", table)?;
    let value = scene_value(&wrapper)?;
    let toml::Value::Table(mut t) = value.value else { unreachable!("a dict converts to a table") };
    let section = t.remove("medium").expect("set above");
    let mut section =
        MediumSection::deserialize(section).map_err(|e| scene_error(format!("the medium dict: {e}")))?;
    if let Some((_, grid)) = value.arrays.into_iter().next() {
        section.density = DensitySection::Array { grid: Some(Arc::new(grid)) };
    }
    let dir = base_dir.unwrap_or_else(|| PathBuf::from("."));
    py.detach(|| section.build_flights(&dir)).map_err(|e| from_key_error("the medium dict", &e))
}

fn start(s0: f32, uncorrelated: bool) -> PyResult<FlightStart> {
    if !(s0.is_finite() && s0 >= 0.0) {
        return Err(scene_error(format!("s0 must be finite and >= 0, got {s0}")));
    }
    Ok(if uncorrelated { FlightStart::Uncorrelated { s0 } } else { FlightStart::Scattered { s0 } })
}

fn direction(d: [f32; 3], at: &str) -> PyResult<Vec3> {
    let v = Vec3::from(d);
    if !(v.is_finite() && v.length_squared() > 0.0) {
        return Err(scene_error(format!("{at} must be finite and non-zero, got {d:?}")));
    }
    Ok(v)
}

/// `n` free paths from `origin` along `direction`: distances (inf for an escape) and the
/// tracking counters. Flight `i` draws from stream `(seed, i)`, so the result is the same at
/// any thread count and equals `kiri sample-free-paths` with the same medium and seed.
#[pyfunction]
#[pyo3(signature = (medium_table, n = 100_000, origin = [0.5, 0.5, 0.5], direction_ = [0.0, 0.0, 1.0], s0 = 0.0, uncorrelated = false, seed = 1, base_dir = None))]
#[allow(clippy::too_many_arguments)]
pub fn sample_free_paths<'py>(
    py: Python<'py>,
    medium_table: &Bound<'py, PyDict>,
    n: u64,
    origin: [f32; 3],
    direction_: [f32; 3],
    s0: f32,
    uncorrelated: bool,
    seed: u64,
    base_dir: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    if n == 0 || n > 1_000_000_000 {
        return Err(scene_error(format!("n must be between 1 and 10^9, got {n}")));
    }
    let start = start(s0, uncorrelated)?;
    let ray = Ray::new(Vec3::from(origin), direction(direction_, "direction")?);
    let medium = medium(py, medium_table, base_dir)?;
    let (distances, stats) = py.detach(|| medium.sample_free_paths(&ray, start, n, seed));
    Ok((distances.into_pyarray(py).into_any(), track_stats(py, &stats)?))
}

/// Ratio-tracked transmittance along rays `(origins[i], directions[i])` up to `t_max[i]`: the
/// mean of `estimates` independent estimates per ray, and the counters. Estimate `j` of ray
/// `i` draws from stream `(seed, i, j)`.
#[pyfunction]
#[pyo3(signature = (medium_table, origins, directions, t_max, s0 = 0.0, uncorrelated = false, estimates = 1, seed = 1, base_dir = None))]
#[allow(clippy::too_many_arguments)]
pub fn transmittance<'py>(
    py: Python<'py>,
    medium_table: &Bound<'py, PyDict>,
    origins: PyReadonlyArray2<'py, f32>,
    directions: PyReadonlyArray2<'py, f32>,
    t_max: PyReadonlyArray1<'py, f32>,
    s0: f32,
    uncorrelated: bool,
    estimates: u32,
    seed: u64,
    base_dir: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let n = origins.shape()[0];
    if origins.shape()[1] != 3 || directions.shape() != origins.shape() || t_max.shape() != [n] {
        return Err(scene_error(format!(
            "origins and directions must both be (N, 3) and t_max (N,), got {:?}, {:?} and {:?}",
            origins.shape(),
            directions.shape(),
            t_max.shape()
        )));
    }
    if estimates == 0 {
        return Err(scene_error("estimates must be at least 1".into()));
    }
    let start = start(s0, uncorrelated)?;
    let (o, d, t) = (origins.as_array(), directions.as_array(), t_max.as_array());
    let mut rays = Vec::with_capacity(n);
    for i in 0..n {
        let origin = Vec3::new(o[[i, 0]], o[[i, 1]], o[[i, 2]]);
        if !origin.is_finite() {
            return Err(scene_error(format!("origins[{i}] is not finite: {origin}")));
        }
        let dir = direction([d[[i, 0]], d[[i, 1]], d[[i, 2]]], &format!("directions[{i}]"))?;
        if t[i].is_nan() || t[i] < 0.0 {
            return Err(scene_error(format!("t_max[{i}] must be >= 0, got {}", t[i])));
        }
        rays.push((Ray::new(origin, dir), t[i]));
    }
    let medium = medium(py, medium_table, base_dir)?;
    let (values, stats) = py.detach(|| {
        let per_ray: Vec<(f32, TrackStats)> = rays
            .par_iter()
            .enumerate()
            .map(|(i, (ray, t_max))| {
                let mut stats = TrackStats::default();
                let mut sum = 0.0f64;
                for j in 0..estimates {
                    let mut sampler = Sampler::new(seed, i as u64, j as u64);
                    sum += medium.transmittance(ray, *t_max, start, &mut sampler, &mut stats) as f64;
                }
                ((sum / estimates as f64) as f32, stats)
            })
            .collect();
        let mut total = TrackStats::default();
        let values: Vec<f32> = per_ray
            .into_iter()
            .map(|(v, s)| {
                total += s;
                v
            })
            .collect();
        (values, total)
    });
    Ok((values.into_pyarray(py).into_any(), track_stats(py, &stats)?))
}
