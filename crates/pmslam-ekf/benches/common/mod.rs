//! The synthetic map the EKF's benches and its `large_frame` example measure on (the example
//! includes this file by path).

use nalgebra::Vector2;
use pmslam_ekf::model::observe;
use pmslam_ekf::{Ekf, EkfConfig, EkfError, Measurement, Odometry, Pose2};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// The measurement covariance of every synthetic measurement, m².
pub const R: [[f64; 2]; 2] = [[0.004, 0.0005], [0.0005, 0.002]];

/// A filter with `landmarks` landmarks, built the way a traverse builds it (augment after
/// predicts, gate off), and a frame of up to `per_frame` measurements of known landmarks
/// spread evenly over the state (at most one per landmark), seeded by `landmarks`.
pub fn map_and_frame(
    landmarks: usize,
    per_frame: usize,
) -> Result<(Ekf, Vec<Measurement>), EkfError> {
    let mut rng = Pcg64::seed_from_u64(landmarks as u64);
    let config = EkfConfig { gate_nis: None, ..EkfConfig::default() };
    let mut ekf = Ekf::new(
        config,
        Pose2::new(0.0, 0.0, 0.0),
        [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-5]],
    )?;
    for id in 0..landmarks as u64 {
        if id % 10 == 0 {
            ekf.predict(Odometry::new(0.3, 0.0, 0.02))?;
        }
        let m = Measurement {
            id,
            p_landmark_in_rover: [rng.random_range(2.0..8.0), rng.random_range(-2.0..2.0)],
            covariance: R,
        };
        ekf.augment(&m)?;
    }
    let pose = ekf.world_from_rover();
    let step = (landmarks / per_frame.max(1)).max(1);
    let frame = (0..per_frame.min(landmarks))
        .filter_map(|k| {
            let id = (k * step) as u64;
            let l = ekf.p_landmark_in_world(id)?;
            let z = observe(pose, Vector2::new(l[0], l[1]));
            Some(Measurement { id, p_landmark_in_rover: [z.x + 0.01, z.y - 0.01], covariance: R })
        })
        .collect();
    Ok((ekf, frame))
}
