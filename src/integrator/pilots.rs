//! `auto`'s pilot paths from the world: a few seeded paths of the scene's own integrator, whose
//! every free flight and shadow-ray piece is recorded per medium as the integrator hands it to
//! the medium ([`PilotRay`]: the ray, the stretch up to the next surface, how it starts).
//!
//! The paths start as a render's do — the camera's primary rays through uniformly random image
//! points — and walk the world as the render walks it ([`trace`](super::trace)): through
//! index-matched boundaries into the medium (the first flight uncorrelated, under the medium's
//! convention), scattering in it (flights from the collision, correlated shadow rays towards
//! the scene's lights), bouncing off the surfaces that bound it or lie in it (uncorrelated
//! flights that start on the walls, the glass, the table, and their shadow rays), with the
//! render's Russian roulette and depth limit. Each kind of flight is therefore represented as
//! often as a render starts it, and the mix needs no weights of its own.
//!
//! The media are tracked through any structure while recording (the recorded rays' law does
//! not depend on it; `scene_file` uses a 16³ grid of method B's direct bound). The recording is
//! sequential and seeded, so the same world gives the same pilots on every run.

use crate::geometry::Ray;
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::tracking::{FlightStart, PilotRay, PilotRayKind, TrackStats, WorldPilots};

use super::trace::Watch;
use super::{IntegratorKind, PathOptions, analog, volpath};

/// Rays wanted per medium, flights and shadow-ray pieces that do not leave from the camera's
/// position (a pinhole camera's primary flights run down its frustum structure, whatever the
/// medium's, and `auto` does not price them): about as many as `auto`'s synthetic pilot paths
/// price.
pub const PILOT_RAYS: usize = 2 * crate::tracking::auto::PILOT_FLIGHTS;

/// At most this many paths are started, however few reach a medium (a path that meets no
/// medium costs a few ray casts).
pub const MAX_PILOT_PATHS: u64 = 1 << 15;

/// Seed of the pilot paths' pixel samples and walks.
const PILOT_SEED: u64 = 0x7069_6c6f_7473;

/// The rays of one path, per medium.
struct Recorder {
    rays: Vec<Vec<PilotRay>>,
}

impl Watch for Recorder {
    fn flight(&mut self, medium: u32, ray: &Ray, t_min: f32, t_max: f32, start: FlightStart) {
        let kind = PilotRayKind::Flight;
        self.rays[medium as usize].push(PilotRay { ray: *ray, t_min, t_max, start, kind });
    }

    fn shadow(&mut self, medium: u32, ray: &Ray, t_min: f32, t_max: f32, start: FlightStart) {
        let kind = PilotRayKind::Shadow;
        self.rays[medium as usize].push(PilotRay { ray: *ray, t_min, t_max, start, kind });
    }
}

/// The pilot rays of `scene`'s media (indexed as [`Scene::media`]) for those `wanted`, from
/// paths of `integrator` under `opts`: path after path until every wanted medium has
/// [`PILOT_RAYS`] rays or [`MAX_PILOT_PATHS`] paths were started. A path's rays are kept
/// whole for a medium that still wanted more when the path started, so every medium's pilots
/// are whole paths in seed order.
pub fn world_pilots(
    scene: &Scene,
    opts: &PathOptions,
    integrator: IntegratorKind,
    wanted: &[bool],
) -> Vec<WorldPilots> {
    let n = scene.media.len();
    let mut pilots = vec![WorldPilots::default(); n];
    let mut counted = vec![0usize; n];
    let mut recorder = Recorder { rays: vec![Vec::new(); n] };
    let mut stats = TrackStats::default();
    let (w, h) = (scene.camera.width as f32, scene.camera.height as f32);
    let camera = scene.camera.position();
    for i in 0..MAX_PILOT_PATHS {
        let open: Vec<bool> = (0..n).map(|m| wanted[m] && counted[m] < PILOT_RAYS).collect();
        if !open.contains(&true) {
            break;
        }
        let mut sampler = Sampler::new(PILOT_SEED, i, 0);
        let [u, v] = sampler.next_2d();
        let ray = scene.camera.ray(u * w, v * h);
        match integrator {
            IntegratorKind::VolPath => {
                volpath::radiance_watched(scene, ray, opts, &mut sampler, &mut stats, &mut recorder);
            }
            IntegratorKind::Analog => {
                analog::radiance_watched(scene, ray, opts, &mut sampler, &mut stats, &mut recorder);
            }
        }
        for (m, rays) in recorder.rays.iter_mut().enumerate() {
            if open[m] && !rays.is_empty() {
                counted[m] += rays.iter().filter(|r| r.ray.o != camera).count();
                pilots[m].rays.append(rays);
                pilots[m].paths += 1;
            }
            rays.clear();
        }
    }
    pilots
}
