//! `auto`: the structure chosen for the medium at build time by the cost model. Every candidate
//! (partitions × bounds × resolutions) is built and tracks the same pilot rays, and the
//! counters of each (segments, tentative collisions, and whether its bounds are age-exact) are
//! priced with the machine's measured [`TrackingCosts`]; the cheapest predicted structure wins.
//! The choice depends on counters only, never on a clock, so it is the same on every run and a
//! render stays reproducible bit for bit.
//!
//! The pilot rays ([`Pilots`]) are a scene's own where there is a world: the flights and
//! shadow-ray pieces that a few seeded paths of the render hand to this medium, each over its
//! stretch up to the next surface and started as the integrator starts it (recorded by
//! `integrator::pilots`; flights from a pinhole camera's apex are left out, since the camera's
//! frustum structure tracks them whatever the medium's). Without one (a medium studied alone:
//! experiments, benchmarks, tests) they are synthetic paths shaped like a render's: a
//! camera-like first flight from outside the box; where it collides (found once, by plain delta
//! tracking), a flight from that scattering point and a shadow ray, each in a fixed random
//! direction. Scattering happens where the medium is dense, so these flights start where a
//! render's do. Shadow rays are estimated as an `auto` medium estimates them, by residual ratio
//! tracking through the candidate ([`TrackingOptions::default_for`]).

use crate::density::DensityField;
use crate::free_path::{FirstFlight, FreePathModel};
use crate::majorant::{MajorantGrid, MajorantKind, MajorantSpec, TrackingCosts};
use crate::sampler::Sampler;

use crate::camera::Pinhole;
use crate::geometry::{LocalFrame, Ray};
use crate::sampling::sample_uniform_sphere;

use super::pilot::{PilotRay, PilotRayKind, Pilots, flight_workload};
use super::{FlightEvent, FlightStart, Medium, MediumError, TrackStats, TrackingOptions};

/// Pilot paths per candidate: enough that the predicted costs of close candidates are
/// resolved to a few per cent, few enough that choosing costs well under a second.
pub const PILOT_FLIGHTS: usize = 2048;

/// Seed of the pilot flights.
const PILOT_SEED: u64 = 0x6175_746f;

/// A structure's share of the density grid's bytes that `auto` will not exceed.
pub const MAX_MEMORY_SHARE: f64 = 0.10;

/// What `auto` chose, and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoChoice {
    /// The structure built.
    pub spec: MajorantSpec,
    /// Its predicted cost, ns per pilot flight.
    pub predicted_ns: f64,
    /// The predicted cost of the global majorant (plain delta tracking), for comparison.
    pub global_ns: f64,
    /// Candidates priced.
    pub candidates: usize,
    /// What they were priced on.
    pub pilots: PilotSummary,
}

/// The pilot paths a choice was priced on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PilotSummary {
    /// [`Pilots::Synthetic`].
    Synthetic,
    /// A render's own rays ([`Pilots::World`]), as many as were priced.
    World {
        /// Paths that reached the medium.
        paths: usize,
        /// Free flights priced.
        flights: usize,
        /// Shadow-ray pieces priced.
        shadow: usize,
    },
}

impl std::fmt::Display for AutoChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let res = self.spec.res;
        let res =
            if res[0] == res[1] && res[1] == res[2] { format!("{}", res[0]) } else { format!("{res:?}") };
        write!(f, "auto: {}@{res} of {} candidates, ", self.spec.kind, self.candidates)?;
        if self.global_ns.is_nan() {
            write!(f, "uniform grids only (extreme voxels: the global majorant would explode)")?;
        } else {
            write!(
                f,
                "predicted {:.2}x the global majorant's tracking speed",
                self.global_ns / self.predicted_ns
            )?;
        }
        match self.pilots {
            PilotSummary::Synthetic => Ok(()),
            PilotSummary::World { paths, flights, shadow } => write!(
                f,
                " on the world's pilot paths ({paths} paths: {flights} flights, {shadow} shadow rays)"
            ),
        }
    }
}

/// Whether `field` holds extreme voxels ([`crate::majorant::grid`]'s module docs): then only
/// the uniform grids, which refine their extreme cells along the ray, keep flights bounded —
/// the global majorant and the adaptive partition would take the speck's τ as their bound —
/// and only with bounds that follow the age: under a law whose σ saturates in τ (davis:
/// σ ≤ a/s), an age-free bound of 10³⁸ stays 10³⁸ however finely the speck is resolved.
pub fn has_extreme_voxels(field: &DensityField) -> bool {
    MajorantGrid::new(field, crate::majorant::DEFAULT_GRID_RES).extreme_cells().is_some()
}

/// The candidates for `field`: the global majorant, and grids up to the density grid's own
/// resolution (finer cells cannot bound tighter than the voxels they read); only the uniform
/// grids if the field has extreme voxels.
pub fn candidates(field: &DensityField) -> Vec<MajorantSpec> {
    let all = all_candidates(field);
    if has_extreme_voxels(field) {
        let uniform = [MajorantKind::GridBDirect, MajorantKind::GridAge];
        return all.into_iter().filter(|s| uniform.contains(&s.kind)).collect();
    }
    all
}

fn all_candidates(field: &DensityField) -> Vec<MajorantSpec> {
    let limit = field.voxel_res().into_iter().max().unwrap_or(1);
    let mut v = vec![MajorantSpec::new(MajorantKind::Global), MajorantSpec::new(MajorantKind::GlobalAge)];
    for r in [4, 8, 16, 32, 64] {
        if r > 2 * limit {
            break;
        }
        for kind in [MajorantKind::GridA, MajorantKind::GridBDirect, MajorantKind::GridAge] {
            v.push(MajorantSpec::new(kind).with_res([r; 3]));
        }
        if r <= 16 {
            v.push(MajorantSpec::new(MajorantKind::AdaptiveBDirect).with_res([r; 3]));
        }
    }
    v
}

/// The structure pilot paths are found through before any candidate is priced. Any structure
/// samples the same collisions; the global majorant is the simplest, unless extreme voxels
/// would make its flights explode.
fn reference_spec(field: &DensityField) -> MajorantSpec {
    if has_extreme_voxels(field) {
        MajorantSpec::new(MajorantKind::GridBDirect)
    } else {
        MajorantSpec::new(MajorantKind::Global)
    }
}

/// One pilot path: the camera-like ray, and if it scattered, the flight and the shadow ray from
/// the scattering point.
struct PilotPath {
    camera: Ray,
    scattered: Option<(Ray, Ray)>,
}

/// The pilot paths over `field`: camera-like rays of [`flight_workload`], their first real
/// collisions found by plain delta tracking (the distribution does not depend on the
/// structure), and two isotropic directions from each collision.
fn pilot_paths(
    field: &DensityField,
    model: FreePathModel,
    first_flight: FirstFlight,
) -> Result<Vec<PilotPath>, MediumError> {
    let global = Medium::new(field.clone(), model, first_flight, reference_spec(field))?;
    let work = flight_workload(field.bounds(), 2 * PILOT_FLIGHTS, PILOT_SEED);
    let mut stats = TrackStats::default();
    Ok(work
        .iter()
        .enumerate()
        .filter(|(_, f)| matches!(f.start, FlightStart::Uncorrelated { .. }))
        .map(|(i, f)| {
            let mut s = Sampler::new(PILOT_SEED, i as u64, 0);
            let scattered = match global.sample_flight(&f.ray, f32::INFINITY, f.start, &mut s, &mut stats) {
                FlightEvent::Collision { t, .. } => {
                    let x = f.ray.at(t);
                    let flight = Ray::new(x, sample_uniform_sphere(s.next_2d()));
                    let shadow = Ray::new(x, sample_uniform_sphere(s.next_2d()));
                    Some((flight, shadow))
                }
                FlightEvent::Escaped => None,
            };
            PilotPath { camera: f.ray, scattered }
        })
        .collect())
}

/// Chooses the structure for a medium over `field` under `model` and `first_flight`, priced on
/// synthetic pilot paths ([`Pilots::Synthetic`]).
pub fn choose(
    field: &DensityField,
    model: FreePathModel,
    first_flight: FirstFlight,
    costs: &TrackingCosts,
) -> Result<AutoChoice, MediumError> {
    choose_from(field, None, model, first_flight, costs, Pilots::Synthetic, None)
}

/// World pilots with fewer priced rays than this are too few to rank the candidates; the
/// synthetic paths are used instead (a medium that the camera's paths barely reach costs the
/// render little whatever its structure).
pub const MIN_WORLD_PILOT_RAYS: usize = 256;

/// Chooses the structure for a medium over `field` (placed in `frame`) under `model` and
/// `first_flight`, priced on `pilots`. With world pilots, the flights from the apex of `camera`
/// are left out when the medium will track them down the camera's frustum structure (any
/// pinhole camera, unless the field has extreme voxels): their cost does not depend on the
/// candidate.
pub fn choose_from(
    field: &DensityField,
    frame: Option<LocalFrame>,
    model: FreePathModel,
    first_flight: FirstFlight,
    costs: &TrackingCosts,
    pilots: Pilots<'_>,
    camera: Option<Pinhole>,
) -> Result<AutoChoice, MediumError> {
    let world = match pilots {
        Pilots::Synthetic => None,
        Pilots::World(w) => {
            let apex = camera.filter(|_| !has_extreme_voxels(field)).map(|p| p.apex);
            let rays: Vec<PilotRay> = w
                .rays
                .iter()
                .filter(|r| !(r.kind == PilotRayKind::Flight && Some(r.ray.o) == apex))
                .copied()
                .collect();
            (rays.len() >= MIN_WORLD_PILOT_RAYS).then_some((rays, w.paths))
        }
    };
    // The priced rays, and how many paths they stand for (costs are per path).
    let synthetic = if world.is_none() { pilot_paths(field, model, first_flight)? } else { Vec::new() };
    let (summary, paths) = match &world {
        Some((rays, paths)) => {
            let flights = rays.iter().filter(|r| r.kind == PilotRayKind::Flight).count();
            let shadow = rays.len() - flights;
            (PilotSummary::World { paths: *paths, flights, shadow }, (*paths).max(1))
        }
        None => (PilotSummary::Synthetic, synthetic.len()),
    };
    let budget = (MAX_MEMORY_SHARE * field.bytes() as f64).max(64.0 * 1024.0);
    let mut best: Option<(f64, MajorantSpec)> = None;
    let (mut global_ns, mut priced) = (f64::NAN, 0);
    for spec in candidates(field) {
        // Tracked as `auto` tracks: shadow rays by residual ratio tracking through the candidate
        // itself, whose per-cell minima count towards its memory.
        let medium = Medium::new(field.clone(), model, first_flight, spec)?
            .with_tracking(TrackingOptions::default_for(MajorantKind::Auto));
        if medium.majorant().bytes() as f64 > budget {
            continue;
        }
        let mut stats = TrackStats::default();
        match &world {
            Some((rays, _)) => track_world(&medium.placed(frame), rays, &mut stats),
            None => track_synthetic(&medium, &synthetic, &mut stats),
        }
        // Price per pilot path: a flight's fixed cost for each flight and shadow ray.
        let calls = stats.flights + stats.transmittance_calls;
        let ns = costs.per_flight(calls, stats.segments, stats.tentative_collisions, spec.kind)
            * calls as f64
            / paths as f64;
        priced += 1;
        if spec.kind == MajorantKind::Global {
            global_ns = ns;
        }
        if best.is_none_or(|(b, _)| ns < b) {
            best = Some((ns, spec));
        }
    }
    let (predicted_ns, spec) = best.expect("the global majorant or a uniform grid is always a candidate");
    Ok(AutoChoice { spec, predicted_ns, global_ns, candidates: priced, pilots: summary })
}

/// The synthetic pilot paths through `medium`: the camera-like flight, and from its collision
/// the flight and the shadow ray.
fn track_synthetic(medium: &Medium, paths: &[PilotPath], stats: &mut TrackStats) {
    for (i, p) in paths.iter().enumerate() {
        let mut s = Sampler::new(PILOT_SEED, i as u64, 1);
        medium.sample_flight(&p.camera, f32::INFINITY, FlightStart::Uncorrelated { s0: 0.0 }, &mut s, stats);
        if let Some((flight, shadow)) = &p.scattered {
            let start = FlightStart::Scattered { s0: 0.0 };
            medium.sample_flight(flight, f32::INFINITY, start, &mut s, stats);
            medium.transmittance(shadow, f32::INFINITY, start, &mut s, stats);
        }
    }
}

/// The world's pilot rays through `medium` (placed as the medium is), each over its stretch
/// and from its own start, with its own random stream.
fn track_world(medium: &Medium, rays: &[PilotRay], stats: &mut TrackStats) {
    for (i, r) in rays.iter().enumerate() {
        let mut s = Sampler::new(PILOT_SEED, i as u64, 2);
        match r.kind {
            PilotRayKind::Flight => {
                medium.sample_flight_between(&r.ray, r.t_min, r.t_max, r.start, &mut s, stats, || {});
            }
            PilotRayKind::Shadow => {
                medium.transmittance_between(&r.ray, r.t_min, r.t_max, r.start, &mut s, stats);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::{Lookup, OctaveMedium, OctaveNoise};
    use crate::geometry::{Aabb, Vec3};

    fn noise(e: f32, k: f32) -> DensityField {
        let m = OctaveMedium { k, e, res: [24; 3], noise: OctaveNoise { seed: 3, ..Default::default() } };
        m.build(Aabb::new(Vec3::splat(-1.0), Vec3::ONE), Lookup::Trilinear).unwrap()
    }

    #[test]
    fn the_choice_is_reproducible_and_no_worse_than_global() {
        for (e, k) in [(1.0, 5.0), (10.0, 20.0)] {
            let f = noise(e, k);
            let a = choose(&f, FreePathModel::Gamma2, FirstFlight::Reciprocal, &TrackingCosts::default())
                .unwrap();
            let b = choose(&f, FreePathModel::Gamma2, FirstFlight::Reciprocal, &TrackingCosts::default())
                .unwrap();
            assert_eq!(a, b, "the choice depends on counters only");
            assert!(a.predicted_ns <= a.global_ns, "{a}");
            assert!(a.candidates >= 5, "{a}");
            let m = Medium::new(f.clone(), FreePathModel::Gamma2, FirstFlight::Reciprocal, a.spec).unwrap();
            assert!(m.majorant().bytes() as f64 <= (MAX_MEMORY_SHARE * f.bytes() as f64).max(64.0 * 1024.0));
        }
    }

    #[test]
    fn contrast_is_worth_a_partition_and_costs_decide() {
        let f = noise(10.0, 20.0);
        let c =
            choose(&f, FreePathModel::Gamma2, FirstFlight::Reciprocal, &TrackingCosts::default()).unwrap();
        assert_ne!(c.spec.kind, MajorantKind::Global, "{c}");
        // If collisions cost nothing, crossings are all that is left: the global majorant wins.
        let free = TrackingCosts { collision: 0.0, age_collision: 0.0, ..TrackingCosts::default() };
        let c = choose(&f, FreePathModel::Gamma2, FirstFlight::Reciprocal, &free).unwrap();
        assert!(matches!(c.spec.kind, MajorantKind::Global | MajorantKind::GlobalAge), "{c}");
    }

    #[test]
    fn a_medium_built_with_auto_says_what_it_chose() {
        let f = noise(5.0, 10.0);
        let m =
            Medium::new(f, FreePathModel::Gamma2, FirstFlight::Entry, MajorantSpec::new(MajorantKind::Auto))
                .unwrap();
        let choice = m.auto_choice().expect("auto was asked for");
        assert_eq!(m.majorant().kind(), choice.spec.kind);
        assert!(choice.to_string().starts_with("auto: "));
        // Its shadow rays are residual-ratio-tracked through the chosen structure, which keeps
        // per-cell minima for that; a named structure's are not.
        assert!(m.tracking().residual);
        let grid = MajorantSpec::new(choice.spec.kind).with_res(choice.spec.res);
        let named = Medium::new(m.field().clone(), FreePathModel::Gamma2, FirstFlight::Entry, grid).unwrap();
        assert!(!named.tracking().residual);
        if matches!(choice.spec.kind, MajorantKind::GridA | MajorantKind::GridBDirect) {
            assert!(m.majorant().bytes() > named.majorant().bytes(), "the minima take memory");
            // Told to track shadow rays plainly, it frees them.
            let plain = m.clone().with_tracking(TrackingOptions::default());
            assert_eq!(plain.majorant().bytes(), named.majorant().bytes());
        }
    }

    /// World pilots: priced as given, the camera's flights left out where its frustum structure
    /// will take them, and the synthetic paths when too few rays are left.
    #[test]
    fn world_pilots_are_priced_without_the_camera_flights_or_not_at_all() {
        use crate::camera::{Camera, Projection};
        use crate::tracking::{PilotRay, WorldPilots};
        let f = noise(5.0, 10.0);
        let camera = Camera::look_at(
            Vec3::new(0.0, 0.0, 4.0),
            Vec3::ZERO,
            Vec3::Y,
            Projection::Perspective { fov_deg: 40.0 },
            8,
            8,
        )
        .unwrap();
        let apex = camera.position();
        let mut s = Sampler::new(9, 0, 0);
        let mut rays = Vec::new();
        for i in 0..2 * MIN_WORLD_PILOT_RAYS {
            let inside = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - Vec3::ONE;
            let d = sample_uniform_sphere(s.next_2d());
            let (ray, start, kind) = match i % 3 {
                0 => (
                    Ray::new(apex, inside - apex),
                    FlightStart::Uncorrelated { s0: 0.0 },
                    PilotRayKind::Flight,
                ),
                1 => (Ray::new(inside, d), FlightStart::Scattered { s0: 0.0 }, PilotRayKind::Flight),
                _ => (Ray::new(inside, d), FlightStart::Scattered { s0: 0.0 }, PilotRayKind::Shadow),
            };
            rays.push(PilotRay { ray, t_min: 0.0, t_max: 0.5 + s.next_f32(), start, kind });
        }
        let (model, ff, costs) = (FreePathModel::Gamma2, FirstFlight::Reciprocal, TrackingCosts::default());
        let world = WorldPilots { rays: rays.clone(), paths: 100 };
        let choose_on = |w: &WorldPilots, camera: Option<Pinhole>| {
            choose_from(&f, None, model, ff, &costs, Pilots::World(w), camera).unwrap()
        };
        let a = choose_on(&world, camera.pinhole());
        assert_eq!(a, choose_on(&world, camera.pinhole()), "reproducible");
        let camera_flights = rays.iter().filter(|r| r.ray.o == apex).count();
        let shadow = rays.iter().filter(|r| r.kind == PilotRayKind::Shadow).count();
        let flights = rays.len() - camera_flights - shadow;
        assert_eq!(a.pilots, PilotSummary::World { paths: 100, flights, shadow }, "{a}");
        // Without a pinhole camera (an orthographic one) every flight is priced.
        let all = choose_on(&world, None);
        assert_eq!(all.pilots, PilotSummary::World { paths: 100, flights: flights + camera_flights, shadow });
        // Too few rays: the synthetic paths, as for a medium outside a world.
        let few = WorldPilots { rays: rays[..MIN_WORLD_PILOT_RAYS / 2].to_vec(), paths: 5 };
        let synthetic = choose(&f, model, ff, &costs).unwrap();
        assert_eq!(choose_on(&few, camera.pinhole()), synthetic);
        assert_eq!(synthetic.pilots, PilotSummary::Synthetic);
    }
}
