//! Scenes: the validated, in-memory description the integrators render ([`Scene`]), and its
//! typed TOML file format ([`file`]; documented key by key in `docs/scene-format.md`).

pub mod default_scene;
pub mod file;

use crate::camera::Camera;
use crate::color::Rgb;
use crate::light::Light;
use crate::phase::PhaseFunction;
use crate::tracking::Medium;

pub use file::{SceneFile, load_scene};

/// Everything an integrator needs: one medium in a box, lit by the environment.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The camera and image size.
    pub camera: Camera,
    /// The medium (density, free-path model, first-flight convention, majorant structure).
    pub medium: Medium,
    /// Single-scattering albedo per channel, in [0, 1].
    pub albedo: Rgb,
    /// The phase function.
    pub phase: PhaseFunction,
    /// The environment.
    pub light: Light,
}

impl Scene {
    /// The same scene with its medium's majorant structure rebuilt as `spec` (for comparisons
    /// and sweeps that must differ only in the structure).
    pub fn with_majorant(&self, spec: crate::majorant::MajorantSpec) -> Result<Scene, String> {
        let m = &self.medium;
        let medium = Medium::new(m.field().clone(), m.model(), m.first_flight(), spec)?;
        Ok(Scene { medium, ..self.clone() })
    }
}
