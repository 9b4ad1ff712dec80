//! Cost of adding one sample to the film: the exact fixed-point sums (`PixelStats::add`:
//! classification, two f64 → i128 conversions and six checked 128-bit additions per sample)
//! against the plain f64 sums the film used before (`sum += v; sum_sq += v²`), over the same
//! samples, in one process. Compare the ns per sample with a path's cost (the render
//! summary's paths/s).
//!
//! `cargo bench --bench film`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kiri::color::Rgb;
use kiri::film::PixelStats;
use kiri::sampler::Sampler;

const PIXELS: usize = 4096;
const SAMPLES: usize = 16 * PIXELS;

/// The film's accumulation before exact sums, as the baseline.
#[derive(Clone, Copy, Default)]
struct FloatStats {
    sum: [f64; 3],
    sum_sq: [f64; 3],
    n: u64,
}

impl FloatStats {
    #[inline]
    fn add(&mut self, c: Rgb) {
        for k in 0..3 {
            let v = c[k] as f64;
            self.sum[k] += v;
            self.sum_sq[k] += v * v;
        }
        self.n += 1;
    }
}

fn accumulate(c: &mut Criterion) {
    // Radiance-like samples: mostly O(1), a heavy tail, some zeros.
    let mut s = Sampler::new(9, 0, 0);
    let samples: Vec<Rgb> = (0..SAMPLES)
        .map(|_| {
            let u = s.next_f32();
            let v = if u < 0.1 { 0.0 } else { 0.05 / (1.0 - u).max(1e-4) };
            Rgb::new(v, 0.8 * v, 0.6 * v)
        })
        .collect();
    let mut group = c.benchmark_group("film_add");
    group.throughput(Throughput::Elements(SAMPLES as u64));
    group.measurement_time(Duration::from_secs(3));
    group.bench_function("f64_sums_before", |b| {
        let mut px = vec![FloatStats::default(); PIXELS];
        b.iter(|| {
            for (i, &c) in samples.iter().enumerate() {
                px[i % PIXELS].add(black_box(c));
            }
            black_box(&px);
        })
    });
    group.bench_function("fixed_point_i128_now", |b| {
        let mut px = vec![PixelStats::default(); PIXELS];
        b.iter(|| {
            for (i, &c) in samples.iter().enumerate() {
                black_box(px[i % PIXELS].add(black_box(c)));
            }
            black_box(&px);
        })
    });
    group.finish();
}

criterion_group!(benches, accumulate);
criterion_main!(benches);
