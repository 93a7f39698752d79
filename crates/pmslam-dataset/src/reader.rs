//! [`Dataset`]: an opened dataset folder, frames decoded on demand.

use std::path::{Path, PathBuf};

use image::GrayImage;
use pmslam_depth::Camera;

use crate::manifest::{FORMAT_NAME, FORMAT_VERSION, MANIFEST_FILE, Manifest};
use crate::toml_file::Document;
use crate::truth::{BoulderRecord, read_boulders};
use crate::tum::{self, TumPose};
use crate::{DatasetError, frames};

/// One frame, decoded.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Index in the dataset.
    pub index: usize,
    /// The odometry row's timestamp, seconds.
    pub timestamp_s: f64,
    /// The 8-bit greyscale image.
    pub image: GrayImage,
    /// Commanded odometry at this frame.
    pub odometry: TumPose,
    /// The true pose, if the dataset has ground truth.
    pub ground_truth: Option<TumPose>,
}

/// An opened dataset folder; frames are decoded on demand, so a long run never holds all of
/// them.
#[derive(Debug, Clone)]
pub struct Dataset {
    root: PathBuf,
    manifest: Manifest,
    /// The frames' files when the manifest lists them (`frame_list`), resolved.
    listed: Option<Vec<PathBuf>>,
    odometry: Vec<TumPose>,
    ground_truth: Option<Vec<TumPose>>,
    boulders: Option<Vec<BoulderRecord>>,
}

impl Dataset {
    /// Opens the folder `root`: reads the manifest (its camera validated), the pose and boulder
    /// files, and checks every frame's presence, size and pixel format from its header.
    ///
    /// # Errors
    /// [`DatasetError`] naming the file (and the line, key or frame) of the first problem.
    pub fn open(root: impl AsRef<Path>) -> Result<Self, DatasetError> {
        let root = root.as_ref().to_path_buf();
        let manifest_path = root.join(MANIFEST_FILE);
        let text =
            std::fs::read_to_string(&manifest_path).map_err(DatasetError::io(&manifest_path))?;
        let doc = Document::parse(&text, &manifest_path.display().to_string())?;
        let manifest: Manifest = doc.deserialize()?;
        if manifest.format != FORMAT_NAME {
            let found = crate::toml_file::short(&manifest.format);
            return Err(doc
                .error_at("format", &format!("expected \"{FORMAT_NAME}\", found \"{found}\""))
                .into());
        }
        if manifest.version != FORMAT_VERSION {
            let message = format!("expected {FORMAT_VERSION}, found {}", manifest.version);
            return Err(doc.error_at("version", &message).into());
        }
        let [width, height] = manifest.camera.image_size_px();
        if (width, height) != (manifest.width_px, manifest.height_px) {
            let message = format!(
                "camera.width_px x camera.height_px ({width}x{height}) differ from width_px x height_px ({}x{})",
                manifest.width_px, manifest.height_px
            );
            return Err(doc.error_at("camera.width_px", &message).into());
        }
        let odometry = read_poses(&root.join(&manifest.odometry), manifest.frame_count)?;
        let ground_truth = manifest
            .ground_truth
            .as_ref()
            .map(|f| read_poses(&root.join(f), manifest.frame_count))
            .transpose()?;
        if let (Some(truth), Some(file)) = (&ground_truth, &manifest.ground_truth) {
            check_same_times(&odometry, truth, &root.join(file))?;
        }
        let boulders =
            manifest.boulders.as_ref().map(|f| read_boulders(&root.join(f))).transpose()?;
        let listed = match (&manifest.frames_dir, &manifest.frame_list) {
            (Some(_), None) => None,
            (None, Some(list)) => Some(read_frame_list(&root, list, manifest.frame_count)?),
            (Some(_), Some(_)) => {
                let message = "frames_dir and frame_list are exclusive: the frames are either numbered in a folder or listed in a file";
                return Err(doc.error_at("frame_list", message).into());
            }
            (None, None) => {
                let message = "missing: give frames_dir (the folder of the numbered frames) or frame_list (a file naming them)";
                return Err(doc.error_at("frames_dir", message).into());
            }
        };
        let dataset = Self { root, manifest, listed, odometry, ground_truth, boulders };
        for index in 0..dataset.len() {
            frames::check_header(index, &dataset.frame_path(index), dataset.frame_size())?;
        }
        Ok(dataset)
    }

    /// Number of frames.
    #[must_use]
    pub fn len(&self) -> usize {
        self.odometry.len()
    }

    /// Whether there are no frames.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.odometry.is_empty()
    }

    /// The folder.
    #[must_use]
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The manifest file's path.
    #[must_use]
    pub fn manifest_path(&self) -> PathBuf {
        self.root.join(MANIFEST_FILE)
    }

    /// The manifest.
    #[must_use]
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The camera that took the frames (validated).
    #[must_use]
    pub fn camera(&self) -> &Camera {
        &self.manifest.camera
    }

    /// Commanded odometry, one row per frame.
    #[must_use]
    pub fn odometry(&self) -> &[TumPose] {
        &self.odometry
    }

    /// True poses, one row per frame, if present.
    #[must_use]
    pub fn ground_truth(&self) -> Option<&[TumPose]> {
        self.ground_truth.as_deref()
    }

    /// Boulder truth, if present.
    #[must_use]
    pub fn boulders(&self) -> Option<&[BoulderRecord]> {
        self.boulders.as_deref()
    }

    /// The file of frame `index`: in the numbered layout, or as the frame list names it
    /// (an empty path past the end of a list).
    #[must_use]
    pub fn frame_path(&self, index: usize) -> PathBuf {
        match &self.listed {
            Some(list) => list.get(index).cloned().unwrap_or_default(),
            None => self.manifest.frame_path(&self.root, index),
        }
    }

    fn frame_size(&self) -> (u32, u32) {
        (self.manifest.width_px, self.manifest.height_px)
    }

    /// Decodes frame `index`.
    ///
    /// # Errors
    /// [`DatasetError::FrameIndex`] past the end; a missing, corrupt or wrongly sized frame,
    /// naming it.
    pub fn frame(&self, index: usize) -> Result<Frame, DatasetError> {
        let odometry = *self
            .odometry
            .get(index)
            .ok_or(DatasetError::FrameIndex { index, count: self.len() })?;
        let image = frames::decode(index, &self.frame_path(index), self.frame_size())?;
        Ok(Frame {
            index,
            timestamp_s: odometry.timestamp_s,
            image,
            odometry,
            ground_truth: self.ground_truth.as_ref().and_then(|g| g.get(index).copied()),
        })
    }

    /// Every frame in order, decoded one at a time.
    pub fn frames(&self) -> impl Iterator<Item = Result<Frame, DatasetError>> + '_ {
        (0..self.len()).map(|i| self.frame(i))
    }
}

/// The ground truth's row i belongs to frame i: its timestamp must be the odometry's within
/// half the gap to the nearest neighbouring frame.
fn check_same_times(
    odometry: &[TumPose],
    truth: &[TumPose],
    path: &Path,
) -> Result<(), DatasetError> {
    let text = std::fs::read_to_string(path).map_err(DatasetError::io(path))?;
    for (i, ((line, _), (o, t))) in
        tum::data_rows(&text).zip(odometry.iter().zip(truth)).enumerate()
    {
        let gap = |j: Option<usize>| {
            j.and_then(|j| odometry.get(j)).map(|n| (n.timestamp_s - o.timestamp_s).abs())
        };
        let half = 0.5
            * [gap(i.checked_sub(1)), gap(Some(i + 1))]
                .into_iter()
                .flatten()
                .fold(f64::INFINITY, f64::min);
        if (t.timestamp_s - o.timestamp_s).abs() > half {
            return Err(DatasetError::Row {
                path: path.to_path_buf(),
                line,
                message: format!(
                    "timestamp {} is not frame {i}'s ({} in the odometry): the ground truth must have one row per frame, at the frame's time (within half a frame)",
                    t.timestamp_s, o.timestamp_s
                ),
            });
        }
    }
    Ok(())
}

/// The frame list `list` (relative to `root`): one path a line, relative to `root` or
/// absolute, exactly `expected` of them (the manifest's frame count).
fn read_frame_list(root: &Path, list: &str, expected: usize) -> Result<Vec<PathBuf>, DatasetError> {
    let path = root.join(list);
    let text = std::fs::read_to_string(&path).map_err(DatasetError::io(&path))?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut frames = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            return Err(DatasetError::Row {
                path: path.clone(),
                line: i + 1,
                message: "an empty line: expected one frame's path a line".into(),
            });
        }
        frames.push(root.join(line));
    }
    if frames.len() != expected {
        return Err(DatasetError::RowCount { path, expected, found: frames.len() });
    }
    Ok(frames)
}

/// A TUM file of the dataset: `expected` rows (the manifest's frame count), strictly
/// increasing timestamps.
fn read_poses(path: &Path, expected: usize) -> Result<Vec<TumPose>, DatasetError> {
    let text = std::fs::read_to_string(path).map_err(DatasetError::io(path))?;
    let poses = tum::parse(&text, path)?;
    tum::check_increasing(&text, &poses, path)?;
    if poses.len() != expected {
        return Err(DatasetError::RowCount {
            path: path.to_path_buf(),
            expected,
            found: poses.len(),
        });
    }
    Ok(poses)
}
