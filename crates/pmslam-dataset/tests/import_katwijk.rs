//! `pmslam import katwijk`: a simulated traverse written as one part of ESA's Katwijk beach
//! dataset as published (`LocCam/LocCam_YYYY_MM_DD_HH_MM_SS_mmm_{0,1}.png`; `gps-utm31.txt`
//! holding latitude and longitude; `imu.txt`; `odometry.txt` with the six wheels' angles, the
//! steering and the suspension; the LocCam extrinsics of katwijk_tools' `transforms.py`),
//! imported, and run.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

mod import_common;

use std::fmt::Write as _;
use std::path::Path;

use image::ImageFormat;
use import_common::{
    Prepared, assert_camera_near, attempt, clock, edit, line_of, pose_at, prepare, run,
    save_frames, write,
};
use pmslam_dataset::Dataset;
use pmslam_dataset::import::camera::{angles_from_rotation, rotation_from_quaternion};
use pmslam_dataset::import::geo::Ellipsoid;
use pmslam_dataset::import::{ImportKind, ImportOptions, import};
use pmslam_depth::nalgebra::{Matrix3, Vector3};
use pmslam_depth::{Camera, CameraParams, Intrinsics, wrap_angle};

const WHEEL_RADIUS_M: f64 = 0.1;
/// The sample's first fix: the beach at Katwijk (WGS-84, degrees; altitude m).
const ORIGIN: [f64; 3] = [52.198_43, 4.392_87, 6.5];
/// The LocCam left camera in the IMU frame (katwijk_tools `transforms.py`, T_z_lc0), the GPS
/// antenna in the IMU frame (T_zg), and the IMU above the wheel centres (the dataset's
/// `wheelTransformation.m`: 0.031 m to the rocker pivot's level, 0.298 + 0.155 m below it).
const Q_LOCCAM: [f64; 4] = [0.572, 0.572, -0.416, -0.416];
const LOCCAM: [f64; 3] = [-0.382, -0.078, 0.557];
const GPS: [f64; 3] = [0.2209, -0.0515, 1.5785];
const IMU_ABOVE_WHEELS_M: f64 = 0.422;

/// The LocCam as pmslam's camera, worked out here from the published transforms: the IMU
/// frame is the rover's turned by π about z; the reference point is the GPS antenna.
fn loccam() -> CameraParams {
    let yaw_pi = Matrix3::new(-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0);
    let r = rotation_from_quaternion(Q_LOCCAM);
    let r = yaw_pi * Matrix3::from_fn(|i, j| r[i][j]);
    let (yaw_deg, pitch_deg, roll_deg) =
        angles_from_rotation([0, 1, 2].map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]));
    let offset = yaw_pi * (Vector3::from(LOCCAM) - Vector3::from(GPS));
    CameraParams {
        height_m: LOCCAM[2] + IMU_ABOVE_WHEELS_M + WHEEL_RADIUS_M,
        pitch_deg,
        roll_deg,
        yaw_deg,
        intrinsics: Intrinsics::Pinhole { fx_px: 100.0, fy_px: 100.0, cx_px: 63.2, cy_px: 48.1 },
        width_px: 128,
        height_px: 96,
        mount_x_m: offset.x,
        mount_y_m: offset.y,
    }
}

/// `ms` milliseconds after 2015-11-26 12:53 as Katwijk writes times.
fn stamp(ms: u64) -> String {
    let (h, m, s, ms) = clock((12, 53), ms);
    format!("2015_11_26_{h:02}_{m:02}_{s:02}_{ms:03}")
}

/// Milliseconds of the first frame after 12:53 (the logs start a second before it).
const FIRST_MS: u64 = 35_149;

/// Writes `sim` as a Katwijk part folder `src`: the logs run from a second before the first
/// frame to a second after the last; GPS at 4 Hz, the wheels at 10 Hz, the IMU at 20 Hz.
fn katwijk_sample(sim: &Dataset, src: &Path) {
    let frame_ms = |i: usize| FIRST_MS + 500 * i as u64;
    let loccam = src.join("LocCam");
    save_frames(
        sim,
        &|i| loccam.join(format!("LocCam_{}_0.png", stamp(frame_ms(i)))),
        ImageFormat::Png,
    );
    save_frames(
        sim,
        &|i| loccam.join(format!("LocCam_{}_1.png", stamp(frame_ms(i)))),
        ImageFormat::Png,
    );
    let truth = sim.ground_truth().unwrap();
    let t_of = |ms: u64| (ms as f64 - FIRST_MS as f64) / 1000.0;
    let end = frame_ms(sim.len() - 1) + 1000;
    // GPS: latitude and longitude (as the published file holds, despite its name) from the
    // east/north offset by the meridian and prime-vertical radii (second order: below 1e-7 m
    // over the sample's metres).
    let wgs = Ellipsoid::WGS84;
    let phi = ORIGIN[0].to_radians();
    let w = 1.0 - wgs.e2() * phi.sin().powi(2);
    let (m, n) = (wgs.a_m * (1.0 - wgs.e2()) / w.powf(1.5), wgs.a_m / w.sqrt());
    let first = pose_at(truth, t_of(FIRST_MS - 1000));
    let mut gps = String::new();
    for ms in (FIRST_MS - 1000..=end).step_by(250) {
        let [x, y, z, _] = pose_at(truth, t_of(ms));
        let lat = ORIGIN[0] + ((y - first[1]) / m).to_degrees();
        let lon = ORIGIN[1] + ((x - first[0]) / (n * phi.cos())).to_degrees();
        writeln!(gps, "{} 1 {lat} {lon} {} 0.01 0.01 0.02", stamp(ms), ORIGIN[2] + z - first[2])
            .unwrap();
    }
    write(&src.join("gps-utm31.txt"), &gps);
    // IMU: gravity on z (the IMU's z is up), the true turn rate between frames on the gyro's z,
    // half-way between the 20 Hz rows at the frames so the trapezoid rule is exact.
    let mut imu = String::new();
    for ms in (FIRST_MS - 1000 + 25..=end).step_by(50) {
        let t = t_of(ms);
        let j = ((t / 0.5).floor() as isize).clamp(-1, sim.len() as isize - 1);
        let rate = match (usize::try_from(j), usize::try_from(j + 1)) {
            (Ok(a), Ok(b)) if b < truth.len() => {
                wrap_angle(truth[b].heading_rad() - truth[a].heading_rad()) / 0.5
            }
            _ => 0.0,
        };
        writeln!(imu, "{} 0.01 -0.02 9.81 0.001 -0.002 {rate} 0.0 0.0 9.81", stamp(ms)).unwrap();
    }
    write(&src.join("imu.txt"), &imu);
    // Wheels: the commanded distance (what the wheels turn; the truth slipped) over the radius,
    // each wheel with its own offset; steering, rocker and bogies still.
    let commanded = sim.odometry();
    let mut along = vec![0.0];
    for p in commanded.windows(2) {
        let d = (p[1].position_m[0] - p[0].position_m[0])
            .hypot(p[1].position_m[1] - p[0].position_m[1]);
        along.push(along.last().unwrap() + d);
    }
    let mut odometry = String::new();
    for ms in (FIRST_MS - 1000..=end).step_by(100) {
        let t = t_of(ms).clamp(0.0, 0.5 * (sim.len() - 1) as f64);
        let j = ((t / 0.5).floor() as usize).min(sim.len() - 2);
        let s = (t - 0.5 * j as f64) / 0.5;
        let distance = along[j] + s * (along[j + 1] - along[j]);
        write!(odometry, "{}", stamp(ms)).unwrap();
        for k in 0..6 {
            write!(odometry, " {}", distance / WHEEL_RADIUS_M + 0.3 * k as f64).unwrap();
        }
        writeln!(odometry, " 0.0 0.0 0.0 0.0 0.01 -0.02 0.02").unwrap();
    }
    write(&src.join("odometry.txt"), &odometry);
}

/// The sample is 1.2 m long: the heading's chord 0.3 m each side (1 m by default).
fn options(camera: &Path) -> ImportOptions {
    ImportOptions {
        camera: Some(camera.to_path_buf()),
        wheel_radius_m: Some(WHEEL_RADIUS_M),
        heading_baseline_m: 0.3,
        ..ImportOptions::default()
    }
}

/// The intrinsics as a camera file gives them (the dataset ships them as MATLAB objects).
const INTRINSICS: &str = "[camera]\nfx_px = 100.0\nfy_px = 100.0\ncx_px = 63.2\ncy_px = 48.1\n";

fn camera_toml() -> String {
    toml::to_string(&loccam()).unwrap()
}

#[test]
fn a_katwijk_part_imports_with_its_wheel_odometry_and_gps_and_runs() {
    let Prepared { root, sim, src, given } = prepare(
        "katwijk",
        &camera_toml(),
        (10, 1.2),
        "Traverse1/Part1",
        INTRINSICS,
        &katwijk_sample,
    );
    let given = given.as_path();
    let out = root.join("imported");
    let dataset = import(ImportKind::Katwijk, &src, &out, &options(given)).unwrap();
    assert_eq!(dataset.len(), sim.len());

    // The camera from the published extrinsics: the one worked out above (1e-9: the same
    // arithmetic in another order), and that one's rotation is the published one (1e-9: the
    // quaternion normalised; any rotation has yaw, pitch and roll angles).
    assert_camera_near(dataset.camera(), &Camera::new(loccam()).unwrap(), 1e-9);
    let ours = dataset.camera().rover_from_camera().rotation.to_rotation_matrix();
    let r = rotation_from_quaternion(Q_LOCCAM);
    for i in 0..3 {
        for j in 0..3 {
            let published = if i < 2 { -r[i][j] } else { r[i][j] };
            assert!((ours[(i, j)] - published).abs() < 1e-9, "{i},{j}");
        }
    }
    assert!((dataset.camera().params().pitch_deg - 17.945).abs() < 0.01);
    // A LocCam-wide view (f = 100 px for 128 columns: 65°) 17.9° down sees the horizon, its top
    // rows sky: the run below must still finish on such frames.
    let horizon = dataset.camera().horizon_v();
    assert!((1.0..40.0).contains(&horizon), "horizon at row {horizon}");
    for i in 0..sim.len() {
        assert_eq!(dataset.frame(i).unwrap().image, sim.frame(i).unwrap().image);
    }

    // The ground truth: the GPS converted back to metres from the first fix, at the frames
    // (1e-6 m: the small-offset latitude and longitude, the TUM files' 1e-6 m).
    let truth = dataset.ground_truth().unwrap();
    let sim_truth = sim.ground_truth().unwrap();
    let first = pose_at(sim_truth, -1.0);
    for (i, (a, b)) in truth.iter().zip(sim_truth).enumerate() {
        for (k, origin) in first.iter().take(3).enumerate() {
            let e = a.position_m[k] - (b.position_m[k] - origin);
            assert!(e.abs() < 2e-6, "frame {i} axis {k}: {e}");
        }
        let e = wrap_angle(a.heading_rad() - b.heading_rad()).to_degrees();
        assert!(e.abs() < 3.0, "frame {i}: heading off by {e}°");
    }
    // Times: 12:53:35.149 on 2015-11-26 in seconds since 1970 (UTC), half a second apart.
    assert!((truth[0].timestamp_s - 1_448_542_415.149).abs() < 1e-6);

    // The odometry: the wheels' distance (the commanded one, not the slipped truth's) turned
    // by the gyro (the true turns), started at the truth's first pose. The gyro integrates
    // exactly at its 20 Hz rows, which straddle the frames; the heading between two rows is
    // interpolated, off by at most 0.0125 s times the change of turn rate (< 0.2 rad/s): 3e-3.
    let odometry = dataset.odometry();
    assert_eq!(odometry[0].position_m[..2], truth[0].position_m[..2]);
    for i in 1..sim.len() {
        let turn =
            |p: &[pmslam_dataset::TumPose]| wrap_angle(p[i].heading_rad() - p[0].heading_rad());
        assert!((turn(odometry) - turn(sim_truth)).abs() < 3e-3, "frame {i}");
    }
    let length = |p: &[pmslam_dataset::TumPose]| {
        p.windows(2)
            .map(|w| {
                (w[1].position_m[0] - w[0].position_m[0])
                    .hypot(w[1].position_m[1] - w[0].position_m[1])
            })
            .sum::<f64>()
    };
    let ratio = length(odometry) / length(sim.odometry());
    assert!((ratio - 1.0).abs() < 1e-3, "{ratio}");

    let source = dataset.manifest().source.clone().unwrap();
    assert_eq!(source.importer.as_deref(), Some("katwijk"));
    assert!(source.ground_truth.unwrap().contains("latitude and longitude (WGS-84)"));

    let (report, _) = run(&dataset, &root.join("run"));
    assert!(report.ate_aligned.is_some());
}

#[test]
fn malformed_katwijk_parts_name_the_file_and_line() {
    let sample = prepare(
        "katwijk-malformed",
        &camera_toml(),
        (3, 0.2),
        "Part1",
        INTRINSICS,
        &katwijk_sample,
    );
    let (src, given) = (&sample.src, &sample.given);
    let variant = |name: &str| sample.variant(name);
    let attempt = |dir: &Path, options: &ImportOptions| attempt(ImportKind::Katwijk, dir, options);

    let no_radius = ImportOptions { wheel_radius_m: None, ..options(given) };
    let e = attempt(src, &no_radius);
    assert!(e.contains("pass --wheel-radius METRES"), "{e}");

    let e = attempt(src, &ImportOptions { camera: None, ..options(given) });
    assert!(
        e.contains("camera: fx_px, fy_px, cx_px, cy_px (or hfov_deg, vfov_deg) is not known")
            && e.contains("LocCam_calibration.mat"),
        "{e}"
    );

    // A wheel odometry row without its last (right bogie) column.
    let dir = variant("short-odometry");
    let file = dir.join("odometry.txt");
    let line = line_of(&file, &stamp(FIRST_MS));
    edit(
        &file,
        &format!("{}\n{}", " 0.01 -0.02 0.02", stamp(FIRST_MS + 100)),
        &format!("{}\n{}", " 0.01 -0.02", stamp(FIRST_MS + 100)),
    );
    let e = attempt(&dir, &options(given));
    assert!(e.contains(&format!("odometry.txt:{line}: expected 14 fields")), "{e}");

    // A GPS time without its milliseconds.
    let dir = variant("gps-time");
    let file = dir.join("gps-utm31.txt");
    let bad = stamp(FIRST_MS);
    let line = line_of(&file, &bad);
    edit(&file, &bad, &bad[..bad.len() - 4]);
    let e = attempt(&dir, &options(given));
    assert!(
        e.contains(&format!("gps-utm31.txt:{line}: field 1 (time)"))
            && e.contains("is not YYYY_MM_DD_HH_MM_SS_mmm"),
        "{e}"
    );

    // An IMU whose z is not the accelerometer's (columns in another order).
    let dir = variant("imu-columns");
    let file = dir.join("imu.txt");
    let text = std::fs::read_to_string(&file).unwrap().replace(" 9.81 0.001", " 0.001 9.81");
    write(&file, &text);
    let e = attempt(&dir, &options(given));
    assert!(
        e.contains("imu.txt: field 4 averages") && e.contains("expected the accelerometer's z"),
        "{e}"
    );

    // GPS positions that are neither degrees nor UTM metres.
    let dir = variant("gps-units");
    let file = dir.join("gps-utm31.txt");
    let text = std::fs::read_to_string(&file).unwrap();
    let row = text.lines().next().unwrap();
    let fields: Vec<&str> = row.split(' ').collect();
    edit(&file, row, &format!("{} 1 5219843.0 439287.0 {}", fields[0], fields[4..].join(" ")));
    let e = attempt(&dir, &options(given));
    assert!(
        e.contains("gps-utm31.txt:1: fields 3-4") && e.contains("neither latitude and longitude"),
        "{e}"
    );
}
