//! The reference integrator: an analog random walk. Free flights by delta tracking, phase or
//! BSDF sampling at every event, radiance only where a path hits an emitter or escapes; no
//! NEE, no MIS, no Russian roulette. Slow but with nothing to get wrong — the fast integrator
//! is tested against it, and with albedo 1 in a uniform environment of radiance 1 every sample
//! is exactly 1. Delta lights (point, spot, a sun of radius 0) cannot be hit, so they add
//! nothing here: compare against it only scenes without them.

use crate::color::Rgb;
use crate::geometry::{Frame, Ray};
use crate::sampler::Sampler;
use crate::scene::{Scene, SceneLight};
use crate::tracking::{FlightStart, TrackStats};

use super::PathOptions;
use super::trace::{Chromatic, Event, Grey, PathChannels, RayState, Watch, next_event_in};

/// Radiance arriving at the camera along `ray`.
pub fn radiance(
    scene: &Scene,
    ray: Ray,
    opts: &PathOptions,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> Rgb {
    radiance_watched(scene, ray, opts, sampler, stats, &mut ())
}

/// [`radiance`], showing `watch` every flight the walk tracks; hero-channel flights in a world
/// with a chromatic medium (see [`crate::tracking::spectral`]).
pub fn radiance_watched(
    scene: &Scene,
    ray: Ray,
    opts: &PathOptions,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
    watch: &mut impl Watch,
) -> Rgb {
    if scene.is_chromatic() {
        let mut channels = Chromatic::new(sampler.next_f32());
        radiance_in(scene, ray, opts, sampler, stats, watch, &mut channels)
    } else {
        radiance_in(scene, ray, opts, sampler, stats, watch, &mut Grey)
    }
}

/// [`radiance_watched`], its flights tracked through `channels`.
fn radiance_in<P: PathChannels>(
    scene: &Scene,
    ray: Ray,
    opts: &PathOptions,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
    watch: &mut impl Watch,
    channels: &mut P,
) -> Rgb {
    let mut beta = Rgb::ONE;
    let mut l = Rgb::ZERO;
    let mut state = RayState::new(ray, scene.camera_medium, FlightStart::Uncorrelated { s0: 0.0 });
    let mut depth = 0;
    while depth <= opts.max_depth {
        let mut emitted = Rgb::ZERO;
        let event = next_event_in(scene, &mut state, sampler, stats, || {}, watch, channels, &mut emitted);
        channels.settle(&mut beta);
        if emitted != Rgb::ZERO {
            l += beta * emitted;
        }
        let h = match event {
            Event::Collision(t) => {
                // Handle real scattering in the medium.
                depth += 1;
                let m = &scene.media[state.medium.expect("a collision happens in a medium") as usize];
                beta *= m.albedo;
                let ps = m.phase.sample(-state.ray.d, sampler.next_2d());
                if ps.pdf <= 0.0 {
                    break;
                }
                beta *= ps.value / ps.pdf;
                let ray = Ray { o: state.ray.at(t), d: ps.wi };
                state = RayState::new(ray, state.medium, FlightStart::Scattered { s0: 0.0 });
                continue;
            }
            Event::Escape => {
                if let Some(env) = &scene.environment {
                    l += beta * env.eval(state.ray.d);
                }
                if scene.lights.has_sun_disc() {
                    l += beta * scene.lights.escape(state.ray.o, state.ray.d).0;
                }
                break;
            }
            Event::Surface(h) => h,
        };
        let surface = *scene.surface(&h);
        // Handle a surface: its emission, then a BSDF-sampled continuation.
        stats.surface_hits += 1;
        let wo = -state.ray.d;
        if let Some(i) = surface.emitter
            && let SceneLight::Area { radiance, two_sided, .. } = &scene.lights.list()[i as usize]
        {
            l += beta * SceneLight::area_radiance(*radiance, *two_sided, h.n, wo);
        }
        depth += 1;
        let material = &scene.materials[surface.material.expect("not a pass-through") as usize];
        let frame = Frame::from_z(h.n);
        let u_lobe = sampler.next_f32();
        let Some(bs) = material.sample(frame.to_local(wo), u_lobe, sampler.next_2d()) else { break };
        if bs.pdf <= 0.0 {
            break;
        }
        beta *= bs.weight;
        let wi = frame.to_world(bs.wi);
        let medium = surface.medium_beyond(h.n, wi);
        state = RayState::new(h.spawn_ray(wi), medium, FlightStart::Uncorrelated { s0: 0.0 });
    }
    l
}
