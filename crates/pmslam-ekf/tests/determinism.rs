//! The update runs on rayon's pool: its results must not depend on the number of threads nor
//! change between reruns, bit for bit.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

mod common;

use common::noisy_measurement;
use nalgebra::Vector2;
use pmslam_ekf::model::{motion, observe};
use pmslam_ekf::{Ekf, EkfConfig, FrameReport, Measurement, Odometry, Pose2};
use rand::{Rng, SeedableRng};
use rand_distr::Normal;
use rand_pcg::Pcg64;

const LANDMARKS: usize = 450;
const FRAMES: usize = 5;
const SIGMA_M: f64 = 0.03;

/// Everything a run produces: the final mean and covariance as bits, and every report.
type Outcome = (Vec<u64>, Vec<u64>, Vec<FrameReport>);

/// A short traverse past a large map: the first frame sees most landmarks (augmenting them),
/// the next ones re-observe a few hundred (several row chunks, column slabs and measurement
/// blocks, some gated), then a short frame (the one-pass update) and one single update (the
/// streaming rank-2 path).
fn run() -> Outcome {
    let mut rng = Pcg64::seed_from_u64(0xDE7);
    let world: Vec<Vector2<f64>> = (0..LANDMARKS)
        .map(|_| Vector2::new(rng.random_range(2.0..9.0), rng.random_range(-4.0..4.0)))
        .collect();
    let noise = Normal::new(0.0, SIGMA_M).unwrap();
    let r = [[SIGMA_M * SIGMA_M, 0.0], [0.0, SIGMA_M * SIGMA_M]];
    let mut ekf = Ekf::new(
        EkfConfig::default(),
        Pose2::new(0.0, 0.0, 0.0),
        [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-5]],
    )
    .unwrap();
    let command = Odometry::new(0.2, 0.0, 0.01);
    let mut truth = Pose2::new(0.0, 0.0, 0.0);
    let mut reports = Vec::new();
    for frame in 0..FRAMES {
        truth = motion(truth, Odometry::new(0.21, 0.005, 0.011));
        let seen = if frame == 0 { LANDMARKS - 40 } else { 320 };
        let first = if frame == 0 { 0 } else { (frame * 37) % 40 };
        let measurements: Vec<Measurement> = (first..first + seen)
            .map(|k| noisy_measurement(k as u64, observe(truth, world[k]), &noise, &mut rng, r))
            .collect();
        reports.push(ekf.step(command, &measurements).unwrap());
    }
    // A short frame (n · m under the one-pass threshold, the rank-80 update still parallel).
    let short: Vec<Measurement> = (100..140)
        .map(|k| {
            let z = observe(truth, world[k]);
            Measurement { id: k as u64, p_landmark_in_rover: [z.x, z.y], covariance: r }
        })
        .collect();
    reports.push(ekf.update_frame(&short).unwrap());
    let z = observe(truth, world[7]);
    let outcome =
        ekf.update(&Measurement { id: 7, p_landmark_in_rover: [z.x, z.y], covariance: r }).unwrap();
    assert!(outcome.nis.is_some());
    let mean = ekf.mean().iter().map(|v| v.to_bits()).collect();
    let cov = ekf.covariance().iter().map(|v| v.to_bits()).collect();
    (mean, cov, reports)
}

fn run_with_threads(threads: usize) -> Outcome {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(run)
}

#[test]
fn results_are_bit_identical_for_one_and_two_threads_and_across_reruns() {
    let one = run_with_threads(1);
    let two = run_with_threads(2);
    let again = run_with_threads(2);
    let three = run_with_threads(3);
    assert!(one.2[1..FRAMES].iter().all(|r| r.accepted > 200), "frames re-observe the map");
    assert!(one.2[FRAMES].accepted > 30, "the short frame updates");
    for (label, other) in [("2 threads", &two), ("2 threads again", &again), ("3 threads", &three)]
    {
        assert!(one.0 == other.0, "mean differs with {label}");
        assert!(one.1 == other.1, "covariance differs with {label}");
        assert!(one.2 == other.2, "reports differ with {label}");
    }
}
