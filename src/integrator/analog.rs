//! The reference integrator: an analog random walk. Free flights by delta tracking, phase
//! sampling at every real collision, radiance only when a path escapes; no NEE, no MIS, no
//! Russian roulette. Slow but with nothing to get wrong — the fast integrator is tested
//! against it, and with albedo 1 in a uniform environment of radiance 1 every sample is
//! exactly 1.

use crate::color::Rgb;
use crate::geometry::Ray;
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::tracking::{FlightEvent, FlightStart, TrackStats};

use super::PathOptions;

/// Radiance arriving at the camera along `ray`.
pub fn radiance(
    scene: &Scene,
    ray: Ray,
    opts: &PathOptions,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> Rgb {
    let mut beta = Rgb::ONE;
    let mut ray = ray;
    let mut start = FlightStart::Uncorrelated { s0: 0.0 };
    for _ in 0..=opts.max_depth {
        match scene.medium.sample_flight(&ray, f32::INFINITY, start, sampler, stats) {
            FlightEvent::Escaped => return beta * scene.light.eval(ray.d),
            FlightEvent::Collision { t, .. } => {
                beta *= scene.albedo;
                let ps = scene.phase.sample(-ray.d, sampler.next_2d());
                if ps.pdf <= 0.0 {
                    break;
                }
                beta *= ps.value / ps.pdf;
                ray = Ray { o: ray.at(t), d: ps.wi };
                start = FlightStart::Scattered { s0: 0.0 };
            }
        }
    }
    Rgb::ZERO
}
