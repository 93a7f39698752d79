//! Cost of one Direct Depth call on the paper's camera: pixel -> ground (Eqs. 1-4), ground ->
//! pixel, the pixel's ray, and the full EKF measurement (point, Jacobian, J Σ Jᵀ).
//!
//! `CARGO_TARGET_DIR=/work/target-depth cargo bench -p pmslam-depth --bench depth`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Matrix2, Point2};
use pmslam_depth::Camera;

/// A pixel off both image axes (so no term of Eq. 3 or 4 is zero), below the horizon.
const PIXEL: (f64, f64) = (137.25, 401.75);
/// One pixel of isotropic detector noise, px².
const PIXEL_VARIANCE_PX2: f64 = 1.0;

fn direct_depth(c: &mut Criterion) {
    let camera = Camera::paper();
    let (u, v) = PIXEL;
    let ground: Point2<f64> = match camera.pixel_to_ground(u, v) {
        Ok(point) => point,
        Err(error) => panic!("bench pixel must see the ground: {error}"),
    };
    let pixel_cov = Matrix2::identity() * PIXEL_VARIANCE_PX2;

    c.bench_function("pixel_to_ground", |b| {
        b.iter(|| camera.pixel_to_ground(black_box(u), black_box(v)))
    });
    c.bench_function("ground_to_pixel", |b| b.iter(|| camera.ground_to_pixel(black_box(&ground))));
    c.bench_function("ray_in_rover", |b| {
        b.iter(|| camera.ray_in_rover(black_box(u), black_box(v)))
    });
    c.bench_function("ground_jacobian", |b| {
        b.iter(|| camera.ground_jacobian(black_box(u), black_box(v)))
    });
    c.bench_function("ground_covariance", |b| {
        b.iter(|| camera.ground_covariance(black_box(u), black_box(v), black_box(&pixel_cov)))
    });
    c.bench_function("measure", |b| {
        b.iter(|| camera.measure(black_box(u), black_box(v), black_box(&pixel_cov)))
    });
}

criterion_group!(benches, direct_depth);
criterion_main!(benches);
