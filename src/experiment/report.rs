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

/// `s` as one CSV field: quoted (RFC 4180) when it holds a comma, quote or line break — a method
/// label such as `grid-a@16,16,8` would otherwise split into three columns.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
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
                    csv_field(&m.method.label),
                    s.repeat,
                    s.slice,
                    s.seconds,
                    s.paths,
                    s.rmse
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
    /// Null collisions of the flights per real collision.
    pub nulls_per_real: f64,
    /// Per path: the flights' null collisions, lookups, segments.
    pub per_path: [f64; 3],
    /// Ratio tracking's tentative collisions per path (shadow rays' weight updates).
    pub shadow_points_per_path: f64,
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
                shadow_points_per_path: m.per_path(m.stats.shadow_points),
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
         lookups_per_path,segments_per_path,shadow_points_per_path,lookup_ratio,majorant_violations,bytes,\
         bytes_share_of_grid\n",
    );
    for r in rows {
        writeln!(
            out,
            "{},{},{},{:.1},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{},{},{:.5}",
            r.e,
            r.k,
            csv_field(&r.method),
            r.rate,
            r.speedup[0],
            r.speedup[1],
            r.speedup[2],
            r.nulls_per_real,
            r.per_path[0],
            r.per_path[1],
            r.per_path[2],
            r.shadow_points_per_path,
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
        "| E | K | method | paths/s | speed-up (median [min–max]) | nulls/real | nulls/path | lookups/path | segments/path | shadow pts/path | lookup ratio | violations | bytes (% grid) |\n\
         |---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {:.0} | {:.2}× [{:.2}–{:.2}] | {:.3} | {:.3} | {:.3} | {:.2} | {:.2} | {:.2}× | {} | {} ({:.2}%) |",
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
            r.shadow_points_per_path,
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
///
/// The sweep is every method after the baseline with the first one's structure and thinning
/// (one- or two-stage); it needs two resolutions at least, so one structure with and without
/// two-stage thinning at one resolution is not a sweep.
pub fn best_resolution_table(points: &[PointResult]) -> Option<String> {
    let first = points.first()?;
    let lead = &first.methods.get(1)?.method;
    let spec = lead.spec;
    let sweep: Vec<usize> = (1..first.methods.len())
        .filter(|&i| {
            let m = &first.methods[i].method;
            m.spec.kind == spec.kind && m.tracking == lead.tracking
        })
        .collect();
    if !sweep.iter().any(|&i| first.methods[i].method.spec.res != spec.res) {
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
         can gain. Nulls count the delta-tracked flights' null collisions only; the shadow rays' \
         ratio-tracking points are the shadow pts column.\n"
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::MethodSpec;
    use crate::experiment::measure::{MethodResult, SlicePoint};
    use crate::majorant::{MajorantKind, MajorantSpec};
    use crate::tracking::{TrackStats, TrackingOptions};

    /// A method measured over `rates.len()` repeats, two slices each.
    fn method(label: &str, spec: MajorantSpec, rates: &[f64], stats: TrackStats, paths: u64) -> MethodResult {
        let slices = (0..rates.len())
            .flat_map(|repeat| {
                (0..2).map(move |slice| SlicePoint {
                    repeat,
                    slice,
                    seconds: 0.5 * (slice + 1) as f64,
                    paths: 10 * (slice as u64 + 1),
                    rmse: f64::NAN,
                })
            })
            .collect();
        MethodResult {
            method: MethodSpec {
                label: label.into(),
                spec,
                tracking: TrackingOptions { two_stage: label.ends_with("+two-stage"), residual: false },
            },
            slices,
            rates: rates.to_vec(),
            stats,
            paths,
            bytes: 50,
            density_bytes: 1000,
            film: None,
        }
    }

    fn stats(null_collisions: u64, real_collisions: u64, lookups: u64, segments: u64) -> TrackStats {
        TrackStats { null_collisions, real_collisions, lookups, segments, ..TrackStats::default() }
    }

    fn grid_a(res: usize) -> MajorantSpec {
        MajorantSpec::new(MajorantKind::GridA).with_res([res; 3])
    }

    /// A baseline and one method whose every summary number is known by hand.
    fn point() -> PointResult {
        let global = MajorantSpec::new(MajorantKind::Global);
        PointResult {
            point: Some((2.5, 10.0)),
            methods: vec![
                method("global", global, &[100.0, 200.0, 100.0, 200.0], stats(600, 200, 1000, 300), 100),
                method("grid-a@16", grid_a(16), &[150.0, 500.0, 200.0, 600.0], stats(100, 50, 250, 400), 50),
            ],
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    /// Splits one CSV line into fields, honouring quotes.
    fn csv_fields(line: &str) -> Vec<String> {
        let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
        let mut chars = line.chars().peekable();
        while let Some(c) = chars.next() {
            match c {
                '"' if quoted && chars.peek() == Some(&'"') => {
                    field.push('"');
                    chars.next();
                }
                '"' => quoted = !quoted,
                ',' if !quoted => fields.push(std::mem::take(&mut field)),
                c => field.push(c),
            }
        }
        fields.push(field);
        fields
    }

    /// A scratch folder unique to this process and test, removed by the caller.
    fn scratch(test: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("kiri-report-{}-{test}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn summary_rows_by_hand() {
        let rows = summary_rows(&[point()]);
        assert_eq!(rows.len(), 2);
        let (base, a) = (&rows[0], &rows[1]);
        assert_eq!((base.e.as_str(), base.k.as_str(), base.method.as_str()), ("2.5", "10", "global"));
        assert_eq!(a.method, "grid-a@16");
        // The baseline against itself.
        assert_eq!(base.speedup, [1.0; 3]);
        assert!(close(base.lookup_ratio, 1.0));
        // Rates: median of an even count is the mean of the middle two.
        assert!(close(base.rate, 150.0), "{}", base.rate);
        assert!(close(a.rate, 350.0), "{}", a.rate);
        // Speed-ups repeat by repeat: 1.5, 2.5, 2, 3 → median 2.25, range 1.5–3.
        assert!(close(a.speedup[0], 2.25) && close(a.speedup[1], 1.5) && close(a.speedup[2], 3.0), "{a:?}");
        // 100 nulls / 50 reals; per path over 50 paths; lookups 10 vs 5 per path.
        assert!(close(a.nulls_per_real, 2.0) && close(base.nulls_per_real, 3.0));
        assert!(close(a.per_path[0], 2.0) && close(a.per_path[1], 5.0) && close(a.per_path[2], 8.0));
        assert!(close(base.per_path[1], 10.0));
        assert!(close(a.lookup_ratio, 2.0), "{}", a.lookup_ratio);
        assert_eq!((a.violations, a.bytes), (0, 50));
        assert!(close(a.bytes_share, 0.05));
    }

    #[test]
    fn summary_rows_of_the_scene_medium_and_empty_counters() {
        let mut p = point();
        p.point = None;
        p.methods[1].stats = TrackStats { majorant_violations: 3, ..TrackStats::default() };
        p.methods[1].paths = 0;
        let rows = summary_rows(&[p]);
        assert_eq!((rows[1].e.as_str(), rows[1].k.as_str()), ("scene", "scene"));
        // No real collisions and no paths: counts over a floor of 1, not NaN.
        assert_eq!(rows[1].nulls_per_real, 0.0);
        assert_eq!(rows[1].per_path, [0.0; 3]);
        assert_eq!(rows[1].violations, 3);
    }

    #[test]
    fn csv_headers_and_row_counts() {
        let dir = scratch("csv");
        let mut second = point();
        second.point = Some((5.0, 1.0));
        let points = [point(), second];

        let slices = dir.join("slices.csv");
        write_slices_csv(&slices, &points).unwrap();
        let text = std::fs::read_to_string(&slices).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "E,K,method,repeat,slice,seconds,paths,rmse");
        // 2 points × 2 methods × 4 repeats × 2 slices.
        assert_eq!(lines.len(), 1 + 2 * 2 * 4 * 2);
        assert!(lines[1..].iter().all(|l| csv_fields(l).len() == 8), "{text}");
        assert_eq!(csv_fields(lines[1])[..5], ["2.5", "10", "global", "0", "0"]);
        assert_eq!(csv_fields(lines.last().unwrap())[..5], ["5", "1", "grid-a@16", "3", "1"]);

        let summary = dir.join("summary.csv");
        let rows = summary_rows(&points);
        write_summary_csv(&summary, &rows).unwrap();
        let text = std::fs::read_to_string(&summary).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let header = csv_fields(lines[0]);
        assert_eq!(header.len(), 16);
        assert_eq!(header[..4], ["E", "K", "method", "paths_per_s"]);
        assert_eq!(header[11], "shadow_points_per_path");
        assert_eq!(header[15], "bytes_share_of_grid");
        assert_eq!(lines.len(), 1 + rows.len());
        let a = csv_fields(lines[2]);
        assert_eq!(a.len(), 16);
        assert_eq!(a[..5], ["2.5", "10", "grid-a@16", "350.0", "2.2500"]);
        assert_eq!([a[11].as_str(), a[12].as_str()], ["0.0000", "2.0000"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Regression: a label with a resolution per axis (`grid-a@16,16,8`, a valid method) used
    /// to be written bare and split into three CSV columns.
    #[test]
    fn csv_quotes_labels_with_commas() {
        let dir = scratch("quote");
        let mut p = point();
        p.methods[1].method.label = "grid-a@16,16,8".into();
        write_slices_csv(&dir.join("slices.csv"), std::slice::from_ref(&p)).unwrap();
        write_summary_csv(&dir.join("summary.csv"), &summary_rows(&[p])).unwrap();
        for (file, columns) in [("slices.csv", 8), ("summary.csv", 16)] {
            let text = std::fs::read_to_string(dir.join(file)).unwrap();
            let last = csv_fields(text.lines().last().unwrap());
            assert_eq!(last.len(), columns, "{file}: {text}");
            assert_eq!(last[2], "grid-a@16,16,8");
        }
        assert_eq!(csv_field("a\"b"), "\"a\"\"b\"");
        assert_eq!(csv_field("grid-b@8"), "grid-b@8");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn summary_table_has_a_row_per_method() {
        let rows = summary_rows(&[point()]);
        let t = summary_table(&rows);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 2 + rows.len());
        let columns = lines[0].matches('|').count();
        assert!(lines.iter().all(|l| l.matches('|').count() == columns), "{t}");
        assert_eq!(
            lines[3],
            "| 2.5 | 10 | grid-a@16 | 350 | 2.25× [1.50–3.00] | 2.000 | 2.000 | 5.000 | 8.00 | 0.00 | 2.00× | 0 | 50 (5.00%) |"
        );
    }

    #[test]
    fn summary_md_names_provenance_and_holds_the_table() {
        let dir = scratch("md");
        let prov = Provenance {
            cpu: "Test CPU 9000".into(),
            cores: 2,
            commit: "abc1234-dirty".into(),
            command: "kiri experiment fig.toml --quick".into(),
            date: "2026-01-02 03:04 UTC".into(),
        };
        let rows = summary_rows(&[point()]);
        let plots = vec!["speedup-bars-E2.5-K10".to_string()];
        let doc = SummaryDoc {
            title: "fig",
            description: "What it shows.",
            provenance: &prov,
            config: "name = \"fig\"\n\n",
            rows: &rows,
            best: Some("| best table |"),
            plots: &plots,
        };
        let path = dir.join("summary.md");
        write_summary_md(&path, &doc).unwrap();
        let md = std::fs::read_to_string(&path).unwrap();
        for want in [
            "# fig\n\nWhat it shows.\n",
            "- date: 2026-01-02 03:04 UTC\n",
            "- machine: Test CPU 9000 (2 logical cores)\n",
            "- commit: abc1234-dirty\n",
            "- command: `kiri experiment fig.toml --quick`\n",
            summary_table(&rows).as_str(),
            "## Best grid resolution per (E, K)\n\n| best table |",
            "![speedup-bars-E2.5-K10](speedup-bars-E2.5-K10.svg)",
            "## Configuration\n\n```toml\nname = \"fig\"\n```",
        ] {
            assert!(md.contains(want), "summary.md lacks {want:?}:\n{md}");
        }
        // Without a best table or plots, neither heading appears.
        let bare = SummaryDoc { best: None, plots: &[], ..doc };
        write_summary_md(&path, &bare).unwrap();
        let md = std::fs::read_to_string(&path).unwrap();
        assert!(!md.contains("## Best grid") && !md.contains("## Plots"), "{md}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn provenance_collects_something() {
        let p = Provenance::collect();
        assert!(p.cores >= 1);
        assert!(!p.cpu.is_empty() && !p.commit.is_empty());
        assert!(p.date.ends_with(" UTC"), "{}", p.date);
    }

    /// A point of a sweep: `specs` after a global baseline at rate 100, `rates` their rates.
    fn sweep_point(e: f32, specs: &[(&str, MajorantSpec)], rates: &[f64]) -> PointResult {
        let global = MajorantSpec::new(MajorantKind::Global);
        let mut methods = vec![method("global", global, &[100.0], TrackStats::default(), 1)];
        for (&(label, spec), &r) in specs.iter().zip(rates) {
            methods.push(method(label, spec, &[r], TrackStats::default(), 1));
        }
        PointResult { point: Some((e, 1.0)), methods }
    }

    #[test]
    fn best_resolution_table_picks_the_fastest_resolution() {
        let specs = [("grid-a@8", grid_a(8)), ("grid-a@16", grid_a(16)), ("grid-a@32", grid_a(32))];
        let points =
            [sweep_point(1.0, &specs, &[120.0, 150.0, 90.0]), sweep_point(5.0, &specs, &[80.0, 90.0, 200.0])];
        let t = best_resolution_table(&points).expect("a resolution sweep");
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 2 + points.len(), "{t}");
        assert_eq!(
            lines[2],
            "| 1 | 1 | grid-a@16 | 1.50× | grid-a@8: 1.20×, grid-a@16: 1.50×, grid-a@32: 0.90× |"
        );
        assert!(lines[3].starts_with("| 5 | 1 | grid-a@32 | 2.00× |"), "{t}");
    }

    #[test]
    fn best_resolution_table_keeps_only_the_swept_structure() {
        let grid_b = MajorantSpec::new(MajorantKind::GridB).with_res([16; 3]);
        let specs = [("grid-a@8", grid_a(8)), ("grid-b@16", grid_b), ("grid-a@32", grid_a(32))];
        let t = best_resolution_table(&[sweep_point(1.0, &specs, &[120.0, 500.0, 90.0])]).unwrap();
        assert!(t.contains("| grid-a@8 | 1.20× | grid-a@8: 1.20×, grid-a@32: 0.90× |"), "{t}");
        assert!(!t.contains("grid-b"), "{t}");
    }

    #[test]
    fn best_resolution_table_needs_a_sweep() {
        let grid_b = MajorantSpec::new(MajorantKind::GridB).with_res([16; 3]);
        assert_eq!(best_resolution_table(&[]), None);
        // The baseline alone, one method, or different structures: no sweep.
        assert_eq!(best_resolution_table(&[sweep_point(1.0, &[], &[])]), None);
        assert_eq!(best_resolution_table(&[sweep_point(1.0, &[("grid-a@16", grid_a(16))], &[150.0])]), None);
        let mixed = [("grid-a@16", grid_a(16)), ("grid-b@16", grid_b)];
        assert_eq!(best_resolution_table(&[sweep_point(1.0, &mixed, &[150.0, 160.0])]), None);
        // Regression: one structure with and without two-stage thinning at one resolution (the
        // two-stage experiment) was taken for a resolution sweep.
        let two = [("grid-a@16", grid_a(16)), ("grid-a@16+two-stage", grid_a(16))];
        assert_eq!(best_resolution_table(&[sweep_point(1.0, &two, &[150.0, 160.0])]), None);
    }
}
