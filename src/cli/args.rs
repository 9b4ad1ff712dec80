//! Argument groups and value parsers shared by subcommands.

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::density::{DensityField, Lookup, OctaveMedium, OctaveNoise};
use crate::free_path::{FirstFlight, FreePathModel};
use crate::geometry::{Aabb, Vec3};
use crate::majorant::{MajorantKind, MajorantSpec};
use crate::tracking::Medium;

/// Parses `x,y,z`.
pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| c.trim().parse::<f32>().map_err(|_| format!("'{c}' in '{s}' is not a number")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Vec3::new(x, y, z)),
        [_, _, _] => Err(format!("'{s}' has a non-finite component")),
        _ => Err(format!("expected three comma-separated numbers x,y,z, got '{s}'")),
    }
}

/// Parses a resolution `N` (all axes) or `NX,NY,NZ`.
pub fn parse_res(s: &str) -> Result<[usize; 3], String> {
    let v: Vec<usize> = s
        .split(',')
        .map(|c| c.trim().parse::<usize>().map_err(|_| format!("'{c}' in '{s}' is not a whole number")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [n] => Ok([n; 3]),
        [x, y, z] => Ok([x, y, z]),
        _ => Err(format!("expected N or NX,NY,NZ, got '{s}'")),
    }
}

/// How to build a medium from flags (the scene file offers the same choices).
#[derive(Debug, Clone, Args)]
pub struct MediumArgs {
    /// Density source: `noise` (the seed's octave-noise medium, τ = K·p^E), `constant:TAU`, or
    /// `vol:PATH` (a Mitsuba 3 .vol grid, float32, one channel).
    #[arg(long, default_value = "noise")]
    pub density: String,
    /// Multiplier of the density values (τ = scale · value).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f32,
    /// K > 0 of the noise medium (1/length).
    #[arg(long = "K", default_value_t = 10.0)]
    pub k: f32,
    /// E ≥ 1 of the noise medium.
    #[arg(long = "E", default_value_t = 10.0)]
    pub e: f32,
    /// Noise grid resolution, N or NX,NY,NZ.
    #[arg(long, default_value = "128", value_parser = parse_res)]
    pub noise_res: [usize; 3],
    /// Noise octaves.
    #[arg(long, default_value_t = 6)]
    pub octaves: u32,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    pub noise_seed: u64,
    /// Grid lookup: nearest or trilinear.
    #[arg(long, default_value = "trilinear")]
    pub lookup: Lookup,
    /// Medium box minimum corner x,y,z.
    #[arg(long, default_value = "0,0,0", value_parser = parse_vec3)]
    pub box_min: Vec3,
    /// Medium box maximum corner x,y,z.
    #[arg(long, default_value = "1,1,1", value_parser = parse_vec3)]
    pub box_max: Vec3,
    /// Free-path model: exponential, gamma2, davis (a = 2) or davis:A.
    #[arg(long, default_value = "gamma2")]
    pub model: FreePathModel,
    /// First-flight convention of the medium: reciprocal, entry or origin.
    #[arg(long, default_value = "reciprocal")]
    pub first_flight: FirstFlight,
    /// Majorant structure: global, grid-a, grid-b or grid-b-direct.
    #[arg(long, default_value = "grid-a")]
    pub majorant: MajorantKind,
    /// Majorant grid resolution, N or NX,NY,NZ (default: `majorant::DEFAULT_GRID_RES`).
    #[arg(long, default_value = "16", value_parser = parse_res)]
    pub majorant_res: [usize; 3],
    /// Two-stage thinning of free flights: settle tentative collisions against the pointwise age
    /// bound before looking the density up (same results bit for bit, fewer lookups): true or false.
    #[arg(long, default_value_t = crate::majorant::DEFAULT_TWO_STAGE, action = clap::ArgAction::Set)]
    pub two_stage: bool,
}

impl MediumArgs {
    /// A one-line description of the density for reports.
    pub fn describe(&self) -> String {
        if self.density == "noise" {
            format!(
                "octave noise K={} E={} res={:?} octaves={} seed={} {}",
                self.k,
                self.e,
                self.noise_res,
                self.octaves,
                self.noise_seed,
                self.lookup.name()
            )
        } else {
            self.density.clone()
        }
    }

    /// Builds the density field and the medium.
    pub fn build(&self) -> Result<Medium> {
        let bounds = Aabb::new(self.box_min, self.box_max);
        bounds.validate().map_err(|e| anyhow::anyhow!("--box-min/--box-max: {e}"))?;
        let field = if self.density == "noise" {
            let noise = OctaveNoise { seed: self.noise_seed, octaves: self.octaves, ..Default::default() };
            let m = OctaveMedium { k: self.k, e: self.e, res: self.noise_res, noise };
            m.build(bounds, self.lookup).map_err(anyhow::Error::msg).context("noise medium")?
        } else if let Some(tau) = self.density.strip_prefix("constant:") {
            let tau: f32 =
                tau.parse().with_context(|| format!("--density {}: not a number", self.density))?;
            DensityField::constant(bounds, tau).map_err(anyhow::Error::msg).context("--density")?
        } else if let Some(path) = self.density.strip_prefix("vol:") {
            let grid = crate::density::read_vol(std::path::Path::new(path))?;
            DensityField::grid(bounds, 1.0, grid, self.lookup)
                .map_err(anyhow::Error::msg)
                .context("--density")?
        } else {
            bail!("--density must be 'noise', 'constant:TAU' or 'vol:PATH', got '{}'", self.density);
        };
        let field = DensityField::new(bounds, field.scale() * self.scale, field.source().clone())
            .map_err(|e| anyhow::anyhow!("--scale: {e}"))?;
        let spec = MajorantSpec { kind: self.majorant, res: self.majorant_res, two_stage: self.two_stage };
        Medium::new(field, self.model, self.first_flight, spec).map_err(anyhow::Error::msg)
    }
}
