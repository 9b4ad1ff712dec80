//! `kiri bench-flights`: free-flight throughput of every majorant structure on one medium,
//! measured side by side in one process, in interleaved slices whose order rotates (the
//! experiments' measurement), so machine drift cancels in the ratios.

use anyhow::{Result, bail};
use clap::Args;

use crate::experiment::measure::{RatioSpread, median, rotated, timed_slice};
use crate::experiment::workload::flight_workload;
use crate::majorant::{MajorantKind, MajorantSpec};
use crate::sampler::Sampler;
use crate::tracking::{Medium, TrackStats};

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
}

/// Runs the subcommand (single-threaded, so each slice measures one core's throughput).
pub fn run(args: BenchFlightsArgs) -> Result<()> {
    if args.flights == 0 || args.repeats == 0 {
        bail!("--flights and --repeats must be positive");
    }
    let base = args.medium.build()?;
    let media: Vec<Medium> = MajorantKind::ALL
        .into_iter()
        .map(|kind| base.with_majorant(MajorantSpec { kind, res: args.medium.majorant_res }))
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
            m.majorant().kind().to_string(),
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
    Ok(())
}
