//! EKF-SLAM for a planar rover with 2-D ground landmarks: the SLAM filter of PM-SLAM
//! (the paper's §3.1).
//!
//! The state is the rover pose (x, y, heading) in the world frame (x east, y north, heading
//! counter-clockwise from x) followed by ground landmarks keyed by the feature tracker's stable
//! `u64` ids. Each frame:
//!
//! 1. [`Ekf::predict`] with the commanded odometry increment (forward, left, turn in the previous
//!    rover frame) and process noise that grows with the motion ([`OdometryNoise`]);
//! 2. [`Ekf::update_frame`] with every measurement of a known landmark (a point in the rover
//!    frame and its 2x2 covariance, as Direct Depth delivers them): Mahalanobis gating
//!    (χ² 95 %, 2 dof by default), the Joseph-form covariance update in O(n²) per frame, NIS per
//!    measurement and per frame;
//! 3. [`Ekf::augment`] the new landmarks with their cross-covariances, and [`Ekf::prune`] the
//!    map by the [`PrunePolicy`] (off by default: the paper's ever-growing map).
//!
//! [`Ekf::step`] does all three. The [`FrameReport`] it returns carries the signals a fuzzy
//! system may use as its "error" input: the position standard deviation
//! ([`PositionStd`]: root of the trace of the 2x2 position block, and the major axis of its
//! ellipse) and the frame's NIS (mean, and normalised by the dof so that ≈ 1 is consistent).
//!
//! Bad input (NaN or infinite numbers, a measurement covariance that is not symmetric positive
//! definite, an unknown id, a duplicate augment) is an [`EkfError`] and leaves the filter
//! unchanged, bit for bit.
//!
//! ```
//! use pmslam_ekf::{Ekf, EkfConfig, Measurement, Odometry, Pose2};
//!
//! let mut ekf = Ekf::new(EkfConfig::default(), Pose2::new(0.0, 0.0, 0.0), [[0.0; 3]; 3])?;
//! let seen = Measurement { id: 7, p_landmark_in_rover: [4.0, 1.0], covariance: [[0.01, 0.0], [0.0, 0.004]] };
//! let first = ekf.step(Odometry::new(0.5, 0.0, 0.05), &[seen])?;
//! assert_eq!((first.unknown, first.augmented), (1, 1));
//!
//! let again = Measurement { p_landmark_in_rover: [3.52, 0.83], ..seen };
//! let second = ekf.step(Odometry::new(0.5, 0.0, 0.05), &[again])?;
//! assert_eq!(second.accepted, 1);
//! assert!(second.position_std.sqrt_trace_m > 0.0);
//! assert!(ekf.p_landmark_in_world(7).is_some());
//! # Ok::<(), pmslam_ekf::EkfError>(())
//! ```
//!
//! Start from [`Ekf`] and [`EkfConfig`]; the models and their Jacobians are in [`model`], the
//! chi-square functions for gates and consistency bounds in [`stats`].
#![deny(missing_docs)]

mod config;
mod error;
mod filter;
mod lowrank;
pub mod model;
pub mod stats;

pub use config::{EkfConfig, GATE_CHI2_95_2DOF, OdometryNoise, PrunePolicy};
pub use error::EkfError;
pub use filter::{
    Ekf, FrameReport, LANDMARK_DIM, MEASUREMENT_DOF, Measurement, MeasurementOutcome, MeasurementStatus, POSE_DIM,
    PositionStd,
};
pub use model::{Odometry, Pose2};
