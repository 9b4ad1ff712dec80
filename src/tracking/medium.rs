//! A medium ready to track through: density, free-path model, first-flight convention and a
//! built majorant structure.

use crate::camera::Pinhole;
use crate::color::Rgb;
use crate::density::DensityField;
use crate::free_path::{Family, FirstFlight, FreePathModel, Law, ModelError};
use crate::geometry::{LocalFrame, Ray};
use std::sync::Arc;

use crate::majorant::{FrustumMajorant, Majorant, MajorantError, MajorantKind, MajorantSpec, TrackingCosts};
use crate::sampler::Sampler;
use crate::{dispatch_field, dispatch_law, dispatch_majorant};

use super::auto::{self, AutoChoice};
use super::interleaved::{self, RayJob};
use super::pilot::Pilots;
use super::ratio::residual_ratio_track;
use super::spectral::{HeroPath, delta_track_hero, ratio_track_rgb, residual_ratio_track_rgb};
use super::traverse::FlightSpan;
use super::{FlightEvent, TrackStats, delta_track, ratio_track};

/// Where a flight starts, which decides its law and how its age is measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlightStart {
    /// At a real scattering event (or any point of known age): the model's law with
    /// s = `s0` + t. After a scattering `s0` is 0, for the continuation and for shadow rays.
    Scattered {
        /// Age at the ray origin.
        s0: f32,
    },
    /// From the camera or anything else uncorrelated with the particles: the medium's
    /// [`FirstFlight`] convention decides the law and where s is 0; `s0` is added to the age at
    /// that reference point (0 for the renderer).
    Uncorrelated {
        /// Age at the convention's reference point.
        s0: f32,
    },
}

/// How flights are tracked through the majorant structure (choices that change the work, never
/// the distribution).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrackingOptions {
    /// Two-stage thinning of free flights: delta tracking settles a tentative collision against
    /// the pointwise bound σ(τ̂, s) before looking τ up (see [`delta_track`]), τ̂ the segment's
    /// τ_max or, on a uniform grid, the cell of a finer grid of maxima built for it
    /// ([`PointBound`](crate::majorant::PointBound)). Same random numbers, same decisions, so
    /// the same flights bit for bit; fewer lookups where σ depends on the age or the point
    /// bound is tighter. Shadow rays are unaffected (see [`ratio_track`] and
    /// [`residual_ratio_track`] for why).
    pub two_stage: bool,
    /// Residual ratio tracking of shadow rays (Novák et al. 2014): per cell, the control
    /// σ(τ_min, s) is integrated in closed form and only the residual σ − σ(τ_min, s) ≥ 0 is
    /// ratio-tracked (see [`residual_ratio_track`]).
    pub residual: bool,
}

/// Two-stage thinning is off for the named structures unless asked for: against their own
/// segments' τ_max the lookups it skips are mostly cache hits, so it saves little time, and
/// their recorded comparisons stay what they were. `auto` turns it on with a point bound
/// ([`TrackingOptions::default_for`]).
pub const DEFAULT_TWO_STAGE: bool = false;

impl Default for TrackingOptions {
    fn default() -> Self {
        Self { two_stage: DEFAULT_TWO_STAGE, residual: false }
    }
}

/// What makes a medium impossible to build.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MediumError {
    /// The free-path model or its first-flight convention.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The majorant structure.
    #[error(transparent)]
    Majorant(#[from] MajorantError),
    /// The optical-depth framework's family.
    #[error(transparent)]
    OpticalDepth(#[from] super::OpticalDepthError),
    /// A chromatic medium so thick in its densest channel that the flights of the others
    /// (whose hero decides against the densest channel's majorant) would need that many null
    /// collisions to cross it.
    #[error(
        "chromatic extinction: the densest channel's optical thickness across the medium's box is \
         {thickness:.3e} (largest τ {tau_max:.3e} × box diagonal), above {max:.0e}; the channels share \
         its majorant, so a flight decided by a thinner channel would take about that many null \
         collisions to cross the box. Lower the densest channel's scale, or make the medium grey"
    )]
    ChromaticTooThick {
        /// τ_max × the box's diagonal.
        thickness: f64,
        /// The largest τ of the densest channel.
        tau_max: f32,
        /// The bound.
        max: f64,
    },
}

/// The largest optical thickness (densest channel, across the box's diagonal) a chromatic
/// medium may have: a flight of a thinner channel crosses it in about this many null collisions
/// of the shared majorant. A glass of milk (τ ≈ 40 per cm over 13 cm) is about 500.
pub const MAX_CHROMATIC_THICKNESS: f64 = 1e6;

/// Checks that a chromatic medium over `field` (whose scale is its densest channel's) can be
/// tracked: see [`MediumError::ChromaticTooThick`].
pub fn check_chromatic_thickness(field: &DensityField) -> Result<(), MediumError> {
    let b = field.bounds();
    let tau_max = field.tau_max();
    let thickness = tau_max as f64 * (b.max - b.min).length() as f64;
    if thickness.is_finite() && thickness <= MAX_CHROMATIC_THICKNESS {
        Ok(())
    } else {
        Err(MediumError::ChromaticTooThick { thickness, tau_max, max: MAX_CHROMATIC_THICKNESS })
    }
}

/// A non-exponential medium filling its density field's box — in the world, or in the medium's
/// own [`LocalFrame`] when it is placed rotated (rays are mapped into it with t unchanged).
/// Flights leaving the box never re-enter it (a box is convex, in any frame), so whether s
/// carries on outside does not arise.
#[derive(Clone, Debug)]
pub struct Medium {
    field: DensityField,
    model: FreePathModel,
    first_flight: FirstFlight,
    majorant: Majorant,
    tracking: TrackingOptions,
    auto: Option<AutoChoice>,
    frame: Option<LocalFrame>,
    /// Per-tile bounds along one pinhole camera's frustum, for the flights from its apex
    /// ([`with_camera`](Self::with_camera)).
    camera: Option<Arc<FrustumMajorant>>,
    /// Chromatic extinction: each channel's τ over the field's, all in [0, 1] and the largest 1
    /// (None: grey). See [`super::spectral`].
    channels: Option<Rgb>,
    /// Bitterli et al. 2018's framework instead of the model's laws ([`with_family`](Self::with_family)).
    family: Option<Arc<Family>>,
}

impl Medium {
    /// Builds the majorant structure `spec` for `field` and the laws that `model` and
    /// `first_flight` use (`auto` chosen by [`super::resolve`](mod@super::resolve)); tracking uses
    /// [`TrackingOptions::default_for`] the structure. A scene's media go through
    /// [`resolve`](super::resolve::resolve), which also decides camera and shadow rays.
    pub fn new(
        field: DensityField,
        model: FreePathModel,
        first_flight: FirstFlight,
        spec: MajorantSpec,
    ) -> Result<Self, MediumError> {
        model.validate(first_flight)?;
        let chosen = super::resolve::choose_structure(
            &field,
            None,
            model,
            first_flight,
            spec,
            Pilots::Synthetic,
            None,
        )?;
        Self::build_chosen(field, model, first_flight, spec.kind, chosen)
    }

    /// The medium over the structure `chosen` (with `auto`'s choice, if it was asked for),
    /// tracked with the defaults of the structure asked for, `asked`. The model and convention
    /// are valid.
    pub(super) fn build_chosen(
        field: DensityField,
        model: FreePathModel,
        first_flight: FirstFlight,
        asked: MajorantKind,
        chosen: (MajorantSpec, Option<AutoChoice>),
    ) -> Result<Self, MediumError> {
        let (spec, auto) = chosen;
        let tracking = TrackingOptions::default_for(asked);
        let laws = [model.scatter_law(), model.first_flight_law(first_flight)];
        let majorant = Majorant::build(spec, &field, &laws)?;
        let majorant = if tracking.residual { majorant.with_minorants(&field) } else { majorant };
        let majorant = if tracking.two_stage { majorant.with_point_bound(&field, None) } else { majorant };
        Ok(Self {
            field,
            model,
            first_flight,
            majorant,
            tracking,
            auto,
            frame: None,
            camera: None,
            channels: None,
            family: None,
        })
    }

    /// What `auto` chose, if the medium was built with it.
    pub fn auto_choice(&self) -> Option<AutoChoice> {
        self.auto
    }

    /// The same medium tracked with `tracking` (residual tracking makes the structure keep
    /// per-cell minima; plain ratio tracking drops them).
    pub fn with_tracking(self, tracking: TrackingOptions) -> Self {
        let majorant = match (self.tracking.residual, tracking.residual) {
            (false, true) => self.majorant.with_minorants(&self.field),
            (true, false) => self.majorant.without_minorants(),
            _ => self.majorant,
        };
        let majorant = match (self.tracking.two_stage, tracking.two_stage) {
            (false, true) => majorant.with_point_bound(&self.field, None),
            (true, false) => majorant.without_point_bound(),
            _ => majorant,
        };
        Self { tracking, majorant, ..self }
    }

    /// The same medium with its uniform grid's point bound at `res` cells, whatever the rule of
    /// [`PointBound::res_for`](crate::majorant::PointBound::res_for) would give (for tests and
    /// measurements; only two-stage flights read it, shadow rays never do).
    pub fn with_point_bound_at(self, res: [usize; 3]) -> Self {
        let majorant = self.majorant.with_point_bound(&self.field, Some(res));
        Self { majorant, ..self }
    }

    /// The same density, model and convention over a newly built structure `spec` (for
    /// comparisons that must differ only in the structure); tracking options are kept.
    pub fn with_majorant(&self, spec: MajorantSpec) -> Result<Self, MediumError> {
        let medium = Medium::new(self.field.clone(), self.model, self.first_flight, spec)?;
        let medium = medium.with_tracking(self.tracking).placed(self.frame).with_channels(self.channels);
        Ok(Self { family: self.family.clone(), ..medium })
    }

    /// The same medium under Bitterli et al. 2018's framework: the field is σ_t (1/length), and
    /// flights and shadow rays follow `family` of its exact optical depth (see
    /// [`optical_depth`](super::optical_depth)); the model, convention and majorant structure
    /// are then not used.
    pub fn with_family(self, family: Family) -> Result<Self, MediumError> {
        family.validate().map_err(super::OpticalDepthError::from)?;
        Ok(Self { family: Some(Arc::new(family)), ..self })
    }

    /// The transmittance family, if the medium uses the optical-depth framework.
    pub fn family(&self) -> Option<&Family> {
        self.family.as_deref()
    }

    /// The same medium with its box in `frame` (None: the world's own). The field, the
    /// structure and `auto`'s choice all live in that frame; only rays are mapped. A camera
    /// structure, built for the old placement, is dropped.
    pub fn placed(self, frame: Option<LocalFrame>) -> Self {
        Self { frame, camera: None, ..self }
    }

    /// The same medium with chromatic extinction: channel k's τ is `ratios[k]` times the
    /// field's (see [`super::spectral`]). The ratios are normalised to a largest of 1, which the
    /// field must carry: a caller with per-channel scales puts their maximum into the field and
    /// passes the scales. Equal ratios, or None, make the medium grey.
    pub fn with_channels(self, ratios: Option<Rgb>) -> Self {
        let channels = ratios.and_then(|r| {
            let max = r.max_element();
            (max > 0.0 && r.min_element() < max).then(|| r / max)
        });
        Self { channels, ..self }
    }

    /// Each channel's τ over the field's, if the medium is chromatic.
    pub fn channels(&self) -> Option<Rgb> {
        self.channels
    }

    /// The same medium with bounds along the frustum of `pinhole` for the flights that start at
    /// its apex ([`FrustumMajorant`]); None, or a field with extreme voxels (whose specks only
    /// the uniform grids resolve), removes them. The structure takes at most what is left of
    /// `auto`'s memory share after the medium's own structure (64 KiB at least).
    pub fn with_camera(self, pinhole: Option<Pinhole>) -> Self {
        let budget = (auto::MAX_MEMORY_SHARE * self.field.bytes() as f64 - self.majorant.bytes() as f64)
            .max(64.0 * 1024.0) as usize;
        let camera = pinhole
            .filter(|_| !auto::has_extreme_voxels(&self.field))
            .and_then(|p| {
                FrustumMajorant::build(&self.field, self.frame.as_ref(), p, &TrackingCosts::default(), budget)
            })
            .map(Arc::new);
        Self { camera, ..self }
    }

    /// Bytes of the flights' structures: the majorant structure and the camera's.
    pub fn structure_bytes(&self) -> usize {
        self.majorant.bytes() + self.camera.as_ref().map_or(0, |c| c.bytes())
    }

    /// The camera structure, if the medium has one ([`with_camera`](Self::with_camera)).
    pub fn camera_majorant(&self) -> Option<&FrustumMajorant> {
        self.camera.as_deref()
    }

    /// The frame the medium's box is axis-aligned in (None: the world's).
    pub fn frame(&self) -> Option<LocalFrame> {
        self.frame
    }

    /// The density field.
    pub fn field(&self) -> &DensityField {
        &self.field
    }

    /// The free-path model.
    pub fn model(&self) -> FreePathModel {
        self.model
    }

    /// The first-flight convention.
    pub fn first_flight(&self) -> FirstFlight {
        self.first_flight
    }

    /// The majorant structure.
    pub fn majorant(&self) -> &Majorant {
        &self.majorant
    }

    /// How flights are tracked.
    pub fn tracking(&self) -> TrackingOptions {
        self.tracking
    }

    /// The law and age offset (age = offset + t) of a flight along `ray` that starts as
    /// `start` and enters the box at parameter `t_entry` (0 if it starts inside).
    pub fn flight_law(&self, start: FlightStart, t_entry: f32) -> (Law, f32) {
        match start {
            FlightStart::Scattered { s0 } => (self.model.scatter_law(), s0),
            FlightStart::Uncorrelated { s0 } => {
                let law = self.model.first_flight_law(self.first_flight);
                match self.first_flight {
                    FirstFlight::Reciprocal | FirstFlight::Entry => (law, s0 - t_entry),
                    FirstFlight::Origin => (law, s0),
                }
            }
        }
    }

    /// The law and span of a flight along `ray` over `[t_min, t_max]` starting as `start`;
    /// None when that stretch of the ray misses the box.
    fn span(&self, ray: &Ray, t_min: f32, t_max: f32, start: FlightStart) -> Option<(Law, FlightSpan)> {
        let ray = match &self.frame {
            None => *ray,
            Some(frame) => frame.ray_to_local(ray),
        };
        let (t_min, t_max) = self.field.bounds().intersect(&ray, t_min, t_max)?;
        let (law, s_offset) = self.flight_law(start, t_min);
        Some((law, FlightSpan { ray, t_min, t_max, s_offset }))
    }

    /// Samples the next real collision along `ray` before `t_max` (ray parameters from 0).
    pub fn sample_flight(
        &self,
        ray: &Ray,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
    ) -> FlightEvent {
        self.sample_flight_entering(ray, t_max, start, sampler, stats, || {})
    }

    /// [`sample_flight`](Self::sample_flight), calling `on_entry` first if the ray enters the
    /// box, i.e. only when a collision is possible: a caller that prepares for one (the path
    /// tracer prefetches its light sample) spends nothing on rays that miss the medium.
    pub fn sample_flight_entering(
        &self,
        ray: &Ray,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
        on_entry: impl FnOnce(),
    ) -> FlightEvent {
        self.sample_flight_between(ray, 0.0, t_max, start, sampler, stats, on_entry)
    }

    /// [`sample_flight_entering`](Self::sample_flight_entering) over the stretch `[t_min,
    /// t_max]` of `ray`: a flight that continues a ray past an index-matched surface from empty
    /// space keeps the ray (and its origin, which a camera structure recognizes), so its age
    /// reference is where the stretch enters the box.
    #[allow(clippy::too_many_arguments)]
    pub fn sample_flight_between(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
        on_entry: impl FnOnce(),
    ) -> FlightEvent {
        let Some((law, span)) = self.span(ray, t_min, t_max, start) else {
            stats.flights += 1;
            return FlightEvent::Escaped;
        };
        on_entry();
        if let Some(family) = &self.family {
            return super::optical_depth::sample_flight(family, &self.field, &span, start, sampler, stats);
        }
        // A flight from the camera's apex runs down its tile's column of the frustum structure:
        // the bound holds on every ray from the apex through the tile, whatever its law or age.
        if let Some(camera) = &self.camera
            && ray.o == camera.pinhole().apex
            && let Some(column) = camera.column(ray.d)
        {
            return dispatch_law!(law, l => dispatch_field!(&self.field, f =>
            if self.tracking.two_stage {
                delta_track::<true, _, _, _>(l, &f, &column, &span, sampler, stats)
            } else {
                delta_track::<false, _, _, _>(l, &f, &column, &span, sampler, stats)
            }));
        }
        dispatch_law!(law, l => dispatch_field!(&self.field, f => dispatch_majorant!(&self.majorant, m =>
        if self.tracking.two_stage {
            delta_track::<true, _, _, _>(l, &f, m, &span, sampler, stats)
        } else {
            delta_track::<false, _, _, _>(l, &f, m, &span, sampler, stats)
        })))
    }

    /// [`sample_flight`](Self::sample_flight) for every job, `in_flight` flights at a time on
    /// this thread ([`super::interleaved`]): `out[i]` gets the flight of
    /// `jobs[i]` drawn from `sampler(i)`, bit for bit what `sample_flight` returns with that
    /// sampler, and `stats` counts the same work. Flights are grouped by their law (a pass per
    /// law), and those down a camera column are tracked one at a time.
    pub fn sample_flights_interleaved(
        &self,
        jobs: &[RayJob],
        in_flight: usize,
        sampler: impl Fn(usize) -> Sampler,
        stats: &mut TrackStats,
        out: &mut [FlightEvent],
    ) {
        assert_eq!(jobs.len(), out.len(), "one event per job");
        out.fill(FlightEvent::Escaped);
        let through_camera = |j: &RayJob| {
            self.camera.as_ref().is_some_and(|c| j.ray.o == c.pinhole().apex && c.column(j.ray.d).is_some())
        };
        if self.camera.is_some() {
            for (i, j) in jobs.iter().enumerate() {
                if through_camera(j) && self.span(&j.ray, 0.0, j.t_max, j.start).is_some() {
                    out[i] = self.sample_flight(&j.ray, j.t_max, j.start, &mut sampler(i), stats);
                }
            }
        }
        let laws = [self.model.scatter_law(), self.model.first_flight_law(self.first_flight)];
        for (pass, &law) in laws.iter().enumerate() {
            if pass == 1 && laws[1] == laws[0] {
                break;
            }
            let mut missed = 0;
            let flights = jobs.iter().enumerate().filter_map(|(i, j)| {
                let Some((l, span)) = self.span(&j.ray, 0.0, j.t_max, j.start) else {
                    missed += u64::from(pass == 0);
                    return None;
                };
                (l == law && !through_camera(j)).then_some((i, span))
            });
            dispatch_law!(law, l => dispatch_field!(&self.field, f => dispatch_majorant!(&self.majorant, m =>
            if self.tracking.two_stage {
                interleaved::track_flights::<true, _, _, _>(l, &f, m, flights, in_flight, &sampler, stats, out)
            } else {
                interleaved::track_flights::<false, _, _, _>(l, &f, m, flights, in_flight, &sampler, stats, out)
            })));
            stats.flights += missed;
        }
    }

    /// [`transmittance`](Self::transmittance) for every job, `in_flight` shadow rays at a time
    /// on this thread: `out[i]` gets the estimate along `jobs[i]` drawn from `sampler(i)`, bit
    /// for bit what `transmittance` returns with that sampler, and `stats` counts the same work.
    pub fn transmittances_interleaved(
        &self,
        jobs: &[RayJob],
        in_flight: usize,
        sampler: impl Fn(usize) -> Sampler,
        stats: &mut TrackStats,
        out: &mut [f32],
    ) {
        assert_eq!(jobs.len(), out.len(), "one estimate per job");
        out.fill(1.0);
        let laws = [self.model.scatter_law(), self.model.first_flight_law(self.first_flight)];
        for (pass, &law) in laws.iter().enumerate() {
            if pass == 1 && laws[1] == laws[0] {
                break;
            }
            let mut missed = 0;
            let rays = jobs.iter().enumerate().filter_map(|(i, j)| {
                let Some((l, span)) = self.span(&j.ray, 0.0, j.t_max, j.start) else {
                    missed += u64::from(pass == 0);
                    return None;
                };
                (l == law).then_some((i, span))
            });
            let residual = self.tracking.residual;
            dispatch_law!(law, l => dispatch_field!(&self.field, f => dispatch_majorant!(&self.majorant, m =>
                interleaved::track_shadow_rays(l, &f, m, residual, rays, in_flight, &sampler, stats, out))));
            stats.transmittance_calls += missed;
        }
    }

    /// Estimates by ratio tracking the transmittance along `ray` up to `t_max`.
    pub fn transmittance(
        &self,
        ray: &Ray,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
    ) -> f32 {
        self.transmittance_between(ray, 0.0, t_max, start, sampler, stats)
    }

    /// [`transmittance`](Self::transmittance) over the stretch `[t_min, t_max]` of `ray`.
    pub fn transmittance_between(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
    ) -> f32 {
        let Some((law, span)) = self.span(ray, t_min, t_max, start) else {
            stats.transmittance_calls += 1;
            return 1.0;
        };
        if let Some(family) = &self.family {
            return super::optical_depth::transmittance(family, &self.field, &span, start, stats);
        }
        dispatch_law!(law, l => dispatch_field!(&self.field, f => dispatch_majorant!(&self.majorant, m =>
        if self.tracking.residual {
            residual_ratio_track(l, &f, m, &span, sampler, stats)
        } else {
            ratio_track(l, &f, m, &span, sampler, stats)
        })))
    }

    /// [`sample_flight_between`](Self::sample_flight_between) for a path with hero channel
    /// `path.hero`, multiplying `pdfs` by the channels' densities of the flight's events (see
    /// [`super::spectral`]); a grey medium's flight is the grey one and leaves `pdfs` alone.
    #[allow(clippy::too_many_arguments)]
    pub fn sample_flight_hero_between(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        start: FlightStart,
        path: &HeroPath,
        pdfs: &mut Rgb,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
        on_entry: impl FnOnce(),
    ) -> FlightEvent {
        let Some(ratios) = self.channels else {
            return self.sample_flight_between(ray, t_min, t_max, start, sampler, stats, on_entry);
        };
        let Some((law, span)) = self.span(ray, t_min, t_max, start) else {
            stats.flights += 1;
            return FlightEvent::Escaped;
        };
        on_entry();
        let hero = path.hero;
        if let Some(camera) = &self.camera
            && ray.o == camera.pinhole().apex
            && let Some(column) = camera.column(ray.d)
        {
            return dispatch_law!(law, l => dispatch_field!(&self.field, f =>
            if self.tracking.two_stage {
                delta_track_hero::<true, _, _, _>(l, &f, &column, &span, ratios, hero, sampler, stats, pdfs)
            } else {
                delta_track_hero::<false, _, _, _>(l, &f, &column, &span, ratios, hero, sampler, stats, pdfs)
            }));
        }
        dispatch_law!(law, l => dispatch_field!(&self.field, f => dispatch_majorant!(&self.majorant, m =>
        if self.tracking.two_stage {
            delta_track_hero::<true, _, _, _>(l, &f, m, &span, ratios, hero, sampler, stats, pdfs)
        } else {
            delta_track_hero::<false, _, _, _>(l, &f, m, &span, ratios, hero, sampler, stats, pdfs)
        })))
    }

    /// [`transmittance_between`](Self::transmittance_between) of every channel.
    pub fn transmittance_rgb_between(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        start: FlightStart,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
    ) -> Rgb {
        let Some(ratios) = self.channels else {
            return Rgb::splat(self.transmittance_between(ray, t_min, t_max, start, sampler, stats));
        };
        let Some((law, span)) = self.span(ray, t_min, t_max, start) else {
            stats.transmittance_calls += 1;
            return Rgb::ONE;
        };
        dispatch_law!(law, l => dispatch_field!(&self.field, f => dispatch_majorant!(&self.majorant, m =>
        if self.tracking.residual {
            residual_ratio_track_rgb(l, &f, m, &span, ratios, sampler, stats)
        } else {
            ratio_track_rgb(l, &f, m, &span, ratios, sampler, stats)
        })))
    }
}

impl Medium {
    /// `count` free flights along `ray` from `start`: each one's distance (infinity for an
    /// escape) and the counters over all of them. Flight `i` draws from stream `(seed, i)`, so
    /// the distances are the same at any thread count; the CLI's `sample-free-paths` and the
    /// Python package both sample through here.
    pub fn sample_free_paths(
        &self,
        ray: &Ray,
        start: FlightStart,
        count: u64,
        seed: u64,
    ) -> (Vec<f32>, TrackStats) {
        use rayon::prelude::*;
        (0..count)
            .into_par_iter()
            .fold(
                || (Vec::new(), TrackStats::default()),
                |(mut out, mut stats), i| {
                    let mut sampler = Sampler::new(seed, i, 0);
                    out.push(match self.sample_flight(ray, f32::INFINITY, start, &mut sampler, &mut stats) {
                        FlightEvent::Collision { t, .. } => t,
                        FlightEvent::Escaped => f32::INFINITY,
                    });
                    (out, stats)
                },
            )
            .reduce(
                || (Vec::new(), TrackStats::default()),
                |(mut a, mut sa), (b, sb)| {
                    a.extend(b);
                    sa += sb;
                    (a, sa)
                },
            )
    }
}
