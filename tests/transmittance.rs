//! Ratio tracking against the references: two-sided z-tests of the mean estimate against
//! exp(−OD), Šidák-corrected at a family-wise false-alarm rate of 1%.

use kiri::density::{DensityField, Lookup};
use kiri::free_path::FirstFlight;
use kiri::majorant::MajorantKind;
use kiri::sampler::Sampler;
use kiri::stats::{MeanVar, TestFamily, z_test};
use kiri::tracking::{TrackStats, TrackingOptions};

use crate::common::{self, MODELS, medium, reference::OpticalDepth, starts, test_box, test_rays};

const N: u64 = 20_000;

#[test]
fn ratio_tracking_matches_closed_forms_and_quadrature() {
    check_transmittance(false);
}

/// Residual ratio tracking (per-cell minorant controls) against the same references.
#[test]
fn residual_ratio_tracking_matches_closed_forms_and_quadrature() {
    check_transmittance(true);
}

fn check_transmittance(residual: bool) {
    let fields = [
        ("constant", DensityField::constant(test_box(), 2.0).unwrap()),
        ("nearest", common::noise_field(Lookup::Nearest)),
        ("trilinear", common::noise_field(Lookup::Trilinear)),
    ];
    let rays = test_rays();
    let cases = fields.len() * MODELS.len() * MajorantKind::ALL.len() * rays.len() * starts().len();
    let mut family = TestFamily::new(0.01, cases);
    let mut i = 0;
    for (name, field) in &fields {
        for model in MODELS {
            for kind in MajorantKind::ALL {
                let m = medium(field, model, FirstFlight::Reciprocal, kind)
                    .with_tracking(TrackingOptions { two_stage: false, residual });
                for (r, ray) in rays.iter().enumerate() {
                    for start in starts() {
                        i += 1;
                        let (t0, t1) = field.bounds().intersect(ray, 0.0, f32::INFINITY).unwrap();
                        // Stop partway through the box: the estimate must honour t_max too.
                        let t_max = t0 + 0.7 * (t1 - t0);
                        let (law, s_offset) = m.flight_law(start, t0);
                        let expected =
                            (-OpticalDepth::new(field, law, *ray, t0, t_max, s_offset).total()).exp();
                        let mut stats = TrackStats::default();
                        let est: MeanVar = (0..N)
                            .map(|j| {
                                let mut s = Sampler::new(i, j, 3);
                                m.transmittance(ray, t_max, start, &mut s, &mut stats) as f64
                            })
                            .collect();
                        assert_eq!(stats.majorant_violations, 0);
                        // Over a constant density the residual estimate is exact (no residual):
                        // compare it to the reference up to f32 rounding.
                        let p = if est.std_error() == 0.0 {
                            f64::from((est.mean() - expected).abs() <= 1e-5 * expected.max(1e-12))
                        } else {
                            z_test(est.mean(), est.std_error(), expected)
                        };
                        family.check(
                            &format!(
                                "{name} {} {kind} residual={residual} ray{r} {start:?}: T̂={:.5} T={expected:.5}",
                                model,
                                est.mean()
                            ),
                            p,
                        );
                    }
                }
            }
        }
    }
    family.finish();
}

/// Where the density varies little inside a cell, the control carries most of the optical
/// depth: residual tracking needs far fewer lookups for the same estimate.
#[test]
fn residual_tracking_saves_lookups_in_a_smooth_medium() {
    let smooth = wavy_field(2.0, 0.1);
    let base = medium(
        &smooth,
        kiri::free_path::FreePathModel::Exponential,
        FirstFlight::Reciprocal,
        MajorantKind::GridA,
    );
    let res = base.clone().with_tracking(TrackingOptions { two_stage: false, residual: true });
    let rays = test_rays();
    let (mut plain, mut resid) = (TrackStats::default(), TrackStats::default());
    for (i, ray) in rays.iter().enumerate() {
        for j in 0..2000 {
            let start = kiri::tracking::FlightStart::Scattered { s0: 0.0 };
            base.transmittance(ray, f32::INFINITY, start, &mut Sampler::new(i as u64, j, 5), &mut plain);
            res.transmittance(ray, f32::INFINITY, start, &mut Sampler::new(i as u64, j, 5), &mut resid);
        }
    }
    eprintln!("lookups: ratio {} residual {}", plain.lookups, resid.lookups);
    assert!(resid.lookups * 10 < plain.lookups * 9, "residual {} vs plain {}", resid.lookups, plain.lookups);
    assert_eq!(resid.majorant_violations, 0);
}

/// In a dense, smooth medium the control carries nearly all of the optical depth, so the
/// roulette on the whole estimate (weight × the control's transmittance) is what ends a shadow
/// ray early: the estimate must stay unbiased where that roulette fires on most rays, and the
/// rays must stop well before the box's exit.
#[test]
fn residual_roulette_on_the_control_is_unbiased_in_a_dense_medium() {
    let dense = wavy_field(6.0, 0.4);
    let rays = test_rays();
    let models = [kiri::free_path::FreePathModel::Exponential, kiri::free_path::FreePathModel::Gamma2];
    let mut family = TestFamily::new(0.01, models.len() * rays.len());
    for model in models {
        let m = medium(&dense, model, FirstFlight::Reciprocal, MajorantKind::GridA)
            .with_tracking(TrackingOptions { two_stage: false, residual: true });
        for (r, ray) in rays.iter().enumerate() {
            let (t0, t1) = dense.bounds().intersect(ray, 0.0, f32::INFINITY).unwrap();
            let start = kiri::tracking::FlightStart::Scattered { s0: 0.0 };
            let (law, s_offset) = m.flight_law(start, t0);
            let expected = (-OpticalDepth::new(&dense, law, *ray, t0, t1, s_offset).total()).exp();
            let mut stats = TrackStats::default();
            let est: MeanVar = (0..N)
                .map(|j| {
                    m.transmittance(ray, f32::INFINITY, start, &mut Sampler::new(r as u64, j, 9), &mut stats)
                        as f64
                })
                .collect();
            assert_eq!(stats.majorant_violations, 0);
            // Optical depths of 4–9: the roulette ends almost every estimate.
            assert!(
                expected < 0.02,
                "{model} ray{r}: T = {expected} is not dense enough to test the roulette"
            );
            family.check(
                &format!("{model} ray{r}: T̂={:.3e} T={expected:.3e}", est.mean()),
                z_test(est.mean(), est.std_error(), expected),
            );
            // Ended by the roulette, an estimate crosses far fewer cells than the ray does.
            let cells = kiri::majorant::Dda::new(&dense.bounds(), [5, 7, 6], ray, t0, t1).count() as f64;
            let per_ray = stats.segments as f64 / N as f64;
            assert!(
                per_ray < 0.8 * cells,
                "{model} ray{r}: {per_ray:.2} segments per estimate of {cells} cells"
            );
        }
    }
    family.finish();
}

/// A 12 × 10 × 14 trilinear grid over the test box: `mean` plus two gentle waves of
/// `amplitude` along x and z (a smooth medium whose cells vary little inside).
fn wavy_field(mean: f32, amplitude: f32) -> DensityField {
    let res = [12, 10, 14];
    let data = (0..res[0] * res[1] * res[2])
        .map(|i| {
            let (x, z) = ((i % res[0]) as f32, (i / (res[0] * res[1])) as f32);
            mean + amplitude * (x * 0.7).sin() + amplitude * (z * 0.5).cos()
        })
        .collect();
    let grid = kiri::density::VoxelGrid::new(res, data).unwrap();
    DensityField::grid(test_box(), 1.0, grid, Lookup::Trilinear).unwrap()
}
