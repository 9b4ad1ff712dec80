//! Kiri (霧, "mist"): a fast, unbiased renderer for non-exponential participating media —
//! media whose extinction σ(x, s) depends on the position and on the distance s travelled
//! since the last real scattering event (Yagawa, Sekiguchi, Yue, "On Efficient Rendering of
//! Non-exponential Media", IPSJ SIG-CG 2020).
//!
//! The layers, bottom up: [`free_path`] (what σ(τ, s) is), [`density`] (where τ(x) comes from),
//! [`majorant`] (piecewise bounds along rays: the seed's global, method A and method B),
//! [`tracking`] (delta and ratio tracking over any structure), [`integrator`] (the
//! environment-lit volumetric path tracer and its analog reference), [`scene`] (the TOML
//! format), [`experiment`] (the paper's figures as configuration files) and [`cli`].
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
// One audited exception: `light::prefetch` issues a cache-prefetch hint (which cannot fault
// or touch memory semantics); everything else is safe Rust.
#![deny(unsafe_code)]
#![deny(missing_docs)]

pub mod camera;
pub mod cli;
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
pub mod phase;
pub mod sampler;
pub mod sampling;
pub mod scene;
pub mod stats;
pub mod tracking;
