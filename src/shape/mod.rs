//! Surfaces: analytic shapes (sphere, rectangle, disk, box) and triangle meshes placed in the
//! world by a transform, a bounding-volume hierarchy over all of them, watertight ray
//! intersection with pbrt-v4-style error bounds for spawning rays, and area sampling for
//! emitters. Nothing here knows of materials, media or lights: the world binds those to shapes
//! by index.

pub mod mesh;

pub use mesh::TriangleMesh;
