//! The hot path allocates nothing: a counting allocator (per thread, so parallel tests do not
//! interfere) watches a batch of flights and transmittance estimates through every structure.

use kiri::density::{DensityField, Lookup};
use kiri::free_path::{FirstFlight, FreePathModel};
use kiri::majorant::MajorantKind;
use kiri::sampler::Sampler;
use kiri::tracking::TrackStats;
use kiri::tracking::pilot::flight_workload;

use crate::common::alloc::allocations;
use crate::common::{medium, noise_field};

/// The noise field's voxels stored sparsely (a brick map's lookups).
fn sparse_noise_field() -> DensityField {
    let dense = noise_field(Lookup::Trilinear);
    let kiri::density::field::DensitySource::Grid { grid, .. } = dense.source() else { panic!("a grid") };
    let tree = kiri::density::sparse::tree_from_dense(
        grid,
        glam::IVec3::new(3, -9, 0),
        0.0,
        glam::DAffine3::IDENTITY,
    );
    let sparse = std::sync::Arc::new(kiri::density::SparseGrid::from_tree(&tree).unwrap());
    DensityField::sparse(dense.bounds(), dense.scale(), sparse, Lookup::Trilinear).unwrap()
}

#[test]
fn flights_and_transmittance_allocate_nothing() {
    // The counter must see an allocation when there is one, or this test could not fail.
    let before = allocations();
    std::hint::black_box(vec![0u8; 16]);
    assert_eq!(allocations() - before, 1);

    // The noise field exercises every structure's lookups; the constant one, the age-exact
    // structures' certain collisions (no lookup at all); the sparse one, the brick map's.
    let fields = [
        noise_field(Lookup::Trilinear),
        DensityField::constant(noise_field(Lookup::Nearest).bounds(), 3.0).unwrap(),
        sparse_noise_field(),
    ];
    for (field, model, kind) in fields.iter().flat_map(|f| {
        [FreePathModel::Gamma2, FreePathModel::Davis { a: 2.0 }]
            .into_iter()
            .flat_map(move |model| MajorantKind::ALL.map(|kind| (f, model, kind)))
    }) {
        {
            let m = medium(field, model, FirstFlight::Reciprocal, kind);
            let work = flight_workload(field.bounds(), 2000, 5);
            let mut stats = TrackStats::default();
            let before = allocations();
            for (i, f) in work.iter().enumerate() {
                let mut s = Sampler::new(1, i as u64, 0);
                std::hint::black_box(m.sample_flight(&f.ray, f32::INFINITY, f.start, &mut s, &mut stats));
                std::hint::black_box(m.transmittance(&f.ray, f32::INFINITY, f.start, &mut s, &mut stats));
            }
            let after = allocations();
            assert_eq!(after - before, 0, "{kind}: {} allocations on the hot path", after - before);
            assert!(stats.real_collisions > 0);
        }
    }
}

/// Primary flights down the camera's frustum structure allocate nothing either.
#[test]
fn camera_flights_allocate_nothing() {
    use kiri::camera::{Camera, Projection};
    use kiri::tracking::FlightStart;
    let field = noise_field(Lookup::Trilinear);
    let b = field.bounds();
    let centre = 0.5 * (b.min + b.max);
    let camera = Camera::look_at(
        centre + glam::Vec3::new(0.3, 0.4, 3.0),
        centre,
        glam::Vec3::Y,
        Projection::Perspective { fov_deg: 30.0 },
        16,
        12,
    )
    .unwrap();
    let m = medium(&field, FreePathModel::Gamma2, FirstFlight::Reciprocal, MajorantKind::GridBDirect)
        .with_camera(camera.pinhole());
    assert!(m.camera_majorant().is_some());
    let mut stats = TrackStats::default();
    let mut s = Sampler::new(2, 0, 0);
    let before = allocations();
    for i in 0..4000 {
        let ray = camera.ray((i % 16) as f32 + 0.5, (i / 16 % 12) as f32 + 0.25);
        let start = FlightStart::Uncorrelated { s0: 0.0 };
        std::hint::black_box(m.sample_flight(&ray, f32::INFINITY, start, &mut s, &mut stats));
    }
    assert_eq!(allocations() - before, 0);
    assert!(stats.real_collisions > 0);
}
