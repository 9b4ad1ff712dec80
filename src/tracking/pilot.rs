//! A reproducible set of pilot flights — for `auto`'s choice of structure, `kiri bench-flights`
//! and the criterion bench: half are
//! flights after a scattering event (s₀ = 0) between two uniformly random points of the
//! medium's box, half are camera-like first flights from a uniformly random point of a sphere
//! around the box (radius 1.5 diagonals) towards a uniformly random point inside it.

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
