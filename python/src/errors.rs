//! Kiri's errors as Python exceptions, with the command line's messages (the whole chain of
//! causes, joined by ": ") so that a script and the CLI report a bad input identically.
//!
//! The exception classes live in `kiri/errors.py`, where they can inherit from both `KiriError`
//! and the built-in they refine (`SceneError` is a `ValueError`, `FilmError` an `OSError`); this
//! module looks them up when it raises one.

use std::error::Error;

use kiri::scene_file::{KeyError, Problem, SceneFileError};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyPermissionError};
use pyo3::prelude::*;

/// The message of `e` and every cause beneath it, as the CLI prints it.
pub fn chain(e: &dyn Error) -> String {
    let mut message = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let text = s.to_string();
        // `#[error(transparent)]` layers repeat their source's message.
        if !message.ends_with(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
        source = s.source();
    }
    message
}

/// A new exception of the class `name` of `kiri.errors`.
pub fn kiri_error(name: &str, message: String) -> PyErr {
    Python::attach(|py| {
        match py.import("kiri.errors").and_then(|m| m.getattr(name)) {
            Ok(class) => match class.call1((message.clone(),)) {
                Ok(instance) => PyErr::from_value(instance),
                Err(e) => e,
            },
            // The compiled module used without its Python half: still a clear error.
            Err(_) => pyo3::exceptions::PyRuntimeError::new_err(message),
        }
    })
}

/// A `SceneError` (a `ValueError`): the scene, a key or a value is wrong.
pub fn scene_error(message: String) -> PyErr {
    kiri_error("SceneError", message)
}

/// A `VolumeError` (a `SceneError`): a density grid is wrong or unreadable.
pub fn volume_error(message: String) -> PyErr {
    kiri_error("VolumeError", message)
}

/// A scene file that could not become a scene: an `OSError` if it could not be read, a
/// `VolumeError` if its density is at fault, a `SceneError` otherwise.
pub fn from_scene_file(e: SceneFileError) -> PyErr {
    let message = chain(&e);
    match &e {
        SceneFileError::Read { source, .. } => match source.kind() {
            std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
            std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
            _ => PyOSError::new_err(message),
        },
        SceneFileError::Parse { .. } => scene_error(message),
        SceneFileError::Invalid { source, .. } => by_problem(&source.problem, message),
    }
}

/// A value at one key that is wrong (`name` says in what: "the medium dict").
pub fn from_key_error(name: &str, e: &KeyError) -> PyErr {
    by_problem(&e.problem, format!("{name}: {}", chain(e)))
}

/// A `VolumeError` if a density is at fault, a `SceneError` otherwise.
fn by_problem(problem: &Problem, message: String) -> PyErr {
    match problem {
        Problem::Field(_) | Problem::Vol(_) | Problem::Vdb(_) | Problem::Sparse(_) => volume_error(message),
        _ => scene_error(message),
    }
}

#[cfg(test)]
mod tests {
    use super::chain;

    #[derive(Debug, thiserror::Error)]
    #[error("outer")]
    struct Outer(#[source] Inner);

    #[derive(Debug, thiserror::Error)]
    #[error("inner {0}")]
    struct Inner(u32);

    #[derive(Debug, thiserror::Error)]
    #[error(transparent)]
    struct Transparent(#[from] Inner);

    #[test]
    fn the_chain_joins_every_cause_once() {
        assert_eq!(chain(&Outer(Inner(3))), "outer: inner 3");
        // A transparent layer repeats its source's message: it is not printed twice.
        assert_eq!(chain(&Transparent(Inner(4))), "inner 4");
    }
}
