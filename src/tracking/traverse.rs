//! The one traversal every tracker shares: sample the tentative collisions of the majorant
//! process along a ray, segment by segment, and hand each to a callback (pbrt-v4's
//! `SampleT_maj`, in Rust). Delta tracking accepts or rejects them; ratio tracking multiplies
//! its weight. The callback decides whether a tentative collision needs σ at all: it gets a
//! [`Probe`] that looks the density up on demand, so a tracker that can settle a collision from
//! a bound alone (two-stage delta tracking) skips the lookup. Counting lookups, tentative
//! collisions, segments and majorant violations lives here and in the probe, once.
//!
//! Two loops, chosen at compile time by [`MajorantStructure::AGE_EXACT`]: constant-rate
//! segments in f32 (every structure with a constant bound per segment), and age-exact
//! segments, whose rate σ̄(s) = σ(τ_max, s) · guard follows the law, sampled in f64 by
//! inverting the law's optical depth ([`ExtinctionLaw::sample_age`]).

use crate::density::TauField;
use crate::free_path::ExtinctionLaw;
use crate::free_path::law::ROUNDING_GUARD;
use crate::geometry::Ray;
use crate::majorant::{MajorantSegment, MajorantStructure, SegmentBound};
use crate::sampler::Sampler;

use super::TrackStats;

/// The interval of one flight: `[t_min, t_max]` of `ray` (already clipped to the medium's
/// box), during which the age is `s_offset + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightSpan {
    /// The ray in the medium's frame (t is the world distance; see [`Ray`]).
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
    /// The segment's majorant σ̄ ≥ σ at this point's age: the rate of the process that
    /// produced this point.
    pub sigma_maj: f32,
    /// The largest τ on the segment, for the pointwise bound [`Probe::age_bound`].
    pub tau_max: f32,
    /// σ̄ is σ itself here ([`SegmentBound::AgeLawExact`]): the collision is real with
    /// probability one, and trackers need neither a lookup nor a random number to know it.
    pub certain: bool,
}

/// Evaluates σ at tentative collisions of one flight, on demand.
pub struct Probe<'a, L, F, M> {
    pub(super) law: L,
    pub(super) field: &'a F,
    pub(super) majorant: &'a M,
    pub(super) ray: Ray,
}

impl<L: ExtinctionLaw, F: TauField, M: MajorantStructure> Probe<'_, L, F, M> {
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

    /// τ(x(t)) at `c`: one density lookup, for trackers that evaluate σ for several channels
    /// from it (violations are theirs to count).
    #[inline(always)]
    pub fn tau(&self, c: &TentativeCollision, stats: &mut TrackStats) -> f32 {
        stats.lookups += 1;
        self.field.tau(self.ray.at(c.t))
    }

    /// σ(τ̂, s) at `c` (rounding guard included), never above the segment's σ̄, where τ̂ is
    /// the structure's bound on τ at this very point ([`MajorantStructure::point_tau_max`]: the
    /// segment's τ_max, or a finer grid's cell): a bound on σ here that needs no lookup, since
    /// every law is non-decreasing in τ. It is much tighter than σ̄ where the age dependence is
    /// strong (σ ≈ τ² s just after a scattering under `gamma2`), which is where age-free
    /// majorants waste their lookups, and where the structure's point bound is finer than the
    /// segment it traverses.
    #[inline(always)]
    pub fn age_bound(&self, c: &TentativeCollision) -> f32 {
        let tau = self.majorant.point_tau_max(self.ray.at(c.t), c.tau_max);
        self.law.bound(tau, c.s, c.s).min(c.sigma_maj)
    }

    /// Hints the cache to fetch what [`sigma`](Self::sigma) at `c` will read
    /// ([`TauField::prefetch`]); no lookup, no count.
    #[inline(always)]
    pub fn prefetch(&self, c: &TentativeCollision) {
        self.field.prefetch(self.ray.at(c.t));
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
    C: FnMut(TentativeCollision, &Probe<'_, L, F, M>, &mut Sampler, &mut TrackStats) -> Control,
{
    if M::AGE_EXACT {
        return for_each_age_exact_collision(law, field, majorant, span, sampler, stats, on_collision);
    }
    let FlightSpan { ray, s_offset, .. } = *span;
    let probe = Probe { law, field, majorant, ray };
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
            let event = TentativeCollision {
                t,
                s: s_offset + t,
                sigma_maj: seg.sigma_maj,
                tau_max: seg.tau_max,
                certain: false,
            };
            if on_collision(event, &probe, sampler, stats) == Control::Stop {
                return true;
            }
            depth = sample_exp1(sampler);
        }
    }
    false
}

/// [`for_each_tentative_collision`] through a structure whose segments may be age-exact.
///
/// On a segment where σ̄(s) = G σ(τ_max, s) (G the rounding guard, 1 on
/// [`SegmentBound::AgeLawExact`]), the majorant optical depth between ages s₁ ≤ s₂ is
/// G (Λ(τ_max, s₂) − Λ(τ_max, s₁)), in closed form. One standard exponential variate is spent
/// across segments as in the constant-rate loop: if it exceeds the depth left in the segment it
/// is reduced by that depth and carried on (the process is memoryless at segment boundaries);
/// otherwise the tentative collision is at the age s* with G (Λ(s*) − Λ(s)) = depth, found by
/// [`ExtinctionLaw::sample_age`] — so the points are exactly the arrivals of the inhomogeneous
/// process σ̄, which any thinning tracker may use (see [`delta_track`](super::delta_track)).
///
/// The age runs in f64 inside the loop, from s_offset + t_min of each segment, and s* is clamped
/// into the segment's age range before it becomes an f32 ray parameter. The collision reports
/// σ̄ at its own f32 age, the value the acceptance test divides by.
#[inline(always)]
fn for_each_age_exact_collision<L, F, M, C>(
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
    C: FnMut(TentativeCollision, &Probe<'_, L, F, M>, &mut Sampler, &mut TrackStats) -> Control,
{
    let FlightSpan { ray, s_offset, .. } = *span;
    let probe = Probe { law, field, majorant, ray };
    let offset = s_offset as f64;
    let mut depth = sample_exp1(sampler) as f64;
    for seg in majorant.segments(&ray, span.t_min, span.t_max, law, s_offset) {
        stats.segments += 1;
        if seg.sigma_maj <= 0.0 {
            continue;
        }
        // Ages are never negative; s_offset + t_min may round just below 0 at a medium entry.
        let mut s = (offset + seg.t_min as f64).max(0.0);
        let s_end = (offset + seg.t_max as f64).max(s);
        loop {
            let seg_depth = segment_depth(&law, &seg, s, s_end);
            if depth >= seg_depth {
                depth -= seg_depth;
                break;
            }
            s = sample_in_segment(&law, &seg, s, depth).min(s_end);
            let t = ((s - offset) as f32).clamp(seg.t_min, seg.t_max);
            stats.tentative_collisions += 1;
            let s32 = s_offset + t;
            let event = TentativeCollision {
                t,
                s: s32,
                // σ̄ = 0 only where σ = 0 too (gamma2 at age 0); the floor keeps σ/σ̄ finite.
                sigma_maj: seg.sigma_maj_at(&law, s32).max(f32::MIN_POSITIVE),
                tau_max: seg.tau_max,
                certain: seg.bound == SegmentBound::AgeLawExact,
            };
            if on_collision(event, &probe, sampler, stats) == Control::Stop {
                return true;
            }
            depth = sample_exp1(sampler) as f64;
        }
    }
    false
}

/// The majorant optical depth of `seg` between ages `s_a` ≤ `s_b` (f64).
#[inline(always)]
pub(super) fn segment_depth<L: ExtinctionLaw>(law: &L, seg: &MajorantSegment, s_a: f64, s_b: f64) -> f64 {
    match seg.bound {
        SegmentBound::Constant => seg.sigma_maj as f64 * (s_b - s_a),
        SegmentBound::AgeLaw => {
            ROUNDING_GUARD as f64 * law.optical_depth_between(seg.tau_max as f64, s_a, s_b)
        }
        SegmentBound::AgeLawExact => law.optical_depth_between(seg.tau_max as f64, s_a, s_b),
    }
}

/// The age at which the majorant optical depth of `seg` since `s_a` reaches `depth`: the
/// inverse of [`segment_depth`] in its second age.
#[inline(always)]
pub(super) fn sample_in_segment<L: ExtinctionLaw>(
    law: &L,
    seg: &MajorantSegment,
    s_a: f64,
    depth: f64,
) -> f64 {
    match seg.bound {
        SegmentBound::Constant => s_a + depth / seg.sigma_maj as f64,
        SegmentBound::AgeLaw => law.sample_age(seg.tau_max as f64, s_a, depth / ROUNDING_GUARD as f64),
        SegmentBound::AgeLawExact => law.sample_age(seg.tau_max as f64, s_a, depth),
    }
}

/// A standard exponential variate, −ln(1 − u); 1 − u ∈ (0, 1] keeps it finite.
#[inline(always)]
pub fn sample_exp1(sampler: &mut Sampler) -> f32 {
    -(1.0 - sampler.next_f32()).ln()
}
