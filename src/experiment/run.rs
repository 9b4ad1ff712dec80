//! One run of an experiment file: for every point of the sweep, the optional reference render
//! and the side-by-side measurement of every method; then the run folder — raw CSV, summary,
//! plots.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::density::DensityField;
use crate::film::Film;
use crate::integrator::{RenderSettings, Renderer};
use crate::majorant::{MajorantKind, MajorantSpec};
use crate::scene::Scene;
use crate::tracking::{Medium, TrackedMedium};

use super::config::{ExperimentFile, MethodSpec, PlotKind};
use super::figures::draw_plots;
use super::frameworks::{difference_table, run_frameworks};
use super::measure::{PointResult, measure_point, slice_bar};
use super::plot::{Panel, save_sheet};
use super::report::{
    Provenance, SummaryDoc, best_resolution_table, summary_rows, summary_table, write_slices_csv,
    write_summary_csv, write_summary_md,
};

/// Offset of the reference render's seed from the measured renders', so that its noise is
/// independent of theirs.
const REFERENCE_SEED_OFFSET: u64 = 1_000_003;

/// What a finished run wrote and found.
#[derive(Debug)]
pub struct RunOutcome {
    /// The run folder.
    pub out: PathBuf,
    /// The summary table, as printed.
    pub table: String,
    /// The best-resolution table, for resolution sweeps.
    pub best: Option<String>,
    /// Where and on what it ran.
    pub provenance: Provenance,
    /// Every point's measurements.
    pub points: Vec<PointResult>,
}

/// The default run folder: `runs/<date>-<name>[-quick]` beside the experiment file.
pub fn default_out_dir(experiment_path: &Path, name: &str, quick: bool) -> PathBuf {
    let dir = experiment_path.parent().unwrap_or(Path::new(".")).join("runs");
    let stamp = chrono::Utc::now().format("%Y-%m-%d-%H%M");
    dir.join(format!("{stamp}-{name}{}", if quick { "-quick" } else { "" }))
}

/// Runs the experiment file at `path` (with its `[quick]` sizes when `quick`) and writes its
/// run folder `out`.
pub fn run_experiment(path: &Path, quick: bool, out: &Path) -> Result<RunOutcome> {
    let exp = ExperimentFile::load(path)?;
    let what = || format!("experiment {}", path.display());
    let cfg = exp.run_config(quick).with_context(what)?;
    let methods = cfg.methods().with_context(what)?;
    let reference = MethodSpec::parse(&cfg.reference).context("reference")?;
    let base = exp.base_scene(path).with_context(what)?;
    let provenance = Provenance::collect();
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    if !exp.framework.is_empty() {
        return run_framework_comparison(path, &exp, quick, out, provenance);
    }

    let points = cfg.points();
    let mut sheets = Vec::new();
    let bar = slice_bar((points.len() * cfg.repeats * cfg.slices * methods.len()) as u64);
    let mut results = Vec::new();
    for point in &points {
        let loaded = cfg.scene_for(&base, *point)?.build()?;
        bar.set_message(point.map_or("scene".into(), |(e, k)| format!("E={e} K={k}")));
        let reference_film = if cfg.reference_spp > 0 {
            let scene = loaded.scene.with_majorant(reference.spec)?.with_tracking(reference.tracking);
            let mut settings = loaded.settings;
            settings.seed = settings.seed.wrapping_add(REFERENCE_SEED_OFFSET);
            let mut r = Renderer::new(&scene, &settings);
            for _ in 0..cfg.reference_spp {
                r.pass();
            }
            Some(r.finish().0)
        } else {
            None
        };
        let mut result =
            measure_point(&loaded.scene, &loaded.settings, &methods, &cfg, reference_film.as_ref(), &bar)?;
        result.point = *point;
        if let (true, Some(reference)) = (cfg.plots.contains(&PlotKind::ImageSheet), &reference_film) {
            let stem =
                format!("image-sheet{}", point.map_or_else(String::new, |(e, k)| format!("-E{e}-K{k}")));
            write_sheet(out, &stem, &loaded.scene, &loaded.settings, &result, reference, cfg.reference_spp)?;
            sheets.push(stem);
        }
        results.push(result);
    }
    bar.finish_and_clear();

    let rows = summary_rows(&results);
    write_slices_csv(&out.join("slices.csv"), &results)?;
    write_summary_csv(&out.join("summary.csv"), &rows)?;
    let mut plots = draw_plots(out, &cfg, &results)?;
    plots.extend(sheets);
    let best = best_resolution_table(&results);
    let config = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let title = format!("{}{}", exp.name, if quick { " (quick)" } else { "" });
    let doc = SummaryDoc {
        title: &title,
        description: &exp.description,
        provenance: &provenance,
        config: &config,
        rows: &rows,
        best: best.as_deref(),
        plots: &plots,
    };
    write_summary_md(&out.join("summary.md"), &doc)?;
    Ok(RunOutcome { out: out.to_path_buf(), table: summary_table(&rows), best, provenance, points: results })
}

/// A run with `[[framework]]` variants: every base scene under every variant and structure
/// ([`run_frameworks`]), the same CSV and summary as any run, and the differences between
/// matched variants in the summary.
fn run_framework_comparison(
    path: &Path,
    exp: &ExperimentFile,
    quick: bool,
    out: &Path,
    provenance: Provenance,
) -> Result<RunOutcome> {
    let what = || format!("experiment {}", path.display());
    let cfg = exp.run_config(quick).with_context(what)?;
    if !cfg.e.is_empty() {
        anyhow::bail!("{}: [[framework]] variants run the scenes' own media: no E/K sweep", what());
    }
    let methods = cfg.methods().with_context(what)?;
    let scenes = exp.base_scenes(path).with_context(what)?;
    let outcome = run_frameworks(out, &scenes, &exp.framework, &cfg, &methods).with_context(what)?;
    let rows = summary_rows(&outcome.points);
    write_slices_csv(&out.join("slices.csv"), &outcome.points)?;
    write_summary_csv(&out.join("summary.csv"), &rows)?;
    let differences = difference_table(&outcome.differences);
    std::fs::write(out.join("differences.md"), &differences)
        .with_context(|| format!("cannot write {}", out.join("differences.md").display()))?;
    let config = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let title = format!("{}{}", exp.name, if quick { " (quick)" } else { "" });
    let description = format!(
        "{}\n\n## Differences between matched variants\n\nThe first structure's image of each \
         variant (its last repeat); z in the images' own standard errors.\n\n{differences}",
        exp.description
    );
    let doc = SummaryDoc {
        title: &title,
        description: &description,
        provenance: &provenance,
        config: &config,
        rows: &rows,
        best: None,
        plots: &outcome.plots,
    };
    write_summary_md(&out.join("summary.md"), &doc)?;
    let table = format!("{}\n{differences}", summary_table(&rows));
    Ok(RunOutcome { out: out.to_path_buf(), table, best: None, provenance, points: outcome.points })
}

/// The seed paper's Fig. 3 for one point: the scene without its medium, every method's image
/// after the same render time (its last repeat), and the reference — one labelled PNG sheet,
/// and each image as an EXR beside it (`<stem>-<label>.exr`).
fn write_sheet(
    out: &Path,
    stem: &str,
    scene: &Scene,
    settings: &RenderSettings,
    point: &PointResult,
    reference: &Film,
    reference_spp: u32,
) -> Result<()> {
    let mut bare = scene.clone();
    for sm in &mut bare.media {
        let m = &sm.tracked.flights;
        let empty = DensityField::constant(m.field().bounds(), 0.0)?;
        let medium =
            Medium::new(empty, m.model(), m.first_flight(), MajorantSpec::new(MajorantKind::Global))?
                .placed(m.frame());
        sm.tracked = TrackedMedium::around(medium);
    }
    let mut r = Renderer::new(&bare, settings);
    for _ in 0..16 {
        r.pass();
    }
    let no_medium = r.finish().0;
    let mut images: Vec<(String, &Film)> = vec![("no medium".into(), &no_medium)];
    for method in &point.methods {
        if let Some(film) = &method.film {
            let seconds = method.slices.last().map_or(0.0, |s| s.seconds);
            images.push((format!("{} ({seconds:.1} s, {} spp)", method.method.label, film_spp(film)), film));
        }
    }
    images.push((format!("reference ({reference_spp} spp)"), reference));
    let mut panels = Vec::new();
    for (label, film) in images {
        let name: String = label
            .split(" (")
            .next()
            .unwrap_or("image")
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' })
            .collect();
        film.write_exr(&out.join(format!("{stem}-{name}.exr")))?;
        panels.push(Panel {
            label,
            width: film.width as usize,
            height: film.height as usize,
            pixels: film.means(),
        });
    }
    let title = "Equal-time renders beside the scene without the medium and the reference";
    save_sheet(out, stem, title, &panels, 0.0)
}

/// Samples per pixel a film holds (every pixel has the same count).
fn film_spp(film: &Film) -> u64 {
    film.pixels.first().map_or(0, |p| p.count())
}
