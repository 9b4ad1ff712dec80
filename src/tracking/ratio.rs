//! Ratio tracking: an unbiased transmittance estimate for shadow rays.

use crate::density::TauField;
use crate::free_path::ExtinctionLaw;
use crate::majorant::MajorantStructure;
use crate::sampler::Sampler;

use super::TrackStats;
use super::traverse::{Control, FlightSpan, for_each_tentative_collision};

/// Weight below which ratio tracking plays Russian roulette.
pub const RR_THRESHOLD: f32 = 0.05;
/// Probability that the roulette ends the estimate.
pub const RR_KILL: f32 = 0.75;

/// Estimates the transmittance over the flight `span` (age `s_offset + t` at parameter t): T̂ = Π (1 − σ(xᵢ, sᵢ)/σ̄ᵢ) over the tentative collisions of the majorant
/// process — constant per segment, or σ̄(s) = σ(τ_max, s) · guard on the age-exact
/// structures' segments, whose tentative collisions come from the same process delta tracking
/// thins. Unbiased for any majorant; if a bound ever fails the weight can turn negative,
/// which stays unbiased (it is counted as a violation all the same).
///
/// There is no two-stage variant: the weight needs σ at every point. (Thinning the points
/// first, without lookups, down to the pointwise bound μ = σ(τ_max, s) and weighting the
/// survivors by 1 − σ/μ is unbiased too, and was tried: it saved lookups but its tighter
/// majorant made the estimates noisier — 2–8 % more pixel variance in the seed's medium — for
/// no measurable gain in time.)
///
/// Once the weight falls below [`RR_THRESHOLD`], Russian roulette ends the estimate with
/// probability [`RR_KILL`] and otherwise divides the weight by 1 − [`RR_KILL`] (pbrt-v4's
/// choice): still unbiased, and a shadow ray through a dense medium stops after a few mean
/// free paths instead of counting every tentative collision to the boundary.
#[inline]
pub fn ratio_track<L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
    law: L,
    field: &F,
    majorant: &M,
    span: &FlightSpan,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> f32 {
    stats.transmittance_calls += 1;
    let mut weight = 1.0f32;
    for_each_tentative_collision(law, field, majorant, span, sampler, stats, |c, probe, sampler, stats| {
        stats.null_collisions += 1;
        if c.certain {
            // σ = σ̄ exactly: the factor 1 − σ/σ̄ is 0, no lookup needed.
            weight = 0.0;
            return Control::Stop;
        }
        weight *= 1.0 - probe.sigma(&c, stats) / c.sigma_maj;
        if weight.abs() < RR_THRESHOLD {
            if sampler.next_f32() < RR_KILL {
                weight = 0.0;
            } else {
                weight /= 1.0 - RR_KILL;
            }
        }
        // A zero weight stays zero: stop early.
        if weight == 0.0 { Control::Stop } else { Control::Continue }
    });
    weight
}
