//! Saliency speed on the peers' timing image (`../shared/peers/vision/images/gravel.png`,
//! 512x512), default parameters (the photographs' tuning): the map alone and map + blobs,
//! sequential (`parallel: false`) and on one- and two-thread rayon pools. Falls back to a synthetic texture when the image is absent.
#![allow(clippy::unwrap_used, reason = "a benchmark")]

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use image::GrayImage;
use pmslam_features::saliency::{Saliency, SaliencyParams};

fn gravel() -> GrayImage {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/peers/vision/images/gravel.png");
    match pmslam_features::gray::load_gray(&path) {
        Ok(img) => img,
        Err(e) => {
            eprintln!("{e}; using a synthetic 512x512 texture");
            GrayImage::from_fn(512, 512, |x, y| {
                let (x, y) = (x as f32, y as f32);
                image::Luma([(128.0
                    + 60.0 * (x * 0.31).sin() * (y * 0.23).cos()
                    + 40.0 * (x * 0.07 + y * 0.11).sin()) as u8])
            })
        }
    }
}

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
