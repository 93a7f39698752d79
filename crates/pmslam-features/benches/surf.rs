//! SURF speed on the peers' timing image (`../shared/peers/vision/images/gravel.png`,
//! 512x512): detection, description, detect+describe, and matching, each on a one-thread and
//! a two-thread rayon pool. Falls back to a synthetic texture when the image is absent.
// Test and bench code: a panic (unwrap) is how a failure is reported.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use image::GrayImage;
use pmslam_features::surf::{IntegralImage, Matcher, MatcherParams, Surf, SurfParams};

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

/// The configuration the issue times: at most 1000 points.
fn params() -> SurfParams {
    let mut p = SurfParams::default();
    p.hessian.max_points = Some(1000);
    p
}

fn bench(c: &mut Criterion) {
    let img = gravel();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut surf = Surf::new(params()).unwrap();
        let mut group = c.benchmark_group(format!("surf_{threads}t"));
        group.sample_size(30);
        group.bench_function("integral", |b| {
            let mut ii = IntegralImage::new();
            b.iter(|| ii.compute(&img));
        });
        group.bench_function("detect", |b| b.iter(|| pool.install(|| surf.detect(&img))));
        let keypoints = surf.detect(&img);
        group.bench_function("describe", |b| {
            b.iter_batched_ref(
                || keypoints.clone(),
                |kps| pool.install(|| surf.describe(kps)),
                BatchSize::SmallInput,
            );
        });
        group.bench_function("detect_and_describe", |b| {
            b.iter(|| pool.install(|| surf.detect_and_describe(&img)));
        });
        let a = surf.detect_and_describe(&img).descriptors;
        let matcher = Matcher::new(MatcherParams::default()).unwrap();
        group.bench_function("match_1000x1000", |b| {
            b.iter(|| pool.install(|| matcher.match_descriptors(&a, &a)));
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
