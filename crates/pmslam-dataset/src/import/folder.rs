//! `pmslam import folder SRC`: a plain folder, for any sequence that is not one of the
//! published datasets.
//!
//! - `SRC/images/`: the frames, every (non-hidden) file in name order, PNG, JPEG or PGM/PPM,
//!   all of one size;
//! - `SRC/odometry.tum`: the odometry, one TUM row per frame, in the frames' order;
//! - `SRC/groundtruth.tum` (optional): the true poses, one row per frame;
//! - `SRC/camera.toml`: a `[camera]` section with the camera's keys (`width_px` and
//!   `height_px` may be left out: the frames give them).
//!
//! The TUM files are copied unchanged (their own precision kept), so the trajectories read
//! back bit for bit.

use std::path::Path;

use super::camera::{CameraDraft, CameraSource, finish};
use super::draft::{Draft, ImportOptions, Poses, absolute, files_in, frame_size};
use super::error::ImportError;
use crate::{Source, read_text, tum};

/// The folder's frames.
pub(crate) const IMAGES_DIR: &str = "images";
/// The folder's camera.
pub(crate) const CAMERA_FILE: &str = "camera.toml";

/// A TUM file of the folder with `frames` rows, as text.
fn pose_file(path: &Path, frames: usize) -> Result<Poses, ImportError> {
    let text = read_text(path)?;
    let poses = tum::parse(&text, path)?;
    tum::check_increasing(&text, &poses, path)?;
    if poses.len() != frames {
        return Err(ImportError::file(
            path,
            format!(
                "{} rows, but {IMAGES_DIR}/ holds {frames} frames: expected one row per frame, in the frames' name order",
                poses.len()
            ),
        ));
    }
    Ok(Poses::Text { text, origin: path.to_path_buf() })
}

/// Reads the folder `src`.
pub(crate) fn read(src: &Path, options: &ImportOptions) -> Result<Draft, ImportError> {
    let images = src.join(IMAGES_DIR);
    let expected = "a folder of frames (PNG, JPEG or PGM/PPM), taken in name order";
    let frames = files_in(&images, expected)?;
    if frames.is_empty() {
        return Err(ImportError::file(&images, format!("no frames: expected {expected}")));
    }
    let frames = frames.iter().map(|f| absolute(f)).collect::<Result<Vec<_>, _>>()?;
    let odometry = pose_file(&src.join(crate::manifest::ODOMETRY_FILE), frames.len())?;
    let truth_path = src.join(crate::manifest::GROUND_TRUTH_FILE);
    let ground_truth =
        if truth_path.exists() { Some(pose_file(&truth_path, frames.len())?) } else { None };
    let camera_path = src.join(CAMERA_FILE);
    if !camera_path.is_file() {
        return Err(ImportError::file(
            &camera_path,
            "missing: expected a [camera] section with the camera's keys (docs/dataset-format.md)",
        ));
    }
    let file = CameraSource::read(&camera_path)?;
    let given = options.camera.as_deref().map(CameraSource::read).transpose()?;
    let draft = CameraDraft {
        origin: "the folder's camera".into(),
        unknown_because: format!("{} does not give it.", camera_path.display()),
        ..CameraDraft::default()
    };
    let files: Vec<&CameraSource> = std::iter::once(&file).chain(given.as_ref()).collect();
    let (camera, origin) = finish(&draft, &files, frame_size(&frames[0])?)?;
    let source = Source {
        dataset: Some("a folder of frames with its odometry".into()),
        frames: Some(format!("the {} files of {IMAGES_DIR}/, in name order", frames.len())),
        odometry: Some("odometry.tum, copied unchanged".into()),
        ground_truth: ground_truth.as_ref().map(|_| "groundtruth.tum, copied unchanged".into()),
        camera: Some(origin),
        ..Source::default()
    };
    Ok(Draft { frames, odometry, ground_truth, camera, source })
}
