//! `pmslam import devon`: a simulated traverse written in the Devon Island rover navigation
//! dataset's published layout (grey rectified 512x384 left and right PGM frames of the
//! traverse's image numbers, split over two section folders; `logs/image-times.txt` with ISO
//! times; `logs/gps-topocentric.txt`; the published intrinsics), imported, and run.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

mod import_common;

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use image::ImageFormat;
use import_common::{
    Prepared, assert_camera_near, attempt, clock, edit, line_of, prepare, run, save_frames, write,
};
use pmslam_dataset::Dataset;
use pmslam_dataset::import::{ImportKind, ImportOptions, import};
use pmslam_depth::{Camera, CameraParams, Intrinsics, wrap_angle};

/// The published intrinsics of the grey rectified 512x384 images (the Robotics Toolbox's
/// `DatasetReaderASRLDevonIsland.cpp` and the dataset's page give the same numbers).
const F: f64 = 387.599884033;
const CX: f64 = 253.755615234;
const CY: f64 = 185.114852905;
/// The traverse's image number of the sample's first frame (image numbers start at 1).
const FIRST: usize = 101;
/// The log rows before and after the sample's frames (the logs cover the whole traverse).
const MARGIN: usize = 4;

fn camera_toml() -> String {
    format!(
        "height_m = 1.0\npitch_deg = 40.0\nfx_px = {F}\nfy_px = {F}\ncx_px = {CX}\ncy_px = {CY}\nwidth_px = 512\nheight_px = 384\nmount_x_m = 0.0\nmount_y_m = 0.0"
    )
}

/// The ISO time of image `index`: 2009-08-03T14:25 plus half a second an image.
fn iso(index: usize) -> String {
    let (h, m, s, ms) = clock((14, 25), 500 * index as u64);
    format!("2009-08-03T{h:02}:{m:02}:{s:02}.{ms:03}")
}

/// Writes `sim` in the Devon Island layout under `src`.
fn devon_sample(sim: &Dataset, src: &Path) {
    let half = sim.len() / 2;
    let name = |i: usize, side: &str| {
        let section = if i < half { "s00" } else { "s01" };
        src.join("grey-rectified-512x384")
            .join(format!("grey-rectified-512x384-{section}"))
            .join(format!("grey-rectified-{side}-{:06}.pgm", FIRST + i))
    };
    save_frames(sim, &|i| name(i, "left"), ImageFormat::Pnm);
    save_frames(sim, &|i| name(i, "right"), ImageFormat::Pnm);
    let truth = sim.ground_truth().unwrap();
    let (mut times, mut gps) = (String::new(), String::new());
    for index in 1..FIRST + sim.len() + MARGIN {
        writeln!(times, "{index} {}", iso(index)).unwrap();
        // Outside the sample the rover is somewhere else (far from its frames).
        let p = match index.checked_sub(FIRST).and_then(|i| truth.get(i)) {
            Some(pose) => pose.position_m,
            None => [50.0 + index as f64, -20.0, 3.0],
        };
        writeln!(gps, "{index} {} {} {}", p[0], p[1], p[2]).unwrap();
    }
    write(&src.join("logs/image-times.txt"), &times);
    write(&src.join("logs/gps-topocentric.txt"), &gps);
}

/// The sample is 1.5 m long: the heading's chord 0.4 m each side (1 m by default).
/// The camera's height and pitch, which the dataset does not publish.
const GIVEN: &str = "[camera]\nheight_m = 1.0\npitch_deg = 40.0\n";

fn options(camera: &Path) -> ImportOptions {
    ImportOptions {
        camera: Some(camera.to_path_buf()),
        heading_baseline_m: 0.4,
        ..ImportOptions::default()
    }
}

#[test]
fn a_devon_island_sample_imports_with_the_published_intrinsics_and_runs() {
    // The camera's mount on the pushcart is not published: given in a camera file.
    let Prepared { root, sim, src, given } =
        prepare("devon", &camera_toml(), (12, 1.5), "devon-island", GIVEN, &devon_sample);
    let given = given.as_path();
    let out = root.join("imported");
    let dataset = import(ImportKind::Devon, &src, &out, &options(given)).unwrap();
    assert_eq!(dataset.len(), sim.len());

    // The camera: the published intrinsics, the given height and pitch (exact: the same
    // numbers, parsed from the same decimal text).
    let expected = Camera::new(CameraParams {
        height_m: 1.0,
        pitch_deg: 40.0,
        intrinsics: Intrinsics::Pinhole { fx_px: F, fy_px: F, cx_px: CX, cy_px: CY },
        width_px: 512,
        height_px: 384,
        ..CameraParams::PAPER
    })
    .unwrap();
    assert_camera_near(dataset.camera(), &expected, 0.0);
    assert_eq!(dataset.camera(), sim.camera());

    // The frames: the left ones, in image order across the sections, read in place.
    let list = fs::read_to_string(out.join("frames.txt")).unwrap();
    for (i, line) in list.lines().enumerate() {
        assert!(line.ends_with(&format!("grey-rectified-left-{:06}.pgm", FIRST + i)), "{line}");
        assert_eq!(dataset.frame(i).unwrap().image, sim.frame(i).unwrap().image);
    }

    // The ground truth: the GPS positions at the frames (the TUM files' 1e-6 m), the times
    // half a second apart (1e-6 s: 2009 in seconds since 1970 is 1.2e9, its ulp 2.4e-7 s).
    let truth = dataset.ground_truth().unwrap();
    let sim_truth = sim.ground_truth().unwrap();
    let t0 = truth[0].timestamp_s;
    assert!((t0 - 1_249_309_550.5).abs() < 1e-6, "{t0}");
    for (i, (a, b)) in truth.iter().zip(sim_truth).enumerate() {
        assert!((a.timestamp_s - t0 - 0.5 * i as f64).abs() < 1e-6);
        for k in 0..3 {
            assert!((a.position_m[k] - b.position_m[k]).abs() <= 1e-6, "frame {i}");
        }
        // The heading made from the track's direction against the simulator's true heading:
        // the true path is the commanded line bent by 0.4° of heading noise a step, so the
        // chord over ±1 m follows the line within a few degrees.
        let e = wrap_angle(a.heading_rad() - b.heading_rad()).to_degrees();
        assert!(e.abs() < 3.0, "frame {i}: heading off by {e}°");
    }

    // The odometry is made (the pushcart has none): it starts at the truth, and drifts from it
    // by the seeded slip (4 % ± 3 % a step: the last frame 1 % to 10 % of the path away).
    let odometry = dataset.odometry();
    assert_eq!(odometry[0].position_m[..2], truth[0].position_m[..2]);
    let last = sim.len() - 1;
    let gap = (odometry[last].position_m[0] - truth[last].position_m[0])
        .hypot(odometry[last].position_m[1] - truth[last].position_m[1]);
    assert!((0.015..0.15).contains(&gap), "{gap}");
    let again = import(ImportKind::Devon, &src, &root.join("again"), &options(given)).unwrap();
    assert_eq!(again.odometry(), odometry);

    let source = dataset.manifest().source.clone().unwrap();
    assert_eq!(source.importer.as_deref(), Some("devon"));
    assert!(source.odometry.unwrap().starts_with("made"));
    assert!(source.camera.unwrap().contains("height_m, pitch_deg from"));

    let (report, _) = run(&dataset, &root.join("run"));
    assert!(report.ate_aligned.is_some());
}

#[test]
fn malformed_devon_island_samples_name_the_file_and_line() {
    let sample =
        prepare("devon-malformed", &camera_toml(), (3, 0.2), "devon-island", GIVEN, &devon_sample);
    let (src, given) = (&sample.src, &sample.given);
    let variant = |name: &str| sample.variant(name);
    let attempt = |dir: &Path, options: &ImportOptions| attempt(ImportKind::Devon, dir, options);

    // No camera file: the unpublished height is asked for.
    let e = attempt(src, &ImportOptions::default());
    assert!(
        e.contains("camera: height_m is not known: the Devon Island dataset does not publish"),
        "{e}"
    );

    // A time that is not ISO 8601 (a space for the T).
    let dir = variant("bad-time");
    let times = dir.join("logs/image-times.txt");
    let line = line_of(&times, &format!("{FIRST} "));
    edit(&times, &iso(FIRST), &iso(FIRST).replace('T', "t"));
    let e = attempt(&dir, &options(given));
    assert!(
        e.contains(&format!("image-times.txt:{line}: field 2 (time)"))
            && e.contains("is not YYYY-MM-DDTHH:MM:SS"),
        "{e}"
    );

    // A GPS row without its elevation.
    let dir = variant("short-gps");
    let gps = dir.join("logs/gps-topocentric.txt");
    let line = line_of(&gps, &format!("{} ", FIRST + 1));
    let row = fs::read_to_string(&gps).unwrap().lines().nth(line - 1).unwrap().to_string();
    edit(&gps, &row, &row[..row.rfind(' ').unwrap()]);
    let e = attempt(&dir, &options(given));
    assert!(e.contains(&format!("gps-topocentric.txt:{line}: expected 4 fields")), "{e}");

    // A frame the times log does not have.
    let dir = variant("no-time");
    let times = dir.join("logs/image-times.txt");
    edit(&times, &format!("\n{} ", FIRST + 2), "\n#");
    let e = attempt(&dir, &options(given));
    assert!(e.contains(&format!("image-times.txt: no row for image {}", FIRST + 2)), "{e}");

    // No logs at all.
    let dir = variant("no-logs");
    fs::remove_dir_all(dir.join("logs")).unwrap();
    let e = attempt(&dir, &options(given));
    assert!(e.contains("logs/image-times.txt: missing: expected the image times log"), "{e}");

    // Frames of another size need their own intrinsics.
    let dir = variant("small");
    let first = dir.join(format!(
        "grey-rectified-512x384/grey-rectified-512x384-s00/grey-rectified-left-{FIRST:06}.pgm"
    ));
    image::GrayImage::new(256, 192).save_with_format(&first, ImageFormat::Pnm).unwrap();
    let e = attempt(&dir, &options(given));
    assert!(e.contains("256x192 pixels: the published intrinsics are for the 512x384"), "{e}");
}
