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
    /// Bytes of the majorant structures: the medium's, and its camera structure's if it has one.
    pub bytes: usize,
    /// Bytes of the density grid.
    pub density_bytes: usize,
    /// The image of the last repeat (equal time with the other methods' when slices are).
    pub film: Option<Film>,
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
    let runs: Vec<(MethodSpec, Scene)> = methods
        .iter()
        .map(|m| {
            let s = scene.with_majorant(m.spec).map_err(|e| anyhow!("method {}: {e}", m.label))?;
            Ok((m.clone(), s.with_tracking(m.tracking)))
        })
        .collect::<Result<_>>()?;
    measure_scenes(&runs, settings, cfg, reference, bar)
}

/// Measures each `(method, scene)` pair as [`measure_point`] measures its methods: scenes that
/// may differ in more than the structure (the framework comparison's variants), labelled by
/// their method spec.
pub fn measure_scenes(
    runs: &[(MethodSpec, Scene)],
    settings: &RenderSettings,
    cfg: &RunConfig,
    reference: Option<&Film>,
    bar: &ProgressBar,
) -> Result<PointResult> {
    let methods: Vec<&MethodSpec> = runs.iter().map(|(m, _)| m).collect();
    let scenes: Vec<&Scene> = runs.iter().map(|(_, s)| s).collect();
    let mut results: Vec<MethodResult> = methods
        .iter()
        .zip(&scenes)
        .map(|(m, s)| MethodResult {
            method: (*m).clone(),
            slices: Vec::new(),
            rates: Vec::new(),
            stats: TrackStats::default(),
            paths: 0,
            bytes: s.media.iter().map(|m| m.tracked.flights.structure_bytes()).sum(),
            density_bytes: s.media.iter().map(|m| m.tracked.flights.field().bytes()).sum(),
            film: None,
        })
        .collect();
    for repeat in 0..cfg.repeats {
        let mut s = *settings;
        s.seed = settings.seed.wrapping_add(repeat as u64 * 7919);
        let mut renderers: Vec<Renderer<&crate::scene::Scene>> =
            scenes.iter().map(|sc| Renderer::new(&**sc, &s)).collect();
        let mut seconds = vec![0.0f64; methods.len()];
        for slice in 0..cfg.slices {
            for m in rotated(methods.len(), slice) {
                let r = &mut renderers[m];
                seconds[m] += timed_slice(cfg.passes_per_slice, cfg.min_slice_seconds, || r.pass());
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
            results[m].film = Some(r.finish().0);
        }
    }
    Ok(PointResult { point: None, methods: results })
}

/// The methods `0..n` in the order they take their turns in round `round`: rotated by `round`,
/// so that no method always runs first, with a warm (or cold) cache, or right after the same
/// neighbour.
pub fn rotated(n: usize, round: usize) -> impl Iterator<Item = usize> {
    (0..n).map(move |j| (j + round) % n.max(1))
}

/// Runs `step` at least `min_steps` times and on until `min_seconds` have passed; returns the
/// seconds it took. Equal-time slices keep cheap steps from being measured in bursts short
/// enough for one hiccup of the machine to skew a ratio.
pub fn timed_slice(min_steps: u32, min_seconds: f64, mut step: impl FnMut()) -> f64 {
    let start = Instant::now();
    let mut steps = 0;
    while steps < min_steps || start.elapsed().as_secs_f64() < min_seconds {
        step();
        steps += 1;
    }
    start.elapsed().as_secs_f64()
}

/// Seconds the calling thread has run on a CPU (Linux: the scheduler's count in
/// `/proc/thread-self/schedstat`, in ns), or None where that is not available. On a shared
/// machine a slice's wall time includes the time other processes held the core; this does not.
pub fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = text.split_whitespace().next()?.parse().ok()?;
    (ns > 0).then_some(ns as f64 * 1e-9)
}

/// Runs `step` until it has taken at least `min_seconds` of the thread's CPU time
/// ([`thread_cpu_seconds`]; wall time where that is not available), at least once; returns the
/// seconds and the number of steps. Slices that long keep the scheduler's accounting (to a
/// fraction of a millisecond) out of the ratios.
pub fn cpu_timed_slice(min_seconds: f64, mut step: impl FnMut()) -> (f64, u32) {
    let wall = Instant::now();
    let start = thread_cpu_seconds();
    let elapsed = || match (start, thread_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => wall.elapsed().as_secs_f64(),
    };
    let mut steps = 0;
    loop {
        step();
        steps += 1;
        let seconds = elapsed();
        if seconds >= min_seconds {
            return (seconds, steps);
        }
    }
}

/// The spread of per-repeat speed-ups: each ratio comes from one interleaved run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RatioSpread {
    /// Median over repeats.
    pub median: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

impl RatioSpread {
    /// The spread of `ratios` (NaN when empty).
    pub fn of(ratios: &[f64]) -> Self {
        let (min, max) =
            ratios.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        if ratios.is_empty() {
            return Self { median: f64::NAN, min: f64::NAN, max: f64::NAN };
        }
        Self { median: median(ratios), min, max }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::ExperimentFile;

    #[test]
    fn rotation_visits_every_method_once_per_round_and_changes_who_goes_first() {
        for n in 1..5 {
            for round in 0..7 {
                let mut order: Vec<usize> = rotated(n, round).collect();
                assert_eq!(order[0], round % n);
                order.sort();
                assert_eq!(order, (0..n).collect::<Vec<_>>());
            }
        }
    }

    #[test]
    fn timed_slice_runs_the_minimum_and_lasts_the_minimum() {
        let mut steps = 0;
        let t = timed_slice(3, 0.0, || steps += 1);
        assert_eq!(steps, 3);
        assert!(t >= 0.0);
        let mut steps = 0;
        let t = timed_slice(1, 0.02, || {
            steps += 1;
            std::thread::sleep(std::time::Duration::from_millis(5));
        });
        // Only the lower bounds hold on a loaded machine: it ran at least once and lasted long enough.
        assert!(t >= 0.02 && steps >= 1, "{t} s, {steps} steps");
    }

    #[test]
    fn spread_median_and_rmse() {
        let s = RatioSpread::of(&[3.0, 1.0, 2.0, 10.0]);
        assert_eq!((s.median, s.min, s.max), (2.5, 1.0, 10.0));
        assert!(RatioSpread::of(&[]).median.is_nan());
        assert!(median(&[]).is_nan());
        assert_eq!(median(&[4.0, 1.0, 9.0]), 4.0);
        let mut a = Film::new(2, 1);
        let mut b = Film::new(2, 1);
        a.pixels[0].add(crate::color::Rgb::splat(1.0));
        a.pixels[1].add(crate::color::Rgb::splat(1.0));
        b.pixels[0].add(crate::color::Rgb::splat(1.0));
        b.pixels[1].add(crate::color::Rgb::splat(3.0));
        // One pixel off by 2 in each channel: sqrt(3·4 / 6).
        assert!((rmse(&a, &b) - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(rmse(&a, &a), 0.0);
    }

    /// A tiny measured point: every method renders, the counts add up, and a method that is the
    /// baseline under another label measures the same paths.
    #[test]
    fn measure_point_counts_every_slice_and_path() {
        let text = r#"
name = "t"
scene = "../scenes/furnace.toml"
[run]
width = 6
height = 4
methods = ["global", "grid-a@4", "grid-a@4+two-stage"]
slices = 3
passes_per_slice = 2
repeats = 2
"#;
        let exp: ExperimentFile = toml::from_str(text).unwrap();
        let cfg = exp.run_config(false).unwrap();
        let methods = cfg.methods().unwrap();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/t.toml");
        let base = exp.base_scene(&path).unwrap();
        let doc = cfg.scene_for(&base, None).unwrap();
        let loaded = doc.build().unwrap();
        let reference = {
            let mut r = Renderer::new(&loaded.scene, &loaded.settings);
            r.pass();
            r.finish().0
        };
        let bar = ProgressBar::hidden();
        let result =
            measure_point(&loaded.scene, &loaded.settings, &methods, &cfg, Some(&reference), &bar).unwrap();
        assert_eq!(result.methods.len(), 3);
        for m in &result.methods {
            assert_eq!(m.slices.len(), cfg.repeats * cfg.slices, "{}", m.method.label);
            assert_eq!(m.rates.len(), cfg.repeats);
            // 6×4 pixels, 2 passes per slice, 3 slices, 2 repeats.
            assert_eq!(m.paths, 24 * 2 * 3 * 2);
            assert!(m.slices.iter().all(|s| s.rmse.is_finite() && s.seconds > 0.0));
            assert_eq!(m.stats.majorant_violations, 0);
        }
        // Two-stage thinning changes lookups, never the decisions: same real collisions.
        let (a, b) = (&result.methods[1].stats, &result.methods[2].stats);
        assert_eq!(a.real_collisions, b.real_collisions);
        assert!(b.lookups <= a.lookups);
    }
}
