//! Writes the density of one medium of a scene file as a Mitsuba 3 `.vol` grid, so that another
//! renderer (or Kiri itself, with `type = "vol"`) can read the very field Kiri builds — for
//! instance an octave-noise medium, which only Kiri generates. The file holds the grid's values
//! v (float32, x fastest, the medium's box as its bounding box); the medium is
//! τ(x) = scale · v(x) over that box, read with the medium's lookup. One line on stdout gives
//! what a reader needs besides the file:
//!
//! ```text
//! scale 6 box -0.999 -0.999 -0.999 0.999 0.995 0.999 res 64 64 64 lookup trilinear
//! ```
//!
//! ```sh
//! cargo run --release --example density_to_vol -- scenes/cornell-fog.toml fog target/fog.vol
//! ```
//!
//! `tools/cornell_fog_vs_mitsuba.py` uses it. Only dense grids (`noise`, `vol`) can be written.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use kiri::density::field::DensitySource;
use kiri::density::write_vol;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene, medium, out] = &args[..] else {
        bail!("usage: density_to_vol SCENE.toml MEDIUM-NAME OUT.vol");
    };
    let loaded = kiri::scene_file::load(&PathBuf::from(scene))?;
    let names: Vec<&str> = loaded.scene.media.iter().map(|m| m.name.as_str()).collect();
    let m = loaded
        .scene
        .media
        .iter()
        .find(|m| m.name == *medium)
        .with_context(|| format!("{scene} has no medium named '{medium}' (it has {names:?})"))?;
    let field = m.tracked.flights.field();
    let DensitySource::Grid { grid, lookup } = field.source() else {
        bail!("medium '{medium}' of {scene} is not a dense voxel grid (a constant or a sparse .vdb grid)");
    };
    let b = field.bounds();
    write_vol(out.as_ref(), grid, [b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z])
        .with_context(|| format!("writing {out}"))?;
    let [nx, ny, nz] = grid.res();
    println!(
        "scale {} box {} {} {} {} {} {} res {nx} {ny} {nz} lookup {lookup}",
        field.scale(),
        b.min.x,
        b.min.y,
        b.min.z,
        b.max.x,
        b.max.y,
        b.max.z
    );
    Ok(())
}
