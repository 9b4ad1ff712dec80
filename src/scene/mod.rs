//! The validated, in-memory world the integrators render: surfaces ([`Shapes`]) with their
//! materials and the media on either side of them, named media each resolved for its flights,
//! camera rays and shadow rays ([`TrackedMedium`]), lights ([`Lights`]) and a camera that knows
//! the medium it sits in. Building one from a file is [`crate::scene_file`]'s job, a layer
//! above the integrators, so nothing here knows of TOML or of render settings.
//!
//! **Media and surfaces.** Every shape names the medium inside it and the one outside it
//! (either may be none: vacuum), as in Mitsuba 3 and pbrt-v4. A path tracks which medium it is
//! in by crossing surfaces: leaving through a surface puts it in the medium on the other side.
//! Overlapping media are not stacked: where two shapes' media overlap, the path is in whichever
//! medium the last surface it crossed names, so a world must nest its media (a sphere of milk
//! inside a fog-filled room names the fog as its exterior). [`Scene::check_media`] tests every
//! medium-bounding shape's declared exterior against the medium its surroundings actually are.

pub mod lights;

use crate::camera::Camera;
use crate::color::Rgb;
use crate::geometry::{Aabb, Ray, Vec3};
use crate::light::{Light, MediumEmission};
use crate::majorant::MajorantSpec;
use crate::material::Material;
use crate::phase::PhaseFunction;
use crate::shape::{PlacedShape, Shape, Shapes, SurfaceHit, Transform};
use crate::tracking::{MediumError, MediumPlan, TrackedMedium, TrackingOptions};

pub use lights::{LightSampleAt, Lights, SceneLight};

/// One medium of the world, with what scattering in it does.
#[derive(Clone, Debug)]
pub struct SceneMedium {
    /// The name scene files refer to it by.
    pub name: String,
    /// Density, law, convention and structures, resolved for every kind of ray.
    pub tracked: TrackedMedium,
    /// Single-scattering albedo per channel, in [0, 1].
    pub albedo: Rgb,
    /// The phase function.
    pub phase: PhaseFunction,
    /// What the medium emits, if it glows.
    pub emission: Option<MediumEmission>,
}

/// What a shape is to light: its material (None: an index-matched boundary between media,
/// which light passes straight through), its media and its emission.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// Index into [`Scene::materials`]; None for a pure medium boundary.
    pub material: Option<u32>,
    /// The medium inside (behind the normal); None: vacuum.
    pub interior: Option<u32>,
    /// The medium outside (where the normal points); None: vacuum.
    pub exterior: Option<u32>,
    /// Index into [`Scene::lights`] if the shape emits.
    pub emitter: Option<u32>,
    /// Whether light passes straight through (no material, or an `interface` one).
    pub pass_through: bool,
}

impl Surface {
    /// The medium on the side of the surface that direction `d` points into: where a ray
    /// crossing it along `d` arrives, and where a ray leaving it along `d` (reflected,
    /// refracted, or a shadow ray) travels. `n` is the geometric normal, towards the exterior.
    #[inline]
    pub fn medium_beyond(&self, n: Vec3, d: Vec3) -> Option<u32> {
        if d.dot(n) < 0.0 { self.interior } else { self.exterior }
    }
}

/// Everything an integrator needs.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The camera and image size.
    pub camera: Camera,
    /// The medium the camera sits in (None: vacuum).
    pub camera_medium: Option<u32>,
    /// The media.
    pub media: Vec<SceneMedium>,
    /// The materials shapes refer to.
    pub materials: Vec<Material>,
    /// The surfaces' geometry and its BVH.
    pub shapes: Shapes,
    /// Per shape (same index): material, media, emission.
    pub surfaces: Vec<Surface>,
    /// The environment, if any (radiance from infinitely far away).
    pub environment: Option<Light>,
    /// Every light, the environment and emitting shapes included, with their selection table.
    pub lights: Lights,
    /// Per medium: it fills exactly its density's box, bounded by one index-matched box shape
    /// that no other shape reaches into (every one-medium-in-a-box scene, cornell-fog's fog).
    /// Its flights and shadow rays need not look for a surface before they get out: the
    /// medium's own box clip ends them at the same exit, bit for bit, and the exit is the
    /// next surface.
    pub alone_in_box: Vec<bool>,
    /// The medium whose box is the world's only shape, if one is (every one-medium-in-a-box
    /// scene). A ray in vacuum then meets that box or nothing, so its surface search is the
    /// medium's box clip; a flight that leaves the box leaves the world, since the box is
    /// convex and nothing lies outside it.
    pub sole_box_medium: Option<u32>,
}

/// What makes a world inconsistent.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// A shape's declared exterior medium is not the medium around it.
    #[error(
        "shape {shape} says its outside is {declared}, but the space around it is {found} \
         (media must nest: give the shape the medium it sits in as its exterior)"
    )]
    ExteriorMismatch {
        /// The shape's index.
        shape: usize,
        /// The medium it names.
        declared: String,
        /// The medium found around it.
        found: String,
    },
    /// A medium's box could not be placed.
    #[error("the box of medium {0} cannot be placed: {1}")]
    Placement(String, String),
}

impl Scene {
    /// Whether any medium's extinction is chromatic: then paths draw a hero channel.
    #[inline]
    pub fn is_chromatic(&self) -> bool {
        self.media.iter().any(|m| m.tracked.flights.channels().is_some())
    }

    /// A world of `shapes` (with their `surfaces`), `media`, `materials` and `lights`: the
    /// selection table is built from the lights' powers, and the camera's medium is the one
    /// its surroundings are ([`medium_at`](Self::medium_at)) unless `camera_medium` states it.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        camera: Camera,
        camera_medium: Option<Option<u32>>,
        media: Vec<SceneMedium>,
        materials: Vec<Material>,
        shapes: Shapes,
        mut surfaces: Vec<Surface>,
        environment: Option<Light>,
        mut lights: Vec<SceneLight>,
    ) -> Scene {
        assert_eq!(shapes.len(), surfaces.len(), "one surface per shape");
        for s in &mut surfaces {
            s.pass_through = s.material.is_none_or(|m| materials[m as usize].is_interface());
            s.emitter = None;
        }
        if environment.is_some() && !lights.iter().any(|l| matches!(l, SceneLight::Environment)) {
            lights.insert(0, SceneLight::Environment);
        }
        for (i, l) in lights.iter().enumerate() {
            if let SceneLight::Area { shape, .. } = l {
                surfaces[*shape as usize].emitter = Some(i as u32);
            }
        }
        let radius = world_bounds(&shapes, &media).map_or(1.0, |b| 0.5 * b.diagonal()).max(1e-6);
        // One light needs no table (and an environment map's mean, a pass over every texel).
        let powers = if lights.len() > 1 {
            lights::powers(&lights, environment.as_ref(), &shapes, radius)
        } else {
            vec![1.0; lights.len()]
        };
        let lights = Lights::new(lights, &powers);
        let mut scene = Scene {
            camera,
            camera_medium: None,
            media,
            materials,
            shapes,
            surfaces,
            environment,
            lights,
            alone_in_box: Vec::new(),
            sole_box_medium: None,
        };
        scene.find_shortcuts();
        scene.camera_medium = match camera_medium {
            Some(m) => m,
            None => scene.medium_at(scene.camera.position()),
        };
        scene
    }

    /// Derives [`Scene::alone_in_box`] and [`Scene::sole_box_medium`] from the world.
    fn find_shortcuts(&mut self) {
        self.alone_in_box = self.find_alone_in_box();
        self.sole_box_medium = match self.surfaces.as_slice() {
            [only] if self.shapes.len() == 1 => only.interior.filter(|&m| self.alone_in_box[m as usize]),
            _ => None,
        };
    }

    /// See [`Scene::alone_in_box`].
    fn find_alone_in_box(&self) -> Vec<bool> {
        let bounding =
            |m: u32| self.surfaces.iter().filter(|s| s.interior == Some(m) || s.exterior == Some(m)).count();
        let mut alone = vec![false; self.media.len()];
        for (i, surface) in self.surfaces.iter().enumerate() {
            let (Some(m), true) = (surface.interior, surface.pass_through) else { continue };
            let Some(b) = self.shapes.get(i).axis_aligned_box() else { continue };
            let tracked = &self.media[m as usize].tracked;
            let fills = [&tracked.flights, &tracked.shadow]
                .iter()
                .all(|medium| medium.frame().is_none() && medium.field().bounds() == b);
            // Touching counts as reaching in: a face shared with the box could be hit first.
            let others_outside = self.shapes.iter().enumerate().all(|(j, other)| {
                let o = placed_bounds(other);
                j == i || o.min.cmpgt(b.max).any() || o.max.cmplt(b.min).any()
            });
            alone[m as usize] = fills && others_outside && bounding(m) == 1;
        }
        alone
    }

    /// One medium in its own box under `environment`: the world every scene was before
    /// surfaces. The box is a shape without material (an index-matched boundary), its inside
    /// the medium, its outside vacuum.
    pub fn box_medium(
        camera: Camera,
        tracked: TrackedMedium,
        albedo: Rgb,
        phase: PhaseFunction,
        environment: Light,
    ) -> Scene {
        let boundary = box_shape(&tracked).expect("a valid medium's box is a valid placement");
        let medium = SceneMedium { name: "medium".into(), tracked, albedo, phase, emission: None };
        let surface =
            Surface { material: None, interior: Some(0), exterior: None, emitter: None, pass_through: true };
        Scene::new(
            camera,
            None,
            vec![medium],
            Vec::new(),
            Shapes::build(vec![boundary]),
            vec![surface],
            Some(environment),
            Vec::new(),
        )
    }

    /// The medium at `p`, found from the first surface a ray from `p` meets: its inside if the
    /// ray leaves through it, its outside if it enters (None: vacuum, also when nothing is hit).
    /// Rays in a few directions vote, so a ray that grazes an edge does not decide alone.
    pub fn medium_at(&self, p: Vec3) -> Option<u32> {
        let dirs = [
            Vec3::new(0.267, 0.535, 0.802),
            Vec3::new(-0.577, 0.577, -0.577),
            Vec3::new(0.802, -0.267, 0.535),
        ];
        let mut votes: Vec<(Option<u32>, u32)> = Vec::new();
        for d in dirs {
            let ray = Ray::new(p, d);
            let found = match self.shapes.intersect(&ray, 0.0, f32::INFINITY) {
                None => None,
                Some(h) => {
                    let s = &self.surfaces[h.shape as usize];
                    if ray.d.dot(h.n) > 0.0 { s.interior } else { s.exterior }
                }
            };
            match votes.iter_mut().find(|(m, _)| *m == found) {
                Some((_, n)) => *n += 1,
                None => votes.push((found, 1)),
            }
        }
        votes.into_iter().max_by_key(|&(_, n)| n).and_then(|(m, _)| m)
    }

    /// Checks that every shape that bounds a medium names as its exterior the medium the space
    /// around it is (nested media): rays from outside the shape's box towards its centre, along
    /// each axis, that meet this shape first from its outside, probe the medium just before it.
    pub fn check_media(&self) -> Result<(), WorldError> {
        let name =
            |m: Option<u32>| m.map_or("vacuum".to_string(), |i| format!("'{}'", self.media[i as usize].name));
        for (i, s) in self.surfaces.iter().enumerate() {
            if s.interior.is_none() && s.exterior.is_none() {
                continue;
            }
            let b = placed_bounds(self.shapes.get(i));
            let c = 0.5 * (b.min + b.max);
            let reach = b.diagonal().max(1e-6);
            for axis in 0..3 {
                for sign in [-1.0f32, 1.0] {
                    let mut d = Vec3::ZERO;
                    d[axis] = -sign;
                    let mut o = c;
                    o[axis] += sign * reach;
                    let ray = Ray::new(o, d);
                    let Some(h) = self.shapes.intersect(&ray, 0.0, f32::INFINITY) else { continue };
                    if h.shape as usize != i || ray.d.dot(h.n) >= 0.0 {
                        continue;
                    }
                    let found = self.medium_at(ray.at(h.t * (1.0 - 1e-4)));
                    if found != s.exterior {
                        return Err(WorldError::ExteriorMismatch {
                            shape: i,
                            declared: name(s.exterior),
                            found: name(found),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// The surface a hit landed on.
    #[inline]
    pub fn surface(&self, hit: &SurfaceHit) -> &Surface {
        &self.surfaces[hit.shape as usize]
    }

    /// The world's only medium; None if it has none or several (for tools that study one
    /// medium: experiments, flight benchmarks).
    pub fn only_medium(&self) -> Option<&SceneMedium> {
        match &self.media[..] {
            [m] => Some(m),
            _ => None,
        }
    }

    /// The same scene with every medium's structure rebuilt as `spec`, its tracking options
    /// kept (for comparisons and sweeps that must differ only in the structure).
    pub fn with_majorant(&self, spec: MajorantSpec) -> Result<Scene, MediumError> {
        self.map_media(|m| {
            let t = m.flights.tracking();
            let plan = MediumPlan { spec, two_stage: Some(t.two_stage), residual: Some(t.residual) };
            m.with_plan(&plan, self.camera.pinhole())
        })
    }

    /// The same scene with every medium tracked with `tracking`.
    pub fn with_tracking(&self, tracking: TrackingOptions) -> Scene {
        self.map_media(|m| Ok::<_, MediumError>(m.with_tracking(tracking))).expect("retracking cannot fail")
    }

    /// The same scene with every medium's point bound at `res` cells
    /// ([`Medium::with_point_bound_at`](crate::tracking::Medium::with_point_bound_at)).
    pub fn with_point_bound_at(&self, res: [usize; 3]) -> Scene {
        self.map_media(|m| {
            let flights = m.flights.clone().with_point_bound_at(res);
            Ok::<_, MediumError>(TrackedMedium { flights, shadow: m.shadow.clone() })
        })
        .expect("a point bound cannot fail")
    }

    /// The same scene with medium `i` tracked as `tracked` (the same density in the same box).
    pub fn with_tracked_medium(mut self, i: usize, tracked: TrackedMedium) -> Scene {
        self.media[i].tracked = tracked;
        self.find_shortcuts();
        self
    }

    fn map_media<E>(&self, f: impl Fn(&TrackedMedium) -> Result<TrackedMedium, E>) -> Result<Scene, E> {
        let media = self
            .media
            .iter()
            .map(|m| Ok(SceneMedium { tracked: f(&m.tracked)?, ..m.clone() }))
            .collect::<Result<_, E>>()?;
        let mut scene = Scene { media, ..self.clone() };
        scene.find_shortcuts();
        Ok(scene)
    }
}

/// The box shape of a medium's own box (in its frame, if it has one): what a medium without a
/// bounding shape is bounded by. An axis-aligned box in the world is placed so that its faces
/// are exactly the medium's box test's.
pub fn box_shape(tracked: &TrackedMedium) -> Result<PlacedShape, WorldError> {
    let m = &tracked.flights;
    let b = m.field().bounds();
    let centre = 0.5 * (b.min.as_dvec3() + b.max.as_dvec3());
    let half = 0.5 * (b.max.as_dvec3() - b.min.as_dvec3());
    let local = glam::DAffine3::from_scale_rotation_translation(half, glam::DQuat::IDENTITY, centre);
    let to_world = match m.frame() {
        None => local,
        Some(frame) => {
            let a = frame.to_local();
            let to_local = glam::DAffine3::from_mat3_translation(
                glam::Mat3::from(a.matrix3).as_dmat3(),
                a.translation.as_dvec3(),
            );
            to_local.inverse() * local
        }
    };
    let name = || "medium".to_string();
    let transform =
        Transform::from_affine(to_world).map_err(|e| WorldError::Placement(name(), e.to_string()))?;
    let shape = PlacedShape::new(Shape::Cuboid, transform);
    // An axis-aligned box must be the medium's own box bit for bit.
    if m.frame().is_none() {
        debug_assert_eq!(shape.axis_aligned_box(), Some(b));
    }
    Ok(shape)
}

/// The world box of a placed shape (its object-space bounds, or a mesh's vertices, mapped).
pub fn placed_bounds(shape: &PlacedShape) -> Aabb {
    let map = shape.to_world.to_world();
    let points: Vec<glam::DVec3> = match &shape.shape {
        Shape::Mesh(m) => m.positions.iter().map(|p| map.transform_point3(p.as_dvec3())).collect(),
        other => {
            let (lo, hi) = match other {
                Shape::Sphere { radius } => {
                    (glam::DVec3::splat(-f64::from(*radius)), glam::DVec3::splat(f64::from(*radius)))
                }
                Shape::Rectangle | Shape::Disk => {
                    (glam::DVec3::new(-1.0, -1.0, 0.0), glam::DVec3::new(1.0, 1.0, 0.0))
                }
                _ => (glam::DVec3::splat(-1.0), glam::DVec3::ONE),
            };
            (0..8)
                .map(|i| {
                    let c = glam::DVec3::new(
                        if i & 1 == 0 { lo.x } else { hi.x },
                        if i & 2 == 0 { lo.y } else { hi.y },
                        if i & 4 == 0 { lo.z } else { hi.z },
                    );
                    map.transform_point3(c)
                })
                .collect()
        }
    };
    let lo = points.iter().fold(glam::DVec3::INFINITY, |a, &p| a.min(p));
    let hi = points.iter().fold(glam::DVec3::NEG_INFINITY, |a, &p| a.max(p));
    Aabb::new(lo.as_vec3(), hi.as_vec3())
}

/// The box around every shape and every medium.
pub fn world_bounds(shapes: &Shapes, media: &[SceneMedium]) -> Option<Aabb> {
    let mut b: Option<Aabb> = shapes.bounds();
    for m in media {
        let f = m.tracked.flights.field().bounds();
        if m.tracked.flights.frame().is_some() {
            continue;
        }
        b = Some(match b {
            None => f,
            Some(b) => Aabb::new(b.min.min(f.min), b.max.max(f.max)),
        });
    }
    b
}
