//! The sections besides the features: `[measurement]`, `[ekf]`, `[reconf]` and `[metrics]`, as
//! written. Every key is optional; absent keys keep the defaults, and every value is checked
//! by the crate that owns it.

use serde::Deserialize;

use super::values::{KeyError, OrOff};
use crate::depth::MeasurementNoise;
use crate::ekf::{EkfConfig, EkfError};
use crate::reconf::{Direction, Policy, ReconfError};

/// `[measurement]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MeasurementSection {
    pixel_sigma_px: Option<f64>,
    ground_sigma_m: Option<f64>,
    max_range_m: Option<f64>,
}

impl MeasurementSection {
    pub(crate) fn apply(&self, base: &MeasurementNoise) -> Result<MeasurementNoise, KeyError> {
        MeasurementNoise::new(
            self.pixel_sigma_px.unwrap_or(base.pixel_sigma_px()),
            self.ground_sigma_m.unwrap_or(base.height_sigma_m()),
            self.max_range_m.unwrap_or(base.max_range_m()),
        )
        .map_err(KeyError::from_message)
    }
}

/// `[ekf]` as written: the filter's configuration, flat.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct EkfSection {
    gate: Option<bool>,
    gate_nis: Option<f64>,
    prune_unseen_frames: Option<OrOff<u64>>,
    max_landmarks: Option<OrOff<usize>>,
    trans_var_per_m2: Option<f64>,
    trans_var_per_rad2: Option<f64>,
    rot_var_per_rad2: Option<f64>,
    rot_var_per_m2: Option<f64>,
    trans_floor_m2: Option<f64>,
    rot_floor_rad2: Option<f64>,
}

impl EkfSection {
    pub(crate) fn apply(&self, base: &EkfConfig) -> Result<EkfConfig, KeyError> {
        let mut c = *base;
        let gate_nis = self.gate_nis.or(base.gate_nis).unwrap_or(crate::ekf::GATE_CHI2_95_2DOF);
        c.gate_nis = match self.gate {
            Some(false) => None,
            Some(true) => Some(gate_nis),
            None => base.gate_nis.map(|_| gate_nis),
        };
        if self.gate_nis.is_some() && c.gate_nis.is_none() {
            return Err(KeyError::new("ekf.gate_nis", "only used with gate = true"));
        }
        // `false` turns a limit off; 0 is refused by the filter, naming the key.
        if let Some(frames) = self.prune_unseen_frames {
            c.prune.max_unseen_frames = frames.into_option();
        }
        if let Some(n) = self.max_landmarks {
            c.prune.max_landmarks = n.into_option();
        }
        let n = &mut c.odometry_noise;
        for (slot, value) in [
            (&mut n.trans_var_per_m2, self.trans_var_per_m2),
            (&mut n.trans_var_per_rad2, self.trans_var_per_rad2),
            (&mut n.rot_var_per_rad2, self.rot_var_per_rad2),
            (&mut n.rot_var_per_m2, self.rot_var_per_m2),
            (&mut n.trans_floor_m2, self.trans_floor_m2),
            (&mut n.rot_floor_rad2, self.rot_floor_rad2),
        ] {
            if let Some(v) = value {
                *slot = v;
            }
        }
        c.validate().map_err(|e| match e {
            EkfError::InvalidConfig { key, .. } => {
                // The filter names its fields; the file's keys are flat.
                let field = key.rsplit('.').next().unwrap_or(key);
                let flat = match key {
                    "prune.max_unseen_frames" => "prune_unseen_frames",
                    _ => field,
                };
                let text = e.to_string();
                let message = text.split_once(": ").map_or(text.as_str(), |(_, m)| m).to_string();
                KeyError::new(format!("ekf.{flat}"), message)
            }
            other => KeyError::new("ekf", other.to_string()),
        })?;
        Ok(c)
    }
}

/// Where the FIS's computation-time input α comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeSource {
    /// Wall-clock time of the frame's detection, tracking and filtering (live runs).
    Measured,
    /// A deterministic cost from operation counts (reproducible runs, CI).
    Modelled,
}

/// The unit of α.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeUnit {
    /// Seconds (the paper).
    Seconds,
    /// A fraction of the frame period, the real-time budget: the gap between the frame's
    /// timestamp and the previous one's (the next one's for the first frame). 1 means the
    /// frame took as long as the camera takes to deliver the next.
    FramePeriod,
}

/// Where the FIS's error input β comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorSource {
    /// Position error against the dataset's ground truth (the paper's Figure 11).
    GroundTruth,
    /// Position standard deviation from the EKF covariance (online).
    Covariance,
    /// Normalised innovation squared of the frame's measurements (online).
    Innovation,
}

/// The `[metrics]` section: where the FIS's inputs come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MetricsConfig {
    /// Source of α.
    pub time: TimeSource,
    /// Unit of α.
    pub time_unit: TimeUnit,
    /// Source of β.
    pub error: ErrorSource,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig {
            time: TimeSource::Measured,
            time_unit: TimeUnit::Seconds,
            error: ErrorSource::GroundTruth,
        }
    }
}

/// `[metrics]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MetricsSection {
    time_source: Option<TimeSource>,
    time_unit: Option<TimeUnit>,
    error_source: Option<ErrorSource>,
}

impl MetricsSection {
    pub(crate) fn apply(&self, base: &MetricsConfig) -> MetricsConfig {
        MetricsConfig {
            time: self.time_source.unwrap_or(base.time),
            time_unit: self.time_unit.unwrap_or(base.time_unit),
            error: self.error_source.unwrap_or(base.error),
        }
    }
}

/// The `[reconf]` section, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct ReconfConfig {
    /// The ladder: names of feature configurations from the richest to the cheapest, each
    /// `surf`, `saliency` or a `[rung.NAME]` (default: SURF, the bounded SURF
    /// `surf_bounded`, then saliency).
    pub order: Vec<String>,
    /// Threshold, dwell, recovery and direction.
    pub policy: Policy,
}

impl Default for ReconfConfig {
    fn default() -> Self {
        ReconfConfig {
            order: ["surf", "surf_bounded", "saliency"].map(String::from).to_vec(),
            policy: Policy {
                direction: Direction::ByCause,
                min_dwell_frames: DEFAULT_DWELL_FRAMES,
                ..Policy::default()
            },
        }
    }
}

/// Frames on a rung before the next step, by default (`configs/default.toml` says why).
const DEFAULT_DWELL_FRAMES: usize = 10;

/// `[reconf] direction` as written.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum DirectionName {
    Down,
    ByCause,
}

/// `[reconf]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ReconfSection {
    order: Option<Vec<String>>,
    threshold: Option<f64>,
    min_dwell_frames: Option<usize>,
    recover_above: Option<OrOff<f64>>,
    direction: Option<DirectionName>,
}

impl ReconfSection {
    pub(crate) fn apply(
        &self,
        base: &ReconfConfig,
        output_range: [f64; 2],
    ) -> Result<ReconfConfig, KeyError> {
        let order = self.order.clone().unwrap_or_else(|| base.order.clone());
        if order.is_empty() {
            return Err(KeyError::new(
                "reconf.order",
                "the list of feature configurations is empty",
            ));
        }
        for (i, kind) in order.iter().enumerate() {
            if order[..i].contains(kind) {
                return Err(KeyError::new(
                    format!("reconf.order[{i}]"),
                    format!("`{kind}` appears twice"),
                ));
            }
        }
        let policy = Policy {
            threshold: self.threshold.unwrap_or(base.policy.threshold),
            min_dwell_frames: self.min_dwell_frames.unwrap_or(base.policy.min_dwell_frames),
            recover_above: self.recover_above.map_or(base.policy.recover_above, OrOff::into_option),
            direction: match self.direction {
                None => base.policy.direction,
                Some(DirectionName::Down) => Direction::Down,
                Some(DirectionName::ByCause) => Direction::ByCause,
            },
        };
        policy.validate(output_range).map_err(|e| match e {
            ReconfError::Policy { key, message } => KeyError::new(format!("reconf.{key}"), message),
            other => KeyError::from_message(other),
        })?;
        Ok(ReconfConfig { order, policy })
    }
}
