//! [`DatasetWriter`]: writes a dataset folder, the manifest last, so that a folder with a
//! manifest is complete.

use std::fs;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use image::GrayImage;
use pmslam_depth::Camera;

use crate::manifest::{
    BOULDERS_FILE, FORMAT_NAME, FORMAT_VERSION, FRAME_LIST_FILE, FRAMES_DIR, GROUND_TRUTH_FILE,
    MANIFEST_FILE, Manifest, ODOMETRY_FILE, Source,
};
use crate::truth::{BoulderRecord, boulders_csv};
use crate::tum::{self, Precision, TumPose};
use crate::{DatasetError, frames};

/// Writes a dataset folder: frames (from any thread), the pose files, optional truth and other
/// files, then [`DatasetWriter::finish`] writes the manifest.
///
/// ```no_run
/// use pmslam_dataset::{DatasetWriter, TumPose};
/// use pmslam_depth::{Camera, Pose2};
///
/// let mut w = DatasetWriter::create("my-traverse".as_ref(), "my-traverse", Camera::paper())?;
/// let frame = image::GrayImage::new(512, 512);
/// w.write_frame(0, &frame)?;
/// w.write_odometry(&[TumPose::planar(0.0, Pose2::IDENTITY, 0.0)])?;
/// w.finish(None)?;
/// # Ok::<(), pmslam_dataset::DatasetError>(())
/// ```
#[derive(Debug)]
pub struct DatasetWriter {
    dir: PathBuf,
    manifest: Manifest,
}

impl DatasetWriter {
    /// Creates the folder `dir` and its frames folder (existing files are overwritten).
    ///
    /// # Errors
    /// [`DatasetError::Io`] naming the folder.
    pub fn create(dir: &Path, name: &str, camera: Camera) -> Result<Self, DatasetError> {
        let frames = dir.join(FRAMES_DIR);
        fs::create_dir_all(&frames).map_err(DatasetError::io(&frames))?;
        let [width_px, height_px] = camera.image_size_px();
        let manifest = Manifest {
            format: FORMAT_NAME.into(),
            version: FORMAT_VERSION,
            name: name.into(),
            frame_count: 0,
            frames_dir: Some(FRAMES_DIR.into()),
            frame_list: None,
            width_px,
            height_px,
            odometry: ODOMETRY_FILE.into(),
            ground_truth: None,
            boulders: None,
            camera,
            source: None,
        };
        Ok(Self { dir: dir.to_path_buf(), manifest })
    }

    /// The folder being written.
    #[must_use]
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Where frame `index` goes.
    #[must_use]
    pub fn frame_path(&self, index: usize) -> PathBuf {
        self.manifest.frame_path(&self.dir, index)
    }

    /// Writes frame `index` as an 8-bit grey PNG of the camera's size.
    ///
    /// # Errors
    /// [`DatasetError::FrameSize`] for a frame of another size; I/O and encoding errors naming
    /// the file.
    pub fn write_frame(&self, index: usize, image: &GrayImage) -> Result<(), DatasetError> {
        let path = self.frame_path(index);
        let expected = (self.manifest.width_px, self.manifest.height_px);
        if image.dimensions() != expected {
            return Err(DatasetError::FrameSize {
                index,
                path,
                expected,
                found: image.dimensions(),
            });
        }
        frames::save_png(image, &path)
    }

    /// Names the frames instead of numbering them: writes [`FRAME_LIST_FILE`] with one path a
    /// line (absolute, or relative to the dataset folder) and removes the empty frames folder
    /// [`DatasetWriter::create`] made. The reader checks the files when it opens the folder.
    ///
    /// # Errors
    /// [`DatasetError::Encode`] for a path that is not UTF-8 or holds a line break;
    /// [`DatasetError::Io`] naming the file, or the frames folder when it is not empty (frames
    /// were written: a dataset has numbered frames or a list, not both).
    pub fn write_frame_list(&mut self, frames: &[PathBuf]) -> Result<(), DatasetError> {
        let list_path = self.dir.join(FRAME_LIST_FILE);
        let mut text = String::with_capacity(64 * frames.len());
        for frame in frames {
            let line = frame.to_str().filter(|l| !l.contains(['\n', '\r'])).ok_or_else(|| {
                DatasetError::Encode {
                    path: list_path.clone(),
                    message: format!(
                        "{}: a frame list holds UTF-8 paths without line breaks",
                        frame.display()
                    ),
                }
            })?;
            text.push_str(line);
            text.push('\n');
        }
        let frames_dir = self.dir.join(FRAMES_DIR);
        if frames_dir.is_dir() {
            fs::remove_dir(&frames_dir).map_err(DatasetError::io(&frames_dir))?;
        }
        self.write_text(FRAME_LIST_FILE, &text)?;
        self.manifest.frames_dir = None;
        self.manifest.frame_list = Some(FRAME_LIST_FILE.into());
        Ok(())
    }

    /// Writes the commanded odometry, one pose per frame: the number of frames.
    ///
    /// # Errors
    /// I/O errors naming the file.
    pub fn write_odometry(&mut self, poses: &[TumPose]) -> Result<(), DatasetError> {
        let comment = "commanded odometry (planned path): timestamp tx ty tz qx qy qz qw";
        self.write_text(ODOMETRY_FILE, &tum::to_text(Some(comment), poses, Precision::DATASET))?;
        self.manifest.frame_count = poses.len();
        Ok(())
    }

    /// Writes the true poses, one per frame.
    ///
    /// # Errors
    /// I/O errors naming the file.
    pub fn write_ground_truth(&mut self, poses: &[TumPose]) -> Result<(), DatasetError> {
        let comment = "true rover pose: timestamp tx ty tz qx qy qz qw";
        self.write_text(
            GROUND_TRUTH_FILE,
            &tum::to_text(Some(comment), poses, Precision::DATASET),
        )?;
        self.manifest.ground_truth = Some(GROUND_TRUTH_FILE.into());
        Ok(())
    }

    /// Writes a TUM file's text as the commanded odometry, unchanged (its own precision kept:
    /// an imported trajectory reads back bit for bit), after checking it (`origin` names it in
    /// errors): one row per frame, strictly increasing timestamps.
    ///
    /// # Errors
    /// [`DatasetError::Row`] / [`DatasetError::NonMonotonic`] naming `origin` and the line; I/O
    /// errors naming the file.
    pub fn write_odometry_text(&mut self, text: &str, origin: &Path) -> Result<(), DatasetError> {
        let rows = checked_rows(text, origin)?;
        self.write_text(ODOMETRY_FILE, text)?;
        self.manifest.frame_count = rows;
        Ok(())
    }

    /// Writes a TUM file's text as the true poses, unchanged, after checking it as
    /// [`DatasetWriter::write_odometry_text`] does.
    ///
    /// # Errors
    /// As [`DatasetWriter::write_odometry_text`].
    pub fn write_ground_truth_text(
        &mut self,
        text: &str,
        origin: &Path,
    ) -> Result<(), DatasetError> {
        checked_rows(text, origin)?;
        self.write_text(GROUND_TRUTH_FILE, text)?;
        self.manifest.ground_truth = Some(GROUND_TRUTH_FILE.into());
        Ok(())
    }

    /// Writes the boulder truth.
    ///
    /// # Errors
    /// I/O errors naming the file.
    pub fn write_boulders(&mut self, boulders: &[BoulderRecord]) -> Result<(), DatasetError> {
        self.write_text(BOULDERS_FILE, &boulders_csv(boulders))?;
        self.manifest.boulders = Some(BOULDERS_FILE.into());
        Ok(())
    }

    /// Writes another file into the folder (provenance, extra truth), not named by the
    /// manifest.
    ///
    /// # Errors
    /// I/O errors naming the file.
    pub fn write_text(&self, name: &str, text: &str) -> Result<(), DatasetError> {
        let path = self.dir.join(name);
        let file = fs::File::create(&path).map_err(DatasetError::io(&path))?;
        let mut w = BufWriter::new(file);
        w.write_all(text.as_bytes()).and_then(|()| w.flush()).map_err(DatasetError::io(&path))
    }

    /// Writes the manifest, with `source` as its provenance: the folder is complete. Returns
    /// the folder.
    ///
    /// # Errors
    /// I/O errors naming the file.
    pub fn finish(mut self, source: Option<Source>) -> Result<PathBuf, DatasetError> {
        self.manifest.source = source;
        let path = self.dir.join(MANIFEST_FILE);
        let text = toml::to_string(&self.manifest)
            .map_err(|e| DatasetError::Encode { path: path.clone(), message: e.to_string() })?;
        self.write_text(
            MANIFEST_FILE,
            &format!("# pmslam dataset: see docs/dataset-format.md\n{text}"),
        )?;
        Ok(self.dir)
    }
}

/// The number of rows of TUM text, checked (fields, finite numbers, unit quaternions,
/// strictly increasing timestamps); `origin` names it in errors.
fn checked_rows(text: &str, origin: &Path) -> Result<usize, DatasetError> {
    let poses = tum::parse(text, origin)?;
    tum::check_increasing(text, &poses, origin)?;
    Ok(poses.len())
}
