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
/// Two-stage ratio tracking thins a tentative collision only where the pointwise bound is
/// below this fraction of σ̄.
pub const TWO_STAGE_BELOW: f32 = 0.9;

/// Estimates the transmittance over the flight `span` (age `s_offset + t` at parameter t): T̂ = Π (1 − σ(xᵢ, sᵢ)/σ̄ᵢ) over the tentative collisions of the majorant
/// process. Unbiased for any majorant; if a bound ever fails the weight can turn negative,
/// which stays unbiased (it is counted as a violation all the same).
///
/// With `TWO_STAGE`, the majorant process is first thinned, without lookups, down to the
/// pointwise bound μ(t) = σ(τ_max, s(t)) wherever that is below [`TWO_STAGE_BELOW`]·σ̄: a point
/// survives with probability μ/σ̄, the survivors form a Poisson process of rate μ ≥ σ, and ratio
/// tracking over them (weight factor 1 − σ/μ) is unbiased by the same argument as over σ̄. Only
/// survivors are looked up. Where μ is close to σ̄ the thinning would cost a random number and
/// save little, so there the point is used as is; which rate applies is decided by (t, s)
/// alone, before any random number, so the rate is a fixed function of t as the argument needs.
///
/// Once the weight falls below [`RR_THRESHOLD`], Russian roulette ends the estimate with
/// probability [`RR_KILL`] and otherwise divides the weight by 1 − [`RR_KILL`] (pbrt-v4's
/// choice): still unbiased, and a shadow ray through a dense medium stops after a few mean
/// free paths instead of counting every tentative collision to the boundary.
#[inline]
pub fn ratio_track<const TWO_STAGE: bool, L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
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
        let mut rate = c.sigma_maj;
        if TWO_STAGE {
            let bound = probe.age_bound(&c);
            if bound < TWO_STAGE_BELOW * c.sigma_maj {
                if sampler.next_f32() * c.sigma_maj >= bound {
                    return Control::Continue;
                }
                rate = bound;
            }
        }
        weight *= 1.0 - probe.sigma(&c, rate, stats) / rate;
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
