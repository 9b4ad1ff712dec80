//! Property tests of the majorant structures: conservativeness at random points of random
//! segments for every structure, law and lookup; DDA covers contiguous and exact.

use kiri::density::{DensityField, Lookup, OctaveMedium, OctaveNoise};
use kiri::free_path::Law;
use kiri::geometry::{Aabb, Ray, Vec3};
use kiri::majorant::{Dda, Majorant, MajorantKind, MajorantSpec, SegmentBound};
use proptest::prelude::*;

const LAWS: [Law; 5] =
    [Law::Exponential, Law::Gamma2, Law::Gamma2Reciprocal, Law::Davis(0.7), Law::DavisReciprocal(2.0)];

fn field(seed: u64, res: [usize; 3], e: f32, lookup: Lookup) -> DensityField {
    let b = Aabb::new(Vec3::new(-1.0, 0.0, 0.5), Vec3::new(1.5, 2.0, 1.5));
    OctaveMedium { k: 20.0, e, res, noise: OctaveNoise { seed, ..Default::default() } }
        .build(b, lookup)
        .unwrap()
}

fn unit_dir(theta: f32, phi: f32) -> Vec3 {
    Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
}

/// Directions that are axis-parallel (with ±0.0 components) or generic.
fn direction() -> impl Strategy<Value = Vec3> {
    prop_oneof![
        (0.0f32..std::f32::consts::PI, 0.0f32..std::f32::consts::TAU).prop_map(|(t, p)| unit_dir(t, p)),
        (0usize..6).prop_map(|i| {
            let mut d = [0.0f32, -0.0, 0.0];
            d[i % 3] = if i < 3 { 1.0 } else { -1.0 };
            Vec3::from(d)
        }),
    ]
}

proptest! {
    // A fixed seed: the cases are the same on every run, so a failure is reproducible and CI
    // cannot turn red by the luck of the draw.
    #![proptest_config(ProptestConfig {
        cases: 200,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x6b69_7269),
        ..ProptestConfig::default()
    })]

    #[test]
    fn every_structure_bounds_sigma_on_its_segments(
        seed in 0u64..1000,
        res in (1usize..12, 1usize..12, 1usize..12),
        mres in (1usize..9, 1usize..9, 1usize..9),
        e in 1.0f32..6.0,
        trilinear in any::<bool>(),
        o in (-2.0f32..2.5, -1.0f32..3.0, -0.5f32..2.5),
        d in direction(),
        s0 in 0.0f32..2.0,
        us in prop::collection::vec(0.0f32..1.0, 16),
    ) {
        let lookup = if trilinear { Lookup::Trilinear } else { Lookup::Nearest };
        let f = field(seed, [res.0, res.1, res.2], e, lookup);
        let ray = Ray::new(Vec3::new(o.0, o.1, o.2), d);
        let Some((t0, t1)) = f.bounds().intersect(&ray, 0.0, f32::INFINITY) else { return Ok(()) };
        for kind in MajorantKind::ALL {
            let m = Majorant::build(MajorantSpec::new(kind).with_res([mres.0, mres.1, mres.2]), &f, &LAWS).unwrap();
            for law in LAWS {
                for seg in m.collect_segments(&ray, t0, t1, law, s0) {
                    // Octave noise is never one constant, so no segment may claim exactness.
                    prop_assert_eq!(seg.bound == SegmentBound::Constant, !kind.is_age_exact());
                    for &u in &us {
                        let t = seg.t_min + u * (seg.t_max - seg.t_min);
                        let sigma = law.sigma(f.tau(ray.at(t)), s0 + t);
                        prop_assert!(sigma <= seg.sigma_maj,
                            "{kind} {}: σ={sigma} > σ̄={} at t={t} in [{}, {}]", law.name(), seg.sigma_maj, seg.t_min, seg.t_max);
                        // The age-dependent bound at this very age (= sigma_maj when constant).
                        let at = kiri::dispatch_law!(law, l => seg.sigma_maj_at(&l, s0 + t));
                        // σ̄(s) and the sup are two f32 roundings of the same bound: equal up to
                        // an ulp or two.
                        prop_assert!(at <= seg.sigma_maj * (1.0 + 1e-6) && sigma <= at,
                            "{kind} {}: σ={sigma}, σ̄(s)={at}, sup {} at t={t}", law.name(), seg.sigma_maj);
                        prop_assert!(f.tau(ray.at(t)) <= seg.tau_max * (1.0 + 1e-6));
                    }
                }
            }
        }
    }

    #[test]
    fn dda_segments_are_contiguous_and_cover_entry_to_exit(
        res in (1usize..20, 1usize..20, 1usize..20),
        o in (-2.0f32..3.0, -2.0f32..3.0, -2.0f32..3.0),
        d in direction(),
        clip in 0.0f32..1.0,
    ) {
        let b = Aabb::new(Vec3::new(-0.5, 0.0, 0.25), Vec3::new(1.0, 1.0, 1.0));
        let ray = Ray::new(Vec3::new(o.0, o.1, o.2), d);
        let Some((t0, t1)) = b.intersect(&ray, 0.0, f32::INFINITY) else { return Ok(()) };
        // Also end inside the grid, as shadow rays to a point do.
        let t_end = t0 + (t1 - t0) * (0.5 + 0.5 * clip);
        let cells: Vec<_> = Dda::new(&b, [res.0, res.1, res.2], &ray, t0, t_end).collect();
        prop_assert!(!cells.is_empty() || t_end == t0);
        if let (Some(first), Some(last)) = (cells.first(), cells.last()) {
            prop_assert_eq!(first.0, t0);
            prop_assert_eq!(last.1, t_end);
        }
        let n = res.0 * res.1 * res.2;
        for w in cells.windows(2) {
            prop_assert_eq!(w[0].1, w[1].0, "gap or overlap");
            prop_assert_ne!(w[0].2, w[1].2, "the same cell twice in a row");
        }
        for &(a, c, cell) in &cells {
            prop_assert!(a <= c && cell < n);
            // The cell must contain the segment's midpoint (up to rounding at its faces).
            let p = (ray.at(0.5 * (a + c)) - b.min) / b.extent() * Vec3::new(res.0 as f32, res.1 as f32, res.2 as f32);
            let idx = [cell % res.0, (cell / res.0) % res.1, cell / (res.0 * res.1)];
            for k in 0..3 {
                prop_assert!(p[k] >= idx[k] as f32 - 1e-3 && p[k] <= idx[k] as f32 + 1.0 + 1e-3,
                    "midpoint {p} outside cell {idx:?}");
            }
        }
    }
}
