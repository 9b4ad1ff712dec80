//! The user-facing choices: which free-path model, and what the first flight's age means.

use serde::{Deserialize, Serialize};

use crate::closed_set::ClosedSet;

use super::Law;

/// A free-path model, as scene files write it (`[medium.model] type = "davis"`, `a = 2`).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum FreePathModel {
    /// `exponential`: σ = τ, the classic medium every other renderer handles.
    Exponential,
    /// `gamma2`: the seed paper's Eq. (19), σ = τ² s / (τ s + 1); negatively correlated
    /// particles, constant-τ free paths Gamma(2, τ) distributed.
    #[default]
    Gamma2,
    /// `davis`: σ = τ / (1 + τ s / a), a > 0; positively correlated (clustered) particles.
    Davis {
        /// Shape a > 0 (the `reciprocal` first flight needs a > 1).
        #[serde(default = "default_davis_a")]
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
}

impl ClosedSet for FirstFlight {
    const WHAT: &'static str = "first-flight convention";
    const VARIANTS: &'static [Self] = &FirstFlight::ALL;

    fn name(self) -> &'static str {
        match self {
            FirstFlight::Reciprocal => "reciprocal",
            FirstFlight::Entry => "entry",
            FirstFlight::Origin => "origin",
        }
    }

    fn help(self) -> &'static str {
        match self {
            FirstFlight::Reciprocal => {
                "The medium's entry point is uncorrelated with the particles (Bitterli et al. 2018). \
                 The flight uses the mean-free-path-weighted survival T_u(s) = (1/μ) ∫ₛ^∞ T, i.e. the \
                 model's first-flight law, with s = 0 at the entry"
            }
            FirstFlight::Entry => {
                "The entry point acts like a scattering event: the model's ordinary law with s = 0 \
                 where the ray enters the medium's bounds"
            }
            FirstFlight::Origin => {
                "s is measured from the ray origin (the camera), so the medium is entered already \
                 aged by the distance travelled through empty space"
            }
        }
    }
}

crate::closed_set_traits!(FirstFlight);

/// The shape of `davis` when none is given: a = 2.
pub const DEFAULT_DAVIS_A: f32 = 2.0;

fn default_davis_a() -> f32 {
    DEFAULT_DAVIS_A
}

/// What is wrong with a model's parameters.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// Davis shape not finite and positive.
    #[error("davis shape a must be finite and > 0, got {0}")]
    DavisShape(f32),
    /// The reciprocal first flight is undefined without a finite mean free path.
    #[error(
        "the reciprocal first flight needs a finite mean free path, i.e. davis a > 1 (got {0}); \
         use first-flight 'entry' or 'origin', or a larger a"
    )]
    ReciprocalNeedsMeanFreePath(f32),
}

impl std::fmt::Display for FreePathModel {
    /// The scene file's `type` name, with the shape for `davis` (`davis:2`, as the CLI takes it).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FreePathModel::Exponential => f.write_str("exponential"),
            FreePathModel::Gamma2 => f.write_str("gamma2"),
            FreePathModel::Davis { a } => write!(f, "davis:{a}"),
        }
    }
}

impl FreePathModel {
    /// Checks the model's parameters, and that `first_flight` is defined for it.
    pub fn validate(self, first_flight: FirstFlight) -> Result<(), ModelError> {
        if let FreePathModel::Davis { a } = self {
            if !(a.is_finite() && a > 0.0) {
                return Err(ModelError::DavisShape(a));
            }
            if first_flight == FirstFlight::Reciprocal && a <= 1.0 {
                return Err(ModelError::ReciprocalNeedsMeanFreePath(a));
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
