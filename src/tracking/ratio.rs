//! Ratio tracking: an unbiased transmittance estimate for shadow rays.

use crate::density::TauField;
use crate::free_path::ExtinctionLaw;
use crate::majorant::MajorantStructure;
use crate::sampler::Sampler;

use super::TrackStats;
use super::traverse::{Control, FlightSpan, for_each_tentative_collision, sample_exp1};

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
        stats.shadow_points += 1;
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

/// Residual ratio tracking (Novák et al. 2014): per segment the control σ_c(s) = σ(τ_min, s) —
/// every law is non-decreasing in τ, so σ_c ≤ σ wherever no lookup falls below the segment's
/// τ_min — is integrated in closed form, and only the residual σ − σ_c is ratio-tracked, with
/// the rate σ̄ − min σ_c over the segment (≥ σ − σ_c there):
///
/// T̂ = exp(−∫σ_c) · Π (1 − (σ(xᵢ, sᵢ) − σ_c(sᵢ)) / σ̄_r).
///
/// Unbiased for the same reason ratio tracking is (the control only moves a known part of the
/// optical depth out of the estimate). Where the medium varies little inside a cell, σ̄_r is
/// small: few tentative collisions, few lookups, and each factor close to 1, so less variance.
/// Segments without minima (τ_min = 0) are tracked exactly as [`ratio_track`] tracks them;
/// age-exact structures fall back to it entirely. Russian roulette as in [`ratio_track`].
#[inline]
pub fn residual_ratio_track<L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
    law: L,
    field: &F,
    majorant: &M,
    span: &FlightSpan,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> f32 {
    if M::AGE_EXACT {
        return ratio_track(law, field, majorant, span, sampler, stats);
    }
    stats.transmittance_calls += 1;
    let FlightSpan { ray, s_offset, .. } = *span;
    let mut control = 0.0f64;
    let mut weight = 1.0f32;
    let mut depth = sample_exp1(sampler);
    for seg in majorant.segments(&ray, span.t_min, span.t_max, law, s_offset) {
        stats.segments += 1;
        if seg.sigma_maj <= 0.0 {
            continue;
        }
        // The control's optical depth over the segment, and its least rate there (laws are
        // monotone in s, so at one end).
        let c_min = if seg.tau_min > 0.0 {
            let (s_near, s_far) = ((s_offset + seg.t_min).max(0.0), (s_offset + seg.t_max).max(0.0));
            control += law.optical_depth_between(f64::from(seg.tau_min), f64::from(s_near), f64::from(s_far));
            law.sigma(seg.tau_min, s_near).min(law.sigma(seg.tau_min, s_far))
        } else {
            0.0
        };
        let rate = seg.sigma_maj - c_min;
        if rate <= 0.0 {
            // σ = σ_c on the whole segment: nothing residual to track.
            continue;
        }
        let mut t = seg.t_min;
        loop {
            let seg_depth = (seg.t_max - t) * rate;
            if depth >= seg_depth {
                depth -= seg_depth;
                break;
            }
            t += depth / rate;
            stats.tentative_collisions += 1;
            stats.shadow_points += 1;
            stats.lookups += 1;
            let s = s_offset + t;
            let sigma = law.sigma(field.tau(ray.at(t)), s);
            if sigma > seg.sigma_maj {
                stats.majorant_violations += 1;
            }
            let control_here = if seg.tau_min > 0.0 { law.sigma(seg.tau_min, s) } else { 0.0 };
            weight *= 1.0 - (sigma - control_here) / rate;
            if weight.abs() < RR_THRESHOLD {
                if sampler.next_f32() < RR_KILL {
                    return 0.0;
                }
                weight /= 1.0 - RR_KILL;
            }
            depth = sample_exp1(sampler);
        }
    }
    weight * (-control).exp() as f32
}
