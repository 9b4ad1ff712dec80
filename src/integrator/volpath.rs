//! Unidirectional volumetric path tracing for non-exponential media, lit by the environment.
//!
//! Free flights are delta-tracked through the medium's majorant structure (first flight under
//! its convention, later flights aged from the last real scattering). At each real collision:
//! next-event estimation to the environment — a direction sampled from the light, weighted by
//! the phase function and a ratio-tracked transmittance that starts at age 0 — combined by MIS
//! (power heuristic) with the phase-sampled continuation, whose escape picks up the
//! environment. Both strategies estimate the transmittance unbiasedly, so MIS weights need only
//! the directional densities.

use crate::color::Rgb;
use crate::geometry::Ray;
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::tracking::{FlightEvent, FlightStart, TrackStats};

use super::{PathOptions, power_heuristic};

/// Bounces before Russian roulette may end a path.
const RR_START_DEPTH: u32 = 3;

/// Radiance arriving at the camera along `ray`.
pub fn radiance(
    scene: &Scene,
    ray: Ray,
    opts: &PathOptions,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> Rgb {
    let medium = &scene.medium;
    let mut l = Rgb::ZERO;
    let mut beta = Rgb::ONE;
    let mut ray = ray;
    let mut start = FlightStart::Uncorrelated { s0: 0.0 };
    // Density of the phase sample that produced `ray`; None for the camera ray (no MIS).
    let mut phase_pdf: Option<f32> = None;
    let mut depth = 0u32;
    loop {
        // The next event's light sample depends only on random numbers: draw them now and
        // prefetch what the draw reads, so its cache miss overlaps the flight.
        let u_light = sampler.next_2d();
        scene.light.prefetch(u_light);
        let t = match medium.sample_flight(&ray, f32::INFINITY, start, sampler, stats) {
            FlightEvent::Escaped => {
                // Handle escape: the environment, MIS-weighted against NEE.
                let (radiance, light_pdf) = scene.light.eval_pdf(ray.d);
                let w = phase_pdf.map_or(1.0, |p| power_heuristic(p, light_pdf));
                l += beta * radiance * w;
                break;
            }
            FlightEvent::Collision { t, .. } => t,
        };

        // Handle real scattering.
        depth += 1;
        if depth > opts.max_depth {
            break;
        }
        beta *= scene.albedo;
        let x = ray.at(t);
        let wo = -ray.d;

        // Next-event estimation: a light direction, its transmittance from age 0.
        let ls = scene.light.sample(u_light);
        if ls.pdf > 0.0 {
            let f = scene.phase.eval(wo, ls.wi);
            if f > 0.0 && ls.radiance.max_element() > 0.0 {
                let shadow = Ray { o: x, d: ls.wi };
                let tr = medium.transmittance(
                    &shadow,
                    f32::INFINITY,
                    FlightStart::Scattered { s0: 0.0 },
                    sampler,
                    stats,
                );
                let w = power_heuristic(ls.pdf, scene.phase.pdf(wo, ls.wi));
                l += beta * ls.radiance * (f * tr * w / ls.pdf);
            }
        }

        // Sample the phase function for the continuation.
        let ps = scene.phase.sample(wo, sampler.next_2d());
        if ps.pdf <= 0.0 {
            break;
        }
        beta *= ps.value / ps.pdf;
        phase_pdf = Some(ps.pdf);
        ray = Ray { o: x, d: ps.wi };
        start = FlightStart::Scattered { s0: 0.0 };

        // Russian roulette on the throughput.
        if opts.russian_roulette && depth >= RR_START_DEPTH {
            let q = beta.max_element().min(1.0);
            if q <= 0.0 || sampler.next_f32() >= q {
                break;
            }
            beta /= q;
        }
    }
    l
}
