//! `kiri experiment <file>`: run an experiment configuration and write its dated run folder
//! (raw CSV, summary table, SVG and PNG plots). `--quick` applies the file's `[quick]` sizes.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use crate::experiment::config::RunConfig;
use crate::experiment::measure::{median, slice_bar};
use crate::experiment::plot::{BarPlot, Heatmap, LinePlot, Series, save};
use crate::experiment::report::{
    Provenance, SummaryDoc, best_resolution_table, summary_rows, summary_table, write_slices_csv,
    write_summary_csv, write_summary_md,
};
use crate::experiment::{ExperimentFile, MethodSpec, PointResult, measure_point};
use crate::integrator::render::Renderer;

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

fn sanitize(label: &str) -> String {
    label.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect()
}

fn point_name(p: Option<(f32, f32)>) -> String {
    p.map_or_else(String::new, |(e, k)| format!("-E{e}-K{k}"))
}

/// Runs the subcommand.
pub fn run(args: ExperimentArgs) -> Result<()> {
    let exp = ExperimentFile::load(&args.file)?;
    let cfg = exp.run_config(args.quick).with_context(|| format!("experiment {}", args.file.display()))?;
    let methods = cfg.methods().with_context(|| format!("experiment {}", args.file.display()))?;
    let reference = MethodSpec::parse(&cfg.reference)?;
    let (base, scene_dir) = exp.base_scene(&args.file)?;
    let prov = Provenance::collect();
    let out = args.out.clone().unwrap_or_else(|| {
        let dir = args.file.parent().unwrap_or(Path::new(".")).join("runs");
        let stamp = chrono::Utc::now().format("%Y-%m-%d-%H%M");
        dir.join(format!("{stamp}-{}{}", exp.name, if args.quick { "-quick" } else { "" }))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;

    let points = cfg.points();
    let bar = slice_bar((points.len() * cfg.repeats * cfg.slices * methods.len()) as u64);
    let mut results = Vec::new();
    for point in &points {
        let file = cfg.scene_for(&base, *point)?;
        let loaded = file.build(&scene_dir).context("experiment scene")?;
        bar.set_message(point.map_or("scene".into(), |(e, k)| format!("E={e} K={k}")));
        let reference_film = if cfg.reference_spp > 0 {
            let scene = loaded.scene.with_majorant(reference.spec).map_err(anyhow::Error::msg)?;
            let mut s = loaded.settings;
            s.seed = s.seed.wrapping_add(1_000_003);
            let mut r = Renderer::new(&scene, &s);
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
        results.push(result);
    }
    bar.finish_and_clear();

    let rows = summary_rows(&results);
    write_slices_csv(&out.join("slices.csv"), &results)?;
    write_summary_csv(&out.join("summary.csv"), &rows)?;
    let plots = draw_plots(&out, &cfg, &results)?;
    let best = best_resolution_table(&results);
    let config = std::fs::read_to_string(&args.file).unwrap_or_default();
    let title = format!("{}{}", exp.name, if args.quick { " (quick)" } else { "" });
    let doc = SummaryDoc {
        title: &title,
        description: &exp.description,
        provenance: &prov,
        config: &config,
        rows: &rows,
        best: best.as_deref(),
        plots: &plots,
    };
    write_summary_md(&out.join("summary.md"), &doc)?;
    println!("{}", summary_table(&rows));
    if let Some(b) = best {
        println!("{b}");
    }
    println!("machine: {} ({} cores), commit {}", prov.cpu, prov.cores, prov.commit);
    println!("wrote {}", std::fs::canonicalize(&out).unwrap_or(out).display());
    Ok(())
}

/// Draws the plots `cfg` asks for; returns their stems.
fn draw_plots(out: &Path, cfg: &RunConfig, results: &[PointResult]) -> Result<Vec<String>> {
    let mut stems = Vec::new();
    let mut emit = |stem: String, f: &dyn Fn(&Path, &str) -> Result<()>| -> Result<()> {
        f(out, &stem)?;
        stems.push(stem);
        Ok(())
    };
    let wants = |p: &str| cfg.plots.iter().any(|q| q == p);
    // Mean over repeats of a per-slice quantity, per method, at one point.
    let curves =
        |p: &PointResult, y: &dyn Fn(&crate::experiment::measure::SlicePoint) -> f64| -> Vec<Series> {
            p.methods
                .iter()
                .map(|m| {
                    let pts = (0..cfg.slices)
                        .map(|s| {
                            let at: Vec<_> = m.slices.iter().filter(|q| q.slice == s).collect();
                            let n = at.len().max(1) as f64;
                            (
                                at.iter().map(|q| q.seconds).sum::<f64>() / n,
                                at.iter().map(|q| y(q)).sum::<f64>() / n,
                            )
                        })
                        .collect();
                    Series { name: m.method.label.clone(), points: pts }
                })
                .collect()
        };
    for p in results {
        let pn = point_name(p.point);
        if wants("paths-vs-time") {
            let plot = LinePlot {
                title: format!("Constructed light paths vs render time{}", pn.replace('-', " ")),
                x_label: "render time (s, each method's own)".into(),
                y_label: "light paths".into(),
                series: curves(p, &|q| q.paths as f64),
                log_x: false,
                log_y: false,
            };
            emit(format!("paths-vs-time{pn}"), &|d, s| save(&plot, d, s))?;
        }
        if wants("convergence") && cfg.reference_spp > 0 {
            let plot = LinePlot {
                title: format!("RMSE vs the reference{}", pn.replace('-', " ")),
                x_label: "render time (s)".into(),
                y_label: "RMSE".into(),
                series: curves(p, &|q| q.rmse),
                log_x: true,
                log_y: true,
            };
            emit(format!("convergence{pn}"), &|d, s| save(&plot, d, s))?;
        }
        if wants("speedup-bars") {
            let base = &p.methods[0];
            let bars = p.methods[1..]
                .iter()
                .map(|m| {
                    let s = m.speedups(base);
                    let lo = s.iter().copied().fold(f64::INFINITY, f64::min);
                    let hi = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    (m.method.label.clone(), median(&s), lo, hi)
                })
                .collect();
            let plot = BarPlot {
                title: format!("Speed-up over {}{}", base.method.label, pn.replace('-', " ")),
                y_label: "paths/s ÷ baseline paths/s".into(),
                bars,
            };
            emit(format!("speedup-bars{pn}"), &|d, s| save(&plot, d, s))?;
        }
    }
    let sweep = !cfg.e.is_empty();
    let speedup_at = |e: f32, k: f32, mi: usize| -> f64 {
        results
            .iter()
            .find(|p| p.point == Some((e, k)))
            .map_or(f64::NAN, |p| median(&p.methods[mi].speedups(&p.methods[0])))
    };
    let n_methods = results.first().map_or(0, |p| p.methods.len());
    for mi in 1..n_methods {
        let label = results[0].methods[mi].method.label.clone();
        let base = results[0].methods[0].method.label.clone();
        if sweep && wants("speedup-heatmap") {
            let plot = Heatmap {
                title: format!("Speed-up of {label} over {base}"),
                row_label: "E (contrast)".into(),
                col_label: "K (density)".into(),
                rows: cfg.e.iter().map(|e| format!("{e}")).collect(),
                cols: cfg.k.iter().map(|k| format!("{k}")).collect(),
                values: cfg
                    .e
                    .iter()
                    .map(|&e| cfg.k.iter().map(|&k| speedup_at(e, k, mi)).collect())
                    .collect(),
            };
            emit(format!("speedup-heatmap-{}", sanitize(&label)), &|d, s| save(&plot, d, s))?;
        }
        if sweep && wants("speedup-lines") {
            let series = cfg
                .e
                .iter()
                .map(|&e| Series {
                    name: format!("E = {e}"),
                    points: cfg.k.iter().map(|&k| (k as f64, speedup_at(e, k, mi))).collect(),
                })
                .collect();
            let plot = LinePlot {
                title: format!("Speed-up of {label} over {base} vs K"),
                x_label: "K (density)".into(),
                y_label: "speed-up".into(),
                series,
                log_x: false,
                log_y: false,
            };
            emit(format!("speedup-lines-{}", sanitize(&label)), &|d, s| save(&plot, d, s))?;
        }
    }
    if wants("resolution") {
        let series = results
            .iter()
            .map(|p| Series {
                name: p.point.map_or("scene".into(), |(e, k)| format!("E={e} K={k}")),
                points: p.methods[1..]
                    .iter()
                    .map(|m| (m.method.spec.res[0] as f64, median(&m.speedups(&p.methods[0]))))
                    .collect(),
            })
            .collect();
        let plot = LinePlot {
            title: "Speed-up vs majorant grid resolution".into(),
            x_label: "cells per axis".into(),
            y_label: "speed-up over the baseline".into(),
            series,
            log_x: true,
            log_y: false,
        };
        emit("resolution".into(), &|d, s| save(&plot, d, s))?;
    }
    Ok(stems)
}
