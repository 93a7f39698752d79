//! The manifest, `dataset.toml`: what a dataset folder holds and the camera that took it.

use std::path::{Path, PathBuf};

use pmslam_depth::Camera;
use serde::{Deserialize, Serialize};

/// Name of the manifest inside a dataset folder.
pub const MANIFEST_FILE: &str = "dataset.toml";
/// The `format` value of a manifest.
pub const FORMAT_NAME: &str = "pmslam-dataset";
/// The format version this crate writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// Digits of a frame's file name: `frames/000042.png`.
pub const FRAME_DIGITS: usize = 6;
/// Default folder of the frames.
pub const FRAMES_DIR: &str = "frames";
/// Default file listing the frames of a dataset that does not number them (an imported one).
pub const FRAME_LIST_FILE: &str = "frames.txt";
/// Default file of the commanded odometry (TUM).
pub const ODOMETRY_FILE: &str = "odometry.tum";
/// Default file of the true rover poses (TUM).
pub const GROUND_TRUTH_FILE: &str = "groundtruth.tum";
/// Default file of the boulder truth (CSV).
pub const BOULDERS_FILE: &str = "boulders.csv";

/// The manifest, `dataset.toml`. Unknown keys are refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always [`FORMAT_NAME`].
    pub format: String,
    /// [`FORMAT_VERSION`].
    pub version: u32,
    /// A short name.
    pub name: String,
    /// Number of frames: `<frames_dir>/000000.png` … in order, or the lines of `frame_list`.
    pub frame_count: usize,
    /// Folder of the numbered frames, relative to the dataset folder. Exactly one of
    /// `frames_dir` and `frame_list` is set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames_dir: Option<String>,
    /// A text file (relative to the dataset folder) naming the frames, one path a line, in
    /// order: each path relative to the dataset folder or absolute, the files in any format
    /// the reader takes (PNG, JPEG, PGM/PPM). What `pmslam import` writes, so that a real
    /// traverse's thousands of frames are read where they are instead of copied.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_list: Option<String>,
    /// Width of every frame, pixels.
    pub width_px: u32,
    /// Height of every frame, pixels.
    pub height_px: u32,
    /// Commanded odometry, TUM, one row per frame (its timestamps are the frames').
    pub odometry: String,
    /// True poses, TUM, one row per frame (optional: real data may have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_truth: Option<String>,
    /// Boulder truth, CSV (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boulders: Option<String>,
    /// The camera (the `[camera]` keys of a run configuration), validated on reading: the
    /// dataset owns the camera.
    pub camera: Camera,
    /// Where the data came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<Source>,
}

/// `[source]` of a manifest: provenance. Every key but `generator` is optional; a synthetic
/// dataset sets the recipe's, an imported one (`pmslam import`) the others.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Source {
    /// What produced the folder, e.g. `pmslam-sim 0.1.0` or `pmslam import devon …`.
    pub generator: String,
    /// The render-cache key (hex) of a synthetic dataset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recipe_hash: Option<String>,
    /// The renderer version of a synthetic dataset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub renderer_version: Option<u32>,
    /// The importer that converted a real dataset: `folder`, `devon`, `katwijk` or `madmax`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub importer: Option<String>,
    /// The folder it was imported from (absolute).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_dir: Option<String>,
    /// The dataset and its reference, e.g. `Devon Island rover navigation dataset (Furgale et
    /// al., IJRR 2012)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dataset: Option<String>,
    /// Which frames were taken, from which files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames: Option<String>,
    /// How the odometry was read or made.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub odometry: Option<String>,
    /// How the ground truth was read and converted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_truth: Option<String>,
    /// Where each camera value came from (published, derived, given or assumed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<String>,
    /// Anything else a user of the folder should know (frames dropped, gaps, assumptions).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

impl Manifest {
    /// The path of frame `index` inside the dataset folder `root`, in the numbered layout
    /// (`<frames_dir>/000042.png`, [`FRAMES_DIR`] when `frames_dir` is unset). A manifest with
    /// a `frame_list` names its frames in that file instead:
    /// [`Dataset::frame_path`](crate::Dataset::frame_path) reads it.
    #[must_use]
    pub fn frame_path(&self, root: &Path, index: usize) -> PathBuf {
        root.join(self.frames_dir.as_deref().unwrap_or(FRAMES_DIR)).join(frame_file_name(index))
    }
}

/// `000042.png`.
#[must_use]
pub fn frame_file_name(index: usize) -> String {
    format!("{index:0width$}.png", width = FRAME_DIGITS)
}
