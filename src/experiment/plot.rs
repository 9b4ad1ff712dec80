//! Plots as SVG and PNG. SVG text names `sans-serif` and is laid out by the viewer; PNG text
//! is drawn with the bundled DejaVu Sans (`assets/fonts/`), so no system font is needed.

use std::path::Path;
use std::sync::Once;

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

const SIZE: (u32, u32) = (900, 560);

/// One line of a line plot.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend label.
    pub name: String,
    /// (x, y) points, in order.
    pub points: Vec<(f64, f64)>,
}

/// A figure that can draw itself on any plotters backend.
pub trait Figure {
    /// Draws on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>;
}

/// Writes `fig` as `<dir>/<stem>.svg` and `<dir>/<stem>.png`.
pub fn save(fig: &impl Figure, dir: &Path, stem: &str) -> Result<()> {
    REGISTER.call_once(|| {
        // The only font the PNGs use; failure would only lose text, so it is not fatal.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
    let svg = dir.join(format!("{stem}.svg"));
    {
        let root = SVGBackend::new(&svg, SIZE).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(|e| anyhow!("{}: {e}", svg.display()))?;
    }
    let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(|e| anyhow!("{stem}.png: {e}"))?;
    }
    let png = dir.join(format!("{stem}.png"));
    image::RgbImage::from_raw(SIZE.0, SIZE.1, buf)
        .ok_or_else(|| anyhow!("plot buffer has the wrong size"))?
        .save(&png)
        .map_err(|e| anyhow!("{}: {e}", png.display()))
}

/// A tick label with about three significant digits.
fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-2..1e5).contains(&a) {
        format!("{v:.2e}")
    } else {
        let decimals = (2.0 - a.log10().floor()).max(0.0) as usize;
        format!("{v:.decimals$}")
    }
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

fn colour(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(0, 0, 0),
        RGBColor(214, 39, 40),
        RGBColor(31, 119, 180),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(140, 86, 75),
        RGBColor(23, 190, 207),
    ];
    C[i % C.len()]
}

/// A line plot; log axes plot log10 of the data and label the ticks with the values.
#[derive(Clone, Debug)]
pub struct LinePlot {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Log-scale x.
    pub log_x: bool,
    /// Log-scale y.
    pub log_y: bool,
}

fn range(vals: impl Iterator<Item = f64>, log: bool, from_zero: bool) -> std::ops::Range<f64> {
    let (mut lo, mut hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    if from_zero && !log {
        lo = lo.min(0.0);
    }
    if hi <= lo {
        hi = lo + 1.0;
    }
    let pad = 0.05 * (hi - lo);
    (lo - if from_zero && !log { 0.0 } else { pad })..(hi + pad)
}

impl Figure for LinePlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).map_err(err)?;
        let tx = |v: f64| if self.log_x { v.max(1e-300).log10() } else { v };
        let ty = |v: f64| if self.log_y { v.max(1e-300).log10() } else { v };
        let ok = |&(x, y): &(f64, f64)| {
            x.is_finite() && y.is_finite() && (!self.log_x || x > 0.0) && (!self.log_y || y > 0.0)
        };
        let pts: Vec<Vec<(f64, f64)>> = self
            .series
            .iter()
            .map(|s| s.points.iter().filter(|p| ok(p)).map(|&(x, y)| (tx(x), ty(y))).collect())
            .collect();
        let xr = range(pts.iter().flatten().map(|p| p.0), self.log_x, true);
        let yr = range(pts.iter().flatten().map(|p| p.1), self.log_y, true);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(80)
            .build_cartesian_2d(xr, yr)
            .map_err(err)?;
        let fmt = |log: bool| move |v: &f64| tick(if log { 10f64.powf(*v) } else { *v });
        let (fx, fy) = (fmt(self.log_x), fmt(self.log_y));
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        for (i, (s, p)) in self.series.iter().zip(&pts).enumerate() {
            let c = colour(i);
            chart
                .draw_series(LineSeries::new(p.iter().copied(), c.stroke_width(2)))
                .map_err(err)?
                .label(s.name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2)));
            chart.draw_series(p.iter().map(|&q| Circle::new(q, 3, c.filled()))).map_err(err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        Ok(())
    }
}

/// A heat map of values on a grid of labelled rows and columns, each cell annotated.
#[derive(Clone, Debug)]
pub struct Heatmap {
    /// Title.
    pub title: String,
    /// Row axis label.
    pub row_label: String,
    /// Column axis label.
    pub col_label: String,
    /// Row labels, bottom to top.
    pub rows: Vec<String>,
    /// Column labels, left to right.
    pub cols: Vec<String>,
    /// `values[row][col]`.
    pub values: Vec<Vec<f64>>,
}

/// A perceptually ordered ramp (dark blue → teal → yellow) for t in [0, 1].
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 4] = [
        (0.0, [48.0, 18.0, 99.0]),
        (0.35, [33.0, 120.0, 142.0]),
        (0.7, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let t = t.clamp(0.0, 1.0);
    let i = STOPS.iter().rposition(|s| s.0 <= t).unwrap_or(0).min(STOPS.len() - 2);
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let f = (t - a.0) / (b.0 - a.0);
    let c = |k: usize| (a.1[k] + f * (b.1[k] - a.1[k])) as u8;
    RGBColor(c(0), c(1), c(2))
}

impl Figure for Heatmap {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).map_err(err)?;
        let (nr, nc) = (self.rows.len(), self.cols.len());
        let vals = self.values.iter().flatten().copied().filter(|v| v.is_finite());
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        let span = if hi > lo { hi - lo } else { 1.0 };
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..nc as f64, 0.0..nr as f64)
            .map_err(err)?;
        let cols = self.cols.clone();
        let rows = self.rows.clone();
        let fx = move |v: &f64| cols.get(v.floor() as usize).cloned().unwrap_or_default();
        let fy = move |v: &f64| rows.get(v.floor() as usize).cloned().unwrap_or_default();
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&self.col_label)
            .y_desc(&self.row_label)
            .x_labels(2 * nc + 1)
            .y_labels(2 * nr + 1)
            .x_label_formatter(&|v| if (v.fract() - 0.5).abs() < 1e-6 { fx(v) } else { String::new() })
            .y_label_formatter(&|v| if (v.fract() - 0.5).abs() < 1e-6 { fy(v) } else { String::new() })
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        for (r, row) in self.values.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                let (x, y) = (c as f64, r as f64);
                let fill = if v.is_finite() { ramp((v - lo) / span) } else { RGBColor(200, 200, 200) };
                chart
                    .draw_series(std::iter::once(Rectangle::new([(x, y), (x + 1.0, y + 1.0)], fill.filled())))
                    .map_err(err)?;
                let ink = if v.is_finite() && (v - lo) / span > 0.55 { BLACK } else { WHITE };
                let style =
                    ("sans-serif", 18).into_font().color(&ink).pos(plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Center,
                    ));
                chart
                    .draw_series(std::iter::once(Text::new(format!("{v:.2}×"), (x + 0.5, y + 0.5), style)))
                    .map_err(err)?;
            }
        }
        Ok(())
    }
}

/// Bars with min–max whiskers.
#[derive(Clone, Debug)]
pub struct BarPlot {
    /// Title.
    pub title: String,
    /// y-axis label.
    pub y_label: String,
    /// (label, median, min, max) per bar.
    pub bars: Vec<(String, f64, f64, f64)>,
}

impl Figure for BarPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).map_err(err)?;
        let n = self.bars.len();
        let top =
            self.bars.iter().map(|b| b.3.max(b.1)).filter(|v| v.is_finite()).fold(1.0f64, f64::max) * 1.15;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..n as f64, 0.0..top)
            .map_err(err)?;
        let labels: Vec<String> = self.bars.iter().map(|b| b.0.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .y_desc(&self.y_label)
            .x_labels(2 * n + 1)
            .x_label_formatter(&|v| {
                if (v.fract() - 0.5).abs() < 1e-6 {
                    labels.get(v.floor() as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        for (i, (_, mid, lo, hi)) in self.bars.iter().enumerate() {
            let x = i as f64;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x + 0.2, 0.0), (x + 0.8, *mid)],
                    colour(i).mix(0.75).filled(),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x + 0.5, *lo), (x + 0.5, *hi)],
                    BLACK.stroke_width(2),
                )))
                .map_err(err)?;
            let style =
                ("sans-serif", 16).into_font().color(&BLACK).pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Bottom,
                ));
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{mid:.2}×"),
                    (x + 0.5, hi.max(*mid) + 0.02 * top),
                    style,
                )))
                .map_err(err)?;
        }
        // The baseline at 1×.
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(0.0, 1.0), (n as f64, 1.0)], BLACK.mix(0.5))))
            .map_err(err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scratch folder unique to this process and test, removed by the caller.
    fn scratch(test: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("kiri-plot-{}-{test}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Asserts that `<dir>/<stem>.svg` is a whole SVG document showing `text`, and that
    /// `<dir>/<stem>.png` decodes to SIZE and is not blank.
    fn assert_written(dir: &Path, stem: &str, text: &str) {
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{stem}.svg: {svg}");
        assert!(svg.contains(text), "{stem}.svg lacks {text:?}");
        let png = image::open(dir.join(format!("{stem}.png"))).unwrap().to_rgb8();
        assert_eq!(png.dimensions(), SIZE, "{stem}.png");
        // A white background with something drawn on it.
        assert!(png.pixels().any(|p| p.0 != [255; 3]), "{stem}.png is blank");
    }

    fn line(series: Vec<Series>, log_x: bool, log_y: bool) -> LinePlot {
        LinePlot {
            title: "Line title".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series,
            log_x,
            log_y,
        }
    }

    fn series(name: &str, points: &[(f64, f64)]) -> Series {
        Series { name: name.into(), points: points.to_vec() }
    }

    fn heatmap(rows: usize, cols: usize, value: impl Fn(usize, usize) -> f64) -> Heatmap {
        Heatmap {
            title: "Heat title".into(),
            row_label: "E".into(),
            col_label: "K".into(),
            rows: (0..rows).map(|r| format!("r{r}")).collect(),
            cols: (0..cols).map(|c| format!("c{c}")).collect(),
            values: (0..rows).map(|r| (0..cols).map(|c| value(r, c)).collect()).collect(),
        }
    }

    fn bars(values: &[(f64, f64, f64)]) -> BarPlot {
        BarPlot {
            title: "Bar title".into(),
            y_label: "speed-up".into(),
            bars: values.iter().enumerate().map(|(i, &(m, lo, hi))| (format!("m{i}"), m, lo, hi)).collect(),
        }
    }

    #[test]
    fn every_plot_kind_writes_svg_and_png() {
        let dir = scratch("kinds");
        let a = series("grid-a", &[(0.5, 10.0), (1.0, 25.0), (2.0, 70.0)]);
        let b = series("global", &[(0.5, 8.0), (1.5, 20.0), (2.5, 40.0)]);
        save(&line(vec![a.clone(), b.clone()], false, false), &dir, "line").unwrap();
        assert_written(&dir, "line", "Line title");
        save(&line(vec![a, b], true, true), &dir, "log").unwrap();
        assert_written(&dir, "log", "Line title");
        save(&bars(&[(1.2, 1.1, 1.4), (2.5, 2.0, 3.1), (0.8, 0.7, 0.9)]), &dir, "bars").unwrap();
        assert_written(&dir, "bars", "2.50×");
        save(&heatmap(2, 3, |r, c| (r * 3 + c) as f64 * 0.5), &dir, "heat").unwrap();
        assert_written(&dir, "heat", "2.50×");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn nan_and_non_positive_values_are_left_out_or_greyed() {
        let dir = scratch("nan");
        // NaN, infinities, and (on log axes) zero and negative values are skipped.
        let pts = [(1.0, f64::NAN), (2.0, 0.0), (3.0, -1.0), (f64::INFINITY, 2.0), (4.0, 3.0), (5.0, 9.0)];
        save(&line(vec![series("rmse", &pts)], false, true), &dir, "log-nan").unwrap();
        assert_written(&dir, "log-nan", "rmse");
        save(&line(vec![series("rmse", &pts)], false, false), &dir, "lin-nan").unwrap();
        assert_written(&dir, "lin-nan", "rmse");
        // A heat map cell without a value (a point that was not measured) is grey.
        save(&heatmap(2, 2, |r, c| if r == c { f64::NAN } else { 1.5 }), &dir, "heat-nan").unwrap();
        assert_written(&dir, "heat-nan", "1.50×");
        let png = image::open(dir.join("heat-nan.png")).unwrap().to_rgb8();
        assert!(png.pixels().any(|p| p.0 == [200; 3]), "no grey cell");
        save(&bars(&[(f64::NAN, f64::NAN, f64::NAN), (1.5, 1.2, 1.8)]), &dir, "bars-nan").unwrap();
        assert_written(&dir, "bars-nan", "1.50×");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Saves `fig` as `stem`: a valid plot or an error is fine; returns false if it panicked.
    fn saves_or_errs(fig: &impl Figure, dir: &Path, stem: &str) -> bool {
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| save(fig, dir, stem))) {
            Ok(Ok(())) => assert_written(dir, stem, "title"),
            Ok(Err(e)) => eprintln!("{stem}: error {e}"),
            Err(_) => return false,
        }
        true
    }

    /// Degenerate inputs must give an error or a valid plot, never a panic.
    #[test]
    fn degenerate_inputs_do_not_panic() {
        let dir = scratch("degenerate");
        let nan = f64::NAN;
        let lines = [
            ("line-no-series", line(vec![], false, false)),
            ("line-empty-series", line(vec![series("a", &[])], true, true)),
            ("line-one-point", line(vec![series("a", &[(1.0, 2.0)])], false, false)),
            ("line-one-point-log", line(vec![series("a", &[(1.0, 2.0)])], true, true)),
            ("line-constant", line(vec![series("a", &[(0.0, 0.0), (0.0, 0.0)])], false, false)),
            ("line-all-nan", line(vec![series("a", &[(nan, nan), (1.0, nan)])], false, false)),
            ("line-log-all-non-positive", line(vec![series("a", &[(-1.0, 0.0), (0.0, -3.0)])], true, true)),
            ("line-huge-range", line(vec![series("a", &[(1e-300, 1e-300), (1e300, 1e300)])], true, true)),
        ];
        let bar_plots = [
            ("bars-none", bars(&[])),
            ("bars-one", bars(&[(1.5, 1.5, 1.5)])),
            ("bars-all-nan", bars(&[(nan, nan, nan), (nan, nan, nan)])),
            ("bars-zero", bars(&[(0.0, 0.0, 0.0)])),
        ];
        let heatmaps = [
            ("heat-empty", heatmap(0, 0, |_, _| 1.0)),
            ("heat-one-cell", heatmap(1, 1, |_, _| 2.0)),
            ("heat-all-nan", heatmap(2, 3, |_, _| nan)),
            ("heat-constant", heatmap(3, 2, |_, _| 1.0)),
        ];
        let mut panicked = Vec::new();
        panicked.extend(lines.iter().filter(|(stem, fig)| !saves_or_errs(fig, &dir, stem)).map(|c| c.0));
        panicked.extend(bar_plots.iter().filter(|(stem, fig)| !saves_or_errs(fig, &dir, stem)).map(|c| c.0));
        panicked.extend(heatmaps.iter().filter(|(stem, fig)| !saves_or_errs(fig, &dir, stem)).map(|c| c.0));
        assert!(panicked.is_empty(), "plotting panicked on {panicked:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn ticks_have_about_three_significant_digits() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(1234.5), "1234");
        assert_eq!(tick(1.5), "1.50");
        assert_eq!(tick(0.0123), "0.0123");
        assert_eq!(tick(-25.0), "-25.0");
        assert_eq!(tick(1e-3), "1.00e-3");
        assert_eq!(tick(2.5e6), "2.50e6");
    }

    #[test]
    fn ranges_pad_and_start_at_zero() {
        assert_eq!(range(std::iter::empty(), false, true), 0.0..1.0);
        assert_eq!(range([f64::NAN].into_iter(), false, true), 0.0..1.0);
        // From zero on a linear axis: no padding below 0, 5% above.
        let r = range([2.0, 10.0].into_iter(), false, true);
        assert_eq!(r.start, 0.0);
        assert!((r.end - 10.5).abs() < 1e-12, "{r:?}");
        // A single value gets a unit span.
        let r = range([3.0].into_iter(), true, true);
        assert!(r.start < 3.0 && r.end > 4.0, "{r:?}");
    }

    #[test]
    fn the_ramp_runs_from_dark_blue_to_yellow() {
        assert_eq!(ramp(0.0), RGBColor(48, 18, 99));
        assert_eq!(ramp(1.0), RGBColor(253, 231, 37));
        assert_eq!(ramp(0.35), RGBColor(33, 120, 142));
        assert_eq!(ramp(-1.0), ramp(0.0));
        assert_eq!(ramp(2.0), ramp(1.0));
    }
}

/// One labelled image of a sheet: linear RGB, row-major from the top-left.
#[derive(Clone, Debug)]
pub struct Panel {
    /// The label drawn above it.
    pub label: String,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// The pixels.
    pub pixels: Vec<crate::color::Rgb>,
}

/// Writes `panels` side by side, each scaled up by a whole factor to about 300 pixels wide and
/// tone-mapped as the renderer's PNGs are (sRGB, `exposure` stops), with its label above it and
/// `title` on top, as `<dir>/<stem>.png`. People judge equal-time quality by looking.
pub fn save_sheet(dir: &Path, stem: &str, title: &str, panels: &[Panel], exposure: f32) -> Result<()> {
    REGISTER.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
    let (pw, ph) = panels.iter().fold((1, 1), |(w, h), p| (w.max(p.width), h.max(p.height)));
    let zoom = (300 / pw).max(1);
    let (cell_w, cell_h) = ((pw * zoom) as u32 + 20, (ph * zoom) as u32 + 50);
    let size = (cell_w * panels.len().max(1) as u32 + 20, cell_h + 50);
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{stem}: {e}"))?;
        let font = ("sans-serif", 20).into_font();
        root.draw(&Text::new(title.to_string(), (20, 12), font.clone()))
            .map_err(|e| anyhow!("{stem}: {e}"))?;
        let gain = exposure.exp2();
        for (i, p) in panels.iter().enumerate() {
            let x0 = 20 + i as i32 * cell_w as i32;
            let y0 = 90;
            root.draw(&Text::new(p.label.clone(), (x0, y0 - 30), ("sans-serif", 16).into_font()))
                .map_err(|e| anyhow!("{stem}: {e}"))?;
            for (k, c) in p.pixels.iter().enumerate() {
                let c = *c * gain;
                let colour = RGBColor(
                    crate::image_io::srgb8(c.x),
                    crate::image_io::srgb8(c.y),
                    crate::image_io::srgb8(c.z),
                );
                let (x, y) = ((k % p.width * zoom) as i32 + x0, (k / p.width * zoom) as i32 + y0);
                root.draw(&Rectangle::new([(x, y), (x + zoom as i32, y + zoom as i32)], colour.filled()))
                    .map_err(|e| anyhow!("{stem}: {e}"))?;
            }
        }
        root.present().map_err(|e| anyhow!("{stem}.png: {e}"))?;
    }
    let png = dir.join(format!("{stem}.png"));
    image::RgbImage::from_raw(size.0, size.1, buf)
        .ok_or_else(|| anyhow!("sheet buffer has the wrong size"))?
        .save(&png)
        .map_err(|e| anyhow!("{}: {e}", png.display()))
}

#[cfg(test)]
mod sheet_tests {
    use super::*;
    use crate::color::Rgb;

    #[test]
    fn a_sheet_is_one_png_with_every_panel_scaled_up() {
        let dir = std::env::temp_dir().join(format!("kiri-sheet-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let panel = |label: &str, v: f32| Panel {
            label: label.into(),
            width: 10,
            height: 6,
            pixels: vec![Rgb::splat(v); 60],
        };
        let panels = [panel("dark", 0.0), panel("bright", 1.0), panel("nan", f32::NAN)];
        save_sheet(&dir, "sheet", "title", &panels, 0.0).unwrap();
        let img = image::open(dir.join("sheet.png")).unwrap().to_rgb8();
        // 300 / 10 = 30× zoom: cells of 320 × 230 pixels, 20 px margin, 50 px title.
        assert_eq!(img.dimensions(), (3 * 320 + 20, 230 + 50));
        // The second panel's pixels are white, the first's black (after its label row).
        assert_eq!(img.get_pixel(20 + 320 + 5, 95).0, [255, 255, 255]);
        assert_eq!(img.get_pixel(25, 95).0, [0, 0, 0]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
