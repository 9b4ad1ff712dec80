//! `kiri bench-flights`: free-flight throughput of every majorant structure on one medium,
//! measured side by side in one process, in interleaved slices whose order rotates (the
//! experiments' measurement), so machine drift cancels in the ratios.

use anyhow::{Result, bail};
use clap::Args;

use crate::experiment::measure::{
    RatioSpread, cpu_timed_slice, median, rotated, thread_cpu_seconds, timed_slice,
};
use crate::majorant::{MajorantKind, MajorantSpec, TrackingCosts};
use crate::sampler::Sampler;
use crate::tracking::pilot::flight_workload;
use crate::tracking::{FlightEvent, Medium, RayJob, TrackStats, TrackingOptions, shadow_medium};

use super::args::MediumArgs;

/// Arguments of `kiri bench-flights`.
#[derive(Debug, Args)]
pub struct BenchFlightsArgs {
    /// The medium (its --majorant is ignored: every structure is measured).
    #[command(flatten)]
    pub medium: MediumArgs,
    /// Flights per slice.
    #[arg(long, default_value_t = 200_000)]
    pub flights: usize,
    /// Interleaved slices per structure.
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Instead of every structure at --majorant-res, measure method A and the age-exact grid
    /// over a range of resolutions and fit the per-flight, per-segment and per-collision costs
    /// (ns) by least squares: the constants of `TrackingCosts`.
    #[arg(long)]
    pub calibrate: bool,
    /// Instead of every structure, time `global` and the medium's own structure (--majorant,
    /// `auto` unless set) with free flights and, apart, shadow rays kept K at a time in flight
    /// on the one thread, each density lookup prefetched before the thread moves to the next
    /// ray, for each K of this list (e.g. 1,2,4,8,16), against today's one-at-a-time loop in
    /// the same process. Each structure is tracked as the renderer tracks it (its default
    /// --two-stage and --residual unless set; shadow rays through the structure the renderer
    /// picks for them). Slices last at least 0.25 s of the thread's CPU time (where Linux
    /// reports it; wall time elsewhere), so other processes sharing the core do not count.
    #[arg(long, value_delimiter = ',', conflicts_with = "calibrate")]
    pub in_flight: Vec<usize>,
}

/// The structures `--calibrate` measures: one family with constant bounds, one age-exact.
fn calibration_specs() -> Vec<MajorantSpec> {
    let mut v = vec![MajorantSpec::new(MajorantKind::Global)];
    for r in [4, 8, 16, 32, 64] {
        v.push(MajorantSpec::new(MajorantKind::GridA).with_res([r; 3]));
    }
    for r in [4, 8, 16] {
        v.push(MajorantSpec::new(MajorantKind::AdaptiveA).with_res([r; 3]));
    }
    v.push(MajorantSpec::new(MajorantKind::GlobalAge));
    for r in [4, 8, 16, 32] {
        v.push(MajorantSpec::new(MajorantKind::GridAge).with_res([r; 3]));
    }
    v
}

/// Least squares of `y ≈ X·c` for a few unknowns (normal equations, Gaussian elimination;
/// written with indices, as the algebra is).
#[allow(clippy::needless_range_loop)]
fn least_squares<const N: usize>(rows: &[([f64; N], f64)]) -> Option<[f64; N]> {
    let mut a = [[0.0f64; N]; N];
    let mut b = [0.0f64; N];
    for (x, y) in rows {
        for i in 0..N {
            b[i] += x[i] * y;
            for j in 0..N {
                a[i][j] += x[i] * x[j];
            }
        }
    }
    for col in 0..N {
        let pivot = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in 0..N {
            if row != col {
                let f = a[row][col] / a[col][col];
                for k in 0..N {
                    a[row][k] -= f * a[col][k];
                }
                b[row] -= f * b[col];
            }
        }
    }
    Some(std::array::from_fn(|i| b[i] / a[i][i]))
}

/// Runs the subcommand (single-threaded, so each slice measures one core's throughput).
pub fn run(args: BenchFlightsArgs) -> Result<()> {
    if args.flights == 0 || args.repeats == 0 {
        bail!("--flights and --repeats must be positive");
    }
    if !args.in_flight.is_empty() {
        return run_in_flight(&args);
    }
    let base = args.medium.build()?;
    let specs: Vec<MajorantSpec> = if args.calibrate {
        calibration_specs()
    } else {
        MajorantKind::ALL
            .into_iter()
            .map(|kind| MajorantSpec { kind, res: args.medium.majorant_res })
            .collect()
    };
    // Each structure tracked as it is by default (or as --residual says): the memory column then
    // counts per-cell minima only where shadow rays would use them.
    let tracking = |spec: MajorantSpec| TrackingOptions {
        residual: args.medium.residual.unwrap_or(TrackingOptions::default_for(spec.kind).residual),
        ..base.tracking()
    };
    let media: Vec<Medium> = specs
        .iter()
        .map(|&spec| base.with_majorant(spec).map(|m| m.with_tracking(tracking(spec))))
        .collect::<Result<_, _>>()?;
    let work = flight_workload(base.field().bounds(), args.flights, 42);
    let mut rates = vec![Vec::new(); media.len()];
    let mut stats = vec![TrackStats::default(); media.len()];
    for rep in 0..args.repeats {
        for k in rotated(media.len(), rep) {
            let m = &media[k];
            let st = &mut stats[k];
            let seconds = timed_slice(1, 0.0, || {
                for (i, f) in work.iter().enumerate() {
                    let mut s = Sampler::new(rep as u64, i as u64, 0);
                    std::hint::black_box(m.sample_flight(&f.ray, f32::INFINITY, f.start, &mut s, st));
                }
            });
            rates[k].push(work.len() as f64 / seconds);
        }
    }
    println!(
        "medium: {}; model {}, first flight {}, majorant res {:?}{}; {} flights x {} interleaved slices, one thread",
        args.medium.describe(),
        base.model(),
        base.first_flight(),
        args.medium.majorant_res,
        if base.tracking().two_stage { ", two-stage" } else { "" },
        args.flights,
        args.repeats
    );
    println!(
        "{:<14} {:>12} {:>22} {:>11} {:>13} {:>13} {:>12} {:>10} {:>8}",
        "structure",
        "flights/s",
        "speed-up vs global",
        "nulls/fl",
        "lookups/fl",
        "segments/fl",
        "violations",
        "bytes",
        "% grid"
    );
    for (k, m) in media.iter().enumerate() {
        let ratios: Vec<f64> = (0..args.repeats).map(|r| rates[k][r] / rates[0][r]).collect();
        let spread = RatioSpread::of(&ratios);
        let st = &stats[k];
        let per = |x: u64| x as f64 / st.flights as f64;
        println!(
            "{:<14} {:>12.0} {:>10.2}x [{:.2}-{:.2}] {:>11.3} {:>13.3} {:>13.3} {:>12} {:>10} {:>7.2}%",
            format!("{}@{}", m.majorant().kind(), specs[k].res[0]),
            median(&rates[k]),
            spread.median,
            spread.min,
            spread.max,
            per(st.null_collisions),
            per(st.lookups),
            per(st.segments),
            st.majorant_violations,
            m.majorant().bytes(),
            100.0 * m.majorant().bytes() as f64 / m.field().bytes().max(1) as f64
        );
    }
    if args.calibrate {
        print_calibration(&specs, &rates, &stats);
    }
    Ok(())
}

/// Fits and prints the costs from the measured rates and counters.
fn print_calibration(specs: &[MajorantSpec], rates: &[Vec<f64>], stats: &[TrackStats]) {
    let ns = |k: usize| 1e9 / median(&rates[k]);
    let per = |k: usize, x: u64| x as f64 / stats[k].flights.max(1) as f64;
    let constant: Vec<([f64; 3], f64)> = (0..specs.len())
        .filter(|&k| matches!(specs[k].kind, MajorantKind::Global | MajorantKind::GridA))
        .map(|k| ([1.0, per(k, stats[k].segments), per(k, stats[k].tentative_collisions)], ns(k)))
        .collect();
    let Some([flight, crossing, collision]) = least_squares(&constant) else {
        println!("calibration: the constant-bound measurements do not determine the costs");
        return;
    };
    let age: Vec<([f64; 2], f64)> = (0..specs.len())
        .filter(|&k| specs[k].kind.is_age_exact())
        .map(|k| ([per(k, stats[k].segments), per(k, stats[k].tentative_collisions)], ns(k) - flight))
        .collect();
    let [age_crossing, age_collision] = least_squares(&age).unwrap_or([f64::NAN; 2]);
    // The adaptive partition's segments, given the flight and collision costs.
    let adaptive: Vec<([f64; 1], f64)> = (0..specs.len())
        .filter(|&k| specs[k].kind == MajorantKind::AdaptiveA)
        .map(|k| {
            ([per(k, stats[k].segments)], ns(k) - flight - collision * per(k, stats[k].tentative_collisions))
        })
        .collect();
    let [adaptive_crossing] = least_squares(&adaptive).unwrap_or([f64::NAN]);
    println!(
        "calibration (ns): flight {flight:.1}, crossing {crossing:.1}, collision {collision:.1}, \
         adaptive_crossing {adaptive_crossing:.1}, age_crossing {age_crossing:.1}, age_collision {age_collision:.1}"
    );
    for (k, spec) in specs.iter().enumerate() {
        let costs = TrackingCosts {
            flight: flight as f32,
            crossing: crossing as f32,
            collision: collision as f32,
            adaptive_crossing: adaptive_crossing as f32,
            age_crossing: age_crossing as f32,
            age_collision: age_collision as f32,
            ..TrackingCosts::default()
        };
        let st = &stats[k];
        let predicted = costs.per_flight(st.flights, st.segments, st.tentative_collisions, spec.kind);
        println!("  {}@{}: measured {:.1} ns/flight, fitted {predicted:.1}", spec.kind, spec.res[0], ns(k));
    }
}

/// How a slice of `--in-flight` tracks its rays: today's loop, one ray after the other, or K
/// resumable states per thread.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Loop,
    InFlight(usize),
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Mode::Loop => write!(f, "loop"),
            Mode::InFlight(k) => write!(f, "K={k}"),
        }
    }
}

/// Today's loop over free flights (not inlined, so profilers see it apart).
#[inline(never)]
fn flights_loop(m: &Medium, jobs: &[RayJob], rep: u64, stats: &mut TrackStats, out: &mut [FlightEvent]) {
    for (i, j) in jobs.iter().enumerate() {
        let mut s = Sampler::new(rep, i as u64, 0);
        out[i] = m.sample_flight(&j.ray, j.t_max, j.start, &mut s, stats);
    }
}

/// The same flights, `k` in flight at a time.
#[inline(never)]
fn flights_in_flight(
    m: &Medium,
    jobs: &[RayJob],
    k: usize,
    rep: u64,
    stats: &mut TrackStats,
    out: &mut [FlightEvent],
) {
    m.sample_flights_interleaved(jobs, k, |i| Sampler::new(rep, i as u64, 0), stats, out);
}

/// Today's loop over shadow rays.
#[inline(never)]
fn shadow_loop(m: &Medium, jobs: &[RayJob], rep: u64, stats: &mut TrackStats, out: &mut [f32]) {
    for (i, j) in jobs.iter().enumerate() {
        let mut s = Sampler::new(rep, i as u64, 1);
        out[i] = m.transmittance(&j.ray, j.t_max, j.start, &mut s, stats);
    }
}

/// The same shadow rays, `k` in flight at a time.
#[inline(never)]
fn shadow_in_flight(
    m: &Medium,
    jobs: &[RayJob],
    k: usize,
    rep: u64,
    stats: &mut TrackStats,
    out: &mut [f32],
) {
    m.transmittances_interleaved(jobs, k, |i| Sampler::new(rep, i as u64, 1), stats, out);
}

/// The least CPU time of one `--in-flight` slice: the passes over the workload are repeated
/// until it is reached.
const MIN_SLICE_SECONDS: f64 = 0.25;

/// `--in-flight`: flights/s and shadow rays/s per K against today's loop, side by side.
fn run_in_flight(args: &BenchFlightsArgs) -> Result<()> {
    if args.in_flight.contains(&0) {
        bail!("--in-flight takes counts of at least 1");
    }
    let base = args.medium.build()?;
    let mut media = Vec::new();
    if base.majorant().kind() != MajorantKind::Global {
        let d = TrackingOptions::default_for(MajorantKind::Global);
        let tracking = TrackingOptions {
            two_stage: args.medium.two_stage.unwrap_or(d.two_stage),
            residual: args.medium.residual.unwrap_or(d.residual),
        };
        media.push(base.with_majorant(MajorantSpec::new(MajorantKind::Global))?.with_tracking(tracking));
    }
    media.push(base);
    let shadows: Vec<Medium> = media.iter().map(shadow_medium).collect();
    let jobs: Vec<RayJob> = flight_workload(media[0].field().bounds(), args.flights, 42)
        .into_iter()
        .map(|f| RayJob { ray: f.ray, t_max: f32::INFINITY, start: f.start })
        .collect();
    let modes: Vec<Mode> =
        std::iter::once(Mode::Loop).chain(args.in_flight.iter().map(|&k| Mode::InFlight(k))).collect();
    let n = media.len() * modes.len();
    let (mut flight_rates, mut shadow_rates) = (vec![Vec::new(); n], vec![Vec::new(); n]);
    let (mut flight_stats, mut shadow_stats) =
        (vec![TrackStats::default(); n], vec![TrackStats::default(); n]);
    let mut events = vec![FlightEvent::Escaped; jobs.len()];
    let mut weights = vec![0.0f32; jobs.len()];
    for rep in 0..args.repeats {
        for (s, (m, sm)) in media.iter().zip(&shadows).enumerate() {
            for j in rotated(modes.len(), rep) {
                let k = s * modes.len() + j;
                // The first pass of a slice is counted; the passes that fill it repeat it.
                let (mut st, mut first) = (TrackStats::default(), true);
                let (seconds, passes) = cpu_timed_slice(MIN_SLICE_SECONDS, || {
                    match modes[j] {
                        Mode::Loop => flights_loop(m, &jobs, rep as u64, &mut st, &mut events),
                        Mode::InFlight(kf) => {
                            flights_in_flight(m, &jobs, kf, rep as u64, &mut st, &mut events)
                        }
                    }
                    if std::mem::take(&mut first) {
                        flight_stats[k] += st;
                    }
                    std::hint::black_box(&events);
                });
                flight_rates[k].push(passes as f64 * jobs.len() as f64 / seconds);
            }
            for j in rotated(modes.len(), rep) {
                let k = s * modes.len() + j;
                let (mut st, mut first) = (TrackStats::default(), true);
                let (seconds, passes) = cpu_timed_slice(MIN_SLICE_SECONDS, || {
                    match modes[j] {
                        Mode::Loop => shadow_loop(sm, &jobs, rep as u64, &mut st, &mut weights),
                        Mode::InFlight(kf) => {
                            shadow_in_flight(sm, &jobs, kf, rep as u64, &mut st, &mut weights)
                        }
                    }
                    if std::mem::take(&mut first) {
                        shadow_stats[k] += st;
                    }
                    std::hint::black_box(&weights);
                });
                shadow_rates[k].push(passes as f64 * jobs.len() as f64 / seconds);
            }
        }
    }
    println!(
        "medium: {}; model {}, first flight {}; {} flights and {} shadow rays x {} interleaved slices, one thread, {} time",
        args.medium.describe(),
        media[0].model(),
        media[0].first_flight(),
        jobs.len(),
        jobs.len(),
        args.repeats,
        if thread_cpu_seconds().is_some() { "the thread's CPU" } else { "wall" }
    );
    println!(
        "{:<42} {:>6} {:>11} {:>20} {:>10} {:>11} {:>20} {:>10}",
        "structure (flights | shadow)",
        "mode",
        "flights/s",
        "vs loop",
        "lookups/fl",
        "shadow/s",
        "vs loop",
        "lookups/sh"
    );
    let mut same_work = true;
    for (s, (m, sm)) in media.iter().zip(&shadows).enumerate() {
        let label = format!(
            "{}{} | {}{}",
            m.majorant().label(),
            if m.tracking().two_stage { " 2st" } else { "" },
            sm.majorant().label(),
            if sm.tracking().residual { " res" } else { "" }
        );
        for (j, mode) in modes.iter().enumerate() {
            let (k, k0) = (s * modes.len() + j, s * modes.len());
            same_work &= flight_stats[k] == flight_stats[k0] && shadow_stats[k] == shadow_stats[k0];
            let spread = |rates: &[Vec<f64>]| {
                let r: Vec<f64> = (0..args.repeats).map(|r| rates[k][r] / rates[k0][r]).collect();
                let sp = RatioSpread::of(&r);
                format!("{:.3}x [{:.2}-{:.2}]", sp.median, sp.min, sp.max)
            };
            let per = |st: &TrackStats, calls: u64| st.lookups as f64 / calls.max(1) as f64;
            println!(
                "{:<42} {:>6} {:>11.0} {:>20} {:>10.3} {:>11.0} {:>20} {:>10.3}",
                if j == 0 { label.as_str() } else { "" },
                mode.to_string(),
                median(&flight_rates[k]),
                spread(&flight_rates),
                per(&flight_stats[k], flight_stats[k].flights),
                median(&shadow_rates[k]),
                spread(&shadow_rates),
                per(&shadow_stats[k], shadow_stats[k].transmittance_calls)
            );
        }
    }
    println!("same work counted in every mode: {}", if same_work { "yes" } else { "NO" });
    Ok(())
}
