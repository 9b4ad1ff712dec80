//! The render loop: passes of one sample per pixel over all cores, until a sample count or a
//! time limit is reached. Each pixel sample draws from its own stream seeded by (seed, pixel,
//! sample index), and each pixel accumulates its samples in pass order, so an image is
//! bit-identical at any thread count.

use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::film::Film;
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::tracking::{Medium, TrackStats};

use super::{IntegratorKind, PathOptions, analog, volpath};

/// When to stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StopCondition {
    /// After this many samples per pixel.
    Spp(u32),
    /// After the first whole pass that ends past this wall-clock time (so every pixel has the
    /// same sample count), or at `max_spp`, whichever comes first.
    TimeLimit {
        /// Seconds.
        seconds: f64,
        /// Upper bound on samples per pixel.
        max_spp: u32,
    },
}

/// How to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Stopping rule.
    pub stop: StopCondition,
    /// Seed of every pixel stream.
    pub seed: u64,
    /// Worker threads; 0 uses every core.
    pub threads: usize,
    /// Which estimator.
    pub integrator: IntegratorKind,
    /// Path options.
    pub path: PathOptions,
    /// Show a progress bar on stderr.
    pub progress: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            stop: StopCondition::Spp(16),
            seed: 1,
            threads: 0,
            integrator: IntegratorKind::VolPath,
            path: PathOptions::default(),
            progress: false,
        }
    }
}

/// What a render produced.
#[derive(Clone, Debug)]
pub struct RenderResult {
    /// The accumulated image.
    pub film: Film,
    /// Tracking counters over every path.
    pub stats: TrackStats,
    /// Samples per pixel taken.
    pub spp: u32,
    /// Light paths constructed (pixels × spp).
    pub paths: u64,
    /// Wall-clock time of the sampling (setup excluded).
    pub wall: Duration,
    /// Cumulative paths at the end of each pass, with the time it ended (Fig. 4's curve).
    pub progress: Vec<(Duration, u64)>,
}

impl RenderResult {
    /// Paths per second.
    pub fn paths_per_second(&self) -> f64 {
        self.paths as f64 / self.wall.as_secs_f64().max(1e-9)
    }

    /// The one-line summary printed after a render.
    pub fn summary(&self) -> String {
        let per_path = |x: u64| x as f64 / self.paths.max(1) as f64;
        format!(
            "spp={} paths={} paths/s={:.0} wall={:.2}s lookups/path={:.2} null/path={:.2} real/path={:.3} \
             segments/path={:.2} majorant_violations={}",
            self.spp,
            self.paths,
            self.paths_per_second(),
            self.wall.as_secs_f64(),
            per_path(self.stats.lookups),
            per_path(self.stats.null_collisions),
            per_path(self.stats.real_collisions),
            per_path(self.stats.segments),
            self.stats.majorant_violations
        )
    }
}

/// Renders `scene` (on a pool of `settings.threads` threads when that is not 0).
pub fn render(scene: &Scene, settings: &RenderSettings) -> Result<RenderResult, rayon::ThreadPoolBuildError> {
    if settings.threads == 0 {
        return Ok(render_on_current_pool(scene, settings));
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(settings.threads).build()?;
    Ok(pool.install(|| render_on_current_pool(scene, settings)))
}

fn render_on_current_pool(scene: &Scene, settings: &RenderSettings) -> RenderResult {
    let mut renderer = Renderer::new(scene, settings);
    let pixels = renderer.pixels();
    let max_spp = match settings.stop {
        StopCondition::Spp(n) => n,
        StopCondition::TimeLimit { max_spp, .. } => max_spp,
    };
    let bar = progress_bar(settings, pixels, max_spp);
    let started = Instant::now();
    let mut progress = Vec::new();
    while renderer.spp() < max_spp {
        if let StopCondition::TimeLimit { seconds, .. } = settings.stop
            && renderer.spp() > 0
            && started.elapsed().as_secs_f64() >= seconds
        {
            break;
        }
        renderer.pass();
        let paths = renderer.paths();
        progress.push((started.elapsed(), paths));
        match settings.stop {
            StopCondition::Spp(_) => bar.set_position(paths),
            StopCondition::TimeLimit { seconds, .. } => {
                bar.set_position((started.elapsed().as_secs_f64() * 10.0).min(seconds * 10.0) as u64);
                let rate = paths as f64 / started.elapsed().as_secs_f64().max(1e-9);
                bar.set_message(format!("{} spp, {rate:.0} paths/s", renderer.spp()));
            }
        }
    }
    bar.finish_and_clear();
    let wall = started.elapsed();
    let (film, stats, spp) = renderer.finish();
    RenderResult { film, stats, spp, paths: pixels * spp as u64, wall, progress }
}

/// A render in progress, advanced one pass (one sample per pixel) at a time: what the render
/// loop drives, and what experiments interleave between methods so machine drift cancels.
pub struct Renderer<'a> {
    scene: &'a Scene,
    /// The medium volpath's shadow rays are tracked through ([`volpath::shadow_medium`]),
    /// built once per render.
    shadow: Medium,
    settings: RenderSettings,
    film: Film,
    stats: TrackStats,
    spp: u32,
}

impl<'a> Renderer<'a> {
    /// An empty render of `scene` (runs on the current rayon pool).
    pub fn new(scene: &'a Scene, settings: &RenderSettings) -> Self {
        let film = Film::new(scene.camera.width, scene.camera.height);
        let shadow = match settings.integrator {
            IntegratorKind::VolPath => volpath::shadow_medium(&scene.medium),
            IntegratorKind::Analog => scene.medium.clone(),
        };
        Self { scene, shadow, settings: *settings, film, stats: TrackStats::default(), spp: 0 }
    }

    /// Pixels of the image.
    pub fn pixels(&self) -> u64 {
        self.film.pixels.len() as u64
    }

    /// Passes done so far.
    pub fn spp(&self) -> u32 {
        self.spp
    }

    /// Paths constructed so far.
    pub fn paths(&self) -> u64 {
        self.pixels() * self.spp as u64
    }

    /// The film so far.
    pub fn film(&self) -> &Film {
        &self.film
    }

    /// Counters so far.
    pub fn stats(&self) -> &TrackStats {
        &self.stats
    }

    /// Renders one more sample for every pixel.
    pub fn pass(&mut self) {
        self.stats += render_pass(self.scene, &self.shadow, &self.settings, &mut self.film, self.spp);
        self.spp += 1;
    }

    /// The film, counters and sample count.
    pub fn finish(self) -> (Film, TrackStats, u32) {
        (self.film, self.stats, self.spp)
    }
}

/// One sample for every pixel, rows in parallel.
fn render_pass(
    scene: &Scene,
    shadow: &Medium,
    settings: &RenderSettings,
    film: &mut Film,
    index: u32,
) -> TrackStats {
    let w = scene.camera.width as usize;
    film.pixels
        .par_chunks_mut(w)
        .enumerate()
        .map(|(y, row)| {
            let mut stats = TrackStats::default();
            for (x, px) in row.iter_mut().enumerate() {
                let pixel = (y * w + x) as u64;
                let mut sampler = Sampler::new(settings.seed, pixel, index as u64);
                let [jx, jy] = sampler.next_2d();
                let ray = scene.camera.ray(x as f32 + jx, y as f32 + jy);
                let l = match settings.integrator {
                    IntegratorKind::VolPath => {
                        volpath::radiance(scene, shadow, ray, &settings.path, &mut sampler, &mut stats)
                    }
                    IntegratorKind::Analog => {
                        analog::radiance(scene, ray, &settings.path, &mut sampler, &mut stats)
                    }
                };
                px.add(l);
            }
            stats
        })
        .reduce(TrackStats::default, |mut a, b| {
            a += b;
            a
        })
}

fn progress_bar(settings: &RenderSettings, pixels: u64, max_spp: u32) -> ProgressBar {
    if !settings.progress {
        return ProgressBar::hidden();
    }
    let bar = match settings.stop {
        StopCondition::Spp(_) => {
            let bar = ProgressBar::new(pixels * max_spp as u64);
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {wide_bar} {human_pos}/{human_len} paths {per_sec} ETA {eta}",
                )
                .expect("valid template"),
            );
            bar
        }
        StopCondition::TimeLimit { seconds, .. } => {
            let bar = ProgressBar::new((seconds * 10.0) as u64);
            bar.set_style(
                ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {msg} ETA {eta}")
                    .expect("valid template"),
            );
            bar
        }
    };
    bar.set_draw_target(ProgressDrawTarget::stderr());
    bar
}
