//! Closest-hit throughput of the surface BVH (`kiri::shape::Shapes::intersect`) on incoherent
//! rays — origins uniform in the bounds, uniform directions — over a subdivided, displaced
//! icosphere, and the BVH build. The mesh has 20·4^L triangles, L from `KIRI_BENCH_LEVELS`
//! (default 6, 82 k triangles, so the bench stays quick; `kiri bench-rays` runs 1.3 M).
//!
//! `cargo bench --bench rays`

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kiri::cli::bench_rays::{displaced_icosphere, incoherent_rays};
use kiri::shape::{PlacedShape, Shape, Shapes, Transform};

const RAYS: usize = 100_000;

fn rays(c: &mut Criterion) {
    let levels = std::env::var("KIRI_BENCH_LEVELS").ok().and_then(|s| s.parse().ok()).unwrap_or(6);
    let mesh = Arc::new(displaced_icosphere(levels, 7));
    let triangles = mesh.triangles.len();
    let build = || Shapes::build(vec![PlacedShape::new(Shape::Mesh(mesh.clone()), Transform::IDENTITY)]);
    let shapes = build();
    let b = shapes.bounds().unwrap();
    let rays = incoherent_rays(b.min, b.max, RAYS, 1);

    let mut g = c.benchmark_group(format!("rays/{triangles}_triangles"));
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.throughput(Throughput::Elements(RAYS as u64));
    g.bench_function("closest_hit", |bench| {
        bench.iter(|| {
            let mut hits = 0u32;
            for r in &rays {
                hits += shapes.intersect(black_box(r), 0.0, f32::INFINITY).is_some() as u32;
            }
            hits
        })
    });
    g.throughput(Throughput::Elements(triangles as u64));
    g.bench_function("build", |bench| bench.iter(|| black_box(build()).len()));
    g.finish();
}

criterion_group!(benches, rays);
criterion_main!(benches);
