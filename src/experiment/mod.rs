//! Experiments: configuration files (under `experiments/`) that reproduce and extend the seed
//! paper's figures with one command, `kiri experiment <file>`. An experiment is a base scene, a
//! list of methods (majorant structures; the first is the baseline), an optional sweep over the
//! octave-noise medium's E and K, and how to measure; no experiment forks the integrator.
//!
//! - [`config`]: the file format.
//! - [`run`]: one run — the sweep's points, reference renders, measurement, the run folder.
//! - [`measure`]: methods measured side by side in one process, in short interleaved slices
//!   whose order rotates, so machine drift cancels in the ratios.
//! - [`report`]: the dated run folder — raw CSV, `summary.md`, machine and commit.
//! - [`frameworks`]: the seed's and Bitterli's frameworks on the same scenes, side by side.
//! - [`figures`] and [`plot`]: which plots a run draws, and drawing them (SVG and PNG, with a
//!   bundled font).

pub mod config;
pub mod figures;
pub mod frameworks;
pub mod measure;
pub mod plot;
pub mod report;
pub mod run;

pub use config::{ExperimentFile, MethodSpec, PlotKind, RunConfig};
pub use measure::{MethodResult, PointResult, measure_point};
pub use run::{RunOutcome, default_out_dir, run_experiment};
