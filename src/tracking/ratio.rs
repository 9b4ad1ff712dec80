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
        if roulette(&mut weight, 1.0, sampler) {
            weight = 0.0;
        }
        // A zero weight stays zero: stop early.
        if weight == 0.0 { Control::Stop } else { Control::Continue }
    });
    weight
}

/// Residual ratio tracking (Novák et al. 2014): per segment a constant control rate
/// σ_c = min over the segment's ages of σ(τ_min, s) ([`ExtinctionLaw::lower`]) — every law is
/// non-decreasing in τ and monotone in s, so σ_c ≤ σ on the whole segment wherever no lookup
/// falls below its τ_min —
/// whose optical depth σ_c·Δt is known exactly, and only the residual σ − σ_c ≥ 0 is
/// ratio-tracked, with the rate σ̄_r = σ̄ − σ_c ≥ σ − σ_c:
///
/// T̂ = exp(−Σ σ_c Δt) · Π (1 − (σ(xᵢ, sᵢ) − σ_c) / σ̄_r).
///
/// Unbiased for the same reason ratio tracking is (the control only moves a known part of the
/// optical depth out of the estimate), and every factor lies in [0, 1]. Where the medium varies
/// little inside a cell, σ̄_r is small: few tentative collisions, few lookups, and each factor
/// close to 1, so less variance. The control is constant per segment rather than σ(τ_min, s)
/// itself: its integral is then a product, not the law's optical depth (a logarithm in f64 per
/// cell), and a cell is crossed for the price of a grid step — a shadow ray starts at age 0,
/// so under `gamma2` the first cell's control is 0 and the residual carries it. Segments
/// without minima (τ_min = 0) are tracked exactly as [`ratio_track`] tracks them; age-exact
/// structures fall back to it entirely.
///
/// A structure's point bound ([`MajorantStructure::point_tau_max`]) is not used here: thinning
/// the points to it first (one uniform number deciding whether σ is looked up, the weight
/// rescaled so the expected factor is unchanged) is unbiased and was tried, and it saved half
/// the shadow rays' lookups at E = 10, but the tighter majorant raised the per-sample variance
/// on the Mitsuba 3 cross-check scene from 0.957× Mitsuba's to 1.051× (E = 2, K = 10).
///
/// Russian roulette as in [`ratio_track`], but on the whole estimate so far — the weight times
/// the control's transmittance up to the end of the current segment — not on the residual
/// weight alone: in a dense, smooth medium the control carries nearly all of the optical depth
/// and the residual weight stays near 1, so a roulette that ignored the control would walk
/// every shadow ray through every cell to the box's exit long after its estimate had become
/// negligible. The test |w|·exp(−D) < threshold is kept as D > ln(|w| / threshold), so a
/// segment costs a comparison and the logarithm is taken only when a lookup changes w.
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
    // The control's optical depth so far.
    let mut control = 0.0f32;
    let mut weight = 1.0f32;
    // The roulette fires once control > roulette_depth = ln(|weight| / RR_THRESHOLD).
    let mut roulette_depth = (1.0 / RR_THRESHOLD).ln();
    let mut depth = sample_exp1(sampler);
    for seg in majorant.segments(&ray, span.t_min, span.t_max, law, s_offset) {
        stats.segments += 1;
        if seg.sigma_maj <= 0.0 {
            continue;
        }
        let c = if seg.tau_min > 0.0 {
            let (s_near, s_far) = ((s_offset + seg.t_min).max(0.0), (s_offset + seg.t_max).max(0.0));
            law.lower(seg.tau_min, s_near, s_far)
        } else {
            0.0
        };
        // Roulette on the estimate up to this segment's end (the control is known that far).
        control += c * (seg.t_max - seg.t_min);
        if roulette_on_depth(&mut weight, &mut roulette_depth, control, sampler) {
            return 0.0;
        }
        let rate = seg.sigma_maj - c;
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
            let sigma = law.sigma(field.tau(ray.at(t)), s_offset + t);
            if sigma > seg.sigma_maj {
                stats.majorant_violations += 1;
            }
            weight *= 1.0 - (sigma - c) / rate;
            if weight == 0.0 {
                return 0.0;
            }
            roulette_depth = (weight.abs() / RR_THRESHOLD).ln();
            if roulette_on_depth(&mut weight, &mut roulette_depth, control, sampler) {
                return 0.0;
            }
            depth = sample_exp1(sampler);
        }
    }
    weight * (-control).exp()
}

/// Russian roulette on an estimate `weight × scale` (scale ≥ 0, a known factor of the estimate):
/// below [`RR_THRESHOLD`] it ends the estimate with probability [`RR_KILL`] (returns true) and
/// otherwise divides `weight` by the survival probability, which keeps the estimate unbiased.
#[inline(always)]
pub(super) fn roulette(weight: &mut f32, scale: f32, sampler: &mut Sampler) -> bool {
    if (*weight * scale).abs() >= RR_THRESHOLD {
        return false;
    }
    if sampler.next_f32() < RR_KILL {
        return true;
    }
    *weight /= 1.0 - RR_KILL;
    false
}

/// [`roulette`] for an estimate `weight × exp(−control)` kept as `roulette_depth` =
/// ln(|weight| / [`RR_THRESHOLD`]): while the control's optical depth exceeds it, the estimate
/// is below the threshold and plays; each survival multiplies the weight by 1/(1 − [`RR_KILL`])
/// and raises the depth it may reach by the logarithm of that. True when the estimate ends.
#[inline(always)]
pub(super) fn roulette_on_depth(
    weight: &mut f32,
    roulette_depth: &mut f32,
    control: f32,
    sampler: &mut Sampler,
) -> bool {
    while control > *roulette_depth {
        if sampler.next_f32() < RR_KILL {
            return true;
        }
        *weight /= 1.0 - RR_KILL;
        *roulette_depth += (1.0 / (1.0 - RR_KILL)).ln();
    }
    false
}
