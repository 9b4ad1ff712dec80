//! `kiri experiment <file>`: run an experiment configuration and write its dated run folder
//! (raw CSV, summary table, SVG and PNG plots). `--quick` applies the file's `[quick]` sizes.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::experiment::{ExperimentFile, default_out_dir, run_experiment};

/// Arguments of `kiri experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// The experiment file (see experiments/README.md).
    pub file: PathBuf,
    /// Use the file's `[quick]` sizes (a smoke run of under two minutes).
    #[arg(long)]
    pub quick: bool,
    /// Output folder (default: `runs/<date>-<name>` beside the experiment file).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: ExperimentArgs) -> Result<()> {
    let out = match &args.out {
        Some(out) => out.clone(),
        None => default_out_dir(&args.file, &ExperimentFile::load(&args.file)?.name, args.quick),
    };
    let outcome = run_experiment(&args.file, args.quick, &out)?;
    println!("{}", outcome.table);
    if let Some(b) = &outcome.best {
        println!("{b}");
    }
    let prov = &outcome.provenance;
    println!("machine: {} ({} cores), commit {}", prov.cpu, prov.cores, prov.commit);
    println!("wrote {}", std::fs::canonicalize(&outcome.out).unwrap_or(outcome.out).display());
    Ok(())
}
