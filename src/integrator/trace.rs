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

use crate::geometry::Ray;
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::shape::SurfaceHit;
use crate::tracking::{FlightStart, TrackStats};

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
}

impl RayState {
    /// A ray from a point in `medium` (the camera, a surface just left, a scattering point).
    pub fn new(ray: Ray, medium: Option<u32>, start: FlightStart) -> Self {
        Self { ray, t_min: 0.0, medium, start }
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
    }
}

/// The transmittance from `state`'s ray origin to `t_max` along it, through every medium and
/// pass-through on the way; 0 if any other surface is in between.
pub fn transmittance(
    scene: &Scene,
    mut state: RayState,
    t_max: f32,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> f32 {
    let mut tr = 1.0;
    // Distance already walked on earlier rays (a pass-through out of a medium starts a new one).
    let mut walked = 0.0;
    loop {
        let t_end = t_max - walked;
        let hit = scene.shapes.intersect(&state.ray, state.t_min, t_end);
        let t_hi = hit.map_or(t_end, |h| h.t);
        if let Some(m) = state.medium {
            let shadow = &scene.media[m as usize].tracked.shadow;
            tr *= shadow.transmittance_between(&state.ray, state.t_min, t_hi, state.start, sampler, stats);
            if tr <= 0.0 {
                return 0.0;
            }
        }
        let Some(h) = hit else { return tr };
        if !scene.surface(&h).pass_through {
            return 0.0;
        }
        let continued = state.medium.is_none();
        state.pass_through(scene, &h, stats);
        if !continued {
            walked += h.t;
        }
    }
}
