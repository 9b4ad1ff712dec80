//! Flights and shadow rays under Bitterli et al. 2018's framework ([`Family`]): regular
//! tracking with exact per-cell integration of the optical depth.
//!
//! A flight draws its free optical depth d from the family — T_sm from a surface or the camera
//! ([`FlightStart::Uncorrelated`]), T_mm from a real scattering event
//! ([`FlightStart::Scattered`]) — and walks the ray's pieces of constant σ_t, accumulating
//! ∫σ_t dt in f64 until it reaches d: the collision is where it does, in closed form inside the
//! piece; a flight whose whole span holds less than d reaches its end. A shadow ray's piece
//! evaluates the family's survival of the exact optical depth of its span, T_ss or T_ms by how
//! it starts (it ends at a surface or light, which is uncorrelated).
//!
//! **Why this and not delta tracking.** The flight's distribution in t is
//! P(t′ > t) = T(Λ(t)) with Λ(t) = ∫σ_t: its hazard σ_t(t) h(Λ(t)) depends on the depth
//! already accumulated, which delta tracking never knows, and a shadow ray needs T(Λ), a
//! non-linear function of Λ, for which an unbiased estimate of Λ or of e^{−Λ} gives no
//! unbiased estimate without a debiasing series. Where Λ is exact, both are exact: the sampled
//! t has the distribution of Λ⁻¹(d) (Λ is continuous and non-decreasing along the ray) and the
//! shadow ray's T(Λ) is the survival itself, so images are unbiased and shadow rays are free of
//! estimator noise. Λ is exact for the fields whose σ_t is constant on the cells a DDA walks:
//! a constant field and a voxel grid read with `nearest` lookup (Tungsten's homogeneous medium,
//! and a piecewise-constant voxel medium). Trilinear and sparse grids are refused by
//! [`check_field`] rather than ray-marched with a bias; integrating the trilinear cubic along
//! each cell exactly is the way to add them.
//!
//! A flight's memory is the optical depth since its start; the `s0` of a [`FlightStart`] (an
//! age, the seed framework's memory) is not used here: Kiri's integrators always start flights
//! at s0 = 0.

use crate::density::DensityField;
use crate::density::Lookup;
use crate::density::field::DensitySource;
use crate::free_path::{Family, FlightEnd};
use crate::majorant::Dda;
use crate::sampler::Sampler;

use super::traverse::FlightSpan;
use super::{FlightEvent, FlightStart, TrackStats};

/// Why a medium cannot use the optical-depth framework.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OpticalDepthError {
    /// The family's parameters.
    #[error(transparent)]
    Family(#[from] crate::free_path::FamilyError),
    /// A field whose optical depth Kiri does not integrate exactly.
    #[error(
        "the optical-depth framework integrates σ_t exactly on constant fields and on voxel grids \
         read with lookup = \"nearest\"; this medium's density is {0}"
    )]
    Field(&'static str),
}

/// Checks that the optical depth of `field` along rays is integrated exactly here.
pub fn check_field(field: &DensityField) -> Result<(), OpticalDepthError> {
    match field.source() {
        DensitySource::Constant(_) => Ok(()),
        DensitySource::Grid { lookup: Lookup::Nearest, .. } => Ok(()),
        DensitySource::Grid { lookup: Lookup::Trilinear, .. } => {
            Err(OpticalDepthError::Field("a trilinear grid"))
        }
        DensitySource::Sparse { .. } => Err(OpticalDepthError::Field("a sparse (.vdb) grid")),
    }
}

/// Which end of the family a flight or shadow ray starting as `start` uses.
#[inline]
pub fn flight_end(start: FlightStart) -> FlightEnd {
    match start {
        FlightStart::Scattered { .. } => FlightEnd::Medium,
        FlightStart::Uncorrelated { .. } => FlightEnd::Surface,
    }
}

/// Calls `piece(t0, t1, σ_t)` for each piece of `span` on which σ_t is constant, in order,
/// until it returns true (found); returns whether one did.
#[inline]
fn walk(
    field: &DensityField,
    span: &FlightSpan,
    stats: &mut TrackStats,
    mut piece: impl FnMut(f32, f32, f32) -> bool,
) -> bool {
    match field.source() {
        DensitySource::Constant(v) => {
            stats.segments += 1;
            piece(span.t_min, span.t_max, field.scale() * v)
        }
        DensitySource::Grid { grid, .. } => {
            let data = grid.data();
            let scale = field.scale();
            for (t0, t1, cell) in Dda::new(&field.bounds(), grid.res(), &span.ray, span.t_min, span.t_max) {
                stats.segments += 1;
                stats.lookups += 1;
                if piece(t0, t1, scale * data[cell]) {
                    return true;
                }
            }
            false
        }
        DensitySource::Sparse { .. } => unreachable!("refused by check_field"),
    }
}

/// The optical depth ∫σ_t dt over `span`, exact for the fields [`check_field`] accepts.
pub fn optical_depth(field: &DensityField, span: &FlightSpan, stats: &mut TrackStats) -> f64 {
    let mut depth = 0.0f64;
    walk(field, span, stats, |t0, t1, sigma| {
        depth += sigma as f64 * (t1 as f64 - t0 as f64);
        false
    });
    depth
}

/// Samples the flight `span` starting as `start` (see the module doc).
pub fn sample_flight(
    family: &Family,
    field: &DensityField,
    span: &FlightSpan,
    start: FlightStart,
    sampler: &mut Sampler,
    stats: &mut TrackStats,
) -> FlightEvent {
    stats.flights += 1;
    let d = family.sample(flight_end(start), sampler.next_2d());
    let mut depth = 0.0f64;
    let mut hit = f32::NAN;
    let found = walk(field, span, stats, |t0, t1, sigma| {
        let piece = sigma as f64 * (t1 as f64 - t0 as f64);
        if depth + piece > d {
            // Inside this piece, where the depth left is used up at the rate σ_t > 0.
            let t = t0 as f64 + (d - depth) / sigma as f64;
            hit = (t as f32).clamp(t0, t1);
            return true;
        }
        depth += piece;
        false
    });
    if found {
        stats.real_collisions += 1;
        FlightEvent::Collision { t: hit, s: hit - span.t_min }
    } else {
        FlightEvent::Escaped
    }
}

/// The survival of the shadow-ray piece `span` starting as `start`: T_ss or T_ms of its exact
/// optical depth (no random numbers are used).
pub fn transmittance(
    family: &Family,
    field: &DensityField,
    span: &FlightSpan,
    start: FlightStart,
    stats: &mut TrackStats,
) -> f32 {
    stats.transmittance_calls += 1;
    family.survival(flight_end(start), optical_depth(field, span, stats)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::VoxelGrid;
    use crate::free_path::optical_depth::tests::{every_family, pit};
    use crate::free_path::{FirstFlight, FreePathModel};
    use crate::geometry::{Aabb, Ray, Vec3};
    use crate::majorant::{MajorantKind, MajorantSpec};
    use crate::stats::{TestFamily, ks_test};
    use crate::tracking::Medium;

    fn medium(field: DensityField, family: Family) -> Medium {
        Medium::new(
            field,
            FreePathModel::Exponential,
            FirstFlight::Reciprocal,
            MajorantSpec::new(MajorantKind::Global),
        )
        .unwrap()
        .with_family(family)
        .unwrap()
    }

    /// A 4³ piecewise-constant field with empty and dense cells, and an oblique ray through it.
    fn blocky() -> (DensityField, Ray) {
        let data: Vec<f32> = (0..64).map(|i| [0.0, 0.3, 1.7, 0.9, 0.05][(i * 7 + i / 5) % 5]).collect();
        let grid = VoxelGrid::new([4, 4, 4], data).unwrap();
        let bounds = Aabb::new(Vec3::ZERO, Vec3::new(2.0, 1.0, 1.5));
        let field = DensityField::grid(bounds, 1.3, grid, Lookup::Nearest).unwrap();
        let ray = Ray::new(Vec3::new(-0.5, 0.1, 0.2), Vec3::new(1.0, 0.35, 0.4).normalize());
        (field, ray)
    }

    /// Λ(t) along `ray` tabulated from point lookups (midpoint rule, independent of the DDA),
    /// for t in [0, t_end].
    fn tabulate(field: &DensityField, ray: &Ray, t_end: f32) -> impl Fn(f64) -> f64 {
        let n = 1_000_000;
        let h = t_end as f64 / n as f64;
        let mut acc = vec![0.0f64; n + 1];
        for i in 0..n {
            let p = ray.at(((i as f64 + 0.5) * h) as f32);
            let inside = field.bounds().contains(p);
            acc[i + 1] = acc[i] + if inside { field.tau(p) as f64 * h } else { 0.0 };
        }
        move |t: f64| {
            let x = (t / h).clamp(0.0, n as f64);
            let i = (x as usize).min(n - 1);
            acc[i] + (acc[i + 1] - acc[i]) * (x - i as f64)
        }
    }

    /// KS of free paths for every family and both starts, through a homogeneous box and through
    /// the piecewise-constant field, by the randomized PIT of t against 1 − T(Λ(t)) with the
    /// flight's end as an atom (fixed seeds; family-wise false-alarm rate 1%, Šidák-corrected).
    #[test]
    fn free_paths_follow_the_family_of_the_optical_depth() {
        const N: usize = 20_000;
        let families = every_family();
        let (grid, grid_ray) = blocky();
        let homogeneous =
            DensityField::constant(Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0)), 0.8).unwrap();
        let cases = [
            ("homogeneous", homogeneous, Ray::new(Vec3::new(0.0, 0.0, -3.0), Vec3::Z)),
            ("blocky", grid, grid_ray),
        ];
        let mut fam = TestFamily::new(0.01, 2 * cases.len() * families.len());
        for (c, (name, field, ray)) in cases.iter().enumerate() {
            let (_, t_exit) = field.bounds().intersect(ray, 0.0, f32::INFINITY).unwrap();
            let t_max = t_exit + 0.5;
            let lambda = tabulate(field, ray, t_max);
            for (i, family) in families.iter().enumerate() {
                let m = medium(field.clone(), family.clone());
                for start in [FlightStart::Uncorrelated { s0: 0.0 }, FlightStart::Scattered { s0: 0.0 }] {
                    let end = flight_end(start);
                    let mut sampler = Sampler::new(77, (c * 100 + i) as u64, end as u64);
                    let mut stats = TrackStats::default();
                    let mut u: Vec<f64> = (0..N)
                        .map(|_| {
                            let t = match m.sample_flight(ray, t_max, start, &mut sampler, &mut stats) {
                                FlightEvent::Collision { t, .. } => t as f64,
                                FlightEvent::Escaped => t_max as f64,
                            };
                            let v = sampler.next_f32() as f64;
                            // Survival in t: T(Λ(t)) before the end, 0 at it (an escape).
                            let survival = |t: f64| {
                                if t >= t_max as f64 { 0.0 } else { family.survival(end, lambda(t)) }
                            };
                            // The atoms' window, 10⁻³ relative, is far wider than the table's
                            // error at cell faces (~4e-6 in Λ) and smears the continuous part
                            // symmetrically, by less than KS resolves at this N.
                            pit(survival, t, v, 1e-3)
                        })
                        .collect();
                    let r = ks_test(&mut u, |x| x.clamp(0.0, 1.0));
                    fam.check(
                        &format!("{name} {} {end:?} (D = {:.4})", family.name(), r.statistic),
                        r.p_value,
                    );
                    assert_eq!(stats.majorant_violations, 0);
                }
            }
        }
        fam.finish();
    }

    /// Shadow rays return the family's survival of the exact optical depth, deterministically.
    #[test]
    fn shadow_rays_are_the_survival_of_the_exact_optical_depth() {
        let (field, ray) = blocky();
        let (_, t_exit) = field.bounds().intersect(&ray, 0.0, f32::INFINITY).unwrap();
        let lambda = tabulate(&field, &ray, t_exit + 1.0);
        let mut sampler = Sampler::new(1, 2, 3);
        let mut stats = TrackStats::default();
        for family in every_family() {
            let m = medium(field.clone(), family.clone());
            for t in [0.4f32, 1.1, 1.9, t_exit + 1.0] {
                for start in [FlightStart::Uncorrelated { s0: 0.0 }, FlightStart::Scattered { s0: 0.0 }] {
                    let tr = m.transmittance(&ray, t, start, &mut sampler, &mut stats) as f64;
                    let expected = family.survival(flight_end(start), lambda(t as f64));
                    // The tabulated Λ is good to ~1e-5; a step of a Dirac family may sit there.
                    let near_step = family.is_dirac()
                        && (family.survival(flight_end(start), lambda(t as f64) * 0.999)
                            - family.survival(flight_end(start), lambda(t as f64) * 1.001))
                        .abs()
                            > 1e-3;
                    assert!(
                        near_step || (tr - expected).abs() < 1e-4,
                        "{family:?} t {t}: {tr} vs {expected}"
                    );
                }
            }
        }
        assert_eq!(stats.tentative_collisions, 0);
    }

    #[test]
    fn fields_without_exact_integration_are_refused() {
        let grid = VoxelGrid::new([2, 2, 2], vec![1.0; 8]).unwrap();
        let bounds = Aabb::new(Vec3::ZERO, Vec3::ONE);
        let field = DensityField::grid(bounds, 1.0, grid, Lookup::Trilinear).unwrap();
        let m = Medium::new(
            field,
            FreePathModel::Exponential,
            FirstFlight::Reciprocal,
            MajorantSpec::new(MajorantKind::Global),
        )
        .unwrap();
        let e = m.with_family(Family::Exponential).unwrap_err();
        assert!(e.to_string().contains("nearest"), "{e}");
    }
}
