//! Surfaces: analytic shapes (sphere, rectangle, disk, box) and triangle meshes placed in the
//! world by a transform, a bounding-volume hierarchy over all of them, watertight ray
//! intersection with pbrt-v4-style error bounds for spawning rays, and area sampling for
//! emitters. Nothing here knows of materials, media or lights: the world binds those to shapes
//! by index.
//!
//! ```
//! use kiri::geometry::{Ray, Vec3};
//! use kiri::shape::{PlacedShape, Shape, Shapes, Transform};
//!
//! let ball = PlacedShape::new(Shape::Sphere { radius: 1.0 }, Transform::translation(Vec3::Z * 5.0).unwrap());
//! let shapes = Shapes::build(vec![ball]);
//! let ray = Ray::new(Vec3::ZERO, Vec3::Z);
//! let hit = shapes.intersect(&ray, 0.0, f32::INFINITY).unwrap();
//! assert!((hit.t - 4.0).abs() < 1e-5);
//! // Straight on through the surface: the far side.
//! let exit = shapes.intersect(&ray, hit.continue_past(), f32::INFINITY).unwrap();
//! assert!((exit.t - 6.0).abs() < 1e-5);
//! ```

mod analytic;
mod bvh;
mod hit;
pub mod icosphere;
pub mod mesh;
mod mesh_bvh;
pub mod obj;
pub mod ply;
mod sample;
mod shapes;
#[cfg(test)]
mod test_meshes;
mod transform;
mod triangle;

pub use hit::{SHADOW_EPSILON, SurfaceHit};
pub use mesh::{MeshError, MeshReport, TriangleMesh, read_mesh, write_ply_binary};
pub use sample::ShapeSample;
pub use shapes::{PlacedShape, Shape, Shapes};
pub use transform::{Transform, TransformError};
