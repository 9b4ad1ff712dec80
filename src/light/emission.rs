//! Emissive media: what a medium emits, and where the emitted light comes from.
//!
//! **Units.** A medium's emission is a radiance L_e (W·m⁻²·sr⁻¹ in scene units, the unit of every
//! other radiance in Kiri) that enters the radiative transfer equation as a source per unit
//! length, j(x) — which one depends on where the light comes from, a choice that changes images
//! in a non-exponential medium:
//!
//! - **`particles`** (correlated): the medium's own particles glow, each as a black body would
//!   (Kirchhoff): j = σ_a(x, s) L_e(x) = (1 − α) σ(x, s) L_e(x), pbrt-v4's convention. Light
//!   leaves a particle, so the flight that carries it starts correlated with the particles, and
//!   the path that finds it ends at one: the emitted radiance along a ray is
//!   ∫ p(t) (1 − α) L_e dt with p the flight's own collision density. No particles, no light.
//! - **`independent`** (uncorrelated): a source independent of the particles (a flame's hot gas
//!   among soot that does not emit, a glowing field): j(x) = L_e(x) per unit length, Cycles'
//!   convention for volume emission (not scaled by density), and it shines where the density is
//!   zero. Its light starts uncorrelated with the particles: along a ray it is ∫ T(t) L_e dt with T
//!   the flight's survival to a point, not to a particle.
//!
//! **The estimator** (`integrator/emission.rs`) is the track-length estimator of either: every
//! flight through an emissive medium adds the throughput times ∫ j dt over the stretch it
//! travelled before its collision or the surface or box it reached, integrated by stratified
//! samples. Delta tracking survives to t with probability T(t), so the expectation is ∫ T j dt
//! exactly, whatever the majorant — the structures need not know where emission is, and empty
//! space they skip is still integrated over.

use std::sync::Arc;

use crate::color::{BlackbodyTable, Rgb};
use crate::density::DensityField;
use crate::geometry::{LocalFrame, Vec3};

/// Where a medium's emitted light comes from (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EmissionSource {
    /// The particles glow: j = (1 − α) σ(x, s) L_e, correlated with the particles.
    #[default]
    Particles,
    /// A source independent of the particles: j = L_e per unit length.
    Independent,
}

/// The emitted radiance L_e(x).
#[derive(Clone, Debug)]
pub enum EmissionRadiance {
    /// The same everywhere in the medium's box.
    Constant(Rgb),
    /// A scalar grid (its values ≥ 0) times an RGB scale.
    Grid {
        /// The grid, over the medium's box (or its own, inside the medium's frame).
        field: DensityField,
        /// Radiance per unit value.
        scale: Rgb,
    },
    /// A temperature grid in kelvin through Planck's law: `scale` times the normalised
    /// blackbody colour ([`crate::color::blackbody_rgb`]).
    Blackbody {
        /// Temperatures, kelvin (the grid's values times its scale).
        field: DensityField,
        /// Radiance of the normalised spectrum's peak.
        scale: f32,
        /// The colours, tabulated.
        table: Arc<BlackbodyTable>,
    },
}

/// What an emissive medium emits.
#[derive(Clone, Debug)]
pub struct MediumEmission {
    /// Where the light comes from.
    pub source: EmissionSource,
    /// L_e(x).
    pub radiance: EmissionRadiance,
    /// The frame the radiance grid's box is axis-aligned in (None: the world's), which need
    /// not be the density's: a `.vdb` grid's box is its own active voxels'.
    pub frame: Option<LocalFrame>,
}

impl MediumEmission {
    /// L_e at `p`, a point in the world.
    #[inline]
    pub fn radiance_at(&self, p: Vec3) -> Rgb {
        let p = match &self.frame {
            None => p,
            Some(f) => f.to_local().transform_point3(p),
        };
        match &self.radiance {
            EmissionRadiance::Constant(c) => *c,
            EmissionRadiance::Grid { field, scale } => *scale * field.tau(p),
            EmissionRadiance::Blackbody { field, scale, table } => table.at(field.tau(p)) * *scale,
        }
    }

    /// A one-line description (for banners and film identities): the source, the kind and the
    /// scale.
    pub fn summary(&self) -> String {
        let source = match self.source {
            EmissionSource::Particles => "particles",
            EmissionSource::Independent => "independent",
        };
        let what = match &self.radiance {
            EmissionRadiance::Constant(c) => format!("constant {c}"),
            EmissionRadiance::Grid { field, scale } => {
                format!("grid {:?} x {scale}, max value {}", field.voxel_res(), field.tau_max())
            }
            EmissionRadiance::Blackbody { field, scale, .. } => {
                format!("blackbody x {scale}, grid {:?}, max {} K", field.voxel_res(), field.tau_max())
            }
        };
        format!("{source}: {what}")
    }

    /// The length over which L_e may change much: the grid's smallest voxel edge (the box's
    /// shortest edge for a constant), which sets how densely the estimator samples.
    pub fn feature_length(&self, medium_bounds: crate::geometry::Aabb) -> f32 {
        let edge = |b: crate::geometry::Aabb, res: [usize; 3]| {
            let e = b.max - b.min;
            (e.x / res[0] as f32).min(e.y / res[1] as f32).min(e.z / res[2] as f32)
        };
        match &self.radiance {
            EmissionRadiance::Constant(_) => edge(medium_bounds, [1, 1, 1]),
            EmissionRadiance::Grid { field, .. } | EmissionRadiance::Blackbody { field, .. } => {
                edge(field.bounds(), field.voxel_res())
            }
        }
    }
}
