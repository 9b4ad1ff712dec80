//! Free-flight sampling throughput per majorant structure on the seed's medium (E = 10,
//! K = 10 octave noise, 128³, trilinear, gamma2, reciprocal first flights): criterion times a
//! batch of flights from `tracking::pilot` (half from inside after a scattering, half
//! camera-like from outside), and the density lookups per flight are printed beside it. Each
//! structure runs one-stage and with two-stage thinning (`+two-stage`).
//!
//! `cargo bench --bench free_flight` (flights/s = batch / time per iteration).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use kiri::density::{Lookup, OctaveMedium};
use kiri::free_path::{FirstFlight, FreePathModel};
use kiri::geometry::{Aabb, Vec3};
use kiri::majorant::{MajorantKind, MajorantSpec};
use kiri::sampler::Sampler;
use kiri::tracking::pilot::flight_workload;
use kiri::tracking::{Medium, TrackStats, TrackingOptions};

const BATCH: usize = 20_000;

fn free_flights(c: &mut Criterion) {
    let bounds = Aabb::new(Vec3::splat(-6.0), Vec3::splat(6.0));
    let field = OctaveMedium::default().build(bounds, Lookup::Trilinear).expect("seed medium");
    let work = flight_workload(bounds, BATCH, 42);
    let mut group = c.benchmark_group("free_flight_seed_E10_K10");
    group.throughput(Throughput::Elements(BATCH as u64));
    for (kind, two_stage) in MajorantKind::ALL.into_iter().flat_map(|k| [(k, false), (k, true)]) {
        let name = format!("{}{}", kind, if two_stage { "+two-stage" } else { "" });
        let m = Medium::new(
            field.clone(),
            FreePathModel::Gamma2,
            FirstFlight::Reciprocal,
            MajorantSpec::new(kind),
        )
        .expect("medium")
        .with_tracking(TrackingOptions { two_stage, residual: false });
        let mut stats = TrackStats::default();
        let mut round = 0u64;
        group.bench_function(BenchmarkId::from_parameter(&name), |b| {
            b.iter(|| {
                round += 1;
                for (i, f) in work.iter().enumerate() {
                    let mut s = Sampler::new(round, i as u64, 0);
                    std::hint::black_box(m.sample_flight(&f.ray, f32::INFINITY, f.start, &mut s, &mut stats));
                }
            })
        });
        eprintln!(
            "{name}: {:.3} lookups/flight, {:.3} nulls/flight, {:.2} segments/flight, {} violations",
            stats.lookups as f64 / stats.flights.max(1) as f64,
            stats.nulls_per_flight(),
            stats.segments as f64 / stats.flights.max(1) as f64,
            stats.majorant_violations
        );
    }
    group.finish();
}

criterion_group!(benches, free_flights);
criterion_main!(benches);
