//! Side-by-side measurement: every method renders the same scene in one process, in short
//! slices of a few passes, interleaved — and the order within each slice rotates — so that
//! machine drift (other load, frequency changes) hits every method alike and cancels in the
//! ratios. Repeats start fresh renders with other seeds; ratios are reported over them.

use std::time::Instant;

use anyhow::{Result, anyhow};
use indicatif::{ProgressBar, ProgressStyle};

use crate::film::Film;
use crate::integrator::{RenderSettings, Renderer};
use crate::scene::Scene;
use crate::tracking::TrackStats;

use super::MethodSpec;
use super::config::RunConfig;

/// One measured point of a method's curve: after `slice` slices of `repeat`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlicePoint {
    /// Repeat index.
    pub repeat: usize,
    /// Slice index within the repeat.
    pub slice: usize,
    /// The method's own cumulative render time in this repeat, seconds.
    pub seconds: f64,
    /// Cumulative light paths constructed in this repeat.
    pub paths: u64,
    /// RMSE against the reference image (NaN without a reference).
    pub rmse: f64,
}

/// A method's measurements at one point.
#[derive(Clone, Debug)]
pub struct MethodResult {
    /// The method.
    pub method: MethodSpec,
    /// Every slice of every repeat.
    pub slices: Vec<SlicePoint>,
    /// Paths per second of each repeat.
    pub rates: Vec<f64>,
    /// Counters over all repeats.
    pub stats: TrackStats,
    /// Paths over all repeats.
    pub paths: u64,
    /// Bytes of the majorant structure.
    pub bytes: usize,
    /// Bytes of the density grid.
    pub density_bytes: usize,
}

impl MethodResult {
    /// Median paths per second over repeats.
    pub fn rate(&self) -> f64 {
        median(&self.rates)
    }

    /// Speed-ups over `baseline`, repeat by repeat (each ratio from one interleaved run).
    pub fn speedups(&self, baseline: &MethodResult) -> Vec<f64> {
        self.rates.iter().zip(&baseline.rates).map(|(a, b)| a / b).collect()
    }

    /// Null collisions per real collision: the limit of a perfect majorant is 0.
    pub fn nulls_per_real(&self) -> f64 {
        self.stats.null_collisions as f64 / self.stats.real_collisions.max(1) as f64
    }

    /// A counter per path.
    pub fn per_path(&self, x: u64) -> f64 {
        x as f64 / self.paths.max(1) as f64
    }
}

/// All methods at one point of the sweep.
#[derive(Clone, Debug)]
pub struct PointResult {
    /// (E, K), or None for the scene's own medium.
    pub point: Option<(f32, f32)>,
    /// Per method, baseline first.
    pub methods: Vec<MethodResult>,
}

/// Measures `methods` on `scene` as `cfg` says; `reference` enables error curves.
pub fn measure_point(
    scene: &Scene,
    settings: &RenderSettings,
    methods: &[MethodSpec],
    cfg: &RunConfig,
    reference: Option<&Film>,
    bar: &ProgressBar,
) -> Result<PointResult> {
    let scenes: Vec<Scene> = methods
        .iter()
        .map(|m| scene.with_majorant(m.spec).map_err(|e| anyhow!("method {}: {e}", m.label)))
        .collect::<Result<_>>()?;
    let mut results: Vec<MethodResult> = methods
        .iter()
        .zip(&scenes)
        .map(|(m, s)| MethodResult {
            method: m.clone(),
            slices: Vec::new(),
            rates: Vec::new(),
            stats: TrackStats::default(),
            paths: 0,
            bytes: s.medium.majorant().bytes(),
            density_bytes: s.medium.field().bytes(),
        })
        .collect();
    for repeat in 0..cfg.repeats {
        let mut s = *settings;
        s.seed = settings.seed.wrapping_add(repeat as u64 * 7919);
        let mut renderers: Vec<Renderer> = scenes.iter().map(|sc| Renderer::new(sc, &s)).collect();
        let mut seconds = vec![0.0f64; methods.len()];
        for slice in 0..cfg.slices {
            // Rotate who goes first, so no method always runs with a warm (or cold) cache.
            for j in 0..methods.len() {
                let m = (j + slice) % methods.len();
                let r = &mut renderers[m];
                let start = Instant::now();
                let mut passes = 0;
                while passes < cfg.passes_per_slice || start.elapsed().as_secs_f64() < cfg.min_slice_seconds {
                    r.pass();
                    passes += 1;
                }
                seconds[m] += start.elapsed().as_secs_f64();
                let rmse = reference.map_or(f64::NAN, |f| rmse(r.film(), f));
                results[m].slices.push(SlicePoint {
                    repeat,
                    slice,
                    seconds: seconds[m],
                    paths: r.paths(),
                    rmse,
                });
                bar.inc(1);
            }
        }
        for (m, r) in renderers.into_iter().enumerate() {
            results[m].rates.push(r.paths() as f64 / seconds[m].max(1e-9));
            results[m].paths += r.paths();
            results[m].stats += *r.stats();
        }
    }
    Ok(PointResult { point: None, methods: results })
}

/// Root-mean-square error over every pixel and channel of `a` against `b`.
pub fn rmse(a: &Film, b: &Film) -> f64 {
    let sum: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| {
            let (m, r) = (p.mean(), q.mean());
            (0..3).map(|k| (m[k] - r[k]).powi(2)).sum::<f64>()
        })
        .sum();
    (sum / (3 * a.pixels.len()).max(1) as f64).sqrt()
}

/// The median of `v` (NaN when empty).
pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// A progress bar over `slices` measured slices.
pub fn slice_bar(total: u64) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} slices {per_sec} ETA {eta} {msg}",
        )
        .expect("valid template"),
    );
    bar
}
