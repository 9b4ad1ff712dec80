//! Tracking: sampling free flights (delta tracking) and estimating transmittance (ratio
//! tracking) through any majorant structure, for any extinction law.
//!
//! The generic routines in [`delta`] and [`ratio`] are the hot path: monomorphized over the
//! law, the density view and the structure, allocation-free. [`Medium`] is the front door: it
//! resolves the free-path model and first-flight convention into a law and an age offset and
//! dispatches once per flight.

pub mod auto;
pub mod delta;
pub mod interleaved;
pub mod medium;
pub mod optical_depth;
pub mod pilot;
pub mod ratio;
pub mod resolve;
pub mod shadow;
pub mod spectral;
pub mod stats;
pub mod traverse;

pub use delta::{FlightEvent, delta_track};
pub use interleaved::RayJob;
pub use medium::{DEFAULT_TWO_STAGE, FlightStart, Medium, MediumError, TrackingOptions};
pub use optical_depth::OpticalDepthError;
pub use pilot::{PilotRay, PilotRayKind, Pilots, WorldPilots};
pub use ratio::ratio_track;
pub use resolve::{MediumPlan, TrackedMedium, resolve};
pub use shadow::shadow_medium;
pub use spectral::HeroPath;
pub use stats::TrackStats;
pub use traverse::FlightSpan;
