//! Ratio tracking: an unbiased transmittance estimate for shadow rays.

use crate::density::TauField;
use crate::free_path::ExtinctionLaw;
use crate::geometry::Ray;
use crate::majorant::MajorantStructure;
use crate::sampler::Sampler;

use super::TrackStats;
use super::delta::sample_exp1;

/// Estimates the transmittance over `[t_min, t_max]` for a flight whose age at t is
/// `s_offset + t`: T̂ = Π (1 − σ(xᵢ, sᵢ)/σ̄ᵢ) over the tentative collisions of the majorant
/// process. Unbiased for any majorant; if a bound ever fails the weight can turn negative,
/// which stays unbiased (it is counted as a violation all the same).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn ratio_track<L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
    law: L,
    field: &F,
    majorant: &M,
    ray: &Ray,
    t_min: f32,
    t_max: f32,
    s_offset: f32,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> f32 {
    stats.transmittance_calls += 1;
    let mut weight = 1.0f32;
    // As in delta tracking: one exponential spent across segments.
    let mut depth = sample_exp1(sampler);
    for seg in majorant.segments(ray, t_min, t_max, law, s_offset) {
        stats.segments += 1;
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
            stats.null_collisions += 1;
            stats.lookups += 1;
            let sigma = law.sigma(field.tau(ray.at(t)), s_offset + t);
            if sigma > seg.sigma_maj {
                stats.majorant_violations += 1;
            }
            weight *= 1.0 - sigma / seg.sigma_maj;
            depth = sample_exp1(sampler);
        }
        if weight == 0.0 {
            break;
        }
    }
    weight
}
