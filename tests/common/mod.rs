//! Shared references and helpers for the statistical tests.

pub mod alloc;
pub mod fuzz;
pub mod mutate;
pub mod reference;

use kiri::density::{DensityField, Lookup, OctaveMedium, OctaveNoise};
use kiri::free_path::{FirstFlight, FreePathModel};
use kiri::geometry::{Aabb, Vec3};
use kiri::majorant::{MajorantKind, MajorantSpec};
use kiri::tracking::{Medium, TrackingOptions};

/// The models every test sweeps: the classic one, the seed's, and the clustered family.
pub const MODELS: [FreePathModel; 3] =
    [FreePathModel::Exponential, FreePathModel::Gamma2, FreePathModel::Davis { a: 2.5 }];

/// A medium over `field` with a structure of kind `kind` at a resolution that is *not* aligned
/// with the density grid (so cells straddle voxels, the harder case for bounds).
pub fn medium(field: &DensityField, model: FreePathModel, ff: FirstFlight, kind: MajorantKind) -> Medium {
    staged_medium(field, model, ff, kind, false)
}

/// [`medium`] with two-stage thinning on or off.
pub fn staged_medium(
    field: &DensityField,
    model: FreePathModel,
    ff: FirstFlight,
    kind: MajorantKind,
    two_stage: bool,
) -> Medium {
    let spec = MajorantSpec::new(kind).with_res([5, 7, 6]);
    Medium::new(field.clone(), model, ff, spec)
        .unwrap()
        .with_tracking(TrackingOptions { two_stage, residual: false })
}

/// A small, contrasted octave-noise field (E = 3, K = 6) over a non-unit box.
pub fn noise_field(lookup: Lookup) -> DensityField {
    let m = OctaveMedium {
        k: 6.0,
        e: 3.0,
        res: [12, 10, 14],
        noise: OctaveNoise { seed: 7, ..Default::default() },
    };
    m.build(test_box(), lookup).unwrap()
}

/// The box the heterogeneous tests use.
pub fn test_box() -> Aabb {
    Aabb::new(Vec3::new(-0.5, 0.0, 0.2), Vec3::new(1.0, 1.2, 1.4))
}

use kiri::sampler::Sampler;
use kiri::stats::ks_test;
use kiri::tracking::{FlightEvent, FlightStart, TrackStats};
use reference::OpticalDepth;

/// Rays the heterogeneous tests shoot: one from a scattering point inside, oblique; one from a
/// camera outside; one axis-parallel with a −0.0 component, grazing a voxel-centre plane.
pub fn test_rays() -> Vec<kiri::geometry::Ray> {
    use kiri::geometry::Ray;
    vec![
        Ray::new(Vec3::new(0.1, 0.3, 0.5), Vec3::new(0.6, 0.5, 0.7)),
        Ray::new(Vec3::new(-2.0, 1.9, 2.5), Vec3::new(1.4, -1.0, -0.9)),
        Ray { o: Vec3::new(-0.5, 0.66, 0.8), d: Vec3::new(1.0, -0.0, 0.0) },
    ]
}

/// The starts every flight test sweeps.
pub fn starts() -> [FlightStart; 3] {
    [
        FlightStart::Scattered { s0: 0.0 },
        FlightStart::Scattered { s0: 0.4 },
        FlightStart::Uncorrelated { s0: 0.0 },
    ]
}

/// Samples `n` flights along `ray` and returns the KS p-value of their probability integral
/// transform against the reference CDF (escapes are spread uniformly over the escape mass,
/// the randomized PIT, so the transformed sample is exactly Uniform(0, 1) under the null).
pub fn flight_ks_p(
    medium: &Medium,
    ray: &kiri::geometry::Ray,
    start: FlightStart,
    n: u64,
    seed: u64,
) -> (f64, TrackStats) {
    let (t0, t1) = medium.field().bounds().intersect(ray, 0.0, f32::INFINITY).expect("test rays hit the box");
    let (law, s_offset) = medium.flight_law(start, t0);
    let od = OpticalDepth::new(medium.field(), law, *ray, t0, t1, s_offset);
    let escape_cdf = od.cdf(od.t1);
    let mut stats = TrackStats::default();
    let mut u: Vec<f64> = (0..n)
        .map(|i| {
            let mut sampler = Sampler::new(seed, i, 0);
            match medium.sample_flight(ray, f32::INFINITY, start, &mut sampler, &mut stats) {
                FlightEvent::Collision { t, s } => {
                    assert!((s - (s_offset + t)).abs() <= 1e-5 * (1.0 + s.abs()), "age must be s_offset + t");
                    od.cdf(t as f64)
                }
                FlightEvent::Escaped => {
                    let v = Sampler::new(seed ^ 0x5eed, i, 1).next_f32() as f64;
                    escape_cdf + v * (1.0 - escape_cdf)
                }
            }
        })
        .collect();
    (ks_test(&mut u, |x| x.clamp(0.0, 1.0)).p_value, stats)
}
