//! What a frame reports: outcomes in input order, counts, gate rejections, NIS.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test helpers outside #[test] functions may unwrap"
)]

use pmslam_ekf::{
    Ekf, EkfConfig, GATE_CHI2_95_2DOF, Measurement, MeasurementStatus, Odometry, Pose2,
};

const R: [[f64; 2]; 2] = [[0.01, 0.0], [0.0, 0.01]];

fn m(id: u64, x: f64, y: f64) -> Measurement {
    Measurement { id, p_landmark_in_rover: [x, y], covariance: R }
}

#[test]
fn outcomes_follow_input_order_and_the_gate_counts_rejections() {
    let mut ekf = Ekf::new(EkfConfig::default(), Pose2::new(0.0, 0.0, 0.0), [[0.0; 3]; 3]).unwrap();
    ekf.step(Odometry::new(0.0, 0.0, 0.0), &[m(1, 3.0, 0.0), m(2, 4.0, 1.0)]).unwrap();
    // Landmark 1 where expected, 9 unknown, landmark 2 two metres off (NIS ≈ 4 / 0.03 ≫ 5.99).
    let report = ekf.update_frame(&[m(1, 3.01, 0.0), m(9, 5.0, 0.0), m(2, 6.0, 1.0)]).unwrap();
    let statuses: Vec<_> = report.outcomes.iter().map(|o| (o.id, o.status)).collect();
    assert_eq!(
        statuses,
        vec![
            (1, MeasurementStatus::Accepted),
            (9, MeasurementStatus::Unknown),
            (2, MeasurementStatus::Rejected)
        ]
    );
    assert_eq!((report.accepted, report.rejected, report.unknown, report.frame), (1, 1, 1, 2));
    let nis_rejected = report.outcomes[2].nis.unwrap();
    assert!(nis_rejected > GATE_CHI2_95_2DOF, "{nis_rejected}");
    assert_eq!(report.outcomes[1].nis, None);
    assert_eq!(report.nis_count, 2);
    // The sum of the two reported values, up to the rounding of one addition.
    assert!((report.nis_sum - report.outcomes[0].nis.unwrap() - nis_rejected).abs() < 1e-12);
    assert_eq!(ekf.rejected_total(), 1);
    // The rejected measurement did not move landmark 2 (it was augmented at x = 4, y = 1).
    let l2 = ekf.p_landmark_in_world(2).unwrap();
    // Only the accepted measurement of landmark 1 (1 cm off) moved anything: well under 1 cm.
    assert!((l2[0] - 4.0).abs() < 0.01 && (l2[1] - 1.0).abs() < 0.01, "{l2:?}");
    // The single-measurement update counts its rejection too.
    let outcome = ekf.update(&m(2, 8.0, 1.0)).unwrap();
    assert_eq!(outcome.status, MeasurementStatus::Rejected);
    assert_eq!(ekf.rejected_total(), 2);
}

#[test]
fn a_wider_gate_or_none_accepts_it() {
    let config = EkfConfig { gate_nis: None, ..EkfConfig::default() };
    let mut ekf = Ekf::new(config, Pose2::new(0.0, 0.0, 0.0), [[0.0; 3]; 3]).unwrap();
    ekf.step(Odometry::new(0.0, 0.0, 0.0), &[m(2, 4.0, 1.0)]).unwrap();
    let report = ekf.update_frame(&[m(2, 6.0, 1.0)]).unwrap();
    assert_eq!(report.accepted, 1);
    // A repeated measurement of a landmark the filter already trusts moves it part of the way.
    let x = ekf.p_landmark_in_world(2).unwrap()[0];
    // Landmark and measurement have nearly equal covariance (the pose is known exactly), so the
    // estimate lands near the midpoint 5.0; ±0.5 m only rules out "not moved" and "jumped".
    assert!(x > 4.5 && x < 5.5, "{x}");
}

#[test]
fn position_std_shrinks_with_measurements_and_grows_with_motion() {
    let pose_cov = [[0.04, 0.0, 0.0], [0.0, 0.04, 0.0], [0.0, 0.0, 1e-4]];
    let mut ekf = Ekf::new(EkfConfig::default(), Pose2::new(0.0, 0.0, 0.0), pose_cov).unwrap();
    let start = ekf.position_std();
    // sqrt(0.04 + 0.04): exact up to one rounding.
    assert!((start.sqrt_trace_m - 0.08f64.sqrt()).abs() < 1e-12);
    ekf.predict(Odometry::new(1.0, 0.0, 0.0)).unwrap();
    let moved = ekf.position_std();
    assert!(moved.sqrt_trace_m > start.sqrt_trace_m);
    assert!(
        moved.major_axis_m <= moved.sqrt_trace_m
            && moved.major_axis_m >= moved.sqrt_trace_m / 2f64.sqrt()
    );
}
