//! The scene format's world keys: `[[shape]]`, `[[material]]`, and the list forms `[[medium]]`
//! and `[[light]]` beside the single tables `[medium]` and `[light]` that scenes without
//! surfaces write. Serde structs and their parsing only; building is [`super::build`]'s.

use std::path::PathBuf;

use serde::{Deserialize, Deserializer};

use crate::material::Material;

use super::format::{LightSection, MediumSection, RotateSection, ScalarOrRgb};

/// `[medium]` (one medium, named "medium") or `[[medium]]` (any number, each named).
#[derive(Clone, Debug, Default)]
pub struct Media {
    /// The media, in file order.
    pub list: Vec<MediumSection>,
    /// Whether the file wrote the single table `[medium]`.
    pub single: bool,
}

impl std::ops::Deref for Media {
    type Target = Vec<MediumSection>;
    fn deref(&self) -> &Self::Target {
        &self.list
    }
}

impl std::ops::DerefMut for Media {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.list
    }
}

impl<'de> Deserialize<'de> for Media {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (list, single) = one_or_many(d)?;
        Ok(Media { list, single })
    }
}

/// `[light]` (the environment) or `[[light]]` (any number: at most one environment, plus point,
/// spot and directional lights).
#[derive(Clone, Debug, Default)]
pub struct LightList {
    /// The lights, in file order.
    pub list: Vec<LightSection>,
}

impl<'de> Deserialize<'de> for LightList {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(LightList { list: one_or_many(d)?.0 })
    }
}

/// A table or an array of tables of `T`, and whether it was the table.
fn one_or_many<'de, D: Deserializer<'de>, T: for<'a> Deserialize<'a>>(
    d: D,
) -> Result<(Vec<T>, bool), D::Error> {
    use serde::de::Error;
    match toml::Value::deserialize(d)? {
        toml::Value::Array(items) => {
            let list = items
                .into_iter()
                .enumerate()
                .map(|(i, v)| {
                    T::deserialize(v)
                        .map_err(|e| D::Error::custom(format!("entry {}: {}", i + 1, e.message())))
                })
                .collect::<Result<_, _>>()?;
            Ok((list, false))
        }
        v @ toml::Value::Table(_) => {
            Ok((vec![T::deserialize(v).map_err(|e| D::Error::custom(e.message()))?], true))
        }
        other => Err(D::Error::custom(format!(
            "expected a table or an array of tables, got a {}",
            other.type_str()
        ))),
    }
}

/// `[[material]]`: a named material; its `type` and parameters are the BSDF's
/// (`crate::material::Bsdf`), plus `two_sided`.
#[derive(Clone, Debug)]
pub struct MaterialSection {
    /// The name shapes refer to it by.
    pub name: String,
    /// The material.
    pub material: Material,
}

impl<'de> Deserialize<'de> for MaterialSection {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut table = toml::Table::deserialize(d)?;
        let name = match table.remove("name") {
            Some(toml::Value::String(s)) => s,
            Some(_) => return Err(D::Error::custom("`name` must be a string")),
            None => return Err(D::Error::custom("missing `name`")),
        };
        // One number stands for grey in every RGB parameter.
        for key in ["reflectance", "k"] {
            splat_rgb(&mut table, key);
        }
        if table.get("type").and_then(|t| t.as_str()) == Some("roughconductor") {
            splat_rgb(&mut table, "eta");
        }
        let material = Material::deserialize(toml::Value::Table(table))
            .map_err(|e| D::Error::custom(format!("material '{name}': {}", e.message())))?;
        Ok(MaterialSection { name, material })
    }
}

fn splat_rgb(table: &mut toml::Table, key: &str) {
    if let Some(v) = table.get(key)
        && let Some(x) = v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
    {
        table.insert(key.into(), toml::Value::Array(vec![toml::Value::Float(x); 3]));
    }
}

/// `[[shape]]`: a geometry chosen by `type`, and what it is to light and media.
#[derive(Clone, Debug)]
pub struct ShapeSection {
    /// What the shape is.
    pub geometry: GeometrySection,
    /// `[[material]]` name; none: an index-matched boundary between its media (no surface).
    pub material: Option<String>,
    /// The medium inside (a `[[medium]]` name); none: vacuum.
    pub interior: Option<String>,
    /// The medium outside; none: vacuum.
    pub exterior: Option<String>,
    /// Emitted radiance (a diffuse area light), one number or [r, g, b].
    pub emission: Option<ScalarOrRgb>,
    /// Whether the back side emits too.
    pub two_sided_emission: bool,
    /// Placement: object → world.
    pub transform: Option<ShapeTransform>,
}

impl<'de> Deserialize<'de> for ShapeSection {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut table = toml::Table::deserialize(d)?;
        fn take<T: for<'a> Deserialize<'a>, E: Error>(
            t: &mut toml::Table,
            key: &str,
        ) -> Result<Option<T>, E> {
            t.remove(key)
                .map(|v| T::deserialize(v).map_err(|e| E::custom(format!("`{key}`: {}", e.message()))))
                .transpose()
        }
        let material = take(&mut table, "material")?;
        let interior = take(&mut table, "interior")?;
        let exterior = take(&mut table, "exterior")?;
        let emission = take(&mut table, "emission")?;
        let two_sided_emission = take(&mut table, "two_sided_emission")?.unwrap_or(false);
        let transform = take(&mut table, "transform")?;
        let geometry = GeometrySection::deserialize(toml::Value::Table(table.clone()))
            .map_err(|e| D::Error::custom(e.message()))?;
        // Serde drops extra keys of a variant without fields (`type = "disk"` with `radius`):
        // every key must be one the geometry writes back.
        let written = toml::Table::try_from(&geometry).map_err(D::Error::custom)?;
        if let Some(key) = table.keys().find(|k| !written.contains_key(*k) && !geometry.default_key(k)) {
            let kind = table.get("type").and_then(|t| t.as_str()).unwrap_or("?");
            return Err(D::Error::custom(format!("unknown key `{key}` for a shape of type \"{kind}\"")));
        }
        Ok(ShapeSection { geometry, material, interior, exterior, emission, two_sided_emission, transform })
    }
}

/// The shape's geometry, by `type`.
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum GeometrySection {
    /// A sphere of `radius` about `center` (then `transform`).
    Sphere {
        /// Centre.
        #[serde(default)]
        center: [f32; 3],
        /// Radius > 0.
        #[serde(default = "one")]
        radius: f32,
    },
    /// The square [−1, 1]² in z = 0 facing +z (placed by `transform`).
    Rectangle,
    /// The unit disk in z = 0 facing +z (placed by `transform`).
    Disk,
    /// A box from `min` to `max` (default [−1, 1]³), normals outward (then `transform`).
    #[serde(rename = "box")]
    Cuboid {
        /// Lower corner.
        #[serde(default = "minus_one")]
        min: [f32; 3],
        /// Upper corner.
        #[serde(default = "plus_one")]
        max: [f32; 3],
    },
    /// A triangle mesh from an OBJ or PLY file (relative to the scene file); several shapes
    /// naming one file share its triangles (instancing).
    Mesh {
        /// The file.
        path: PathBuf,
    },
}

impl GeometrySection {
    /// Whether `key` is one of the variant's keys (written back or not).
    fn default_key(&self, key: &str) -> bool {
        matches!(
            (self, key),
            (_, "type")
                | (GeometrySection::Sphere { .. }, "center" | "radius")
                | (GeometrySection::Cuboid { .. }, "min" | "max")
        )
    }
}

fn one() -> f32 {
    1.0
}
fn minus_one() -> [f32; 3] {
    [-1.0; 3]
}
fn plus_one() -> [f32; 3] {
    [1.0; 3]
}

/// `transform = { ... }` of a shape: world = translate · rotate · scale · object, or a 4×4
/// `matrix` (row-major, the last row 0 0 0 1) instead.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeTransform {
    /// Translation.
    #[serde(default)]
    pub translate: Option<[f32; 3]>,
    /// Rotation(s) about axes through the origin, applied in the order given.
    #[serde(default)]
    pub rotate: Option<Rotations>,
    /// Scale: one number or [x, y, z].
    #[serde(default)]
    pub scale: Option<ScalarOrRgb>,
    /// A whole affine map, row-major (16 numbers); excludes the other keys.
    #[serde(default)]
    pub matrix: Option<Vec<f32>>,
}

/// One rotation or a list of them.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged, expecting = "a rotation { axis = [x, y, z], degrees = d } or a list of them")]
pub enum Rotations {
    /// One.
    One(RotateSection),
    /// Several, applied first to last.
    Many(Vec<RotateSection>),
}
