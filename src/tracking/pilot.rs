//! Pilot rays. [`flight_workload`]: a reproducible synthetic set of flights — for `auto`'s
//! choice where there is no world, `kiri bench-flights` and the criterion bench: half are
//! flights after a scattering event (s₀ = 0) between two uniformly random points of the
//! medium's box, half are camera-like first flights from a uniformly random point of a sphere
//! around the box (radius 1.5 diagonals) towards a uniformly random point inside it.
//! [`WorldPilots`]: the rays a render of a world tracks through one medium, as plain data
//! (recorded by the integrator layer, `integrator::pilots`), for `auto` to price its
//! candidates on ([`Pilots`]).

use super::FlightStart;
use crate::geometry::{Aabb, Ray, Vec3};
use crate::sampler::Sampler;
use crate::sampling::sample_uniform_sphere;

/// One flight of a workload.
#[derive(Clone, Copy, Debug)]
pub struct WorkloadFlight {
    /// The ray.
    pub ray: Ray,
    /// How it starts.
    pub start: FlightStart,
}

/// `n` flights over `bounds`, half from inside (scattered) and half from outside (first
/// flights), deterministic in `seed`.
pub fn flight_workload(bounds: Aabb, n: usize, seed: u64) -> Vec<WorkloadFlight> {
    (0..n)
        .map(|i| {
            let mut s = Sampler::new(seed, i as u64, 0);
            let mut inside =
                || bounds.min + bounds.extent() * Vec3::new(s.next_f32(), s.next_f32(), s.next_f32());
            let target = inside();
            if i % 2 == 0 {
                let o = inside();
                WorkloadFlight {
                    ray: Ray::new(o, target - o + Vec3::splat(1e-6)),
                    start: FlightStart::Scattered { s0: 0.0 },
                }
            } else {
                let mut s = Sampler::new(seed, i as u64, 1);
                let d = sample_uniform_sphere(s.next_2d());
                let dir = Vec3::new(d.x, d.z, d.y);
                let centre = 0.5 * (bounds.min + bounds.max);
                let o = centre + dir * bounds.diagonal() * 1.5;
                WorkloadFlight { ray: Ray::new(o, target - o), start: FlightStart::Uncorrelated { s0: 0.0 } }
            }
        })
        .collect()
}

/// What a world pilot ray is to the medium it crosses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PilotRayKind {
    /// A free flight, delta-tracked to its first real collision.
    Flight,
    /// A shadow ray's piece, whose transmittance is ratio-tracked.
    Shadow,
}

/// One stretch of a ray that a render tracks through a medium: a free flight or a shadow ray's
/// piece, as the integrator hands it to the medium — world-space ray, the stretch
/// `[t_min, t_max]` (`t_max` the next surface along it, ∞ where the medium's own box exit is that
/// surface), and how it starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PilotRay {
    /// The ray, in the world.
    pub ray: Ray,
    /// Where the stretch starts along it (past an index-matched surface a camera ray crossed).
    pub t_min: f32,
    /// The next surface hit.
    pub t_max: f32,
    /// How a flight starts there (its law and age reference).
    pub start: FlightStart,
    /// A flight or a shadow ray.
    pub kind: PilotRayKind,
}

/// The rays a few seeded paths of a render tracked through one medium.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WorldPilots {
    /// The flights and shadow-ray pieces, path by path.
    pub rays: Vec<PilotRay>,
    /// The paths they came from (those that reached the medium).
    pub paths: usize,
}

impl WorldPilots {
    /// How many of the rays are free flights.
    pub fn flights(&self) -> usize {
        self.rays.iter().filter(|r| r.kind == PilotRayKind::Flight).count()
    }
}

/// Where `auto`'s pilot paths come from.
#[derive(Clone, Copy, Debug)]
pub enum Pilots<'a> {
    /// [`flight_workload`]'s camera-like rays around the medium's box and one scattering each
    /// (no surfaces: for a medium studied alone, and any caller without a world).
    Synthetic,
    /// The rays a render of the world tracks through this medium.
    World(&'a WorldPilots),
}
