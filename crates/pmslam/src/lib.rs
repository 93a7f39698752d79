//! The pmslam facade (work in progress: see issue 7).
//!
//! Re-exports the leaf crates under short names.
#![deny(missing_docs)]

pub use fuzzy_mamdani as fuzzy;
pub use pmslam_depth as depth;
pub use pmslam_ekf as ekf;
pub use pmslam_features as features;
pub use pmslam_reconf as reconf;
pub use pmslam_sim as sim;

pub mod config;
pub mod dataset;
pub mod features_config;
pub mod pipeline;
pub mod replay;
pub mod run;
pub mod stages;
pub mod toml_section;
pub mod trajectory;
