//! The one configuration file of a run (`configs/default.toml` is the paper's).
//!
//! Sections: `[camera]` (the paper's camera by default), `[measurement]`, `[surf]` and
//! `[saliency]` with their `tracker` tables (see [`crate::features_config`]), `[ekf]`, `[fis]`
//! (a `fuzzy-mamdani` engine), `[reconf]` and `[metrics]`. Every section refuses unknown keys
//! and checks its ranges; errors name the key path and the bad value, and the whole file is
//! validated before any frame is read.

use std::path::Path;

use crate::depth::{Camera, CameraParams};
use crate::ekf::{EkfConfig, OdometryNoise, PrunePolicy};
use crate::features_config::FeaturesConfig;
use crate::fuzzy::{Engine, EngineDef};
use crate::reconf::Policy;
use crate::toml_section::{KeyError, Section};

/// Feature configurations the pipeline knows, in the paper's default order.
pub const FEATURE_CONFIGURATIONS: [&str; 2] = ["surf", "saliency"];

/// Why a configuration was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid TOML.
    #[error("{path}: invalid toml: {message}")]
    Toml {
        /// The file.
        path: String,
        /// Parser message with line and column.
        message: String,
    },
    /// A key is unknown or its value is out of range.
    #[error("{path}: {source}")]
    Key {
        /// The file.
        path: String,
        /// The key and what is wrong.
        #[source]
        source: KeyError,
    },
    /// The `[camera]` section does not make a valid camera.
    #[error("{path}: {source}")]
    Camera {
        /// The file.
        path: String,
        /// The camera's error (names the key).
        #[source]
        source: crate::depth::DepthError,
    },
    /// The `[ekf]` section does not make a valid filter configuration.
    #[error("{path}: ekf.{source}")]
    Ekf {
        /// The file.
        path: String,
        /// The filter's error (names the key).
        #[source]
        source: crate::ekf::EkfError,
    },
    /// The `[fis]` section does not make a valid fuzzy engine.
    #[error("{path}: {source}")]
    Fis {
        /// The file.
        path: String,
        /// The engine's error (names the key path under `fis`).
        #[source]
        source: crate::fuzzy::Error,
    },
}

/// Where the FIS's computation-time input α comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeSource {
    /// Wall-clock time of the frame's detection, tracking and filtering (live runs).
    Measured,
    /// A deterministic cost from operation counts (reproducible runs, CI).
    Modelled,
}

/// Where the FIS's error input β comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorSource {
    /// Position error against the dataset's ground truth (the paper's Figure 11).
    GroundTruth,
    /// Position standard deviation from the EKF covariance (online).
    Covariance,
    /// Normalised innovation squared of the frame's measurements (online).
    Innovation,
}

/// The `[reconf]` section.
#[derive(Debug, Clone, PartialEq)]
pub struct ReconfConfig {
    /// Feature configurations in switching order (default: surf, then saliency).
    pub order: Vec<String>,
    /// Threshold, dwell and recovery.
    pub policy: Policy,
}

/// The `[metrics]` section.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MetricsConfig {
    /// Source of α.
    pub time: TimeSource,
    /// Source of β.
    pub error: ErrorSource,
}

/// A whole, validated configuration.
#[derive(Debug, Clone)]
pub struct Config {
    /// The camera (validated).
    pub camera: CameraParams,
    /// Pixel noise of a tracked feature, standard deviation in pixels (both axes).
    pub pixel_sigma_px: f64,
    /// Height of the true ground (or of a feature on a rock) above the flat plane Direct Depth
    /// assumes, standard deviation in metres: it moves the ground point along the pixel's ray.
    pub ground_sigma_m: f64,
    /// The feature configurations' tuning (`[surf]`, `[saliency]` and their trackers).
    pub features: FeaturesConfig,
    /// The filter.
    pub ekf: EkfConfig,
    /// The fuzzy engine's definition (validated: `Engine::new` accepts it).
    pub fis: EngineDef,
    /// The reconfiguration policy.
    pub reconf: ReconfConfig,
    /// The sources of the FIS inputs.
    pub metrics: MetricsConfig,
}

const CAMERA_KEYS: [&str; 8] = [
    "height_m",
    "pitch_deg",
    "hfov_deg",
    "vfov_deg",
    "width_px",
    "height_px",
    "mount_x_m",
    "mount_y_m",
];
const SECTIONS: [&str; 8] =
    ["camera", "measurement", "surf", "saliency", "ekf", "fis", "reconf", "metrics"];

/// The text as a TOML table whose top-level keys are all known sections.
fn sections(text: &str, path: &str) -> Result<toml::Table, ConfigError> {
    let root: toml::Table = text.parse().map_err(|e: toml::de::Error| ConfigError::Toml {
        path: path.to_string(),
        message: e.to_string().trim_end().to_string(),
    })?;
    if let Some(k) = root.keys().find(|k| !SECTIONS.contains(&k.as_str())) {
        return Err(ConfigError::Key {
            path: path.to_string(),
            source: KeyError::new(
                k.clone(),
                format!("unknown section (expected one of: {})", SECTIONS.join(", ")),
            ),
        });
    }
    Ok(root)
}

impl Config {
    /// Reads and validates a configuration file.
    pub fn from_file(path: &Path) -> Result<Config, ConfigError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|source| ConfigError::Io { path: name.clone(), source })?;
        Config::from_toml_str(&text, &name)
    }

    /// Reads only the feature sections (`[surf]`, `[saliency]` and their trackers) of a
    /// configuration file, for tools that run a detector alone (`pmslam features`): the other
    /// sections may be absent and are not checked, but an unknown section is refused.
    pub fn features_from_file(path: &Path) -> Result<FeaturesConfig, ConfigError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|source| ConfigError::Io { path: name.clone(), source })?;
        let root = sections(&text, &name)?;
        FeaturesConfig::from_root(&root).map_err(|source| ConfigError::Key { path: name, source })
    }

    /// Parses and validates configuration text; `path` names it in errors.
    pub fn from_toml_str(text: &str, path: &str) -> Result<Config, ConfigError> {
        let root = sections(text, path)?;
        let key = |source: KeyError| ConfigError::Key { path: path.to_string(), source };

        let cam = Section::of(&root, "camera").map_err(key)?;
        cam.only(&CAMERA_KEYS).map_err(key)?;
        let d = CameraParams::PAPER;
        let px = |k: &str, default: u32| -> Result<u32, KeyError> {
            let v = cam.usize_or(k, default as usize)?;
            u32::try_from(v).map_err(|_| KeyError::new(cam.key_path(k), format!("too large: {v}")))
        };
        let camera = CameraParams {
            height_m: cam.f64_or("height_m", d.height_m).map_err(key)?,
            pitch_deg: cam.f64_or("pitch_deg", d.pitch_deg).map_err(key)?,
            hfov_deg: cam.f64_or("hfov_deg", d.hfov_deg).map_err(key)?,
            vfov_deg: cam.f64_or("vfov_deg", d.vfov_deg).map_err(key)?,
            width_px: px("width_px", d.width_px).map_err(key)?,
            height_px: px("height_px", d.height_px).map_err(key)?,
            mount_x_m: cam.f64_or("mount_x_m", d.mount_x_m).map_err(key)?,
            mount_y_m: cam.f64_or("mount_y_m", d.mount_y_m).map_err(key)?,
        };
        Camera::new(camera)
            .map_err(|source| ConfigError::Camera { path: path.to_string(), source })?;

        let meas = Section::of(&root, "measurement").map_err(key)?;
        meas.only(&["pixel_sigma_px", "ground_sigma_m"]).map_err(key)?;
        let pixel_sigma_px = meas.positive("pixel_sigma_px", 1.0).map_err(key)?;
        let ground_sigma_m = meas.f64_in("ground_sigma_m", 0.0, 0.0, 10.0, false).map_err(key)?;

        let features = FeaturesConfig::from_root(&root).map_err(key)?;
        let ekf = Self::ekf(&root).map_err(key)?;
        ekf.validate().map_err(|source| ConfigError::Ekf { path: path.to_string(), source })?;

        let fis_table = match root.get("fis") {
            Some(toml::Value::Table(t)) => t,
            Some(_) => return Err(key(KeyError::new("fis", "expected a table"))),
            None => return Err(key(KeyError::new("fis", "missing section: the fuzzy system"))),
        };
        let fis_err = |source| ConfigError::Fis { path: path.to_string(), source };
        let fis =
            EngineDef::from_toml_table(fis_table).map_err(|e| fis_err(e.in_section("fis")))?;
        let engine = Engine::new(fis.clone()).map_err(|e| fis_err(e.in_section("fis")))?;
        if engine.num_inputs() != 2 || engine.num_outputs() < 1 {
            return Err(key(KeyError::new(
                "fis",
                format!(
                    "the reconfigurator needs 2 inputs (time, error) and an output, found {} inputs and {} outputs",
                    engine.num_inputs(),
                    engine.num_outputs()
                ),
            )));
        }

        let rc = Section::of(&root, "reconf").map_err(key)?;
        rc.only(&["order", "threshold", "min_dwell_frames", "recover_above"]).map_err(key)?;
        let order = rc.strings_or("order", &FEATURE_CONFIGURATIONS).map_err(key)?;
        if order.is_empty() {
            return Err(key(KeyError::new(
                "reconf.order",
                "the list of feature configurations is empty",
            )));
        }
        for (i, name) in order.iter().enumerate() {
            if !FEATURE_CONFIGURATIONS.contains(&name.as_str()) {
                return Err(key(KeyError::new(
                    format!("reconf.order[{i}]"),
                    format!(
                        "unknown feature configuration `{name}` (known: {})",
                        FEATURE_CONFIGURATIONS.join(", ")
                    ),
                )));
            }
            if order[..i].contains(name) {
                return Err(key(KeyError::new(
                    format!("reconf.order[{i}]"),
                    format!("`{name}` appears twice"),
                )));
            }
        }
        let out = &fis.outputs[0];
        let threshold = rc.f64_in("threshold", 0.5, out.min, out.max, false).map_err(key)?;
        let recover_above = rc.f64_opt("recover_above").map_err(key)?;
        if let Some(r) = recover_above
            && r <= threshold
        {
            return Err(key(KeyError::new(
                "reconf.recover_above",
                format!("must be above reconf.threshold {threshold} (hysteresis), found {r}"),
            )));
        }
        let policy = Policy {
            threshold,
            min_dwell_frames: rc.usize_or("min_dwell_frames", 0).map_err(key)?,
            recover_above,
        };

        let m = Section::of(&root, "metrics").map_err(key)?;
        m.only(&["time_source", "error_source"]).map_err(key)?;
        let time =
            match m.choice("time_source", "measured", &["measured", "modelled"]).map_err(key)? {
                "modelled" => TimeSource::Modelled,
                _ => TimeSource::Measured,
            };
        let error = match m
            .choice("error_source", "ground_truth", &["ground_truth", "covariance", "innovation"])
            .map_err(key)?
        {
            "covariance" => ErrorSource::Covariance,
            "innovation" => ErrorSource::Innovation,
            _ => ErrorSource::GroundTruth,
        };

        Ok(Config {
            camera,
            pixel_sigma_px,
            ground_sigma_m,
            features,
            ekf,
            fis,
            reconf: ReconfConfig { order, policy },
            metrics: MetricsConfig { time, error },
        })
    }

    fn ekf(root: &toml::Table) -> Result<EkfConfig, KeyError> {
        let s = Section::of(root, "ekf")?;
        s.only(&[
            "gate",
            "gate_nis",
            "prune_unseen_frames",
            "max_landmarks",
            "trans_var_per_m2",
            "trans_var_per_rad2",
            "rot_var_per_rad2",
            "rot_var_per_m2",
            "trans_floor_m2",
            "rot_floor_rad2",
        ])?;
        let d = EkfConfig::default();
        let n = OdometryNoise::default();
        let gate = s.bool_or("gate", true)?;
        let gate_nis =
            s.positive("gate_nis", d.gate_nis.unwrap_or(crate::ekf::GATE_CHI2_95_2DOF))?;
        let prune_unseen = s.usize_opt("prune_unseen_frames")?;
        if prune_unseen == Some(0) {
            return Err(KeyError::new(
                s.key_path("prune_unseen_frames"),
                "must be at least 1 (omit it to keep every landmark)",
            ));
        }
        let max_landmarks = s.usize_opt("max_landmarks")?;
        if max_landmarks == Some(0) {
            return Err(KeyError::new(
                s.key_path("max_landmarks"),
                "must be at least 1 (omit it for no cap)",
            ));
        }
        let nonneg = |k: &str, default: f64| -> Result<f64, KeyError> {
            let v = s.f64_or(k, default)?;
            if v < 0.0 {
                return Err(KeyError::new(s.key_path(k), format!("must be >= 0, found {v}")));
            }
            Ok(v)
        };
        Ok(EkfConfig {
            odometry_noise: OdometryNoise {
                trans_var_per_m2: nonneg("trans_var_per_m2", n.trans_var_per_m2)?,
                trans_var_per_rad2: nonneg("trans_var_per_rad2", n.trans_var_per_rad2)?,
                rot_var_per_rad2: nonneg("rot_var_per_rad2", n.rot_var_per_rad2)?,
                rot_var_per_m2: nonneg("rot_var_per_m2", n.rot_var_per_m2)?,
                trans_floor_m2: nonneg("trans_floor_m2", n.trans_floor_m2)?,
                rot_floor_rad2: nonneg("rot_floor_rad2", n.rot_floor_rad2)?,
            },
            gate_nis: gate.then_some(gate_nis),
            prune: PrunePolicy { max_unseen_frames: prune_unseen.map(|v| v as u64), max_landmarks },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn default_text() -> String {
        std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/default.toml"),
        )
        .unwrap()
    }

    #[test]
    fn the_default_config_is_the_paper() {
        let c = Config::from_toml_str(&default_text(), "default.toml").unwrap();
        assert_eq!(c.camera, CameraParams::PAPER);
        assert_eq!(c.reconf.order, vec!["surf", "saliency"]);
        assert_eq!(c.fis.inputs, EngineDef::paper().inputs);
        // The values the file shows for the feature sections are the code's defaults.
        assert_eq!(c.features, FeaturesConfig::default());
        assert_eq!(
            c.metrics,
            MetricsConfig { time: TimeSource::Measured, error: ErrorSource::GroundTruth }
        );
    }

    /// The default config with `from` replaced by `to` must be refused with `expected` in the
    /// message.
    fn refused(from: &str, to: &str, expected: &str) {
        let text = default_text();
        assert!(text.contains(from), "case does not apply: {from}");
        let e =
            Config::from_toml_str(&text.replacen(from, to, 1), "c.toml").unwrap_err().to_string();
        assert!(e.contains(expected), "{from} -> {to}\n  got: {e}\n  expected: {expected}");
    }

    #[test]
    fn bad_configs_are_refused_with_the_key() {
        refused(
            "{ name = \"low\", falling = [0.05, 0.25] }",
            "{ name = \"low\", falling = [0.25, 0.05] }",
            "c.toml: fis.input[time].terms[low].falling: needs start < end, found start 0.25 >= end 0.05",
        );
        refused("height_m = 2.0", "height_m = -2.0", "c.toml: camera.height_m");
        refused("height_m = 2.0", "heigth_m = 2.0", "c.toml: camera.heigth_m: unknown key");
        refused(
            "[camera]",
            "[reconf]\norder = []\n[camera]",
            "c.toml: reconf.order: the list of feature configurations is empty",
        );
        refused(
            "[camera]",
            "[reconf]\norder = [\"orb\"]\n[camera]",
            "reconf.order[0]: unknown feature configuration `orb`",
        );
        refused(
            "[camera]",
            "[reconf]\nthreshold = 1.5\n[camera]",
            "reconf.threshold: must be in [0, 1], found 1.5",
        );
        refused(
            "[camera]",
            "[reconf]\nrecover_above = 0.2\n[camera]",
            "reconf.recover_above: must be above reconf.threshold 0.5",
        );
        refused(
            "[camera]",
            "[metrics]\ntime_source = \"cpu\"\n[camera]",
            "metrics.time_source: unknown value `cpu`",
        );
        refused("[camera]", "[ekf]\ngate_nis = 0\n[camera]", "ekf.gate_nis: must be > 0, found 0");
        refused(
            "[camera]",
            "[ekf]\nprune_unseen_frames = 0\n[camera]",
            "ekf.prune_unseen_frames: must be at least 1",
        );
        refused("[camera]", "[cammera]\n[camera]", "c.toml: cammera: unknown section");
        refused(
            "pixel_sigma_px = 1.0",
            "pixel_sigma_px = 0",
            "measurement.pixel_sigma_px: must be > 0",
        );
        refused(
            "ground_sigma_m = 0.05",
            "ground_sigma_m = -1",
            "measurement.ground_sigma_m: must be in [0, 10], found -1",
        );
        refused("[fis]", "[fiss]", "fiss: unknown section");
    }
}
