//! What goes into a frame and what comes out of it.

use image::GrayImage;

use super::cost::CostTerms;
use crate::config::FeatureKind;
use crate::ekf::{FrameReport, Pose2};
use crate::reconf::Decision;

/// One frame's inputs.
#[derive(Debug, Clone, Copy)]
pub struct FrameInput<'a> {
    /// Frame index in the sequence.
    pub index: usize,
    /// Timestamp, seconds.
    pub timestamp_s: f64,
    /// The frame period, seconds: the gap to the previous frame's timestamp (to the next
    /// one's for the first frame). α in [`crate::config::TimeUnit::FramePeriod`] is divided
    /// by it.
    pub period_s: f64,
    /// The image.
    pub image: &'a GrayImage,
    /// The commanded (odometry) pose at this frame, world frame.
    pub commanded: Pose2,
    /// The true pose, when the dataset has ground truth.
    pub truth: Option<Pose2>,
}

/// Everything one frame did: the row of the per-frame log.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord {
    /// Frame index.
    pub index: usize,
    /// Timestamp, seconds.
    pub timestamp_s: f64,
    /// The feature configuration (the ladder's rung, by name) that processed the frame.
    pub configuration: String,
    /// Its kind of stage.
    pub kind: FeatureKind,
    /// Detections of the stage.
    pub detections: usize,
    /// Confirmed tracks observed (candidate measurements).
    pub tracked: usize,
    /// Tracks that could not be mapped to the ground (at or above the horizon).
    pub off_ground: usize,
    /// Tracks whose ground point lies beyond the measurement model's range limit (dropped).
    pub too_far: usize,
    /// The filter's report (accepted, rejected, augmented, NIS, position std).
    pub ekf: FrameReport,
    /// Landmarks in the map after the frame.
    pub landmarks: usize,
    /// Wall-clock time of detection, tracking and filtering, seconds.
    pub measured_time_s: f64,
    /// The cost model's time for the same frame, seconds.
    pub modelled_time_s: f64,
    /// The operation counts the cost model priced.
    pub cost_terms: CostTerms,
    /// Position error against the truth, metres (when there is truth).
    pub true_error_m: Option<f64>,
    /// The reconfigurator's decision, with α, β and the confidence it used.
    pub decision: Decision,
    /// The filter's pose after the frame.
    pub estimate: Pose2,
    /// The commanded pose.
    pub commanded: Pose2,
    /// The true pose.
    pub truth: Option<Pose2>,
}
