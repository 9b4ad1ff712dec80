//! The user-facing choices: which free-path model, and what the first flight's age means.

use super::Law;

/// A free-path model, named as in the CLI and scene files.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FreePathModel {
    /// `exponential`: σ = τ, the classic medium every other renderer handles.
    Exponential,
    /// `gamma2`: the seed paper's Eq. (19), σ = τ² s / (τ s + 1); negatively correlated
    /// particles, constant-τ free paths Gamma(2, τ) distributed.
    Gamma2,
    /// `davis`: σ = τ / (1 + τ s / a), a > 0; positively correlated (clustered) particles.
    Davis {
        /// Shape a > 0 (the `reciprocal` first flight needs a > 1).
        a: f32,
    },
}

/// What the age `s` is on a flight that does not start at a real scattering event — from the
/// camera, or from anything else not correlated with the medium's particles. The seed paper
/// leaves this open; it changes images, so Kiri makes it explicit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FirstFlight {
    /// `reciprocal` (default): the medium's entry point is uncorrelated with the particles
    /// (Bitterli et al. 2018). The flight uses the mean-free-path-weighted survival
    /// T_u(s) = (1/μ) ∫ₛ^∞ T, i.e. the model's first-flight law, with s = 0 at the entry.
    #[default]
    Reciprocal,
    /// `entry`: the entry point acts like a scattering event: the model's ordinary law with
    /// s = 0 where the ray enters the medium's bounds.
    Entry,
    /// `origin`: s is measured from the ray origin (the camera), so the medium is entered
    /// already aged by the distance travelled through empty space.
    Origin,
}

impl FirstFlight {
    /// All conventions, for tests and sweeps.
    pub const ALL: [FirstFlight; 3] = [FirstFlight::Reciprocal, FirstFlight::Entry, FirstFlight::Origin];

    /// Name used in the CLI and scene files.
    pub fn name(self) -> &'static str {
        match self {
            FirstFlight::Reciprocal => "reciprocal",
            FirstFlight::Entry => "entry",
            FirstFlight::Origin => "origin",
        }
    }
}

impl std::str::FromStr for FirstFlight {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|c| c.name() == s).ok_or_else(|| {
            format!("unknown first-flight convention '{s}' (expected reciprocal, entry or origin)")
        })
    }
}

impl FreePathModel {
    /// Name used in the CLI and scene files.
    pub fn name(self) -> &'static str {
        match self {
            FreePathModel::Exponential => "exponential",
            FreePathModel::Gamma2 => "gamma2",
            FreePathModel::Davis { .. } => "davis",
        }
    }

    /// Checks the model's parameters, and that `first_flight` is defined for it.
    pub fn validate(self, first_flight: FirstFlight) -> Result<(), String> {
        if let FreePathModel::Davis { a } = self {
            if !(a.is_finite() && a > 0.0) {
                return Err(format!("davis shape a must be finite and > 0, got {a}"));
            }
            if first_flight == FirstFlight::Reciprocal && a <= 1.0 {
                return Err(format!(
                    "the reciprocal first flight needs a finite mean free path, i.e. davis a > 1 (got {a}); \
                     use first-flight 'entry' or 'origin', or a larger a"
                ));
            }
        }
        Ok(())
    }

    /// The law of flights that start at a real scattering event: σ(τ, s).
    pub fn scatter_law(self) -> Law {
        match self {
            FreePathModel::Exponential => Law::Exponential,
            FreePathModel::Gamma2 => Law::Gamma2,
            FreePathModel::Davis { a } => Law::Davis(a),
        }
    }

    /// The law of first flights under `convention`.
    pub fn first_flight_law(self, convention: FirstFlight) -> Law {
        match (convention, self) {
            (FirstFlight::Reciprocal, FreePathModel::Gamma2) => Law::Gamma2Reciprocal,
            (FirstFlight::Reciprocal, FreePathModel::Davis { a }) => Law::DavisReciprocal(a),
            _ => self.scatter_law(),
        }
    }
}

impl std::str::FromStr for FreePathModel {
    type Err = String;
    /// Parses `exponential`, `gamma2`, `davis` (a = 2) or `davis:A`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "exponential" => Ok(FreePathModel::Exponential),
            "gamma2" => Ok(FreePathModel::Gamma2),
            "davis" => Ok(FreePathModel::Davis { a: 2.0 }),
            _ => match s.strip_prefix("davis:") {
                Some(a) => a
                    .parse::<f32>()
                    .map(|a| FreePathModel::Davis { a })
                    .map_err(|_| format!("davis shape in '{s}' is not a number")),
                None => Err(format!(
                    "unknown free-path model '{s}' (expected exponential, gamma2, davis or davis:A)"
                )),
            },
        }
    }
}
