//! Ratio tracking against the references: two-sided z-tests of the mean estimate against
//! exp(−OD), Šidák-corrected at a family-wise false-alarm rate of 1%.

use kiri::density::{DensityField, Lookup};
use kiri::free_path::FirstFlight;
use kiri::majorant::MajorantKind;
use kiri::sampler::Sampler;
use kiri::stats::{MeanVar, TestFamily, z_test};
use kiri::tracking::TrackStats;

use crate::common::{self, MODELS, medium, reference::OpticalDepth, starts, test_box, test_rays};

const N: u64 = 20_000;

#[test]
fn ratio_tracking_matches_closed_forms_and_quadrature() {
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
                let m = medium(field, model, FirstFlight::Reciprocal, kind);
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
                        let p = z_test(est.mean(), est.std_error(), expected);
                        family.check(
                            &format!(
                                "{name} {} {kind} ray{r} {start:?}: T̂={:.5} T={expected:.5}",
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
