//! Integrators: the unidirectional volumetric path tracer with next-event estimation and MIS
//! ([`volpath`]), the analog random walk kept as a reference ([`analog`]), how both walk a ray
//! through surfaces and media ([`trace`]), and the parallel, deterministic render loop that
//! drives either ([`render`](mod@render)).

pub mod analog;
pub mod emission;
pub mod identity;
pub mod pilots;
pub mod render;
#[cfg(test)]
mod test_scene;
pub mod trace;
pub mod volpath;

use crate::closed_set::ClosedSet;

pub use render::{CheckpointStats, Checkpointing, RenderControl, RenderError, render_with};
pub use render::{Progress, RenderResult, RenderSettings, Renderer, StopCondition, render};

/// Which estimator to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum IntegratorKind {
    /// `volpath`: delta-tracked free flights, NEE with ratio-tracked transmittance, MIS with
    /// phase sampling, optional Russian roulette ([`volpath`]).
    #[default]
    VolPath,
    /// `analog`: the reference — free flights and phase sampling only; radiance is picked up
    /// when a path escapes ([`analog`]).
    Analog,
}

impl ClosedSet for IntegratorKind {
    const WHAT: &'static str = "integrator";
    const VARIANTS: &'static [Self] = &[IntegratorKind::VolPath, IntegratorKind::Analog];

    fn name(self) -> &'static str {
        match self {
            IntegratorKind::VolPath => "volpath",
            IntegratorKind::Analog => "analog",
        }
    }

    fn help(self) -> &'static str {
        match self {
            IntegratorKind::VolPath => {
                "Delta-tracked free flights, NEE with ratio-tracked transmittance, MIS with phase \
                 sampling, optional Russian roulette"
            }
            IntegratorKind::Analog => {
                "The reference — free flights and phase sampling only; radiance is picked up when a \
                 path escapes"
            }
        }
    }
}

crate::closed_set_traits!(IntegratorKind);

/// Per-path options shared by the integrators.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathOptions {
    /// Maximum number of real scattering events on a path (paths are cut after it).
    pub max_depth: u32,
    /// Russian roulette after a few bounces (volpath only). Unbiased either way.
    pub russian_roulette: bool,
}

impl Default for PathOptions {
    fn default() -> Self {
        Self { max_depth: 1000, russian_roulette: true }
    }
}

/// The power heuristic (β = 2) weight of a strategy with density `a` against one with `b`.
#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 == 0.0 {
        0.0
    } else if a2.is_infinite() {
        1.0
    } else {
        a2 / (a2 + b2)
    }
}
