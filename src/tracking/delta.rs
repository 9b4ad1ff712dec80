//! Delta (Woodcock) tracking: exact sampling of the next real collision.

use crate::density::TauField;
use crate::free_path::ExtinctionLaw;
use crate::majorant::MajorantStructure;
use crate::sampler::Sampler;

use super::TrackStats;
use super::traverse::{Control, FlightSpan, for_each_tentative_collision};

/// The outcome of one free flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlightEvent {
    /// A real collision at ray parameter `t`, where the age was `s`.
    Collision {
        /// Distance along the ray.
        t: f32,
        /// Age at the collision (the flight's s at t).
        s: f32,
    },
    /// No real collision before the end of the interval.
    Escaped,
}

/// Samples the first real collision of the flight `span` (age `s_offset + t` at parameter t).
///
/// With `TWO_STAGE`, a tentative collision whose acceptance threshold u·σ̄ already exceeds the
/// pointwise bound σ(τ_max, s) ≥ σ is rejected without looking τ up: the decision is the one a
/// lookup would have given (u·σ̄ ≥ bound ≥ σ), from the same random number, so both modes
/// return the same event for the same sampler state and differ only in lookups.
///
/// Conditional on the ray and the offset, the hazard h(t) = σ(τ(x(t)), s_offset + t) is a fixed
/// function of t, so the first collision is the first arrival of an inhomogeneous Poisson
/// process and thinning a majorant process σ̄(t) ≥ h(t) is exact, whatever σ̄ looks like as
/// long as it is fixed before sampling (it may depend on the offset and the cell layout).
/// The age-exact structures use σ̄(t) = σ(τ_max, s_offset + t) · guard per segment; where the
/// density is one constant their σ̄ is the hazard itself (guard 1), the acceptance probability
/// σ/σ̄ is exactly 1, and such a collision ([`TentativeCollision::certain`]) is taken as real
/// without a lookup or a random number — which is why a constant medium has no null collision
/// at all under them. (A comparison u·σ̄ < σ would say the same for every u < 1 in exact
/// arithmetic but not always in f32: for a subnormal σ̄, u·σ̄ can round back up to σ̄.)
///
/// [`TentativeCollision::certain`]: super::traverse::TentativeCollision::certain
#[inline]
pub fn delta_track<const TWO_STAGE: bool, L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
    law: L,
    field: &F,
    majorant: &M,
    span: &FlightSpan,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> FlightEvent {
    stats.flights += 1;
    let mut event = FlightEvent::Escaped;
    for_each_tentative_collision(law, field, majorant, span, sampler, stats, |c, probe, sampler, stats| {
        if c.certain {
            stats.real_collisions += 1;
            event = FlightEvent::Collision { t: c.t, s: c.s };
            return Control::Stop;
        }
        // Accept as real with probability σ/σ̄: real iff u·σ̄ < σ.
        let threshold = sampler.next_f32() * c.sigma_maj;
        if TWO_STAGE && threshold >= probe.age_bound(&c) {
            stats.null_collisions += 1;
            return Control::Continue;
        }
        if threshold < probe.sigma(&c, stats) {
            stats.real_collisions += 1;
            event = FlightEvent::Collision { t: c.t, s: c.s };
            Control::Stop
        } else {
            stats.null_collisions += 1;
            Control::Continue
        }
    });
    event
}
