//! `pmslam import madmax`: a simulated traverse written as a MADMAX sequence as published
//! (`img_rect_left/img_rect_left_<nanoseconds>.png` and the right camera's, comma-separated
//! `ground_truth/gt_5DoF_gnss.csv` with `%` comments, 19 columns), with the camera's
//! extrinsics of granite's `madmax_calib_mono.json`, imported, and run.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

mod import_common;

use std::fmt::Write as _;
use std::path::Path;

use image::ImageFormat;
use import_common::{
    Prepared, assert_camera_near, attempt, edit, line_of, pose_at, prepare, run, save_frames, write,
};
use pmslam_dataset::Dataset;
use pmslam_dataset::import::camera::{angles_from_rotation, rotation_from_quaternion};
use pmslam_dataset::import::madmax::{GRANITE_IMU_CAMERA, GRANITE_IMU_IN_GT_M};
use pmslam_dataset::import::{ImportKind, ImportOptions, import};
use pmslam_depth::{Camera, CameraParams, Intrinsics, wrap_angle};

/// granite's `T_imu_cam` of the left camera: position (m), quaternion x, y, z, w (the
/// importer's constant, checked against granite's file when it was written).
const T_IMU_CAM: [f64; 7] = GRANITE_IMU_CAMERA;
/// granite's `T_imu_B`: the IMU in the ground truth's frame (its converter adds it to each
/// ground-truth pose), m.
const IMU_IN_GT: [f64; 3] = GRANITE_IMU_IN_GT_M;
/// The first frame's time, nanoseconds since 1970 (October 2018).
const FIRST_NS: u64 = 1_539_950_000_123_456_789;

fn camera() -> CameraParams {
    let [x, y, _, qx, qy, qz, qw] = T_IMU_CAM;
    let (yaw_deg, pitch_deg, roll_deg) =
        angles_from_rotation(rotation_from_quaternion([qx, qy, qz, qw]));
    CameraParams {
        height_m: 0.9,
        pitch_deg,
        roll_deg,
        yaw_deg,
        intrinsics: Intrinsics::Pinhole { fx_px: 200.0, fy_px: 200.0, cx_px: 64.5, cy_px: 46.0 },
        width_px: 128,
        height_px: 96,
        mount_x_m: IMU_IN_GT[0] + x,
        mount_y_m: IMU_IN_GT[1] + y,
    }
}

/// Intrinsics for the sample's small frames and the height (not published), as a camera file.
const GIVEN: &str =
    "[camera]\nheight_m = 0.9\nfx_px = 200.0\nfy_px = 200.0\ncx_px = 64.5\ncy_px = 46.0\n";

const HEADER: &str = "% time [s], sec, nsec, x [m], y [m], z [m], sigma_x, sigma_y, sigma_z, q_w, q_x, q_y, q_z, sigma_roll, sigma_pitch, sigma_yaw, v_x [m/s], v_y [m/s], v_z [m/s]";

/// Writes `sim` as the MADMAX sequence folder `src`: the ground truth at 10 Hz from a second
/// before the first frame to a second after the last (the IMU's pose: the simulator's rover).
fn madmax_sample(sim: &Dataset, src: &Path) {
    let ns = |i: usize| FIRST_NS + 500_000_000 * i as u64;
    for side in ["left", "right"] {
        let dir = src.join(format!("img_rect_{side}"));
        save_frames(sim, &|i| dir.join(format!("img_rect_{side}_{}.png", ns(i))), ImageFormat::Png);
    }
    let truth = sim.ground_truth().unwrap();
    let mut gt = format!("{HEADER}\n");
    let (first_s, first_frac) = (FIRST_NS / 1_000_000_000, FIRST_NS % 1_000_000_000);
    for k in 0..(10 * (sim.len() - 1) / 2 + 21) {
        // 0.1 s steps from a second before the first frame, exact in nanoseconds.
        let t_ns = first_frac + 100_000_000 * k as u64;
        let (sec, nsec) = (first_s - 1 + t_ns / 1_000_000_000, t_ns % 1_000_000_000);
        let [x, y, z, h] = pose_at(truth, (k as f64 - 10.0) * 0.1);
        let (s, c) = (0.5 * h).sin_cos();
        writeln!(gt, "{sec}.{nsec:09}, {sec}, {nsec}, {x}, {y}, {z}, 0.02, 0.02, 0.05, {c}, 0.0, 0.0, {s}, 0.001, 0.001, 0.01, 0.1, 0.0, 0.0").unwrap();
    }
    write(&src.join("ground_truth/gt_5DoF_gnss.csv"), &gt);
}

fn options(camera: &Path) -> ImportOptions {
    ImportOptions { camera: Some(camera.to_path_buf()), ..ImportOptions::default() }
}

#[test]
fn a_madmax_sequence_imports_with_a_made_odometry_and_runs() {
    let camera_toml = toml::to_string(&camera()).unwrap();
    let Prepared { root, sim, src, given } =
        prepare("madmax", &camera_toml, (10, 0.9), "A-0", GIVEN, &madmax_sample);
    let given = given.as_path();
    let out = root.join("imported");
    let dataset = import(ImportKind::Madmax, &src, &out, &options(given)).unwrap();
    assert_eq!(dataset.len(), sim.len());

    // granite's extrinsics: about 28.3° down, straight ahead (1e-9: the same arithmetic), and
    // the camera's rotation is granite's (1e-9: the quaternion normalised).
    assert_camera_near(dataset.camera(), &Camera::new(camera()).unwrap(), 1e-9);
    assert!((dataset.camera().params().pitch_deg - 28.309).abs() < 0.01);
    let ours = dataset.camera().rover_from_camera().rotation.to_rotation_matrix();
    let r = rotation_from_quaternion([T_IMU_CAM[3], T_IMU_CAM[4], T_IMU_CAM[5], T_IMU_CAM[6]]);
    for i in 0..3 {
        for j in 0..3 {
            assert!((ours[(i, j)] - r[i][j]).abs() < 1e-9, "{i},{j}");
        }
    }
    let list = std::fs::read_to_string(out.join("frames.txt")).unwrap();
    assert!(list.lines().all(|l| l.contains("img_rect_left/img_rect_left_")), "{list}");

    // The ground truth: the file's positions and the quaternion's yaw at the frames (1e-6 m
    // and rad: the TUM files' precision; the frames' times lie on the file's rows).
    let truth = dataset.ground_truth().unwrap();
    let sim_truth = sim.ground_truth().unwrap();
    for (i, (a, b)) in truth.iter().zip(sim_truth).enumerate() {
        for k in 0..3 {
            assert!((a.position_m[k] - b.position_m[k]).abs() < 2e-6, "frame {i} axis {k}");
        }
        assert!(wrap_angle(a.heading_rad() - b.heading_rad()).abs() < 1e-6, "frame {i}");
        let dt = a.timestamp_s - truth[0].timestamp_s - 0.5 * i as f64;
        assert!(dt.abs() < 1e-6, "frame {i}: {dt}");
    }
    assert!((truth[0].timestamp_s - 1_539_950_000.123_456_8).abs() < 1e-6);

    // The odometry is made from the truth with the seeded slip: not the truth, 1 % to 10 % of
    // the path off at the end; the same seed the same bits, another seed another odometry.
    let odometry = dataset.odometry();
    let last = sim.len() - 1;
    let gap = (odometry[last].position_m[0] - truth[last].position_m[0])
        .hypot(odometry[last].position_m[1] - truth[last].position_m[1]);
    assert!((0.009..0.09).contains(&gap), "{gap}");
    let seeded = |seed: u64, dir: &str| {
        let mut o = options(given);
        o.slip.seed = seed;
        import(ImportKind::Madmax, &src, &root.join(dir), &o).unwrap().odometry().to_vec()
    };
    assert_eq!(seeded(1, "seed-1"), odometry);
    assert_ne!(seeded(2, "seed-2"), odometry);

    let source = dataset.manifest().source.clone().unwrap();
    assert_eq!(source.importer.as_deref(), Some("madmax"));
    assert!(source.odometry.unwrap().contains("made (the sequence ships no odometry)"));
    assert!(source.camera.unwrap().contains("granite's madmax_calib_mono.json T_imu_cam"));

    let (report, _) = run(&dataset, &root.join("run"));
    assert!(report.ate_aligned.is_some());
}

#[test]
fn malformed_madmax_sequences_name_the_file_and_line() {
    let camera_toml = toml::to_string(&camera()).unwrap();
    let sample = prepare("madmax-malformed", &camera_toml, (3, 0.2), "A-0", GIVEN, &madmax_sample);
    let (root, src, given) = (&sample.root, &sample.src, &sample.given);
    let variant = |name: &str| sample.variant(name);
    let attempt = |dir: &Path, options: &ImportOptions| attempt(ImportKind::Madmax, dir, options);

    // Frames of a size granite's calibration is not for, and no intrinsics given.
    let e = attempt(src, &ImportOptions::default());
    assert!(e.contains("128x96 pixels, and no calibration/camera_rect_left_info.txt"), "{e}");
    // The height is not published.
    let only_intrinsics = root.join("intrinsics.toml");
    write(&only_intrinsics, "[camera]\nfx_px = 200.0\nfy_px = 200.0\n");
    let e = attempt(src, &options(&only_intrinsics));
    assert!(e.contains("camera: height_m is not known: MADMAX does not publish"), "{e}");

    // A heading baseline that is not a length.
    let e = attempt(src, &ImportOptions { heading_baseline_m: f64::NAN, ..options(given) });
    assert!(
        e.contains("the heading baseline must be a positive number of metres, found NaN"),
        "{e}"
    );

    // A ground-truth row cut short of the quaternion's z.
    let dir = variant("short-row");
    let file = dir.join("ground_truth/gt_5DoF_gnss.csv");
    let text = std::fs::read_to_string(&file).unwrap();
    let row = text.lines().nth(3).unwrap();
    let cut: Vec<&str> = row.split(", ").take(12).collect();
    edit(&file, row, &cut.join(", "));
    let e = attempt(&dir, &options(given));
    assert!(e.contains("gt_5DoF_gnss.csv:4: expected 13 fields"), "{e}");

    // A time that is not a number.
    let dir = variant("bad-time");
    let file = dir.join("ground_truth/gt_5DoF_gnss.csv");
    let text = std::fs::read_to_string(&file).unwrap();
    let row = text.lines().nth(2).unwrap().to_string();
    let line = line_of(&file, &row);
    edit(&file, &row, &row.replacen('.', ":", 1));
    let e = attempt(&dir, &options(given));
    assert!(e.contains(&format!("gt_5DoF_gnss.csv:{line}: field 1 (time, s)")), "{e}");

    // A frame name whose time is not nanoseconds.
    let dir = variant("bad-name");
    let frames = dir.join("img_rect_left");
    let first = frames.join(format!("img_rect_left_{FIRST_NS}.png"));
    std::fs::rename(&first, frames.join("img_rect_left_15399500001234x.png")).unwrap();
    let e = attempt(&dir, &options(given));
    assert!(
        e.contains("img_rect_left_15399500001234x.png: `15399500001234x`")
            && e.contains("is not a time in nanoseconds"),
        "{e}"
    );

    // No ground truth.
    let dir = variant("no-gt");
    std::fs::remove_dir_all(dir.join("ground_truth")).unwrap();
    let e = attempt(&dir, &options(given));
    assert!(e.contains("gt_5DoF_gnss.csv"), "{e}");
}
