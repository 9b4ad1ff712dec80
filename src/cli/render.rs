//! `kiri render`: render a scene file (or the built-in default scene), write a linear EXR and a
//! tone-mapped PNG beside it, and print where they went with a one-line summary.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use crate::integrator::{IntegratorKind, StopCondition, render};
use crate::majorant::MajorantKind;
use crate::scene_file::{self, LoadedScene, Resolution};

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
    #[arg(long, value_enum)]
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
    #[arg(long, value_enum)]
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
}

/// Parses `WxH`.
pub fn parse_image_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("expected WIDTHxHEIGHT, got '{s}'"))?;
    let p = |v: &str| v.trim().parse::<u32>().map_err(|_| format!("'{v}' in '{s}' is not a whole number"));
    Ok((p(w)?, p(h)?))
}

/// Reads the scene (the one scene reader), applies the flags that override it, then builds it.
fn build(args: &RenderArgs) -> Result<LoadedScene> {
    let mut doc = scene_file::read(args.scene.as_deref())?;
    let file = &mut doc.file;
    if let Some(kind) = args.majorant {
        file.medium.majorant.structure = kind;
    }
    if let Some(two_stage) = args.two_stage {
        file.medium.tracking.two_stage = two_stage;
    }
    if let Some(residual) = args.residual {
        file.medium.tracking.residual = residual;
    }
    if let Some(res) = args.majorant_res {
        file.medium.majorant.res = Resolution::Axes(res);
    }
    if let Some((w, h)) = args.res {
        let (width, height) = file.camera.size_mut();
        (*width, *height) = (w, h);
    }
    if args.spp.is_some() || args.time_limit.is_some() {
        file.render.spp = args.spp;
        file.render.time_limit = args.time_limit;
    }
    if let Some(seed) = args.seed {
        file.render.seed = seed;
    }
    if let Some(t) = args.threads {
        file.render.threads = t;
    }
    if let Some(i) = args.integrator {
        file.render.integrator = i;
    }
    if let Some(o) = &args.output {
        file.render.output = o.clone();
    }
    file.render.variance |= args.variance;
    Ok(doc.build()?)
}

/// Runs the subcommand.
pub fn run(args: RenderArgs) -> Result<()> {
    let loaded = build(&args)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let ext = loaded.output.extension().and_then(|e| e.to_str()).unwrap_or("");
    if !ext.eq_ignore_ascii_case("exr") {
        bail!("output {} must end in .exr (the PNG is written beside it)", loaded.output.display());
    }
    let mut settings = loaded.settings;
    settings.progress = !args.quiet;
    let scene = &loaded.scene;
    eprintln!(
        "rendering {}x{}, {} free paths, first flight {}, majorant {}{} ({} bytes), integrator {}, {}",
        scene.camera.width,
        scene.camera.height,
        scene.medium.model(),
        scene.medium.first_flight(),
        scene.medium.majorant().kind(),
        match (scene.medium.tracking().two_stage, scene.medium.tracking().residual) {
            (false, false) => "",
            (true, false) => " two-stage",
            (false, true) => " residual",
            (true, true) => " two-stage residual",
        },
        scene.medium.majorant().bytes(),
        settings.integrator,
        match settings.stop {
            StopCondition::Spp(n) => format!("{n} spp"),
            StopCondition::TimeLimit { seconds, .. } => format!("time limit {seconds} s"),
        }
    );
    if let Some(choice) = scene.medium.auto_choice() {
        eprintln!("{choice}");
    }
    let result = render(scene, &settings)?;
    let exr = &loaded.output;
    let png = exr.with_extension("png");
    result.film.write_exr(exr)?;
    result.film.write_png(&png, loaded.exposure)?;
    let abs = |p: &PathBuf| std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
    println!("wrote {} and {}", abs(exr).display(), abs(&png).display());
    if loaded.variance {
        let var = exr.with_extension("variance.exr");
        result.film.write_variance_exr(&var)?;
        println!("wrote {}", abs(&var).display());
    }
    println!("{}", result.summary());
    Ok(())
}
