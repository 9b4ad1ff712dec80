//! Majorant structures: piecewise bounds σ̄ ≥ σ along a ray, for delta and ratio tracking.
//!
//! A structure turns a ray interval into consecutive [`MajorantSegment`]s. Trackers are generic
//! over [`MajorantStructure`] and dispatch once per flight (see [`dispatch_majorant!`](crate::dispatch_majorant)), so
//! benchmarks compare data structures, not dispatch cost. Implemented:
//!
//! | name            | structure                         | bound on a segment                  |
//! |-----------------|-----------------------------------|-------------------------------------|
//! | `global`        | one bound for the whole medium    | sup_s σ(τ_max, s)                   |
//! | `grid-a`        | uniform grid of per-cell max τ    | sup_s σ(τ_cell, s)  (seed, method A) |
//! | `grid-b`        | per cell, per age bin k: σ(τ_cell, kW) | smallest kW ≥ s_far (seed, method B) |
//! | `grid-b-direct` | per-cell max τ                    | σ(τ_cell, s_far) (s_near if decreasing) |
//! | `global-age`    | one τ_max for the whole medium    | σ(τ_max, s) at every age s (age-exact) |
//! | `grid-age`      | uniform grid of per-cell max τ    | σ(τ_cell, s) at every age s (age-exact) |
//!
//! Beside them, for one camera's primary rays only, [`FrustumMajorant`]: per image tile, a
//! column of depth pieces along the tile's frustum, bound σ(τ_piece, s_far). `auto` adds it
//! once the camera is known ([`Medium::with_camera`](crate::tracking::Medium::with_camera)).
//!
//! Bounds are conservative for the lookup mode (see
//! [`DensityField::tau_max_in`](crate::density::DensityField::tau_max_in)) and carry only the
//! rounding guard [`crate::free_path::law::ROUNDING_GUARD`].
//!
//! The age-exact structures' segments are not constant: their bound follows the law itself at
//! the segment's τ bound ([`SegmentBound::AgeLaw`]), and the traversal samples the tentative
//! collisions of that inhomogeneous majorant process exactly, by inverting its closed-form
//! optical depth ([`ExtinctionLaw::sample_age`]). A structure says so with
//! [`MajorantStructure::AGE_EXACT`], a constant, so the constant-bound structures keep their own
//! traversal loop untouched.

pub mod adaptive;
pub mod costs;
pub mod dda;
pub mod frustum;
pub mod global;
pub mod grid;
pub mod point_bound;

use thiserror::Error;

use crate::closed_set::ClosedSet;
use crate::density::DensityField;
use crate::free_path::law::ROUNDING_GUARD;
use crate::free_path::{ExtinctionLaw, Law};
use crate::geometry::{Ray, Vec3};

pub use adaptive::AdaptiveGrid;
pub use costs::TrackingCosts;
pub use dda::{Dda, GridFrame};
pub use frustum::{FrustumMajorant, FrustumSummary};
pub use global::{GlobalAgeMajorant, GlobalMajorant};
pub use grid::{
    CellBound, ExtremeCell, GridA, GridAge, GridB, GridBDirect, GridMajorant, MajorantGrid, MethodA,
    MethodAge, MethodB, MethodBDirect,
};
pub use point_bound::PointBound;

/// `adaptive-a`: a coarse grid refined per cell by the cost model, method A's bound per cell.
pub type AdaptiveA = AdaptiveGrid<MethodA>;
/// `adaptive-b-direct`: the same partition with method B's direct far-end bound per cell.
pub type AdaptiveBDirect = AdaptiveGrid<MethodBDirect>;

/// One piece of a piecewise majorant along a ray: on `t_min ≤ t < t_max`, σ ≤ `sigma_maj`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MajorantSegment {
    /// Start of the segment (ray parameter, world units).
    pub t_min: f32,
    /// End of the segment.
    pub t_max: f32,
    /// A constant bound on σ over the segment (1/length); 0 means the segment is empty and
    /// trackers skip it (the age still advances, since it is computed from t).
    pub sigma_maj: f32,
    /// The largest τ on the segment. With it a tracker can use the s-continuous bound
    /// σ(τ_max, s) inside the segment instead of the constant `sigma_maj`.
    pub tau_max: f32,
    /// What the majorant process's rate is inside the segment.
    pub bound: SegmentBound,
    /// A τ no lookup on the segment falls below (0 where the structure keeps no minorants):
    /// the control of residual ratio tracking.
    pub tau_min: f32,
}

/// The shape of a segment's majorant σ̄ as a function of the age s.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentBound {
    /// σ̄ = `sigma_maj`, constant over the segment.
    Constant,
    /// σ̄(s) = σ(τ_max, s) · [`ROUNDING_GUARD`]: the law itself at the segment's τ bound, which
    /// bounds σ at every point and age since every law is non-decreasing in τ. `sigma_maj`
    /// still holds a constant bound (σ̄'s sup over the segment's ages).
    AgeLaw,
    /// σ̄(s) = σ(τ_max, s) with no guard, because every lookup on the segment returns exactly
    /// `tau_max` (a constant density): the majorant is the hazard itself, bit for bit, so every
    /// tentative collision is real and needs no lookup. Rounding cannot make σ exceed it — σ
    /// and σ̄ are the same f32 expression of the same arguments.
    AgeLawExact,
}

impl MajorantSegment {
    /// σ̄ at age `s` under `law`: the rate of the majorant process there.
    #[inline(always)]
    pub fn sigma_maj_at<L: ExtinctionLaw>(&self, law: &L, s: f32) -> f32 {
        match self.bound {
            SegmentBound::Constant => self.sigma_maj,
            SegmentBound::AgeLaw => law.sigma(self.tau_max, s) * ROUNDING_GUARD,
            SegmentBound::AgeLawExact => law.sigma(self.tau_max, s),
        }
    }
}

/// A structure that bounds σ piecewise along rays. `segments` is called once per flight; the
/// returned iterator is the structure-specific traversal state and allocates nothing.
pub trait MajorantStructure: Sync {
    /// Whether the segments may be age-exact ([`SegmentBound::AgeLaw`] or
    /// [`SegmentBound::AgeLawExact`]); false promises they are all [`SegmentBound::Constant`],
    /// and the traversal then runs its constant-rate loop.
    const AGE_EXACT: bool = false;

    /// The traversal state for one flight under law `L`.
    type Segments<'a, L: ExtinctionLaw + 'a>: Iterator<Item = MajorantSegment>
    where
        Self: 'a;

    /// Segments covering `[t_min, t_max]` of `ray` (already clipped to the medium's box),
    /// contiguous and in order, for a flight whose age is `s_offset + t` at parameter t.
    fn segments<'a, L: ExtinctionLaw + 'a>(
        &'a self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        law: L,
        s_offset: f32,
    ) -> Self::Segments<'a, L>;

    /// An upper bound on τ at the point `p` of a segment whose τ bound is `segment_tau_max`:
    /// that bound itself, unless the structure keeps a finer one to read at a point
    /// ([`PointBound`]). It costs no traversal, so a tracker can settle a tentative collision
    /// against it before it looks the density up.
    #[inline(always)]
    fn point_tau_max(&self, _p: Vec3, segment_tau_max: f32) -> f32 {
        segment_tau_max
    }

    /// Bytes of storage the structure holds (the density grid excluded).
    fn bytes(&self) -> usize;
}

/// The structures, named as the CLI, scene files and reports spell them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MajorantKind {
    /// `global`: plain delta tracking, the baseline.
    Global,
    /// `grid-a`: the seed's method A.
    GridA,
    /// `grid-b`: the seed's method B with its table of kW bins.
    GridB,
    /// `grid-b-direct`: method B's bound computed directly from the segment's age range.
    GridBDirect,
    /// `adaptive-a`: `res` coarse cells, each refined into up to 8³ sub-cells where the cost
    /// model says it pays; method A's bound per cell.
    AdaptiveA,
    /// `adaptive-b-direct`: the same partition with method B's direct bound per cell.
    AdaptiveBDirect,
    /// `global-age`: one τ_max for the medium, bound σ(τ_max, s) at every age (age-exact).
    GlobalAge,
    /// `grid-age`: per-cell τ_max on the uniform grid, bound σ(τ_cell, s) at every age.
    GridAge,
    /// `auto`: the structure the cost model picks for the medium when it is built
    /// ([`crate::tracking::auto`]); never a built structure itself, so not in [`Self::ALL`].
    Auto,
}

impl MajorantKind {
    /// All kinds, baseline first.
    pub const ALL: [MajorantKind; 8] = [
        MajorantKind::Global,
        MajorantKind::GridA,
        MajorantKind::GridB,
        MajorantKind::GridBDirect,
        MajorantKind::AdaptiveA,
        MajorantKind::AdaptiveBDirect,
        MajorantKind::GlobalAge,
        MajorantKind::GridAge,
    ];

    /// Whether the kind's segments follow the law in the age ([`SegmentBound::AgeLaw`]).
    pub fn is_age_exact(self) -> bool {
        matches!(self, MajorantKind::GlobalAge | MajorantKind::GridAge)
    }
}

impl ClosedSet for MajorantKind {
    const WHAT: &'static str = "majorant structure";
    const VARIANTS: &'static [Self] = &[
        MajorantKind::Global,
        MajorantKind::GridA,
        MajorantKind::GridB,
        MajorantKind::GridBDirect,
        MajorantKind::AdaptiveA,
        MajorantKind::AdaptiveBDirect,
        MajorantKind::GlobalAge,
        MajorantKind::GridAge,
        MajorantKind::Auto,
    ];

    fn name(self) -> &'static str {
        match self {
            MajorantKind::Global => "global",
            MajorantKind::GridA => "grid-a",
            MajorantKind::GridB => "grid-b",
            MajorantKind::GridBDirect => "grid-b-direct",
            MajorantKind::AdaptiveA => "adaptive-a",
            MajorantKind::AdaptiveBDirect => "adaptive-b-direct",
            MajorantKind::GlobalAge => "global-age",
            MajorantKind::GridAge => "grid-age",
            MajorantKind::Auto => "auto",
        }
    }

    fn help(self) -> &'static str {
        match self {
            MajorantKind::Global => "Plain delta tracking, the baseline",
            MajorantKind::GridA => "The seed's method A",
            MajorantKind::GridB => "The seed's method B with its table of kW bins",
            MajorantKind::GridBDirect => "Method B's bound computed directly from the segment's age range",
            MajorantKind::AdaptiveA => {
                "Coarse cells (the grid resolution), each refined into up to 8³ sub-cells where the cost \
                 model says it pays; method A's bound per cell"
            }
            MajorantKind::AdaptiveBDirect => "The same partition with method B's direct bound per cell",
            MajorantKind::GlobalAge => "One τ_max for the medium, bound σ(τ_max, s) at every age (age-exact)",
            MajorantKind::GridAge => "Per-cell τ_max on the uniform grid, bound σ(τ_cell, s) at every age",
            MajorantKind::Auto => "The structure the cost model picks for the medium when it is built",
        }
    }
}

crate::closed_set_traits!(MajorantKind);

/// Default grid resolution per axis for the grid structures. Chosen by the resolution sweep
/// of the experiments on the seed's medium; at a 128³ density grid every structure stays
/// under 10% of the grid's bytes (method B's table included).
pub const DEFAULT_GRID_RES: [usize; 3] = [16, 16, 16];

/// Which structure to build, and at what resolution (ignored by `global` and `global-age`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MajorantSpec {
    /// The structure.
    pub kind: MajorantKind,
    /// Cells per axis for the grid structures.
    pub res: [usize; 3],
}

impl MajorantSpec {
    /// `kind` at the default resolution.
    pub fn new(kind: MajorantKind) -> Self {
        Self { kind, res: DEFAULT_GRID_RES }
    }

    /// This spec at resolution `res`.
    pub fn with_res(self, res: [usize; 3]) -> Self {
        Self { res, ..self }
    }
}

/// What was wrong with a majorant request.
#[derive(Clone, Debug, Error, PartialEq, Eq)]
pub enum MajorantError {
    /// Zero or absurd grid resolution.
    #[error("majorant grid resolution {0:?} is invalid: each axis needs 1 to 1024 cells")]
    BadResolution([usize; 3]),
    /// `auto` names a choice, made where the medium is known, not a structure to build.
    #[error("the `auto` structure is resolved by the medium that builds it, not built directly")]
    Unresolved,
}

/// A built structure of any kind (the enum the renderer stores).
#[derive(Clone, Debug)]
pub enum Majorant {
    /// See [`GlobalMajorant`].
    Global(GlobalMajorant),
    /// See [`GridA`].
    GridA(GridA),
    /// See [`GridB`].
    GridB(GridB),
    /// See [`GridBDirect`].
    GridBDirect(GridBDirect),
    /// See [`AdaptiveA`].
    AdaptiveA(AdaptiveA),
    /// See [`AdaptiveBDirect`].
    AdaptiveBDirect(AdaptiveBDirect),
    /// See [`GlobalAgeMajorant`].
    GlobalAge(GlobalAgeMajorant),
    /// See [`GridAge`].
    GridAge(GridAge),
}

impl Majorant {
    /// Builds `spec` over `field` for flights under the given `laws` (method B tabulates its
    /// bins per law; the others ignore them).
    pub fn build(spec: MajorantSpec, field: &DensityField, laws: &[Law]) -> Result<Self, MajorantError> {
        match spec.kind {
            MajorantKind::Global => return Ok(Majorant::Global(GlobalMajorant::new(field))),
            MajorantKind::GlobalAge => return Ok(Majorant::GlobalAge(GlobalAgeMajorant::new(field))),
            MajorantKind::Auto => return Err(MajorantError::Unresolved),
            _ => {}
        }
        if spec.res.iter().any(|&r| r == 0 || r > 1024) {
            return Err(MajorantError::BadResolution(spec.res));
        }
        let costs = TrackingCosts::default();
        Ok(match spec.kind {
            MajorantKind::Global | MajorantKind::GlobalAge | MajorantKind::Auto => {
                unreachable!("handled above")
            }
            MajorantKind::GridA => Majorant::GridA(GridA::new(MajorantGrid::new(field, spec.res))),
            MajorantKind::GridB => Majorant::GridB(GridB::new(MajorantGrid::new(field, spec.res), laws)),
            MajorantKind::GridBDirect => {
                Majorant::GridBDirect(GridBDirect::new(MajorantGrid::new(field, spec.res)))
            }
            MajorantKind::GridAge => Majorant::GridAge(GridAge::new(MajorantGrid::new(field, spec.res))),
            MajorantKind::AdaptiveA => {
                Majorant::AdaptiveA(AdaptiveGrid::new(field, spec.res, MethodA, costs))
            }
            MajorantKind::AdaptiveBDirect => {
                Majorant::AdaptiveBDirect(AdaptiveGrid::new(field, spec.res, MethodBDirect, costs))
            }
        })
    }

    /// The structure with per-cell minima of `field` on its segments, for residual ratio
    /// tracking: the uniform grids keep them; other structures report τ_min = 0 (which makes
    /// residual tracking plain ratio tracking there).
    pub fn with_minorants(self, field: &DensityField) -> Self {
        match self {
            Majorant::GridA(m) => Majorant::GridA(m.with_minorants(field)),
            Majorant::GridBDirect(m) => Majorant::GridBDirect(m.with_minorants(field)),
            other => other,
        }
    }

    /// The structure without per-cell minima (plain ratio tracking has no use for them).
    pub fn without_minorants(self) -> Self {
        match self {
            Majorant::GridA(m) => Majorant::GridA(m.without_minorants()),
            Majorant::GridBDirect(m) => Majorant::GridBDirect(m.without_minorants()),
            other => other,
        }
    }

    /// The structure with a finer bound read at points ([`PointBound`]) where it is a uniform
    /// grid: at `res` cells, or where `res` is None at the resolution [`PointBound::res_for`]
    /// gives (none if it gives none); other structures unchanged.
    pub fn with_point_bound(self, field: &DensityField, res: Option<[usize; 3]>) -> Self {
        match self {
            Majorant::GridA(m) => Majorant::GridA(m.with_point_bound(field, res)),
            Majorant::GridB(m) => Majorant::GridB(m.with_point_bound(field, res)),
            Majorant::GridBDirect(m) => Majorant::GridBDirect(m.with_point_bound(field, res)),
            Majorant::GridAge(m) => Majorant::GridAge(m.with_point_bound(field, res)),
            other => other,
        }
    }

    /// The structure without a point bound.
    pub fn without_point_bound(self) -> Self {
        match self {
            Majorant::GridA(m) => Majorant::GridA(m.without_point_bound()),
            Majorant::GridB(m) => Majorant::GridB(m.without_point_bound()),
            Majorant::GridBDirect(m) => Majorant::GridBDirect(m.without_point_bound()),
            Majorant::GridAge(m) => Majorant::GridAge(m.without_point_bound()),
            other => other,
        }
    }

    /// The point bound's resolution, if the structure keeps one.
    pub fn point_bound_res(&self) -> Option<[usize; 3]> {
        let grid = match self {
            Majorant::GridA(m) => m.grid(),
            Majorant::GridB(m) => m.grid(),
            Majorant::GridBDirect(m) => m.grid(),
            Majorant::GridAge(m) => m.grid(),
            _ => return None,
        };
        grid.point_bound().map(PointBound::res)
    }

    /// Whether the segments carry per-cell minima (τ_min > 0 where the density allows), which
    /// residual ratio tracking uses as its control.
    pub fn has_minorants(&self) -> bool {
        match self {
            Majorant::GridA(m) => m.grid().has_minorants(),
            Majorant::GridBDirect(m) => m.grid().has_minorants(),
            _ => false,
        }
    }

    /// The kind and, for the grids and partitions, the resolution: `grid-a@8` (what banners
    /// print).
    pub fn label(&self) -> String {
        let res = match self {
            Majorant::Global(_) | Majorant::GlobalAge(_) => None,
            Majorant::GridA(m) => Some(m.grid().res()),
            Majorant::GridB(m) => Some(m.grid().res()),
            Majorant::GridBDirect(m) => Some(m.grid().res()),
            Majorant::GridAge(m) => Some(m.grid().res()),
            Majorant::AdaptiveA(m) => Some(m.res()),
            Majorant::AdaptiveBDirect(m) => Some(m.res()),
        };
        match res {
            None => self.kind().to_string(),
            Some([x, y, z]) if x == y && y == z => format!("{}@{x}", self.kind()),
            Some([x, y, z]) => format!("{}@{x},{y},{z}", self.kind()),
        }
    }

    /// The structure's kind.
    pub fn kind(&self) -> MajorantKind {
        match self {
            Majorant::Global(_) => MajorantKind::Global,
            Majorant::GridA(_) => MajorantKind::GridA,
            Majorant::GridB(_) => MajorantKind::GridB,
            Majorant::GridBDirect(_) => MajorantKind::GridBDirect,
            Majorant::AdaptiveA(_) => MajorantKind::AdaptiveA,
            Majorant::AdaptiveBDirect(_) => MajorantKind::AdaptiveBDirect,
            Majorant::GlobalAge(_) => MajorantKind::GlobalAge,
            Majorant::GridAge(_) => MajorantKind::GridAge,
        }
    }

    /// The extreme voxels the structure refines along the ray (uniform grids), or that it
    /// cannot isolate (the others, checked on a default grid): what the render banner warns
    /// about.
    pub fn extreme_cells(&self, field: &DensityField) -> Option<ExtremeCell> {
        match self {
            Majorant::GridA(m) => m.grid().extreme_cells().copied(),
            Majorant::GridB(m) => m.grid().extreme_cells().copied(),
            Majorant::GridBDirect(m) => m.grid().extreme_cells().copied(),
            Majorant::GridAge(m) => m.grid().extreme_cells().copied(),
            _ => MajorantGrid::new(field, DEFAULT_GRID_RES).extreme_cells().copied(),
        }
    }

    /// Whether flights through this structure stay bounded near extreme voxels: only the
    /// uniform grids refine them (and method A's age-free bound stays loose by the age factor
    /// under laws whose σ saturates in τ).
    pub fn isolates_extreme_voxels(&self) -> bool {
        matches!(
            self,
            Majorant::GridA(_) | Majorant::GridB(_) | Majorant::GridBDirect(_) | Majorant::GridAge(_)
        )
    }

    /// Bytes of storage.
    pub fn bytes(&self) -> usize {
        crate::dispatch_majorant!(self, m => m.bytes())
    }

    /// The segments along a ray, collected (for tests and tools; trackers iterate instead).
    pub fn collect_segments(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        law: Law,
        s_offset: f32,
    ) -> Vec<MajorantSegment> {
        crate::dispatch_law!(law, l => crate::dispatch_majorant!(self, m => m.segments(ray, t_min, t_max, l, s_offset).collect()))
    }
}

/// Runs `$body` with `$m` bound to the concrete structure inside `$majorant` (a `&Majorant`).
#[macro_export]
macro_rules! dispatch_majorant {
    ($majorant:expr, $m:ident => $body:expr) => {
        match $majorant {
            $crate::majorant::Majorant::Global($m) => $body,
            $crate::majorant::Majorant::GridA($m) => $body,
            $crate::majorant::Majorant::GridB($m) => $body,
            $crate::majorant::Majorant::GridBDirect($m) => $body,
            $crate::majorant::Majorant::AdaptiveA($m) => $body,
            $crate::majorant::Majorant::AdaptiveBDirect($m) => $body,
            $crate::majorant::Majorant::GlobalAge($m) => $body,
            $crate::majorant::Majorant::GridAge($m) => $body,
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;

    #[test]
    fn labels_name_the_kind_and_the_resolution() {
        let field = DensityField::constant(Aabb::UNIT, 2.0).unwrap();
        let label = |kind, res| {
            Majorant::build(MajorantSpec::new(kind).with_res(res), &field, &[Law::Exponential])
                .unwrap()
                .label()
        };
        assert_eq!(label(MajorantKind::Global, [16; 3]), "global");
        assert_eq!(label(MajorantKind::GridA, [8; 3]), "grid-a@8");
        assert_eq!(label(MajorantKind::GridBDirect, [4, 2, 8]), "grid-b-direct@4,2,8");
        assert_eq!(label(MajorantKind::AdaptiveA, [4; 3]), "adaptive-a@4");
    }
}
