//! The structure shadow rays are ratio-tracked through, which is not the flights' own.
//!
//! Over a stretch where σ and σ̄ are constant, ratio tracking's relative variance is
//! Var[T̂]/T² = exp(∫σ²/σ̄ dt) − 1, which falls as σ̄ grows: with σ̄ = σ the estimate is as
//! coarse as a binary hit-or-miss one, with σ̄ → ∞ it becomes exact. A tight per-cell majorant
//! is what free flights want (fewer tentative collisions, same distribution) but not what
//! shadow rays want. On a 64³ noise medium (K = 10, E = 2) under a constant sky, ratio tracking
//! through the flights' 16³ grid gave 1.22× the pixel variance of Mitsuba 3's volpath, which
//! ratio-tracks through one global majorant; through the global majorant Kiri matched it
//! (`tools/variance_vs_mitsuba.py`). A looser structure costs more tentative collisions per
//! shadow ray, so it is chosen per medium within a cost budget ([`shadow_medium`]).

use crate::majorant::{Majorant, MajorantGrid, MajorantKind, MajorantSpec};

use super::{Medium, TrackingOptions};

/// How much more a shadow ray may cost than through the flights' structure, as the ratio of
/// the volume means of the per-cell bounds τ_max (tentative collisions per unit length of a
/// ray crossing the medium). Measured with `tools/variance_vs_mitsuba.py` and `kiri render
/// --variance`: see [`shadow_medium`].
pub const SHADOW_COST_LIMIT: f32 = 2.0;

/// The medium shadow rays are ratio-tracked through: `medium` over the coarsest structure —
/// the flights' grid coarsened by halving its resolution, down to the global majorant — whose
/// mean per-cell τ bound is at most [`SHADOW_COST_LIMIT`] times that of the flights' grid.
/// Coarser cells bound σ more loosely, which lowers ratio tracking's variance (see the module
/// doc) and raises its cost. Any conservative structure keeps the estimate unbiased.
///
/// Where the density is smooth (a dense, low-contrast medium), coarse cells are barely looser
/// on average and the global majorant is affordable; where it is sparse (high contrast, most
/// cells nearly empty), even a halved grid would double the work and little is gained, since
/// per-cell bounds are then loose within each cell anyway. Grids of method B are replaced by
/// method A: their age bins would tighten the bound further. With residual ratio tracking the
/// flights' own structure is kept if it carries per-cell minima (a uniform grid of method A or
/// the direct method-B bound); otherwise the estimate is plain ratio tracking, chosen as above.
pub fn shadow_medium(medium: &Medium) -> Medium {
    // Residual ratio tracking wants the flights' tight cells: its rate is σ̄ − σ_c, small where
    // τ_max and τ_min are close, and its factors stay near 1 however tight σ̄ is. A structure
    // without minima has no control to offer: its shadow rays go as plain ratio tracking's.
    if medium.tracking().residual {
        if medium.majorant().has_minorants() {
            return medium.clone();
        }
        let plain = TrackingOptions { residual: false, ..medium.tracking() };
        return shadow_medium(&medium.clone().with_tracking(plain));
    }
    // The flights' cells: the grid itself, or an adaptive partition's coarse cells.
    let coarse;
    let flights = match medium.majorant() {
        Majorant::Global(_) | Majorant::GlobalAge(_) => return medium.clone(),
        Majorant::GridA(m) => m.grid(),
        Majorant::GridB(m) => m.grid(),
        Majorant::GridBDirect(m) => m.grid(),
        Majorant::GridAge(m) => m.grid(),
        Majorant::AdaptiveA(m) => {
            coarse = MajorantGrid::new(medium.field(), m.res());
            &coarse
        }
        Majorant::AdaptiveBDirect(m) => {
            coarse = MajorantGrid::new(medium.field(), m.res());
            &coarse
        }
    };
    // Extreme voxels: only the flights' own uniform grid refines them along the ray; a global
    // or coarser bound would take the speck's τ for every shadow ray.
    if flights.extreme_cells().is_some() {
        return match medium.majorant().kind() {
            MajorantKind::AdaptiveA | MajorantKind::AdaptiveBDirect => medium
                .with_majorant(MajorantSpec::new(MajorantKind::GridA).with_res(flights.res()))
                .expect("a grid as fine as a valid partition's coarse cells"),
            _ => medium.clone(),
        };
    }
    let budget = SHADOW_COST_LIMIT as f64 * mean_tau_max(flights);
    let spec = if medium.field().tau_max() as f64 <= budget {
        MajorantSpec::new(MajorantKind::Global)
    } else {
        let mut res = flights.res();
        while res.iter().any(|&n| n > 1) {
            let coarser = res.map(|n| n.div_ceil(2));
            if mean_tau_max(&MajorantGrid::new(medium.field(), coarser)) > budget {
                break;
            }
            res = coarser;
        }
        // Not coarsened at all: the flights' own structure, unless its bound is method B's
        // (its age bins only tighten it) — an adaptive partition keeps its refined cells, which a
        // grid at its coarse resolution would lose.
        let kind = medium.majorant().kind();
        if res == flights.res() && !matches!(kind, MajorantKind::GridB | MajorantKind::GridBDirect) {
            return medium.clone();
        }
        MajorantSpec::new(MajorantKind::GridA).with_res(res)
    };
    medium.with_majorant(spec).expect("the global majorant, or a grid no finer than a valid one")
}

/// The volume mean of a grid's per-cell τ bounds (1/length).
fn mean_tau_max(grid: &MajorantGrid) -> f64 {
    grid.tau_max().iter().map(|&t| t as f64).sum::<f64>() / grid.tau_max().len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::{DensityField, Lookup, VoxelGrid};
    use crate::free_path::{FirstFlight, FreePathModel};
    use crate::geometry::Aabb;

    fn medium_over(field: DensityField, kind: MajorantKind) -> Medium {
        Medium::new(field, FreePathModel::Exponential, FirstFlight::Reciprocal, MajorantSpec::new(kind))
            .unwrap()
    }

    /// A 32³ grid that is 0 except in one corner voxel: per-cell bounds are nearly all 0.
    fn sparse_field() -> DensityField {
        let n = 32;
        let mut data = vec![0.0; n * n * n];
        data[0] = 10.0;
        DensityField::grid(Aabb::UNIT, 1.0, VoxelGrid::new([n; 3], data).unwrap(), Lookup::Trilinear).unwrap()
    }

    #[test]
    fn a_uniform_medium_ratio_tracks_shadow_rays_through_the_global_majorant() {
        let m = medium_over(DensityField::constant(Aabb::UNIT, 4.0).unwrap(), MajorantKind::GridA);
        assert_eq!(shadow_medium(&m).majorant().kind(), MajorantKind::Global);
    }

    #[test]
    fn a_sparse_medium_keeps_a_grid_no_looser_than_the_cost_limit() {
        for kind in [MajorantKind::GridA, MajorantKind::GridB, MajorantKind::GridBDirect] {
            let m = medium_over(sparse_field(), kind);
            let s = shadow_medium(&m);
            let Majorant::GridA(grid) = s.majorant() else { panic!("{kind}: expected a method-A grid") };
            let flights = match m.majorant() {
                Majorant::GridA(g) => g.grid(),
                Majorant::GridB(g) => g.grid(),
                Majorant::GridBDirect(g) => g.grid(),
                _ => unreachable!("only grids are in the list"),
            };
            assert_eq!(grid.grid().res(), flights.res(), "{kind}: one hot voxel must not be spread");
            assert!(mean_tau_max(grid.grid()) <= SHADOW_COST_LIMIT as f64 * mean_tau_max(flights));
        }
    }

    #[test]
    fn the_global_majorant_stays_global() {
        let m = medium_over(sparse_field(), MajorantKind::Global);
        assert_eq!(shadow_medium(&m).majorant().kind(), MajorantKind::Global);
    }

    #[test]
    fn residual_tracking_keeps_a_grid_with_minima_and_falls_back_without() {
        let residual = TrackingOptions { residual: true, ..TrackingOptions::default() };
        // A uniform grid keeps its minima: shadow rays use the flights' own cells.
        let m = medium_over(sparse_field(), MajorantKind::GridBDirect).with_tracking(residual);
        let s = shadow_medium(&m);
        assert!(s.tracking().residual && s.majorant().has_minorants());
        assert_eq!(s.majorant().label(), m.majorant().label());
        // The age-exact grid has none: plain ratio tracking through the structure the plain rule
        // picks (method A at the same cells here, one hot voxel must not be spread).
        let m = medium_over(sparse_field(), MajorantKind::GridAge).with_tracking(residual);
        let s = shadow_medium(&m);
        assert!(!s.tracking().residual);
        let plain = shadow_medium(&medium_over(sparse_field(), MajorantKind::GridAge));
        assert_eq!(s.majorant().label(), plain.majorant().label());
    }
}
