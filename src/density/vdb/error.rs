//! What can be wrong with a `.vdb` file, always naming the file, and where known the grid and
//! the byte offset, so a user can tell a truncated download from an unsupported feature.

use std::path::PathBuf;

use thiserror::Error;

/// An OpenVDB file that Kiri cannot read, and why.
#[derive(Debug, Error)]
pub enum VdbError {
    /// The file could not be read from disk.
    #[error("cannot read OpenVDB file {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The bytes are not a well-formed OpenVDB file of a supported version.
    #[error("OpenVDB file {path}{}, byte offset {offset}: {problem}", grid_label(.grid))]
    Format {
        /// The file.
        path: PathBuf,
        /// The grid being read, when the problem is inside one.
        grid: Option<String>,
        /// Where in the file the problem was found.
        offset: u64,
        /// What is wrong.
        problem: String,
    },
    /// No grid of the requested name.
    #[error("OpenVDB file {path} has no grid named '{name}'; it holds: {}", list(.available))]
    GridNotFound {
        /// The file.
        path: PathBuf,
        /// The name asked for.
        name: String,
        /// The grids present, with their tree types.
        available: Vec<String>,
    },
    /// The grid exists but Kiri cannot use it as a density.
    #[error("OpenVDB file {path}, grid '{grid}': {problem}")]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// The grid.
        grid: String,
        /// What Kiri does not support about it.
        problem: String,
    },
}

fn grid_label(grid: &Option<String>) -> String {
    grid.as_ref().map(|g| format!(", grid '{g}'")).unwrap_or_default()
}

fn list(names: &[String]) -> String {
    if names.is_empty() { "no grids".into() } else { names.join(", ") }
}

/// A problem found while parsing, before the file and grid are attached.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Malformed {
    /// Byte offset in the file.
    pub offset: usize,
    /// What is wrong.
    pub problem: String,
}

impl Malformed {
    /// A problem at `offset`.
    pub fn at(offset: usize, problem: impl Into<String>) -> Self {
        Self { offset, problem: problem.into() }
    }

    /// The public error, naming the file and (if any) the grid.
    pub fn into_error(self, path: &std::path::Path, grid: Option<&str>) -> VdbError {
        VdbError::Format {
            path: path.into(),
            grid: grid.map(str::to_owned),
            offset: self.offset as u64,
            problem: self.problem,
        }
    }
}
