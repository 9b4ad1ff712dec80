//! The validated, in-memory scene the integrators render: one medium in a box, lit by the
//! environment, seen by a camera. Building one from a file is [`crate::scene_file`]'s job, a
//! layer above the integrators, so nothing here knows of TOML or of render settings.

use crate::camera::Camera;
use crate::color::Rgb;
use crate::light::Light;
use crate::majorant::MajorantSpec;
use crate::phase::PhaseFunction;
use crate::tracking::{Medium, MediumError, TrackingOptions};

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
    pub fn with_majorant(&self, spec: MajorantSpec) -> Result<Scene, MediumError> {
        let scene = Scene { medium: self.medium.with_majorant(spec)?, ..self.clone() };
        Ok(if scene.medium.auto_choice().is_some() { scene.with_camera_majorant() } else { scene })
    }

    /// The same scene with bounds along its camera's frustum for the primary rays
    /// ([`Medium::with_camera`](crate::tracking::Medium::with_camera)), which `auto` builds
    /// once it knows the camera; unchanged for an orthographic camera.
    pub fn with_camera_majorant(self) -> Scene {
        let pinhole = self.camera.pinhole();
        Scene { medium: self.medium.with_camera(pinhole), ..self }
    }

    /// The same scene tracked with `tracking`.
    pub fn with_tracking(&self, tracking: TrackingOptions) -> Scene {
        Scene { medium: self.medium.clone().with_tracking(tracking), ..self.clone() }
    }

    /// The same scene with its medium's point bound at `res` cells
    /// ([`Medium::with_point_bound_at`](crate::tracking::Medium::with_point_bound_at)).
    pub fn with_point_bound_at(&self, res: [usize; 3]) -> Scene {
        Scene { medium: self.medium.clone().with_point_bound_at(res), ..self.clone() }
    }
}
