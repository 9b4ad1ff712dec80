//! Walking a ray through the world's surfaces and media: what both integrators share.
//!
//! **Pass-throughs.** An index-matched surface (no material, or `interface`) changes only the
//! medium. Crossing one from vacuum, the ray is continued as it is (same origin, `t_min` past
//! the surface: a camera ray keeps the origin its frustum structure recognizes, and the box
//! media of scenes without surfaces render bit for bit as before surfaces). Crossing one out of
//! a medium, a new ray starts at the surface, since the crossing ends the particles'
//! correlation (Bitterli et al. 2018): the flight beyond it is uncorrelated, with its age
//! reference — `entry` and `origin` alike — at the surface.
//!
//! **Shadow rays** are split at every pass-through; each piece is ratio-tracked through the
//! medium it crosses with fresh memory (uncorrelated), except the first piece from a
//! scattering vertex in a medium, which is correlated with it. Any other surface blocks.
//!
//! **Surface searches spared.** A medium alone in its box (see `Scene::alone_in_box`) ends its
//! flights and shadow rays by its own box clip and looks for the exit's surface only when they
//! get out; a ray that left the world's only convex shape outwards looks for nothing more
//! (`RayState::clear`). Where that box is the whole world (`Scene::sole_box_medium`), a ray in
//! vacuum is clipped against it instead of searched, and a flight out of it has escaped. All
//! give the same answers as the search, bit for bit.

use crate::color::Rgb;
use crate::geometry::Ray;
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::shape::SurfaceHit;
use crate::tracking::{FlightEvent, FlightStart, HeroPath, Medium, TrackStats};

/// Where a ray is in the world: the ray, the stretch of it still to walk, the medium it is in
/// and how a flight through that medium starts.
#[derive(Clone, Copy, Debug)]
pub struct RayState {
    /// The ray.
    pub ray: Ray,
    /// Where the walk resumes along it (past the last surface crossed).
    pub t_min: f32,
    /// The medium (index into [`Scene::media`]); None: vacuum.
    pub medium: Option<u32>,
    /// How a flight through `medium` starts (its law and age reference).
    pub start: FlightStart,
    /// Nothing lies ahead: the ray left the world's only, convex, surface outwards.
    pub clear: bool,
}

/// What the walk to the next event found.
#[derive(Clone, Copy, Debug)]
pub enum Event {
    /// A real collision at `t` in the state's medium.
    Collision(f32),
    /// A surface that is not a pass-through.
    Surface(SurfaceHit),
    /// Nothing more: the ray left the world.
    Escape,
}

/// Sees every stretch of ray a walk hands to a medium, just before it is tracked: what `auto`'s
/// world pilots record ([`super::pilots`]). `()` sees nothing, and costs nothing.
pub trait Watch {
    /// A free flight along `ray` over `[t_min, t_max]` in medium `medium`, starting as `start`.
    #[inline(always)]
    fn flight(&mut self, medium: u32, ray: &Ray, t_min: f32, t_max: f32, start: FlightStart) {
        let _ = (medium, ray, t_min, t_max, start);
    }
    /// A shadow ray's piece, likewise.
    #[inline(always)]
    fn shadow(&mut self, medium: u32, ray: &Ray, t_min: f32, t_max: f32, start: FlightStart) {
        let _ = (medium, ray, t_min, t_max, start);
    }
}

impl Watch for () {}

/// How a path's flights are tracked: grey ([`Grey`]), or chromatic with a hero channel
/// ([`Chromatic`], see [`crate::tracking::spectral`]). The grey walk is the one every grey
/// scene takes, so its images do not depend on chromatic media existing.
pub trait PathChannels {
    /// A shadow ray's transmittance: one number, or one per channel.
    type Tr: Transmittance;

    /// Samples a flight through `medium` over `[t_min, t_max]` of `ray`.
    #[allow(clippy::too_many_arguments)]
    fn flight(
        &mut self,
        medium: &Medium,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
        on_entry: impl FnOnce(),
    ) -> FlightEvent;

    /// Multiplies the path's throughput `beta` by what the flights since the last call make of
    /// each channel's MIS weight (nothing, when grey).
    fn settle(&mut self, beta: &mut Rgb);
}

/// Grey flights: every medium's one σ.
#[derive(Clone, Copy, Debug, Default)]
pub struct Grey;

impl PathChannels for Grey {
    type Tr = f32;

    #[inline(always)]
    fn flight(
        &mut self,
        medium: &Medium,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
        on_entry: impl FnOnce(),
    ) -> FlightEvent {
        medium.sample_flight_between(ray, t_min, t_max, start, sampler, stats, on_entry)
    }

    #[inline(always)]
    fn settle(&mut self, _beta: &mut Rgb) {}
}

/// Chromatic flights: a hero channel decides collisions, the channels' densities of the
/// events so far wait in `pdfs` for [`settle`](PathChannels::settle).
#[derive(Clone, Copy, Debug)]
pub struct Chromatic {
    /// The hero and the channels' density ratios.
    pub path: HeroPath,
    /// The channels' densities of the flights not yet settled.
    pub pdfs: Rgb,
}

impl Chromatic {
    /// A path whose hero comes from the uniform number `u`.
    pub fn new(u: f32) -> Self {
        Self { path: HeroPath::new(u), pdfs: Rgb::ONE }
    }
}

impl PathChannels for Chromatic {
    type Tr = Rgb;

    #[inline(always)]
    fn flight(
        &mut self,
        medium: &Medium,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
        on_entry: impl FnOnce(),
    ) -> FlightEvent {
        medium.sample_flight_hero_between(
            ray,
            t_min,
            t_max,
            start,
            &self.path,
            &mut self.pdfs,
            sampler,
            stats,
            on_entry,
        )
    }

    #[inline]
    fn settle(&mut self, beta: &mut Rgb) {
        self.path.apply(self.pdfs, beta);
        self.pdfs = Rgb::ONE;
    }
}

/// A shadow ray's transmittance estimate, grey (`f32`) or per channel (`Rgb`).
pub trait Transmittance: Copy {
    /// Nothing in the way.
    const ONE: Self;
    /// Nothing gets through.
    const ZERO: Self;
    /// The estimate through `medium` over `[t_min, t_max]` of `ray`.
    fn track(
        medium: &Medium,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
    ) -> Self;
    /// Through two pieces.
    fn then(self, next: Self) -> Self;
    /// No channel gets through.
    fn is_black(self) -> bool;
    /// `a · f · T · w / pdf`: a light sample's contribution at a medium vertex (`a` the
    /// throughput times the light's radiance, `f` the phase function's value).
    fn weigh(self, a: Rgb, f: f32, w: f32, pdf: f32) -> Rgb;
    /// The same at a surface vertex, `f` the BSDF's (coloured) value.
    fn weigh_rgb(self, a: Rgb, f: Rgb, w: f32, pdf: f32) -> Rgb;
}

impl Transmittance for f32 {
    const ONE: Self = 1.0;
    const ZERO: Self = 0.0;

    #[inline(always)]
    fn track(
        medium: &Medium,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
    ) -> Self {
        medium.transmittance_between(ray, t_min, t_max, start, sampler, stats)
    }

    #[inline(always)]
    fn then(self, next: Self) -> Self {
        self * next
    }

    #[inline(always)]
    fn is_black(self) -> bool {
        self <= 0.0
    }

    #[inline(always)]
    fn weigh(self, a: Rgb, f: f32, w: f32, pdf: f32) -> Rgb {
        a * (f * self * w / pdf)
    }

    #[inline(always)]
    fn weigh_rgb(self, a: Rgb, f: Rgb, w: f32, pdf: f32) -> Rgb {
        a * f * (self * w / pdf)
    }
}

impl Transmittance for Rgb {
    const ONE: Self = Rgb::ONE;
    const ZERO: Self = Rgb::ZERO;

    #[inline(always)]
    fn track(
        medium: &Medium,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
    ) -> Self {
        medium.transmittance_rgb_between(ray, t_min, t_max, start, sampler, stats)
    }

    #[inline(always)]
    fn then(self, next: Self) -> Self {
        self * next
    }

    #[inline(always)]
    fn is_black(self) -> bool {
        self.max_element() <= 0.0
    }

    #[inline(always)]
    fn weigh(self, a: Rgb, f: f32, w: f32, pdf: f32) -> Rgb {
        a * self * (f * w / pdf)
    }

    #[inline(always)]
    fn weigh_rgb(self, a: Rgb, f: Rgb, w: f32, pdf: f32) -> Rgb {
        a * f * self * (w / pdf)
    }
}

/// Walks `state` through pass-throughs to the next collision, surface or escape; `prefetch`
/// runs once, when a flight enters a medium.
#[inline]
pub fn next_event(
    scene: &Scene,
    state: &mut RayState,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
    prefetch: impl Fn(),
) -> Event {
    next_event_watched(scene, state, sampler, stats, prefetch, &mut ())
}

/// [`next_event`], showing `watch` every flight before it is tracked.
#[inline]
pub fn next_event_watched(
    scene: &Scene,
    state: &mut RayState,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
    prefetch: impl Fn(),
    watch: &mut impl Watch,
) -> Event {
    let mut emitted = Rgb::ZERO;
    next_event_in(scene, state, sampler, stats, prefetch, watch, &mut Grey, &mut emitted)
}

/// [`next_event_watched`], tracking flights through `channels` and adding to `emitted` the
/// light of glowing media the walk picked up on its way (to be weighed by the throughput; see
/// [`super::emission`]).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn next_event_in(
    scene: &Scene,
    state: &mut RayState,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
    prefetch: impl Fn(),
    watch: &mut impl Watch,
    channels: &mut impl PathChannels,
    emitted: &mut Rgb,
) -> Event {
    loop {
        if state.medium.is_none()
            && let Some(m) = scene.sole_box_medium
            && !state.clear
        {
            // The world is one medium's box: the box clip is the surface search.
            let bounds = scene.media[m as usize].tracked.flights.field().bounds();
            match bounds.intersect(&state.ray, state.t_min, f32::INFINITY) {
                None => return Event::Escape,
                Some((t0, _)) if t0 > state.t_min => state.enter_sole_box(m, t0, stats),
                // From on or inside the box, in vacuum: the general search decides.
                Some(_) => {}
            }
        }
        // In a medium alone in its box the flight's own box clip is the surface search; only
        // a flight that gets out needs the exit's hit record, and none if the box is the world.
        let lone = state.medium.is_some_and(|m| scene.alone_in_box[m as usize]);
        let hit = if lone { None } else { state.next_hit(scene, f32::INFINITY) };
        let t_hi = hit.map_or(f32::INFINITY, |h| h.t);
        if let Some(m) = state.medium {
            let flights = &scene.media[m as usize].tracked.flights;
            watch.flight(m, &state.ray, state.t_min, t_hi, state.start);
            let event = channels.flight(
                flights,
                &state.ray,
                state.t_min,
                t_hi,
                state.start,
                sampler,
                stats,
                &prefetch,
            );
            let medium = &scene.media[m as usize];
            if let Some(e) = &medium.emission {
                let t_end = match event {
                    FlightEvent::Collision { t, .. } => t,
                    FlightEvent::Escaped => t_hi,
                };
                *emitted += super::emission::emitted_along(
                    medium,
                    e,
                    &state.ray,
                    state.t_min,
                    t_end,
                    state.start,
                    sampler,
                );
            }
            if let FlightEvent::Collision { t, .. } = event {
                return Event::Collision(t);
            }
        }
        if lone && scene.sole_box_medium == state.medium {
            // Out of the box the world is: the exit, a pass-through, leads nowhere.
            stats.pass_throughs += 1;
            return Event::Escape;
        }
        let hit = if lone { state.next_hit(scene, f32::INFINITY) } else { hit };
        let Some(h) = hit else { return Event::Escape };
        if !scene.surface(&h).pass_through {
            return Event::Surface(h);
        }
        state.pass_through(scene, &h, stats);
    }
}

impl RayState {
    /// A ray from a point in `medium` (the camera, a surface just left, a scattering point).
    pub fn new(ray: Ray, medium: Option<u32>, start: FlightStart) -> Self {
        Self { ray, t_min: 0.0, medium, start, clear: false }
    }

    /// The closest surface ahead, before `t_max`.
    #[inline]
    pub fn next_hit(&self, scene: &Scene, t_max: f32) -> Option<SurfaceHit> {
        if self.clear { None } else { scene.shapes.intersect(&self.ray, self.t_min, t_max) }
    }

    /// Enters, from vacuum, the box of `medium` that is the world's only shape, at `t` on the
    /// ray: what [`pass_through`](Self::pass_through) does with the box's hit there (its
    /// `t_error` is 0, so the walk resumes at `t` exactly; the ray points inwards).
    #[inline]
    fn enter_sole_box(&mut self, medium: u32, t: f32, stats: &mut TrackStats) {
        stats.pass_throughs += 1;
        self.medium = Some(medium);
        self.t_min = t;
    }

    /// Crosses the index-matched surface `hit` (see the module doc).
    #[inline]
    pub fn pass_through(&mut self, scene: &Scene, hit: &SurfaceHit, stats: &mut TrackStats) {
        stats.pass_throughs += 1;
        let from = self.medium;
        self.medium = scene.surface(hit).medium_beyond(hit.n, self.ray.d);
        if from.is_some() {
            // The direction is kept bit for bit (not renormalized): what lies beyond is looked
            // up with exactly the direction the flight had.
            self.ray = Ray { o: hit.spawn_ray(self.ray.d).o, d: self.ray.d };
            self.t_min = 0.0;
            self.start = FlightStart::Uncorrelated { s0: 0.0 };
        } else {
            self.t_min = hit.continue_past();
        }
        self.clear = scene.shapes.nothing_beyond(hit, self.ray.d);
    }
}

/// The transmittance from `state`'s ray origin to `t_max` along it, through every medium and
/// pass-through on the way; 0 if any other surface is in between.
#[inline]
pub fn transmittance(
    scene: &Scene,
    state: RayState,
    t_max: f32,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> f32 {
    transmittance_watched(scene, state, t_max, sampler, stats, &mut ())
}

/// [`transmittance`], showing `watch` every piece before it is tracked, grey or per channel
/// (`T`).
pub fn transmittance_watched<T: Transmittance>(
    scene: &Scene,
    mut state: RayState,
    t_max: f32,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
    watch: &mut impl Watch,
) -> T {
    let mut tr = T::ONE;
    // Distance already walked on earlier rays (a pass-through out of a medium starts a new one).
    let mut walked = 0.0;
    loop {
        let t_end = t_max - walked;
        let hit = match state.medium {
            Some(m) if scene.alone_in_box[m as usize] => {
                // Alone in its box (see `Scene::alone_in_box`): track up to the box's exit, the
                // next surface; when the box is the world's only shape, nothing lies beyond it
                // (and its exit is not counted as a pass-through).
                let shadow = &scene.media[m as usize].tracked.shadow;
                watch.shadow(m, &state.ray, state.t_min, t_end, state.start);
                tr = tr.then(T::track(shadow, &state.ray, state.t_min, t_end, state.start, sampler, stats));
                if tr.is_black() {
                    return T::ZERO;
                }
                if scene.shapes.len() == 1 {
                    return tr;
                }
                state.next_hit(scene, t_end)
            }
            _ => {
                let hit = state.next_hit(scene, t_end);
                // A surface that blocks ends the shadow ray whatever the medium before it
                // transmits.
                if hit.is_some_and(|h| !scene.surface(&h).pass_through) {
                    return T::ZERO;
                }
                if let Some(m) = state.medium {
                    let t_hi = hit.map_or(t_end, |h| h.t);
                    let shadow = &scene.media[m as usize].tracked.shadow;
                    watch.shadow(m, &state.ray, state.t_min, t_hi, state.start);
                    tr =
                        tr.then(T::track(shadow, &state.ray, state.t_min, t_hi, state.start, sampler, stats));
                    if tr.is_black() {
                        return T::ZERO;
                    }
                }
                hit
            }
        };
        let Some(h) = hit else { return tr };
        let continued = state.medium.is_none();
        state.pass_through(scene, &h, stats);
        if !continued {
            walked += h.t;
        }
    }
}
