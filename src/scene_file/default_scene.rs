//! The built-in default scene: the seed paper's E = 10, K = 10 octave-noise medium in a box,
//! lit by the bundled light probe. `kiri render` with no scene file renders it at preview
//! settings; `scenes/seed.toml` is the same scene at full quality.

use std::path::Path;

use crate::image_io::{FileFormat, RgbImage};
use crate::light::{EnvMapping, Envmap, EnvmapError};

use super::SceneFile;

/// The bundled probe: sunset.exr, 1024×512 (CC0, Greg Zaal / HDRI Haven; see assets/README.md).
static BUNDLED_PROBE: &[u8] = include_bytes!("../../assets/envmaps/sunset.exr");

/// The bundled light probe as an environment map.
pub fn bundled_probe(scale: f32, rotation_deg: f32) -> Result<Envmap, EnvmapError> {
    let name = Path::new("<bundled sunset.exr>");
    let image = RgbImage::decode(BUNDLED_PROBE, FileFormat::Exr, name)?;
    Envmap::new(image, EnvMapping::Equirectangular, scale, rotation_deg)
        .map_err(|problem| EnvmapError::Invalid { path: name.to_owned(), problem })
}

/// The default scene's file text; `[render]` holds the preview settings (about a minute on
/// two cores).
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../scenes/default.toml");

/// The default scene, parsed.
pub fn default_scene_file() -> SceneFile {
    toml::from_str(DEFAULT_SCENE_TOML).expect("the bundled default scene parses")
}
