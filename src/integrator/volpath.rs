//! Unidirectional volumetric path tracing for non-exponential media among surfaces.
//!
//! Free flights are delta-tracked through each medium's majorant structure up to the next
//! surface (first flights under the medium's convention, flights from a scattering point aged
//! from it). At each real collision and each surface with a non-delta lobe: next-event
//! estimation — a light chosen by power, a direction or point sampled from it, weighted by the
//! phase function or BSDF and a ratio-tracked transmittance ([`trace::transmittance`]) —
//! combined by MIS (power heuristic) with the phase- or BSDF-sampled continuation, which picks
//! up emission where it hits an emitter or escapes to the environment or a sun disc. Delta
//! lights take no MIS weight; a delta BSDF lobe none either. Both strategies estimate the
//! transmittance unbiasedly, so MIS weights need only the directional densities.
//!
//! Shadow rays are ratio-tracked through their own majorant structure, looser than the one the
//! flights use ([`shadow_medium`](crate::tracking::shadow_medium) says why).

use crate::color::Rgb;
use crate::geometry::{Frame, Ray, Vec3};
use crate::sampler::Sampler;
use crate::scene::{LightSampleAt, Scene, SceneLight};
use crate::shape::SurfaceHit;
use crate::tracking::{FlightStart, TrackStats};

use super::trace::{
    self, Chromatic, Event, Grey, PathChannels, RayState, Transmittance, Watch, next_event_in,
};
use super::{PathOptions, power_heuristic};

/// Bounces before Russian roulette may end a path.
const RR_START_DEPTH: u32 = 3;

/// The vertex a continuation ray left from, for MIS where it finds light.
#[derive(Clone, Copy, Debug)]
struct Sampled {
    /// Where the ray starts.
    p: Vec3,
    /// Density of its direction per solid angle (phase function or BSDF).
    pdf: f32,
}

/// The shadow ray of a light sample from `p` (a medium point, or a surface hit's offset
/// origin) with `medium` and `start` on its first piece.
#[inline]
#[allow(clippy::too_many_arguments)]
fn light_transmittance<T: Transmittance>(
    scene: &Scene,
    ls: &LightSampleAt,
    from: Result<Vec3, &SurfaceHit>,
    medium: Option<u32>,
    start: FlightStart,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
    watch: &mut impl Watch,
) -> T {
    let (ray, t_max) = match (from, ls.point) {
        (Ok(p), None) => (Ray { o: p, d: ls.wi }, ls.dist),
        (Ok(p), Some(q)) => (Ray { o: p, d: ls.wi }, (q - p).length() * (1.0 - crate::shape::SHADOW_EPSILON)),
        (Err(h), Some(q)) => h.spawn_ray_to(q),
        (Err(h), None) => (h.spawn_ray(ls.wi), ls.dist),
    };
    trace::transmittance_watched(scene, RayState::new(ray, medium, start), t_max, sampler, stats, watch)
}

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

/// [`radiance`], showing `watch` every flight and shadow-ray piece the path tracks. In a world
/// with a chromatic medium the path draws its hero channel first (see
/// [`crate::tracking::spectral`]); a grey world's paths are tracked grey.
#[inline]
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
#[inline]
fn radiance_in<P: PathChannels>(
    scene: &Scene,
    ray: Ray,
    opts: &PathOptions,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
    watch: &mut impl Watch,
    channels: &mut P,
) -> Rgb {
    let mut l = Rgb::ZERO;
    let mut beta = Rgb::ONE;
    let mut state = RayState::new(ray, scene.camera_medium, FlightStart::Uncorrelated { s0: 0.0 });
    // The vertex and density of the sample that produced the current ray; None for the camera
    // ray and after a delta lobe (no MIS).
    let mut sampled: Option<Sampled> = None;
    let mut depth = 0u32;
    loop {
        // The next event's light sample depends only on random numbers: draw them now and,
        // if the ray enters a medium, prefetch what the draw reads, so its cache miss overlaps
        // the flight (a ray that meets no medium needs no light sample there).
        let u_light = sampler.next_2d();
        let prefetch = || {
            if let Some(env) = &scene.environment {
                env.prefetch(u_light)
            }
        };
        let mut emitted = Rgb::ZERO;
        let event = next_event_in(scene, &mut state, sampler, stats, prefetch, watch, channels, &mut emitted);
        channels.settle(&mut beta);
        if emitted != Rgb::ZERO {
            // Found by the flight itself: no light sample competes for it (weight 1).
            l += beta * emitted;
        }
        match event {
            Event::Escape => {
                add_escaped(&mut l, beta, scene, &state.ray, sampled);
                break;
            }
            Event::Collision(t) => {
                // Handle real scattering in the medium.
                depth += 1;
                if depth > opts.max_depth {
                    break;
                }
                let m = &scene.media[state.medium.expect("a collision happens in a medium") as usize];
                beta *= m.albedo;
                let x = state.ray.at(t);
                let wo = -state.ray.d;

                // Next-event estimation, the shadow ray correlated with this scattering.
                if let Some(ls) = scene.lights.sample(scene.environment.as_ref(), &scene.shapes, x, u_light) {
                    let f = m.phase.eval(wo, ls.wi);
                    if f > 0.0 && ls.radiance.max_element() > 0.0 {
                        let start = FlightStart::Scattered { s0: 0.0 };
                        let tr: P::Tr = light_transmittance(
                            scene,
                            &ls,
                            Ok(x),
                            state.medium,
                            start,
                            sampler,
                            stats,
                            watch,
                        );
                        let w = if ls.delta { 1.0 } else { power_heuristic(ls.pdf, m.phase.pdf(wo, ls.wi)) };
                        l += tr.weigh(beta * ls.radiance, f, w, ls.pdf);
                    }
                }

                // Sample the phase function for the continuation.
                let ps = m.phase.sample(wo, sampler.next_2d());
                if ps.pdf <= 0.0 {
                    break;
                }
                beta *= ps.value / ps.pdf;
                sampled = Some(Sampled { p: x, pdf: ps.pdf });
                state =
                    RayState::new(Ray { o: x, d: ps.wi }, state.medium, FlightStart::Scattered { s0: 0.0 });
            }
            Event::Surface(h) => {
                stats.surface_hits += 1;
                let surface = *scene.surface(&h);
                let wo = -state.ray.d;
                // Emission found by the continuation, weighed against the light sample that
                // could have found it.
                if let Some(i) = surface.emitter
                    && let SceneLight::Area { radiance, two_sided, .. } = &scene.lights.list()[i as usize]
                {
                    let le = SceneLight::area_radiance(*radiance, *two_sided, h.n, wo);
                    let w = match sampled {
                        None => 1.0,
                        Some(s) => {
                            let shape = scene.shapes.get(h.shape as usize);
                            let light_pdf = scene.lights.pmf(i as usize) * shape.pdf_towards(s.p, h.p, h.n);
                            power_heuristic(s.pdf, light_pdf)
                        }
                    };
                    l += beta * le * w;
                }
                depth += 1;
                if depth > opts.max_depth {
                    break;
                }
                let material = &scene.materials[surface.material.expect("not a pass-through") as usize];
                let frame = Frame::from_z(h.n);
                let wo_local = frame.to_local(wo);

                // Next-event estimation from the surface: uncorrelated shadow rays.
                if material.has_non_delta()
                    && let Some(ls) =
                        scene.lights.sample(scene.environment.as_ref(), &scene.shapes, h.p, u_light)
                {
                    let wi_local = frame.to_local(ls.wi);
                    let f = material.eval(wo_local, wi_local);
                    if f.max_element() > 0.0 && ls.radiance.max_element() > 0.0 {
                        let medium = surface.medium_beyond(h.n, ls.wi);
                        let start = FlightStart::Uncorrelated { s0: 0.0 };
                        let tr: P::Tr =
                            light_transmittance(scene, &ls, Err(&h), medium, start, sampler, stats, watch);
                        let w = if ls.delta {
                            1.0
                        } else {
                            power_heuristic(ls.pdf, material.pdf(wo_local, wi_local))
                        };
                        l += tr.weigh_rgb(beta * ls.radiance, f, w, ls.pdf);
                    }
                }

                // Sample the BSDF for the continuation.
                let u_lobe = sampler.next_f32();
                let Some(bs) = material.sample(wo_local, u_lobe, sampler.next_2d()) else { break };
                if bs.pdf <= 0.0 || bs.weight.max_element() <= 0.0 {
                    break;
                }
                beta *= bs.weight;
                let wi = frame.to_world(bs.wi);
                sampled = (!bs.delta).then_some(Sampled { p: h.p, pdf: bs.pdf });
                // The side the new ray leaves to decides its medium; the surface event ended the
                // particles' correlation, so its flight starts uncorrelated at the surface.
                let medium = surface.medium_beyond(h.n, wi);
                state = RayState::new(h.spawn_ray(wi), medium, FlightStart::Uncorrelated { s0: 0.0 });
            }
        }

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

/// Adds what an escaping ray brings back: the environment and any sun disc, MIS-weighted
/// against light sampling after a non-delta scattering (a camera ray, or one after a delta
/// lobe, has no light sample to weigh against, and needs no light pdf).
#[inline]
fn add_escaped(l: &mut Rgb, beta: Rgb, scene: &Scene, ray: &Ray, sampled: Option<Sampled>) {
    if let Some(env) = &scene.environment {
        let (radiance, w) = match sampled {
            None => (env.eval(ray.d), 1.0),
            Some(s) => {
                let (radiance, light_pdf) = env.eval_pdf(ray.d);
                (radiance, power_heuristic(s.pdf, light_pdf * scene.lights.environment_pmf()))
            }
        };
        *l += beta * radiance * w;
    }
    if scene.lights.has_sun_disc() {
        let (radiance, light_pdf) = scene.lights.escape(ray.o, ray.d);
        let w = sampled.map_or(1.0, |s| power_heuristic(s.pdf, light_pdf));
        *l += beta * radiance * w;
    }
}
