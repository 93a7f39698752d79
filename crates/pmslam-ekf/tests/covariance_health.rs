//! Long runs: the covariance stays exactly symmetric and positive semi-definite with a
//! deliberately sub-optimal gain, and the prune policy bounds the map.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test helpers outside #[test] functions may unwrap"
)]

mod common;

use common::{nees, noisy_measurement, noisy_odometry, pose_error};
use nalgebra::{DMatrix, Matrix2, Vector2};
use pmslam_ekf::model::{motion, observe};
use pmslam_ekf::{Ekf, EkfConfig, Measurement, MeasurementStatus, Odometry, Pose2, PrunePolicy};
use rand::SeedableRng;
use rand_distr::Normal;
use rand_pcg::Pcg64;
use std::f64::consts::TAU;

const STEPS: usize = 10_000;
/// Symmetry bound of the issue. The update mirrors the upper triangle, so the measured
/// asymmetry is exactly 0; 1e-12 is the bound.
const SYMMETRY_TOLERANCE: f64 = 1e-12;
/// PSD up to rounding: the smallest eigenvalue may be negative only at the level of
/// eigen-solver rounding relative to the matrix's scale (its trace).
const PSD_RELATIVE_TOLERANCE: f64 = 1e-9;
/// How often the O(n³) eigenvalue check runs (the O(n²) symmetry check runs every step).
const EIGEN_CHECK_EVERY: usize = 50;
const SIGMA_M: f64 = 0.05;

fn landmarks() -> Vec<Vector2<f64>> {
    (0..12)
        .map(|k| 8.0 * Vector2::new((TAU * k as f64 / 12.0).cos(), (TAU * k as f64 / 12.0).sin()))
        .collect()
}

/// Where both long runs start: on their 5 m circle, heading along it (counter-clockwise).
const START: Pose2 = Pose2::new(5.0, 0.0, TAU / 4.0);
/// Their command: once round the 5 m circle in 100 steps.
const COMMAND: Odometry = Odometry::new(TAU * 5.0 / 100.0, 0.0, TAU / 100.0);

/// A frame of the long runs: every landmark within 12 m and ahead of the rover (5 or 6 of the
/// 12 per step), each coordinate with one draw of `noise`.
fn frame(
    map: &[Vector2<f64>],
    truth: Pose2,
    noise: &Normal<f64>,
    rng: &mut Pcg64,
) -> Vec<Measurement> {
    let r = [[SIGMA_M * SIGMA_M, 0.0], [0.0, SIGMA_M * SIGMA_M]];
    map.iter()
        .enumerate()
        .filter_map(|(id, &l)| {
            let p = observe(truth, l);
            (p.norm() < 12.0 && p.x > 0.0).then(|| noisy_measurement(id as u64, p, noise, rng, r))
        })
        .collect()
}

/// The deliberately sub-optimal update, half the optimal gain, then the new landmarks added.
fn update_at_half_gain(ekf: &mut Ekf, measurements: &[Measurement]) {
    let report = ekf.update_frame_with_gain_scale(measurements, 0.5).unwrap();
    for (m, outcome) in measurements.iter().zip(&report.outcomes) {
        if outcome.status == MeasurementStatus::Unknown {
            ekf.augment(m).unwrap();
        }
    }
}

fn max_asymmetry(p: &DMatrix<f64>) -> f64 {
    let mut worst = 0.0f64;
    for j in 0..p.ncols() {
        for i in 0..j {
            worst = worst.max((p[(i, j)] - p[(j, i)]).abs());
        }
    }
    worst
}

#[test]
fn sub_optimal_gain_keeps_covariance_symmetric_and_psd_for_10000_steps() {
    let mut rng = Pcg64::seed_from_u64(0x10_000);
    let noise = Normal::new(0.0, SIGMA_M).unwrap();
    let map = landmarks();
    let mut ekf =
        Ekf::new(EkfConfig { gate_nis: None, ..EkfConfig::default() }, START, [[0.0; 3]; 3])
            .unwrap();
    let mut truth = START;
    let (mut worst_asymmetry, mut worst_eigen_ratio) = (0.0f64, f64::INFINITY);
    for step in 0..STEPS {
        truth = motion(truth, COMMAND);
        ekf.predict(COMMAND).unwrap();
        // Half the optimal gain on every update.
        update_at_half_gain(&mut ekf, &frame(&map, truth, &noise, &mut rng));
        let p = ekf.covariance().clone_owned();
        assert!(p.iter().all(|v| v.is_finite()), "non-finite covariance at step {step}");
        let asymmetry = max_asymmetry(&p);
        worst_asymmetry = worst_asymmetry.max(asymmetry);
        assert!(asymmetry <= SYMMETRY_TOLERANCE, "asymmetry {asymmetry} at step {step}");
        if step % EIGEN_CHECK_EVERY == 0 || step == STEPS - 1 {
            let trace = p.trace();
            let min_eigenvalue = p.symmetric_eigenvalues().min();
            worst_eigen_ratio = worst_eigen_ratio.min(min_eigenvalue / trace);
            assert!(
                min_eigenvalue >= -PSD_RELATIVE_TOLERANCE * trace,
                "λ_min {min_eigenvalue} (trace {trace}) at step {step}"
            );
        }
    }
    assert_eq!(ekf.landmark_count(), 12);
    eprintln!(
        "10 000 steps at gain x0.5: max |P - Pᵀ| = {worst_asymmetry:e}, min λ/trace = {worst_eigen_ratio:e}"
    );
}

#[test]
fn sub_optimal_gain_covariance_is_the_true_error_covariance() {
    // The Joseph form is the exact covariance of the estimate for *any* gain, so with K×0.5 the
    // filter stays consistent (NEES of the pose ≈ 3), only less accurate. The short form
    // P − KHP would claim too little uncertainty. 200 runs × the last 100 of 300 steps;
    // a 3-dof NEES averaged over 200 runs has a 95 % interval [2.54, 3.50] per step, and the
    // time-mean over steps is tighter still, so [2.5, 3.5] is a conservative bound.
    let map = landmarks();
    let config = EkfConfig { gate_nis: None, ..EkfConfig::default() };
    let noise_model = config.odometry_noise;
    let unit = Normal::new(0.0, 1.0).unwrap();
    let measurement_noise = Normal::new(0.0, SIGMA_M).unwrap();
    let (runs, steps, tail) = (200, 300, 100);
    let mut nees_sum = 0.0;
    for run in 0..runs {
        let mut rng = Pcg64::seed_from_u64(0xBAD_6A1 + run);
        let mut truth = START;
        let mut ekf = Ekf::new(config, START, [[0.0; 3]; 3]).unwrap();
        for step in 0..steps {
            truth = motion(truth, noisy_odometry(&mut rng, &unit, &noise_model, COMMAND));
            ekf.predict(COMMAND).unwrap();
            update_at_half_gain(&mut ekf, &frame(&map, truth, &measurement_noise, &mut rng));
            if step >= steps - tail {
                let error = pose_error(truth, ekf.world_from_rover());
                nees_sum += nees(&error, &ekf.pose_covariance());
            }
        }
    }
    let mean = nees_sum / (runs * tail as u64) as f64;
    eprintln!("gain x0.5: mean pose NEES {mean:.3}");
    assert!((2.5..=3.5).contains(&mean), "mean NEES {mean}");
}

fn m(id: u64, x: f64, y: f64) -> Measurement {
    Measurement {
        id,
        p_landmark_in_rover: [x, y],
        covariance: Matrix2::new(0.01, 0.0, 0.0, 0.01).into(),
    }
}

#[test]
fn prune_removes_landmarks_unseen_for_n_frames_and_caps_the_map() {
    let config = EkfConfig {
        prune: PrunePolicy { max_unseen_frames: Some(3), max_landmarks: Some(4) },
        ..EkfConfig::default()
    };
    let mut ekf = Ekf::new(
        config,
        Pose2::new(0.0, 0.0, 0.0),
        [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-6]],
    )
    .unwrap();
    let still = Odometry::new(0.0, 0.0, 0.0);
    // Frame 1: five new landmarks; the cap keeps four (drops the oldest in the map on a tie).
    let r = ekf
        .step(
            still,
            &[m(1, 3.0, 0.0), m(2, 4.0, 1.0), m(3, 5.0, -1.0), m(4, 6.0, 0.5), m(5, 7.0, 0.0)],
        )
        .unwrap();
    assert_eq!((r.augmented, r.pruned.clone()), (5, vec![1]));
    assert_eq!(ekf.landmark_ids(), &[2, 3, 4, 5]);
    let p5 = ekf.p_landmark_in_world(5).unwrap();
    // Frames 2-4: only 5 is seen; at frame 4, 2, 3 and 4 have been unseen for 3 frames.
    for frame in 2..=4 {
        let r = ekf.step(still, &[m(5, 7.0, 0.0)]).unwrap();
        if frame < 4 {
            assert!(r.pruned.is_empty(), "frame {frame}: {:?}", r.pruned);
        } else {
            assert_eq!(r.pruned, vec![2, 3, 4]);
        }
    }
    assert_eq!(ekf.landmark_ids(), &[5]);
    assert_eq!(ekf.state_dim(), 5);
    // The survivor kept its estimate (it moved only by its own updates: within 1 cm).
    let q5 = ekf.p_landmark_in_world(5).unwrap();
    assert!((q5[0] - p5[0]).abs() < 0.01 && (q5[1] - p5[1]).abs() < 0.01);
    // The compacted covariance is still a valid (symmetric, positive definite) covariance; the
    // exact entries are checked in `prune_keeps_the_right_covariance_entries`.
    let p = ekf.covariance().clone_owned();
    assert_eq!(p, p.transpose());
    assert!(p.symmetric_eigenvalues().min() > 0.0);
}

#[test]
fn prune_keeps_the_right_covariance_entries() {
    // Removing landmark b from [a, b, c] must leave exactly the (pose, a, c) rows and columns.
    let config = EkfConfig {
        prune: PrunePolicy { max_unseen_frames: Some(1), max_landmarks: None },
        ..EkfConfig::default()
    };
    let mut ekf = Ekf::new(
        config,
        Pose2::new(0.0, 0.0, 0.0),
        [[1e-3, 1e-5, 0.0], [1e-5, 1e-3, 0.0], [0.0, 0.0, 1e-4]],
    )
    .unwrap();
    ekf.step(Odometry::new(0.3, 0.0, 0.1), &[m(10, 3.0, 0.0), m(20, 4.0, 1.0), m(30, 5.0, -1.0)])
        .unwrap();
    ekf.update_frame(&[m(10, 3.0, 0.0), m(30, 5.0, -1.0)]).unwrap();
    let before = ekf.covariance().clone_owned();
    let removed = ekf.prune();
    assert_eq!(removed, vec![20]);
    let keep = [0, 1, 2, 3, 4, 7, 8];
    let expected = DMatrix::from_fn(keep.len(), keep.len(), |i, j| before[(keep[i], keep[j])]);
    assert_eq!(ekf.covariance().clone_owned(), expected);
    assert_eq!(ekf.landmark_ids(), &[10, 30]);
}

#[test]
fn prune_off_grows_the_map() {
    let mut ekf = Ekf::new(EkfConfig::default(), Pose2::new(0.0, 0.0, 0.0), [[0.0; 3]; 3]).unwrap();
    for k in 0..50u64 {
        ekf.step(Odometry::new(0.1, 0.0, 0.0), &[m(k, 3.0, 0.0)]).unwrap();
    }
    assert_eq!(ekf.landmark_count(), 50);
    assert!(ekf.prune().is_empty());
}

#[test]
fn frame_update_at_benchmark_size_is_exactly_symmetric() {
    // The O(n²) kernel computes both triangles by arithmetic and relies on the matrix multiply
    // summing in the same order for (i, j) and (j, i); check it at the bench's size (2003
    // entries: several cache blocks and ragged edge tiles), for both signs of the update.
    let mut ekf = Ekf::new(
        EkfConfig { gate_nis: None, ..EkfConfig::default() },
        Pose2::new(0.0, 0.0, 0.0),
        [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-5]],
    )
    .unwrap();
    for id in 0..1000u64 {
        if id % 10 == 0 {
            ekf.predict(Odometry::new(0.3, 0.0, 0.02)).unwrap();
        }
        ekf.augment(&m(id, 2.0 + (id % 7) as f64, (id % 5) as f64 - 2.0)).unwrap();
    }
    let pose = ekf.world_from_rover();
    let frame: Vec<Measurement> = (0..20u64)
        .map(|k| {
            let l = ekf.p_landmark_in_world(k * 50).unwrap();
            let z = observe(pose, Vector2::new(l[0], l[1]));
            m(k * 50, z.x + 0.01, z.y)
        })
        .collect();
    for gain_scale in [1.0, 2.5] {
        let report = ekf.update_frame_with_gain_scale(&frame, gain_scale).unwrap();
        assert_eq!(report.accepted, 20);
        let p = ekf.covariance().clone_owned();
        assert_eq!(max_asymmetry(&p), 0.0, "gain x{gain_scale}");
    }
}
