//! `kiri sample-free-paths`: free-path distances for people who check distributions in their
//! own tools. One distance per line (`inf` for an escape), then a summary line on stderr.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::geometry::{Ray, Vec3};
use crate::tracking::FlightStart;

use super::args::{MediumArgs, parse_vec3};

/// Arguments of `kiri sample-free-paths`.
#[derive(Debug, Args)]
pub struct SampleFreePathsArgs {
    /// The medium.
    #[command(flatten)]
    pub medium: MediumArgs,
    /// Ray origin x,y,z (world units).
    #[arg(long, default_value = "0.5,0.5,0.5", value_parser = parse_vec3)]
    pub origin: Vec3,
    /// Ray direction x,y,z (normalized here).
    #[arg(long, default_value = "0,0,1", value_parser = parse_vec3)]
    pub direction: Vec3,
    /// Age s at the origin (or, for --uncorrelated, at the convention's reference point).
    #[arg(long, default_value_t = 0.0)]
    pub s0: f32,
    /// Treat the ray as a first flight from an uncorrelated point (camera) under the medium's
    /// --first-flight convention, instead of a flight from a real scattering event.
    #[arg(long)]
    pub uncorrelated: bool,
    /// Number of free paths.
    #[arg(short = 'n', long, default_value_t = 100_000)]
    pub count: u64,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output CSV file.
    #[arg(short = 'o', long, default_value = "free-paths.csv")]
    pub output: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: SampleFreePathsArgs) -> Result<()> {
    if args.direction.length_squared() == 0.0 {
        bail!("--direction must be non-zero");
    }
    if !(args.s0.is_finite() && args.s0 >= 0.0) {
        bail!("--s0 must be finite and >= 0, got {}", args.s0);
    }
    if args.count == 0 || args.count > 1_000_000_000 {
        bail!("-n must be between 1 and 10^9, got {}", args.count);
    }
    let medium = args.medium.build()?;
    let ray = Ray::new(args.origin, args.direction);
    let start = if args.uncorrelated {
        FlightStart::Uncorrelated { s0: args.s0 }
    } else {
        FlightStart::Scattered { s0: args.s0 }
    };

    // Each flight has its own stream, so the file is identical at any thread count.
    let (distances, stats) = medium.sample_free_paths(&ray, start, args.count, args.seed);

    let file =
        File::create(&args.output).with_context(|| format!("cannot create {}", args.output.display()))?;
    let mut w = BufWriter::new(file);
    writeln!(w, "distance")?;
    for t in &distances {
        if t.is_finite() { writeln!(w, "{t}")? } else { writeln!(w, "inf")? }
    }
    w.flush().with_context(|| format!("cannot write {}", args.output.display()))?;

    let escaped = distances.iter().filter(|t| !t.is_finite()).count();
    eprintln!(
        "wrote {} free paths to {} ({} escaped); majorant={} bytes={} density_bytes={}; {}",
        distances.len(),
        args.output.display(),
        escaped,
        medium.majorant().kind(),
        medium.majorant().bytes(),
        medium.field().bytes(),
        stats.summary()
    );
    Ok(())
}
