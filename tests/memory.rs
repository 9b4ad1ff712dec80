//! Memory: at the default resolutions every majorant structure costs at most 10% of the
//! density grid's bytes (method B's table included), and a 256³ grid loads and serves lookups.

use kiri::density::{DensityField, Lookup, OctaveMedium, VoxelGrid};
use kiri::free_path::{FirstFlight, FreePathModel};
use kiri::geometry::{Aabb, Vec3};
use kiri::majorant::{MajorantKind, MajorantSpec};
use kiri::tracking::Medium;

#[test]
fn structures_cost_at_most_ten_percent_of_the_default_grid() {
    let field = OctaveMedium::default().build(Aabb::UNIT, Lookup::Trilinear).unwrap();
    for kind in MajorantKind::ALL {
        // Reciprocal gamma2 needs two method-B tables (scattered and first-flight laws).
        let m = Medium::new(
            field.clone(),
            FreePathModel::Gamma2,
            FirstFlight::Reciprocal,
            MajorantSpec::new(kind),
        )
        .unwrap();
        let ratio = m.majorant().bytes() as f64 / field.bytes() as f64;
        eprintln!(
            "{kind}: {} bytes = {:.2}% of {} grid bytes",
            m.majorant().bytes(),
            100.0 * ratio,
            field.bytes()
        );
        assert!(ratio <= 0.10, "{kind} takes {:.1}% of the density grid", 100.0 * ratio);
    }
}

#[test]
fn a_256_cubed_grid_builds_and_serves_lookups() {
    let n = 256;
    let data: Vec<f32> = (0..n * n * n).map(|i| ((i % 977) as f32) / 977.0).collect();
    let grid = VoxelGrid::new([n; 3], data).unwrap();
    assert_eq!(grid.bytes(), 64 << 20);
    let field = DensityField::grid(Aabb::UNIT, 3.0, grid, Lookup::Trilinear).unwrap();
    let m = Medium::new(
        field,
        FreePathModel::Gamma2,
        FirstFlight::Reciprocal,
        MajorantSpec::new(MajorantKind::GridB),
    )
    .unwrap();
    assert!(m.field().tau(Vec3::splat(0.5)) >= 0.0);
    assert!(m.majorant().bytes() < m.field().bytes() / 10);
}
