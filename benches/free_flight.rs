//! Free-flight sampling throughput per majorant structure on the seed's medium (E = 10,
//! K = 10 octave noise, 128³, trilinear, gamma2, reciprocal first flights): criterion times a
//! batch of flights from `tracking::pilot` (half from inside after a scattering, half
//! camera-like from outside), and the density lookups per flight are printed beside it. Each
//! structure runs one-stage and with two-stage thinning (`+two-stage`; on a uniform grid that
//! includes its point bound, [`kiri::majorant::PointBound`]), and `auto` as it renders.
//!
//! A second group times shadow rays — transmittance estimates from uniformly random points of
//! the box towards random points of it, to the box's exit — on the seed's medium and on a
//! smooth one (E = 1): plain ratio tracking through the structure the renderer gives shadow
//! rays ([`shadow_medium`]) against residual ratio tracking through the flights' own grid, with
//! lookups per estimate and the estimates' variance printed beside it.
//!
//! A third group times the default scene's primary rays (its camera, 512², one ray per random
//! image point) through `auto`'s structure alone and down the camera's frustum columns
//! ([`kiri::majorant::FrustumMajorant`]), as `auto` renders them.
//!
//! `cargo bench --bench free_flight` (flights/s = batch / time per iteration).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use kiri::density::{Lookup, OctaveMedium};
use kiri::free_path::{FirstFlight, FreePathModel};
use kiri::geometry::{Aabb, Vec3};
use kiri::majorant::{MajorantKind, MajorantSpec};
use kiri::sampler::Sampler;
use kiri::stats::MeanVar;
use kiri::tracking::pilot::{WorkloadFlight, flight_workload};
use kiri::tracking::shadow_medium;
use kiri::tracking::{FlightStart, Medium, TrackStats, TrackingOptions};

const BATCH: usize = 20_000;

fn free_flights(c: &mut Criterion) {
    let bounds = Aabb::new(Vec3::splat(-6.0), Vec3::splat(6.0));
    let field = OctaveMedium::default().build(bounds, Lookup::Trilinear).expect("seed medium");
    let work = flight_workload(bounds, BATCH, 42);
    let mut group = c.benchmark_group("free_flight_seed_E10_K10");
    group.throughput(Throughput::Elements(BATCH as u64));
    let staged = MajorantKind::ALL.into_iter().flat_map(|k| [(k, Some(false)), (k, Some(true))]);
    for (kind, two_stage) in staged.chain([(MajorantKind::Auto, None)]) {
        let name = format!("{}{}", kind, if two_stage == Some(true) { "+two-stage" } else { "" });
        let m = Medium::new(
            field.clone(),
            FreePathModel::Gamma2,
            FirstFlight::Reciprocal,
            MajorantSpec::new(kind),
        )
        .expect("medium");
        // `auto` keeps its own defaults (two-stage against its point bound, residual shadows).
        let m = match two_stage {
            Some(two_stage) => m.with_tracking(TrackingOptions { two_stage, residual: false }),
            None => m,
        };
        let mut stats = TrackStats::default();
        time_batch(&mut group, &name, &work, |f, s| {
            std::hint::black_box(m.sample_flight(&f.ray, f32::INFINITY, f.start, s, &mut stats));
        });
        print_flight_stats(&name, &stats);
    }
    group.finish();
}

fn shadow_rays(c: &mut Criterion) {
    let bounds = Aabb::new(Vec3::splat(-6.0), Vec3::splat(6.0));
    let work: Vec<_> = flight_workload(bounds, 2 * BATCH, 43)
        .into_iter()
        .filter(|f| matches!(f.start, FlightStart::Scattered { .. }))
        .collect();
    for e in [1.0, 10.0] {
        let field =
            OctaveMedium { e, ..OctaveMedium::default() }.build(bounds, Lookup::Trilinear).expect("medium");
        let mut group = c.benchmark_group(format!("shadow_ray_E{e}_K10"));
        group.throughput(Throughput::Elements(work.len() as u64));
        for (spec, residual) in [
            (MajorantSpec::new(MajorantKind::Global), false),
            (MajorantSpec::new(MajorantKind::GridBDirect).with_res([32; 3]), false),
            (MajorantSpec::new(MajorantKind::GridBDirect).with_res([32; 3]), true),
            (MajorantSpec::new(MajorantKind::Auto), true),
        ] {
            let flights = Medium::new(field.clone(), FreePathModel::Gamma2, FirstFlight::Reciprocal, spec)
                .expect("medium")
                .with_tracking(TrackingOptions { residual, ..TrackingOptions::default() });
            let shadow = shadow_medium(&flights);
            let name = format!(
                "{}{} via {}",
                if spec.kind == MajorantKind::Auto { "auto".to_string() } else { flights.majorant().label() },
                if residual { "+residual" } else { "" },
                shadow.majorant().label()
            );
            let (mut stats, mut estimates) = (TrackStats::default(), MeanVar::default());
            time_batch(&mut group, &name, &work, |f, s| {
                let t = shadow.transmittance(&f.ray, f32::INFINITY, f.start, s, &mut stats);
                estimates.push(f64::from(std::hint::black_box(t)));
            });
            eprintln!(
                "{name}: {:.3} lookups and {:.2} segments per estimate, mean {:.5}, variance {:.5}, {} violations",
                stats.lookups as f64 / stats.transmittance_calls.max(1) as f64,
                stats.segments as f64 / stats.transmittance_calls.max(1) as f64,
                estimates.mean(),
                estimates.variance(),
                stats.majorant_violations
            );
        }
        group.finish();
    }
}

/// The counters of a timed batch of flights, beside criterion's time.
fn print_flight_stats(name: &str, stats: &TrackStats) {
    eprintln!(
        "{name}: {:.3} lookups/flight, {:.3} nulls/flight, {:.2} segments/flight, {} violations",
        stats.lookups as f64 / stats.flights.max(1) as f64,
        stats.nulls_per_flight(),
        stats.segments as f64 / stats.flights.max(1) as f64,
        stats.majorant_violations
    );
}

/// Times `run` over the whole batch `work`, each item with its own sampler, fresh per iteration
/// (so repeated iterations draw new random numbers, not the same flights again).
fn time_batch<M: criterion::measurement::Measurement>(
    group: &mut criterion::BenchmarkGroup<'_, M>,
    name: &str,
    work: &[WorkloadFlight],
    mut run: impl FnMut(&WorkloadFlight, &mut Sampler),
) {
    let mut round = 0u64;
    group.bench_function(BenchmarkId::from_parameter(name), |b| {
        b.iter(|| {
            round += 1;
            for (i, f) in work.iter().enumerate() {
                run(f, &mut Sampler::new(round, i as u64, 0));
            }
        })
    });
}

fn camera_flights(c: &mut Criterion) {
    use kiri::camera::{Camera, Projection};
    let bounds = Aabb::new(Vec3::splat(-6.0), Vec3::splat(6.0));
    let field = OctaveMedium::default().build(bounds, Lookup::Trilinear).expect("seed medium");
    let camera = Camera::look_at(
        Vec3::new(0.0, 4.0, 30.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Perspective { fov_deg: 40.0 },
        512,
        512,
    )
    .expect("the default scene's camera");
    let mut s = Sampler::new(42, 0, 0);
    let start = FlightStart::Uncorrelated { s0: 0.0 };
    let work: Vec<WorkloadFlight> = (0..BATCH)
        .map(|_| {
            let [u, v] = s.next_2d();
            WorkloadFlight { ray: camera.ray(u * 512.0, v * 512.0), start }
        })
        .collect();
    let auto = Medium::new(
        field,
        FreePathModel::Gamma2,
        FirstFlight::Reciprocal,
        MajorantSpec::new(MajorantKind::Auto),
    )
    .expect("medium");
    let columns = auto.clone().with_camera(camera.pinhole());
    let mut group = c.benchmark_group("camera_flight_seed_E10_K10");
    group.throughput(Throughput::Elements(BATCH as u64));
    for (name, m) in [("auto-structure", &auto), ("auto+camera-columns", &columns)] {
        let mut stats = TrackStats::default();
        time_batch(&mut group, name, &work, |f, s| {
            std::hint::black_box(m.sample_flight(&f.ray, f32::INFINITY, f.start, s, &mut stats));
        });
        print_flight_stats(name, &stats);
    }
    group.finish();
}

criterion_group!(benches, free_flights, shadow_rays, camera_flights);
criterion_main!(benches);
