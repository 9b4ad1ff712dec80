//! The one place where a medium's tracking is decided: which majorant structure its flights
//! use (`auto`'s choice, [`super::auto`]), how they are tracked ([`TrackingOptions`]: two-stage
//! thinning and its point bound, residual ratio tracking and its per-cell minima), the bounds
//! along the camera's frustum for primary rays, and the structure shadow rays are
//! ratio-tracked through ([`super::shadow`]). Every medium of a world resolves its own
//! [`MediumPlan`] into a [`TrackedMedium`]; nothing else in Kiri looks at `auto`.

use crate::camera::Pinhole;
use crate::color::Rgb;
use crate::density::DensityField;
use crate::free_path::{FirstFlight, FreePathModel};
use crate::geometry::LocalFrame;
use crate::majorant::{MajorantKind, MajorantSpec, TrackingCosts};

use super::auto::{self, AutoChoice};
use super::pilot::Pilots;
use super::shadow::shadow_medium;
use super::{DEFAULT_TWO_STAGE, Medium, MediumError, TrackingOptions};

/// What a scene asks of one medium's tracking: a structure (or `auto`) and optional overrides of
/// the tracking options that structure implies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MediumPlan {
    /// The structure, or [`MajorantKind::Auto`].
    pub spec: MajorantSpec,
    /// Two-stage thinning of flights; None: the structure's default.
    pub two_stage: Option<bool>,
    /// Residual ratio tracking of shadow rays; None: the structure's default.
    pub residual: Option<bool>,
}

impl MediumPlan {
    /// The structure `spec` with its default tracking.
    pub fn new(spec: MajorantSpec) -> Self {
        Self { spec, two_stage: None, residual: None }
    }

    /// The tracking options this plan gives a medium over a structure of `kind`.
    pub fn tracking(&self) -> TrackingOptions {
        let default = TrackingOptions::default_for(self.spec.kind);
        TrackingOptions {
            two_stage: self.two_stage.unwrap_or(default.two_stage),
            residual: self.residual.unwrap_or(default.residual),
        }
    }
}

impl TrackingOptions {
    /// The options a medium over a structure of `kind` is tracked with unless told otherwise.
    ///
    /// `auto` chooses the shadow-ray estimator too: residual ratio tracking through its own
    /// structure. On the seed's medium at E ≤ 2 it needs a third to a half of plain ratio
    /// tracking's lookups per path, for a per-sample variance at or below Mitsuba 3's (whose
    /// shadow rays ratio-track through one global majorant), and `auto` prices its candidates'
    /// shadow rays that way. The structures named explicitly keep plain ratio tracking, so that
    /// their recorded comparisons (the seed paper's methods) stay what they were.
    ///
    /// `auto` also thins its flights in two stages, against a finer grid of maxima read at the
    /// point ([`PointBound`](crate::majorant::PointBound)), which it builds for that: where the
    /// density grid is larger than the cache, each lookup saved is a memory miss saved.
    pub fn default_for(kind: MajorantKind) -> Self {
        let auto = kind == MajorantKind::Auto;
        Self { two_stage: auto || DEFAULT_TWO_STAGE, residual: auto }
    }
}

/// A medium resolved for the three kinds of ray a path tracer sends through it.
#[derive(Clone, Debug)]
pub struct TrackedMedium {
    /// Free flights (camera rays included: with `auto` and a pinhole camera, the flights from
    /// its apex run down the frustum structure).
    pub flights: Medium,
    /// Shadow rays: the same medium over the structure [`shadow_medium`] picks.
    pub shadow: Medium,
}

impl TrackedMedium {
    /// What `auto` chose, if the plan asked for it.
    pub fn auto_choice(&self) -> Option<AutoChoice> {
        self.flights.auto_choice()
    }

    /// The same medium re-resolved under `plan` (for sweeps that differ only in the structure;
    /// `auto` priced on synthetic pilots).
    pub fn with_plan(&self, plan: &MediumPlan, camera: Option<Pinhole>) -> Result<Self, MediumError> {
        let m = &self.flights;
        let tracked = resolve(
            m.field().clone(),
            m.frame(),
            m.model(),
            m.first_flight(),
            plan,
            camera,
            Pilots::Synthetic,
        )?
        .with_channels(m.channels());
        match m.family() {
            Some(family) => tracked.with_family(family.clone()),
            None => Ok(tracked),
        }
    }

    /// The same medium with chromatic extinction `ratios` on every kind of ray (see
    /// [`Medium::with_channels`]).
    pub fn with_channels(self, ratios: Option<Rgb>) -> Self {
        Self { flights: self.flights.with_channels(ratios), shadow: self.shadow.with_channels(ratios) }
    }

    /// Flights and shadow rays under Bitterli et al. 2018's framework with `family`
    /// ([`Medium::with_family`]).
    pub fn with_family(self, family: crate::free_path::Family) -> Result<Self, MediumError> {
        Ok(Self {
            flights: self.flights.with_family(family.clone())?,
            shadow: self.shadow.with_family(family)?,
        })
    }

    /// The same structures tracked with `tracking`; the shadow rays' structure is re-derived.
    pub fn with_tracking(&self, tracking: TrackingOptions) -> Self {
        Self::around(self.flights.clone().with_tracking(tracking))
    }

    /// `flights` with the shadow structure derived from it.
    pub fn around(flights: Medium) -> Self {
        let shadow = shadow_medium(&flights);
        Self { flights, shadow }
    }
}

/// The structure a medium over `field` (placed in `frame`) gets under `spec`, and `auto`'s
/// choice if `spec` asks for it: chosen here by its cost model, priced on `pilots` (see
/// [`auto::choose_from`] for the flights from `camera`'s apex it leaves out).
pub(super) fn choose_structure(
    field: &DensityField,
    frame: Option<LocalFrame>,
    model: FreePathModel,
    first_flight: FirstFlight,
    spec: MajorantSpec,
    pilots: Pilots<'_>,
    camera: Option<Pinhole>,
) -> Result<(MajorantSpec, Option<AutoChoice>), MediumError> {
    if spec.kind != MajorantKind::Auto {
        return Ok((spec, None));
    }
    let choice =
        auto::choose_from(field, frame, model, first_flight, &TrackingCosts::default(), pilots, camera)?;
    Ok((choice.spec, Some(choice)))
}

/// Resolves `plan` for a medium over `field` (placed in `frame`, None: the world's) under
/// `model` and `first_flight`: the flights' structure and options (`auto` priced on `pilots`),
/// the camera structure for `camera`'s primary rays when `auto` is asked for, and the shadow
/// rays' structure.
pub fn resolve(
    field: DensityField,
    frame: Option<LocalFrame>,
    model: FreePathModel,
    first_flight: FirstFlight,
    plan: &MediumPlan,
    camera: Option<Pinhole>,
    pilots: Pilots<'_>,
) -> Result<TrackedMedium, MediumError> {
    model.validate(first_flight)?;
    let chosen = choose_structure(&field, frame, model, first_flight, plan.spec, pilots, camera)?;
    let flights = Medium::build_chosen(field, model, first_flight, plan.spec.kind, chosen)?
        .with_tracking(plan.tracking())
        .placed(frame);
    // `auto` also bounds the primary rays along the camera's frustum.
    let flights = if flights.auto_choice().is_some() { flights.with_camera(camera) } else { flights };
    Ok(TrackedMedium::around(flights))
}
