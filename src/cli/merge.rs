//! `kiri merge`: add up partial films (`kiri render --passes A..B --partial FILE`, or
//! checkpoints) of one scene into one image. The parts must come from the same scene,
//! settings and Kiri version, and their pass ranges must not overlap; gaps are refused unless
//! `--allow-gaps`. The films' sums are exact integers, so parts covering passes `0..N` give
//! the EXR of `kiri render --spp N` bit for bit, whatever the grouping or argument order.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::Args;

use crate::film::merge::{Merged, merge_files, ranges};

/// Arguments of `kiri merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Partial film files (or checkpoints), in any order.
    #[arg(required = true, value_name = "PARTS")]
    pub parts: Vec<PathBuf>,
    /// Output EXR.
    #[arg(short = 'o', long, value_name = "OUT.exr")]
    pub output: PathBuf,
    /// Also write the per-pixel variance of the estimate to this EXR.
    #[arg(long, value_name = "VAR.exr")]
    pub variance: Option<PathBuf>,
    /// The PNG (default: beside the EXR).
    #[arg(long, value_name = "OUT.png")]
    pub png: Option<PathBuf>,
    /// PNG exposure in stops (default: the parts' scene's).
    #[arg(long)]
    pub exposure: Option<f32>,
    /// Merge even if some passes between the first and the last part are missing (the image
    /// is then the mean of the passes present, still unbiased).
    #[arg(long)]
    pub allow_gaps: bool,
    /// Also write the merged film to this file, for merging in stages (the parts must then
    /// cover one unbroken range; a range not starting at pass 0 also needs --allow-gaps).
    #[arg(long, value_name = "FILE")]
    pub partial: Option<PathBuf>,
}

/// Passes in `[0, end)` covered by no part, as ranges, for sorted, non-overlapping parts.
pub fn run(args: MergeArgs) -> Result<()> {
    for out in [Some(&args.output), args.variance.as_ref()].into_iter().flatten() {
        let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !ext.eq_ignore_ascii_case("exr") {
            bail!("output {} must end in .exr", out.display());
        }
    }
    let Merged { file: merged, gaps: missing, spp, parts } = merge_files(&args.parts, args.allow_gaps)?;
    let listed = || ranges(&missing);
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_owned());
    let film = &merged.film;
    film.write_exr(&args.output)?;
    let png = args.png.clone().unwrap_or_else(|| args.output.with_extension("png"));
    film.write_png(&png, args.exposure.unwrap_or(merged.provenance.exposure))?;
    println!("wrote {} and {}", abs(&args.output).display(), abs(&png).display());
    if let Some(var) = &args.variance {
        film.write_variance_exr(var)?;
        println!("wrote {}", abs(var).display());
    }
    if let Some(path) = &args.partial {
        // A film file holds one range: a hole between parts cannot be written (one before the
        // first part, in a staged merge of later passes, can).
        if missing.iter().any(|g| g.start > 0) {
            bail!("--partial needs parts covering one unbroken range; passes {} are missing", listed());
        }
        merged.save_atomically(path)?;
        println!(
            "wrote partial film {} (passes {}..{})",
            abs(path).display(),
            film.passes.start,
            film.passes.end
        );
    }
    println!(
        "merged {} parts: passes {}..{}, spp={}{} bad_samples={}",
        parts,
        film.passes.start,
        film.passes.end,
        spp,
        if missing.is_empty() { String::new() } else { format!(" (missing {})", listed()) },
        film.bad
    );
    Ok(())
}
