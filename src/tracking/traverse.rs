//! The one traversal every tracker shares: sample the tentative collisions of the majorant
//! process along a ray, segment by segment, and hand each to a callback (pbrt-v4's
//! `SampleT_maj`, in Rust). Delta tracking accepts or rejects them; ratio tracking multiplies
//! its weight. The callback decides whether a tentative collision needs σ at all: it gets a
//! [`Probe`] that looks the density up on demand, so a tracker that can settle a collision from
//! a bound alone (two-stage delta tracking) skips the lookup. Counting lookups, tentative
//! collisions, segments and majorant violations lives here and in the probe, once.

use crate::density::TauField;
use crate::free_path::ExtinctionLaw;
use crate::geometry::Ray;
use crate::majorant::MajorantStructure;
use crate::sampler::Sampler;

use super::TrackStats;

/// The interval of one flight: `[t_min, t_max]` of `ray` (already clipped to the medium's
/// box), during which the age is `s_offset + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightSpan {
    /// The ray (unit direction: t is a distance).
    pub ray: Ray,
    /// Start of the interval.
    pub t_min: f32,
    /// End of the interval.
    pub t_max: f32,
    /// Age at t = 0, so the age at t is `s_offset + t`.
    pub s_offset: f32,
}

/// One tentative collision of the majorant process.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TentativeCollision {
    /// Ray parameter.
    pub t: f32,
    /// Age s = s_offset + t.
    pub s: f32,
    /// The segment's majorant σ̄ ≥ σ: the rate of the process that produced this point.
    pub sigma_maj: f32,
    /// The largest τ on the segment, for the pointwise bound [`Probe::age_bound`].
    pub tau_max: f32,
}

/// Evaluates σ at tentative collisions of one flight, on demand.
pub struct Probe<'a, L, F> {
    law: L,
    field: &'a F,
    ray: Ray,
}

impl<L: ExtinctionLaw, F: TauField> Probe<'_, L, F> {
    /// σ(τ(x(t)), s) at `c`: one density lookup; σ above the segment's σ̄ is counted as a
    /// violation.
    #[inline(always)]
    pub fn sigma(&self, c: &TentativeCollision, stats: &mut TrackStats) -> f32 {
        stats.lookups += 1;
        let sigma = self.law.sigma(self.field.tau(self.ray.at(c.t)), c.s);
        if sigma > c.sigma_maj {
            stats.majorant_violations += 1;
        }
        sigma
    }

    /// σ(τ_max, s) at `c` (rounding guard included), never above the segment's σ̄: a bound on
    /// σ at this very point that needs no lookup, since every law is non-decreasing in τ. It is
    /// much tighter than σ̄ where the age dependence is strong (σ ≈ τ² s just after a
    /// scattering under `gamma2`), which is where age-free majorants waste their lookups.
    #[inline(always)]
    pub fn age_bound(&self, c: &TentativeCollision) -> f32 {
        self.law.bound(c.tau_max, c.s, c.s).min(c.sigma_maj)
    }
}

/// Whether the traversal goes on after a tentative collision.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Sample the next one.
    Continue,
    /// Stop here.
    Stop,
}

/// Samples the tentative collisions of the flight `span`, calling `on_collision` for each until it says [`Control::Stop`] (then this
/// returns true) or the interval ends (false).
///
/// The majorant optical depth to the next tentative collision is sampled once and spent
/// across segments — the majorant process is memoryless — so crossing an empty or thin cell
/// costs no logarithm; empty segments are skipped, and their length still ages the flight
/// since s comes from t.
#[inline(always)]
pub fn for_each_tentative_collision<L, F, M, C>(
    law: L,
    field: &F,
    majorant: &M,
    span: &FlightSpan,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
    mut on_collision: C,
) -> bool
where
    L: ExtinctionLaw,
    F: TauField,
    M: MajorantStructure,
    C: FnMut(TentativeCollision, &Probe<'_, L, F>, &mut Sampler, &mut TrackStats) -> Control,
{
    let FlightSpan { ray, s_offset, .. } = *span;
    let probe = Probe { law, field, ray };
    let mut depth = sample_exp1(sampler);
    for seg in majorant.segments(&ray, span.t_min, span.t_max, law, s_offset) {
        stats.segments += 1;
        if seg.sigma_maj <= 0.0 {
            continue;
        }
        let mut t = seg.t_min;
        loop {
            // Compare optical depths rather than distances, so a segment crossed without a
            // tentative collision (the common case in a fine grid) costs no division.
            let seg_depth = (seg.t_max - t) * seg.sigma_maj;
            if depth >= seg_depth {
                depth -= seg_depth;
                break;
            }
            t += depth / seg.sigma_maj;
            stats.tentative_collisions += 1;
            let event =
                TentativeCollision { t, s: s_offset + t, sigma_maj: seg.sigma_maj, tau_max: seg.tau_max };
            if on_collision(event, &probe, sampler, stats) == Control::Stop {
                return true;
            }
            depth = sample_exp1(sampler);
        }
    }
    false
}

/// A standard exponential variate, −ln(1 − u); 1 − u ∈ (0, 1] keeps it finite.
#[inline(always)]
pub fn sample_exp1(sampler: &mut Sampler) -> f32 {
    -(1.0 - sampler.next_f32()).ln()
}
