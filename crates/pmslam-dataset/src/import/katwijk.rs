//! `pmslam import katwijk SRC`: one part of ESA's Katwijk beach planetary rover dataset
//! (Hewitt, Boukas, Azkarate, Pagnamenta, Marshall, Gasteratos and Visentin, IJRR 2018), a
//! `TraverseN/PartM` folder as the dataset ships it.
//!
//! Read:
//! - `LocCam/LocCam_YYYY_MM_DD_HH_MM_SS_mmm_0.png`: the left LocCam frames (`_1` is the
//!   right camera), the time in the name;
//! - `gps-utm31.txt`: `time status a b altitude σ σ σ`, blank-separated; `a b` are latitude
//!   and longitude in degrees (the file's name says UTM, its content is not), or UTM zone 31
//!   easting and northing if a release fixes that: the reader tells them apart by their
//!   magnitudes and converts either to east/north metres from the first fix;
//! - `odometry.txt`: `time` then the six wheels' angular displacements (rad; front, centre,
//!   rear, left and right), four steering angles and three rocker/bogie angles (at least 14
//!   fields);
//! - `imu.txt`: `time ax ay az gx gy gz …` (m/s², rad/s): the yaw rate of the odometry.
//!
//! Made: the wheel odometry as a pose (the mean wheel angle times the wheel radius for the
//! distance, the integrated gyro for the heading), resampled at the frame times; the ground
//! truth's heading from the track's direction (the GPS gives position only). The camera: the
//! published LocCam extrinsics give its pitch, roll, yaw and mount; its height needs the wheel
//! radius; its intrinsics ship as MATLAB objects only and come from `--camera`.

use std::path::{Path, PathBuf};

use super::camera::{
    CameraDraft, CameraKeys, CameraSource, angles_from_rotation, finish, mat_mul,
    rotation_from_quaternion,
};
use super::draft::{
    Draft, ImportOptions, covered, file_name, files_in, frame_size, sorted_by_time,
};
use super::error::ImportError;
use super::geo::{Ellipsoid, looks_like_degrees, looks_like_utm};
use super::text::{Sep, SourceText};
use super::time::parse_katwijk;
use super::track::{Sample, align_start, headings_from_track, interpolate, wrap_angle};
use crate::Source;

/// The LocCam left camera in the IMU frame `{z}`, as katwijk_tools' `transforms.py` gives the
/// dataset's extrinsics: rotation (quaternion `x, y, z, w`) and position, m.
pub const LOCCAM_IN_IMU_QUATERNION: [f64; 4] = [0.572, 0.572, -0.416, -0.416];
/// Position of the LocCam left camera in the IMU frame, m.
pub const LOCCAM_IN_IMU_M: [f64; 3] = [-0.382, -0.078, 0.557];
/// Position of the GPS antenna in the IMU frame, m; the antenna's frame (the rover's: x
/// forward, y left, z up) is the IMU's turned by π about z.
pub const GPS_IN_IMU_M: [f64; 3] = [0.2209, -0.0515, 1.5785];
/// How far the wheel centres are below the IMU with the suspension level, m: the rocker pivot
/// 0.031 m above it, the steering joint 0.298 m and the wheel 0.155 m below that (front and
/// rear; the centre wheels 0.260 + 0.192 below the pivot), from the dataset's
/// `wheelTransformation.m`.
pub const WHEEL_CENTRE_BELOW_IMU_M: f64 = 0.422;

/// `LocCam_2015_11_26_12_53_35_149_0.png` → its time, for the left camera's frames.
fn left_frame_time(name: &str) -> Option<Result<f64, String>> {
    let stem = name.strip_prefix("LocCam_")?.strip_suffix(".png")?;
    let (time, camera) = stem.rsplit_once('_')?;
    (camera == "0").then(|| parse_katwijk(time))
}

/// A Katwijk time field, or an error at its line.
fn time(file: &SourceText, line: usize, field: &str) -> Result<f64, ImportError> {
    parse_katwijk(field).map_err(|e| file.error(line, format!("field 1 (time): {e}")))
}

/// Checks that the rows' times strictly increase.
fn increasing(file: &SourceText, rows: &[(usize, f64)]) -> Result<(), ImportError> {
    for pair in rows.windows(2) {
        if pair[1].1 <= pair[0].1 {
            return Err(file.error(
                pair[1].0,
                format!("time {} s does not increase (previous {} s)", pair[1].1, pair[0].1),
            ));
        }
    }
    Ok(())
}

/// `gps-utm31.txt` as east, north, up samples (m) from the first fix, and what the columns
/// held.
fn gps_track(file: &SourceText) -> Result<(Vec<Sample>, &'static str), ImportError> {
    let layout = "time, status, latitude and longitude (deg) or UTM easting and northing (m), altitude (m), then three standard deviations";
    let mut rows = Vec::new();
    for row in file.rows(Sep::Blanks, &["#", "%"]) {
        file.need(&row, 5, layout)?;
        let t = time(file, row.line, row.fields[0])?;
        let a = file.number(&row, 2, "latitude or easting")?;
        let b = file.number(&row, 3, "longitude or northing")?;
        let h = file.number(&row, 4, "altitude, m")?;
        rows.push((row.line, t, [a, b, h]));
    }
    let Some(&(line, _, [a0, b0, h0])) = rows.first() else {
        return Err(ImportError::file(&file.path, format!("no fixes: expected rows of {layout}")));
    };
    let degrees = looks_like_degrees(a0, b0);
    if !degrees && !looks_like_utm(a0, b0) {
        return Err(file.error(
            line,
            format!("fields 3-4 ({a0}, {b0}) are neither latitude and longitude in degrees nor UTM easting and northing in metres"),
        ));
    }
    let mut track = Vec::with_capacity(rows.len());
    for &(line, t, [a, b, h]) in &rows {
        let consistent = if degrees { looks_like_degrees(a, b) } else { looks_like_utm(a, b) };
        if !consistent {
            let form = if degrees { "latitude and longitude in degrees" } else { "UTM metres" };
            return Err(file.error(
                line,
                format!("fields 3-4 ({a}, {b}) are not {form} like the first row's"),
            ));
        }
        let [x_m, y_m, z_m] = if degrees {
            Ellipsoid::WGS84.enu([a0, b0, h0], [a, b, h])
        } else {
            [a - a0, b - b0, h - h0]
        };
        track.push(Sample { t_s: t, x_m, y_m, z_m, heading_rad: 0.0 });
    }
    let times: Vec<(usize, f64)> = rows.iter().map(|r| (r.0, r.1)).collect();
    increasing(file, &times)?;
    let form = if degrees {
        "latitude and longitude (WGS-84) to east, north, up on the plane tangent at the first fix"
    } else {
        "UTM zone 31 easting and northing (the grid's north, about 1.1 deg from true north at Katwijk) from the first fix"
    };
    Ok((track, form))
}

/// The IMU's yaw rate (rad/s, counter-clockwise seen from above) at its rows' times.
fn yaw_rates(file: &SourceText) -> Result<Vec<(f64, f64)>, ImportError> {
    let layout = "time, accelerometer x y z (m/s2), gyro x y z (rad/s), …";
    let mut rows = Vec::new();
    let mut az_sum = 0.0;
    for row in file.rows(Sep::Blanks, &["#", "%"]) {
        file.need(&row, 7, layout)?;
        let t = time(file, row.line, row.fields[0])?;
        az_sum += file.number(&row, 3, "accelerometer z, m/s2")?;
        rows.push((row.line, t, file.number(&row, 6, "gyro z, rad/s")?));
    }
    if rows.is_empty() {
        return Err(ImportError::file(&file.path, format!("no rows: expected {layout}")));
    }
    // The accelerometer at rest reads +g along the up axis: its z column must average about
    // ±9.8 m/s², which also tells whether the IMU's z points up or down.
    let az = az_sum / rows.len() as f64;
    if !(8.0..=11.6).contains(&az.abs()) {
        return Err(ImportError::file(
            &file.path,
            format!(
                "field 4 averages {az:.3} m/s2: expected the accelerometer's z (gravity, about 9.8 m/s2) there, the gyro in fields 5-7"
            ),
        ));
    }
    let up = az.signum();
    let times: Vec<(usize, f64)> = rows.iter().map(|r| (r.0, r.1)).collect();
    increasing(file, &times)?;
    Ok(rows.iter().map(|&(_, t, w)| (t, up * w)).collect())
}

/// The IMU's integrated heading (trapezoid rule) as a track: the heading at each row.
fn gyro_heading(rates: &[(f64, f64)]) -> Vec<Sample> {
    let mut heading = 0.0;
    let mut out = Vec::with_capacity(rates.len());
    for (i, &(t, w)) in rates.iter().enumerate() {
        if let Some(&(t0, w0)) = i.checked_sub(1).and_then(|j| rates.get(j)) {
            heading += 0.5 * (w0 + w) * (t - t0);
        }
        out.push(Sample { t_s: t, x_m: 0.0, y_m: 0.0, z_m: 0.0, heading_rad: wrap_angle(heading) });
    }
    out
}

/// `odometry.txt` dead-reckoned: distance from the six wheels' angles times `radius_m`,
/// heading from `gyro` (interpolated at the rows' times; rows outside the IMU's span left
/// out). The track in its own frame (it starts at the origin, heading 0 at the IMU's start).
fn wheel_track(
    file: &SourceText,
    gyro: &[Sample],
    radius_m: f64,
) -> Result<Vec<Sample>, ImportError> {
    let layout =
        "time, six wheel angles (rad), four steering angles, three rocker and bogie angles";
    let mut rows: Vec<(usize, f64, [f64; 6])> = Vec::new();
    for row in file.rows(Sep::Blanks, &["#", "%"]) {
        file.need(&row, 14, layout)?;
        let t = time(file, row.line, row.fields[0])?;
        let mut wheels = [0.0; 6];
        for (k, w) in wheels.iter_mut().enumerate() {
            *w = file.number(&row, k + 1, "wheel angle, rad")?;
        }
        rows.push((row.line, t, wheels));
    }
    let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
        return Err(ImportError::file(&file.path, format!("no rows: expected {layout}")));
    };
    const NAMES: [&str; 6] =
        ["front left", "front right", "centre left", "centre right", "rear left", "rear right"];
    for (k, name) in NAMES.iter().enumerate() {
        let turned = last.2[k] - first.2[k];
        if turned <= 0.0 {
            return Err(ImportError::file(
                &file.path,
                format!(
                    "field {} ({} wheel) goes from {} to {} rad: expected each wheel's angular displacement to grow as the rover drives forward",
                    k + 2,
                    name,
                    first.2[k],
                    last.2[k]
                ),
            ));
        }
    }
    let times: Vec<(usize, f64)> = rows.iter().map(|r| (r.0, r.1)).collect();
    increasing(file, &times)?;
    let mut track: Vec<Sample> = Vec::with_capacity(rows.len());
    let mut previous: Option<(f64, f64)> = None; // (distance, heading)
    let (mut x, mut y) = (0.0, 0.0);
    for (_, t, wheels) in &rows {
        let Some(h) = interpolate(gyro, *t) else { continue };
        let distance = radius_m * wheels.iter().sum::<f64>() / 6.0;
        if let Some((d0, h0)) = previous {
            let mid = h0 + 0.5 * wrap_angle(h.heading_rad - h0);
            x += (distance - d0) * mid.cos();
            y += (distance - d0) * mid.sin();
        }
        previous = Some((distance, h.heading_rad));
        track.push(Sample { t_s: *t, x_m: x, y_m: y, z_m: 0.0, heading_rad: h.heading_rad });
    }
    if track.len() < 2 {
        return Err(ImportError::file(
            &file.path,
            "fewer than two rows within the IMU's time span: expected the wheel odometry and imu.txt to overlap",
        ));
    }
    Ok(track)
}

/// The LocCam camera as far as the published extrinsics give it: relative to the rover (the
/// GPS antenna's frame, x forward), its pitch, roll, yaw and mount; the height above the
/// ground when the wheel radius is known.
fn loccam(wheel_radius_m: f64) -> CameraKeys {
    let yaw_pi = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]];
    let rover_from_camera = mat_mul(yaw_pi, rotation_from_quaternion(LOCCAM_IN_IMU_QUATERNION));
    let (yaw, pitch, roll) = angles_from_rotation(rover_from_camera);
    // The camera's offset from the antenna, turned into the rover's axes (π about z).
    let d = [LOCCAM_IN_IMU_M[0] - GPS_IN_IMU_M[0], LOCCAM_IN_IMU_M[1] - GPS_IN_IMU_M[1]];
    CameraKeys {
        height_m: Some(LOCCAM_IN_IMU_M[2] + WHEEL_CENTRE_BELOW_IMU_M + wheel_radius_m),
        pitch_deg: Some(pitch),
        roll_deg: Some(roll),
        yaw_deg: Some(yaw),
        mount_x_m: Some(-d[0]),
        mount_y_m: Some(-d[1]),
        ..CameraKeys::default()
    }
}

/// Reads the Katwijk part folder `src`.
pub(crate) fn read(src: &Path, options: &ImportOptions) -> Result<Draft, ImportError> {
    let Some(radius_m) = options.wheel_radius_m.filter(|r| *r > 0.0 && r.is_finite()) else {
        return Err(ImportError::Options(
            "katwijk: odometry.txt holds the wheels' angles (rad); turning them into distance needs the HDPR's wheel radius, which the dataset's files do not give: pass --wheel-radius METRES (> 0)".into(),
        ));
    };
    let loc = src.join("LocCam");
    let mut frames: Vec<(f64, PathBuf)> = Vec::new();
    for path in files_in(
        &loc,
        "the LocCam frames, LocCam_YYYY_MM_DD_HH_MM_SS_mmm_0.png (left) and _1.png (right)",
    )? {
        match left_frame_time(file_name(&path)?) {
            Some(Ok(t)) => frames.push((t, path)),
            Some(Err(e)) => return Err(ImportError::file(&path, format!("the name's time: {e}"))),
            None => {}
        }
    }
    let frames =
        sorted_by_time(frames, &loc, "left frames, LocCam_YYYY_MM_DD_HH_MM_SS_mmm_0.png files")?;
    let gps_file = SourceText::read(&src.join("gps-utm31.txt"))?;
    let (gps, conversion) = gps_track(&gps_file)?;
    let imu_file = SourceText::read(&src.join("imu.txt"))?;
    let gyro = gyro_heading(&yaw_rates(&imu_file)?);
    let odometry_file = SourceText::read(&src.join("odometry.txt"))?;
    let wheels = wheel_track(&odometry_file, &gyro, radius_m)?;

    let times: Vec<f64> = frames.iter().map(|f| f.0).collect();
    let span = |t: &[Sample]| (t.first().map_or(0.0, |s| s.t_s), t.last().map_or(0.0, |s| s.t_s));
    let (g0, g1) = span(&gps);
    let (w0, w1) = span(&wheels);
    let (range, mut notes) =
        covered(&times, &[(g0, g1, "gps-utm31.txt"), (w0, w1, "odometry.txt within imu.txt")])?;
    let frames = &frames[range.clone()];
    let times = &times[range];
    let mut truth: Vec<Sample> = times.iter().filter_map(|&t| interpolate(&gps, t)).collect();
    let points: Vec<[f64; 2]> = truth.iter().map(|s| [s.x_m, s.y_m]).collect();
    let (headings, still) = headings_from_track(&points, options.heading_baseline_m);
    for (s, h) in truth.iter_mut().zip(headings) {
        s.heading_rad = h;
    }
    if still > 0 {
        notes.push(format!("{still} frames had no GPS position {} m away on either side: heading of the nearest frame that had one", options.heading_baseline_m));
    }
    let at_frames: Vec<Sample> = times.iter().filter_map(|&t| interpolate(&wheels, t)).collect();
    let odometry = match truth.first() {
        Some(start) => align_start(&at_frames, start),
        None => Vec::new(),
    };
    let gap = gps.windows(2).map(|p| p[1].t_s - p[0].t_s).fold(0.0, f64::max);
    notes.push(format!(
        "largest gap between GPS fixes: {gap} s (positions between fixes are interpolated linearly)"
    ));

    let size = frame_size(&frames[0].1)?;
    let given = options.camera.as_deref().map(CameraSource::read).transpose()?;
    let draft = CameraDraft {
        keys: loccam(radius_m),
        origin: format!(
            "pitch, roll, yaw and mount (relative to the GPS antenna) from the published LocCam extrinsics; height = {} m above the IMU + {WHEEL_CENTRE_BELOW_IMU_M} m to the wheel centres + the {radius_m} m wheel radius",
            LOCCAM_IN_IMU_M[2]
        ),
        unknown_because: "the LocCam calibration ships as MATLAB stereoParams objects (LocCam_calibration.mat), which this importer cannot read: take fx, fy, cx, cy from stereoParams.CameraParameters1.IntrinsicMatrix (its transpose is K; MATLAB's principal point is 1-based, subtract 1).".into(),
    };
    let files: Vec<&CameraSource> = given.iter().collect();
    let (camera, origin) = finish(&draft, &files, size)?;
    let source = Source {
        dataset: Some(
            "Katwijk beach planetary rover dataset (ESA; Hewitt et al., IJRR 2018)".into(),
        ),
        frames: Some(format!(
            "{} LocCam left frames (LocCam/*_0.png), raw: lens distortion not removed",
            frames.len()
        )),
        odometry: Some(format!(
            "odometry.txt dead-reckoned: distance = {radius_m} m wheel radius x the mean of the six wheel angles, heading = imu.txt's integrated gyro z; resampled at the frame times (position linear, heading on the circle) and started at the ground truth's first pose"
        )),
        ground_truth: Some(format!(
            "gps-utm31.txt: {conversion}; interpolated linearly at the frame times; heading made from the track: the chord between the positions {} m before and after",
            options.heading_baseline_m
        )),
        camera: Some(origin),
        notes,
        ..Source::default()
    };
    Draft::made(frames.iter().map(|f| &f.1), &odometry, &truth, camera, source)
}
