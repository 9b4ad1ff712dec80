//! Free-path models: what the extinction σ(x, s) of a non-exponential medium is.
//!
//! A model gives σ from the local heterogeneity τ = τ(x) ≥ 0 (1/length) and the age `s`
//! (length), the distance travelled since the last real scattering event. While one free path
//! is sampled, the origin and its age are fixed, so σ(τ(x(t)), s₀ + t) is an ordinary
//! heterogeneous extinction along the ray (seed paper, Eq. (13)) and delta tracking applies.
//!
//! - [`model`] holds the user-facing choices: the [`FreePathModel`] and the
//!   [`FirstFlight`] convention.
//! - [`law`] holds the concrete extinction laws σ(τ, s) the trackers are monomorphized over:
//!   each model has one law for flights that start at a real scattering event and, under the
//!   `reciprocal` convention, a second one for first flights.
//! - [`optical_depth`] holds the other framework, Bitterli et al. 2018's: a transmittance
//!   [`Family`] of the optical depth of an exponential extinction field, beside the seed's.

pub mod law;
pub mod model;
pub mod optical_depth;

pub use law::{
    Davis, DavisReciprocal, Exponential, ExtinctionLaw, Gamma2, Gamma2Reciprocal, Law, Monotonicity,
};
pub use model::{DEFAULT_DAVIS_A, FirstFlight, FreePathModel, ModelError};
pub use optical_depth::{Family, FamilyError, FlightEnd, Framework};
