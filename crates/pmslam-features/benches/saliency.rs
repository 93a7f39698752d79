//! Saliency speed on the peers' timing image (`../shared/peers/vision/images/gravel.png`,
//! 512x512), default parameters (the photographs' tuning): the map alone and map + blobs,
//! sequential (`parallel: false`) and on one- and two-thread rayon pools. Falls back to a synthetic texture when the image is absent.
#![allow(clippy::unwrap_used, reason = "a benchmark")]

mod common;

use common::gravel;
use criterion::{Criterion, criterion_group, criterion_main};
use pmslam_features::saliency::{Saliency, SaliencyParams};

fn bench(c: &mut Criterion) {
    let img = gravel();
    let mut group = c.benchmark_group("saliency");
    group.sample_size(40);
    let mut seq =
        Saliency::new(SaliencyParams { parallel: false, ..SaliencyParams::default() }).unwrap();
    group.bench_function("map_sequential", |b| b.iter(|| seq.compute(&img)));
    group.bench_function("map_blobs_sequential", |b| b.iter(|| seq.detect(&img)));
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut par = Saliency::new(SaliencyParams::default()).unwrap();
        group.bench_function(format!("map_rayon_{threads}t"), |b| {
            pool.install(|| b.iter(|| par.compute(&img)));
        });
        group.bench_function(format!("map_blobs_rayon_{threads}t"), |b| {
            pool.install(|| b.iter(|| par.detect(&img)));
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
