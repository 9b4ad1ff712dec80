//! Scene files: the typed TOML format ([`format`](mod@format), documented key by key in
//! `docs/scene-format.md`), its conversion into a [`Scene`](crate::scene::Scene) and
//! [`RenderSettings`](crate::integrator::RenderSettings) ([`build`]), the built-in default scene
//! ([`default_scene`]) and [`read`], the one function that reads a scene file — `kiri render`,
//! `kiri experiment` and the tests all go through it.
//!
//! This layer sits above the integrators: the format names integrator settings, while the
//! scene and the integrators know nothing of the format.

pub mod build;
pub mod default_scene;
pub mod error;
pub mod format;
pub mod overrides;
pub mod world;
mod world_build;

use std::path::{Path, PathBuf};

pub use build::LoadedScene;
pub use error::{KeyError, Problem, ResolutionError, SceneFileError};
pub use format::{
    CameraSection, DensitySection, LightSection, MajorantSection, MediumSection, RenderSection, Resolution,
    ScalarOrRgb, SceneFile, TrackingSection,
};
pub use overrides::Overrides;

/// A parsed scene file, not yet built: the place to apply overrides (command-line flags, an
/// experiment's sweep point) before [`build`](Self::build) validates everything.
#[derive(Clone, Debug)]
pub struct SceneDoc {
    /// The parsed file.
    pub file: SceneFile,
    /// The folder its relative paths (`.vol`, env maps) resolve against.
    pub dir: PathBuf,
    /// How errors name it: the path, or "the built-in default scene".
    pub name: String,
}

/// Reads and parses the scene file at `path`, or the built-in default scene for `None`.
pub fn read(path: Option<&Path>) -> Result<SceneDoc, SceneFileError> {
    let Some(path) = path else {
        return Ok(SceneDoc {
            file: default_scene::default_scene_file(),
            dir: PathBuf::from("."),
            name: "the built-in default scene".into(),
        });
    };
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|source| SceneFileError::Read { path: path.to_owned(), source })?;
    let file = parse(&text, &name)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Ok(SceneDoc { file, dir, name })
}

/// Parses scene-file text; `name` is how errors refer to it.
pub fn parse(text: &str, name: &str) -> Result<SceneFile, SceneFileError> {
    toml::from_str(text).map_err(|e| SceneFileError::Parse { scene: name.into(), message: e.to_string() })
}

/// Reads and builds the scene file at `path` ([`read`] then [`SceneDoc::build`]).
pub fn load(path: &Path) -> Result<LoadedScene, SceneFileError> {
    read(Some(path))?.build()
}

impl SceneDoc {
    /// Validates the (possibly overridden) file and builds the scene and its settings.
    pub fn build(&self) -> Result<LoadedScene, SceneFileError> {
        self.file
            .build(&self.dir)
            .map_err(|source| SceneFileError::Invalid { scene: self.name.clone(), source: Box::new(source) })
    }
}

#[cfg(test)]
mod tests;
