//! Dataset folders on disk: the loader for the format in `docs/dataset-format.md` (written by
//! `pmslam_sim::dataset::write_dataset`, or by a converter from a real rover dataset).
//!
//! [`Dataset::open`] reads the manifest, the odometry, the optional ground truth and boulder
//! truth, and checks that every frame exists with the right size and pixel format (PNG headers
//! only); [`Dataset::frame`] decodes one frame at a time, so a long run never holds all frames.
//! Every error names the file, and the line for text files.

use std::fs;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use image::codecs::png::PngDecoder;
use image::{ColorType, DynamicImage, GrayImage, ImageDecoder};
use pmslam_depth::CameraParams;
use pmslam_sim::Boulder;
use pmslam_sim::dataset::{BOULDERS_HEADER, FORMAT_NAME, FORMAT_VERSION, MANIFEST_FILE, Manifest};

/// Everything that can be wrong with a dataset folder. Each message names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DatasetError {
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The manifest is not valid TOML, has an unknown key or a bad value.
    #[error("{}: {message}", path.display())]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A frame file named by the manifest does not exist.
    #[error("frame {index} ({}): missing", path.display())]
    MissingFrame {
        /// Frame index.
        index: usize,
        /// The expected file.
        path: PathBuf,
    },
    /// A frame has a different size from the manifest's.
    #[error("frame {index} ({}): expected {}x{}, found {}x{}", path.display(), expected.0, expected.1, found.0, found.1)]
    FrameSize {
        /// Frame index.
        index: usize,
        /// The file.
        path: PathBuf,
        /// Width and height from the manifest.
        expected: (u32, u32),
        /// Width and height of the image.
        found: (u32, u32),
    },
    /// A frame is not 8-bit greyscale.
    #[error("frame {index} ({}): expected 8-bit greyscale, found {found}", path.display())]
    FrameFormat {
        /// Frame index.
        index: usize,
        /// The file.
        path: PathBuf,
        /// The image's colour type.
        found: String,
    },
    /// A frame is not a readable PNG (corrupt or truncated).
    #[error("frame {index} ({}): not a valid PNG: {message}", path.display())]
    Png {
        /// Frame index.
        index: usize,
        /// The file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// A row of a TUM or CSV file that does not parse.
    #[error("{}:{line}: {message}", path.display())]
    Row {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A timestamp that does not increase.
    #[error("{}:{line}: timestamp {found} does not increase (previous {previous})", path.display())]
    NonMonotonic {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// The previous row's timestamp.
        previous: f64,
        /// This row's timestamp.
        found: f64,
    },
    /// A pose file with a row count different from the number of frames.
    #[error("{}: {found} rows, but the manifest has {expected} frames", path.display())]
    RowCount {
        /// The file.
        path: PathBuf,
        /// `frame_count` from the manifest.
        expected: usize,
        /// Rows in the file.
        found: usize,
    },
    /// A frame index past the end.
    #[error("frame {index}: the dataset has {count} frames")]
    FrameIndex {
        /// The index asked for.
        index: usize,
        /// The number of frames.
        count: usize,
    },
}

/// A pose row of a TUM file: `timestamp tx ty tz qx qy qz qw`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TumPose {
    /// Seconds.
    pub timestamp_s: f64,
    /// World-frame position, metres.
    pub position_m: [f64; 3],
    /// Orientation quaternion `[qx, qy, qz, qw]`.
    pub orientation_xyzw: [f64; 4],
}

impl TumPose {
    /// Heading (yaw about z, counter-clockwise from the world x axis), radians.
    pub fn yaw_rad(&self) -> f64 {
        let [x, y, z, w] = self.orientation_xyzw;
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }
}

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

/// An opened dataset folder; frames are decoded on demand.
#[derive(Debug, Clone)]
pub struct Dataset {
    root: PathBuf,
    manifest: Manifest,
    odometry: Vec<TumPose>,
    ground_truth: Option<Vec<TumPose>>,
    boulders: Option<Vec<Boulder>>,
}

impl Dataset {
    /// Opens the folder `root`: parses the manifest and the pose and boulder files, and checks
    /// every frame's presence, size and pixel format from its PNG header.
    pub fn open(root: impl AsRef<Path>) -> Result<Self, DatasetError> {
        let root = root.as_ref().to_path_buf();
        let manifest_path = root.join(MANIFEST_FILE);
        let text = read_text(&manifest_path)?;
        let manifest: Manifest = toml::from_str(&text).map_err(|e| DatasetError::Manifest {
            path: manifest_path.clone(),
            message: e.to_string().trim().replace('\n', " "),
        })?;
        let bad = |message: String| DatasetError::Manifest { path: manifest_path.clone(), message };
        if manifest.format != FORMAT_NAME {
            return Err(bad(format!(
                "format: expected \"{FORMAT_NAME}\", found \"{}\"",
                manifest.format
            )));
        }
        if manifest.version != FORMAT_VERSION {
            return Err(bad(format!(
                "version: expected {FORMAT_VERSION}, found {}",
                manifest.version
            )));
        }
        if manifest.camera.width_px != manifest.width_px
            || manifest.camera.height_px != manifest.height_px
        {
            return Err(bad(format!(
                "camera.width_px x camera.height_px ({}x{}) differ from width_px x height_px ({}x{})",
                manifest.camera.width_px,
                manifest.camera.height_px,
                manifest.width_px,
                manifest.height_px
            )));
        }
        let odometry = read_tum(&root.join(&manifest.odometry), manifest.frame_count)?;
        let ground_truth = manifest
            .ground_truth
            .as_ref()
            .map(|f| read_tum(&root.join(f), manifest.frame_count))
            .transpose()?;
        let boulders =
            manifest.boulders.as_ref().map(|f| read_boulders(&root.join(f))).transpose()?;
        let dataset = Self { root, manifest, odometry, ground_truth, boulders };
        for index in 0..dataset.len() {
            dataset.check_header(index)?;
        }
        Ok(dataset)
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.manifest.frame_count
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The camera, as `pmslam-depth` parameters (validate with `Camera::new`).
    pub fn camera_params(&self) -> CameraParams {
        self.manifest.camera
    }

    /// Commanded odometry, one row per frame.
    pub fn odometry(&self) -> &[TumPose] {
        &self.odometry
    }

    /// True poses, one row per frame, if present.
    pub fn ground_truth(&self) -> Option<&[TumPose]> {
        self.ground_truth.as_deref()
    }

    /// Boulder truth, if present.
    pub fn boulders(&self) -> Option<&[Boulder]> {
        self.boulders.as_deref()
    }

    /// The file of frame `index`.
    pub fn frame_path(&self, index: usize) -> PathBuf {
        self.manifest.frame_path(&self.root, index)
    }

    /// Decodes frame `index`.
    pub fn frame(&self, index: usize) -> Result<Frame, DatasetError> {
        let odometry = *self
            .odometry
            .get(index)
            .ok_or(DatasetError::FrameIndex { index, count: self.len() })?;
        let path = self.frame_path(index);
        let decoder = self.decoder(index, &path)?;
        let image = DynamicImage::from_decoder(decoder).map_err(|e| DatasetError::Png {
            index,
            path: path.clone(),
            message: e.to_string(),
        })?;
        let found = (image.width(), image.height());
        let image = match image {
            DynamicImage::ImageLuma8(gray) => gray,
            other => {
                return Err(DatasetError::FrameFormat {
                    index,
                    path,
                    found: format!("{:?}", other.color()),
                });
            }
        };
        let expected = (self.manifest.width_px, self.manifest.height_px);
        if found != expected {
            return Err(DatasetError::FrameSize { index, path, expected, found });
        }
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

    fn decoder(
        &self,
        index: usize,
        path: &Path,
    ) -> Result<PngDecoder<BufReader<fs::File>>, DatasetError> {
        let file = match fs::File::open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(DatasetError::MissingFrame { index, path: path.to_path_buf() });
            }
            Err(source) => return Err(DatasetError::Io { path: path.to_path_buf(), source }),
        };
        PngDecoder::new(BufReader::new(file)).map_err(|e| DatasetError::Png {
            index,
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    fn check_header(&self, index: usize) -> Result<(), DatasetError> {
        let path = self.frame_path(index);
        let decoder = self.decoder(index, &path)?;
        let found = decoder.dimensions();
        let expected = (self.manifest.width_px, self.manifest.height_px);
        if found != expected {
            return Err(DatasetError::FrameSize { index, path, expected, found });
        }
        let color = decoder.color_type();
        if color != ColorType::L8 {
            return Err(DatasetError::FrameFormat { index, path, found: format!("{color:?}") });
        }
        Ok(())
    }
}

fn read_text(path: &Path) -> Result<String, DatasetError> {
    fs::read_to_string(path).map_err(|source| DatasetError::Io { path: path.to_path_buf(), source })
}

/// Data rows of a text file with their 1-based line numbers (blank and `#` lines skipped).
fn data_rows(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

fn parse_fields(
    path: &Path,
    line: usize,
    row: &str,
    sep: Option<char>,
    count: usize,
) -> Result<Vec<f64>, DatasetError> {
    let fields: Vec<&str> = match sep {
        Some(c) => row.split(c).map(str::trim).collect(),
        None => row.split_whitespace().collect(),
    };
    if fields.len() != count {
        return Err(DatasetError::Row {
            path: path.to_path_buf(),
            line,
            message: format!("expected {count} fields, found {}", fields.len()),
        });
    }
    fields
        .iter()
        .map(|f| {
            f.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| DatasetError::Row {
                path: path.to_path_buf(),
                line,
                message: format!("not a finite number: {f:?}"),
            })
        })
        .collect()
}

/// Reads a TUM file: 8 numbers a row, strictly increasing timestamps, `expected` rows.
fn read_tum(path: &Path, expected: usize) -> Result<Vec<TumPose>, DatasetError> {
    let text = read_text(path)?;
    let mut poses: Vec<TumPose> = Vec::with_capacity(expected);
    for (line, row) in data_rows(&text) {
        let v = parse_fields(path, line, row, None, 8)?;
        let pose = TumPose {
            timestamp_s: v[0],
            position_m: [v[1], v[2], v[3]],
            orientation_xyzw: [v[4], v[5], v[6], v[7]],
        };
        // Timestamps are finite (parse_fields), so `<=` is the whole "does not increase".
        if let Some(prev) = poses.last().filter(|prev| pose.timestamp_s <= prev.timestamp_s) {
            return Err(DatasetError::NonMonotonic {
                path: path.to_path_buf(),
                line,
                previous: prev.timestamp_s,
                found: pose.timestamp_s,
            });
        }
        poses.push(pose);
    }
    if poses.len() != expected {
        return Err(DatasetError::RowCount {
            path: path.to_path_buf(),
            expected,
            found: poses.len(),
        });
    }
    Ok(poses)
}

/// Reads the boulder CSV (header [`BOULDERS_HEADER`]).
fn read_boulders(path: &Path) -> Result<Vec<Boulder>, DatasetError> {
    let text = read_text(path)?;
    let mut rows = data_rows(&text);
    match rows.next() {
        Some((_, header)) if header == BOULDERS_HEADER => {}
        Some((line, header)) => {
            return Err(DatasetError::Row {
                path: path.to_path_buf(),
                line,
                message: format!("expected the header {BOULDERS_HEADER:?}, found {header:?}"),
            });
        }
        None => {
            return Err(DatasetError::Row {
                path: path.to_path_buf(),
                line: 1,
                message: "empty file".into(),
            });
        }
    }
    rows.map(|(line, row)| {
        let v = parse_fields(path, line, row, Some(','), 6)?;
        Ok(Boulder { x_m: v[1], y_m: v[2], ground_z_m: v[3], top_z_m: v[4], radius_m: v[5] })
    })
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use pmslam_sim::dataset::{GROUND_TRUTH_FILE, ODOMETRY_FILE, write_dataset};
    use pmslam_sim::{Recipe, Scene};

    /// A fresh copy of the tiny synthetic dataset in its own temporary folder.
    struct Fixture {
        dir: PathBuf,
    }

    impl Fixture {
        fn new(name: &str) -> Self {
            let dir = std::env::temp_dir()
                .join(format!("pmslam-dataset-test-{}-{name}", std::process::id()));
            let _ = fs::remove_dir_all(&dir);
            let recipe = Recipe::from_toml_str(pmslam_sim::recipe::EXAMPLE_TINY, "tiny").unwrap();
            let scene = Scene::build(recipe).unwrap();
            write_dataset(&scene, &dir, &|| {}).unwrap();
            Self { dir }
        }

        fn frame(&self, i: usize) -> PathBuf {
            self.dir.join("frames").join(format!("{i:06}.png"))
        }

        /// Rewrites a text file through `edit`.
        fn edit(&self, file: &str, edit: impl FnOnce(String) -> String) {
            let path = self.dir.join(file);
            let text = fs::read_to_string(&path).unwrap();
            fs::write(&path, edit(text)).unwrap();
        }

        fn open_err(&self) -> String {
            Dataset::open(&self.dir).err().map(|e| e.to_string()).unwrap_or_else(|| "opened".into())
        }
    }

    impl Drop for Fixture {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.dir);
        }
    }

    #[test]
    fn opens_the_tiny_dataset_and_loads_frames_lazily() {
        let f = Fixture::new("ok");
        let d = Dataset::open(&f.dir).unwrap();
        assert_eq!(d.len(), 3);
        assert_eq!(d.odometry().len(), 3);
        assert_eq!(d.ground_truth().map(<[_]>::len), Some(3));
        assert_eq!(d.boulders().map(<[_]>::len), Some(12));
        let frame = d.frame(2).unwrap();
        assert_eq!(frame.image.dimensions(), (64, 64));
        // Timestamps are i * period_s = 0.5 s, written with 6 decimals.
        assert_eq!(frame.timestamp_s, 1.0);
        // The line heads east: yaw 0 from the quaternion.
        assert!(frame.odometry.yaw_rad().abs() < 1e-9);
        assert!(matches!(d.frame(3), Err(DatasetError::FrameIndex { index: 3, count: 3 })));
        assert_eq!(d.camera_params().width_px, 64);
    }

    #[test]
    fn reports_a_missing_frame() {
        let f = Fixture::new("missing");
        fs::remove_file(f.frame(1)).unwrap();
        let e = f.open_err();
        assert!(
            e.starts_with("frame 1 (") && e.contains("000001.png") && e.ends_with("missing"),
            "{e}"
        );
    }

    #[test]
    fn reports_a_wrong_image_size() {
        let f = Fixture::new("size");
        GrayImage::new(32, 64).save(f.frame(2)).unwrap();
        let e = f.open_err();
        assert!(e.contains("000002.png") && e.contains("expected 64x64, found 32x64"), "{e}");
    }

    #[test]
    fn reports_a_colour_frame() {
        let f = Fixture::new("colour");
        image::RgbImage::new(64, 64).save(f.frame(0)).unwrap();
        let e = f.open_err();
        assert!(e.contains("000000.png") && e.contains("expected 8-bit greyscale"), "{e}");
    }

    #[test]
    fn reports_a_truncated_png_when_the_frame_is_loaded() {
        let f = Fixture::new("truncated");
        let bytes = fs::read(f.frame(1)).unwrap();
        // Keep the header (so open() passes) but cut the image data.
        fs::write(f.frame(1), &bytes[..bytes.len() / 2]).unwrap();
        let d = Dataset::open(&f.dir).unwrap();
        assert!(d.frame(0).is_ok());
        let e = d.frame(1).unwrap_err().to_string();
        assert!(
            e.starts_with("frame 1 (") && e.contains("000001.png") && e.contains("not a valid PNG"),
            "{e}"
        );
    }

    #[test]
    fn reports_a_corrupt_png_header() {
        let f = Fixture::new("corrupt");
        fs::write(f.frame(0), b"this is not a png").unwrap();
        let e = f.open_err();
        assert!(e.contains("000000.png") && e.contains("not a valid PNG"), "{e}");
    }

    #[test]
    fn reports_a_non_monotonic_timestamp_with_its_line() {
        let f = Fixture::new("monotonic");
        // Line 1 is the comment; rows are lines 2..=4. Make row 3 (line 4) go back in time.
        f.edit(ODOMETRY_FILE, |t| t.replace("\n1.000000 ", "\n0.250000 "));
        let e = f.open_err();
        assert!(
            e.contains("odometry.tum:4: timestamp 0.25 does not increase (previous 0.5)"),
            "{e}"
        );
    }

    #[test]
    fn reports_an_odometry_row_count_mismatch() {
        let f = Fixture::new("rows");
        f.edit(ODOMETRY_FILE, |t| {
            let mut lines: Vec<&str> = t.lines().collect();
            lines.pop();
            lines.join("\n") + "\n"
        });
        let e = f.open_err();
        assert!(e.contains("odometry.tum: 2 rows, but the manifest has 3 frames"), "{e}");
    }

    #[test]
    fn reports_a_bad_ground_truth_row_with_its_line() {
        let f = Fixture::new("badrow");
        f.edit(GROUND_TRUTH_FILE, |t| t.replacen("\n0.500000 ", "\n0.500000 x ", 1));
        let e = f.open_err();
        assert!(e.contains("groundtruth.tum:3: expected 8 fields, found 9"), "{e}");
    }

    #[test]
    fn reports_an_unknown_manifest_key() {
        let f = Fixture::new("manifest");
        f.edit(MANIFEST_FILE, |t| t.replace("frame_count =", "frame_cuont ="));
        let e = f.open_err();
        assert!(e.contains("dataset.toml") && e.contains("frame_cuont"), "{e}");
    }
}
