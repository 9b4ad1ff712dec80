//! Delta (Woodcock) tracking: exact sampling of the next real collision.

use crate::density::TauField;
use crate::free_path::ExtinctionLaw;
use crate::geometry::Ray;
use crate::majorant::MajorantStructure;
use crate::sampler::Sampler;

use super::TrackStats;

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

/// Samples the first real collision on `[t_min, t_max]` of `ray` for a flight whose age at
/// parameter t is `s_offset + t`.
///
/// Conditional on the ray and the offset, the hazard h(t) = σ(τ(x(t)), s_offset + t) is a fixed
/// function of t, so the first collision is the first arrival of an inhomogeneous Poisson
/// process and thinning a majorant process σ̄(t) ≥ h(t) is exact, whatever σ̄ looks like as
/// long as it is fixed before sampling (it may depend on the offset and the cell layout).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn delta_track<L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
    law: L,
    field: &F,
    majorant: &M,
    ray: &Ray,
    t_min: f32,
    t_max: f32,
    s_offset: f32,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> FlightEvent {
    stats.flights += 1;
    // Majorant optical depth left before the next tentative collision. Sampled once and spent
    // across segments (the majorant process is memoryless), so crossing an empty or thin cell
    // costs no logarithm.
    let mut depth = sample_exp1(sampler);
    for seg in majorant.segments(ray, t_min, t_max, law, s_offset) {
        stats.segments += 1;
        // Empty segments are skipped; their length still ages the flight (s comes from t).
        if seg.sigma_maj <= 0.0 {
            continue;
        }
        let mut t = seg.t_min;
        loop {
            let dt = depth / seg.sigma_maj;
            if t + dt >= seg.t_max {
                depth -= (seg.t_max - t) * seg.sigma_maj;
                break;
            }
            t += dt;
            stats.tentative_collisions += 1;
            stats.lookups += 1;
            let s = s_offset + t;
            let sigma = law.sigma(field.tau(ray.at(t)), s);
            if sigma > seg.sigma_maj {
                stats.majorant_violations += 1;
            }
            // Accept as real with probability σ/σ̄.
            if sampler.next_f32() * seg.sigma_maj < sigma {
                stats.real_collisions += 1;
                return FlightEvent::Collision { t, s };
            }
            stats.null_collisions += 1;
            depth = sample_exp1(sampler);
        }
    }
    FlightEvent::Escaped
}

/// A standard exponential variate, −ln(1 − u); 1 − u ∈ (0, 1] keeps it finite.
#[inline(always)]
pub fn sample_exp1(sampler: &mut Sampler) -> f32 {
    -(1.0 - sampler.next_f32()).ln()
}
