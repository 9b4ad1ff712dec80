//! Many flights in flight per thread: delta tracking and ratio tracking as resumable states, so
//! that one thread can overlap the cache misses of independent flights (group prefetching).
//!
//! A flight's density lookups depend on one another — each tentative collision decides where
//! the next one is — so one flight never has more than one miss outstanding. A thread that
//! keeps K flights as explicit states advances each to its next density lookup, prefetches the
//! voxels that lookup will read ([`TauField::prefetch`]), and moves on to the next state; when
//! it comes back, the line may have arrived. The states here are [`delta_track`] and
//! [`ratio_track`] / [`residual_ratio_track`] cut at their lookups: the same arithmetic in the
//! same order, the same random numbers from each flight's own [`Sampler`], so the events and
//! estimates are the same bit for bit and the counters the same, whatever K and whatever order
//! the states advance in.
//!
//! [`delta_track`]: super::delta_track
//! [`ratio_track`]: super::ratio_track
//! [`residual_ratio_track`]: super::ratio::residual_ratio_track

use crate::density::TauField;
use crate::free_path::ExtinctionLaw;
use crate::geometry::Ray;
use crate::majorant::{MajorantSegment, MajorantStructure, SegmentBound};
use crate::sampler::Sampler;

use super::ratio::{RR_THRESHOLD, roulette, roulette_on_depth};
use super::traverse::{FlightSpan, Probe, TentativeCollision, sample_exp1, sample_in_segment, segment_depth};
use super::{FlightEvent, FlightStart, TrackStats};

/// One flight or shadow ray to track: `ray` (world space) up to `t_max`, starting as `start`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayJob {
    /// The ray.
    pub ray: Ray,
    /// The next surface along it (∞ for none).
    pub t_max: f32,
    /// How a flight starts there.
    pub start: FlightStart,
}

/// What a state did when asked to advance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step<T> {
    /// It stopped before a density lookup, whose voxels it prefetched: advance it again later.
    Lookup,
    /// It finished with this result.
    Done(T),
}

/// The tentative collisions of one flight, one at a time: the loops of
/// [`for_each_tentative_collision`](super::traverse::for_each_tentative_collision) turned
/// inside out. The variate for the next collision is drawn when the next one is asked for, as
/// the loops draw it after their callback returns.
struct Cursor<'a, L: ExtinctionLaw + 'a, M: MajorantStructure + 'a> {
    segments: M::Segments<'a, L>,
    s_offset: f32,
    /// The segment being crossed, if any.
    seg: Option<MajorantSegment>,
    /// Whether a collision was handed out since the last variate was drawn.
    resample: bool,
    /// Constant-rate loop: position and majorant optical depth left to the next collision.
    t: f32,
    depth: f32,
    /// Age-exact loop: age, the segment's last age, and the depth left (f64).
    s: f64,
    s_end: f64,
    depth64: f64,
}

impl<'a, L: ExtinctionLaw + 'a, M: MajorantStructure + 'a> Cursor<'a, L, M> {
    fn new(law: L, majorant: &'a M, span: &FlightSpan, sampler: &mut Sampler) -> Self {
        let segments = majorant.segments(&span.ray, span.t_min, span.t_max, law, span.s_offset);
        let (depth, depth64) =
            if M::AGE_EXACT { (0.0, sample_exp1(sampler) as f64) } else { (sample_exp1(sampler), 0.0) };
        Self {
            segments,
            s_offset: span.s_offset,
            seg: None,
            resample: false,
            t: 0.0,
            depth,
            s: 0.0,
            s_end: 0.0,
            depth64,
        }
    }

    /// The next tentative collision, or None at the end of the interval.
    #[inline(always)]
    fn next(&mut self, law: &L, sampler: &mut Sampler, stats: &mut TrackStats) -> Option<TentativeCollision> {
        if M::AGE_EXACT {
            return self.next_age_exact(law, sampler, stats);
        }
        if self.resample {
            self.depth = sample_exp1(sampler);
            self.resample = false;
        }
        loop {
            let seg = match self.seg {
                Some(seg) => seg,
                None => {
                    let seg = self.segments.next()?;
                    stats.segments += 1;
                    if seg.sigma_maj <= 0.0 {
                        continue;
                    }
                    self.t = seg.t_min;
                    self.seg = Some(seg);
                    seg
                }
            };
            let seg_depth = (seg.t_max - self.t) * seg.sigma_maj;
            if self.depth >= seg_depth {
                self.depth -= seg_depth;
                self.seg = None;
                continue;
            }
            self.t += self.depth / seg.sigma_maj;
            stats.tentative_collisions += 1;
            self.resample = true;
            return Some(TentativeCollision {
                t: self.t,
                s: self.s_offset + self.t,
                sigma_maj: seg.sigma_maj,
                tau_max: seg.tau_max,
                certain: false,
            });
        }
    }

    /// [`next`](Self::next) through age-exact segments (the traversal's second loop).
    #[inline(always)]
    fn next_age_exact(
        &mut self,
        law: &L,
        sampler: &mut Sampler,
        stats: &mut TrackStats,
    ) -> Option<TentativeCollision> {
        if self.resample {
            self.depth64 = sample_exp1(sampler) as f64;
            self.resample = false;
        }
        let offset = self.s_offset as f64;
        loop {
            let seg = match self.seg {
                Some(seg) => seg,
                None => {
                    let seg = self.segments.next()?;
                    stats.segments += 1;
                    if seg.sigma_maj <= 0.0 {
                        continue;
                    }
                    self.s = (offset + seg.t_min as f64).max(0.0);
                    self.s_end = (offset + seg.t_max as f64).max(self.s);
                    self.seg = Some(seg);
                    seg
                }
            };
            let seg_depth = segment_depth(law, &seg, self.s, self.s_end);
            if self.depth64 >= seg_depth {
                self.depth64 -= seg_depth;
                self.seg = None;
                continue;
            }
            self.s = sample_in_segment(law, &seg, self.s, self.depth64).min(self.s_end);
            let t = ((self.s - offset) as f32).clamp(seg.t_min, seg.t_max);
            stats.tentative_collisions += 1;
            self.resample = true;
            let s32 = self.s_offset + t;
            return Some(TentativeCollision {
                t,
                s: s32,
                sigma_maj: seg.sigma_maj_at(law, s32).max(f32::MIN_POSITIVE),
                tau_max: seg.tau_max,
                certain: seg.bound == SegmentBound::AgeLawExact,
            });
        }
    }
}

/// A free flight sampled by delta tracking ([`delta_track`](super::delta_track)), stopping
/// before each density lookup.
pub struct FlightState<'a, const TWO_STAGE: bool, L: ExtinctionLaw + 'a, F, M: MajorantStructure + 'a> {
    cursor: Cursor<'a, L, M>,
    probe: Probe<'a, L, F, M>,
    sampler: Sampler,
    /// The collision whose lookup was prefetched, and its acceptance threshold u·σ̄.
    pending: Option<(TentativeCollision, f32)>,
}

impl<'a, const TWO_STAGE: bool, L: ExtinctionLaw + 'a, F: TauField, M: MajorantStructure + 'a>
    FlightState<'a, TWO_STAGE, L, F, M>
{
    /// The flight `span` drawing from `sampler` (counted as a flight now).
    pub fn new(
        law: L,
        field: &'a F,
        majorant: &'a M,
        span: &FlightSpan,
        mut sampler: Sampler,
        stats: &mut TrackStats,
    ) -> Self {
        stats.flights += 1;
        let cursor = Cursor::new(law, majorant, span, &mut sampler);
        Self { cursor, probe: Probe { law, field, majorant, ray: span.ray }, sampler, pending: None }
    }

    /// Finishes the pending lookup, if any, and goes on to the next one or the end.
    #[inline(always)]
    pub fn advance(&mut self, stats: &mut TrackStats) -> Step<FlightEvent> {
        // Decide the collision whose voxels were prefetched.
        if let Some((c, threshold)) = self.pending.take() {
            if threshold < self.probe.sigma(&c, stats) {
                stats.real_collisions += 1;
                return Step::Done(FlightEvent::Collision { t: c.t, s: c.s });
            }
            stats.null_collisions += 1;
        }
        while let Some(c) = self.cursor.next(&self.probe.law, &mut self.sampler, stats) {
            if c.certain {
                stats.real_collisions += 1;
                return Step::Done(FlightEvent::Collision { t: c.t, s: c.s });
            }
            // Accept as real with probability σ/σ̄: real iff u·σ̄ < σ.
            let threshold = self.sampler.next_f32() * c.sigma_maj;
            if TWO_STAGE && threshold >= self.probe.age_bound(&c) {
                stats.null_collisions += 1;
                continue;
            }
            self.probe.prefetch(&c);
            self.pending = Some((c, threshold));
            return Step::Lookup;
        }
        Step::Done(FlightEvent::Escaped)
    }
}

/// Where a [`ShadowState`] stands in residual ratio tracking's segment loop.
#[derive(Clone, Copy, Debug)]
struct ResidualSegment {
    seg: MajorantSegment,
    /// The control σ_c on the segment.
    c: f32,
    /// The residual rate σ̄ − σ_c.
    rate: f32,
}

/// A transmittance estimate along a shadow ray, stopping before each density lookup: residual
/// ratio tracking ([`residual_ratio_track`](super::ratio::residual_ratio_track)) where asked
/// for and the structure is not age-exact (where the routine itself falls back), plain ratio
/// tracking ([`ratio_track`](super::ratio_track)) otherwise.
pub struct ShadowState<'a, L: ExtinctionLaw + 'a, F, M: MajorantStructure + 'a> {
    cursor: Cursor<'a, L, M>,
    probe: Probe<'a, L, F, M>,
    sampler: Sampler,
    residual: bool,
    weight: f32,
    /// Plain: the collision whose voxels were prefetched.
    pending: Option<TentativeCollision>,
    /// Residual: the segment being crossed, whether a lookup at the cursor's t is pending, the
    /// control's optical depth so far and the roulette's depth.
    segment: Option<ResidualSegment>,
    lookup_pending: bool,
    control: f32,
    roulette_depth: f32,
}

impl<'a, L: ExtinctionLaw + 'a, F: TauField, M: MajorantStructure + 'a> ShadowState<'a, L, F, M> {
    /// The estimate over `span` drawing from `sampler` (counted as a transmittance call now).
    pub fn new(
        law: L,
        field: &'a F,
        majorant: &'a M,
        span: &FlightSpan,
        residual: bool,
        mut sampler: Sampler,
        stats: &mut TrackStats,
    ) -> Self {
        stats.transmittance_calls += 1;
        // Both routines draw their first variate first; the residual loop keeps it in the
        // cursor's `depth` and steps through the cursor's segments itself.
        let residual = residual && !M::AGE_EXACT;
        let cursor = Cursor::new(law, majorant, span, &mut sampler);
        Self {
            cursor,
            probe: Probe { law, field, majorant, ray: span.ray },
            sampler,
            residual,
            weight: 1.0,
            pending: None,
            segment: None,
            lookup_pending: false,
            control: 0.0,
            roulette_depth: (1.0 / RR_THRESHOLD).ln(),
        }
    }

    /// Finishes the pending lookup, if any, and goes on to the next one or the end.
    #[inline(always)]
    pub fn advance(&mut self, stats: &mut TrackStats) -> Step<f32> {
        if self.residual { self.advance_residual(stats) } else { self.advance_ratio(stats) }
    }

    #[inline(always)]
    fn advance_ratio(&mut self, stats: &mut TrackStats) -> Step<f32> {
        if let Some(c) = self.pending.take() {
            self.weight *= 1.0 - self.probe.sigma(&c, stats) / c.sigma_maj;
            if roulette(&mut self.weight, 1.0, &mut self.sampler) {
                self.weight = 0.0;
            }
            // A zero weight stays zero: stop early.
            if self.weight == 0.0 {
                return Step::Done(self.weight);
            }
        }
        if let Some(c) = self.cursor.next(&self.probe.law, &mut self.sampler, stats) {
            stats.shadow_points += 1;
            if c.certain {
                // σ = σ̄ exactly: the factor 1 − σ/σ̄ is 0, no lookup needed.
                return Step::Done(0.0);
            }
            self.probe.prefetch(&c);
            self.pending = Some(c);
            return Step::Lookup;
        }
        Step::Done(self.weight)
    }

    #[inline(always)]
    fn advance_residual(&mut self, stats: &mut TrackStats) -> Step<f32> {
        let law = self.probe.law;
        let ray = self.probe.ray;
        let s_offset = self.cursor.s_offset;
        // Apply the factor of the lookup whose voxels were prefetched.
        if self.lookup_pending {
            self.lookup_pending = false;
            let ResidualSegment { seg, c, rate } = self.segment.expect("a lookup is inside a segment");
            let t = self.cursor.t;
            stats.lookups += 1;
            let sigma = law.sigma(self.probe.field.tau(ray.at(t)), s_offset + t);
            if sigma > seg.sigma_maj {
                stats.majorant_violations += 1;
            }
            self.weight *= 1.0 - (sigma - c) / rate;
            if self.weight == 0.0 {
                return Step::Done(0.0);
            }
            self.roulette_depth = (self.weight.abs() / RR_THRESHOLD).ln();
            if roulette_on_depth(&mut self.weight, &mut self.roulette_depth, self.control, &mut self.sampler)
            {
                return Step::Done(0.0);
            }
            self.cursor.depth = sample_exp1(&mut self.sampler);
        }
        loop {
            let ResidualSegment { seg, rate, .. } = match self.segment {
                Some(s) => s,
                None => {
                    let Some(seg) = self.cursor.segments.next() else {
                        return Step::Done(self.weight * (-self.control).exp());
                    };
                    stats.segments += 1;
                    if seg.sigma_maj <= 0.0 {
                        continue;
                    }
                    let c = if seg.tau_min > 0.0 {
                        let (s_near, s_far) =
                            ((s_offset + seg.t_min).max(0.0), (s_offset + seg.t_max).max(0.0));
                        law.lower(seg.tau_min, s_near, s_far)
                    } else {
                        0.0
                    };
                    // Roulette on the estimate up to this segment's end.
                    self.control += c * (seg.t_max - seg.t_min);
                    if roulette_on_depth(
                        &mut self.weight,
                        &mut self.roulette_depth,
                        self.control,
                        &mut self.sampler,
                    ) {
                        return Step::Done(0.0);
                    }
                    let rate = seg.sigma_maj - c;
                    if rate <= 0.0 {
                        continue;
                    }
                    self.cursor.t = seg.t_min;
                    let s = ResidualSegment { seg, c, rate };
                    self.segment = Some(s);
                    s
                }
            };
            let seg_depth = (seg.t_max - self.cursor.t) * rate;
            if self.cursor.depth >= seg_depth {
                self.cursor.depth -= seg_depth;
                self.segment = None;
                continue;
            }
            self.cursor.t += self.cursor.depth / rate;
            stats.tentative_collisions += 1;
            stats.shadow_points += 1;
            self.probe.field.prefetch(ray.at(self.cursor.t));
            self.lookup_pending = true;
            return Step::Lookup;
        }
    }
}

/// Keeps up to `in_flight` states of `start`'s making in flight, round robin, until `jobs` is
/// exhausted and every state has finished; `done` gets each job's key and result. A state that
/// waits on a lookup is left for the next round; one that finishes is replaced at once.
#[inline(always)]
pub fn round_robin<J, S, T>(
    jobs: impl Iterator<Item = J>,
    in_flight: usize,
    stats: &mut TrackStats,
    mut start: impl FnMut(J, &mut TrackStats) -> (usize, S),
    mut advance: impl FnMut(&mut S, &mut TrackStats) -> Step<T>,
    mut done: impl FnMut(usize, T),
) {
    let mut jobs = jobs.fuse();
    let mut slots: Vec<Option<(usize, S)>> = (0..in_flight.max(1)).map(|_| None).collect();
    loop {
        let mut busy = false;
        for slot in slots.iter_mut() {
            loop {
                if slot.is_none() {
                    match jobs.next() {
                        Some(job) => *slot = Some(start(job, stats)),
                        None => break,
                    }
                }
                let (key, state) = slot.as_mut().expect("filled above");
                match advance(state, stats) {
                    Step::Lookup => {
                        busy = true;
                        break;
                    }
                    Step::Done(result) => {
                        done(*key, result);
                        *slot = None;
                    }
                }
            }
        }
        if !busy {
            return;
        }
    }
}

/// Delta-tracks `flights` (each a key into `out` and its span) `in_flight` at a time, flight
/// `i` drawing from `sampler(i)`; `out[i]` gets its event.
#[allow(clippy::too_many_arguments)]
pub fn track_flights<const TWO_STAGE: bool, L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
    law: L,
    field: &F,
    majorant: &M,
    flights: impl Iterator<Item = (usize, FlightSpan)>,
    in_flight: usize,
    sampler: &impl Fn(usize) -> Sampler,
    stats: &mut TrackStats,
    out: &mut [FlightEvent],
) {
    round_robin(
        flights,
        in_flight,
        stats,
        |(i, span), stats| {
            (i, FlightState::<TWO_STAGE, _, _, _>::new(law, field, majorant, &span, sampler(i), stats))
        },
        |state, stats| state.advance(stats),
        |i, event| out[i] = event,
    );
}

/// Estimates the transmittance along `rays` (each a key into `out` and its span) `in_flight`
/// at a time, ray `i` drawing from `sampler(i)`; `out[i]` gets its estimate.
#[allow(clippy::too_many_arguments)]
pub fn track_shadow_rays<L: ExtinctionLaw, F: TauField, M: MajorantStructure>(
    law: L,
    field: &F,
    majorant: &M,
    residual: bool,
    rays: impl Iterator<Item = (usize, FlightSpan)>,
    in_flight: usize,
    sampler: &impl Fn(usize) -> Sampler,
    stats: &mut TrackStats,
    out: &mut [f32],
) {
    round_robin(
        rays,
        in_flight,
        stats,
        |(i, span), stats| (i, ShadowState::new(law, field, majorant, &span, residual, sampler(i), stats)),
        |state, stats| state.advance(stats),
        |i, weight| out[i] = weight,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::{Lookup, OctaveMedium, OctaveNoise};
    use crate::free_path::{FirstFlight, FreePathModel};
    use crate::geometry::{Aabb, Vec3};
    use crate::majorant::{MajorantKind, MajorantSpec};
    use crate::tracking::pilot::flight_workload;
    use crate::tracking::{Medium, TrackingOptions};

    fn jobs(bounds: Aabb, n: usize) -> Vec<RayJob> {
        flight_workload(bounds, n, 11)
            .into_iter()
            .map(|f| RayJob { ray: f.ray, t_max: f32::INFINITY, start: f.start })
            .collect()
    }

    fn media() -> Vec<Medium> {
        let bounds = Aabb::new(Vec3::splat(-2.0), Vec3::splat(2.0));
        let mut v = Vec::new();
        for (e, model, first) in [
            (2.0, FreePathModel::Gamma2, FirstFlight::Reciprocal),
            (10.0, FreePathModel::Gamma2, FirstFlight::Entry),
            (4.0, FreePathModel::Exponential, FirstFlight::Reciprocal),
        ] {
            let field = OctaveMedium { k: 10.0, e, res: [24; 3], noise: OctaveNoise::default() }
                .build(bounds, Lookup::Trilinear)
                .unwrap();
            for kind in [
                MajorantKind::Global,
                MajorantKind::GridA,
                MajorantKind::GridBDirect,
                MajorantKind::GridAge,
                MajorantKind::AdaptiveBDirect,
                MajorantKind::Auto,
            ] {
                let m = Medium::new(field.clone(), model, first, MajorantSpec::new(kind).with_res([8; 3]))
                    .unwrap();
                let flipped =
                    TrackingOptions { two_stage: !m.tracking().two_stage, residual: !m.tracking().residual };
                v.push(m.clone().with_tracking(flipped));
                v.push(m);
            }
        }
        v
    }

    /// The interleaved flights are `Medium::sample_flight`'s, bit for bit, with the same
    /// counters, at every number of flights in flight.
    #[test]
    fn interleaved_flights_are_the_routines_bit_for_bit() {
        for m in media() {
            let work = jobs(m.field().bounds(), 600);
            let mut want_stats = TrackStats::default();
            let want: Vec<FlightEvent> = work
                .iter()
                .enumerate()
                .map(|(i, j)| {
                    let mut s = Sampler::new(5, i as u64, 0);
                    m.sample_flight(&j.ray, j.t_max, j.start, &mut s, &mut want_stats)
                })
                .collect();
            assert!(want.iter().any(|e| matches!(e, FlightEvent::Collision { .. })));
            for k in [1, 3, 8] {
                let mut stats = TrackStats::default();
                let mut got = vec![FlightEvent::Escaped; work.len()];
                m.sample_flights_interleaved(
                    &work,
                    k,
                    |i| Sampler::new(5, i as u64, 0),
                    &mut stats,
                    &mut got,
                );
                let bits = |e: &FlightEvent| match *e {
                    FlightEvent::Collision { t, s } => Some((t.to_bits(), s.to_bits())),
                    FlightEvent::Escaped => None,
                };
                let label = format!("{} {:?} K = {k}", m.majorant().label(), m.tracking());
                for (i, (a, b)) in want.iter().zip(&got).enumerate() {
                    assert_eq!(bits(a), bits(b), "flight {i}, {label}");
                }
                assert_eq!(stats, want_stats, "{label}");
            }
        }
    }

    /// The interleaved shadow rays are `Medium::transmittance`'s, bit for bit.
    #[test]
    fn interleaved_transmittances_are_the_routines_bit_for_bit() {
        for m in media() {
            let work = jobs(m.field().bounds(), 400);
            let mut want_stats = TrackStats::default();
            let want: Vec<f32> = work
                .iter()
                .enumerate()
                .map(|(i, j)| {
                    let mut s = Sampler::new(9, i as u64, 0);
                    m.transmittance(&j.ray, j.t_max, j.start, &mut s, &mut want_stats)
                })
                .collect();
            assert!(want.iter().any(|&w| w > 0.0 && w < 1.0));
            for k in [1, 3, 8] {
                let mut stats = TrackStats::default();
                let mut got = vec![f32::NAN; work.len()];
                m.transmittances_interleaved(
                    &work,
                    k,
                    |i| Sampler::new(9, i as u64, 0),
                    &mut stats,
                    &mut got,
                );
                let label = format!("{} {:?} K = {k}", m.majorant().label(), m.tracking());
                for (i, (a, b)) in want.iter().zip(&got).enumerate() {
                    assert_eq!(a.to_bits(), b.to_bits(), "shadow ray {i}, {label}");
                }
                assert_eq!(stats, want_stats, "{label}");
            }
        }
    }
}
