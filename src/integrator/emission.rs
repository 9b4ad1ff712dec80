//! Picking up a glowing medium's light: the track-length estimator along each flight (see
//! [`crate::light::emission`] for the two sources and their units).
//!
//! A flight that starts at t_a and ends at t_b (its collision, or the surface or box it reached)
//! adds ∫_{t_a}^{t_b} j dt, times the path's throughput. Delta tracking reaches each t with
//! probability T(t), the flight's own survival, so the expectation is ∫ T j dt — the emitted
//! radiance reaching the flight's start — exactly, for any majorant and any law: under
//! `particles` the integrand carries the flight's own σ(x, s) (its first-flight law on a first
//! flight), whose product with T is the density of ending at a particle. The integral is
//! estimated by stratified samples, one per feature length of the emission (and of the density,
//! for `particles`) with one random offset shared by all strata: unbiased, and exact for a
//! constant `independent` emission.

use crate::color::Rgb;
use crate::geometry::Ray;
use crate::light::{EmissionSource, MediumEmission};
use crate::sampler::Sampler;
use crate::scene::SceneMedium;
use crate::tracking::FlightStart;

/// The most samples one flight spends on its emission integral (more strata would only cost).
pub const MAX_SAMPLES: usize = 64;

/// ∫ j dt along `ray` over `[t_a, t_b]` in medium `m`, whose emission is `e`, for a flight that
/// started as `start` (see the module doc).
#[allow(clippy::too_many_arguments)]
pub fn emitted_along(
    m: &SceneMedium,
    e: &MediumEmission,
    ray: &Ray,
    t_a: f32,
    t_b: f32,
    start: FlightStart,
    sampler: &mut Sampler,
) -> Rgb {
    let flights = &m.tracked.flights;
    let local = match flights.frame() {
        None => *ray,
        Some(f) => f.ray_to_local(ray),
    };
    let bounds = flights.field().bounds();
    let Some((t0, t1)) = bounds.intersect(&local, t_a, t_b) else { return Rgb::ZERO };
    let len = t1 - t0;
    if !(len > 0.0 && len.is_finite()) {
        return Rgb::ZERO;
    }
    let mut feature = e.feature_length(bounds);
    if e.source == EmissionSource::Particles {
        let res = flights.field().voxel_res();
        let edge = bounds.max - bounds.min;
        feature = feature.min(edge.x / res[0] as f32).min(edge.y / res[1] as f32).min(edge.z / res[2] as f32);
    }
    let n = ((len / feature).ceil() as usize).clamp(1, MAX_SAMPLES);
    let dt = len / n as f32;
    let offset = sampler.next_f32();
    let (law, s_offset) = flights.flight_law(start, t0);
    let mut sum = Rgb::ZERO;
    for i in 0..n {
        let t = t0 + (i as f32 + offset) * dt;
        let le = e.radiance_at(ray.at(t));
        sum += match e.source {
            EmissionSource::Independent => le,
            EmissionSource::Particles => le * law.sigma(flights.field().tau(local.at(t)), s_offset + t),
        };
    }
    let sum = sum * dt;
    match e.source {
        EmissionSource::Independent => sum,
        EmissionSource::Particles => sum * (Rgb::ONE - m.albedo),
    }
}
