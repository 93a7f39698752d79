//! The per-frame loop of reconfigurable PM-SLAM: the paper's Figure 1, one call per stage.
//!
//! ```text
//! predict ─► features ─► Direct Depth ─► EKF update ─► error signals ─► reconfiguration
//! (commanded   (the current   (tracks → ground   (predict with the   (α: time,     (confidence → the
//!  increment,   stage detects  points and their   increment, update   β: error)     stage of the next
//!  pixel motion) and tracks)   covariances)       known, augment new)                frame)
//! ```
//!
//! [`Pipeline::from_config`] builds everything from a [`Config`] and a [`Dataset`] (the
//! dataset owns the camera and gives the start pose); [`Pipeline::step`] runs one frame. The
//! pipeline owns one [`FeatureStage`] per entry of `reconf.order`; a switch takes effect from
//! the next frame. Landmark ids are namespaced by stage (`stage << 48 | track`), so tracks of
//! different detectors never share a landmark.

mod cost;
mod record;
mod stages;

use std::time::Instant;

use image::GrayImage;

use crate::config::{Config, ErrorSource, FeatureKind, TimeSource, TimeUnit};
use crate::dataset::Dataset;
use crate::depth::{Camera, DepthError, MeasurementNoise, Pose2};
use crate::ekf::{Ekf, FrameReport, Measurement, Odometry};
use crate::error::Error;
use crate::features::FeatureStage;
use crate::features::track::Prediction;
use crate::fuzzy::Engine;
use crate::reconf::{Action, Decision, Reconfigurator};
pub use cost::{CostModel, CostTerms, TERM_NAMES, TERMS};
pub use record::{FrameInput, FrameRecord};
pub use stages::build_stages;

/// Bits of a landmark id taken by the track id; the stage index sits above them.
const STAGE_SHIFT: u32 = 48;
/// Initial pose standard deviation (the start is known, as in the paper's runs).
const START_POSE_STD: [f64; 3] = [1e-3, 1e-3, 1e-4];

/// The reconfigurable pipeline.
#[derive(Debug)]
pub struct Pipeline {
    camera: Camera,
    noise: MeasurementNoise,
    /// The ladder: each rung's name and kind.
    order: Vec<(String, FeatureKind)>,
    stages: Vec<Box<dyn FeatureStage>>,
    ekf: Ekf,
    reconf: Reconfigurator,
    time_source: TimeSource,
    time_unit: TimeUnit,
    error_source: ErrorSource,
    cost: CostModel,
    previous_commanded: Option<Pose2>,
    previous_detections: usize,
    last_beta: f64,
}

/// The motion prior of a frame: the commanded increment since the previous frame.
#[derive(Debug, Clone, Copy)]
struct Motion {
    odometry: Odometry,
}

/// What the current stage saw.
#[derive(Debug)]
struct Seen {
    stage: usize,
    detections: usize,
    tracks: Vec<crate::features::TrackedFeature>,
}

/// The frame's tracks as ground measurements.
#[derive(Debug)]
struct Ground {
    measurements: Vec<Measurement>,
    off_ground: usize,
    too_far: usize,
}

/// The FIS's inputs and what they came from.
#[derive(Debug, Clone, Copy)]
struct Signals {
    alpha: f64,
    beta: f64,
    measured_time_s: f64,
    modelled_time_s: f64,
    cost_terms: CostTerms,
    true_error_m: Option<f64>,
}

impl Pipeline {
    /// The pipeline `config` describes for `dataset`: the dataset's camera (checked against
    /// the configuration's `[camera]`, if any), one stage per entry of `reconf.order`, the
    /// filter started at the first commanded pose, and the default cost model.
    ///
    /// # Errors
    /// [`Error::CameraMismatch`] naming both files, [`Error::EmptyDataset`], or a
    /// stage or filter that cannot be built.
    pub fn from_config(config: &Config, dataset: &Dataset) -> crate::Result<Self> {
        let camera = config.camera_for(dataset).map_err(Error::CameraMismatch)?;
        if config.metrics.error == ErrorSource::GroundTruth && dataset.ground_truth().is_none() {
            return Err(Error::NeedsGroundTruth(dataset.manifest_path()));
        }
        let start = dataset
            .odometry()
            .first()
            .map(crate::dataset::TumPose::to_planar)
            .ok_or_else(|| Error::EmptyDataset(dataset.root().to_path_buf()))?;
        let stages = build_stages(&config.ladder()?)?;
        Pipeline::new(config, camera, stages, start, CostModel::default())
    }

    /// A pipeline from its parts: `stages` one per rung of `config.reconf.order` (the rungs'
    /// kinds, in order), starting at the commanded pose `start`.
    ///
    /// # Errors
    /// [`Error::Stages`] when the stages do not match the order; a filter or policy
    /// that cannot be built.
    pub fn new(
        config: &Config,
        camera: Camera,
        stages: Vec<Box<dyn FeatureStage>>,
        start: Pose2,
        cost: CostModel,
    ) -> crate::Result<Self> {
        let order: Vec<(String, FeatureKind)> =
            config.ladder()?.into_iter().map(|r| (r.name, r.kind)).collect();
        let kinds: Vec<&str> = stages.iter().map(|s| s.kind().name()).collect();
        if kinds != order.iter().map(|(_, k)| k.name()).collect::<Vec<_>>() {
            return Err(Error::Stages(format!(
                "stages {kinds:?} do not match the configured order {:?}",
                order.iter().map(|(n, k)| format!("{n} ({k})")).collect::<Vec<_>>()
            )));
        }
        let cov0 = [
            [START_POSE_STD[0].powi(2), 0.0, 0.0],
            [0.0, START_POSE_STD[1].powi(2), 0.0],
            [0.0, 0.0, START_POSE_STD[2].powi(2)],
        ];
        let ekf =
            Ekf::new(config.ekf, start, cov0).map_err(|source| Error::Ekf { frame: 0, source })?;
        let engine: Engine = config.fis.clone();
        let names = order.iter().map(|(n, _)| n.clone()).collect();
        let reconf = Reconfigurator::new(engine, config.reconf.policy, names)?;
        Ok(Pipeline {
            camera,
            noise: config.measurement,
            order,
            stages,
            ekf,
            reconf,
            time_source: config.metrics.time,
            time_unit: config.metrics.time_unit,
            error_source: config.metrics.error,
            cost,
            previous_commanded: None,
            previous_detections: 0,
            last_beta: 0.0,
        })
    }

    /// The filter.
    pub fn ekf(&self) -> &Ekf {
        &self.ekf
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The ladder's rungs by name, richest first.
    pub fn configurations(&self) -> &[String] {
        self.reconf.names()
    }

    /// The name of the configuration (rung) that will process the next frame.
    pub fn current_configuration(&self) -> &str {
        &self.order[self.reconf.current()].0
    }

    /// Processes one frame: the paper's Figure 1, stage by stage.
    ///
    /// # Errors
    /// [`Error`] naming the frame; the pipeline is then unchanged.
    pub fn step(&mut self, input: &FrameInput<'_>) -> crate::Result<FrameRecord> {
        if self.error_source == ErrorSource::GroundTruth && input.truth.is_none() {
            return Err(Error::NoGroundTruth(input.index));
        }
        let started = Instant::now();
        let motion = self.predict(input.commanded);
        let seen = self.features(input.image, &motion);
        let ground = self.direct_depth(&seen);
        let state_dim = self.ekf.state_dim() as f64;
        let report = self.ekf_update(input.index, &motion, &ground)?;
        let measured_time_s = started.elapsed().as_secs_f64();
        let signals = self.error_signals(input, &seen, &report, state_dim, measured_time_s);
        let decision = self.reconfigure(input.index, &signals)?;
        self.previous_commanded = Some(input.commanded);
        self.previous_detections =
            if matches!(decision.action, Action::Switch { .. }) { 0 } else { seen.detections };
        Ok(FrameRecord {
            index: input.index,
            timestamp_s: input.timestamp_s,
            configuration: self.order[seen.stage].0.clone(),
            kind: self.order[seen.stage].1,
            detections: seen.detections,
            tracked: seen.tracks.len(),
            off_ground: ground.off_ground,
            too_far: ground.too_far,
            landmarks: self.ekf.landmark_count(),
            ekf: report,
            measured_time_s: signals.measured_time_s,
            modelled_time_s: signals.modelled_time_s,
            cost_terms: signals.cost_terms,
            true_error_m: signals.true_error_m,
            decision,
            estimate: self.ekf.world_from_rover(),
            commanded: input.commanded,
            truth: input.truth,
        })
    }

    /// Predict: the commanded increment since the previous frame (none at the first).
    fn predict(&self, commanded: Pose2) -> Motion {
        let odometry = match self.previous_commanded {
            Some(prev) => Odometry::between(&prev, &commanded),
            None => Odometry::new(0.0, 0.0, 0.0),
        };
        Motion { odometry }
    }

    /// Features: the current stage detects and tracks, told where the previous frame's pixels
    /// should appear now (to the ground by Direct Depth, through the commanded motion, back
    /// into the image).
    fn features(&mut self, image: &GrayImage, motion: &Motion) -> Seen {
        let stage = self.reconf.current();
        let camera = self.camera;
        let step = motion.odometry.as_pose();
        let predict = move |p: [f64; 2]| -> Option<[f64; 2]> {
            let g = camera.pixel_to_ground(p[0], p[1]).ok()?;
            let [x, y] = step.rover_from_world([g.x, g.y]);
            camera.ground_to_pixel(&crate::depth::nalgebra::Point2::new(x, y))
        };
        let s = &mut self.stages[stage];
        let tracks = s.step_predicted(image, &Prediction::Map(&predict));
        Seen { stage, detections: s.last_detections().len(), tracks }
    }

    /// Direct Depth: each track's pixel to a ground point in the rover frame, with the
    /// covariance of its pixel noise and of its height off the plane. Pixels at or above the
    /// horizon, and ground points beyond the range limit, are counted, not measured.
    fn direct_depth(&self, seen: &Seen) -> Ground {
        let mut measurements = Vec::with_capacity(seen.tracks.len());
        let (mut off_ground, mut too_far) = (0, 0);
        for t in &seen.tracks {
            match self.camera.measure_noisy(t.pixel[0], t.pixel[1], &self.noise) {
                Ok(m) => {
                    let c = m.covariance;
                    measurements.push(Measurement {
                        id: ((seen.stage as u64) << STAGE_SHIFT) | t.id.0,
                        p_landmark_in_rover: [m.point_in_rover.x, m.point_in_rover.y],
                        covariance: [[c[(0, 0)], c[(0, 1)]], [c[(1, 0)], c[(1, 1)]]],
                    });
                }
                Err(DepthError::TooFar { .. }) => too_far += 1,
                Err(_) => off_ground += 1,
            }
        }
        Ground { measurements, off_ground, too_far }
    }

    /// EKF update: predict with the increment, update with the known landmarks, augment the
    /// new ones, prune (one atomic call: on error the filter is unchanged).
    fn ekf_update(
        &mut self,
        frame: usize,
        motion: &Motion,
        ground: &Ground,
    ) -> crate::Result<FrameReport> {
        self.ekf
            .step(motion.odometry, &ground.measurements)
            .map_err(|source| Error::Ekf { frame, source })
    }

    /// Error signals: α (measured or modelled time) and β (ground truth, the covariance or the
    /// innovation).
    fn error_signals(
        &self,
        input: &FrameInput<'_>,
        seen: &Seen,
        report: &FrameReport,
        state_dim: f64,
        measured_time_s: f64,
    ) -> Signals {
        let pixels = f64::from(input.image.width()) * f64::from(input.image.height());
        let surf = self.order[seen.stage].1 == FeatureKind::Surf;
        let detections = seen.detections;
        let m = report.accepted as f64;
        let cost_terms = CostTerms {
            surf_pixels: if surf { pixels } else { 0.0 },
            saliency_pixels: if surf { 0.0 } else { pixels },
            detections: detections as f64,
            match_pairs: if surf {
                (self.previous_detections * detections) as f64
            } else {
                detections as f64 * ((self.previous_detections + 1) as f64).log2()
            },
            ekf_update: m * state_dim * state_dim,
            ekf_cross: state_dim * m * m,
            ekf_square: state_dim * state_dim,
        };
        let modelled_time_s = self.cost.time_s(&cost_terms);
        let estimate = self.ekf.world_from_rover();
        let true_error_m = input.truth.map(|t| estimate.distance_to(&t));
        let seconds = match self.time_source {
            TimeSource::Measured => measured_time_s,
            TimeSource::Modelled => modelled_time_s,
        };
        let alpha = match self.time_unit {
            TimeUnit::Seconds => seconds,
            TimeUnit::FramePeriod => seconds / input.period_s,
        };
        let beta = match self.error_source {
            ErrorSource::GroundTruth => true_error_m.unwrap_or(0.0),
            ErrorSource::Covariance => report.position_std.sqrt_trace_m,
            // Without measurements of known landmarks there is no innovation: keep the last.
            ErrorSource::Innovation => report.nis_normalised().unwrap_or(self.last_beta),
        };
        Signals { alpha, beta, measured_time_s, modelled_time_s, cost_terms, true_error_m }
    }

    /// Reconfiguration: the confidence in the current configuration, and the configuration of
    /// the next frame.
    fn reconfigure(&mut self, frame: usize, signals: &Signals) -> crate::Result<Decision> {
        for (what, value) in [("α (computation time)", signals.alpha), ("β (error)", signals.beta)]
        {
            if !value.is_finite() {
                return Err(Error::NonFinite { frame, what, value });
            }
        }
        let decision = self.reconf.step(frame, signals.alpha, signals.beta)?;
        if !decision.confidence.is_finite() {
            return Err(Error::NonFinite {
                frame,
                what: "the confidence",
                value: decision.confidence,
            });
        }
        if let Action::Switch { to, .. } = decision.action {
            // A stage that comes back starts with fresh tracks (its ids keep increasing).
            self.stages[to].reset();
        }
        self.last_beta = signals.beta;
        Ok(decision)
    }
}

#[cfg(test)]
mod tests;
