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

#[cfg(test)]
mod tests {
    use clap::CommandFactory;
    use serde::Deserialize;

    use super::Cli;
    use crate::closed_set::ClosedSet;
    use crate::density::Lookup;
    use crate::free_path::{FirstFlight, Framework};
    use crate::integrator::IntegratorKind;
    use crate::majorant::MajorantKind;

    /// The names and help the command line offers for `--flag` of `subcommand`.
    fn offered(subcommand: &str, flag: &str) -> Vec<(String, String)> {
        let cli = Cli::command();
        let sub = cli.find_subcommand(subcommand).unwrap_or_else(|| panic!("no subcommand {subcommand}"));
        let arg = sub
            .get_arguments()
            .find(|a| a.get_long() == Some(flag))
            .unwrap_or_else(|| panic!("kiri {subcommand} has no --{flag}"));
        arg.get_possible_values()
            .iter()
            .map(|v| (v.get_name().to_string(), v.get_help().map_or(String::new(), |h| h.to_string())))
            .collect()
    }

    /// Every member of `T`: `FromStr` and `Display` round-trip its name, serde (the scene
    /// format's reader and writer) reads and writes the same name, and each flag in `flags`
    /// offers exactly the set's names, in order, with their help.
    fn spelled_alike<T>(flags: &[(&str, &str)])
    where
        T: ClosedSet + std::fmt::Debug + std::fmt::Display + std::str::FromStr + serde::Serialize,
        T: for<'de> Deserialize<'de>,
        <T as std::str::FromStr>::Err: std::fmt::Debug,
    {
        let names: Vec<&str> = T::VARIANTS.iter().map(|v| v.name()).collect();
        let mut unique = names.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), names.len(), "{}: a name is used twice: {names:?}", T::WHAT);
        for &v in T::VARIANTS {
            let name = v.name();
            assert_eq!(name.parse::<T>().unwrap(), v, "FromStr reads '{name}' as another member");
            assert_eq!(v.to_string(), name);
            let table: toml::Table = toml::from_str(&format!("v = \"{name}\"")).unwrap();
            let back = T::deserialize(table["v"].clone()).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(back, v, "serde reads '{name}' as another member");
            assert_eq!(
                toml::Value::try_from(v).unwrap(),
                toml::Value::String(name.into()),
                "serde writes {v:?}"
            );
            assert!(!v.help().is_empty() && !v.help().contains('`'), "{name}: help is plain text");
        }
        let e = format!("{:?}", "no-such-name".parse::<T>().unwrap_err());
        assert!(names.iter().all(|n| e.contains(n)), "the error lists every name: {e}");
        for (subcommand, flag) in flags {
            let want: Vec<_> =
                T::VARIANTS.iter().map(|v| (v.name().to_string(), v.help().to_string())).collect();
            assert_eq!(offered(subcommand, flag), want, "kiri {subcommand} --{flag}");
        }
    }

    /// The command line, scene files and `FromStr` (which the other front ends use) spell every
    /// closed set identically; a flag taking a closed set that this test does not list fails it.
    #[test]
    fn closed_sets_are_spelled_once() {
        let flags = [
            ("render", "majorant"),
            ("render", "integrator"),
            ("sample-free-paths", "lookup"),
            ("sample-free-paths", "first-flight"),
            ("sample-free-paths", "majorant"),
            ("bench-flights", "lookup"),
            ("bench-flights", "first-flight"),
            ("bench-flights", "majorant"),
        ];
        let of = |name: &str| -> Vec<(&str, &str)> {
            flags.iter().copied().filter(|(_, flag)| *flag == name).collect()
        };
        spelled_alike::<MajorantKind>(&of("majorant"));
        spelled_alike::<IntegratorKind>(&of("integrator"));
        spelled_alike::<Lookup>(&of("lookup"));
        spelled_alike::<FirstFlight>(&of("first-flight"));
        spelled_alike::<Framework>(&[]);
        // Every flag with named values other than true/false is one of those above.
        for sub in Cli::command().get_subcommands() {
            for arg in sub.get_arguments() {
                let values: Vec<_> =
                    arg.get_possible_values().iter().map(|v| v.get_name().to_string()).collect();
                let long = arg.get_long().unwrap_or("");
                if !values.is_empty() && values != ["true", "false"] {
                    assert!(
                        flags.contains(&(sub.get_name(), long)),
                        "kiri {} --{long} takes named values {values:?} the test does not check",
                        sub.get_name()
                    );
                }
            }
        }
        let built: Vec<_> =
            MajorantKind::VARIANTS.iter().copied().filter(|k| *k != MajorantKind::Auto).collect();
        assert_eq!(built, MajorantKind::ALL, "ALL is every built structure");
    }
}
