//! Counters of tracking work, counted per call and merged per thread.

use std::ops::AddAssign;

/// What the trackers did. No global counters: callers pass one of these `&mut` and merge them
/// per thread, so experiments can report work per path without synchronization.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TrackStats {
    /// Flights sampled by delta tracking.
    pub flights: u64,
    /// Transmittance estimates by ratio tracking.
    pub transmittance_calls: u64,
    /// Density lookups τ(x).
    pub lookups: u64,
    /// Tentative collisions (every sampled majorant event).
    pub tentative_collisions: u64,
    /// Tentative collisions of delta-tracked flights that were fictitious: what a tighter
    /// majorant removes.
    pub null_collisions: u64,
    /// Tentative collisions of ratio tracking (shadow rays): every one is a point at which the
    /// estimate's weight is multiplied by 1 − σ/σ̄, none is "null" in delta tracking's sense, and
    /// a looser majorant adds them on purpose (it lowers the estimate's variance). Counted
    /// apart from [`null_collisions`](Self::null_collisions) so that nulls per real collision
    /// measure the flights' majorant alone.
    pub shadow_points: u64,
    /// Tentative collisions accepted as real.
    pub real_collisions: u64,
    /// Majorant segments (grid cells) stepped through, empty ones included.
    pub segments: u64,
    /// Times σ > σ̄ was seen: a bound that failed to bound. Must stay 0.
    pub majorant_violations: u64,
    /// Surfaces a path scattered at (a material other than an index-matched interface).
    pub surface_hits: u64,
    /// Index-matched interfaces a path or shadow ray passed through (each one ends the
    /// particles' correlation: the next flight starts uncorrelated).
    pub pass_throughs: u64,
}

impl AddAssign for TrackStats {
    fn add_assign(&mut self, o: Self) {
        self.flights += o.flights;
        self.transmittance_calls += o.transmittance_calls;
        self.lookups += o.lookups;
        self.tentative_collisions += o.tentative_collisions;
        self.null_collisions += o.null_collisions;
        self.shadow_points += o.shadow_points;
        self.real_collisions += o.real_collisions;
        self.segments += o.segments;
        self.majorant_violations += o.majorant_violations;
        self.surface_hits += o.surface_hits;
        self.pass_throughs += o.pass_throughs;
    }
}

impl TrackStats {
    /// Mean null collisions per delta-tracked flight.
    pub fn nulls_per_flight(&self) -> f64 {
        self.null_collisions as f64 / self.flights.max(1) as f64
    }

    /// One line for summaries: every counter, plus per-flight means.
    pub fn summary(&self) -> String {
        let per = |x: u64| x as f64 / (self.flights + self.transmittance_calls).max(1) as f64;
        format!(
            "flights={} transmittance_calls={} lookups={} ({:.3}/call) tentative={} null={} ({:.3}/call) \
             shadow_points={} real={} segments={} ({:.3}/call) majorant_violations={}",
            self.flights,
            self.transmittance_calls,
            self.lookups,
            per(self.lookups),
            self.tentative_collisions,
            self.null_collisions,
            per(self.null_collisions),
            self.shadow_points,
            self.real_collisions,
            self.segments,
            per(self.segments),
            self.majorant_violations
        )
    }
}
