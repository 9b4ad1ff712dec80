//! `kiri merge`: add up partial films (`kiri render --passes A..B --partial FILE`, or
//! checkpoints) of one scene into one image. The parts must come from the same scene,
//! settings and Kiri version, and their pass ranges must not overlap; gaps are refused unless
//! `--allow-gaps`. The films' sums are exact integers, so parts covering passes `0..N` give
//! the EXR of `kiri render --spp N` bit for bit, whatever the grouping or argument order.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::film::file::FilmFile;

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
fn gaps(sorted: &[(PathBuf, FilmFile)]) -> Vec<std::ops::Range<u32>> {
    let mut gaps = Vec::new();
    let mut covered_to = 0;
    for (_, part) in sorted {
        let p = &part.film.passes;
        if p.start > covered_to {
            gaps.push(covered_to..p.start);
        }
        covered_to = covered_to.max(p.end);
    }
    gaps
}

/// Runs the subcommand.
pub fn run(args: MergeArgs) -> Result<()> {
    for out in [Some(&args.output), args.variance.as_ref()].into_iter().flatten() {
        let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !ext.eq_ignore_ascii_case("exr") {
            bail!("output {} must end in .exr", out.display());
        }
    }
    let mut parts = Vec::with_capacity(args.parts.len());
    for path in &args.parts {
        parts.push((path.clone(), FilmFile::read(path)?));
    }
    let (first_path, first) = &parts[0];
    for (path, part) in &parts[1..] {
        let (a, b) = (&first.provenance, &part.provenance);
        let mut problems = Vec::new();
        if a.kiri_version != b.kiri_version {
            problems
                .push(format!("Kiri version: {} in one, {} in the other", a.kiri_version, b.kiri_version));
        }
        let (na, nb) = (first_path.display().to_string(), path.display().to_string());
        problems.extend(a.identity.differences(&b.identity, &na, &nb));
        if !problems.is_empty() {
            bail!(
                "{} and {} are not parts of one render (another scene, setting or version):\n  {}",
                first_path.display(),
                path.display(),
                problems.join("\n  ")
            );
        }
    }
    parts.sort_by_key(|(_, p)| (p.film.passes.start, p.film.passes.end));
    for pair in parts.windows(2) {
        let ((pa, a), (pb, b)) = (&pair[0], &pair[1]);
        let (ra, rb) = (&a.film.passes, &b.film.passes);
        if rb.start < ra.end {
            bail!(
                "{} (passes {}..{}) and {} (passes {}..{}) overlap: passes {}..{} would be counted twice",
                pa.display(),
                ra.start,
                ra.end,
                pb.display(),
                rb.start,
                rb.end,
                rb.start,
                ra.end.min(rb.end)
            );
        }
    }
    let missing = gaps(&parts);
    let listed = || missing.iter().map(|g| format!("{}..{}", g.start, g.end)).collect::<Vec<_>>().join(", ");
    if !missing.is_empty() && !args.allow_gaps {
        bail!(
            "no part covers passes {}; render them, or merge anyway with --allow-gaps (the image is then \
             the mean of the passes present)",
            listed()
        );
    }
    let mut merged = parts[0].1.clone();
    for (path, part) in &parts[1..] {
        merged.film.absorb(&part.film).with_context(|| format!("adding {}", path.display()))?;
    }
    let end = parts.iter().map(|(_, p)| p.film.passes.end).max().unwrap_or(0);
    merged.film.passes = merged.film.passes.start..end;
    let spp: u32 = parts.iter().map(|(_, p)| p.film.passes.len() as u32).sum();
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
        parts.len(),
        film.passes.start,
        film.passes.end,
        spp,
        if missing.is_empty() { String::new() } else { format!(" (missing {})", listed()) },
        film.bad
    );
    Ok(())
}
