//! Sampling points on placed shapes for area lights, with the matching solid-angle densities.
//!
//! | shape | strategy | density |
//! |-------|----------|---------|
//! | sphere (similarity placement), reference outside | uniform in the cone of directions it subtends (pbrt-v4, §6.2.4) | 1 / (2π (1 − cos θ_max)) on the visible cap |
//! | sphere otherwise | uniform in object-space area | area density mapped by the local area stretch |
//! | rectangle, disk | uniform in area | 1/A · d² / \|cos θ\| |
//! | cuboid | a face by world area, then uniform on it | 1/A · d² / \|cos θ\| |
//! | mesh | a triangle by world area (CDF), then uniform on it | 1/A · d² / \|cos θ\| |
//!
//! A placement maps object area dA to world area |det M| / |Mᵀ n| dA (n the unit world
//! normal), constant on each planar piece: so every planar shape is sampled uniformly in world
//! area, and only a sphere under a non-uniform scale needs the local stretch.

use std::f64::consts::PI;
use std::sync::Arc;

use glam::{DVec3, Vec3};

use super::mesh::TriangleMesh;
use super::shapes::{PlacedShape, Shape};
use super::transform::Transform;

/// A point sampled on a shape as seen from a reference point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeSample {
    /// The point on the surface (world).
    pub p: Vec3,
    /// The unit geometric normal there, oriented as the shape defines.
    pub n: Vec3,
    /// Unit direction from the reference point to `p`.
    pub wi: Vec3,
    /// Distance from the reference point to `p`.
    pub dist: f32,
    /// Density per unit solid angle at the reference point.
    pub pdf: f32,
}

/// World-space triangle areas of a placed mesh, as a CDF for choosing a triangle.
#[derive(Clone, Debug)]
pub(crate) struct MeshAreas {
    /// `cdf[i]`: the area of triangles `0..=i` over the total; the last entry is 1.
    cdf: Vec<f64>,
    total: f64,
}

impl MeshAreas {
    pub(crate) fn new(mesh: &TriangleMesh, tr: &Transform) -> Self {
        let mut cdf = Vec::with_capacity(mesh.triangles.len());
        let mut total = 0.0;
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| tr.point_to_world(mesh.positions[i as usize].as_dvec3()));
            total += 0.5 * (b - a).cross(c - a).length();
            cdf.push(total);
        }
        for c in &mut cdf {
            *c /= total;
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        Self { cdf, total }
    }

    /// Memory in bytes.
    pub(crate) fn bytes(&self) -> usize {
        self.cdf.len() * size_of::<f64>()
    }

    /// The triangle whose CDF interval holds `u`, and `u` remapped to [0, 1) within it.
    fn choose(&self, u: f64) -> (usize, f64) {
        let i = self.cdf.partition_point(|&c| c <= u).min(self.cdf.len() - 1);
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let w = self.cdf[i] - lo;
        let r = if w > 0.0 { ((u - lo) / w).clamp(0.0, 1.0 - f64::EPSILON) } else { 0.0 };
        (i, r)
    }
}

/// Unit square → unit disk, area-preserving (Shirley and Chiu's concentric map).
fn concentric_disk(u: [f64; 2]) -> (f64, f64) {
    let (a, b) = (2.0 * u[0] - 1.0, 2.0 * u[1] - 1.0);
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    let (r, phi) =
        if a.abs() > b.abs() { (a, PI / 4.0 * (b / a)) } else { (b, PI / 2.0 - PI / 4.0 * (a / b)) };
    (r * phi.cos(), r * phi.sin())
}

/// Uniform direction on the unit sphere (f64; the same law as `sampling::sample_uniform_sphere`).
fn uniform_sphere(u: [f64; 2]) -> DVec3 {
    let z = 1.0 - 2.0 * u[0];
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u[1];
    DVec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A world sphere (centre, radius) seen from outside: the cone it subtends.
struct Cone {
    centre: DVec3,
    radius: f64,
    /// Distance from the reference point to the centre.
    dc: f64,
    /// sin θ_max = radius / dc.
    sin_max: f64,
    /// 1 − cos θ_max, computed without cancellation.
    one_minus_cos_max: f64,
}

impl Cone {
    fn pdf(&self) -> f64 {
        1.0 / (2.0 * PI * self.one_minus_cos_max)
    }
}

impl PlacedShape {
    /// The world-space sphere of a sphere placed by a similarity (None otherwise).
    fn world_sphere(&self) -> Option<(DVec3, f64)> {
        let Shape::Sphere { radius } = self.shape else { return None };
        let c = self.to_world.similarity_scale()?;
        Some((self.to_world.point_to_world(DVec3::ZERO), c * radius as f64))
    }

    /// The cone a similarity-placed sphere subtends from `ref_p`, if `ref_p` is outside it.
    fn cone_from(&self, ref_p: DVec3) -> Option<Cone> {
        let (centre, radius) = self.world_sphere()?;
        let dc2 = (ref_p - centre).length_squared();
        let r2 = radius * radius;
        if dc2 <= r2 {
            return None;
        }
        let sin2 = r2 / dc2;
        let cos_max = (1.0 - sin2).max(0.0).sqrt();
        Some(Cone {
            centre,
            radius,
            dc: dc2.sqrt(),
            sin_max: sin2.sqrt(),
            one_minus_cos_max: sin2 / (1.0 + cos_max),
        })
    }

    /// Local world/object area ratio |det M| / |Mᵀ n| at a point with unit world normal `n`.
    fn area_stretch(&self, n: DVec3) -> f64 {
        self.to_world.determinant().abs() / self.to_world.normal_to_object(n).length()
    }

    /// World area of face pairs ±axis of the cube, each face's object area being 4.
    fn cube_face_area(&self, axis: usize) -> f64 {
        let mut e = DVec3::ZERO;
        e[axis] = 1.0;
        4.0 * self.to_world.determinant().abs() * self.to_world.normal_to_world(e).length()
    }

    fn mesh_areas(&self) -> Option<&Arc<MeshAreas>> {
        let Shape::Mesh(mesh) = &self.shape else { return None };
        if mesh.triangles.is_empty() {
            return None;
        }
        Some(self.areas.get_or_init(|| Arc::new(MeshAreas::new(mesh, &self.to_world))))
    }

    /// World-space surface area. A sphere under a non-uniform scale (an ellipsoid, which has
    /// no closed form) is integrated numerically to about 1e-9 relative.
    pub fn area(&self) -> f32 {
        let det = self.to_world.determinant().abs();
        let a = match &self.shape {
            Shape::Sphere { radius } => {
                let r = *radius as f64;
                match self.to_world.similarity_scale() {
                    Some(c) => 4.0 * PI * (c * r) * (c * r),
                    None => {
                        // Midpoint rule in (θ, φ): the integrand is smooth and periodic.
                        let (nt, np) = (96, 192);
                        let mut sum = 0.0;
                        for i in 0..nt {
                            let theta = PI * (i as f64 + 0.5) / nt as f64;
                            for j in 0..np {
                                let phi = 2.0 * PI * (j as f64 + 0.5) / np as f64;
                                let n =
                                    DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
                                sum += self.to_world.normal_to_world(n).length() * theta.sin();
                            }
                        }
                        det * r * r * sum * (PI / nt as f64) * (2.0 * PI / np as f64)
                    }
                }
            }
            Shape::Rectangle => 4.0 * det * self.to_world.normal_to_world(DVec3::Z).length(),
            Shape::Disk => PI * det * self.to_world.normal_to_world(DVec3::Z).length(),
            Shape::Cuboid => 2.0 * (0..3).map(|a| self.cube_face_area(a)).sum::<f64>(),
            Shape::Mesh(_) => self.mesh_areas().map_or(0.0, |m| m.total),
        };
        a as f32
    }

    /// A point on the shape for lighting `ref_p`, drawn from `u ∈ [0, 1)²`, with its density
    /// per solid angle at `ref_p`; None when the sample has no density (the point seen edge-on,
    /// or at `ref_p` itself).
    pub fn sample_towards(&self, ref_p: Vec3, u: [f32; 2]) -> Option<ShapeSample> {
        let r = ref_p.as_dvec3();
        let u = [u[0] as f64, u[1] as f64];

        // Sphere seen from outside: uniform in the cone of directions.
        if let Some(cone) = self.cone_from(r) {
            let cos_theta = 1.0 - u[0] * cone.one_minus_cos_max;
            let sin2_theta = (u[0] * cone.one_minus_cos_max) * (2.0 - u[0] * cone.one_minus_cos_max);
            // The angle α at the centre between the reference and the point (law of sines in
            // the triangle reference–centre–point; the near intersection).
            let ratio = sin2_theta / (cone.sin_max * cone.sin_max);
            let cos_alpha =
                (sin2_theta / cone.sin_max + cos_theta * (1.0 - ratio).max(0.0).sqrt()).clamp(-1.0, 1.0);
            let sin_alpha = (1.0 - cos_alpha * cos_alpha).max(0.0).sqrt();
            let axis = (r - cone.centre) / cone.dc;
            let (b1, b2) = axis.any_orthonormal_pair();
            let phi = 2.0 * PI * u[1];
            let n = axis * cos_alpha + (b1 * phi.cos() + b2 * phi.sin()) * sin_alpha;
            let p = cone.centre + n * cone.radius;
            let to = p - r;
            let dist = to.length();
            if dist.is_nan() || dist <= 0.0 {
                return None;
            }
            return Some(ShapeSample {
                p: p.as_vec3(),
                n: n.as_vec3(),
                wi: (to / dist).as_vec3(),
                dist: dist as f32,
                pdf: cone.pdf() as f32,
            });
        }

        // Everything else: uniform in world area (a sphere under a non-uniform scale: in object
        // area), converted to solid angle.
        let tr = &self.to_world;
        let (p_obj, n_obj) = match &self.shape {
            Shape::Sphere { radius } => {
                let n = uniform_sphere(u);
                (n * *radius as f64, n)
            }
            Shape::Rectangle => (DVec3::new(2.0 * u[0] - 1.0, 2.0 * u[1] - 1.0, 0.0), DVec3::Z),
            Shape::Disk => {
                let (x, y) = concentric_disk(u);
                (DVec3::new(x, y, 0.0), DVec3::Z)
            }
            Shape::Cuboid => {
                // Six faces by world area: axis a's two faces weigh cube_face_area(a) each.
                let w = [self.cube_face_area(0), self.cube_face_area(1), self.cube_face_area(2)];
                let total = 2.0 * (w[0] + w[1] + w[2]);
                let mut x = u[0] * total;
                let mut face = 5;
                for f in 0..6 {
                    if x < w[f / 2] || f == 5 {
                        face = f;
                        break;
                    }
                    x -= w[f / 2];
                }
                let axis = face / 2;
                let sign = if face % 2 == 0 { -1.0 } else { 1.0 };
                let s = (x / w[axis]).clamp(0.0, 1.0);
                let mut p = DVec3::ZERO;
                p[axis] = sign;
                p[(axis + 1) % 3] = 2.0 * s - 1.0;
                p[(axis + 2) % 3] = 2.0 * u[1] - 1.0;
                let mut n = DVec3::ZERO;
                n[axis] = sign;
                (p, n)
            }
            Shape::Mesh(mesh) => {
                let areas = self.mesh_areas()?;
                let (i, u0) = areas.choose(u[0]);
                let [a, b, c] = mesh.triangles[i].map(|k| mesh.positions[k as usize].as_dvec3());
                let s = u0.sqrt();
                let (b0, b1) = (1.0 - s, u[1] * s);
                (a * b0 + b * b1 + c * (1.0 - b0 - b1), (b - a).cross(c - a))
            }
        };
        let p = tr.point_to_world(p_obj);
        let n = tr.normal_to_world(n_obj).normalize();
        let to = p - r;
        let dist = to.length();
        let wi = to / dist;
        let cos = n.dot(wi).abs();
        let pdf = self.area_pdf(n) * dist * dist / cos;
        if !(dist > 0.0 && cos > 0.0 && pdf.is_finite()) {
            return None;
        }
        Some(ShapeSample {
            p: p.as_vec3(),
            n: n.as_vec3(),
            wi: wi.as_vec3(),
            dist: dist as f32,
            pdf: pdf as f32,
        })
    }

    /// Density per unit world area of the area-sampling strategies at a point with unit world
    /// normal `n`.
    fn area_pdf(&self, n: DVec3) -> f64 {
        match &self.shape {
            Shape::Sphere { radius } if self.to_world.similarity_scale().is_none() => {
                let r = *radius as f64;
                1.0 / (4.0 * PI * r * r * self.area_stretch(n))
            }
            Shape::Mesh(_) => self.mesh_areas().map_or(0.0, |m| 1.0 / m.total),
            _ => 1.0 / self.area() as f64,
        }
    }

    /// The solid-angle density at `ref_p` with which [`PlacedShape::sample_towards`] draws the
    /// point `p` (on this shape, with unit normal `n`): for MIS when a ray hits an emitter.
    /// Zero on the far side of a sphere seen from outside, which the cone never samples.
    pub fn pdf_towards(&self, ref_p: Vec3, p: Vec3, n: Vec3) -> f32 {
        let r = ref_p.as_dvec3();
        let (p, n) = (p.as_dvec3(), n.as_dvec3());
        if let Some(cone) = self.cone_from(r) {
            return if (r - p).dot(n) > 0.0 { cone.pdf() as f32 } else { 0.0 };
        }
        let to = p - r;
        let dist2 = to.length_squared();
        let cos = n.dot(to).abs() / dist2.sqrt();
        if cos.is_nan() || cos <= 0.0 {
            return 0.0;
        }
        (self.area_pdf(n) * dist2 / cos) as f32
    }

    /// Memory of the sampling tables made so far, in bytes.
    pub fn sampling_bytes(&self) -> usize {
        self.areas.get().map_or(0, |a| a.bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Ray;
    use crate::sampler::Sampler;
    use crate::shape::Shapes;
    use crate::shape::test_meshes::icosphere;
    use crate::stats::TestFamily;
    use crate::stats::sphere::{SphereGrid, chi2_with_probabilities};

    /// The cases: a label, the placed shape, a reference point.
    fn cases() -> Vec<(&'static str, PlacedShape, Vec3)> {
        let t = |s: Vec3, axis: Vec3, angle: f32, at: Vec3| {
            Transform::scaling(s).unwrap().rotate(axis, angle).unwrap().translate(at).unwrap()
        };
        let at = Vec3::new(0.5, -0.3, 1.0);
        let bumpy = Arc::new(icosphere(2, |p| 0.15 * (4.0 * p.x).sin() * (3.0 * p.z).cos()));
        vec![
            (
                "sphere from outside",
                PlacedShape::new(Shape::Sphere { radius: 0.7 }, t(Vec3::splat(1.3), Vec3::Y, 0.4, at)),
                Vec3::new(2.0, 1.0, -0.5),
            ),
            (
                "sphere from afar",
                PlacedShape::new(Shape::Sphere { radius: 0.5 }, t(Vec3::ONE, Vec3::Y, 0.0, at)),
                at + Vec3::new(1.5, 1.0, 2.0),
            ),
            (
                "sphere from inside",
                PlacedShape::new(Shape::Sphere { radius: 1.0 }, t(Vec3::splat(2.0), Vec3::X, 1.0, at)),
                at + Vec3::new(0.9, -0.5, 0.3),
            ),
            (
                "ellipsoid",
                PlacedShape::new(
                    Shape::Sphere { radius: 1.0 },
                    t(Vec3::new(1.0, 0.4, 0.7), Vec3::Z, 0.6, at),
                ),
                at + Vec3::new(-0.5, 1.5, 1.0),
            ),
            (
                "rectangle",
                PlacedShape::new(
                    Shape::Rectangle,
                    t(Vec3::new(1.2, 0.5, 1.0), Vec3::new(1.0, 1.0, 0.0), 0.8, at),
                ),
                at + Vec3::new(0.3, -1.0, 1.2),
            ),
            (
                "disk",
                PlacedShape::new(Shape::Disk, t(Vec3::new(0.6, 1.1, 1.0), Vec3::X, -0.5, at)),
                at + Vec3::new(-0.4, 0.8, 1.0),
            ),
            (
                "cuboid",
                PlacedShape::new(
                    Shape::Cuboid,
                    t(Vec3::new(0.3, 0.8, 0.5), Vec3::new(1.0, -2.0, 0.5), 0.7, at),
                ),
                at + Vec3::new(1.3, 0.5, -1.0),
            ),
            (
                "mesh",
                PlacedShape::new(
                    Shape::Mesh(bumpy),
                    t(Vec3::new(0.9, 0.6, 1.2), Vec3::new(0.0, 1.0, 1.0), 0.9, at),
                ),
                at + Vec3::new(-1.5, 1.0, 1.4),
            ),
        ]
    }

    /// Density per solid angle of directions from `ref_p`: the sampler may return a point
    /// anywhere along the direction, so the densities of all the crossings add up.
    fn direction_pdf(shapes: &Shapes, ref_p: Vec3, w: Vec3) -> f64 {
        let ray = Ray::new(ref_p, w);
        let mut sum = 0.0;
        let mut t_min = 0.0;
        while let Some(h) = shapes.intersect(&ray, t_min, f32::INFINITY) {
            sum += shapes.get(0).pdf_towards(ref_p, h.p, h.n) as f64;
            t_min = h.continue_past();
        }
        sum
    }

    /// Quadrature points of the surface of an ellipsoid or a mesh — (world point, unit world
    /// normal, world area) — from the mapped tangents, independently of the sampler's
    /// area formulas (None for the other shapes).
    fn surface_points(placed: &PlacedShape) -> Option<Vec<(DVec3, DVec3, f64)>> {
        let tr = &placed.to_world;
        let w = |p: DVec3| tr.point_to_world(p);
        let mut out = Vec::new();
        match &placed.shape {
            Shape::Sphere { radius } if tr.similarity_scale().is_none() => {
                let r = *radius as f64;
                let (nt, np) = (600, 1200);
                let (dt, dp) = (PI / nt as f64, 2.0 * PI / np as f64);
                for i in 0..nt {
                    let theta = (i as f64 + 0.5) * dt;
                    for j in 0..np {
                        let phi = (j as f64 + 0.5) * dp;
                        let (st, ct, sp, cp) = (theta.sin(), theta.cos(), phi.sin(), phi.cos());
                        let p = DVec3::new(st * cp, st * sp, ct) * r;
                        let d_theta = tr.to_world().matrix3 * (DVec3::new(ct * cp, ct * sp, -st) * r);
                        let d_phi = tr.to_world().matrix3 * (DVec3::new(-st * sp, st * cp, 0.0) * r);
                        let c = d_theta.cross(d_phi);
                        let n = c.normalize() * c.dot(w(p) - w(DVec3::ZERO)).signum();
                        out.push((w(p), n, c.length() * dt * dp));
                    }
                }
            }
            Shape::Mesh(mesh) => {
                let k = 12;
                for t in &mesh.triangles {
                    let [a, b, c] = t.map(|i| w(mesh.positions[i as usize].as_dvec3()));
                    let cross = (b - a).cross(c - a);
                    let n = tr
                        .normal_to_world(
                            (mesh.positions[t[1] as usize] - mesh.positions[t[0] as usize])
                                .cross(mesh.positions[t[2] as usize] - mesh.positions[t[0] as usize])
                                .as_dvec3(),
                        )
                        .normalize();
                    let small = 0.5 * cross.length() / (k * k) as f64;
                    // k² congruent sub-triangles: centroids of the upright and inverted ones.
                    for i in 0..k {
                        for j in 0..k - i {
                            let at = |u: f64, v: f64| a + (b - a) * (u / k as f64) + (c - a) * (v / k as f64);
                            let (i, j) = (i as f64, j as f64);
                            out.push((at(i + 1.0 / 3.0, j + 1.0 / 3.0), n, small));
                            if i + j + 2.0 <= k as f64 {
                                out.push((at(i + 2.0 / 3.0, j + 2.0 / 3.0), n, small));
                            }
                        }
                    }
                }
            }
            _ => return None,
        }
        Some(out)
    }

    #[test]
    fn chi2_samples_follow_pdf_towards() {
        let cases = cases();
        let mut fam = TestFamily::new(0.01, cases.len());
        for (i, (label, placed, ref_p)) in cases.into_iter().enumerate() {
            let shapes = Shapes::build(vec![placed.clone()]);
            // Rows not aligned with the shape's outline: the quadrature's error at a
            // discontinuity then varies in sign from cell to cell instead of adding up.
            let grid = SphereGrid::new(Vec3::new(0.2, 1.0, -0.4), 16, 32);
            let probs = match surface_points(&placed) {
                // Seen from outside, the direction density of area sampling on a curved or
                // faceted surface is singular at the silhouette (d²/cos θ), which quadrature in
                // direction space cannot integrate: there the cells' probabilities are summed
                // over the surface instead, from pdf_towards turned back into a density per
                // area.
                Some(points) => {
                    let mut probs = vec![0.0; grid.cells()];
                    for (p, n, area) in points {
                        let to = p - ref_p.as_dvec3();
                        let cos = n.dot(to).abs() / to.length();
                        let per_area = placed.pdf_towards(ref_p, p.as_vec3(), n.as_vec3()) as f64 * cos
                            / to.length_squared();
                        probs[grid.cell(to)] += per_area * area;
                    }
                    probs
                }
                None => grid.cell_probabilities(|w| direction_pdf(&shapes, ref_p, w), 8, 8),
            };
            let p = chi2_with_probabilities(&grid, &probs, 200_000, 70 + i as u64, |u| {
                placed.sample_towards(ref_p, u).map(|s| s.wi)
            });
            fam.check(label, p);
        }
        fam.finish();
    }

    #[test]
    fn pdf_integrates_to_one_over_the_directions_covered() {
        // ∫ pdf dω by Monte Carlo with directions uniform in a cone about the shape's bounding
        // sphere (all directions when the reference is inside it): E[pdf/q] = ∫ pdf dω, with a
        // small variance because the cone is not much larger than the shape.
        let mut s = Sampler::new(95, 0, 0);
        for (label, placed, ref_p) in cases() {
            let shapes = Shapes::build(vec![placed.clone()]);
            let b = shapes.bounds().unwrap();
            let (centre, radius) = ((b.min + b.max) * 0.5, (b.max - b.min).length() * 0.5);
            let to = centre - ref_p;
            let one_minus_cos =
                if to.length() > radius { 1.0 - (1.0 - (radius / to.length()).powi(2)).sqrt() } else { 2.0 };
            let q = 1.0 / (2.0 * PI * one_minus_cos as f64);
            let n = 200_000;
            let mut mv = crate::stats::MeanVar::default();
            for _ in 0..n {
                let [u0, u1] = s.next_2d();
                let w = crate::sampling::direction_about_axis(to.normalize(), 1.0 - u0 * one_minus_cos, u1);
                mv.push(direction_pdf(&shapes, ref_p, w) / q);
            }
            let (mean, se) = (mv.mean(), mv.std_error());
            eprintln!("{label}: ∫ pdf dω = {mean:.5} ± {se:.5}");
            assert!((mean - 1.0).abs() < 5.0 * se + 1e-4, "{label}: ∫ pdf dω = {mean} ± {se}");
        }
    }

    #[test]
    fn samples_lie_on_the_shape_with_their_own_pdf() {
        let mut s = Sampler::new(90, 0, 0);
        let mut cases = cases();
        // A sphere 10⁻³ rad wide, where 1 − cos θ_max cancels in the naive form.
        let speck =
            PlacedShape::new(Shape::Sphere { radius: 0.01 }, Transform::translation(Vec3::Z * 10.0).unwrap());
        cases.push(("speck", speck, Vec3::new(0.1, 0.0, 0.0)));
        for (label, placed, ref_p) in cases {
            let shapes = Shapes::build(vec![placed.clone()]);
            for _ in 0..2000 {
                let Some(smp) = placed.sample_towards(ref_p, s.next_2d()) else { continue };
                assert!((smp.wi.length() - 1.0).abs() < 1e-5 && smp.n.length() > 0.999);
                assert!((ref_p + smp.wi * smp.dist - smp.p).length() < 1e-4, "{label}: wi and dist reach p");
                let own = placed.pdf_towards(ref_p, smp.p, smp.n);
                assert!((own / smp.pdf - 1.0).abs() < 1e-3, "{label}: {own} vs {}", smp.pdf);
                // Some crossing of the ray towards the sample is the sample (unless seen so
                // nearly edge-on that the ray may graze past).
                if smp.n.dot(smp.wi).abs() < 1e-2 {
                    continue;
                }
                let ray = Ray::new(ref_p, smp.wi);
                let mut t_min = 0.0;
                let mut found = false;
                while let Some(h) = shapes.intersect(&ray, t_min, f32::INFINITY) {
                    found |= (h.t - smp.dist).abs() < 1e-3 * smp.dist;
                    t_min = h.continue_past();
                }
                assert!(found, "{label}: sample {smp:?} not on the shape");
            }
        }
    }

    #[test]
    fn areas_match_closed_forms_and_tessellations() {
        let tr = Transform::scaling(Vec3::new(1.0, 0.4, 0.7)).unwrap().rotate(Vec3::Z, 0.6).unwrap();
        let exact = |shape: Shape| PlacedShape::new(shape, tr).area() as f64;
        // An ellipsoid against a fine tessellation of it (which underestimates, by O(h²)).
        let fine = PlacedShape::new(Shape::Mesh(Arc::new(icosphere(6, |_| 0.0))), tr).area() as f64;
        let ellipsoid = exact(Shape::Sphere { radius: 1.0 });
        assert!(ellipsoid > fine && (ellipsoid / fine - 1.0) < 1e-3, "{ellipsoid} vs {fine}");
        assert!((exact(Shape::Rectangle) - 4.0 * 0.4).abs() < 1e-5);
        assert!((exact(Shape::Disk) - PI * 0.4).abs() < 1e-5);
        let cube = 2.0 * 4.0 * (0.4 * 0.7 + 0.7 + 0.4);
        assert!((exact(Shape::Cuboid) - cube).abs() < 1e-4, "{} {cube}", exact(Shape::Cuboid));
        let sphere =
            PlacedShape::new(Shape::Sphere { radius: 2.0 }, Transform::scaling(Vec3::splat(-3.0)).unwrap());
        assert!((sphere.area() as f64 / (4.0 * PI * 36.0) - 1.0).abs() < 1e-6);
    }
}
