//! Argument groups and value parsers shared by subcommands.

use std::ffi::OsStr;
use std::marker::PhantomData;
use std::path::PathBuf;

use anyhow::Result;
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::error::ErrorKind;
use clap::{Arg, Args};
use serde::Deserialize;

use crate::closed_set::ClosedSet;
use crate::density::{Lookup, OctaveNoise};
use crate::free_path::{FirstFlight, FreePathModel};
use crate::geometry::Vec3;
use crate::majorant::MajorantKind;
use crate::scene_file::{
    DensitySection, MajorantSection, MediumSection, Resolution, ScalarOrRgb, TrackingSection,
};
use crate::tracking::Medium;

/// The value parser of a flag taking a member of a closed set: it accepts exactly the set's
/// names and lists them, each with its help, in `--help` (`value_parser = closed_set::<T>()`).
pub fn closed_set<T: ClosedSet>() -> ClosedSetParser<T> {
    ClosedSetParser(PhantomData)
}

/// See [`closed_set`].
#[derive(Clone, Copy, Debug)]
pub struct ClosedSetParser<T>(PhantomData<T>);

impl<T: ClosedSet + Send + Sync> ClosedSetParser<T> {
    fn values() -> impl Iterator<Item = PossibleValue> {
        T::VARIANTS.iter().map(|v| PossibleValue::new(v.name()).help(v.help()))
    }
}

impl<T: ClosedSet + Send + Sync> TypedValueParser for ClosedSetParser<T> {
    type Value = T;

    fn parse_ref(&self, cmd: &clap::Command, arg: Option<&Arg>, value: &OsStr) -> Result<T, clap::Error> {
        // clap's parser of possible values checks the name and words the error as for any flag
        // (the accepted values, a suggestion for a near miss).
        let name = PossibleValuesParser::new(Self::values()).parse_ref(cmd, arg, value)?;
        let ignore_case = arg.is_some_and(|a| a.is_ignore_case_set());
        match T::VARIANTS.iter().copied().find(|v| PossibleValue::new(v.name()).matches(&name, ignore_case)) {
            Some(v) => Ok(v),
            // Not reached: clap has just accepted the name as one of the set's.
            None => {
                T::from_name(&name).map_err(|e| clap::Error::raw(ErrorKind::InvalidValue, format!("{e}\n")))
            }
        }
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(Self::values()))
    }
}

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

/// Parses a free-path model: a scene file's `type` name (`exponential`, `gamma2`, `davis`),
/// optionally followed by `:A` for davis's shape. The name goes through the same serde derive
/// as scene files, so the two cannot disagree on what a model is called.
pub fn parse_model(s: &str) -> Result<FreePathModel, String> {
    let (name, a) = match s.split_once(':') {
        Some((name, a)) => {
            (name, Some(a.parse::<f64>().map_err(|_| format!("shape '{a}' in '{s}' is not a number"))?))
        }
        None => (s, None),
    };
    let mut table = toml::Table::new();
    table.insert("type".into(), toml::Value::String(name.into()));
    if let Some(a) = a {
        table.insert("a".into(), toml::Value::Float(a));
    }
    let model = FreePathModel::deserialize(table).map_err(|e| format!("model '{s}': {}", e.message()))?;
    if a.is_some() && !matches!(model, FreePathModel::Davis { .. }) {
        return Err(format!("model '{s}': only davis takes a shape"));
    }
    Ok(model)
}

/// The `--density` flag: which source the medium's `[medium.density]` section gets.
#[derive(Clone, Debug, PartialEq)]
pub enum DensityFlag {
    /// `noise`: the seed's octave-noise medium, with the noise flags.
    Noise,
    /// `constant:TAU`.
    Constant(f32),
    /// `vol:PATH`.
    Vol(PathBuf),
}

/// Parses `noise`, `constant:TAU` or `vol:PATH`.
pub fn parse_density(s: &str) -> Result<DensityFlag, String> {
    if s == "noise" {
        Ok(DensityFlag::Noise)
    } else if let Some(tau) = s.strip_prefix("constant:") {
        tau.parse().map(DensityFlag::Constant).map_err(|_| format!("'{tau}' in '{s}' is not a number"))
    } else if let Some(path) = s.strip_prefix("vol:") {
        Ok(DensityFlag::Vol(path.into()))
    } else {
        Err(format!("expected 'noise', 'constant:TAU' or 'vol:PATH', got '{s}'"))
    }
}

/// How to build a medium from flags: each flag is a key of a scene file's `[medium]`, and the
/// medium is built by the same code ([`MediumSection::build`]).
#[derive(Debug, Clone, Args)]
pub struct MediumArgs {
    /// Density source: `noise` (the seed's octave-noise medium, τ = K·p^E), `constant:TAU`, or
    /// `vol:PATH` (a Mitsuba 3 .vol grid, float32, one channel).
    #[arg(long, default_value = "noise", value_parser = parse_density)]
    pub density: DensityFlag,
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
    #[arg(long, default_value = "128", value_parser = Resolution::parse)]
    pub noise_res: [usize; 3],
    /// Noise octaves.
    #[arg(long, default_value_t = OctaveNoise::default().octaves)]
    pub octaves: u32,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    pub noise_seed: u64,
    /// Grid lookup.
    #[arg(long, value_parser = closed_set::<Lookup>(), default_value_t = Lookup::default())]
    pub lookup: Lookup,
    /// Medium box minimum corner x,y,z.
    #[arg(long, default_value = "0,0,0", value_parser = parse_vec3)]
    pub box_min: Vec3,
    /// Medium box maximum corner x,y,z.
    #[arg(long, default_value = "1,1,1", value_parser = parse_vec3)]
    pub box_max: Vec3,
    /// Free-path model: exponential, gamma2, davis (a = 2) or davis:A.
    #[arg(long, default_value = "gamma2", value_parser = parse_model)]
    pub model: FreePathModel,
    /// First-flight convention of the medium.
    #[arg(long, value_parser = closed_set::<FirstFlight>(), default_value_t = FirstFlight::default())]
    pub first_flight: FirstFlight,
    /// Majorant structure.
    #[arg(long, value_parser = closed_set::<MajorantKind>(), default_value_t = MajorantKind::Auto)]
    pub majorant: MajorantKind,
    /// Majorant grid resolution, N or NX,NY,NZ.
    #[arg(long, default_value = "16", value_parser = Resolution::parse)]
    pub majorant_res: [usize; 3],
    /// Two-stage thinning of free flights: settle tentative collisions against the pointwise
    /// bound before looking the density up (same results bit for bit, fewer lookups): true or
    /// false; unset, the structure's default (on for `auto`).
    #[arg(long)]
    pub two_stage: Option<bool>,
    /// Residual ratio tracking of shadow rays (per-cell minorant as control): true or false;
    /// unset, the structure's default (on for `auto`).
    #[arg(long)]
    pub residual: Option<bool>,
}

impl MediumArgs {
    /// The `[medium]` section these flags describe (albedo 1: flights do not read it).
    pub fn section(&self) -> MediumSection {
        let density = match &self.density {
            DensityFlag::Noise => DensitySection::Noise {
                k: self.k,
                e: self.e,
                res: Resolution::Axes(self.noise_res),
                octaves: self.octaves,
                seed: self.noise_seed,
                base_frequency: OctaveNoise::default().base_frequency,
            },
            DensityFlag::Constant(value) => DensitySection::Constant { value: *value },
            DensityFlag::Vol(path) => DensitySection::Vol { path: path.clone() },
        };
        MediumSection {
            name: None,
            box_min: Some(self.box_min.into()),
            box_max: Some(self.box_max.into()),
            density,
            scale: ScalarOrRgb::Scalar(self.scale),
            lookup: self.lookup,
            albedo: ScalarOrRgb::Scalar(1.0),
            phase: Default::default(),
            model: self.model,
            first_flight: self.first_flight,
            majorant: MajorantSection { structure: self.majorant, res: Resolution::Axes(self.majorant_res) },
            tracking: TrackingSection { two_stage: self.two_stage, residual: self.residual },
            emission: None,
            framework: Default::default(),
            transmittance: None,
        }
    }

    /// A one-line description of the density for reports.
    pub fn describe(&self) -> String {
        match &self.density {
            DensityFlag::Noise => format!(
                "octave noise K={} E={} res={:?} octaves={} seed={} {}",
                self.k, self.e, self.noise_res, self.octaves, self.noise_seed, self.lookup
            ),
            DensityFlag::Constant(tau) => format!("constant:{tau}"),
            DensityFlag::Vol(path) => format!("vol:{} {}", path.display(), self.lookup),
        }
    }

    /// Builds the medium, as a scene file with these keys would (paths relative to the working
    /// directory).
    pub fn build(&self) -> Result<Medium> {
        self.section().build_flights(std::path::Path::new(".")).map_err(|e| {
            // Name the flags that set the key, not the scene file's key.
            let flags = match e.key.as_ref() {
                "[medium] scale" => "--scale",
                "[medium] box_min/box_max" => "--box-min/--box-max",
                "[medium.density]" => "--density (with --K, --E, --noise-res, --octaves)",
                _ => "--model/--first-flight/--majorant/--majorant-res",
            };
            anyhow::Error::new(e.problem).context(flags)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_names_are_the_scene_files() {
        assert_eq!(parse_model("gamma2"), Ok(FreePathModel::Gamma2));
        assert_eq!(parse_model("exponential"), Ok(FreePathModel::Exponential));
        assert_eq!(parse_model("davis"), Ok(FreePathModel::Davis { a: 2.0 }));
        assert_eq!(parse_model("davis:3.5"), Ok(FreePathModel::Davis { a: 3.5 }));
        assert!(parse_model("gamma3").unwrap_err().contains("gamma3"));
        assert!(parse_model("davis:x").unwrap_err().contains("not a number"));
        assert!(parse_model("gamma2:2").is_err(), "gamma2 has no shape");
        for m in [FreePathModel::Exponential, FreePathModel::Gamma2, FreePathModel::Davis { a: 1.5 }] {
            assert_eq!(parse_model(&m.to_string()), Ok(m), "Display round-trips through the parser");
        }
    }

    #[test]
    fn density_flags() {
        assert_eq!(parse_density("noise"), Ok(DensityFlag::Noise));
        assert_eq!(parse_density("constant:2.5"), Ok(DensityFlag::Constant(2.5)));
        assert_eq!(parse_density("vol:a/b.vol"), Ok(DensityFlag::Vol("a/b.vol".into())));
        assert!(parse_density("constant:x").is_err());
        assert!(parse_density("fog").is_err());
    }
}
