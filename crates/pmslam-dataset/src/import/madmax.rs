//! `pmslam import madmax SRC`: one sequence of MADMAX, the Mars analogue dataset recorded in
//! Morocco in 2018 (Meyer, Smíšek, Giubilato, Schuster, Müller, Wedler and Triebel; JFR 2021),
//! a sequence folder (`A-0`, …) as its site ships it.
//!
//! Read:
//! - `img_rect_left/` (or `rect_left/`): the rectified left navigation camera frames, PNG,
//!   the time in nanoseconds the 4th `_`-separated field of the name
//!   (`img_rect_left_1540000000123456789.png`; a name that is only the number, as granite's
//!   converter renames them, also reads);
//! - `ground_truth/gt_5DoF_gnss.csv`: comma-separated, `%` comment lines; the time (s) in
//!   field 1, the position (m) in fields 4-6 and the orientation quaternion w, x, y, z in
//!   fields 10-13 (the 0-based columns 0, 3-5 and 9-12 of the published description);
//! - the camera, if the sequence's `calibration/` folder (in `SRC/` or beside it) holds them:
//!   `camera_rect_left_info.txt` (its `P:` projection matrix) and
//!   `tf__imu_to_camera_left.csv` (`x,y,z,qx,qy,qz,qw`); else the values of granite's
//!   `madmax_calib_mono.json` for the 1032x772 rectified left camera.
//!
//! Made: the odometry (the sequences ship none): the ground truth with seeded slip and
//! heading noise. The camera's height above the ground is not published and comes from
//! `--camera`.

use std::path::{Path, PathBuf};

use super::camera::{
    CameraDraft, CameraKeys, CameraSource, angles_from_rotation, finish, rotation_from_quaternion,
};
use super::draft::{
    Draft, ImportOptions, covered, file_name, files_in, first_existing, frame_size, sorted_by_time,
};
use super::error::ImportError;
use super::text::{Sep, SourceText};
use super::time::seconds_from_nanoseconds;
use super::track::{Sample, interpolate, made_odometry};
use crate::Source;

/// granite's calibration of the rectified left camera (`data/madmax_calib_mono.json`): focal
/// length and principal point, px.
pub const GRANITE_PINHOLE_PX: [f64; 4] = [868.246, 868.246, 515.5, 385.5];
/// The size those intrinsics are for.
pub const GRANITE_SIZE: (u32, u32) = (1032, 772);
/// The IMU in the frame whose pose `gt_5DoF_gnss.csv` gives, m: granite's converter composes
/// each ground-truth pose with this translation (its `T_imu_B`, no rotation) to get the IMU's.
pub const GRANITE_IMU_IN_GT_M: [f64; 3] = [0.07, 0.0, 0.13];
/// granite's camera pose in the IMU frame: position (m), then quaternion `x, y, z, w`.
pub const GRANITE_IMU_CAMERA: [f64; 7] = [
    0.21,
    0.045,
    0.08,
    0.6100826718034236,
    -0.604081858638144,
    0.36304919649941436,
    -0.3620490609718678,
];

/// A frame's time from its name: the 4th `_`-separated field, nanoseconds.
fn frame_time(name: &str) -> Result<f64, String> {
    let stem = name.strip_suffix(".png").ok_or("not a .png file")?;
    let fields: Vec<&str> = stem.split('_').collect();
    let digits = if fields.len() >= 4 { fields[3] } else { stem };
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!(
            "`{digits}` (the 4th `_`-separated field of the name) is not a time in nanoseconds"
        ));
    }
    digits.parse::<u64>().map(seconds_from_nanoseconds).map_err(|e| format!("`{digits}`: {e}"))
}

/// `gt_5DoF_gnss.csv` as poses at its rows' times.
fn ground_truth(file: &SourceText) -> Result<Vec<Sample>, ImportError> {
    let layout = "time (s), …, x y z (m) in fields 4-6, …, quaternion w x y z in fields 10-13, …";
    let mut track: Vec<Sample> = Vec::new();
    for row in file.rows(Sep::Comma, &["%", "#"]) {
        file.need(&row, 13, layout)?;
        let t_s = file.number(&row, 0, "time, s")?;
        let x_m = file.number(&row, 3, "x, m")?;
        let y_m = file.number(&row, 4, "y, m")?;
        let z_m = file.number(&row, 5, "z, m")?;
        let mut q = [0.0; 4];
        for (k, v) in q.iter_mut().enumerate() {
            *v = file.number(&row, 9 + k, "quaternion")?;
        }
        let [w, x, y, z] = q;
        let norm = (w * w + x * x + y * y + z * z).sqrt();
        if (norm - 1.0).abs() > crate::tum::QUATERNION_NORM_TOLERANCE {
            return Err(file.error(row.line, format!("fields 10-13 have norm {norm}: expected the orientation quaternion w, x, y, z (norm 1)")));
        }
        if let Some(previous) = track.last().filter(|p| t_s <= p.t_s) {
            return Err(file.error(
                row.line,
                format!("time {t_s} s does not increase (previous {} s)", previous.t_s),
            ));
        }
        // Yaw of the body's x axis (forward).
        let heading_rad = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
        track.push(Sample { t_s, x_m, y_m, z_m, heading_rad });
    }
    if track.is_empty() {
        return Err(ImportError::file(&file.path, format!("no rows: expected {layout}")));
    }
    Ok(track)
}

/// The numbers of a YAML flow list `key: [a, b, …]` (it may run over several lines) in
/// `file`, if it has that key.
fn yaml_list(file: &SourceText, key: &str) -> Result<Option<Vec<f64>>, ImportError> {
    let text = crate::read_text(&file.path)?;
    let Some((line, start)) = text.lines().enumerate().find_map(|(i, l)| {
        l.trim_start()
            .strip_prefix(key)
            .and_then(|r| r.trim_start().strip_prefix(':'))
            .map(|r| (i + 1, r))
    }) else {
        return Ok(None);
    };
    let rest: String =
        std::iter::once(start).chain(text.lines().skip(line)).collect::<Vec<_>>().join(" ");
    let list = rest
        .trim()
        .strip_prefix('[')
        .and_then(|r| r.split_once(']'))
        .map(|(inside, _)| inside)
        .ok_or_else(|| file.error(line, format!("expected `{key}: [numbers]`")))?;
    list.split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| file.error(line, format!("`{key}`: `{}` is not a number", v.trim())))
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

/// The sequence's `calibration/` folder, in it or beside it.
fn calibration_file(src: &Path, name: &str) -> Option<PathBuf> {
    [src.join("calibration").join(name), src.join("..").join("calibration").join(name)]
        .into_iter()
        .find(|p| p.is_file())
}

/// The camera's intrinsics (calibration file, else granite's for 1032x772 frames) and its
/// extrinsics relative to the IMU (calibration file, else granite's), and where they came
/// from.
fn camera_draft(
    src: &Path,
    size: (u32, u32),
    given_intrinsics: bool,
    first_frame: &Path,
) -> Result<CameraDraft, ImportError> {
    let mut keys = CameraKeys::default();
    let mut origin = Vec::new();
    if !given_intrinsics {
        if let Some(path) = calibration_file(src, "camera_rect_left_info.txt") {
            let file = SourceText::read(&path)?;
            let p = yaml_list(&file, "P")?.filter(|p| p.len() == 12).ok_or_else(|| {
                ImportError::file(&path, "expected `P: [12 numbers]`, the rectified camera's projection matrix (row by row)")
            })?;
            keys = CameraKeys::pinhole(p[0], p[5], p[2], p[6]);
            origin.push(format!("intrinsics from the P matrix of {}", path.display()));
        } else if size == GRANITE_SIZE {
            let [fx, fy, cx, cy] = GRANITE_PINHOLE_PX;
            keys = CameraKeys::pinhole(fx, fy, cx, cy);
            origin.push("intrinsics of the 1032x772 rectified left camera from granite's madmax_calib_mono.json".into());
        } else {
            return Err(ImportError::file(
                first_frame,
                format!(
                    "{}x{} pixels, and no calibration/camera_rect_left_info.txt in or beside {}: expected the 1032x772 rectified frames granite's calibration is for, or the calibration file, or the intrinsics in --camera",
                    size.0,
                    size.1,
                    src.display()
                ),
            ));
        }
    }
    let pose = match calibration_file(src, "tf__imu_to_camera_left.csv") {
        Some(path) => {
            let file = SourceText::read(&path)?;
            let row = file
                .rows(Sep::Comma, &["%", "#"])
                .find(|r| r.fields.first().is_some_and(|f| f.parse::<f64>().is_ok()))
                .ok_or_else(|| {
                    ImportError::file(&path, "no data row: expected x,y,z,qx,qy,qz,qw")
                })?;
            file.need(&row, 7, "x, y, z (m), qx, qy, qz, qw")?;
            let mut v = [0.0; 7];
            for (k, x) in v.iter_mut().enumerate() {
                *x = file.number(&row, k, "camera pose in the IMU frame")?;
            }
            origin.push(format!(
                "pitch, roll, yaw and mount (the IMU's offset in the ground-truth frame, granite's T_imu_B, plus the camera's from the IMU) from {}",
                path.display()
            ));
            v
        }
        None => {
            origin.push("pitch, roll, yaw and mount from granite's madmax_calib_mono.json T_imu_cam and the IMU's offset in the ground-truth frame (granite's T_imu_B)".into());
            GRANITE_IMU_CAMERA
        }
    };
    // The IMU's axes are the ground-truth frame's (x forward, z up): granite's T_imu_B has no
    // rotation, only the IMU's offset, which the mount adds to the camera's.
    let (yaw, pitch, roll) =
        angles_from_rotation(rotation_from_quaternion([pose[3], pose[4], pose[5], pose[6]]));
    keys.pitch_deg = Some(pitch);
    keys.roll_deg = Some(roll);
    keys.yaw_deg = Some(yaw);
    keys.mount_x_m = Some(GRANITE_IMU_IN_GT_M[0] + pose[0]);
    keys.mount_y_m = Some(GRANITE_IMU_IN_GT_M[1] + pose[1]);
    Ok(CameraDraft {
        keys,
        origin: origin.join("; "),
        unknown_because: "MADMAX does not publish the camera's height above the ground (the ground truth is the IMU's pose, its height above the terrain unknown).".into(),
    })
}

/// Reads the MADMAX sequence folder `src`.
pub(crate) fn read(src: &Path, options: &ImportOptions) -> Result<Draft, ImportError> {
    let folder = first_existing(
        &[src.join("img_rect_left"), src.join("rect_left")],
        "the rectified left frames",
    )?;
    let mut frames: Vec<(f64, PathBuf)> = Vec::new();
    for path in files_in(&folder, "the rectified left frames, img_rect_left_<nanoseconds>.png")? {
        let name = file_name(&path)?;
        if !name.ends_with(".png") {
            continue;
        }
        let t = frame_time(name).map_err(|e| ImportError::file(&path, e))?;
        frames.push((t, path));
    }
    let frames = sorted_by_time(frames, &folder, "img_rect_left_<nanoseconds>.png files")?;
    let gt_file = SourceText::read(&src.join("ground_truth").join("gt_5DoF_gnss.csv"))?;
    let track = ground_truth(&gt_file)?;
    let times: Vec<f64> = frames.iter().map(|f| f.0).collect();
    let (first, last) = (track[0].t_s, track[track.len() - 1].t_s);
    let (range, notes) = covered(&times, &[(first, last, "gt_5DoF_gnss.csv")])?;
    let frames = &frames[range.clone()];
    let truth: Vec<Sample> = times[range].iter().filter_map(|&t| interpolate(&track, t)).collect();
    let odometry = made_odometry(&truth, &options.slip);

    let size = frame_size(&frames[0].1)?;
    let given = options.camera.as_deref().map(CameraSource::read).transpose()?;
    let given_intrinsics = given.as_ref().is_some_and(|g| g.keys.has_intrinsics());
    let draft = camera_draft(src, size, given_intrinsics, &frames[0].1)?;
    let files: Vec<&CameraSource> = given.iter().collect();
    let (camera, origin) = finish(&draft, &files, size)?;
    let source = Source {
        dataset: Some("MADMAX, Morocco 2018 (Meyer et al., JFR 2021)".into()),
        frames: Some(format!("{} rectified left navigation camera frames ({}/)", frames.len(), folder.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default())),
        odometry: Some(format!(
            "made (the sequence ships no odometry): {}",
            options.slip.describe()
        )),
        ground_truth: Some("ground_truth/gt_5DoF_gnss.csv: position (the dataset's own metric frame, used as it is) and the quaternion's yaw, interpolated at the frame times (position linear, heading on the circle)".into()),
        camera: Some(origin),
        notes,
        ..Source::default()
    };
    Draft::made(frames.iter().map(|f| &f.1), &odometry, &truth, camera, source)
}
