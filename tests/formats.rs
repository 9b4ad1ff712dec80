//! Real file formats, read from files written by the reference implementations.

use kiri::density::{DensityField, Lookup, read_vol};
use kiri::geometry::{Aabb, Vec3};

/// `tests/data/mitsuba-3x4x5.vol` was written by Mitsuba 3.9.1's own `VolumeGrid.write`
/// (`tests/data/make_mitsuba_vol.py`): voxel (x, y, z) holds x + 10 y + 100 z + 0.5.
#[test]
fn reads_a_vol_file_written_by_mitsuba() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba-3x4x5.vol");
    let grid = read_vol(&path).unwrap();
    assert_eq!(grid.res(), [3, 4, 5]);
    for z in 0..5 {
        for y in 0..4 {
            for x in 0..3 {
                assert_eq!(grid.at(x, y, z), (x + 10 * y + 100 * z) as f32 + 0.5, "voxel ({x}, {y}, {z})");
            }
        }
    }
    // Cell-centred over the scene's box (the file's own box is ignored): the centre of voxel
    // (1, 2, 3) in a box [−1, 2] × [0, 4] × [0, 10] is (0.5, 2.5, 7).
    let b = Aabb::new(Vec3::new(-1.0, 0.0, 0.0), Vec3::new(2.0, 4.0, 10.0));
    let field = DensityField::grid(b, 1.0, grid, Lookup::Trilinear).unwrap();
    assert_eq!(field.tau(Vec3::new(0.5, 2.5, 7.0)), 321.5);
}
