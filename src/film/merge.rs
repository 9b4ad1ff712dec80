//! Combining film files: partial renders of one scene's pass ranges merged into one film, and
//! a checkpoint checked against the render that wants to continue it. Both refuse files of
//! another scene, setting or Kiri version (their [`Provenance`] differs), since their sums
//! would silently mix two different images. `kiri merge`, `kiri render --resume` and the
//! Python package all go through here.

use std::ops::Range;
use std::path::{Path, PathBuf};

use super::file::{FilmFile, FilmFileError, Provenance};
use super::{AbsorbError, Film};

/// Why parts could not be merged, or a checkpoint not resumed.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// No part was given.
    #[error("no film files to merge")]
    Empty,
    /// A file could not be read or is not a film file.
    #[error(transparent)]
    Read(#[from] FilmFileError),
    /// Two parts come from different renders.
    #[error("{first} and {other} are not parts of one render (another scene, setting or version):\n  {}", problems.join("\n  "))]
    Foreign {
        /// The first part.
        first: PathBuf,
        /// The part that differs from it.
        other: PathBuf,
        /// What differs.
        problems: Vec<String>,
    },
    /// Two parts hold some of the same passes.
    #[error(
        "{} (passes {}..{}) and {} (passes {}..{}) overlap: passes {}..{} would be counted twice",
        a.display(), ra.start, ra.end, b.display(), rb.start, rb.end, rb.start, ra.end.min(rb.end)
    )]
    Overlap {
        /// The earlier part.
        a: PathBuf,
        /// Its passes.
        ra: Range<u32>,
        /// The later part.
        b: PathBuf,
        /// Its passes.
        rb: Range<u32>,
    },
    /// Passes between the parts are missing and gaps were not allowed.
    #[error(
        "no part covers passes {}; render them, or merge anyway allowing gaps (the image is then the mean \
         of the passes present)",
        ranges(.0)
    )]
    Gaps(Vec<Range<u32>>),
    /// A part's sums cannot be added to the others'.
    #[error("adding {}: {source}", path.display())]
    Absorb {
        /// The part.
        path: PathBuf,
        /// Why.
        source: AbsorbError,
    },
    /// A checkpoint is of another render than the one continuing it.
    #[error("cannot resume from {}: it differs from this render:\n  {}", path.display(), problems.join("\n  "))]
    ResumeMismatch {
        /// The checkpoint.
        path: PathBuf,
        /// What differs.
        problems: Vec<String>,
    },
}

/// `a..b, c..d`.
pub fn ranges(r: &[Range<u32>]) -> String {
    r.iter().map(|g| format!("{}..{}", g.start, g.end)).collect::<Vec<_>>().join(", ")
}

/// Parts merged into one film.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The merged film with the parts' common provenance; its pass range runs from the first
    /// part's start to the last part's end.
    pub file: FilmFile,
    /// Passes in that range that no part holds (empty unless gaps were allowed).
    pub gaps: Vec<Range<u32>>,
    /// Samples per pixel actually held.
    pub spp: u32,
    /// How many parts went in.
    pub parts: usize,
}

/// The passes before and between `sorted` parts that none of them covers.
fn gaps(sorted: &[(PathBuf, FilmFile)]) -> Vec<Range<u32>> {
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

/// Reads and merges the film files at `paths` (in any order).
pub fn merge_files(paths: &[PathBuf], allow_gaps: bool) -> Result<Merged, MergeError> {
    let mut parts = Vec::with_capacity(paths.len());
    for path in paths {
        parts.push((path.clone(), FilmFile::read(path)?));
    }
    merge(parts, allow_gaps)
}

/// Merges parts of one render: same provenance, disjoint pass ranges, no gaps unless
/// `allow_gaps` (gaps before the first part count too: a merge must start at pass 0).
pub fn merge(mut parts: Vec<(PathBuf, FilmFile)>, allow_gaps: bool) -> Result<Merged, MergeError> {
    let Some((first_path, first)) = parts.first() else { return Err(MergeError::Empty) };
    for (path, part) in &parts[1..] {
        let problems = differences(&first.provenance, &part.provenance, first_path, path);
        if !problems.is_empty() {
            return Err(MergeError::Foreign { first: first_path.clone(), other: path.clone(), problems });
        }
    }
    parts.sort_by_key(|(_, p)| (p.film.passes.start, p.film.passes.end));
    for pair in parts.windows(2) {
        let ((pa, a), (pb, b)) = (&pair[0], &pair[1]);
        let (ra, rb) = (&a.film.passes, &b.film.passes);
        if rb.start < ra.end {
            return Err(MergeError::Overlap { a: pa.clone(), ra: ra.clone(), b: pb.clone(), rb: rb.clone() });
        }
    }
    let missing = gaps(&parts);
    if !missing.is_empty() && !allow_gaps {
        return Err(MergeError::Gaps(missing));
    }
    let mut merged = parts[0].1.clone();
    for (path, part) in &parts[1..] {
        merged.film.absorb(&part.film).map_err(|source| MergeError::Absorb { path: path.clone(), source })?;
    }
    let end = parts.iter().map(|(_, p)| p.film.passes.end).max().unwrap_or(0);
    merged.film.passes = merged.film.passes.start..end;
    let spp = parts.iter().map(|(_, p)| p.film.passes.len() as u32).sum();
    Ok(Merged { file: merged, gaps: missing, spp, parts: parts.len() })
}

fn differences(a: &Provenance, b: &Provenance, na: &Path, nb: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    if a.kiri_version != b.kiri_version {
        problems.push(format!("Kiri version: {} in one, {} in the other", a.kiri_version, b.kiri_version));
    }
    problems.extend(a.identity.differences(
        &b.identity,
        &na.display().to_string(),
        &nb.display().to_string(),
    ));
    problems
}

impl Provenance {
    /// The film of the checkpoint at `path`, if it is one of this render (same provenance,
    /// starting at `first_pass`), to continue.
    pub fn resume_from(&self, path: &Path, first_pass: u32) -> Result<Film, MergeError> {
        let file = FilmFile::read(path)?;
        let theirs = &file.provenance;
        let mut problems = Vec::new();
        if theirs.kiri_version != self.kiri_version {
            problems.push(format!(
                "Kiri version: {} in the checkpoint, {} here (a scene may render differently across versions)",
                theirs.kiri_version, self.kiri_version
            ));
        }
        problems.extend(theirs.identity.differences(&self.identity, "the checkpoint", "this render"));
        if file.film.passes.start != first_pass {
            problems.push(format!(
                "first pass: {} in the checkpoint, {first_pass} in this render (--passes)",
                file.film.passes.start
            ));
        }
        if !problems.is_empty() {
            return Err(MergeError::ResumeMismatch { path: path.to_owned(), problems });
        }
        Ok(file.film)
    }
}
