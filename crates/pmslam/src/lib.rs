//! The pmslam facade: reconfigurable planetary monocular SLAM (Shaukat, Bajpai and Gao,
//! *Reconfigurable SLAM utilising fuzzy reasoning*) from one configuration file.
//!
//! - [`config::Config`]: the whole TOML file (`configs/default.toml` is the paper's), with
//!   every section's keys and ranges checked before any frame is read.
//! - [`dataset::Dataset`]: a sequence folder (`docs/dataset-format.md`), frames loaded lazily,
//!   errors naming the file and the frame.
//! - [`pipeline::Pipeline`]: one frame at a time, features → Direct Depth → EKF → α, β → the
//!   fuzzy confidence → the next frame's feature configuration; [`run::run_dataset`] runs a
//!   whole dataset writing its outputs as it goes and returns a [`run::RunReport`].
//! - [`replay`]: the paper's experiment on a fixture (three variants) and the regression
//!   comparison; [`signals`] (how the online error signals track the true error) and
//!   [`calibrate`] (the modelled computation time fitted to the measured one).
//! - [`export`]: SURF keypoints and descriptors or saliency blobs of single images, in the
//!   CSV formats the peers' repeatability harness scores (`pmslam features`).
//! - The leaf crates, re-exported: [`fuzzy`], [`depth`], [`ekf`], [`features`], [`reconf`],
//!   [`sim`].
//!
//! ```no_run
//! use std::path::Path;
//! use pmslam::{config::Config, dataset::Dataset, pipeline::{CostModel, Pipeline}, run};
//!
//! let config = Config::from_file(Path::new("configs/default.toml"))?;
//! let dataset = Dataset::open(Path::new("my-traverse"))?;
//! let mut cfg = config.clone();
//! cfg.camera = dataset.camera_params();
//! let stages = pmslam::stages::build(&cfg.reconf.order, &cfg.features)?;
//! let start = run::pose_of(&dataset.odometry()[0]);
//! let mut pipeline = Pipeline::new(&cfg, stages, start, CostModel::default())?;
//! let (report, _records) = run::run_dataset(&mut pipeline, &dataset, Path::new("out"), |_, _| {})?;
//! println!("switched after {:?}, ATE {:?}", report.switch_frame, report.ate_aligned);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub use fuzzy_mamdani as fuzzy;
pub use pmslam_depth as depth;
pub use pmslam_ekf as ekf;
pub use pmslam_features as features;
pub use pmslam_reconf as reconf;
pub use pmslam_sim as sim;

pub mod calibrate;
pub mod config;
pub mod dataset;
pub mod export;
pub mod features_config;
pub mod pipeline;
pub mod replay;
pub mod run;
pub mod signals;
pub mod stages;
pub mod toml_section;
pub mod trajectory;
