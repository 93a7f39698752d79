use super::map::CACHE_ALIAS_STRIDE;
use super::*;

#[test]
fn position_std_reads_the_position_block() {
    // Position block [[4, 1], [1, 2]]: trace 6, eigenvalues 3 ± √2.
    let cov = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.5]);
    let ekf = Ekf::from_state(EkfConfig::default(), &[0.0; 3], &cov, &[]).unwrap();
    let s = ekf.position_std();
    // Closed forms, a few ulps apart at most.
    assert!((s.sqrt_trace_m - 6f64.sqrt()).abs() < 1e-14);
    assert!((s.major_axis_m - (3.0 + 2f64.sqrt()).sqrt()).abs() < 1e-14);
}

#[test]
fn nis_mean_and_normalised() {
    let report = FrameReport {
        frame: 1,
        outcomes: Vec::new(),
        accepted: 3,
        rejected: 1,
        unknown: 0,
        augmented: 0,
        pruned: Vec::new(),
        nis_sum: 10.0,
        nis_count: 4,
        position_std: PositionStd { sqrt_trace_m: 0.0, major_axis_m: 0.0 },
    };
    assert_eq!(report.nis_mean(), Some(2.5));
    assert_eq!(report.nis_normalised(), Some(1.25));
    let empty = FrameReport { nis_sum: 0.0, nis_count: 0, ..report };
    assert_eq!(empty.nis_mean(), None);
}

#[test]
fn batch_augment_equals_one_by_one_bit_for_bit() {
    let mut ekf = Ekf::new(
        EkfConfig::default(),
        Pose2::new(1.0, -2.0, 0.3),
        [[1e-2, 2e-3, 1e-3], [2e-3, 2e-2, -1e-3], [1e-3, -1e-3, 5e-3]],
    )
    .unwrap();
    let m = |id: u64| {
        let t = id as f64;
        check_measurement(&Measurement {
            id,
            p_landmark_in_rover: [3.0 + 0.37 * t, -1.0 + 0.21 * t],
            covariance: [[0.01, 0.002], [0.002, 0.02]],
        })
        .unwrap()
    };
    for id in 0..5 {
        ekf.augment_checked(&[m(id)]).unwrap();
        ekf.predict(Odometry::new(0.4, 0.05, 0.1)).unwrap();
    }
    let batch: Vec<CheckedMeasurement> = (5..17).map(m).collect();
    let mut one_by_one = ekf.clone();
    ekf.augment_checked(&batch).unwrap();
    for x in &batch {
        one_by_one.augment_checked(std::slice::from_ref(x)).unwrap();
    }
    assert_eq!(ekf.ids, one_by_one.ids);
    let bits = |e: &Ekf| -> Vec<u64> {
        e.mean.iter().chain(e.covariance().iter()).map(|v| v.to_bits()).collect()
    };
    assert_eq!(bits(&ekf), bits(&one_by_one));
}

#[test]
fn capacity_avoids_power_of_two_strides() {
    let mut ekf = Ekf::new(EkfConfig::default(), Pose2::new(0.0, 0.0, 0.0), [[0.0; 3]; 3]).unwrap();
    for id in 0..600 {
        let m = Measurement {
            id,
            p_landmark_in_rover: [3.0, 0.0],
            covariance: [[0.01, 0.0], [0.0, 0.01]],
        };
        ekf.augment(&m).unwrap();
        assert!(!ekf.cov.nrows().is_multiple_of(CACHE_ALIAS_STRIDE));
    }
    assert!(ekf.cov.nrows() >= ekf.state_dim());
}
