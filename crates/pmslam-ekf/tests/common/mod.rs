//! Shared by the simulation tests: a noisy world drawn from the very noise models the filter
//! assumes (odometry from `OdometryNoise`, measurements with Gaussian noise), and the pose
//! error and NEES of an estimate against its truth.
#![allow(dead_code, reason = "each test file uses a part")]
#![allow(clippy::unwrap_used, reason = "test helpers: a failed unwrap is a failed test")]

use nalgebra::{Matrix3, Vector2, Vector3};
use pmslam_ekf::model::wrap_angle;
use pmslam_ekf::{Measurement, Odometry, OdometryNoise, Pose2};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64;

/// The motion that actually happens for `command`: the command plus noise from `noise`'s
/// (diagonal) covariance for it, one draw of `unit` (a standard normal) per component, in the
/// order forward, left, turn.
pub fn noisy_odometry(
    rng: &mut Pcg64,
    unit: &Normal<f64>,
    noise: &OdometryNoise,
    command: Odometry,
) -> Odometry {
    let sigma_u = noise.covariance(command);
    Odometry::new(
        command.forward_m + sigma_u[(0, 0)].sqrt() * unit.sample(rng),
        command.left_m + sigma_u[(1, 1)].sqrt() * unit.sample(rng),
        command.turn_rad + sigma_u[(2, 2)].sqrt() * unit.sample(rng),
    )
}

/// A measurement of landmark `id` at `p_in_rover` plus one draw of `noise` per coordinate
/// (x, then y), with covariance `covariance`.
pub fn noisy_measurement(
    id: u64,
    p_in_rover: Vector2<f64>,
    noise: &Normal<f64>,
    rng: &mut Pcg64,
    covariance: [[f64; 2]; 2],
) -> Measurement {
    Measurement {
        id,
        p_landmark_in_rover: [p_in_rover.x + noise.sample(rng), p_in_rover.y + noise.sample(rng)],
        covariance,
    }
}

/// `truth − estimate`, the heading difference wrapped (`wrap_angle`).
pub fn pose_error(truth: Pose2, estimate: Pose2) -> Vector3<f64> {
    Vector3::new(
        truth.x_m - estimate.x_m,
        truth.y_m - estimate.y_m,
        wrap_angle(truth.heading_rad - estimate.heading_rad),
    )
}

/// The normalised estimation error squared `eᵀ P⁻¹ e` of a pose error under covariance `p`.
pub fn nees(error: &Vector3<f64>, p: &Matrix3<f64>) -> f64 {
    (error.transpose() * p.try_inverse().unwrap() * error)[(0, 0)]
}
