//! The one configuration of a run, parsed once into validated objects.
//!
//! Sections (every key optional; `configs/default.toml` lists each with its default and why):
//! `[camera]` (optional: the dataset owns the camera, see below), `[measurement]`, `[surf]`
//! and `[saliency]` with their `tracker` tables (see [`features`]), `[ekf]`, `[fis]` (a
//! `fuzzy-mamdani` engine), `[reconf]` (the ladder of feature configurations and the policy),
//! `[rung.NAME]` (named feature configurations for the ladder, see [`rungs`]) and
//! `[metrics]`.
//!
//! Reading is serde with `deny_unknown_fields` throughout; every value is then checked once, by
//! the crate that owns it (`Camera`, `MeasurementNoise`, `EkfConfig`, `Engine`, `Policy`, the
//! feature parameters), and [`Config`] holds the validated objects. Every error names the
//! file, the line and column, and the key path: `c.toml:12:1: ekf.gate_nis: must be finite and
//! > 0, found 0`.
//!
//! Files can be layered ([`Config::from_layers`]): a later file overrides an earlier one table
//! by table and key by key (a fixture's `config.toml` over a run configuration). An error is
//! placed in the topmost file that sets the key.
//!
//! The camera: a dataset's manifest holds its camera, and the pipeline uses that one. A run
//! configuration may still hold `[camera]`, as an assertion: when it differs from the
//! dataset's, the run is refused with an error naming both files.

pub mod features;
pub mod rungs;
mod sections;
mod values;

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::dataset::toml_file::{Document, TomlError};
use crate::depth::{Camera, MeasurementNoise};
use crate::ekf::EkfConfig;
use crate::error::Error;
pub use crate::features::FeatureKind;
use crate::fuzzy::{Engine, EngineDef};
use crate::reconf::Reconfigurator;
pub use features::FeaturesConfig;
pub use rungs::Rung;
pub use sections::{ErrorSource, MetricsConfig, ReconfConfig, TimeSource, TimeUnit};
use values::KeyError;

/// The text of `configs/default.toml`: every section and key with its default and the reason
/// for it. [`Config::default`] equals it (a test holds them together).
pub const DEFAULT_TOML: &str = include_str!("../../../../configs/default.toml");

/// `[camera]` of a run configuration: what the dataset's camera must be.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraAssertion {
    /// The camera the configuration expects.
    pub camera: Camera,
    /// The file that set it.
    pub origin: String,
}

/// A whole, validated configuration. [`Config::default`] is `configs/default.toml`: the
/// paper's setup.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// The camera the configuration expects, when it sets `[camera]` (the dataset's camera is
    /// the one used; see the module docs).
    pub camera: Option<CameraAssertion>,
    /// Pixel noise of a tracked feature and the height of features off the flat ground
    /// (`[measurement]`).
    pub measurement: MeasurementNoise,
    /// The feature configurations' tuning (`[surf]`, `[saliency]` and their trackers).
    pub features: FeaturesConfig,
    /// The filter (`[ekf]`).
    pub ekf: EkfConfig,
    /// The fuzzy engine (`[fis]`).
    pub fis: Engine,
    /// The ladder and the reconfiguration policy (`[reconf]`).
    pub reconf: ReconfConfig,
    /// The named feature configurations (`[rung.NAME]`), in name order, each resolved over
    /// `features`.
    pub rungs: Vec<Rung>,
    /// The sources of the FIS inputs (`[metrics]`).
    pub metrics: MetricsConfig,
}

/// Pixel noise of the paper's setup, px, and the height noise of features off the plane, m
/// (the values of `configs/default.toml`).
const DEFAULT_PIXEL_SIGMA_PX: f64 = 1.0;
const DEFAULT_GROUND_SIGMA_M: f64 = 0.05;
/// Ground points further than this are not measured (see `MeasurementNoise`), m.
const DEFAULT_MAX_RANGE_M: f64 = 30.0;
/// The name of the default FIS: the paper's engine (`EngineDef::paper`).
const DEFAULT_FIS_NAME: &str = "pmslam-confidence";

impl Default for Config {
    fn default() -> Self {
        let measurement = MeasurementNoise::new(
            DEFAULT_PIXEL_SIGMA_PX,
            DEFAULT_GROUND_SIGMA_M,
            DEFAULT_MAX_RANGE_M,
        );
        let mut def = EngineDef::paper();
        def.name = DEFAULT_FIS_NAME.into();
        let fis = Engine::new(def);
        match (measurement, fis) {
            (Ok(measurement), Ok(fis)) => Config {
                camera: None,
                measurement,
                features: FeaturesConfig::default(),
                ekf: EkfConfig::default(),
                fis,
                reconf: ReconfConfig::default(),
                rungs: rungs::defaults(&FeaturesConfig::default()),
                metrics: MetricsConfig::default(),
            },
            // Constants in range, and the paper's engine (tested in fuzzy-mamdani).
            _ => unreachable!("the default configuration is valid"),
        }
    }
}

/// One file as written: every section optional.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    camera: Option<Camera>,
    #[serde(default)]
    measurement: sections::MeasurementSection,
    #[serde(default)]
    surf: features::SurfSection,
    #[serde(default)]
    saliency: features::SaliencySection,
    #[serde(default)]
    ekf: sections::EkfSection,
    fis: Option<toml::Table>,
    #[serde(default)]
    reconf: sections::ReconfSection,
    #[serde(default)]
    metrics: sections::MetricsSection,
    #[serde(default)]
    rung: BTreeMap<String, rungs::RungSection>,
}

impl ConfigFile {
    /// The file applied over `base`, every value validated by its owner.
    fn apply(&self, base: &Config) -> Result<Config, KeyError> {
        let (surf, surf_tracker) =
            self.surf.apply(&base.features.surf, &base.features.surf_tracker)?;
        let (saliency, saliency_tracker) =
            self.saliency.apply(&base.features.saliency, &base.features.saliency_tracker)?;
        let fis = match &self.fis {
            None => base.fis.clone(),
            Some(table) => {
                let def = EngineDef::from_toml_table(table)
                    .map_err(|e| KeyError::from_message(e.in_section("fis")))?;
                let engine =
                    Engine::new(def).map_err(|e| KeyError::from_message(e.in_section("fis")))?;
                Reconfigurator::check_engine(&engine).map_err(KeyError::from_message)?;
                engine
            }
        };
        let out = &fis.definition().outputs[0];
        let range = [out.min, out.max];
        let features = FeaturesConfig {
            surf,
            surf_tracker,
            saliency,
            saliency_tracker,
            kernels: base.features.kernels,
        };
        let reconf = self.reconf.apply(&base.reconf, range)?;
        let rungs = rungs::resolve(&self.rung, &features)?;
        rungs::ladder(&reconf.order, &rungs, &features)?;
        Ok(Config {
            camera: base.camera.clone(),
            measurement: self.measurement.apply(&base.measurement)?,
            features,
            ekf: self.ekf.apply(&base.ekf)?,
            reconf,
            rungs,
            metrics: self.metrics.apply(&base.metrics),
            fis,
        })
    }
}

/// Merges `over` into `base`, table by table (values of `over` win).
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

impl Config {
    /// The ladder `reconf.order` names, richest first: `surf` and `saliency` from
    /// `features`, any other name from `rungs`.
    ///
    /// # Errors
    /// [`Error::Stages`] for a name that is neither (a configuration read from a file is
    /// checked at load; this catches an `order` set in code).
    pub fn ladder(&self) -> crate::Result<Vec<Rung>> {
        rungs::ladder(&self.reconf.order, &self.rungs, &self.features)
            .map_err(|e| Error::Stages(e.message))
    }

    /// Reads and validates a configuration file.
    ///
    /// # Errors
    /// [`Error::Config`] naming the file, the line and the key ([`Error::Io`] for a file that cannot be read).
    pub fn from_file(path: &Path) -> crate::Result<Config> {
        Config::from_files(&[path])
    }

    /// Reads configuration files, each overriding the ones before it.
    ///
    /// # Errors
    /// As [`Config::from_file`].
    pub fn from_files(paths: &[&Path]) -> crate::Result<Config> {
        let texts = paths
            .iter()
            .map(|p| {
                crate::dataset::read_text(p)
                    .map(|t| (t, p.display().to_string()))
                    .map_err(Error::from)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let layers: Vec<(&str, &str)> =
            texts.iter().map(|(t, o)| (t.as_str(), o.as_str())).collect();
        Config::from_layers(&layers)
    }

    /// Parses and validates configuration text; `origin` names it in errors.
    ///
    /// # Errors
    /// As [`Config::from_file`].
    pub fn from_toml_str(text: &str, origin: &str) -> crate::Result<Config> {
        Config::from_layers(&[(text, origin)])
    }

    /// Layers of `(text, origin)` over the defaults, each overriding the ones before it.
    ///
    /// # Errors
    /// [`Error::Config`] placed in the topmost layer that sets the key concerned.
    pub fn from_layers(layers: &[(&str, &str)]) -> crate::Result<Config> {
        let docs = layers
            .iter()
            .map(|(text, origin)| Document::parse(text, origin))
            .collect::<Result<Vec<_>, _>>()?;
        // Unknown keys and wrong types, each in its own file.
        let files =
            docs.iter().map(Document::deserialize::<ConfigFile>).collect::<Result<Vec<_>, _>>()?;
        // The built-in rungs under every file, so a file may retune them key by key.
        let mut merged = rungs::default_table();
        for (text, _) in layers {
            // Parsed once already, so this cannot fail; a failure would surface below.
            if let Ok(table) = text.strip_prefix('\u{feff}').unwrap_or(text).parse::<toml::Table>()
            {
                merge(&mut merged, table);
            }
        }
        let file: ConfigFile =
            toml::Value::Table(merged).try_into().map_err(|e: toml::de::Error| {
                let origin = layers.last().map_or("", |l| l.1);
                TomlError {
                    origin: origin.into(),
                    line: None,
                    column: None,
                    path: String::new(),
                    message: e.message().to_string(),
                }
            })?;
        let locate = |e: KeyError| -> Error {
            let key = e.path.split('[').next().unwrap_or(&e.path);
            let doc = docs.iter().rev().find(|d| d.contains(key)).or(docs.last());
            match doc {
                Some(d) => d.error_at(&e.path, &e.message).into(),
                None => TomlError {
                    origin: String::new(),
                    line: None,
                    column: None,
                    path: e.path,
                    message: e.message,
                }
                .into(),
            }
        };
        let mut config = file.apply(&Config::default()).map_err(locate)?;
        // The camera assertion names the topmost file that sets it.
        config.camera = files.iter().zip(&docs).rev().find_map(|(f, d)| {
            f.camera.map(|camera| CameraAssertion { camera, origin: d.origin().to_string() })
        });
        Ok(config)
    }

    /// The camera to run with: the dataset's, after checking it against the configuration's
    /// `[camera]` when there is one.
    ///
    /// # Errors
    /// A message naming both files and the first key that differs.
    pub fn camera_for(&self, dataset: &crate::dataset::Dataset) -> Result<Camera, String> {
        let theirs = *dataset.camera();
        let Some(CameraAssertion { camera, origin }) = &self.camera else { return Ok(theirs) };
        // Compared as the cameras work (focal lengths and principal point, however given),
        // to 1e-9 relative: a calibration written as FOVs and as pinhole intrinsics agree.
        let (a, b) = (camera.params(), theirs.params());
        let ([fa, ga], [fb, gb]) = (camera.focal_px(), theirs.focal_px());
        let ([ca, da], [cb, db]) = (camera.principal_point_px(), theirs.principal_point_px());
        let pairs = [
            ("height_m", a.height_m, b.height_m),
            ("pitch_deg", a.pitch_deg, b.pitch_deg),
            ("roll_deg", a.roll_deg, b.roll_deg),
            ("yaw_deg", a.yaw_deg, b.yaw_deg),
            ("width_px", f64::from(a.width_px), f64::from(b.width_px)),
            ("height_px", f64::from(a.height_px), f64::from(b.height_px)),
            ("fx_px (or hfov_deg)", fa, fb),
            ("fy_px (or vfov_deg)", ga, gb),
            ("cx_px", ca, cb),
            ("cy_px", da, db),
            ("mount_x_m", a.mount_x_m, b.mount_x_m),
            ("mount_y_m", a.mount_y_m, b.mount_y_m),
        ];
        let differ = |x: f64, y: f64| (x - y).abs() > 1e-9 * x.abs().max(y.abs()).max(1.0);
        match pairs.iter().find(|(_, x, y)| differ(*x, *y)) {
            None => Ok(theirs),
            Some((key, x, y)) => Err(format!(
                "{origin} sets camera.{key} = {x}, but the dataset's {} has {y}: the dataset owns the camera (remove [camera] from the configuration, or make it agree)",
                dataset.manifest_path().display()
            )),
        }
    }
}

#[cfg(test)]
mod tests;
