//! The `kiri` command line: clap-derived raw arguments, each subcommand converting them into
//! validated settings before any work starts, so bad input fails fast with a clear message.

pub mod args;
pub mod bench_flights;
pub mod bench_rays;
pub mod experiment;
pub mod info;
pub mod merge;
pub mod progress;
pub mod render;
pub mod sample_free_paths;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Kiri (霧): fast, unbiased rendering of non-exponential participating media.
#[derive(Debug, Parser)]
#[command(name = "kiri", version, about, long_about = None, args_override_self = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render a scene file, or the built-in default scene: writes an EXR and a PNG.
    Render(render::RenderArgs),
    /// Merge partial renders (--passes A..B --partial FILE) of one scene into one image.
    Merge(merge::MergeArgs),
    /// Run an experiment file (reproduces the seed paper's figures): CSV, plots, summary.
    Experiment(experiment::ExperimentArgs),
    /// Sample free-path distances through a medium and write them to CSV, one per line.
    SampleFreePaths(sample_free_paths::SampleFreePathsArgs),
    /// Measure free-flight throughput of every majorant structure side by side.
    BenchFlights(bench_flights::BenchFlightsArgs),
    /// Measure closest-hit ray throughput, build time and memory of the surface BVH.
    BenchRays(bench_rays::BenchRaysArgs),
    /// Describe a volume file (.vdb or .vol): grids, codec, voxels, bounds, values, memory.
    Info(info::InfoArgs),
}

/// Parses the process arguments and runs the subcommand; errors are printed, never panicked.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render::run(args),
        Command::Merge(args) => merge::run(args),
        Command::SampleFreePaths(args) => sample_free_paths::run(args),
        Command::Experiment(args) => experiment::run(args),
        Command::BenchFlights(args) => bench_flights::run(args),
        Command::BenchRays(args) => bench_rays::run(args),
        Command::Info(args) => info::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
