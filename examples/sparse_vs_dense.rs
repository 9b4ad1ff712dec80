//! What sparse storage costs: renders a `vdb` scene with its grid stored sparsely and densified
//! over the same box, under several majorant structures, in interleaved slices of equal work in
//! one process, and prints paths/s per storage and structure, their ratio, and memory.
//!
//! ```sh
//! python3 tools/make_cloud.py                      # target/cloud.vdb
//! cargo run --release --example sparse_vs_dense -- scenes/cloud.toml [--rounds 3] [--spp 2] [--res 192x144]
//! ```

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use kiri::integrator::{RenderSettings, StopCondition, render};
use kiri::majorant::{MajorantKind, MajorantSpec};
use kiri::scene::Scene;
use kiri::scene_file::format::DensitySection;

struct Args {
    scene: PathBuf,
    rounds: u32,
    spp: u32,
    res: (u32, u32),
}

fn args() -> Result<Args> {
    let mut a = Args { scene: "scenes/cloud.toml".into(), rounds: 3, spp: 2, res: (192, 144) };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut value = || it.next().with_context(|| format!("{arg} needs a value"));
        match arg.as_str() {
            "--rounds" => a.rounds = value()?.parse()?,
            "--spp" => a.spp = value()?.parse()?,
            "--res" => {
                let v = value()?;
                let (w, h) = v.split_once('x').with_context(|| format!("--res WxH, got {v}"))?;
                a.res = (w.parse()?, h.parse()?);
            }
            s if !s.starts_with('-') => a.scene = s.into(),
            s => bail!("unknown flag {s}"),
        }
    }
    Ok(a)
}

fn main() -> Result<()> {
    let a = args()?;
    let mut doc = kiri::scene_file::read(Some(&a.scene))?;
    let DensitySection::Vdb { dense, .. } = &mut doc.file.medium[0].density else {
        bail!("{}: not a vdb scene", a.scene.display());
    };
    *dense = false;
    let (w, h) = doc.file.camera.size_mut();
    (*w, *h) = a.res;
    let sparse = doc.build()?.scene;
    if let DensitySection::Vdb { dense, .. } = &mut doc.file.medium[0].density {
        *dense = true;
    }
    let dense = doc.build()?.scene;

    let field = sparse.media[0].tracked.flights.field();
    let kiri::density::field::DensitySource::Sparse { grid, .. } = field.source() else { unreachable!() };
    let active_bytes = grid.active_voxels() * 4;
    let (constants, leaves) = grid.slot_counts();
    println!(
        "{}: {} active voxels in a {:?} box; sparse {:.1} MB ({} leaf bricks, {} constant) = {:.3}x the active voxels' f32 ({:.1} MB); dense {:.1} MB",
        a.scene.display(),
        grid.active_voxels(),
        grid.res(),
        field.bytes() as f64 / 1e6,
        leaves,
        constants,
        field.bytes() as f64 / active_bytes as f64,
        active_bytes as f64 / 1e6,
        dense.media[0].tracked.flights.field().bytes() as f64 / 1e6,
    );

    let kinds = [MajorantKind::Global, MajorantKind::GridA, MajorantKind::AdaptiveA, MajorantKind::Auto];
    let spec = |kind| MajorantSpec::new(kind).with_res(doc.file.medium[0].majorant_spec().res);
    let mut runs: Vec<(String, Scene, Duration, u64)> = Vec::new();
    for kind in kinds {
        for (storage, scene) in [("sparse", &sparse), ("dense", &dense)] {
            let s = scene.with_majorant(spec(kind))?;
            let label = match s.media[0].tracked.flights.auto_choice() {
                Some(c) => format!("{kind} ({}@{})", c.spec.kind, c.spec.res[0]),
                None => kind.to_string(),
            };
            println!("{storage:>6} {label}: built");
            runs.push((format!("{storage:>6} {label}"), s, Duration::ZERO, 0));
        }
    }
    let settings = |round: u32| RenderSettings {
        stop: StopCondition::Spp(a.spp),
        seed: 1 + round as u64,
        ..RenderSettings::default()
    };
    // Interleaved: every run renders one equal slice per round, so a slow moment of the
    // machine falls on all of them alike.
    for round in 0..a.rounds {
        for (_, scene, wall, paths) in &mut runs {
            let r = render(scene, &settings(round))?;
            assert_eq!(r.stats.majorant_violations, 0);
            *wall += r.wall;
            *paths += r.paths;
        }
    }
    let rate = |i: usize| runs[i].3 as f64 / runs[i].2.as_secs_f64();
    let best_dense = (0..runs.len()).filter(|i| i % 2 == 1).map(rate).fold(0.0, f64::max);
    println!("paths/s over {} rounds of {} spp at {}x{}:", a.rounds, a.spp, a.res.0, a.res.1);
    for i in (0..runs.len()).step_by(2) {
        let (s, d) = (rate(i), rate(i + 1));
        println!(
            "{}: {:.0}   {}: {:.0}   sparse/dense {:.3}   sparse / best dense {:.3}",
            runs[i].0,
            s,
            runs[i + 1].0,
            d,
            s / d,
            s / best_dense
        );
    }
    Ok(())
}
