//! Chromatic extinction: one flight, three channels, by spectral MIS over a hero channel.
//!
//! **The medium.** A chromatic medium's channels share one density field and one age, since a
//! flight is one particle history: channel k has τ_k(x) = r_k τ(x), 0 ≤ r_k ≤ 1, where the
//! field carries the largest channel's scale and r the channels' scales over it, and
//! σ_k(x, s) = σ(r_k τ(x), s) under the medium's law (its first-flight law on a first flight,
//! so under `reciprocal` each channel has its own T_u). Every law is non-decreasing in τ, so
//! whatever structure the field has — age-free, age-exact, the camera's frustum — it bounds
//! every channel at the same s: the largest channel's bound is the one that is built, and the
//! age-exact structures invert the largest channel's optical depth. Nothing about a structure
//! depends on which channel is the hero, and `auto` prices the largest channel's medium.
//!
//! **Free flights.** The tentative collisions of that common majorant are sampled once. A hero
//! channel h, drawn uniformly once per path, decides which of them are real: with probability
//! σ_h/σ̄. The channels' path densities differ only in those decisions: p_k ∝ σ_k at a real
//! collision, σ̄ − σ_k at a null one (σ̂ − σ_k at the second stage of two-stage thinning against
//! a point bound σ̂; its first stage rejects with the same probability for every channel). In
//! the null-scattering path integral (Miller et al. 2019) channel c's contribution has exactly
//! those factors too, f_c = p_c up to what all channels share (the majorant's transmittance and
//! rate), so the one-sample MIS estimator over the hero with the balance heuristic weighs
//! channel c by f_c / ((1/3) Σ_k p_k) ≤ 3, however far the channels differ: the weights that
//! blow up when a hero's own density divides a channel ten times denser (pbrt-v4's warning about
//! hero sampling without MIS) cannot arise. Flights return the product P_k of their events'
//! densities (rescaled as it goes, only ratios matter); [`HeroPath`] turns it into the
//! throughput's factor.
//!
//! **Shadow rays** need no hero: ratio tracking against the common majorant is unbiased for
//! each channel on its own, with the same tentative collisions, so all three weights are
//! tracked at once ([`ratio_track_rgb`], [`residual_ratio_track_rgb`]).

use crate::color::Rgb;
use crate::density::TauField;
use crate::free_path::ExtinctionLaw;
use crate::majorant::MajorantStructure;
use crate::sampler::Sampler;

use super::ratio::{RR_THRESHOLD, roulette_on_depth};
use super::traverse::{
    Control, FlightSpan, Probe, TentativeCollision, for_each_tentative_collision, sample_exp1,
};
use super::{FlightEvent, TrackStats};

/// A path's hero channel and the ratios of its channels' path densities so far, normalised to
/// mean 1 (so the throughput already carries the MIS weight and nothing overflows however many
/// collisions a path has).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeroPath {
    /// The channel whose σ decides real collisions: 0, 1 or 2.
    pub hero: usize,
    /// p_k / mean_j p_j over the path so far, per channel k.
    ratios: Rgb,
}

impl HeroPath {
    /// The hero for a path, from one uniform number `u` in [0, 1).
    pub fn new(u: f32) -> Self {
        Self { hero: ((u * 3.0) as usize).min(2), ratios: Rgb::ONE }
    }

    /// Takes in a flight's channel densities `pdfs` (see [`delta_track_hero`]) and multiplies
    /// `beta` by what they make of channel c's weight: p_c / mean_k(ratio_k p_k). Over a whole
    /// path the factors multiply to Π p_c / mean_k Π p_k, the balance heuristic's f_c over the
    /// mean density (f_c = p_c), whatever the per-event rescaling of `pdfs` was.
    #[inline]
    pub fn apply(&mut self, pdfs: Rgb, beta: &mut Rgb) {
        if pdfs == Rgb::ONE {
            return;
        }
        let weighted = self.ratios * pdfs;
        let mean = (weighted.x + weighted.y + weighted.z) / 3.0;
        if !(mean > 0.0 && mean.is_finite()) {
            *beta = Rgb::ZERO;
            return;
        }
        *beta *= pdfs / mean;
        self.ratios = weighted / mean;
    }
}

/// σ of every channel at τ of the largest one: σ(r_k τ, s).
#[inline(always)]
fn channel_sigmas<L: ExtinctionLaw>(law: &L, ratios: Rgb, tau: f32, s: f32) -> Rgb {
    Rgb::new(law.sigma(ratios.x * tau, s), law.sigma(ratios.y * tau, s), law.sigma(ratios.z * tau, s))
}

/// [`channel_sigmas`], counting a majorant violation if the densest channel's σ exceeds
/// `sigma_maj` (the bound every channel shares).
#[inline(always)]
fn checked_sigmas<L: ExtinctionLaw>(
    law: &L,
    ratios: Rgb,
    tau: f32,
    s: f32,
    sigma_maj: f32,
    stats: &mut TrackStats,
) -> Rgb {
    let sigmas = channel_sigmas(law, ratios, tau, s);
    if sigmas.max_element() > sigma_maj {
        stats.majorant_violations += 1;
    }
    sigmas
}

/// Every channel's σ at the tentative collision `c`: τ from one lookup, or none where the
/// segment's τ is one constant (`c.certain`, τ = τ_max), checked against σ̄.
#[inline(always)]
fn sigmas_at<L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
    law: &L,
    ratios: Rgb,
    probe: &Probe<'_, L, F, M>,
    c: &TentativeCollision,
    stats: &mut TrackStats,
) -> Rgb {
    let tau = if c.certain { c.tau_max } else { probe.tau(c, stats) };
    checked_sigmas(law, ratios, tau, c.s, c.sigma_maj, stats)
}

/// Multiplies `pdfs` by one event's channel densities, rescaled so the largest is 1 (only the
/// ratios between channels matter; the largest channel cannot underflow).
#[inline(always)]
fn take_event(pdfs: &mut Rgb, event: Rgb) {
    let p = *pdfs * event.max(Rgb::ZERO);
    let max = p.max_element();
    *pdfs = if max > 0.0 { p / max } else { p };
}

/// Samples the first real collision of the flight `span` through a chromatic medium whose
/// channels are `ratios` times the field's τ, the channel `hero` deciding (see the module doc),
/// and multiplies `pdfs` by the channels' densities of the events it sampled. The same
/// tentative collisions as [`delta_track`](super::delta_track); `TWO_STAGE` as there.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn delta_track_hero<const TWO_STAGE: bool, L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
    law: L,
    field: &F,
    majorant: &M,
    span: &FlightSpan,
    ratios: Rgb,
    hero: usize,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
    pdfs: &mut Rgb,
) -> FlightEvent {
    stats.flights += 1;
    let mut event = FlightEvent::Escaped;
    let hero_is_largest = ratios[hero] == 1.0;
    for_each_tentative_collision(law, field, majorant, span, sampler, stats, |c, probe, sampler, stats| {
        let real = |c: &TentativeCollision, pdfs: &mut Rgb, sigmas: Rgb, stats: &mut TrackStats| {
            stats.real_collisions += 1;
            take_event(pdfs, sigmas);
            FlightEvent::Collision { t: c.t, s: c.s }
        };
        if c.certain && hero_is_largest {
            // σ_h = σ̄ exactly (one constant τ on the segment): real without a random number.
            event = real(&c, pdfs, channel_sigmas(&law, ratios, c.tau_max, c.s), stats);
            return Control::Stop;
        }
        let threshold = sampler.next_f32() * c.sigma_maj;
        let mut bound = c.sigma_maj;
        if TWO_STAGE && !c.certain {
            bound = probe.age_bound(&c);
            if threshold >= bound {
                // The first stage's rejection: the same probability for every channel.
                stats.null_collisions += 1;
                return Control::Continue;
            }
        }
        let sigmas = sigmas_at(&law, ratios, probe, &c, stats);
        if threshold < sigmas[hero] {
            event = real(&c, pdfs, sigmas, stats);
            Control::Stop
        } else {
            stats.null_collisions += 1;
            take_event(pdfs, Rgb::splat(bound) - sigmas);
            Control::Continue
        }
    });
    event
}

/// Ratio tracking of all three channels of a chromatic medium at once (see
/// [`ratio_track`](super::ratio_track)): T̂_k = Π (1 − σ_k/σ̄) over the common tentative
/// collisions. Russian roulette plays on the largest weight.
#[inline]
pub fn ratio_track_rgb<L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
    law: L,
    field: &F,
    majorant: &M,
    span: &FlightSpan,
    ratios: Rgb,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> Rgb {
    stats.transmittance_calls += 1;
    let mut weight = Rgb::ONE;
    for_each_tentative_collision(law, field, majorant, span, sampler, stats, |c, probe, sampler, stats| {
        stats.shadow_points += 1;
        let sigmas = sigmas_at(&law, ratios, probe, &c, stats);
        weight *= Rgb::ONE - sigmas / c.sigma_maj;
        if roulette_rgb(&mut weight, sampler) {
            weight = Rgb::ZERO;
        }
        if weight == Rgb::ZERO { Control::Stop } else { Control::Continue }
    });
    weight
}

/// Residual ratio tracking of all three channels (see
/// [`residual_ratio_track`](super::ratio::residual_ratio_track)). Each channel has its own
/// control σ_c,k = inf σ(r_k τ_min, s) over the segment, integrated exactly; the residual
/// process they share runs at σ̄ − min_k σ_c,k, which bounds every channel's residual
/// σ_k − σ_c,k (σ_k ≤ σ̄ and σ_c,k ≥ the smallest control). Russian roulette plays on a bound of the largest
/// estimate, max_k |w_k| · exp(−min_k D_k), kept as a depth as there: it plays no more often than
/// a roulette on the estimate itself would, and any rule fixed before its draw is unbiased.
#[inline]
pub fn residual_ratio_track_rgb<L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
    law: L,
    field: &F,
    majorant: &M,
    span: &FlightSpan,
    ratios: Rgb,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> Rgb {
    if M::AGE_EXACT {
        return ratio_track_rgb(law, field, majorant, span, ratios, sampler, stats);
    }
    stats.transmittance_calls += 1;
    let FlightSpan { ray, s_offset, .. } = *span;
    let mut control = Rgb::ZERO;
    let mut weight = Rgb::ONE;
    let mut roulette_depth = (1.0 / RR_THRESHOLD).ln();
    let mut depth = sample_exp1(sampler);
    for seg in majorant.segments(&ray, span.t_min, span.t_max, law, s_offset) {
        stats.segments += 1;
        if seg.sigma_maj <= 0.0 {
            continue;
        }
        let c = if seg.tau_min > 0.0 {
            let (s_near, s_far) = ((s_offset + seg.t_min).max(0.0), (s_offset + seg.t_max).max(0.0));
            Rgb::new(
                law.lower(ratios.x * seg.tau_min, s_near, s_far),
                law.lower(ratios.y * seg.tau_min, s_near, s_far),
                law.lower(ratios.z * seg.tau_min, s_near, s_far),
            )
        } else {
            Rgb::ZERO
        };
        control += c * (seg.t_max - seg.t_min);
        if roulette_on_depth_rgb(&mut weight, &mut roulette_depth, control.min_element(), sampler) {
            return Rgb::ZERO;
        }
        let rate = seg.sigma_maj - c.min_element();
        if rate <= 0.0 {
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
            let sigmas =
                checked_sigmas(&law, ratios, field.tau(ray.at(t)), s_offset + t, seg.sigma_maj, stats);
            weight *= Rgb::ONE - (sigmas - c) / rate;
            let largest = weight.abs().max_element();
            if largest == 0.0 {
                return Rgb::ZERO;
            }
            roulette_depth = (largest / RR_THRESHOLD).ln();
            if roulette_on_depth_rgb(&mut weight, &mut roulette_depth, control.min_element(), sampler) {
                return Rgb::ZERO;
            }
            depth = sample_exp1(sampler);
        }
    }
    weight * Rgb::new((-control.x).exp(), (-control.y).exp(), (-control.z).exp())
}

/// [`roulette_on_depth`] on the largest of three weights (the depth is that of the largest).
#[inline(always)]
fn roulette_on_depth_rgb(
    weight: &mut Rgb,
    roulette_depth: &mut f32,
    control: f32,
    sampler: &mut Sampler,
) -> bool {
    let largest = weight.abs().max_element();
    let mut scalar = largest;
    if roulette_on_depth(&mut scalar, roulette_depth, control, sampler) {
        return true;
    }
    if scalar != largest {
        *weight *= scalar / largest;
    }
    false
}

/// [`roulette`](super::ratio) on the largest of three weights: all three are divided by the
/// survival probability together.
#[inline(always)]
fn roulette_rgb(weight: &mut Rgb, sampler: &mut Sampler) -> bool {
    let largest = weight.abs().max_element();
    let mut scalar = largest;
    if super::ratio::roulette(&mut scalar, 1.0, sampler) {
        return true;
    }
    if scalar != largest {
        *weight *= scalar / largest;
    }
    false
}
