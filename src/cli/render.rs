//! `kiri render`: render a scene file (or the built-in default scene), write a linear EXR and a
//! tone-mapped PNG beside it, and print where they went with a one-line summary.
//!
//! With `--checkpoint FILE` the film is saved every `--checkpoint-interval` seconds and when
//! the render ends; `--resume` continues from that file, refusing one of another scene,
//! setting or Kiri version, and `--resume-or-start` does the same when the file exists and
//! starts afresh when it does not, so one command line serves a job's first run and its reruns. SIGINT and SIGTERM stop the render at the next pass boundary: the
//! checkpoint (if any) and the images of the passes done are written and the process exits
//! with the conventional status 128 + signal (130, 143); a second signal exits at once.
//! `--passes A..B --partial FILE` renders only passes `[A, B)` into a film file for
//! [`kiri merge`](super::merge).

use std::io::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::Args;

use super::args::closed_set;
use crate::density::field::DensitySource;
use crate::integrator::identity::provenance;
use crate::integrator::{Checkpointing, IntegratorKind, RenderControl, StopCondition, render_with};
use crate::majorant::MajorantKind;
use crate::scene::SceneMedium;
use crate::scene_file::{self, LoadedScene, Overrides, Resolution};

/// Arguments of `kiri render`; flags override the scene file's settings.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Scene file (TOML, see docs/scene-format.md); without it, the built-in default scene.
    pub scene: Option<PathBuf>,
    /// Samples per pixel.
    #[arg(long)]
    pub spp: Option<u32>,
    /// Time limit in seconds (stops at a whole pass).
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Majorant structure.
    #[arg(long, value_parser = closed_set::<MajorantKind>())]
    pub majorant: Option<MajorantKind>,
    /// Majorant grid resolution, N or NX,NY,NZ.
    #[arg(long, value_parser = Resolution::parse)]
    pub majorant_res: Option<[usize; 3]>,
    /// Two-stage thinning of free flights, true or false (fewer lookups, the same image bit for bit).
    #[arg(long)]
    pub two_stage: Option<bool>,
    /// Residual ratio tracking of shadow rays, true or false (per-cell minorant as control).
    #[arg(long)]
    pub residual: Option<bool>,
    /// Image size WIDTHxHEIGHT.
    #[arg(long, value_parser = parse_image_size)]
    pub res: Option<(u32, u32)>,
    /// Seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (0 = all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Integrator.
    #[arg(long, value_parser = closed_set::<IntegratorKind>())]
    pub integrator: Option<IntegratorKind>,
    /// Output EXR (the PNG is written beside it).
    #[arg(short = 'o', long)]
    pub output: Option<PathBuf>,
    /// Also write the per-pixel variance of the estimate.
    #[arg(long)]
    pub variance: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Save the film to this file every --checkpoint-interval seconds and when the render
    /// ends or is stopped (SIGINT, SIGTERM); see --resume and --resume-or-start.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints (saved at the first pass boundary after the interval).
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0, requires = "checkpoint")]
    pub checkpoint_interval: f64,
    /// Continue the render saved in the --checkpoint file (same scene, settings and Kiri
    /// version; the final image is bit-identical to an uninterrupted render).
    #[arg(long, requires = "checkpoint")]
    pub resume: bool,
    /// Resume from the --checkpoint file if it exists, else start afresh: the same command
    /// works on the first run and on every rerun (a requeued or restarted job). A checkpoint
    /// that exists but is corrupt or of another render is an error, never discarded.
    #[arg(long, requires = "checkpoint", conflicts_with = "resume")]
    pub resume_or_start: bool,
    /// Render only passes [A, B) (sample indices; `--spp N` is 0..N), e.g. for `kiri merge`.
    #[arg(long, value_name = "A..B", value_parser = parse_pass_range, conflicts_with_all = ["spp", "time_limit"])]
    pub passes: Option<Range<u32>>,
    /// Write the film (exact sums, pass range, scene identity) to this file for `kiri merge`;
    /// the EXR and PNG are then written only if -o is given.
    #[arg(long, value_name = "FILE")]
    pub partial: Option<PathBuf>,
}

/// Parses `A..B` with A < B.
pub fn parse_pass_range(s: &str) -> Result<Range<u32>, String> {
    let (a, b) = s.split_once("..").ok_or_else(|| format!("expected A..B (e.g. 0..16), got '{s}'"))?;
    let p = |v: &str| v.trim().parse::<u32>().map_err(|_| format!("'{v}' in '{s}' is not a pass number"));
    let (a, b) = (p(a)?, p(b)?);
    if a >= b {
        return Err(format!("pass range '{s}' is empty: A must be less than B"));
    }
    Ok(a..b)
}

/// Parses `WxH`.
pub fn parse_image_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("expected WIDTHxHEIGHT, got '{s}'"))?;
    let p = |v: &str| v.trim().parse::<u32>().map_err(|_| format!("'{v}' in '{s}' is not a whole number"));
    Ok((p(w)?, p(h)?))
}

/// The banner's lines about one medium: its law and structures (what `auto` chose, the camera
/// and shadow-ray structures), its density's storage, and extreme voxels.
fn print_medium(m: &SceneMedium, integrator: IntegratorKind) {
    let flights = &m.tracked.flights;
    if let Some(family) = flights.family() {
        // Regular tracking of the optical depth: no majorant structure is read.
        eprintln!(
            "medium {}: optical-depth framework, transmittance {family:?}; flights and shadow rays \
             by regular tracking of the exact optical depth",
            m.name
        );
        return;
    }
    eprintln!(
        "medium {}: {} free paths, first flight {}, majorant {}{} ({} bytes)",
        m.name,
        flights.model(),
        flights.first_flight(),
        flights.majorant().kind(),
        tracking_words(flights),
        flights.majorant().bytes(),
    );
    if let Some(r) = flights.channels() {
        eprintln!(
            "chromatic extinction: channels' τ {:.3} : {:.3} : {:.3} of the largest, hero channel per path with spectral MIS",
            r.x, r.y, r.z
        );
    }
    if let Some(e) = &m.emission {
        eprintln!("emission: {}", e.summary());
    }
    if let Some(choice) = flights.auto_choice() {
        eprintln!("{choice}");
    }
    if let Some(camera) = flights.camera_majorant() {
        eprintln!("{}", camera.summary());
    }
    // Shadow rays are ratio-tracked through their own, looser structure (see
    // `tracking::shadow_medium`).
    if integrator == IntegratorKind::VolPath {
        let shadow = &m.tracked.shadow;
        eprintln!(
            "shadow rays: {} ratio tracking, majorant {} ({} bytes)",
            if shadow.tracking().residual { "residual" } else { "plain" },
            shadow.majorant().label(),
            shadow.majorant().bytes()
        );
    }
    // The density's memory: a sparse grid's against the f32 data of its active voxels.
    match flights.field().source() {
        DensitySource::Sparse { grid, .. } => eprintln!(
            "density: sparse, {} active voxels, {} bytes ({:.2}x their f32 data)",
            grid.active_voxels(),
            grid.bytes(),
            grid.bytes() as f64 / (4 * grid.active_voxels().max(1)) as f64
        ),
        DensitySource::Grid { grid, .. } => {
            let [x, y, z] = grid.res();
            eprintln!("density: dense {x}x{y}x{z} voxels, {} bytes", grid.bytes());
        }
        DensitySource::Constant(_) => {}
    }
    let majorant = flights.majorant();
    if let Some(extreme) = majorant.extreme_cells(flights.field()) {
        if majorant.isolates_extreme_voxels() {
            eprintln!("note: {extreme}; refined along the ray (resolved to f32 precision)");
        } else {
            eprintln!(
                "warning: {extreme}; majorant {} cannot isolate them and flights through them may take \
                 ~τ·length steps: use grid-b-direct, grid-age or auto",
                majorant.kind()
            );
        }
    }
}

/// How the medium tracks, for the banner: ` two-stage (point bound 32x32x32) residual`.
fn tracking_words(medium: &crate::tracking::Medium) -> String {
    let tracking = medium.tracking();
    let mut words = String::new();
    if tracking.two_stage {
        words.push_str(" two-stage");
        if let Some([x, y, z]) = medium.majorant().point_bound_res() {
            words.push_str(&format!(" (point bound {x}x{y}x{z})"));
        }
    }
    if tracking.residual {
        words.push_str(" residual");
    }
    words
}

impl RenderArgs {
    /// The flags that override the scene file.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            spp: self.spp,
            time_limit: self.time_limit,
            passes: self.passes.clone(),
            majorant: self.majorant,
            majorant_res: self.majorant_res,
            two_stage: self.two_stage,
            residual: self.residual,
            res: self.res,
            seed: self.seed,
            threads: self.threads,
            integrator: self.integrator,
            output: self.output.clone(),
            variance: self.variance,
        }
    }
}

/// Reads the scene (the one scene reader), applies the flags that override it, then builds it.
fn build(args: &RenderArgs) -> Result<LoadedScene> {
    let mut doc = scene_file::read(args.scene.as_deref())?;
    args.overrides().apply(&mut doc.file);
    Ok(doc.build()?)
}

/// The signal that asked the render to stop, if any: set by the handlers [`watch_signals`]
/// installs.
struct StopSignal {
    requested: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
}

/// Makes SIGINT and SIGTERM request a stop at the next pass boundary (and a second one, while
/// the first is being handled, exit at once with 128 + signal).
fn watch_signals() -> Result<StopSignal> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use signal_hook::flag;
    let requested = Arc::new(AtomicBool::new(false));
    let signal = Arc::new(AtomicUsize::new(0));
    for sig in [SIGINT, SIGTERM] {
        // Registered first, so it sees the flag as the previous signal left it.
        flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&requested))?;
        flag::register_usize(sig, Arc::clone(&signal), sig as usize)?;
        flag::register(sig, Arc::clone(&requested))?;
    }
    Ok(StopSignal { requested, signal })
}

/// Whether the render continues the checkpoint at `path`: always with --resume, and with
/// --resume-or-start exactly when something is there. Only a missing file starts afresh; a
/// file that cannot be looked at is an error, and anything at the path is read (and refused
/// if it is not a checkpoint of this render), never overwritten unread.
fn resumes(args: &RenderArgs, path: &Path) -> Result<bool> {
    if args.resume {
        return Ok(true);
    }
    if !args.resume_or_start {
        return Ok(false);
    }
    match std::fs::symlink_metadata(path) {
        Ok(_) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            eprintln!("no checkpoint {} yet: starting afresh", path.display());
            Ok(false)
        }
        Err(e) => Err(e).with_context(|| format!("cannot look for the checkpoint {}", path.display())),
    }
}

/// Runs the subcommand.
pub fn run(args: RenderArgs) -> Result<()> {
    let loaded = build(&args)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    // A partial render writes images only when asked to with -o.
    let write_images = args.partial.is_none() || args.output.is_some();
    let ext = loaded.output.extension().and_then(|e| e.to_str()).unwrap_or("");
    if write_images && !ext.eq_ignore_ascii_case("exr") {
        bail!("output {} must end in .exr (the PNG is written beside it)", loaded.output.display());
    }
    if !(args.checkpoint_interval.is_finite() && args.checkpoint_interval >= 0.0) {
        bail!(
            "--checkpoint-interval must be a non-negative number of seconds, got {}",
            args.checkpoint_interval
        );
    }
    let settings = loaded.settings;
    let scene = &loaded.scene;
    let first_pass = args.passes.as_ref().map_or(0, |p| p.start);
    eprintln!(
        "rendering {}x{}, {} medium(s), integrator {}, {}",
        scene.camera.width,
        scene.camera.height,
        scene.media.len(),
        settings.integrator,
        match (settings.stop, &args.passes) {
            (_, Some(p)) => format!("passes {}..{}", p.start, p.end),
            (StopCondition::Spp(n), None) => format!("{n} spp"),
            (StopCondition::TimeLimit { seconds, .. }, None) => format!("time limit {seconds} s"),
        }
    );
    for m in &scene.media {
        print_medium(m, settings.integrator);
    }
    // Fail now, not at the first checkpoint a minute into the render.
    for (flag, path) in [("--checkpoint", &args.checkpoint), ("--partial", &args.partial)] {
        if let Some(path) = path {
            let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
            if !dir.is_dir() {
                bail!("{flag} {}: the folder {} does not exist", path.display(), dir.display());
            }
        }
    }
    let provenance = (args.checkpoint.is_some() || args.partial.is_some()).then(|| {
        let started = std::time::Instant::now();
        let provenance = provenance(scene, &settings, loaded.exposure);
        eprintln!("scene identity for the film file: {:.3} s", started.elapsed().as_secs_f64());
        provenance
    });
    let resume = match (&args.checkpoint, &provenance) {
        (Some(path), Some(p)) if resumes(&args, path)? => {
            let film = p.resume_from(path, first_pass)?;
            eprintln!(
                "resuming {} at pass {} (passes {}..{} done)",
                path.display(),
                film.passes.end,
                film.passes.start,
                film.passes.end
            );
            Some(film)
        }
        _ => None,
    };
    let stop = watch_signals().context("installing the SIGINT/SIGTERM handlers")?;
    let checkpoint = match (&args.checkpoint, &provenance) {
        (Some(path), Some(p)) => Some(Checkpointing {
            path: path.clone(),
            interval: Duration::from_secs_f64(args.checkpoint_interval),
            provenance: p.clone(),
        }),
        _ => None,
    };
    let bar = super::progress::RenderBar::new(!args.quiet);
    let report = |p: &crate::integrator::Progress| bar.update(p);
    let control = RenderControl {
        resume,
        first_pass,
        interrupt: Some(&stop.requested),
        progress: Some(&report),
        checkpoint,
    };
    let result = render_with(scene, &settings, control);
    bar.finish();
    let result = result?;
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_owned());
    if write_images {
        let exr = &loaded.output;
        let png = exr.with_extension("png");
        result.film.write_exr(exr)?;
        result.film.write_png(&png, loaded.exposure)?;
        println!("wrote {} and {}", abs(exr).display(), abs(&png).display());
        if loaded.variance {
            let var = exr.with_extension("variance.exr");
            result.film.write_variance_exr(&var)?;
            println!("wrote {}", abs(&var).display());
        }
    }
    if let (Some(path), Some(p)) = (&args.partial, &provenance) {
        p.save_atomically(&result.film, path)?;
        let passes = &result.film.passes;
        println!("wrote partial film {} (passes {}..{})", abs(path).display(), passes.start, passes.end);
    }
    if let Some(path) = &args.checkpoint {
        println!("wrote checkpoint {}", abs(path).display());
    }
    println!("{}", result.summary());
    if result.film.bad.total() > 0 {
        eprintln!(
            "warning: {} samples were NaN, infinite or out of range and were dropped (see the film docs)",
            result.film.bad
        );
    }
    if result.interrupted {
        let sig = stop.signal.load(Ordering::SeqCst) as i32;
        let name = match sig {
            signal_hook::consts::SIGINT => "SIGINT",
            signal_hook::consts::SIGTERM => "SIGTERM",
            _ => "a signal",
        };
        let passes = &result.film.passes;
        eprintln!(
            "stopped by {name} after pass {} (passes {}..{} done)",
            passes.end, passes.start, passes.end
        );
        if let Some(path) = &args.checkpoint {
            let how = if args.resume || args.resume_or_start { "" } else { " and --resume" };
            eprintln!("continue with the same command{how} (checkpoint {})", path.display());
        }
        std::io::stdout().flush()?;
        // The conventional status of a process stopped by a signal, so shells and batch
        // schedulers see it was stopped, not finished.
        std::process::exit(128 + sig);
    }
    Ok(())
}
