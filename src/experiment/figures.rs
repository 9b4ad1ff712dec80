//! The figures of a run: every plot its configuration asks for, drawn from the measured points
//! (line plots of paths or error vs time, speed-up bars, heat maps and lines over the E × K
//! grid, speed-up vs resolution).

use std::path::Path;

use anyhow::Result;

use super::config::{PlotKind, RunConfig};
use super::measure::{PointResult, SlicePoint, median};
use super::plot::{BarPlot, Heatmap, LinePlot, Series, save};

/// A label as a file-name fragment.
fn sanitize(label: &str) -> String {
    label.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect()
}

/// The file-name suffix of a sweep point.
fn point_name(p: Option<(f32, f32)>) -> String {
    p.map_or_else(String::new, |(e, k)| format!("-E{e}-K{k}"))
}

/// Draws the plots `cfg` asks for; returns their stems.
pub fn draw_plots(out: &Path, cfg: &RunConfig, results: &[PointResult]) -> Result<Vec<String>> {
    let mut stems = Vec::new();
    let mut emit = |stem: String, f: &dyn Fn(&Path, &str) -> Result<()>| -> Result<()> {
        f(out, &stem)?;
        stems.push(stem);
        Ok(())
    };
    let wants = |p: PlotKind| cfg.plots.contains(&p);
    // Mean over repeats of a per-slice quantity, per method, at one point.
    let curves = |p: &PointResult, y: &dyn Fn(&SlicePoint) -> f64| -> Vec<Series> {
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
        if wants(PlotKind::PathsVsTime) {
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
        if wants(PlotKind::Convergence) && cfg.reference_spp > 0 {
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
        if wants(PlotKind::SpeedupBars) {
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
        if sweep && wants(PlotKind::SpeedupHeatmap) {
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
        if sweep && wants(PlotKind::SpeedupLines) {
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
    if wants(PlotKind::Resolution) {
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
