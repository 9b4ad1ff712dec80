//! Experiments: configuration files (under `experiments/`) that reproduce and extend the seed
//! paper's figures with one command, `kiri experiment <file>`. An experiment is a base scene, a
//! list of methods (majorant structures; the first is the baseline), an optional sweep over the
//! octave-noise medium's E and K, and how to measure; no experiment forks the integrator.
//!
//! - [`config`]: the file format.
//! - [`measure`]: methods measured side by side in one process, in short interleaved slices
//!   whose order rotates, so machine drift cancels in the ratios.
//! - [`report`]: the dated run folder — raw CSV, `summary.md`, machine and commit.
//! - [`plot`]: SVG and PNG plots (plotters, with a bundled font).

pub mod config;
pub mod measure;
pub mod plot;
pub mod report;

pub use config::{ExperimentFile, MethodSpec, RunConfig};
pub use measure::{MethodResult, PointResult, measure_point};
