//! Kiri (霧, "mist"): a fast, unbiased renderer for non-exponential participating media —
//! media whose extinction σ(x, s) depends on the position and on the distance s travelled
//! since the last real scattering event (Yagawa, Sekiguchi, Yue, "On Efficient Rendering of
//! Non-exponential Media", IPSJ SIG-CG 2020).
//!
//! The layers, bottom up. A module may use its own layer and those below it, never one above;
//! `tests/architecture.rs` reads this list and holds every `use crate::…` to it.
//!
//! 1. [`geometry`], [`shape`], [`camera`], [`color`], [`sampler`], [`sampling`], [`stats`], [`image_io`], [`memory`], [`closed_set`]: foundations
//! 2. [`free_path`]: what σ(τ, s) is
//! 3. [`density`]: where τ(x) comes from
//! 4. [`majorant`]: piecewise bounds along rays (the seed's global, method A and method B)
//! 5. [`tracking`]: delta and ratio tracking over any structure
//! 6. [`phase`], [`material`], [`light`], [`film`]: what a path meets and where it lands
//! 7. [`scene`]: the validated in-memory world: surfaces, media, lights, camera
//! 8. [`integrator`]: the volumetric path tracer among surfaces, its analog reference, the render loop
//! 9. [`scene_file`]: the TOML scene format and the one function that reads a scene file
//! 10. [`experiment`]: the paper's figures as configuration files
//! 11. [`cli`]: the kiri command line
//!
//! The common path — read a scene file (here the built-in default scene, made tiny), render
//! it, read the film:
//!
//! ```
//! // `read_scene(Some(path))` reads a file; `load_scene(path)` reads and builds it at once.
//! let mut doc = kiri::read_scene(None)?;
//! let (width, height) = doc.file.camera.size_mut();
//! (*width, *height) = (8, 6);
//! doc.file.render.spp = Some(1);
//! let loaded: kiri::LoadedScene = doc.build()?;
//! let scene: &kiri::Scene = &loaded.scene;
//! let result: kiri::RenderResult = kiri::render(scene, &loaded.settings)?;
//! let film: &kiri::Film = &result.film;
//! assert_eq!((film.width, film.height, result.spp), (8, 6, 1));
//! let pixel = film.pixel(4, 3);
//! assert_eq!(pixel.count(), 1);
//! assert!(pixel.mean().iter().all(|c| c.is_finite() && *c >= 0.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Sampling a free flight through the seed's medium with method A:
//!
//! ```
//! use kiri::density::{Lookup, OctaveMedium, OctaveNoise};
//! use kiri::free_path::{FirstFlight, FreePathModel};
//! use kiri::geometry::{Aabb, Ray, Vec3};
//! use kiri::majorant::{MajorantKind, MajorantSpec};
//! use kiri::sampler::Sampler;
//! use kiri::tracking::{FlightEvent, FlightStart, Medium, TrackStats};
//!
//! let bounds = Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0));
//! let seed = OctaveMedium { k: 10.0, e: 10.0, res: [32; 3], noise: OctaveNoise::default() };
//! let field = seed.build(bounds, Lookup::Trilinear).unwrap();
//! let medium = Medium::new(
//!     field,
//!     FreePathModel::Gamma2,
//!     FirstFlight::Reciprocal,
//!     MajorantSpec::new(MajorantKind::GridA),
//! )
//! .unwrap();
//! let ray = Ray::new(Vec3::new(0.0, 0.0, -3.0), Vec3::Z);
//! let mut stats = TrackStats::default();
//! let mut sampler = Sampler::new(1, 0, 0);
//! match medium.sample_flight(&ray, f32::INFINITY, FlightStart::Uncorrelated { s0: 0.0 }, &mut sampler, &mut stats) {
//!     FlightEvent::Collision { t, s } => assert!(t >= 2.0 && s >= 0.0),
//!     FlightEvent::Escaped => {}
//! }
//! assert_eq!(stats.majorant_violations, 0);
//! ```
// One audited exception: `memory` issues cache-prefetch hints (which cannot fault or touch
// memory semantics) and huge-page advice (which changes how pages are backed, not what they
// hold); everything else is safe Rust.
#![deny(unsafe_code)]
#![deny(missing_docs)]

pub mod camera;
pub mod cli;
pub mod closed_set;
pub mod color;
pub mod density;
pub mod experiment;
pub mod film;
pub mod free_path;
pub mod geometry;
pub mod image_io;
pub mod integrator;
pub mod light;
pub mod majorant;
pub mod material;
pub mod memory;
pub mod phase;
pub mod sampler;
pub mod sampling;
pub mod scene;
pub mod scene_file;
pub mod shape;
pub mod stats;
pub mod tracking;

// The common path at the crate root: read a scene, render it, read the film.
pub use film::Film;
pub use integrator::render::{
    RenderControl, RenderError, RenderResult, RenderSettings, Renderer, render, render_with,
};
pub use scene::Scene;
pub use scene_file::{LoadedScene, SceneDoc, SceneFileError, load as load_scene, read as read_scene};
