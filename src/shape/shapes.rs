//! The world's surfaces: placed shapes and the two-level BVH over them.

use std::collections::HashMap;
use std::sync::{Arc, OnceLock};

use glam::{DVec3, Vec2, Vec3};

use super::analytic::{self, F64_SLACK, LocalHit};
use super::bvh::{BoxRay, Bvh};
use super::hit::{SurfaceHit, UNIT_ROUNDOFF};
use super::mesh::TriangleMesh;
use super::mesh_bvh::MeshBvh;
use super::sample::MeshAreas;
use super::transform::{LinearKind, Transform};
use super::triangle::{TriangleHit, barycentric_point};
use crate::geometry::{Aabb, Ray};

/// A surface in its own object space.
///
/// | shape | object space | normal | uv |
/// |-------|--------------|--------|----|
/// | `Sphere` | centred at the origin | outward | (φ/2π, θ/π), θ from +z |
/// | `Rectangle` | [−1, 1]² in z = 0 | +z | ((x+1)/2, (y+1)/2) |
/// | `Disk` | unit disk in z = 0 | +z | (φ/2π, r) |
/// | `Cuboid` | [−1, 1]³ | outward | the face's two other coordinates, in [0, 1]² |
/// | `Mesh` | its vertices | e1 × e2 (counter-clockwise) | vertex uvs, else barycentrics (b1, b2) |
///
/// Under a placement, normals map by the inverse transpose, so an outward normal stays
/// outward also under a reflection.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A sphere of the given radius (> 0) about the origin.
    Sphere {
        /// Radius.
        radius: f32,
    },
    /// The square [−1, 1]² in the plane z = 0, one-sided normal +z.
    Rectangle,
    /// The unit disk in the plane z = 0, normal +z.
    Disk,
    /// The cube [−1, 1]³.
    Cuboid,
    /// A triangle mesh, shared between placements.
    Mesh(Arc<TriangleMesh>),
}

/// A shape placed in the world.
#[derive(Clone, Debug)]
pub struct PlacedShape {
    /// The shape in object space.
    pub shape: Shape,
    /// Object → world.
    pub to_world: Transform,
    /// World-space triangle areas for sampling a mesh, made on first use.
    pub(crate) areas: OnceLock<Arc<MeshAreas>>,
}

impl PartialEq for PlacedShape {
    fn eq(&self, other: &Self) -> bool {
        self.shape == other.shape && self.to_world == other.to_world
    }
}

impl PlacedShape {
    /// `shape` placed by `to_world`.
    pub fn new(shape: Shape, to_world: Transform) -> Self {
        Self { shape, to_world, areas: OnceLock::new() }
    }

    /// The world box of a cuboid placed by translation and positive per-axis scale only —
    /// exactly the f32 box that `geometry::place_box` gives a medium on the same map — or None.
    pub fn axis_aligned_box(&self) -> Option<Aabb> {
        if !matches!(self.shape, Shape::Cuboid) {
            return None;
        }
        if !matches!(self.to_world.kind(), LinearKind::Translation | LinearKind::AxisScale) {
            return None;
        }
        let m = self.to_world.to_world();
        let b =
            Aabb::new(m.transform_point3(DVec3::NEG_ONE).as_vec3(), m.transform_point3(DVec3::ONE).as_vec3());
        // A box thinner than f32 resolution at its position cannot be tested in f32.
        b.max.cmpgt(b.min).all().then_some(b)
    }

    /// Conservative world bounds (None: nothing to hit, e.g. a mesh without triangles).
    fn world_bounds(&self, mesh: Option<&MeshBvh>) -> Option<Aabb> {
        if let Some(b) = self.axis_aligned_box() {
            return Some(b);
        }
        let object = match &self.shape {
            Shape::Sphere { radius } => {
                let r = *radius as f64;
                (DVec3::splat(-r), DVec3::splat(r))
            }
            Shape::Rectangle | Shape::Disk => (DVec3::new(-1.0, -1.0, 0.0), DVec3::new(1.0, 1.0, 0.0)),
            Shape::Cuboid => (DVec3::NEG_ONE, DVec3::ONE),
            Shape::Mesh(_) => {
                let b = mesh?.bounds()?;
                (b.min.as_dvec3(), b.max.as_dvec3())
            }
        };
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for i in 0..8 {
            let c = DVec3::new(
                if i & 1 == 0 { object.0.x } else { object.1.x },
                if i & 2 == 0 { object.0.y } else { object.1.y },
                if i & 4 == 0 { object.0.z } else { object.1.z },
            );
            let w = self.to_world.point_to_world(c);
            lo = lo.min(w);
            hi = hi.max(w);
        }
        // Pad by the rounding any hit point inside may carry, and round outwards.
        let pad = (lo.abs().max(hi.abs()) + (hi - lo)) * 1e-6 + DVec3::splat(1e-30);
        Some(Aabb::new((lo - pad).as_vec3(), (hi + pad).as_vec3()))
    }
}

/// How an instance is intersected.
#[derive(Clone, Copy, Debug)]
enum Geometry {
    /// Analytic, in object space in f64.
    Analytic,
    /// An axis-aligned cuboid: `Aabb::intersect` on its world box.
    AlignedBox(Aabb),
    /// A mesh: its bottom-level BVH, and whether the ray must be mapped into object space.
    Mesh { blas: u32, mapped: bool },
}

/// The world's surfaces and the BVH over them.
#[derive(Clone, Debug, Default)]
pub struct Shapes {
    shapes: Vec<PlacedShape>,
    geometry: Vec<Geometry>,
    /// One bottom-level BVH per distinct mesh (by `Arc` identity).
    blas: Vec<MeshBvh>,
    /// The top level over the shapes that have bounds; its primitives index `top_shapes`.
    top: Bvh,
    top_shapes: Vec<u32>,
    /// The world is one convex shape: Some(whether it is flat). A ray leaving such a world's
    /// only surface outwards (any way, for a flat one) meets nothing more.
    sole_convex: Option<bool>,
}

/// The best hit so far, before its details are worked out.
#[derive(Clone, Copy, Debug)]
enum Candidate {
    Local(u32, LocalHit),
    Box(u32, analytic::BoxHit),
    Triangle { shape: u32, slot: usize, tri: u32, hit: TriangleHit },
}

impl Shapes {
    /// Builds the BVHs over `shapes` (which may be empty). Meshes placed several times share
    /// one bottom-level hierarchy.
    pub fn build(shapes: Vec<PlacedShape>) -> Shapes {
        let mut blas = Vec::new();
        let mut by_mesh: HashMap<*const TriangleMesh, u32> = HashMap::new();
        let mut geometry = Vec::with_capacity(shapes.len());
        for s in &shapes {
            let g = match &s.shape {
                Shape::Mesh(mesh) => {
                    let blas_index = *by_mesh.entry(Arc::as_ptr(mesh)).or_insert_with(|| {
                        blas.push(MeshBvh::build(mesh));
                        (blas.len() - 1) as u32
                    });
                    Geometry::Mesh { blas: blas_index, mapped: !s.to_world.is_identity() }
                }
                Shape::Cuboid => match s.axis_aligned_box() {
                    Some(b) => Geometry::AlignedBox(b),
                    None => Geometry::Analytic,
                },
                _ => Geometry::Analytic,
            };
            geometry.push(g);
        }
        let mut top_shapes = Vec::new();
        let mut boxes = Vec::new();
        for (i, (s, g)) in shapes.iter().zip(&geometry).enumerate() {
            let mesh = match g {
                Geometry::Mesh { blas: b, .. } => Some(&blas[*b as usize]),
                _ => None,
            };
            if let Some(b) = s.world_bounds(mesh) {
                top_shapes.push(i as u32);
                boxes.push(b);
            }
        }
        let top = Bvh::build(&boxes, 1);
        let sole_convex = match shapes.as_slice() {
            [only] => match only.shape {
                Shape::Sphere { .. } | Shape::Cuboid => Some(false),
                Shape::Rectangle | Shape::Disk => Some(true),
                Shape::Mesh(_) => None,
            },
            _ => None,
        };
        Shapes { shapes, geometry, blas, top, top_shapes, sole_convex }
    }

    /// Number of shapes.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// Whether there are no shapes.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// Shape `i`.
    pub fn get(&self, i: usize) -> &PlacedShape {
        &self.shapes[i]
    }

    /// All shapes, in index order.
    pub fn iter(&self) -> impl Iterator<Item = &PlacedShape> {
        self.shapes.iter()
    }

    /// World bounds of all shapes (None: none has any extent).
    pub fn bounds(&self) -> Option<Aabb> {
        self.top.bounds
    }

    /// Memory of the BVHs and the instanced triangle data, in bytes.
    pub fn bytes(&self) -> usize {
        self.top.bytes()
            + self.top_shapes.len() * size_of::<u32>()
            + self.geometry.len() * size_of::<Geometry>()
            + self.blas.iter().map(MeshBvh::bytes).sum::<usize>()
    }

    /// Whether a ray leaving `hit` along `d` can meet no surface at all, so that looking for
    /// one can be skipped: the world is that one shape, it is convex (an affine image of a
    /// sphere or cube, whose normals point outwards) and `d` leaves it outwards — or it is flat.
    #[inline]
    pub fn nothing_beyond(&self, hit: &SurfaceHit, d: Vec3) -> bool {
        self.sole_convex.is_some_and(|flat| flat || d.dot(hit.n) > 0.0)
    }

    /// Closest hit with t strictly inside (t_min, t_max). A ray with a NaN or infinite
    /// component, or a zero direction, hits nothing.
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<SurfaceHit> {
        if !(ray.o.is_finite() && ray.d.is_finite() && ray.d != Vec3::ZERO && t_min < t_max) {
            return None;
        }
        let mut best: Option<Candidate> = None;
        let mut closest = t_max;
        let mut leaf = |first: usize, count: usize, closest: &mut f32| {
            for k in first..first + count {
                let shape = self.top_shapes[self.top.order[k] as usize];
                if let Some((t, c)) = self.intersect_one(shape, ray, t_min, *closest) {
                    *closest = t;
                    best = Some(c);
                }
            }
        };
        // A world of a few shapes is one leaf: no traversal state to set up.
        match self.top.root_leaf() {
            Some((first, count)) => leaf(first, count, &mut closest),
            None => self.top.traverse(&BoxRay::new(ray.o, ray.d), t_min, &mut closest, leaf),
        }
        best.map(|c| self.finish(ray, c))
    }

    /// The hit of shape `i` with t ∈ (t_min, t_max) as reported in f32.
    #[inline]
    fn intersect_one(&self, i: u32, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, Candidate)> {
        let placed = &self.shapes[i as usize];
        match self.geometry[i as usize] {
            Geometry::AlignedBox(b) => {
                let h = analytic::aligned_box(&b, ray, t_min, t_max)?;
                Some((h.t, Candidate::Box(i, h)))
            }
            Geometry::Mesh { blas, mapped } => {
                let (o, d) = if mapped { object_ray(&placed.to_world, ray) } else { (ray.o, ray.d) };
                let (tri, slot, hit) = self.blas[blas as usize].intersect(o, d, t_min, t_max)?;
                Some((hit.t, Candidate::Triangle { shape: i, slot, tri, hit }))
            }
            Geometry::Analytic => {
                let o = placed.to_world.point_to_object(ray.o.as_dvec3());
                let d = placed.to_world.vector_to_object(ray.d.as_dvec3());
                let accept = |t: f64, e: f64| {
                    let t32 = t as f32;
                    t > e && t32 > t_min && t32 < t_max
                };
                let h = match &placed.shape {
                    Shape::Sphere { radius } => analytic::sphere(o, d, *radius as f64, accept),
                    Shape::Rectangle => analytic::planar(o, d, false, accept),
                    Shape::Disk => analytic::planar(o, d, true, accept),
                    Shape::Cuboid => analytic::cube(o, d, accept),
                    Shape::Mesh(_) => unreachable!("meshes have their own geometry"),
                }?;
                Some((h.t as f32, Candidate::Local(i, h)))
            }
        }
    }

    /// Works out the details of the winning candidate.
    fn finish(&self, ray: &Ray, c: Candidate) -> SurfaceHit {
        match c {
            Candidate::Box(shape, h) => {
                let Geometry::AlignedBox(b) = self.geometry[shape as usize] else { unreachable!() };
                let (p, p_error) = analytic::aligned_box_point(&b, ray, &h);
                let mut n = Vec3::ZERO;
                n[h.axis] = h.sign;
                let uv = analytic::aligned_box_uv(&b, p, h.axis);
                SurfaceHit { t: h.t, shape, prim: 0, p, p_error, n, ns: n, uv, t_error: 0.0 }
            }
            Candidate::Local(shape, h) => {
                let tr = &self.shapes[shape as usize].to_world;
                let (p, p_error) = world_point(tr, h.p, DVec3::ZERO);
                let n = tr.normal_to_world(h.n).normalize().as_vec3();
                let t = h.t as f32;
                let t_error = ((h.t_error + h.t.abs() * UNIT_ROUNDOFF as f64) as f32).next_up();
                SurfaceHit { t, shape, prim: 0, p, p_error, n, ns: n, uv: h.uv, t_error }
            }
            Candidate::Triangle { shape, slot, tri, hit } => self.finish_triangle(shape, slot, tri, hit),
        }
    }

    fn finish_triangle(&self, shape: u32, slot: usize, tri: u32, hit: TriangleHit) -> SurfaceHit {
        let placed = &self.shapes[shape as usize];
        let Geometry::Mesh { blas, mapped } = self.geometry[shape as usize] else { unreachable!() };
        let Shape::Mesh(mesh) = &placed.shape else { unreachable!() };
        let v = self.blas[blas as usize].vertices(slot);
        let tr = &placed.to_world;
        let (p_obj, err_obj) = barycentric_point(v, hit.b);
        // A ray spawned here is mapped back into object space and rounded to f32 there: the
        // offset must also cover that rounding, about one f32 ulp of the object point.
        let remap = if mapped { p_obj.abs() * (4.0 * UNIT_ROUNDOFF as f64) } else { DVec3::ZERO };
        let (p, p_error) = world_point(tr, p_obj, err_obj + remap);
        let (v0, v1, v2) = (v[0].as_dvec3(), v[1].as_dvec3(), v[2].as_dvec3());
        let n_obj = (v1 - v0).cross(v2 - v0);
        let n = tr.normal_to_world(n_obj).normalize().as_vec3();
        let [b0, b1, b2] = hit.b;
        // Read only by the shading attributes a mesh has: on a large mesh the index load is a
        // cache miss, which a mesh without normals and uvs need not take.
        let corners = || mesh.triangles[tri as usize];
        let ns = mesh
            .normals
            .as_ref()
            .map(|normals| {
                let [a, b, c] = corners().map(|i| normals[i as usize].as_dvec3());
                let s =
                    tr.normal_to_world(a * b0 as f64 + b * b1 as f64 + c * b2 as f64).normalize().as_vec3();
                if !s.is_finite() {
                    n
                } else if s.dot(n) < 0.0 {
                    -s
                } else {
                    s
                }
            })
            .unwrap_or(n);
        let uv = mesh
            .uvs
            .as_ref()
            .map(|uvs| {
                let [a, b, c] = corners().map(|i| uvs[i as usize]);
                a * b0 + b * b1 + c * b2
            })
            .unwrap_or(Vec2::new(b1, b2));
        // The object ray's own rounding moves t by a few ulps more.
        let t_error = if mapped { hit.t_error + hit.t.abs() * (4.0 * UNIT_ROUNDOFF) } else { hit.t_error };
        SurfaceHit { t: hit.t, shape, prim: tri, p, p_error, n, ns, uv, t_error }
    }
}

/// The world ray in the object space of `tr`, rounded to f32, with the same t.
#[inline]
pub(crate) fn object_ray(tr: &Transform, ray: &Ray) -> (Vec3, Vec3) {
    (tr.point_to_object(ray.o.as_dvec3()).as_vec3(), tr.vector_to_object(ray.d.as_dvec3()).as_vec3())
}

/// The f32 world point of the object point `p` (error `err` per axis) and its error bound:
/// the object error mapped by |M|, the f64 arithmetic, and the final rounding to f32.
#[inline]
fn world_point(tr: &Transform, p: DVec3, err: DVec3) -> (Vec3, Vec3) {
    let w = tr.point_to_world(p);
    let pf = w.as_vec3();
    let error = tr.abs_linear_times(err)
        + tr.point_magnitude(p) * F64_SLACK
        + pf.abs().as_dvec3() * UNIT_ROUNDOFF as f64
        + DVec3::splat(f32::MIN_POSITIVE as f64);
    (pf, (error.as_vec3() * (1.0 + 2.0 * UNIT_ROUNDOFF)).max(Vec3::splat(f32::MIN_POSITIVE)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::place_box;
    use crate::sampler::Sampler;
    use crate::sampling::sample_uniform_sphere;
    use crate::shape::test_meshes::{cube, icosphere};
    use crate::shape::triangle::ShearedRay;

    fn random_unit(s: &mut Sampler) -> Vec3 {
        sample_uniform_sphere(s.next_2d())
    }

    fn placed(shape: Shape, tr: Transform) -> PlacedShape {
        PlacedShape::new(shape, tr)
    }

    /// How many surfaces the ray crosses when continued past each hit.
    fn crossings(shapes: &Shapes, ray: &Ray) -> usize {
        let mut n = 0;
        let mut t_min = 0.0;
        while let Some(h) = shapes.intersect(ray, t_min, f32::INFINITY) {
            n += 1;
            assert!(h.continue_past() > t_min, "continue_past must advance");
            t_min = h.continue_past();
            assert!(n < 100, "runaway");
        }
        n
    }

    /// The placements the robustness tests run at: unit, tiny, huge, far away.
    fn placements() -> Vec<(f32, Transform)> {
        let rot = |t: Transform| t.rotate(Vec3::new(0.3, -1.0, 0.2), 0.7).unwrap();
        vec![
            (1.0, Transform::IDENTITY),
            (1e-4, Transform::scaling(Vec3::splat(1e-4)).unwrap()),
            (1e4, rot(Transform::scaling(Vec3::splat(1e4)).unwrap())),
            (1.0, rot(Transform::translation(Vec3::new(1e4, -3e3, 2e3)).unwrap())),
            // Tiny and off the origin, by as much as f32 resolves at that size.
            (
                1e-4,
                Transform::scaling(Vec3::splat(1e-4)).unwrap().translate(Vec3::new(1.0, -0.5, 0.3)).unwrap(),
            ),
        ]
    }

    #[test]
    fn closed_mesh_is_watertight_through_vertices_and_edges() {
        let mesh = icosphere(3, |_| 0.0);
        let mut s = Sampler::new(17, 0, 0);
        for (scale, placement) in placements() {
            let tr = placement;
            let centre = placement.point_to_world(DVec3::ZERO).as_vec3();
            // The mesh both instanced under the transform and baked into world vertices.
            let baked = TriangleMesh {
                positions: mesh.positions.iter().map(|p| tr.point_to_world(p.as_dvec3()).as_vec3()).collect(),
                ..mesh.clone()
            };
            for (label, shapes, tr) in [
                ("instanced", Shapes::build(vec![placed(Shape::Mesh(Arc::new(mesh.clone())), tr)]), tr),
                (
                    "baked",
                    Shapes::build(vec![placed(Shape::Mesh(Arc::new(baked.clone())), Transform::IDENTITY)]),
                    Transform::IDENTITY,
                ),
            ] {
                let verts = if label == "baked" { &baked.positions } else { &mesh.positions };
                let world = |p: Vec3| tr.point_to_world(p.as_dvec3()).as_vec3();
                let mut targets = Vec::new();
                for _ in 0..1500 {
                    let t = mesh.triangles[(s.next_f32() * mesh.triangles.len() as f32) as usize];
                    let k = (s.next_f32() * 3.0) as usize % 3;
                    let (a, b) = (world(verts[t[k] as usize]), world(verts[t[(k + 1) % 3] as usize]));
                    targets.push(a); // a vertex
                    targets.push(a + (b - a) * 0.5); // an edge midpoint
                    targets.push(a + (b - a) * s.next_f32()); // anywhere on an edge
                }
                for (i, &target) in targets.iter().enumerate() {
                    // From inside: exactly one crossing on the way out.
                    let inside = centre + random_unit(&mut s) * (0.8 * scale * s.next_f32());
                    let ray = Ray::new(inside, target - inside);
                    assert_eq!(
                        crossings(&shapes, &ray),
                        1,
                        "{label} scale {scale}: inside ray {i} to {target}"
                    );
                    // From outside, through the target and on through the interior: two.
                    let outside = centre + (target - centre) * 3.0 + random_unit(&mut s) * scale;
                    let ray = Ray::new(outside, target - outside);
                    assert_eq!(
                        crossings(&shapes, &ray),
                        2,
                        "{label} scale {scale}: outside ray {i} to {target}"
                    );
                }
                // Grazing: from just inside the surface (by more than the rounding error bounds
                // of a few ulps of the position, within which the side of a point is
                // undecidable), nearly tangent.
                for i in 0..2000 {
                    let v = verts[(s.next_f32() * verts.len() as f32) as usize % verts.len()];
                    let radial = (world(v) - centre).normalize();
                    // Far from the origin the resolution of f32 itself sets the inset.
                    let inset = 1e-4f32.max(32.0 * f32::EPSILON * centre.abs().max_element() / scale);
                    let o = centre + (world(v) - centre) * (1.0 - inset - 1e-3 * s.next_f32());
                    let tangent = radial.cross(random_unit(&mut s)).normalize();
                    let d = tangent + radial * (2e-3 * (s.next_f32() - 0.5));
                    let ray = Ray::new(o, d);
                    assert_eq!(crossings(&shapes, &ray), 1, "{label} scale {scale}: grazing ray {i}");
                }
            }
        }
    }

    #[test]
    fn spawned_rays_never_rehit_their_surface() {
        let mesh = Arc::new(icosphere(3, |p| 0.05 * (7.0 * p.x).sin() * (5.0 * p.y).cos()));
        let mut s = Sampler::new(23, 0, 0);
        let mut tested = 0;
        for (scale, tr) in placements() {
            let sq = Transform::scaling(Vec3::new(1.0, 0.5, 2.0)).unwrap().then(&tr).unwrap();
            for (label, shape, tr) in [
                ("sphere", Shape::Sphere { radius: 1.0 }, tr),
                ("ellipsoid", Shape::Sphere { radius: 1.0 }, sq),
                ("mesh", Shape::Mesh(mesh.clone()), tr),
            ] {
                let shapes = Shapes::build(vec![placed(shape, tr)]);
                let centre = tr.point_to_world(DVec3::ZERO).as_vec3();
                for _ in 0..7_000 {
                    // Rays from outside and from inside.
                    let o = if s.next_f32() < 0.5 {
                        centre + random_unit(&mut s) * (3.0 * scale)
                    } else {
                        centre + random_unit(&mut s) * (0.3 * scale * s.next_f32())
                    };
                    let target = centre + random_unit(&mut s) * (0.5 * scale);
                    let ray = Ray::new(o, target - o);
                    let Some(h) = shapes.intersect(&ray, 0.0, f32::INFINITY) else { continue };
                    tested += 1;
                    let reflected = ray.d - h.n * (2.0 * ray.d.dot(h.n));
                    for d in [reflected, ray.d] {
                        let spawned = h.spawn_ray(d);
                        if let Some(again) = shapes.intersect(&spawned, 0.0, f32::INFINITY) {
                            // Whatever is hit again lies a chord away, not a rounding error.
                            let cos = d.normalize().dot(h.n).abs();
                            assert!(
                                again.t > 1e-3 * scale * cos && (label != "mesh" || again.prim != h.prim),
                                "{label} scale {scale}: re-hit at t = {} (cos {cos}) from {:?}",
                                again.t,
                                h
                            );
                        }
                    }
                }
            }
        }
        assert!(tested > 50_000, "{tested}");
    }

    /// Roots of F(t) = |M⁻¹(o + t d) |² − r² by scanning and bisection in f64: a reference
    /// unrelated to the quadratic formula.
    fn sphere_reference(tr: &Transform, r: f64, ray: &Ray) -> Option<f64> {
        let f = |t: f64| {
            let p = tr.point_to_object(ray.o.as_dvec3() + ray.d.as_dvec3() * t);
            p.length_squared() - r * r
        };
        let (mut a, steps, span) = (0.0, 20_000, 40.0);
        for i in 1..=steps {
            let b = span * i as f64 / steps as f64;
            if f(a) * f(b) < 0.0 {
                let (mut lo, mut hi) = (a, b);
                for _ in 0..100 {
                    let m = 0.5 * (lo + hi);
                    if f(lo) * f(m) <= 0.0 { hi = m } else { lo = m }
                }
                return Some(0.5 * (lo + hi));
            }
            a = b;
        }
        None
    }

    #[test]
    fn analytic_shapes_match_references() {
        let mut s = Sampler::new(31, 0, 0);
        let tr = Transform::scaling(Vec3::new(1.5, 0.7, 1.1))
            .unwrap()
            .rotate(Vec3::new(1.0, 2.0, -0.5), 0.9)
            .unwrap()
            .translate(Vec3::new(0.5, -1.0, 2.0))
            .unwrap();
        let centre = tr.point_to_world(DVec3::ZERO).as_vec3();
        let sphere = Shapes::build(vec![placed(Shape::Sphere { radius: 1.3 }, tr)]);
        let cuboid = Shapes::build(vec![placed(Shape::Cuboid, tr)]);
        let cube_mesh = Shapes::build(vec![placed(Shape::Mesh(Arc::new(cube())), tr)]);
        let rect = Shapes::build(vec![placed(Shape::Rectangle, tr)]);
        let disk = Shapes::build(vec![placed(Shape::Disk, tr)]);
        let (mut n_sphere, mut n_cube, mut n_rect, mut n_disk) = (0, 0, 0, 0);
        for _ in 0..1500 {
            let o = centre + random_unit(&mut s) * 6.0;
            let ray = Ray::new(o, centre + random_unit(&mut s) * 2.0 - o);
            // Sphere: against bisection.
            let got = sphere.intersect(&ray, 0.0, f32::INFINITY);
            match (got, sphere_reference(&tr, 1.3, &ray)) {
                (Some(h), Some(t)) => {
                    assert!((h.t as f64 - t).abs() < 1e-5, "{} vs {t}", h.t);
                    let p_obj = tr.point_to_object(h.p.as_dvec3());
                    assert!((p_obj.length() - 1.3).abs() < 1e-5);
                    let n_expected = tr.normal_to_world(p_obj).normalize().as_vec3();
                    assert!((h.n - n_expected).length() < 1e-4);
                    assert!((h.p - ray.at(h.t)).length() < 1e-4);
                    n_sphere += 1;
                }
                (None, None) => {}
                (g, r) => panic!("sphere {g:?} vs reference {r:?}"),
            }
            // Cuboid: against the same cube as a watertight mesh.
            let (a, b) =
                (cuboid.intersect(&ray, 0.0, f32::INFINITY), cube_mesh.intersect(&ray, 0.0, f32::INFINITY));
            assert_eq!(a.is_some(), b.is_some());
            if let (Some(a), Some(b)) = (a, b) {
                assert!((a.t - b.t).abs() < 1e-5 && (a.n - b.n).length() < 1e-5, "{a:?} vs {b:?}");
                let exit_a = cuboid.intersect(&ray, a.continue_past(), f32::INFINITY).unwrap();
                let exit_b = cube_mesh.intersect(&ray, b.continue_past(), f32::INFINITY).unwrap();
                assert!((exit_a.t - exit_b.t).abs() < 1e-5);
                n_cube += 1;
            }
            // Rectangle and disk: against the world plane through three mapped points.
            let w = |x: f64, y: f64| tr.point_to_world(DVec3::new(x, y, 0.0));
            let (p0, px, py) = (w(0.0, 0.0), w(1.0, 0.0), w(0.0, 1.0));
            let normal = (px - p0).cross(py - p0);
            let t_plane = (p0 - ray.o.as_dvec3()).dot(normal) / ray.d.as_dvec3().dot(normal);
            let local = tr.point_to_object(ray.o.as_dvec3() + ray.d.as_dvec3() * t_plane);
            let in_rect = t_plane > 0.0 && local.x.abs() <= 1.0 && local.y.abs() <= 1.0;
            let in_disk = t_plane > 0.0 && local.x * local.x + local.y * local.y <= 1.0;
            for (shapes, inside, count) in [(&rect, in_rect, &mut n_rect), (&disk, in_disk, &mut n_disk)] {
                let h = shapes.intersect(&ray, 0.0, f32::INFINITY);
                assert_eq!(h.is_some(), inside, "{local}");
                if let Some(h) = h {
                    assert!((h.t as f64 - t_plane).abs() < 1e-5);
                    assert!(
                        (h.n.as_dvec3() - normal.normalize()).length() < 1e-5,
                        "normal +z maps to the plane's"
                    );
                    *count += 1;
                }
            }
        }
        assert!(
            n_sphere > 300 && n_cube > 300 && n_rect > 50 && n_disk > 50,
            "{n_sphere} {n_cube} {n_rect} {n_disk}"
        );
    }

    #[test]
    fn bvh_closest_hit_equals_brute_force() {
        let mut s = Sampler::new(41, 0, 0);
        // A soup of random triangles, instanced three times, among analytic shapes.
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for i in 0..600u32 {
            let c = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 4.0 - 2.0;
            for _ in 0..3 {
                positions.push(c + random_unit(&mut s) * 0.3);
            }
            triangles.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        let soup = Arc::new(TriangleMesh { positions, normals: None, uvs: None, triangles });
        let t = |v: Vec3| Transform::translation(v).unwrap();
        let list = vec![
            placed(Shape::Mesh(soup.clone()), Transform::IDENTITY),
            placed(Shape::Mesh(soup.clone()), t(Vec3::X * 3.0).rotate(Vec3::Y, 0.4).unwrap()),
            placed(Shape::Sphere { radius: 0.5 }, t(Vec3::new(0.0, 2.5, 0.0))),
            placed(Shape::Mesh(soup.clone()), Transform::scaling(Vec3::new(0.5, 2.0, 1.0)).unwrap()),
            placed(
                Shape::Cuboid,
                Transform::scaling(Vec3::splat(0.3)).unwrap().translate(Vec3::new(-2.0, 0.0, 1.0)).unwrap(),
            ),
            placed(Shape::Disk, t(Vec3::new(1.0, -2.0, 0.0))),
            placed(Shape::Rectangle, t(Vec3::new(-1.0, -2.0, 0.5)).rotate(Vec3::X, 1.0).unwrap()),
        ];
        let shapes = Shapes::build(list);
        assert_eq!(shapes.blas.len(), 1, "one bottom level shared by three instances");
        let brute = |ray: &Ray, t_min: f32, t_max: f32| -> Option<(f32, u32, u32)> {
            let mut best: Option<(f32, u32, u32)> = None;
            for i in 0..shapes.len() as u32 {
                let limit = best.map_or(t_max, |b| b.0);
                let hit = match (&shapes.get(i as usize).shape, shapes.geometry[i as usize]) {
                    (Shape::Mesh(m), Geometry::Mesh { mapped, .. }) => {
                        let tr = &shapes.get(i as usize).to_world;
                        let (o, d) = if mapped { object_ray(tr, ray) } else { (ray.o, ray.d) };
                        let sheared = ShearedRay::new(o, d);
                        let mut b: Option<(f32, u32, u32)> = None;
                        for (k, tri) in m.triangles.iter().enumerate() {
                            let v = tri.map(|j| m.positions[j as usize]);
                            let lim = b.map_or(limit, |b| b.0);
                            if let Some(h) = sheared.intersect(&v, lim)
                                && h.t > t_min
                                && h.t < lim
                            {
                                b = Some((h.t, i, k as u32));
                            }
                        }
                        b
                    }
                    _ => shapes.intersect_one(i, ray, t_min, limit).map(|(t, _)| (t, i, 0)),
                };
                if hit.is_some() {
                    best = hit;
                }
            }
            best
        };
        let mut hits = 0;
        for _ in 0..3000 {
            let o = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 10.0 - 5.0;
            let ray = Ray::new(o, random_unit(&mut s));
            let t_min = if s.next_f32() < 0.3 { s.next_f32() * 2.0 } else { 0.0 };
            let got = shapes.intersect(&ray, t_min, f32::INFINITY).map(|h| (h.t, h.shape, h.prim));
            let want = brute(&ray, t_min, f32::INFINITY);
            match (got, want) {
                (Some(g), Some(w)) => {
                    assert_eq!(g.0.to_bits(), w.0.to_bits(), "{g:?} vs {w:?}");
                    hits += 1;
                }
                (g, w) => assert_eq!(g, w),
            }
        }
        assert!(hits > 300, "{hits}");
    }

    #[test]
    fn axis_aligned_cuboid_is_bit_equal_to_the_medium_box() {
        let scale = Vec3::new(0.3, 1.7, 0.05);
        let shift = Vec3::new(0.1, -2.0, 5.0);
        let tr = Transform::scaling(scale).unwrap().translate(shift).unwrap();
        let p = placed(Shape::Cuboid, tr);
        let b = p.axis_aligned_box().unwrap();
        let (medium_box, frame) = place_box(tr.to_world(), DVec3::NEG_ONE, DVec3::ONE).unwrap();
        assert!(frame.is_none());
        assert_eq!(b, medium_box, "the same f32 box as the medium's placement");
        let shapes = Shapes::build(vec![p]);
        assert_eq!(shapes.bounds(), Some(b));
        let mut s = Sampler::new(5, 0, 0);
        let mut n = 0;
        for _ in 0..20_000 {
            let o = shift + (Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - 1.0) * scale * 3.0;
            let ray = Ray::new(o, random_unit(&mut s));
            let hit = shapes.intersect(&ray, 0.0, f32::INFINITY);
            match b.intersect(&ray, 0.0, f32::INFINITY) {
                None => assert!(hit.is_none()),
                Some((t0, t1)) => {
                    let h = hit.unwrap();
                    if t0 > 0.0 {
                        assert_eq!(h.t.to_bits(), t0.to_bits());
                        assert_eq!(h.continue_past(), h.t);
                        let far = shapes.intersect(&ray, h.continue_past(), f32::INFINITY).unwrap();
                        assert_eq!(far.t.to_bits(), t1.to_bits());
                        assert!(shapes.intersect(&ray, far.continue_past(), f32::INFINITY).is_none());
                        assert!(h.n.dot(ray.d) < 0.0 && far.n.dot(ray.d) > 0.0);
                        n += 1;
                    } else if t1 > 0.0 {
                        assert_eq!(h.t.to_bits(), t1.to_bits());
                    }
                }
            }
        }
        assert!(n > 500, "{n}");
        // Rotated: no longer the medium's box.
        assert!(placed(Shape::Cuboid, tr.rotate(Vec3::Z, 0.1).unwrap()).axis_aligned_box().is_none());
    }

    #[test]
    fn bad_rays_and_extreme_scales() {
        let shapes = Shapes::build(vec![
            placed(Shape::Sphere { radius: 1.0 }, Transform::IDENTITY),
            placed(
                Shape::Mesh(Arc::new(icosphere(1, |_| 0.0))),
                Transform::translation(Vec3::X * 3.0).unwrap(),
            ),
            placed(Shape::Cuboid, Transform::translation(Vec3::X * -3.0).unwrap()),
        ]);
        let nan = Vec3::new(f32::NAN, 0.0, 0.0);
        let inf = Vec3::new(f32::INFINITY, 0.0, 0.0);
        for (o, d) in
            [(nan, Vec3::Z), (Vec3::ZERO, nan), (inf, Vec3::X), (Vec3::ZERO, inf), (Vec3::ZERO, Vec3::ZERO)]
        {
            assert!(shapes.intersect(&Ray { o, d }, 0.0, f32::INFINITY).is_none());
        }
        let ray = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
        assert!(shapes.intersect(&ray, f32::NAN, f32::INFINITY).is_none());
        assert!(shapes.intersect(&ray, 0.0, f32::NAN).is_none());
        assert!(Shapes::build(Vec::new()).intersect(&ray, 0.0, f32::INFINITY).is_none());
        assert_eq!(Shapes::build(Vec::new()).bounds(), None);
        // Huge and tiny placements.
        for scale in [1e6f32, 1e-6] {
            for shape in
                [Shape::Sphere { radius: 1.0 }, Shape::Mesh(Arc::new(icosphere(2, |_| 0.0))), Shape::Cuboid]
            {
                let shapes =
                    Shapes::build(vec![placed(shape, Transform::scaling(Vec3::splat(scale)).unwrap())]);
                let ray = Ray::new(Vec3::new(0.0, 0.0, -5.0 * scale), Vec3::Z);
                let h = shapes.intersect(&ray, 0.0, f32::INFINITY).unwrap();
                assert!((h.t / (4.0 * scale) - 1.0).abs() < 2e-3, "{scale}: {}", h.t);
                let exit = shapes.intersect(&ray, h.continue_past(), f32::INFINITY).unwrap();
                assert!((exit.t / (6.0 * scale) - 1.0).abs() < 2e-3);
            }
        }
    }
}
