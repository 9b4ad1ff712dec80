//! Free-path distributions: every model × start × majorant structure, against analytic CDFs
//! (constant τ) and independent references (nearest: closed form per voxel; trilinear:
//! adaptive quadrature). One-sample KS of the probability integral transform; Šidák-corrected
//! at a family-wise false-alarm rate of 1%; p-values are printed.

use kiri::density::{DensityField, Lookup};
use kiri::free_path::{FirstFlight, Gamma2};
use kiri::geometry::{Ray, Vec3};
use kiri::majorant::{MajorantKind, MajorantSegment, MajorantStructure};
use kiri::sampler::Sampler;
use kiri::stats::{TestFamily, ks_test};
use kiri::tracking::{FlightEvent, FlightSpan, FlightStart, TrackStats, delta_track};

use crate::common::{self, MODELS, flight_ks_p, medium, starts, test_box, test_rays};

const N: u64 = 20_000;
const FAMILY_ALPHA: f64 = 0.01;

#[test]
fn constant_tau_every_model_convention_and_structure() {
    let field = DensityField::constant(test_box(), 2.5).unwrap();
    let rays = [Ray::new(Vec3::new(0.2, 0.5, 0.6), Vec3::new(0.3, 0.2, 1.0)), test_rays()[1]];
    let mut cases = Vec::new();
    for model in MODELS {
        for ff in FirstFlight::ALL {
            for kind in MajorantKind::ALL {
                for start in starts() {
                    // The convention only matters for uncorrelated starts: sweep it there.
                    if matches!(start, FlightStart::Scattered { .. }) && ff != FirstFlight::Reciprocal {
                        continue;
                    }
                    let ray =
                        if matches!(start, FlightStart::Uncorrelated { .. }) { rays[1] } else { rays[0] };
                    cases.push((model, ff, kind, start, ray));
                }
            }
        }
    }
    let mut family = TestFamily::new(FAMILY_ALPHA, cases.len());
    for (i, (model, ff, kind, start, ray)) in cases.into_iter().enumerate() {
        let m = medium(&field, model, ff, kind);
        let (p, stats) = flight_ks_p(&m, &ray, start, N, 100 + i as u64);
        assert_eq!(stats.majorant_violations, 0);
        family.check(&format!("constant {} {} {kind} {start:?}", model, ff), p);
    }
    family.finish();
}

fn heterogeneous(lookup: Lookup) {
    let field = common::noise_field(lookup);
    let mut cases = Vec::new();
    for model in MODELS {
        for kind in MajorantKind::ALL {
            for (r, ray) in test_rays().into_iter().enumerate() {
                for start in starts() {
                    cases.push((model, kind, r, ray, start));
                }
            }
        }
    }
    let mut family = TestFamily::new(FAMILY_ALPHA, cases.len());
    for (i, (model, kind, r, ray, start)) in cases.into_iter().enumerate() {
        let m = medium(&field, model, FirstFlight::Reciprocal, kind);
        let (p, stats) = flight_ks_p(&m, &ray, start, N, 5000 + i as u64);
        assert_eq!(stats.majorant_violations, 0, "{kind} violated its bound");
        family.check(&format!("{} {} {kind} ray{r} {start:?}", lookup, model), p);
    }
    family.finish();
}

#[test]
fn nearest_grid_against_closed_form_per_voxel() {
    heterogeneous(Lookup::Nearest);
}

#[test]
fn trilinear_grid_against_adaptive_quadrature() {
    heterogeneous(Lookup::Trilinear);
}

#[test]
fn every_first_flight_convention_through_a_grid() {
    let field = common::noise_field(Lookup::Trilinear);
    let ray = test_rays()[1];
    let mut family =
        TestFamily::new(FAMILY_ALPHA, MODELS.len() * FirstFlight::ALL.len() * MajorantKind::ALL.len());
    for model in MODELS {
        for ff in FirstFlight::ALL {
            for kind in MajorantKind::ALL {
                let m = medium(&field, model, ff, kind);
                let (p, _) = flight_ks_p(&m, &ray, FlightStart::Uncorrelated { s0: 0.0 }, N, 9000);
                family.check(&format!("{} {} {kind}", model, ff), p);
            }
        }
    }
    family.finish();
}

/// Method B bounded by the age at a segment's *near* end under-bounds an increasing law.
struct NearEndMethodB(kiri::majorant::MajorantGrid);

impl MajorantStructure for NearEndMethodB {
    type Segments<'a, L: kiri::free_path::ExtinctionLaw + 'a> = std::vec::IntoIter<MajorantSegment>;
    fn segments<'a, L: kiri::free_path::ExtinctionLaw + 'a>(
        &'a self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        law: L,
        s_offset: f32,
    ) -> Self::Segments<'a, L> {
        let g = &self.0;
        kiri::majorant::Dda::new(&g.bounds(), g.res(), ray, t_min, t_max)
            .map(|(a, b, c)| {
                let tau = g.tau_max()[c];
                MajorantSegment { t_min: a, t_max: b, sigma_maj: law.sigma(tau, s_offset + a), tau_max: tau }
            })
            .collect::<Vec<_>>()
            .into_iter()
    }
    fn bytes(&self) -> usize {
        0
    }
}

/// The harness must be able to fail: method B bounded at the segment's near end (too low for a
/// law increasing in s) is caught as biased.
#[test]
fn near_end_method_b_is_caught_as_biased() {
    let field = DensityField::constant(test_box(), 4.0).unwrap();
    let grid = kiri::majorant::MajorantGrid::new(&field, [3, 3, 3]);
    let biased = NearEndMethodB(grid);
    let ray = Ray::new(Vec3::new(-0.4, 0.1, 0.3), Vec3::new(1.0, 0.8, 0.7));
    let (t0, t1) = field.bounds().intersect(&ray, 0.0, f32::INFINITY).unwrap();
    let od = common::reference::OpticalDepth::new(&field, kiri::free_path::Law::Gamma2, ray, t0, t1, -t0);
    let f = kiri::density::ConstantTau { tau: 4.0 };
    let mut stats = TrackStats::default();
    let mut u: Vec<f64> = (0..N)
        .map(|i| {
            let mut s = Sampler::new(1, i, 0);
            let span = FlightSpan { ray, t_min: t0, t_max: t1, s_offset: -t0 };
            match delta_track::<false, _, _, _>(Gamma2, &f, &biased, &span, &mut s, &mut stats) {
                FlightEvent::Collision { t, .. } => od.cdf(t as f64),
                FlightEvent::Escaped => {
                    od.cdf(od.t1) + Sampler::new(2, i, 0).next_f32() as f64 * (1.0 - od.cdf(od.t1))
                }
            }
        })
        .collect();
    let p = ks_test(&mut u, |x| x.clamp(0.0, 1.0)).p_value;
    eprintln!("near-end method B: p = {p:.3e}, violations = {}", stats.majorant_violations);
    assert!(stats.majorant_violations > 0, "the violation counter must see the under-bound");
    assert!(p < 1e-6, "a biased tracker must fail the KS test (p = {p})");
}

/// Two-stage thinning settles a tentative collision from the pointwise bound only where a
/// lookup would have given the same answer, from the same random number: every flight must
/// end at the very same event, bit for bit, with fewer lookups — for every law, structure,
/// start and lookup mode. (Identical events imply the same distribution, so the KS tests
/// above cover the two-stage trackers too.)
#[test]
fn two_stage_flights_are_identical_with_fewer_lookups() {
    let fields = [
        DensityField::constant(test_box(), 2.0).unwrap(),
        common::noise_field(Lookup::Nearest),
        common::noise_field(Lookup::Trilinear),
    ];
    let mut saved = 0u64;
    for field in &fields {
        for model in MODELS {
            for ff in FirstFlight::ALL {
                for kind in MajorantKind::ALL {
                    let one = common::staged_medium(field, model, ff, kind, false);
                    let two = common::staged_medium(field, model, ff, kind, true);
                    let (mut st1, mut st2) = (TrackStats::default(), TrackStats::default());
                    for (r, ray) in test_rays().iter().enumerate() {
                        for start in starts() {
                            for j in 0..2000 {
                                let mut s1 = Sampler::new(r as u64, j, 11);
                                let mut s2 = Sampler::new(r as u64, j, 11);
                                let e1 = one.sample_flight(ray, f32::INFINITY, start, &mut s1, &mut st1);
                                let e2 = two.sample_flight(ray, f32::INFINITY, start, &mut s2, &mut st2);
                                assert_eq!(e1, e2, "{} {} {kind} ray{r} {start:?} path {j}", model, ff);
                            }
                        }
                    }
                    assert_eq!((st1.majorant_violations, st2.majorant_violations), (0, 0));
                    assert_eq!(st1.tentative_collisions, st2.tentative_collisions);
                    assert_eq!(st1.real_collisions, st2.real_collisions);
                    assert!(st2.lookups <= st1.lookups, "{kind}: {} > {}", st2.lookups, st1.lookups);
                    saved += st1.lookups - st2.lookups;
                }
            }
        }
    }
    // Under the age-dependent laws most early tentative collisions need no lookup.
    assert!(saved > 0, "two-stage thinning never skipped a lookup");
}
