//! The run folder: raw CSV of every slice, a summary CSV and `summary.md`, naming the machine
//! (CPU model, cores), the commit and the command.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use anyhow::{Context, Result};

use super::measure::{PointResult, median};

/// What machine and code a run measured.
#[derive(Clone, Debug)]
pub struct Provenance {
    /// CPU model name.
    pub cpu: String,
    /// Logical cores available.
    pub cores: usize,
    /// The commit the binary was built from (`git describe --dirty`), or "unknown".
    pub commit: String,
    /// The command line.
    pub command: String,
    /// UTC date and time.
    pub date: String,
}

impl Provenance {
    /// Reads the machine and commit.
    pub fn collect() -> Self {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("model name"))
                    .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
            })
            .unwrap_or_else(|| "unknown".into());
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        // Fixed at build time by build.rs: the code that runs, not the tree it runs in.
        let commit = env!("KIRI_COMMIT").to_string();
        let command = std::env::args().collect::<Vec<_>>().join(" ");
        let date = chrono::Utc::now().format("%Y-%m-%d %H:%M UTC").to_string();
        Self { cpu, cores, commit, command, date }
    }
}

fn point_label(p: Option<(f32, f32)>) -> (String, String) {
    match p {
        Some((e, k)) => (format!("{e}"), format!("{k}")),
        None => ("scene".into(), "scene".into()),
    }
}

/// Writes `slices.csv` (every slice of every method, point and repeat).
pub fn write_slices_csv(path: &Path, points: &[PointResult]) -> Result<()> {
    let mut out = String::from("E,K,method,repeat,slice,seconds,paths,rmse\n");
    for p in points {
        let (e, k) = point_label(p.point);
        for m in &p.methods {
            for s in &m.slices {
                writeln!(
                    out,
                    "{e},{k},{},{},{},{:.6},{},{:.6e}",
                    m.method.label, s.repeat, s.slice, s.seconds, s.paths, s.rmse
                )?;
            }
        }
    }
    std::fs::write(path, out).with_context(|| format!("cannot write {}", path.display()))
}

/// One row of the summary.
#[derive(Clone, Debug)]
pub struct SummaryRow {
    /// E and K labels.
    pub e: String,
    /// K label.
    pub k: String,
    /// Method label.
    pub method: String,
    /// Median paths/s.
    pub rate: f64,
    /// Speed-up over the baseline: median, min, max over repeats.
    pub speedup: [f64; 3],
    /// Null collisions per real collision.
    pub nulls_per_real: f64,
    /// Per path: null collisions, lookups, segments.
    pub per_path: [f64; 3],
    /// Lookups per path of the baseline ÷ this method's: the speed-up this method would have
    /// if density lookups were the whole cost of a path — the ceiling that Amdahl's law puts
    /// on it, since every other cost (env sampling, phase sampling, traversal) is the same or
    /// larger than the baseline's.
    pub lookup_ratio: f64,
    /// Majorant violations (must be 0).
    pub violations: u64,
    /// Structure bytes and their share of the density grid.
    pub bytes: usize,
    /// bytes / density bytes.
    pub bytes_share: f64,
}

/// The summary rows of every point and method.
pub fn summary_rows(points: &[PointResult]) -> Vec<SummaryRow> {
    let mut rows = Vec::new();
    for p in points {
        let (e, k) = point_label(p.point);
        let base = &p.methods[0];
        for m in &p.methods {
            let s = m.speedups(base);
            let (lo, hi) =
                s.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            rows.push(SummaryRow {
                e: e.clone(),
                k: k.clone(),
                method: m.method.label.clone(),
                rate: m.rate(),
                speedup: [median(&s), lo, hi],
                nulls_per_real: m.nulls_per_real(),
                per_path: [
                    m.per_path(m.stats.null_collisions),
                    m.per_path(m.stats.lookups),
                    m.per_path(m.stats.segments),
                ],
                lookup_ratio: base.per_path(base.stats.lookups) / m.per_path(m.stats.lookups).max(1e-12),
                violations: m.stats.majorant_violations,
                bytes: m.bytes,
                bytes_share: m.bytes as f64 / m.density_bytes.max(1) as f64,
            });
        }
    }
    rows
}

/// Writes `summary.csv`.
pub fn write_summary_csv(path: &Path, rows: &[SummaryRow]) -> Result<()> {
    let mut out = String::from(
        "E,K,method,paths_per_s,speedup_median,speedup_min,speedup_max,nulls_per_real,nulls_per_path,\
         lookups_per_path,segments_per_path,lookup_ratio,majorant_violations,bytes,bytes_share_of_grid\n",
    );
    for r in rows {
        writeln!(
            out,
            "{},{},{},{:.1},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{},{},{:.5}",
            r.e,
            r.k,
            r.method,
            r.rate,
            r.speedup[0],
            r.speedup[1],
            r.speedup[2],
            r.nulls_per_real,
            r.per_path[0],
            r.per_path[1],
            r.per_path[2],
            r.lookup_ratio,
            r.violations,
            r.bytes,
            r.bytes_share
        )?;
    }
    std::fs::write(path, out).with_context(|| format!("cannot write {}", path.display()))
}

/// The Markdown table of `rows`.
pub fn summary_table(rows: &[SummaryRow]) -> String {
    let mut t = String::from(
        "| E | K | method | paths/s | speed-up (median [min–max]) | nulls/real | nulls/path | lookups/path | segments/path | lookup ratio | violations | bytes (% grid) |\n\
         |---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {:.0} | {:.2}× [{:.2}–{:.2}] | {:.3} | {:.3} | {:.3} | {:.2} | {:.2}× | {} | {} ({:.2}%) |",
            r.e,
            r.k,
            r.method,
            r.rate,
            r.speedup[0],
            r.speedup[1],
            r.speedup[2],
            r.nulls_per_real,
            r.per_path[0],
            r.per_path[1],
            r.per_path[2],
            r.lookup_ratio,
            r.violations,
            r.bytes,
            100.0 * r.bytes_share
        );
    }
    t
}

/// For a resolution sweep (one structure at several resolutions): the best resolution per
/// point, as a Markdown table, or None when the methods are not such a sweep.
pub fn best_resolution_table(points: &[PointResult]) -> Option<String> {
    let first = points.first()?;
    let kind = first.methods.get(1)?.method.spec.kind;
    let sweep: Vec<usize> =
        (1..first.methods.len()).filter(|&i| first.methods[i].method.spec.kind == kind).collect();
    if sweep.len() < 2 {
        return None;
    }
    let mut t = String::from(
        "| E | K | best | speed-up at best | speed-up per resolution |\n|---|---|---|---:|---|\n",
    );
    for p in points {
        let (e, k) = point_label(p.point);
        let base = &p.methods[0];
        let ups: Vec<(String, f64)> = sweep
            .iter()
            .map(|&i| (p.methods[i].method.label.clone(), median(&p.methods[i].speedups(base))))
            .collect();
        let best = ups.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
        let all = ups.iter().map(|(l, s)| format!("{l}: {s:.2}×")).collect::<Vec<_>>().join(", ");
        let _ = writeln!(t, "| {e} | {k} | {} | {:.2}× | {all} |", best.0, best.1);
    }
    Some(t)
}

/// Everything `summary.md` shows.
#[derive(Clone, Debug)]
pub struct SummaryDoc<'a> {
    /// Heading.
    pub title: &'a str,
    /// The experiment's description.
    pub description: &'a str,
    /// Machine, commit, command.
    pub provenance: &'a Provenance,
    /// The experiment file's text.
    pub config: &'a str,
    /// The table rows.
    pub rows: &'a [SummaryRow],
    /// The best-resolution table, for resolution sweeps.
    pub best: Option<&'a str>,
    /// Plot stems.
    pub plots: &'a [String],
}

/// Writes `summary.md`.
pub fn write_summary_md(path: &Path, doc: &SummaryDoc) -> Result<()> {
    let SummaryDoc { title, description, provenance: prov, config, rows, best, plots } = doc;
    let mut f = std::fs::File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
    writeln!(f, "# {title}\n\n{description}\n")?;
    writeln!(
        f,
        "- date: {}\n- machine: {} ({} logical cores)\n- commit: {}\n- command: `{}`\n",
        prov.date, prov.cpu, prov.cores, prov.commit, prov.command
    )?;
    writeln!(
        f,
        "Methods were measured side by side in one process, in interleaved slices with rotating \
         order; speed-ups are paths/s over the baseline (the first method), median and range over \
         repeats. The lookup ratio is the baseline's density lookups per path over the method's: \
         the speed-up if lookups were the whole cost of a path, which bounds what the structure \
         can gain.\n"
    )?;
    writeln!(f, "{}", summary_table(rows))?;
    if let Some(b) = best {
        writeln!(f, "## Best grid resolution per (E, K)\n\n{b}")?;
    }
    if !plots.is_empty() {
        writeln!(f, "## Plots\n")?;
        for p in plots.iter() {
            writeln!(f, "![{p}]({p}.svg)\n")?;
        }
    }
    writeln!(f, "## Configuration\n\n```toml\n{}\n```", config.trim())?;
    Ok(())
}
