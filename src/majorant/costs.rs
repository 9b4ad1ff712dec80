//! What tracking work costs on this machine, for the choices made from a cost model: how far
//! the adaptive partition refines a cell, and which structure `auto` builds. Only ratios
//! matter. The defaults were fitted by `kiri bench-flights --calibrate` (least squares of
//! each structure's time per flight on its counters, several structures and resolutions side
//! by side in one process) on the seed's medium, on the 2-core EPYC VM Kiri is developed on.

use super::MajorantKind;

/// Nanoseconds per unit of tracking work.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingCosts {
    /// A flight's fixed cost: box intersection, dispatch, the first random number.
    pub flight: f32,
    /// One segment (a DDA step) with a constant bound.
    pub crossing: f32,
    /// Starting the inner traversal of a refined adaptive cell.
    pub setup: f32,
    /// One tentative collision with a constant bound (random number, lookup, test).
    pub collision: f32,
    /// One segment of the adaptive partition, its share of starting refined cells' inner
    /// traversals included (no counter sees those starts, so they are fitted into this).
    pub adaptive_crossing: f32,
    /// One segment with an age-exact bound (its optical depth is a logarithm in f64).
    pub age_crossing: f32,
    /// One tentative collision with an age-exact bound (the inversion of the optical depth).
    pub age_collision: f32,
}

impl Default for TrackingCosts {
    /// `kiri bench-flights --calibrate --E 10 --K 10 --box-min=-6,-6,-6 --box-max 6,6,6`.
    fn default() -> Self {
        // Fitted: 50,000 flights × 3 interleaved slices per structure, residuals within 7 %
        // for the grids, 13–30 % for the adaptive partition (its inner starts vary by ray).
        // `setup` is not fitted (no counter sees it): two crossings, the DDA start it costs; it
        // only steers how far the partition refines.
        Self {
            flight: 160.8,
            crossing: 9.8,
            setup: 19.0,
            collision: 39.3,
            adaptive_crossing: 25.3,
            age_crossing: 23.0,
            age_collision: 168.4,
        }
    }
}

impl TrackingCosts {
    /// Predicted nanoseconds per flight from counters of `flights` flights that made
    /// `segments` segments and `collisions` tentative collisions through a structure of `kind`.
    pub fn per_flight(&self, flights: u64, segments: u64, collisions: u64, kind: MajorantKind) -> f64 {
        let (c_seg, c_col) = if kind.is_age_exact() {
            (self.age_crossing, self.age_collision)
        } else if matches!(kind, MajorantKind::AdaptiveA | MajorantKind::AdaptiveBDirect) {
            (self.adaptive_crossing, self.collision)
        } else {
            (self.crossing, self.collision)
        };
        let n = flights.max(1) as f64;
        f64::from(self.flight)
            + (f64::from(c_seg) * segments as f64 + f64::from(c_col) * collisions as f64) / n
    }
}
