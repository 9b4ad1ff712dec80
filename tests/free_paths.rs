//! Free-path distributions: every model × start × majorant structure, against analytic CDFs
//! (constant τ) and independent references (nearest: closed form per voxel; trilinear:
//! adaptive quadrature). One-sample KS of the probability integral transform; Šidák-corrected
//! at a family-wise false-alarm rate of 1%; p-values are printed.

use kiri::density::{DensityField, Lookup};
use kiri::free_path::{FirstFlight, Gamma2};
use kiri::geometry::{Ray, Vec3};
use kiri::majorant::{MajorantKind, MajorantSegment, MajorantStructure, SegmentBound};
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
                MajorantSegment {
                    t_min: a,
                    t_max: b,
                    sigma_maj: law.sigma(tau, s_offset + a),
                    tau_max: tau,
                    bound: SegmentBound::Constant,
                    tau_min: 0.0,
                }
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
    assert_caught("near-end method B", &field, &NearEndMethodB(grid), 1);
}

/// Tracks gamma2 flights through a constant τ = 4 field with the too-low structure `biased`
/// and requires both the violation counter and a KS test against the exact CDF to catch it.
fn assert_caught<M: kiri::majorant::MajorantStructure>(
    what: &str,
    field: &DensityField,
    biased: &M,
    seed: u64,
) {
    let ray = Ray::new(Vec3::new(-0.4, 0.1, 0.3), Vec3::new(1.0, 0.8, 0.7));
    let (t0, t1) = field.bounds().intersect(&ray, 0.0, f32::INFINITY).unwrap();
    let od = common::reference::OpticalDepth::new(field, kiri::free_path::Law::Gamma2, ray, t0, t1, -t0);
    let f = kiri::density::ConstantTau { tau: 4.0 };
    let mut stats = TrackStats::default();
    let mut u: Vec<f64> = (0..N)
        .map(|i| {
            let mut s = Sampler::new(seed, i, 0);
            let span = FlightSpan { ray, t_min: t0, t_max: t1, s_offset: -t0 };
            match delta_track::<false, _, _, _>(Gamma2, &f, biased, &span, &mut s, &mut stats) {
                FlightEvent::Collision { t, .. } => od.cdf(t as f64),
                FlightEvent::Escaped => {
                    od.cdf(od.t1) + Sampler::new(seed + 1, i, 0).next_f32() as f64 * (1.0 - od.cdf(od.t1))
                }
            }
        })
        .collect();
    let p = ks_test(&mut u, |x| x.clamp(0.0, 1.0)).p_value;
    eprintln!("{what}: p = {p:.3e}, violations = {}", stats.majorant_violations);
    assert!(stats.majorant_violations > 0, "{what}: the violation counter must see the under-bound");
    assert!(p < 1e-6, "{what}: a biased tracker must fail the KS test (p = {p})");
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

/// A point bound finer than the traversed grid ([`kiri::majorant::PointBound`]) only tightens
/// the bound two-stage thinning settles collisions against: the same events bit for bit again,
/// with fewer lookups than two-stage thinning against the segments' own τ_max — for every
/// uniform grid, law, convention, start and lookup mode. Its cells are deliberately not aligned
/// with the traversed grid's or the voxels.
#[test]
fn point_bound_flights_are_identical_with_fewer_lookups() {
    let fields = [common::noise_field(Lookup::Nearest), common::noise_field(Lookup::Trilinear)];
    let grids = [MajorantKind::GridA, MajorantKind::GridB, MajorantKind::GridBDirect, MajorantKind::GridAge];
    let (mut without, mut with) = (0u64, 0u64);
    for field in &fields {
        for model in MODELS {
            for ff in FirstFlight::ALL {
                for kind in grids {
                    let one = common::staged_medium(field, model, ff, kind, false);
                    let two = common::staged_medium(field, model, ff, kind, true);
                    let point = two.clone().with_point_bound_at([11, 9, 13]);
                    let mut st = [TrackStats::default(), TrackStats::default(), TrackStats::default()];
                    for (r, ray) in test_rays().iter().enumerate() {
                        for start in starts() {
                            for j in 0..1000 {
                                let mut e = [FlightEvent::Escaped; 3];
                                for (k, m) in [&one, &two, &point].into_iter().enumerate() {
                                    let mut s = Sampler::new(r as u64, j, 13);
                                    e[k] = m.sample_flight(ray, f32::INFINITY, start, &mut s, &mut st[k]);
                                }
                                assert_eq!(e[0], e[2], "{} {} {kind} ray{r} {start:?} path {j}", model, ff);
                                assert_eq!(e[1], e[2], "{} {} {kind} ray{r} {start:?} path {j}", model, ff);
                            }
                        }
                    }
                    assert!(st.iter().all(|s| s.majorant_violations == 0));
                    assert_eq!(st[0].tentative_collisions, st[2].tentative_collisions);
                    assert!(st[2].lookups <= st[1].lookups, "{kind}: {} > {}", st[2].lookups, st[1].lookups);
                    without += st[1].lookups;
                    with += st[2].lookups;
                }
            }
        }
    }
    eprintln!("lookups: two-stage {without}, with the point bound {with}");
    assert!(with * 10 < without * 9, "the point bound saved under 10 % of lookups: {with} of {without}");
}

// ---------------------------------------------------------------------------------------------
// Age-exact majorants (`global-age`, `grid-age`).

/// The age-exact structures.
const AGE_KINDS: [MajorantKind; 2] = [MajorantKind::GlobalAge, MajorantKind::GridAge];

/// Every (model, first-flight convention) pair with a defined first flight.
fn models_and_conventions() -> Vec<(kiri::free_path::FreePathModel, FirstFlight)> {
    MODELS.into_iter().flat_map(|m| FirstFlight::ALL.map(|ff| (m, ff))).collect()
}

/// In a constant medium the age-exact bound σ(τ_max, s) is the hazard itself, so no tentative
/// collision may be null — exactly zero, under every law, convention and start — and none
/// needs a density lookup.
#[test]
fn constant_medium_has_no_null_collisions_under_age_exact_bounds() {
    // τ chosen so that flights often cross cells, and often escape.
    let field = DensityField::constant(test_box(), 2.5).unwrap();
    for (model, ff) in models_and_conventions() {
        for kind in AGE_KINDS {
            let m = medium(&field, model, ff, kind);
            let mut stats = TrackStats::default();
            for (r, ray) in test_rays().iter().enumerate() {
                for start in starts() {
                    for j in 0..20_000 {
                        let mut s = Sampler::new(r as u64, j, 17);
                        m.sample_flight(ray, f32::INFINITY, start, &mut s, &mut stats);
                    }
                }
            }
            eprintln!("constant {model} {ff} {kind}: {}", stats.summary());
            assert!(
                stats.real_collisions > 100_000,
                "{model} {ff} {kind}: too few collisions to show anything"
            );
            assert_eq!(stats.null_collisions, 0, "{model} {ff} {kind}");
            assert_eq!(stats.tentative_collisions, stats.real_collisions);
            assert_eq!(stats.lookups, 0, "{model} {ff} {kind}: a certain collision needs no lookup");
            assert_eq!(stats.majorant_violations, 0);
        }
    }
}

/// Free paths through the age-exact structures in a constant medium against the analytic CDF
/// 1 − T(s) of each law, T = exp(−(Λ(s₀ + t) − Λ(s₀ + t_entry))) written from the closed forms
/// (not from the tracker's inversion), for every law × convention × start.
#[test]
fn constant_medium_free_paths_match_the_analytic_cdf_through_age_exact_bounds() {
    let tau = 1.7f64;
    // A box long enough that most flights collide, crossed obliquely through 5×7×6 cells.
    let b = kiri::geometry::Aabb::new(Vec3::new(-1.0, -1.0, -1.0), Vec3::new(3.0, 2.0, 4.0));
    let field = DensityField::constant(b, tau as f32).unwrap();
    let ray_in = Ray::new(Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.5, 0.3, 0.8).normalize());
    let ray_out = Ray::new(Vec3::new(-3.0, -2.5, -3.5), Vec3::new(1.0, 0.8, 1.2).normalize());
    let mut cases = Vec::new();
    for (model, ff) in models_and_conventions() {
        for kind in AGE_KINDS {
            for start in starts() {
                if matches!(start, FlightStart::Scattered { .. }) && ff != FirstFlight::Reciprocal {
                    continue;
                }
                cases.push((model, ff, kind, start));
            }
        }
    }
    let mut family = TestFamily::new(FAMILY_ALPHA, cases.len());
    for (i, (model, ff, kind, start)) in cases.into_iter().enumerate() {
        let m = medium(&field, model, ff, kind);
        let ray = if matches!(start, FlightStart::Uncorrelated { .. }) { ray_out } else { ray_in };
        let (t0, t1) = b.intersect(&ray, 0.0, f32::INFINITY).unwrap();
        let (law, s_offset) = m.flight_law(start, t0);
        let (t0, t1, s_offset) = (t0 as f64, t1 as f64, s_offset as f64);
        let lambda = |s: f64| analytic_optical_depth(law, tau, s);
        let cdf = |t: f64| -(-(lambda(s_offset + t) - lambda(s_offset + t0))).exp_m1();
        let escape = cdf(t1);
        let mut stats = TrackStats::default();
        let mut u: Vec<f64> = (0..N)
            .map(|j| {
                let mut s = Sampler::new(700 + i as u64, j, 0);
                match m.sample_flight(&ray, f32::INFINITY, start, &mut s, &mut stats) {
                    FlightEvent::Collision { t, .. } => cdf(t as f64),
                    FlightEvent::Escaped => escape + Sampler::new(1, j, 9).next_f32() as f64 * (1.0 - escape),
                }
            })
            .collect();
        assert_eq!((stats.null_collisions, stats.majorant_violations), (0, 0));
        let p = ks_test(&mut u, |x| x.clamp(0.0, 1.0)).p_value;
        family.check(&format!("analytic {model} {ff} {kind} {start:?} (escape {:.3})", 1.0 - escape), p);
    }
    family.finish();
}

/// Λ(τ, s) written out from the README's table, independently of the library.
fn analytic_optical_depth(law: kiri::free_path::Law, tau: f64, s: f64) -> f64 {
    use kiri::free_path::Law;
    let ts = tau * s;
    match law {
        Law::Exponential => ts,
        Law::Gamma2 => ts - (1.0 + ts).ln(),
        Law::Gamma2Reciprocal => ts - (1.0 + 0.5 * ts).ln(),
        Law::Davis(a) => a as f64 * (1.0 + ts / a as f64).ln(),
        Law::DavisReciprocal(a) => (a as f64 - 1.0) * (1.0 + ts / a as f64).ln(),
    }
}

/// The traversal's tentative collisions are the arrivals of the majorant process itself: in a
/// heterogeneous medium the first one is distributed as 1 − exp(−M(t)) with M the majorant's
/// optical depth summed over the segments from the laws' Λ (KS), and the number along the whole
/// ray is Poisson with mean M(t₁) (z-test) — across cells whose rates differ and through the
/// memoryless carry of one variate over segment boundaries.
#[test]
fn age_exact_tentative_collisions_are_the_majorant_process() {
    use kiri::free_path::law::ROUNDING_GUARD;
    use kiri::free_path::{Davis, DavisReciprocal, Exponential, Gamma2Reciprocal, Law};
    use kiri::majorant::Majorant;
    use kiri::stats::{MeanVar, z_test};
    use kiri::tracking::traverse::{Control, for_each_tentative_collision};

    let field = common::noise_field(Lookup::Trilinear);
    let laws =
        [Law::Exponential, Law::Gamma2, Law::Gamma2Reciprocal, Law::Davis(2.5), Law::DavisReciprocal(2.5)];
    let rays = test_rays();
    let mut family = TestFamily::new(FAMILY_ALPHA, 2 * AGE_KINDS.len() * laws.len() * rays.len());
    for kind in AGE_KINDS {
        let majorant =
            Majorant::build(kiri::majorant::MajorantSpec::new(kind).with_res([5, 7, 6]), &field, &laws)
                .unwrap();
        for law in laws {
            for (r, ray) in rays.iter().enumerate() {
                let (t0, t1) = field.bounds().intersect(ray, 0.0, f32::INFINITY).unwrap();
                let s_offset = 0.3 - t0;
                let span = FlightSpan { ray: *ray, t_min: t0, t_max: t1, s_offset };
                // M(t): guard × Σ over segments of Λ(τ_max, ·) differences, from the closed forms.
                let segments = majorant.collect_segments(ray, t0, t1, law, s_offset);
                assert!(segments.iter().all(|g| g.bound == SegmentBound::AgeLaw));
                let depth_to = |t: f64| -> f64 {
                    segments
                        .iter()
                        .map(|g| {
                            let (a, b) = (g.t_min as f64, (g.t_max as f64).min(t));
                            if b <= a || g.tau_max == 0.0 {
                                return 0.0;
                            }
                            let lam =
                                |tt: f64| analytic_optical_depth(law, g.tau_max as f64, s_offset as f64 + tt);
                            ROUNDING_GUARD as f64 * (lam(b) - lam(a))
                        })
                        .sum()
                };
                let total = depth_to(t1 as f64);
                let mut first = Vec::with_capacity(N as usize);
                let mut counts = MeanVar::default();
                for j in 0..N {
                    let mut sampler = Sampler::new(31 + r as u64, j, 5);
                    let mut stats = TrackStats::default();
                    let mut first_t = None;
                    let mut n = 0u64;
                    let mut go = |c: kiri::tracking::traverse::TentativeCollision| {
                        assert!(!c.certain && c.t >= t0 && c.t <= t1);
                        first_t.get_or_insert(c.t);
                        n += 1;
                    };
                    macro_rules! run {
                        ($l:expr) => {
                            for_each_tentative_collision(
                                $l,
                                &kiri::density::ConstantTau { tau: 0.0 },
                                &majorant_of(&majorant),
                                &span,
                                &mut sampler,
                                &mut stats,
                                |c, _, _, _| {
                                    go(c);
                                    Control::Continue
                                },
                            )
                        };
                    }
                    match law {
                        Law::Exponential => run!(Exponential),
                        Law::Gamma2 => run!(Gamma2),
                        Law::Gamma2Reciprocal => run!(Gamma2Reciprocal),
                        Law::Davis(a) => run!(Davis::new(a)),
                        Law::DavisReciprocal(a) => run!(DavisReciprocal::new(a)),
                    };
                    first.push(match first_t {
                        Some(t) => -(-depth_to(t as f64)).exp_m1(),
                        None => {
                            let e = -(-total).exp_m1();
                            e + Sampler::new(77, j, 1).next_f32() as f64 * (1.0 - e)
                        }
                    });
                    counts.push(n as f64);
                }
                let p_first = ks_test(&mut first, |x| x.clamp(0.0, 1.0)).p_value;
                family.check(
                    &format!("{kind} {} ray{r}: first tentative collision (M = {total:.3})", law.name()),
                    p_first,
                );
                let p_count = z_test(counts.mean(), counts.std_error(), total);
                family.check(
                    &format!(
                        "{kind} {} ray{r}: {:.4} tentative collisions vs M = {total:.4}",
                        law.name(),
                        counts.mean()
                    ),
                    p_count,
                );
            }
        }
    }
    family.finish();
}

/// The concrete age-exact structure inside a built [`kiri::majorant::Majorant`], as the
/// traversal's generic parameter.
fn majorant_of(m: &kiri::majorant::Majorant) -> AgeStructure<'_> {
    match m {
        kiri::majorant::Majorant::GlobalAge(g) => AgeStructure::Global(g),
        kiri::majorant::Majorant::GridAge(g) => AgeStructure::Grid(g),
        _ => panic!("not an age-exact structure"),
    }
}

/// Either age-exact structure behind one type (a test-side dispatch; segments are collected).
enum AgeStructure<'a> {
    Global(&'a kiri::majorant::GlobalAgeMajorant),
    Grid(&'a kiri::majorant::GridAge),
}

impl MajorantStructure for AgeStructure<'_> {
    const AGE_EXACT: bool = true;
    type Segments<'a, L: kiri::free_path::ExtinctionLaw + 'a>
        = std::vec::IntoIter<MajorantSegment>
    where
        Self: 'a;
    fn segments<'a, L: kiri::free_path::ExtinctionLaw + 'a>(
        &'a self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        law: L,
        s_offset: f32,
    ) -> Self::Segments<'a, L> {
        match self {
            AgeStructure::Global(g) => g.segments(ray, t_min, t_max, law, s_offset).collect::<Vec<_>>(),
            AgeStructure::Grid(g) => g.segments(ray, t_min, t_max, law, s_offset).collect::<Vec<_>>(),
        }
        .into_iter()
    }
    fn bytes(&self) -> usize {
        0
    }
}

/// An age-exact bound 10% too tight: σ(0.9 τ_max, s) · guard over the whole medium.
struct TooTightAge {
    tau_max: f32,
}

impl MajorantStructure for TooTightAge {
    const AGE_EXACT: bool = true;
    type Segments<'a, L: kiri::free_path::ExtinctionLaw + 'a> = std::option::IntoIter<MajorantSegment>;
    fn segments<'a, L: kiri::free_path::ExtinctionLaw + 'a>(
        &'a self,
        _ray: &Ray,
        t_min: f32,
        t_max: f32,
        law: L,
        s_offset: f32,
    ) -> Self::Segments<'a, L> {
        let tau_max = 0.9 * self.tau_max;
        let sigma_maj = law.bound(tau_max, s_offset + t_min, s_offset + t_max);
        Some(MajorantSegment { t_min, t_max, sigma_maj, tau_max, bound: SegmentBound::AgeLaw, tau_min: 0.0 })
            .into_iter()
    }
    fn bytes(&self) -> usize {
        0
    }
}

/// The negative control of the age-exact traversal: a bound σ(0.9 τ_max, s) is caught, both by
/// the violation counter and by the KS test against the closed form.
#[test]
fn too_tight_age_exact_bound_is_caught() {
    let field = DensityField::constant(test_box(), 4.0).unwrap();
    assert_caught("age-exact bound at 0.9 τ_max", &field, &TooTightAge { tau_max: field.tau_max() }, 3);
}

/// Camera flights run down their tile's column of the frustum structure: free paths from the
/// apex through a few image points (one on a tile corner, one on the image's edge) match the
/// quadrature of the density along the ray, for every model, first-flight convention and lookup,
/// one- and two-stage; and the camera structure did take them.
#[test]
fn camera_flights_through_the_frustum_against_quadrature() {
    use kiri::camera::{Camera, Projection};
    let b = test_box();
    let centre = 0.5 * (b.min + b.max);
    let camera = Camera::look_at(
        centre + Vec3::new(0.4, 0.5, 2.5),
        centre,
        Vec3::Y,
        Projection::Perspective { fov_deg: 35.0 },
        9,
        7,
    )
    .unwrap();
    let points = [(4.5, 3.5), (3.0, 2.0), (0.3, 6.9), (7.2, 1.1)];
    let lookups = [Lookup::Trilinear, Lookup::Nearest];
    let mut family = TestFamily::new(
        FAMILY_ALPHA,
        lookups.len() * MODELS.len() * FirstFlight::ALL.len() * points.len() * 2,
    );
    for lookup in lookups {
        let field = common::noise_field(lookup);
        for model in MODELS {
            for ff in FirstFlight::ALL {
                for two_stage in [false, true] {
                    let plain =
                        common::staged_medium(&field, model, ff, MajorantKind::GridBDirect, two_stage);
                    let m = plain.clone().with_camera(camera.pinhole());
                    let frustum = m.camera_majorant().expect("a perspective camera facing the box");
                    for (i, &(x, y)) in points.iter().enumerate() {
                        let ray = camera.ray(x, y);
                        assert!(frustum.column(ray.d).is_some(), "({x}, {y}) is inside the image");
                        let start = FlightStart::Uncorrelated { s0: 0.0 };
                        let (p, stats) = flight_ks_p(&m, &ray, start, N, 12_000 + i as u64);
                        let (_, plain_stats) = flight_ks_p(&plain, &ray, start, N, 12_000 + i as u64);
                        assert_eq!(stats.majorant_violations, 0);
                        assert_ne!(stats.segments, plain_stats.segments, "the flights went through the grid");
                        family.check(
                            &format!("frustum {lookup} {model} {ff} two-stage {two_stage} ({x}, {y})"),
                            p,
                        );
                    }
                }
            }
        }
    }
    family.finish();
}
