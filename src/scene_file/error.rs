//! What can be wrong with a scene file: it cannot be read, it is not valid TOML for the format,
//! or a value is out of range. Every error names the file (or "the built-in default scene")
//! and the key, and keeps the library's typed error as its source.

use std::path::PathBuf;

use crate::camera::CameraError;
use crate::density::{FieldError, VolError};
use crate::geometry::BoxError;
use crate::light::EnvmapError;
use crate::phase::PhaseError;
use crate::tracking::MediumError;

/// A scene file that cannot become a scene.
#[derive(Debug, thiserror::Error)]
pub enum SceneFileError {
    /// The file could not be read.
    #[error("cannot read scene file {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file is not TOML of the scene format (a typo'd key, a wrong type, an unknown variant);
    /// the message gives line and column.
    #[error("{scene}: {message}")]
    Parse {
        /// The file.
        scene: String,
        /// The parser's message.
        message: String,
    },
    /// A value is out of range or inconsistent.
    #[error("scene {scene}")]
    Invalid {
        /// The file.
        scene: String,
        /// Which key, and what was wrong (boxed: it is large, and errors are returned often).
        #[source]
        source: Box<KeyError>,
    },
}

/// A validation failure at one key of a scene description.
#[derive(Debug, thiserror::Error)]
#[error("{key}")]
pub struct KeyError {
    /// The key or section, as the file writes it (`[medium.density]`, `[render] spp`).
    pub key: std::borrow::Cow<'static, str>,
    /// What was wrong.
    #[source]
    pub problem: Problem,
}

/// What was wrong with a value: the library's own typed error, or a range check of the format.
#[derive(Debug, thiserror::Error)]
pub enum Problem {
    /// The medium's box.
    #[error(transparent)]
    Bounds(#[from] BoxError),
    /// The camera.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// The density field.
    #[error(transparent)]
    Field(#[from] FieldError),
    /// A `.vol` file.
    #[error(transparent)]
    Vol(#[from] VolError),
    /// A `.vdb` file.
    #[error(transparent)]
    Vdb(#[from] crate::density::vdb::VdbError),
    /// A sparse grid (from a `.vdb` file).
    #[error(transparent)]
    Sparse(#[from] crate::density::SparseError),
    /// The medium: model, convention, majorant structure.
    #[error(transparent)]
    Medium(#[from] MediumError),
    /// The phase function.
    #[error(transparent)]
    Phase(#[from] PhaseError),
    /// An environment map.
    #[error(transparent)]
    Envmap(#[from] EnvmapError),
    /// A material.
    #[error(transparent)]
    Material(#[from] crate::material::MaterialError),
    /// A light.
    #[error(transparent)]
    Light(#[from] crate::light::LightError),
    /// A mesh file (boxed: its messages carry paths).
    #[error(transparent)]
    Mesh(Box<crate::shape::MeshError>),
    /// A shape's transform.
    #[error(transparent)]
    Transform(#[from] crate::shape::TransformError),
    /// The world: media that do not nest (boxed: it names them).
    #[error(transparent)]
    World(Box<crate::scene::WorldError>),
    /// A value outside the range the format allows.
    #[error("{0}")]
    Range(String),
}

impl From<crate::shape::MeshError> for Problem {
    fn from(e: crate::shape::MeshError) -> Self {
        Problem::Mesh(Box::new(e))
    }
}

impl From<crate::scene::WorldError> for Problem {
    fn from(e: crate::scene::WorldError) -> Self {
        Problem::World(Box::new(e))
    }
}

/// Attaches a key to the errors of a fallible step.
pub(super) trait AtKey<T> {
    /// The error, at `key`.
    fn at(self, key: impl Into<std::borrow::Cow<'static, str>>) -> Result<T, KeyError>;
}

impl<T, E: Into<Problem>> AtKey<T> for Result<T, E> {
    fn at(self, key: impl Into<std::borrow::Cow<'static, str>>) -> Result<T, KeyError> {
        self.map_err(|e| KeyError { key: key.into(), problem: e.into() })
    }
}

/// A range-check failure at `key`.
pub(super) fn range(key: impl Into<std::borrow::Cow<'static, str>>, message: String) -> KeyError {
    KeyError { key: key.into(), problem: Problem::Range(message) }
}

/// A resolution written as text (`N` or `NX,NY,NZ`) that is not one.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ResolutionError {
    /// A part is not a whole number.
    #[error("'{part}' in '{text}' is not a whole number")]
    NotAWholeNumber {
        /// The part.
        part: String,
        /// The whole text.
        text: String,
    },
    /// Neither one number nor three.
    #[error("expected N or NX,NY,NZ, got '{0}'")]
    Axes(String),
}
