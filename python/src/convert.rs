//! Python values into the scene format's TOML values, so that a dict goes through exactly the
//! serde structs a scene file goes through; and numpy density arrays into voxel grids.

use std::sync::Arc;

use kiri::density::VoxelGrid;
use kiri::scene_file::{DensitySection, SceneFile};
use numpy::{PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::errors::{scene_error, volume_error};

/// `value` as a TOML value; `at` names it in errors (`medium[0].density.value`).
pub fn to_toml(value: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    // bool before int: Python's bool is an int.
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if value.is_instance_of::<PyInt>() {
        let i: i64 = value
            .extract()
            .map_err(|_| scene_error(format!("{at}: integer {value} does not fit 64 bits")))?;
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(f) = value.cast::<PyFloat>() {
        return Ok(toml::Value::Float(f.value()));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                scene_error(format!(
                    "{at}: keys must be strings, got {}",
                    k.repr().map_or_else(|_| "?".into(), |r| r.to_string())
                ))
            })?;
            let inner = if at.is_empty() { key.clone() } else { format!("{at}.{key}") };
            table.insert(key, to_toml(&v, &inner)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, v) in value.try_iter()?.enumerate() {
            items.push(to_toml(&v?, &format!("{at}[{i}]"))?);
        }
        return Ok(toml::Value::Array(items));
    }
    // numpy scalars and small arrays (a box corner as np.array([...])), paths: through the
    // protocols they implement.
    if value.hasattr("tolist")? {
        return to_toml(&value.call_method0("tolist")?, at);
    }
    if value.hasattr("__fspath__")? {
        let s: String = value.call_method0("__fspath__")?.extract()?;
        return Ok(toml::Value::String(s));
    }
    if value.hasattr("__index__")? {
        return to_toml(&value.call_method0("__index__")?, at);
    }
    if value.hasattr("__float__")? {
        return to_toml(&value.call_method0("__float__")?, at);
    }
    Err(PyTypeError::new_err(format!(
        "{at}: a scene value must be a bool, number, string, list or dict, got {}",
        value.get_type().name()?
    )))
}

/// The voxels of a density array. The array's axes are (z, y, x), as Mitsuba 3's `VolumeGrid`
/// takes them: `a[k, j, i]` is voxel (x = i, y = j, z = k), and a C-ordered array's bytes are a
/// `.vol` file's (x fastest). Any memory order and stride is read in that logical order.
pub fn voxel_grid(array: &Bound<'_, PyAny>, at: &str) -> PyResult<VoxelGrid> {
    let py = array.py();
    let np = py.import("numpy")?;
    if !array.is_instance(&np.getattr("ndarray")?)? {
        return Err(PyTypeError::new_err(format!(
            "{at}: density data must be a numpy array, got {}",
            array.get_type().name()?
        )));
    }
    let ndim: usize = array.getattr("ndim")?.extract()?;
    if ndim != 3 {
        let shape = array.getattr("shape")?.repr()?.to_string();
        return Err(volume_error(format!(
            "{at}: density data must be a 3D array of shape (nz, ny, nx), got shape {shape}"
        )));
    }
    let dtype = array.getattr("dtype")?.str()?.to_string();
    let as_f32 = match dtype.as_str() {
        "float32" => array.clone(),
        // Every f64 is checked below after rounding; a value beyond f32's range becomes inf
        // and is refused by name.
        "float64" | "float16" => array.call_method1("astype", ("float32",))?,
        other => {
            return Err(volume_error(format!(
                "{at}: density data must be float32 or float64, got dtype {other}"
            )));
        }
    };
    let view: PyReadonlyArray3<f32> = as_f32.extract()?;
    let [nz, ny, nx] = [view.shape()[0], view.shape()[1], view.shape()[2]];
    let data: Vec<f32> = view.as_array().iter().copied().collect();
    VoxelGrid::new([nx, ny, nz], data)
        .map_err(|e| volume_error(format!("{at}: {e} (the array's index is [z, y, x])")))
}

/// A dict of the scene format, its in-memory density arrays taken out: the `data` of every
/// `density = {type = "array", data = ...}`, in the order the media appear.
pub struct SceneValue {
    /// The scene without the arrays.
    pub value: toml::Value,
    /// Each array medium's voxels, by the medium's index.
    pub arrays: Vec<(usize, VoxelGrid)>,
}

/// Converts a whole scene dict, taking its density arrays out (without touching the caller's
/// dict).
pub fn scene_value(d: &Bound<'_, PyDict>) -> PyResult<SceneValue> {
    let py = d.py();
    let d = d.copy()?;
    let mut arrays = Vec::new();
    if let Some(media) = d.get_item("medium")? {
        let (list, single) = if media.is_instance_of::<PyDict>() {
            (vec![media.clone()], true)
        } else if media.is_instance_of::<PyList>() || media.is_instance_of::<PyTuple>() {
            (media.try_iter()?.collect::<PyResult<Vec<_>>>()?, false)
        } else {
            (Vec::new(), true)
        };
        let mut copies = Vec::new();
        for (i, m) in list.iter().enumerate() {
            let at = if single { "medium".to_owned() } else { format!("medium[{i}]") };
            let Ok(m) = m.cast::<PyDict>() else {
                copies.push(m.clone());
                continue;
            };
            let m = m.copy()?;
            if let Some(density) = m.get_item("density")?
                && let Ok(density) = density.cast::<PyDict>()
            {
                let density = density.copy()?;
                let is_array = density
                    .get_item("type")?
                    .is_some_and(|t| t.extract::<String>().is_ok_and(|t| t == "array"));
                if let Some(data) = density.get_item("data")? {
                    if !is_array {
                        return Err(scene_error(format!(
                            "{at}.density.data: only a density of type \"array\" takes in-memory data"
                        )));
                    }
                    arrays.push((i, voxel_grid(&data, &format!("{at}.density.data"))?));
                    density.del_item("data")?;
                } else if is_array {
                    return Err(volume_error(format!(
                        "{at}.density: type \"array\" needs its voxels as a numpy array under \"data\""
                    )));
                }
                m.set_item("density", density)?;
            }
            copies.push(m.into_any());
        }
        if single && copies.len() == 1 {
            d.set_item("medium", &copies[0])?;
        } else if !single {
            d.set_item("medium", PyList::new(py, copies)?)?;
        }
    }
    Ok(SceneValue { value: to_toml(d.as_any(), "")?, arrays })
}

/// Parses a converted dict through the scene format's structs; `name` is how errors call it.
pub fn parse_scene(value: toml::Value, name: &str) -> PyResult<SceneFile> {
    use serde::Deserialize as _;
    SceneFile::deserialize(value).map_err(|e| scene_error(format!("{name}: {e}")))
}

/// Hands the arrays taken out by [`scene_value`] to their media.
pub fn attach_arrays(file: &mut SceneFile, arrays: Vec<(usize, VoxelGrid)>) {
    let mut media: Vec<_> = file.medium.iter_mut().collect();
    for (i, grid) in arrays {
        if let Some(m) = media.get_mut(i) {
            m.density = DensitySection::Array { grid: Some(Arc::new(grid)) };
        }
    }
}
