//! The render loop: passes of one sample per pixel over all cores, until a sample count or a
//! time limit is reached. Pass `i` draws every pixel's `i`-th sample from its own stream seeded
//! by (seed, pixel, i), and the film's sums are exact integers ([`crate::film`]), so an image
//! is bit-identical at any thread count, and a render stopped and resumed from a checkpoint,
//! or split into pass ranges rendered apart and merged, gives the same image as one
//! uninterrupted render.
//!
//! Between passes the loop reports progress to the caller ([`RenderControl::progress`]: the
//! command line draws a bar with it, the Python package calls back into Python), saves a
//! checkpoint when one is due ([`Checkpointing`]) and stops early when asked to
//! ([`RenderControl::interrupt`], set by a signal handler or by the progress callback itself);
//! a pass of a 256² image takes milliseconds to a second, so a stop request is honoured
//! promptly without interrupting a pass half-way.

use std::borrow::Borrow;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::color::Rgb;
use crate::film::file::{FilmFileError, Provenance};
use crate::film::{BadSamples, Film};
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::tracking::TrackStats;

use super::{IntegratorKind, PathOptions, analog, volpath};

/// When to stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StopCondition {
    /// When pass `n` is reached: after `n` samples per pixel from pass 0 (a partial render
    /// that starts at pass `a` takes `n − a`).
    Spp(u32),
    /// After the first whole pass that ends past this wall-clock time (so every pixel has the
    /// same sample count; the clock starts with this run, not with a resumed checkpoint's), or
    /// when pass `max_spp` is reached, whichever comes first.
    TimeLimit {
        /// Seconds.
        seconds: f64,
        /// Pass at which to stop at the latest.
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
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            stop: StopCondition::Spp(16),
            seed: 1,
            threads: 0,
            integrator: IntegratorKind::VolPath,
            path: PathOptions::default(),
        }
    }
}

/// Saving the film while rendering, to resume after a crash or a stop.
#[derive(Clone, Debug)]
pub struct Checkpointing {
    /// The checkpoint file (replaced atomically at each save).
    pub path: PathBuf,
    /// Least time between two saves; a save happens at the first pass boundary after it, and
    /// once more when the render ends (finished or stopped).
    pub interval: Duration,
    /// What the film is rendered from, written into the file.
    pub provenance: Provenance,
}

/// Where a render stands, as reported to [`RenderControl::progress`] before the first pass and
/// after every pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// The stopping rule of the render.
    pub stop: StopCondition,
    /// The first pass this run renders.
    pub first_pass: u32,
    /// The pass at which the run ends at the latest (the sample count, or a time limit's cap).
    pub end_pass: u32,
    /// The next pass to render (`first_pass` before the first one).
    pub next_pass: u32,
    /// Samples per pixel the film holds (resumed passes included).
    pub spp: u32,
    /// Paths this run has traced.
    pub paths: u64,
    /// Paths of one pass (the image's pixel count).
    pub paths_per_pass: u64,
    /// Wall-clock time since this run's first pass started.
    pub elapsed: Duration,
}

impl Progress {
    /// How far the run is, from 0 to 1: by passes, or by time under a time limit (whichever
    /// is further, since a time-limited render also stops at its cap).
    pub fn fraction(&self) -> f64 {
        let total = self.end_pass.saturating_sub(self.first_pass).max(1) as f64;
        let by_passes = (self.next_pass.saturating_sub(self.first_pass) as f64 / total).min(1.0);
        match self.stop {
            StopCondition::Spp(_) => by_passes,
            StopCondition::TimeLimit { seconds, .. } => {
                by_passes.max((self.elapsed.as_secs_f64() / seconds).min(1.0))
            }
        }
    }

    /// Paths per second so far.
    pub fn paths_per_second(&self) -> f64 {
        self.paths as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

/// Where a render starts and what it does between passes (the default: an empty film from
/// pass 0, no progress report, no checkpoints, no stop request).
#[derive(Clone, Default)]
pub struct RenderControl<'a> {
    /// A film to continue (a checkpoint's); its pass range must end before the stop condition.
    pub resume: Option<Film>,
    /// The first pass of an empty film: a partial render's range start (unused when resuming).
    pub first_pass: u32,
    /// When set (by a signal handler, or by the progress callback), the render stops at the
    /// next pass boundary.
    pub interrupt: Option<&'a AtomicBool>,
    /// Called on the thread that called the render, before the first pass and after each pass
    /// (never from a worker thread: a Python caller can check for Ctrl-C there, which only the
    /// main thread can).
    pub progress: Option<&'a dyn Fn(&Progress)>,
    /// Save checkpoints.
    pub checkpoint: Option<Checkpointing>,
}

impl std::fmt::Debug for RenderControl<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RenderControl")
            .field("resume", &self.resume.as_ref().map(|film| film.passes.clone()))
            .field("first_pass", &self.first_pass)
            .field("interrupt", &self.interrupt)
            .field("progress", &self.progress.is_some())
            .field("checkpoint", &self.checkpoint)
            .finish()
    }
}

/// Why a render could not run.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The worker pool.
    #[error(transparent)]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
    /// A checkpoint could not be written.
    #[error("writing the checkpoint: {0}")]
    Checkpoint(#[from] FilmFileError),
    /// The film to resume does not fit this render.
    #[error("cannot resume: {0}")]
    Resume(String),
}

/// The checkpoints one render wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CheckpointStats {
    /// Files written.
    pub writes: u32,
    /// Time spent writing them (serializing, checksum, fsync, rename).
    pub time: Duration,
    /// Size of the last one.
    pub bytes: u64,
}

/// What a render produced.
#[derive(Clone, Debug)]
pub struct RenderResult {
    /// The accumulated image (with every pass it holds, resumed ones included).
    pub film: Film,
    /// Tracking counters over this run's paths.
    pub stats: TrackStats,
    /// Samples per pixel in the film (its pass count).
    pub spp: u32,
    /// Light paths constructed in this run (pixels × passes rendered).
    pub paths: u64,
    /// Wall-clock time of this run's sampling (setup excluded).
    pub wall: Duration,
    /// Cumulative paths of this run at the end of each pass, with the time it ended (Fig. 4's
    /// curve).
    pub progress: Vec<(Duration, u64)>,
    /// Passes the film already held when this run started (a resumed checkpoint's).
    pub resumed_passes: u32,
    /// Whether [`RenderControl::interrupt`] stopped the render before its stop condition.
    pub interrupted: bool,
    /// Checkpoints written.
    pub checkpoints: CheckpointStats,
}

impl RenderResult {
    /// Paths per second.
    pub fn paths_per_second(&self) -> f64 {
        self.paths as f64 / self.wall.as_secs_f64().max(1e-9)
    }

    /// The one-line summary printed after a render.
    pub fn summary(&self) -> String {
        let per_path = |x: u64| x as f64 / self.paths.max(1) as f64;
        let passes = &self.film.passes;
        let mut line = format!(
            "spp={} paths={} paths/s={:.0} wall={:.2}s lookups/path={:.2} null/path={:.2} real/path={:.3} \
             shadow_points/path={:.2} segments/path={:.2} surface_hits/path={:.3} pass_throughs/path={:.3} \
             majorant_violations={} bad_samples={}",
            self.spp,
            self.paths,
            self.paths_per_second(),
            self.wall.as_secs_f64(),
            per_path(self.stats.lookups),
            per_path(self.stats.null_collisions),
            per_path(self.stats.real_collisions),
            per_path(self.stats.shadow_points),
            per_path(self.stats.segments),
            per_path(self.stats.surface_hits),
            per_path(self.stats.pass_throughs),
            self.stats.majorant_violations,
            self.film.bad,
        );
        if passes.start != 0 || self.resumed_passes != 0 || self.interrupted {
            line += &format!(" passes={}..{}", passes.start, passes.end);
        }
        if self.resumed_passes != 0 {
            line += &format!(" resumed_passes={}", self.resumed_passes);
        }
        if self.interrupted {
            line += " interrupted";
        }
        if self.checkpoints.writes > 0 {
            line += &format!(
                " checkpoints={} checkpoint_time={:.3}s checkpoint_bytes={}",
                self.checkpoints.writes,
                self.checkpoints.time.as_secs_f64(),
                self.checkpoints.bytes
            );
        }
        line
    }
}

/// Renders `scene` from pass 0 (on a pool of `settings.threads` threads when that is not 0).
pub fn render(scene: &Scene, settings: &RenderSettings) -> Result<RenderResult, RenderError> {
    render_with(scene, settings, RenderControl::default())
}

/// Renders `scene` as `control` says: from a resumed film or a first pass, saving checkpoints,
/// stopping early on request. The loop runs on the calling thread, which is where the progress
/// callback is called; only the passes run on the worker pool (`settings.threads` threads, or
/// the current rayon pool for 0).
pub fn render_with(
    scene: &Scene,
    settings: &RenderSettings,
    control: RenderControl<'_>,
) -> Result<RenderResult, RenderError> {
    let pool = match settings.threads {
        0 => None,
        n => Some(rayon::ThreadPoolBuilder::new().num_threads(n).build()?),
    };
    let max_spp = match settings.stop {
        StopCondition::Spp(n) => n,
        StopCondition::TimeLimit { max_spp, .. } => max_spp,
    };
    let mut renderer = match control.resume {
        Some(film) => {
            if (film.width, film.height) != (scene.camera.width, scene.camera.height) {
                return Err(RenderError::Resume(format!(
                    "the film is {}x{}, the scene {}x{}",
                    film.width, film.height, scene.camera.width, scene.camera.height
                )));
            }
            if film.passes.end > max_spp {
                return Err(RenderError::Resume(format!(
                    "the film already holds passes {}..{}, past the requested end at pass {max_spp}",
                    film.passes.start, film.passes.end
                )));
            }
            Renderer::resume(scene, settings, film)
        }
        None => Renderer::resume(
            scene,
            settings,
            Film::starting_at(scene.camera.width, scene.camera.height, control.first_pass),
        ),
    };
    let resumed_passes = renderer.spp();
    let first = renderer.next_pass();
    let pixels = renderer.pixels();
    let started = Instant::now();
    let report = |renderer: &Renderer<&Scene>| {
        if let Some(callback) = control.progress {
            callback(&Progress {
                stop: settings.stop,
                first_pass: first,
                end_pass: max_spp,
                next_pass: renderer.next_pass(),
                spp: renderer.spp(),
                paths: (renderer.next_pass() - first) as u64 * pixels,
                paths_per_pass: pixels,
                elapsed: started.elapsed(),
            });
        }
    };
    report(&renderer);
    let mut last_save = started;
    let mut saved_at_pass = None;
    let mut checkpoints = CheckpointStats::default();
    let save = |renderer: &Renderer<&Scene>, checkpoints: &mut CheckpointStats| -> Result<(), RenderError> {
        if let Some(c) = &control.checkpoint {
            let t = Instant::now();
            checkpoints.bytes = c.provenance.save_atomically(renderer.film(), &c.path)?;
            checkpoints.time += t.elapsed();
            checkpoints.writes += 1;
        }
        Ok(())
    };
    let stop_requested = || control.interrupt.is_some_and(|f| f.load(Ordering::SeqCst));
    let mut progress = Vec::new();
    let mut interrupted = false;
    while renderer.next_pass() < max_spp {
        if let StopCondition::TimeLimit { seconds, .. } = settings.stop
            && renderer.next_pass() > first
            && started.elapsed().as_secs_f64() >= seconds
        {
            break;
        }
        if stop_requested() {
            interrupted = true;
            break;
        }
        match &pool {
            Some(pool) => pool.install(|| renderer.pass()),
            None => renderer.pass(),
        }
        let paths = (renderer.next_pass() - first) as u64 * pixels;
        progress.push((started.elapsed(), paths));
        report(&renderer);
        if let Some(c) = &control.checkpoint
            && last_save.elapsed() >= c.interval
        {
            save(&renderer, &mut checkpoints)?;
            saved_at_pass = Some(renderer.next_pass());
            last_save = Instant::now();
        }
    }
    let wall = started.elapsed();
    if saved_at_pass != Some(renderer.next_pass()) {
        save(&renderer, &mut checkpoints)?;
    }
    let paths = (renderer.next_pass() - first) as u64 * pixels;
    let (film, stats, spp) = renderer.finish();
    Ok(RenderResult { film, stats, spp, paths, wall, progress, resumed_passes, interrupted, checkpoints })
}

/// A render in progress, advanced one pass (one sample per pixel) at a time: what the render
/// loop drives, and what experiments interleave between methods so machine drift cancels.
///
/// It holds its scene as `S`: a borrow (`&Scene`) inside one call, or an `Arc<Scene>` when the
/// render must outlive the caller's frame (a Python object rendering pass by pass).
pub struct Renderer<S: Borrow<Scene>> {
    scene: S,
    settings: RenderSettings,
    film: Film,
    stats: TrackStats,
}

impl<S: Borrow<Scene>> Renderer<S> {
    /// An empty render of `scene` from pass 0 (runs on the current rayon pool).
    pub fn new(scene: S, settings: &RenderSettings) -> Self {
        Self::starting_at(scene, settings, 0)
    }

    /// An empty render whose first pass is `first_pass` (a partial render of a pass range).
    pub fn starting_at(scene: S, settings: &RenderSettings, first_pass: u32) -> Self {
        let camera = &scene.borrow().camera;
        let film = Film::starting_at(camera.width, camera.height, first_pass);
        Self::resume(scene, settings, film)
    }

    /// Continues `film` (whose size must be the scene's) with its next pass.
    pub fn resume(scene: S, settings: &RenderSettings, film: Film) -> Self {
        Self { scene, settings: *settings, film, stats: TrackStats::default() }
    }

    /// The scene being rendered.
    pub fn scene(&self) -> &Scene {
        self.scene.borrow()
    }

    /// Pixels of the image.
    pub fn pixels(&self) -> u64 {
        self.film.pixels.len() as u64
    }

    /// Passes (samples per pixel) the film holds.
    pub fn spp(&self) -> u32 {
        self.film.passes.len() as u32
    }

    /// The index of the next pass to render.
    pub fn next_pass(&self) -> u32 {
        self.film.passes.end
    }

    /// Paths the film holds.
    pub fn paths(&self) -> u64 {
        self.pixels() * self.spp() as u64
    }

    /// The film so far.
    pub fn film(&self) -> &Film {
        &self.film
    }

    /// Counters of the passes this renderer rendered.
    pub fn stats(&self) -> &TrackStats {
        &self.stats
    }

    /// Renders one more sample for every pixel.
    pub fn pass(&mut self) {
        self.pass_mapped(|_, _, l| l);
    }

    /// [`pass`](Self::pass) with every sample replaced by `map(pixel, pass, sample)` before it
    /// reaches the film (tests inject bad samples with it).
    fn pass_mapped(&mut self, map: impl Fn(u64, u32, Rgb) -> Rgb + Sync) {
        let index = self.film.passes.end;
        let (stats, bad) = render_pass(self.scene.borrow(), &self.settings, &mut self.film, index, map);
        self.stats += stats;
        self.film.bad += bad;
        self.film.passes.end += 1;
    }

    /// The film, counters and sample count.
    pub fn finish(self) -> (Film, TrackStats, u32) {
        let spp = self.spp();
        (self.film, self.stats, spp)
    }
}

/// Sample `index` for every pixel, rows in parallel; each sample goes through `map`.
fn render_pass(
    scene: &Scene,
    settings: &RenderSettings,
    film: &mut Film,
    index: u32,
    map: impl Fn(u64, u32, Rgb) -> Rgb + Sync,
) -> (TrackStats, BadSamples) {
    let w = scene.camera.width as usize;
    film.pixels
        .par_chunks_mut(w)
        .enumerate()
        .map(|(y, row)| {
            let mut stats = TrackStats::default();
            let mut bad = BadSamples::default();
            for (x, px) in row.iter_mut().enumerate() {
                let pixel = (y * w + x) as u64;
                let mut sampler = Sampler::new(settings.seed, pixel, index as u64);
                let [jx, jy] = sampler.next_2d();
                let ray = scene.camera.ray(x as f32 + jx, y as f32 + jy);
                let l = match settings.integrator {
                    IntegratorKind::VolPath => {
                        volpath::radiance(scene, ray, &settings.path, &mut sampler, &mut stats)
                    }
                    IntegratorKind::Analog => {
                        analog::radiance(scene, ray, &settings.path, &mut sampler, &mut stats)
                    }
                };
                if let Some(b) = px.add(map(pixel, index, l)) {
                    bad.count(b);
                }
            }
            (stats, bad)
        })
        .reduce(Default::default, |mut a, b| {
            a.0 += b.0;
            a.1 += b.1;
            a
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrator::test_scene::tiny_scene;

    fn settings(spp: u32) -> RenderSettings {
        RenderSettings { stop: StopCondition::Spp(spp), seed: 5, ..Default::default() }
    }

    #[test]
    fn injected_bad_samples_are_counted_and_never_reach_the_image() {
        let scene = tiny_scene(6.0, 7, 5);
        let s = settings(6);
        let clean = render(&scene, &s).unwrap().film;
        assert_eq!(clean.bad, BadSamples::default());
        // Pixel 3 gets a NaN in passes 0, 2 and 4, pixel 10 an infinity in pass 1, pixel 20 a
        // finite sample beyond the film's range in pass 5.
        let inject = |pixel: u64, pass: u32, l: Rgb| match (pixel, pass) {
            (3, 0 | 2 | 4) => Rgb::new(l.x, f32::NAN, l.z),
            (10, 1) => Rgb::splat(f32::INFINITY),
            (20, 5) => Rgb::splat(3.0e9),
            _ => l,
        };
        let mut r = Renderer::new(&scene, &s);
        for _ in 0..6 {
            r.pass_mapped(inject);
        }
        let (film, _, spp) = r.finish();
        assert_eq!(spp, 6);
        assert_eq!(film.bad, BadSamples { nan: 3, infinite: 1, out_of_range: 1 });
        assert!(film.means().iter().all(|c| c.is_finite()));
        for (i, (p, q)) in film.pixels.iter().zip(&clean.pixels).enumerate() {
            let dropped = match i {
                3 => 3,
                10 | 20 => 1,
                _ => 0,
            };
            assert_eq!(p.count(), 6 - dropped, "pixel {i}: the count advances only for accepted samples");
            if dropped == 0 {
                assert_eq!(p, q, "pixel {i}");
            }
        }
        // Pixel 3 holds exactly passes 1, 3 and 5 of the clean render: its mean is theirs.
        let mut odd = Renderer::new(&scene, &s);
        for _ in 0..6 {
            odd.pass_mapped(|pixel, pass, l| if pixel == 3 && pass % 2 == 0 { Rgb::NAN } else { l });
        }
        assert_eq!(odd.film().pixels[3], film.pixels[3]);
    }

    #[test]
    fn resumed_and_split_renders_equal_one_render() {
        let scene = tiny_scene(6.0, 6, 4);
        let whole = render(&scene, &settings(9)).unwrap();
        let first = render(&scene, &settings(4)).unwrap();
        let control = RenderControl { resume: Some(first.film.clone()), ..Default::default() };
        let resumed = render_with(&scene, &settings(9), control).unwrap();
        assert_eq!(resumed.film, whole.film);
        assert_eq!((resumed.resumed_passes, resumed.spp, resumed.paths), (4, 9, 5 * 24));
        let tail =
            render_with(&scene, &settings(9), RenderControl { first_pass: 4, ..Default::default() }).unwrap();
        assert_eq!(tail.film.passes, 4..9);
        let mut merged = tail.film.clone();
        merged.absorb(&first.film).unwrap();
        merged.passes = 0..9;
        assert_eq!(merged, whole.film);
        // A film past the stop condition, or of another size, is refused.
        let control = RenderControl { resume: Some(whole.film.clone()), ..Default::default() };
        let err = render_with(&scene, &settings(5), control).unwrap_err();
        assert!(err.to_string().contains("already holds passes 0..9"), "{err}");
        let control = RenderControl { resume: Some(Film::new(3, 3)), ..Default::default() };
        assert!(render_with(&scene, &settings(5), control).unwrap_err().to_string().contains("3x3"));
    }

    #[test]
    fn a_stop_request_ends_at_a_pass_boundary_and_saves_a_checkpoint() {
        let scene = tiny_scene(6.0, 6, 4);
        let stop = AtomicBool::new(true);
        let dir = std::env::temp_dir().join(format!("kiri-render-stop-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let provenance = Provenance {
            kiri_version: "test".into(),
            identity: crate::film::file::Identity::new(),
            exposure: 0.0,
        };
        let checkpoint =
            Checkpointing { path: dir.join("stop.kfilm"), interval: Duration::from_secs(3600), provenance };
        let control =
            RenderControl { interrupt: Some(&stop), checkpoint: Some(checkpoint), ..Default::default() };
        let r = render_with(&scene, &settings(8), control).unwrap();
        assert!(r.interrupted && r.spp == 0 && r.checkpoints.writes == 1, "{}", r.summary());
        let saved = crate::film::file::FilmFile::read(&dir.join("stop.kfilm")).unwrap();
        assert_eq!(saved.film, r.film);
        assert!(r.summary().contains(" interrupted") && r.summary().contains("bad_samples=0 "));
    }
}
