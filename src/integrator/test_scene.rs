//! A small heterogeneous scene for the integrator layer's unit tests (built from the layers
//! below; the scene-file layer is above this one).

use crate::camera::{Camera, Projection};
use crate::color::Rgb;
use crate::density::{Lookup, OctaveMedium, OctaveNoise};
use crate::free_path::{FirstFlight, FreePathModel};
use crate::geometry::{Aabb, Vec3};
use crate::light::Light;
use crate::majorant::{MajorantKind, MajorantSpec};
use crate::phase::PhaseFunction;
use crate::scene::Scene;
use crate::tracking::{Medium, TrackedMedium};

/// An octave-noise medium of density scale `k` in a unit box seen by a `w`×`h` camera, lit by a
/// constant sky.
pub fn tiny_scene(k: f32, w: u32, h: u32) -> Scene {
    let bounds = Aabb::new(Vec3::splat(-0.5), Vec3::splat(0.5));
    let seed = OctaveMedium { k, e: 3.0, res: [8; 3], noise: OctaveNoise { seed: 3, ..Default::default() } };
    let field = seed.build(bounds, Lookup::Trilinear).unwrap();
    let spec = MajorantSpec::new(MajorantKind::GridA).with_res([4; 3]);
    let medium = Medium::new(field, FreePathModel::Gamma2, FirstFlight::Reciprocal, spec).unwrap();
    let camera = Camera::look_at(
        Vec3::new(0.2, 0.3, 3.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Perspective { fov_deg: 30.0 },
        w,
        h,
    )
    .unwrap();
    Scene::box_medium(
        camera,
        TrackedMedium::around(medium),
        Rgb::splat(0.8),
        PhaseFunction::Isotropic,
        Light::Constant(Rgb::new(1.0, 0.8, 0.6)),
    )
}
