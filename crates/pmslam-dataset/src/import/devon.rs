//! `pmslam import devon SRC`: the Devon Island rover navigation dataset (Furgale, Carle,
//! Enright and Barfoot, IJRR 2012), as its site publishes it.
//!
//! Read:
//! - the left frames of the grey rectified 512x384 stereo pairs, `grey-rectified-left-N.pgm`
//!   (or `.ppm`), anywhere under `SRC/grey-rectified-512x384/` (or `SRC/`) down to four
//!   folders deep: the unzipped `grey-rectified-512x384-sNN.zip` of one or more sections. `N`
//!   is the image index of the whole traverse;
//! - `logs/image-times.txt` (or `SRC/image-times.txt`): per image, its index and its time
//!   (ISO 8601, `YYYY-MM-DDTHH:MM:SS.fff`);
//! - `logs/gps-topocentric.txt`: per image, its index and the post-processed differential
//!   GPS position, topocentric easting, northing and elevation in metres.
//!
//! Made: the heading of the ground truth from the track's direction (the GPS gives position
//! only), and the odometry (a pushcart has no wheel odometry): the ground truth with seeded
//! slip and heading noise. The camera: the published intrinsics of the grey rectified images;
//! its height and pitch are not published and come from `--camera`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::camera::{CameraDraft, CameraKeys, CameraSource, finish};
use super::draft::{Draft, ImportOptions, find_files, first_existing, frame_size};
use super::error::ImportError;
use super::text::{Sep, SourceText};
use super::time::parse_iso8601;
use super::track::{Sample, headings_from_track, made_odometry};
use crate::Source;

/// The published intrinsics of the grey rectified 512x384 images (the rectified left camera:
/// focal length and principal point, px), as the dataset's calibration notes give them.
pub const FOCAL_PX: f64 = 387.599884033;
/// Principal point, column, px.
pub const CX_PX: f64 = 253.755615234;
/// Principal point, row, px.
pub const CY_PX: f64 = 185.114852905;
/// The size the published intrinsics are for.
pub const FRAME_SIZE: (u32, u32) = (512, 384);

/// `grey-rectified-left-000123.pgm` → 123.
fn frame_index(name: &str) -> Option<u64> {
    let stem = name.strip_prefix("grey-rectified-left-")?;
    let (digits, ext) = stem.rsplit_once('.')?;
    let image = ext.eq_ignore_ascii_case("pgm") || ext.eq_ignore_ascii_case("ppm");
    (image && !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()))
        .then(|| digits.parse().ok())
        .flatten()
}

/// A log of the traverse: `SRC/logs/NAME` or `SRC/NAME`.
fn log(src: &Path, name: &str, what: &str) -> Result<SourceText, ImportError> {
    let path = first_existing(&[src.join("logs").join(name), src.join(name)], what)?;
    SourceText::read(&path)
}

/// `image-times.txt`: image index → time.
fn image_times(file: &SourceText) -> Result<BTreeMap<u64, (f64, usize)>, ImportError> {
    let mut times = BTreeMap::new();
    for row in file.rows(Sep::Blanks, &["#", "%"]) {
        file.need(&row, 2, "the image index, then its time YYYY-MM-DDTHH:MM:SS.fff")?;
        let index = file.integer(&row, 0, "image index")?;
        let t = parse_iso8601(row.fields[1])
            .map_err(|e| file.error(row.line, format!("field 2 (time): {e}")))?;
        times.insert(index, (t, row.line));
    }
    Ok(times)
}

/// `gps-topocentric.txt`: image index → (easting, northing, elevation).
fn gps(file: &SourceText) -> Result<BTreeMap<u64, [f64; 3]>, ImportError> {
    let mut fixes = BTreeMap::new();
    let layout = "the image index, then easting, northing and elevation in metres";
    for row in file.rows(Sep::Blanks, &["#", "%"]) {
        file.need(&row, 4, layout)?;
        let index = file.integer(&row, 0, "image index")?;
        let p = [
            file.number(&row, 1, "easting, m")?,
            file.number(&row, 2, "northing, m")?,
            file.number(&row, 3, "elevation, m")?,
        ];
        fixes.insert(index, p);
    }
    Ok(fixes)
}

/// Reads the Devon Island folder `src`.
pub(crate) fn read(src: &Path, options: &ImportOptions) -> Result<Draft, ImportError> {
    let grey = src.join("grey-rectified-512x384");
    let root = if grey.is_dir() { grey } else { src.to_path_buf() };
    let found: Vec<(u64, PathBuf)> = find_files(&root, 4, &frame_index)?;
    if found.is_empty() {
        return Err(ImportError::file(
            &root,
            "no grey-rectified-left-N.pgm frames: expected the unzipped grey-rectified-512x384-sNN.zip of one or more sections (the left frames of the grey rectified 512x384 pairs)",
        ));
    }
    if let Some(pair) = found.windows(2).find(|p| p[0].0 == p[1].0) {
        return Err(ImportError::file(
            &pair[1].1,
            format!(
                "image {} is also {}: expected each image once",
                pair[0].0,
                pair[0].1.display()
            ),
        ));
    }
    let times_file = log(src, "image-times.txt", "the image times log, logs/image-times.txt")?;
    let times = image_times(&times_file)?;
    let gps_file = log(src, "gps-topocentric.txt", "the GPS track, logs/gps-topocentric.txt")?;
    let fixes = gps(&gps_file)?;
    let mut truth = Vec::with_capacity(found.len());
    let mut previous: Option<(f64, u64)> = None;
    for (index, path) in &found {
        let Some(&(t, line)) = times.get(index) else {
            return Err(ImportError::file(
                &times_file.path,
                format!(
                    "no row for image {index} ({}): expected one row per image",
                    path.display()
                ),
            ));
        };
        if let Some((t0, i0)) = previous.filter(|(t0, _)| t <= *t0) {
            return Err(times_file.error(
                line,
                format!("image {index} at {t} s is not after image {i0} at {t0} s: expected the times to increase with the image index"),
            ));
        }
        previous = Some((t, *index));
        let Some(&[x_m, y_m, z_m]) = fixes.get(index) else {
            return Err(ImportError::file(
                &gps_file.path,
                format!("no row for image {index}: expected a GPS position for every image"),
            ));
        };
        truth.push(Sample { t_s: t, x_m, y_m, z_m, heading_rad: 0.0 });
    }
    let points: Vec<[f64; 2]> = truth.iter().map(|s| [s.x_m, s.y_m]).collect();
    let (headings, still) = headings_from_track(&points, options.heading_baseline_m);
    for (s, h) in truth.iter_mut().zip(headings) {
        s.heading_rad = h;
    }
    let odometry = made_odometry(&truth, &options.slip);

    let size = frame_size(&found[0].1)?;
    let given = options.camera.as_deref().map(CameraSource::read).transpose()?;
    let mut draft = CameraDraft {
        keys: CameraKeys::pinhole(FOCAL_PX, FOCAL_PX, CX_PX, CY_PX),
        origin: "intrinsics of the grey rectified 512x384 images as published".into(),
        unknown_because: "the Devon Island dataset does not publish the camera's height, pitch or mount on the pushcart.".into(),
    };
    if size != FRAME_SIZE {
        if !given.as_ref().is_some_and(|g| g.keys.has_intrinsics()) {
            return Err(ImportError::file(
                &found[0].1,
                format!(
                    "{}x{} pixels: the published intrinsics are for the {}x{} grey rectified frames; give these frames' intrinsics in --camera",
                    size.0, size.1, FRAME_SIZE.0, FRAME_SIZE.1
                ),
            ));
        }
        draft.keys = CameraKeys::default();
    }
    let files: Vec<&CameraSource> = given.iter().collect();
    let (camera, origin) = finish(&draft, &files, size)?;
    let first = found.first().map_or(0, |f| f.0);
    let last = found.last().map_or(0, |f| f.0);
    let mut notes = Vec::new();
    if still > 0 {
        notes.push(format!(
            "{still} frames had no GPS position {} m away on either side: heading of the nearest frame that had one",
            options.heading_baseline_m
        ));
    }
    let source = Source {
        dataset: Some(
            "Devon Island rover navigation dataset (Furgale, Carle, Enright, Barfoot; IJRR 2012)"
                .into(),
        ),
        frames: Some(format!(
            "{} grey rectified left frames, images {first} to {last} (grey-rectified-left-N.pgm)",
            found.len()
        )),
        odometry: Some(format!(
            "made (the pushcart has no wheel odometry): {}",
            options.slip.describe()
        )),
        ground_truth: Some(format!(
            "gps-topocentric.txt (differential GPS, topocentric east, north, elevation, m) at each image; heading made from the track: the chord between the positions {} m before and after",
            options.heading_baseline_m
        )),
        camera: Some(origin),
        notes,
        ..Source::default()
    };
    Draft::made(found.iter().map(|f| &f.1), &odometry, &truth, camera, source)
}
