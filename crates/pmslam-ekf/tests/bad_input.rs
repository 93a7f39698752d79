//! Every bad input is a clear error and leaves the filter bit-identical.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test helpers outside #[test] functions may unwrap"
)]

use pmslam_ekf::{Ekf, EkfConfig, EkfError, Measurement, Odometry, Pose2, PrunePolicy};

/// Everything observable about a filter, with floats as bit patterns (so −0.0 ≠ 0.0 and any
/// change at all is caught).
#[derive(Debug, PartialEq, Eq)]
struct Snapshot {
    mean: Vec<u64>,
    cov: Vec<u64>,
    ids: Vec<u64>,
    frame: u64,
    rejected: u64,
}

fn snapshot(ekf: &Ekf) -> Snapshot {
    Snapshot {
        mean: ekf.mean().iter().map(|v| v.to_bits()).collect(),
        cov: ekf.covariance().iter().map(|v| v.to_bits()).collect(),
        ids: ekf.landmark_ids().to_vec(),
        frame: ekf.frame_index(),
        rejected: ekf.rejected_total(),
    }
}

const R: [[f64; 2]; 2] = [[0.01, 0.002], [0.002, 0.005]];

fn good(id: u64, x: f64, y: f64) -> Measurement {
    Measurement { id, p_landmark_in_rover: [x, y], covariance: R }
}

/// A filter that has run a few frames, with landmarks 1..=4 in the map.
fn filter() -> Ekf {
    let mut ekf = Ekf::new(
        EkfConfig::default(),
        Pose2::new(1.0, 2.0, 0.3),
        [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-5]],
    )
    .unwrap();
    ekf.step(Odometry::new(0.4, 0.0, 0.04), &[good(1, 3.0, 1.0), good(2, 5.0, -1.0)]).unwrap();
    ekf.step(
        Odometry::new(0.4, 0.0, 0.04),
        &[good(1, 2.6, 0.9), good(3, 4.0, 0.5), good(4, 6.0, 0.0)],
    )
    .unwrap();
    ekf
}

/// Runs `call` on a fresh filter, expects `expected`-matching error whose message contains
/// `needle`, and checks that the state did not change.
fn check(call: impl FnOnce(&mut Ekf) -> Result<(), EkfError>, needle: &str) {
    let mut ekf = filter();
    let before = snapshot(&ekf);
    let error = call(&mut ekf).expect_err("the call should fail");
    let message = error.to_string();
    assert!(message.contains(needle), "message {message:?} lacks {needle:?}");
    // House style: starts in lower case, no trailing period.
    assert!(
        message.starts_with(|c: char| c.is_lowercase()) && !message.ends_with('.'),
        "style: {message}"
    );
    assert_eq!(snapshot(&ekf), before, "state changed after: {message}");
}

fn with_cov(id: u64, covariance: [[f64; 2]; 2]) -> Measurement {
    Measurement { id, p_landmark_in_rover: [3.0, 0.5], covariance }
}

#[test]
fn non_finite_odometry() {
    check(
        |e| e.predict(Odometry::new(f64::NAN, 0.0, 0.0)),
        "odometry forward_m is not finite: NaN",
    );
    check(
        |e| e.predict(Odometry::new(0.1, f64::INFINITY, 0.0)),
        "odometry left_m is not finite: inf",
    );
    check(
        |e| e.step(Odometry::new(0.1, 0.0, f64::NEG_INFINITY), &[good(1, 2.0, 1.0)]).map(drop),
        "turn_rad",
    );
}

#[test]
fn non_finite_measurement() {
    check(
        |e| e.update(&good(1, f64::NAN, 0.0)).map(drop),
        "measurement of landmark 1: p_landmark_in_rover[0] is not finite",
    );
    check(|e| e.augment(&good(9, 1.0, f64::INFINITY)), "landmark 9: p_landmark_in_rover[1]");
    check(
        |e| e.update(&with_cov(2, [[0.01, f64::NAN], [0.0, 0.01]])).map(drop),
        "landmark 2: covariance[0][1] is not finite",
    );
    // The bad one is last: the two good ones before it must not have been applied.
    check(
        |e| {
            e.update_frame(&[good(1, 2.2, 0.8), good(3, 3.6, 0.4), good(4, f64::NAN, 0.0)])
                .map(drop)
        },
        "landmark 4: p_landmark_in_rover[0]",
    );
    check(
        |e| {
            e.step(Odometry::new(0.4, 0.0, 0.0), &[good(1, 2.0, 1.0), good(8, 1.0, f64::NAN)])
                .map(drop)
        },
        "landmark 8",
    );
}

#[test]
fn covariance_not_symmetric_positive_definite() {
    check(
        |e| e.update(&with_cov(1, [[0.01, 0.003], [0.0, 0.01]])).map(drop),
        "landmark 1: covariance is not symmetric positive definite",
    );
    check(
        |e| e.update(&with_cov(1, [[-0.01, 0.0], [0.0, 0.01]])).map(drop),
        "landmark 1: covariance is not symmetric positive definite",
    );
    check(
        |e| e.augment(&with_cov(9, [[0.01, 0.02], [0.02, 0.01]])),
        "landmark 9: covariance is not symmetric positive definite",
    );
    check(
        |e| e.augment(&with_cov(9, [[0.0, 0.0], [0.0, 0.0]])),
        "landmark 9: covariance is not symmetric positive definite",
    );
    check(
        |e| {
            e.update_frame(&[good(1, 2.2, 0.8), with_cov(3, [[0.01, 0.0], [0.0, -1e-9]])]).map(drop)
        },
        "landmark 3",
    );
}

#[test]
fn unknown_landmark() {
    check(|e| e.update(&good(77, 2.0, 0.0)).map(drop), "landmark 77 is not in the map");
}

#[test]
fn duplicate_augment_and_duplicate_measurement() {
    check(|e| e.augment(&good(3, 2.0, 0.0)), "landmark 3 is already in the map");
    check(
        |e| e.update_frame(&[good(1, 2.2, 0.8), good(1, 2.2, 0.8)]).map(drop),
        "landmark 1 is measured more than once",
    );
    check(
        |e| e.step(Odometry::new(0.4, 0.0, 0.0), &[good(5, 2.2, 0.8), good(5, 2.2, 0.8)]).map(drop),
        "landmark 5",
    );
}

#[test]
fn bad_gain_scale_and_bad_state() {
    check(
        |e| e.update_frame_with_gain_scale(&[good(1, 2.2, 0.8)], f64::NAN).map(drop),
        "gain scale is not finite",
    );
    let cov = nalgebra::DMatrix::<f64>::identity(5, 5);
    let err = Ekf::from_state(EkfConfig::default(), &[0.0; 5], &cov, &[3, 3]).unwrap_err();
    assert!(err.to_string().contains("need a mean of length 7"), "{err}");
    let err = Ekf::from_state(EkfConfig::default(), &[0.0; 5], &cov, &[3]).map(drop);
    assert_eq!(err, Ok(()));
    let mut bad = cov.clone();
    bad[(0, 0)] = -1.0;
    let err = Ekf::from_state(EkfConfig::default(), &[0.0; 5], &bad, &[3]).unwrap_err();
    assert!(err.to_string().contains("not positive semi-definite"), "{err}");
    let cov7 = nalgebra::DMatrix::<f64>::identity(7, 7);
    let err = Ekf::from_state(EkfConfig::default(), &[0.0; 7], &cov7, &[3, 3]).unwrap_err();
    assert_eq!(err, EkfError::DuplicateLandmark { id: 3 });
    let config = EkfConfig {
        prune: PrunePolicy { max_unseen_frames: Some(0), max_landmarks: None },
        ..EkfConfig::default()
    };
    assert!(Ekf::new(config, Pose2::new(0.0, 0.0, 0.0), [[0.0; 3]; 3]).is_err());
}

#[test]
fn good_calls_do_change_the_state() {
    // The check above would pass vacuously if snapshots never differed: make sure they do.
    let mut ekf = filter();
    let before = snapshot(&ekf);
    ekf.update_frame(&[good(1, 2.2, 0.8)]).unwrap();
    assert_ne!(snapshot(&ekf), before);
}

#[test]
fn absurd_but_finite_measurements() {
    check(
        |e| e.update(&good(1, 2e6, 0.0)).map(drop),
        "landmark 1: p_landmark_in_rover[0] = 2000000 is beyond the limit",
    );
    check(
        |e| e.augment(&with_cov(9, [[1e13, 0.0], [0.0, 1.0]])),
        "landmark 9: covariance[0][0] = 10000000000000 is beyond",
    );
}

#[test]
fn a_non_finite_augment_is_refused() {
    // A state whose pose covariance is finite but enormous: the new landmark's covariance
    // would overflow.
    let mut cov = nalgebra::DMatrix::<f64>::identity(3, 3) * 1e300;
    cov[(2, 2)] = 1e300;
    let mut ekf = Ekf::from_state(EkfConfig::default(), &[0.0, 0.0, 0.0], &cov, &[]).unwrap();
    let before = snapshot(&ekf);
    let error = ekf.augment(&good(9, 5e5, 5e5)).unwrap_err();
    assert_eq!(error, EkfError::NonFiniteAugment { id: 9 });
    assert_eq!(snapshot(&ekf), before);
    // Inside `step` the same failure also undoes the predict.
    let error = ekf.step(Odometry::new(0.4, 0.1, 0.04), &[good(9, 5e5, 5e5)]).unwrap_err();
    assert_eq!(error, EkfError::NonFiniteAugment { id: 9 });
    assert_eq!(snapshot(&ekf), before);
}

#[test]
fn a_numerical_failure_inside_step_undoes_the_predict() {
    // A map with a landmark 1e5 m away and a covariance of 1e300: the innovation covariance
    // overflows, so the update fails after the predict has run; the filter must come back
    // exactly as it was.
    let cov = nalgebra::DMatrix::<f64>::identity(5, 5) * 1e300;
    let mut ekf =
        Ekf::from_state(EkfConfig::default(), &[0.0, 0.0, 0.0, 1e5, 0.0], &cov, &[50]).unwrap();
    let before = snapshot(&ekf);
    let error = ekf.step(Odometry::new(0.4, 0.1, 0.04), &[good(50, 1e5, 0.0)]).unwrap_err();
    assert!(matches!(error, EkfError::NumericalFailure { id: 50, .. }), "{error}");
    assert_eq!(snapshot(&ekf), before);
}
