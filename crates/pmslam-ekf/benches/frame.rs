//! One frame of 20 measurements on maps of 50, 200 and 1000 landmarks, against the memory
//! bandwidth of this machine.
//!
//! - `update_frame/{50,200,1000}`: `Ekf::update_frame` with 20 known measurements (the batched
//!   path: the covariance is touched about once per frame).
//! - `update_x20/1000`: the same 20 measurements as 20 `Ekf::update` calls (the covariance is
//!   touched once per measurement), for comparison.
//! - `copy_covariance/1000`: copying one 2003×2003 f64 buffer (32 MB) into another, the
//!   bandwidth yardstick: one "touch" (read + write) of the covariance.
//!
//! Run: `CARGO_TARGET_DIR=/work/target-ekf cargo bench -p pmslam-ekf --bench frame`.
#![allow(missing_docs)]

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Vector2;
use pmslam_ekf::model::observe;
use pmslam_ekf::{Ekf, EkfConfig, Measurement, Odometry, Pose2};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::hint::black_box;
use std::time::Duration;

const MEASUREMENTS_PER_FRAME: usize = 20;
const MAP_SIZES: [usize; 3] = [50, 200, 1000];
const R: [[f64; 2]; 2] = [[0.004, 0.0005], [0.0005, 0.002]];

/// A filter with `landmarks` landmarks, built the way a traverse builds it (augment after
/// predicts), and a frame of 20 measurements spread over the state.
fn setup(landmarks: usize) -> (Ekf, Vec<Measurement>) {
    let mut rng = Pcg64::seed_from_u64(landmarks as u64);
    let config = EkfConfig { gate_nis: None, ..EkfConfig::default() };
    let mut ekf = Ekf::new(
        config,
        Pose2::new(0.0, 0.0, 0.0),
        [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-5]],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    for id in 0..landmarks as u64 {
        if id % 10 == 0 {
            ekf.predict(Odometry::new(0.3, 0.0, 0.02)).unwrap_or_else(|e| panic!("{e}"));
        }
        let m = Measurement {
            id,
            p_landmark_in_rover: [rng.random_range(2.0..8.0), rng.random_range(-2.0..2.0)],
            covariance: R,
        };
        ekf.augment(&m).unwrap_or_else(|e| panic!("{e}"));
    }
    let pose = ekf.world_from_rover();
    let step = landmarks / MEASUREMENTS_PER_FRAME;
    let frame = (0..MEASUREMENTS_PER_FRAME)
        .map(|k| {
            let id = (k * step) as u64;
            let l = ekf.p_landmark_in_world(id).unwrap_or_else(|| panic!("landmark {id}"));
            let z = observe(pose, Vector2::new(l[0], l[1]));
            Measurement { id, p_landmark_in_rover: [z.x + 0.01, z.y - 0.01], covariance: R }
        })
        .collect();
    (ekf, frame)
}

fn frame(c: &mut Criterion) {
    let mut group = c.benchmark_group("update_frame");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    for &landmarks in &MAP_SIZES {
        let (mut ekf, measurements) = setup(landmarks);
        // The covariance shrinks a little with every repetition of the same frame, but the cost
        // does not depend on the values: every iteration does the full work (no gate).
        group.bench_with_input(BenchmarkId::from_parameter(landmarks), &measurements, |b, ms| {
            b.iter(|| {
                let report = ekf.update_frame(black_box(ms)).unwrap_or_else(|e| panic!("{e}"));
                assert_eq!(report.accepted, MEASUREMENTS_PER_FRAME);
                report.nis_sum
            })
        });
    }
    group.finish();

    let mut group = c.benchmark_group("update_x20");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(6));
    let landmarks = 1000;
    let (mut ekf, measurements) = setup(landmarks);
    group.bench_with_input(BenchmarkId::from_parameter(landmarks), &measurements, |b, ms| {
        b.iter(|| {
            let mut total = 0.0;
            for m in ms {
                total +=
                    ekf.update(black_box(m)).unwrap_or_else(|e| panic!("{e}")).nis.unwrap_or(0.0);
            }
            total
        })
    });
    group.finish();

    let n = 3 + 2 * 1000;
    let source = vec![1.0f64; n * n];
    let mut destination = vec![0.0f64; n * n];
    let mut group = c.benchmark_group("copy_covariance");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    group.throughput(Throughput::Bytes((n * n * std::mem::size_of::<f64>()) as u64));
    group.bench_function(BenchmarkId::from_parameter(1000), |b| {
        b.iter(|| {
            destination.copy_from_slice(black_box(&source));
            destination[n]
        })
    });
    group.finish();
}

criterion_group!(benches, frame);
criterion_main!(benches);
