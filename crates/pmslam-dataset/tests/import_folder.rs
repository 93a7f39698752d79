//! `pmslam import folder`: a simulated traverse written out as a plain folder (frames in
//! name order, the TUM files, camera.toml) and imported back is the same dataset, and the
//! pipeline gives the same trajectory on it, bit for bit; malformed folders are refused with
//! the file and line.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

mod import_common;

use std::fs;
use std::path::Path;

use image::ImageFormat;
use import_common::{err, recipe, render, run, scratch, write};
use pmslam_dataset::Dataset;
use pmslam_dataset::import::{ImportKind, ImportOptions, import};

const CAMERA: &str = "height_m = 1.5\npitch_deg = 35.0\nhfov_deg = 50.0\nvfov_deg = 40.0\nwidth_px = 96\nheight_px = 72\nmount_x_m = 0.2\nmount_y_m = 0.0";

/// Writes `dataset` as a folder sample: frames as `format` files named so that their name
/// order is the frame order, the pose files copied, the camera as camera.toml.
fn folder_sample(dataset: &Dataset, dir: &Path, format: ImageFormat, ext: &str) {
    fs::create_dir_all(dir.join("images")).unwrap();
    for i in 0..dataset.len() {
        let frame = dataset.frame(i).unwrap().image;
        frame
            .save_with_format(dir.join("images").join(format!("shot-{i:04}.{ext}")), format)
            .unwrap();
    }
    for file in ["odometry.tum", "groundtruth.tum"] {
        fs::copy(dataset.root().join(file), dir.join(file)).unwrap();
    }
    #[derive(serde::Serialize)]
    struct CameraFile {
        camera: pmslam_depth::Camera,
    }
    let text = toml::to_string(&CameraFile { camera: *dataset.camera() }).unwrap();
    write(&dir.join("camera.toml"), &text);
}

/// A `frames`-frame traverse written as a `folder` sample of PNGs in a scratch folder named
/// after `name`: the rendered dataset, the sample's folder, and an output folder beside it.
fn png_sample(name: &str, frames: usize) -> (Dataset, std::path::PathBuf, std::path::PathBuf) {
    let root = scratch(&format!("folder-{name}"));
    let original = render(recipe(name, CAMERA, frames, 0.2), &root.join("sim"));
    let src = root.join("sample");
    folder_sample(&original, &src, ImageFormat::Png, "png");
    (original, src, root.join("out"))
}

#[test]
fn a_fixture_written_as_a_folder_imports_back_to_the_same_trajectory() {
    let root = scratch("folder-round-trip");
    let original = render(recipe("folder", CAMERA, 14, 0.7), &root.join("sim"));
    for (format, ext) in [(ImageFormat::Png, "png"), (ImageFormat::Pnm, "pgm")] {
        let src = root.join(format!("sample-{ext}"));
        folder_sample(&original, &src, format, ext);
        let out = root.join(format!("imported-{ext}"));
        let imported = import(ImportKind::Folder, &src, &out, &ImportOptions::default()).unwrap();
        // The same poses, bit for bit (the TUM files are copied unchanged), the same camera,
        // the same frames (PNG and PGM are lossless).
        assert_eq!(imported.odometry(), original.odometry());
        assert_eq!(imported.ground_truth(), original.ground_truth());
        assert_eq!(imported.camera(), original.camera());
        for i in 0..original.len() {
            assert_eq!(imported.frame(i).unwrap().image, original.frame(i).unwrap().image);
        }
        // Read in place: the manifest lists the sample's files.
        let list = fs::read_to_string(out.join("frames.txt")).unwrap();
        assert_eq!(list.lines().count(), original.len());
        assert!(list.lines().all(|l| Path::new(l).is_absolute() && l.ends_with(ext)));
        assert!(!out.join("frames").exists());
        let source = imported.manifest().source.clone().unwrap();
        assert_eq!(source.importer.as_deref(), Some("folder"));
        // The pipeline gives the same trajectory on both, bit for bit.
        let (_, a) = run(&original, &root.join(format!("run-original-{ext}")));
        let (report, b) = run(&imported, &root.join(format!("run-imported-{ext}")));
        assert_eq!(a, b, "{ext}");
        assert!(report.ate_aligned.is_some());
    }
}

#[test]
fn frames_can_be_copied_and_a_dataset_is_not_overwritten_unasked() {
    let (original, src, out) = png_sample("copy", 4);
    let options = ImportOptions { copy_frames: true, ..ImportOptions::default() };
    let copied = import(ImportKind::Folder, &src, &out, &options).unwrap();
    assert!(out.join("frames/000003.png").is_file() && !out.join("frames.txt").exists());
    assert_eq!(copied.frame(3).unwrap().image, original.frame(3).unwrap().image);
    let e = err(import(ImportKind::Folder, &src, &out, &ImportOptions::default()));
    assert!(e.contains("already holds a dataset (dataset.toml): pass --force"), "{e}");
    let forced = ImportOptions { force: true, ..ImportOptions::default() };
    let listed = import(ImportKind::Folder, &src, &out, &forced).unwrap();
    assert!(!out.join("frames").exists() && out.join("frames.txt").is_file());
    assert_eq!(listed.len(), 4);
    let e = err(import(ImportKind::Folder, &src, &src, &ImportOptions::default()));
    assert!(e.contains("the output folder is the source folder"), "{e}");
}

#[test]
fn malformed_folders_name_the_file_and_line() {
    let root = scratch("folder-malformed");
    let original = render(recipe("bad", CAMERA, 3, 0.2), &root.join("sim"));
    let fresh = |name: &str| {
        let src = root.join(name);
        folder_sample(&original, &src, ImageFormat::Png, "png");
        src
    };
    let attempt = |src: &Path| {
        err(import(ImportKind::Folder, src, &src.with_extension("out"), &ImportOptions::default()))
    };

    let src = fresh("no-camera");
    fs::remove_file(src.join("camera.toml")).unwrap();
    let e = attempt(&src);
    assert!(e.contains("camera.toml: missing: expected a [camera] section"), "{e}");

    let src = fresh("bad-camera-key");
    let text = fs::read_to_string(src.join("camera.toml")).unwrap();
    write(&src.join("camera.toml"), &text.replace("pitch_deg", "pitch_degs"));
    let e = attempt(&src);
    assert!(e.contains("camera.toml:") && e.contains("camera.pitch_degs: unknown field"), "{e}");

    let src = fresh("camera-range");
    let text = fs::read_to_string(src.join("camera.toml")).unwrap();
    write(&src.join("camera.toml"), &text.replace("pitch_deg = 35.0", "pitch_deg = 120.0"));
    let e = attempt(&src);
    let line = text.lines().position(|l| l.starts_with("pitch_deg")).unwrap() + 1;
    assert!(
        e.contains(&format!(
            "camera.toml:{line}:1: camera.pitch_deg: must be in [-90, 90], found 120"
        )),
        "{e}"
    );

    let src = fresh("camera-size");
    let text = fs::read_to_string(src.join("camera.toml")).unwrap();
    write(&src.join("camera.toml"), &text.replace("width_px = 96", "width_px = 97"));
    let e = attempt(&src);
    assert!(e.contains("camera.width_px: 97 differs from the frames' 96 x 72 pixels"), "{e}");

    let src = fresh("rows");
    let text = fs::read_to_string(src.join("odometry.tum")).unwrap();
    let short: Vec<&str> = text.lines().take(text.lines().count() - 1).collect();
    write(&src.join("odometry.tum"), &(short.join("\n") + "\n"));
    let e = attempt(&src);
    assert!(e.contains("odometry.tum: 2 rows, but images/ holds 3 frames"), "{e}");

    let src = fresh("bad-row");
    let text = fs::read_to_string(src.join("groundtruth.tum")).unwrap();
    write(&src.join("groundtruth.tum"), &text.replacen("\n0.5 ", "\n0.5 x ", 1));
    let e = attempt(&src);
    assert!(e.contains("groundtruth.tum:3: expected 8 fields, found 9"), "{e}");

    let src = fresh("no-images");
    fs::remove_dir_all(src.join("images")).unwrap();
    let e = attempt(&src);
    assert!(e.contains("images") && e.contains("expected a folder of frames"), "{e}");

    let src = fresh("not-an-image");
    write(&src.join("images/shot-0001.png"), "not an image");
    let e = attempt(&src);
    assert!(e.contains("shot-0001.png") && e.contains("not a readable frame"), "{e}");
}

#[test]
fn a_frame_list_is_checked_line_by_line() {
    let (original, src, out) = png_sample("list", 3);
    import(ImportKind::Folder, &src, &out, &ImportOptions::default()).unwrap();
    let manifest = out.join("dataset.toml");
    let list = out.join("frames.txt");
    let text = fs::read_to_string(&list).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let open_err = || Dataset::open(&out).unwrap_err().to_string();
    let reset = || fs::write(&list, &text).unwrap();

    // Relative paths read as well as absolute ones (relative to the dataset folder).
    let relative = format!("../sample/images/shot-0000.png\n{}\n{}\n", lines[1], lines[2]);
    fs::write(&list, relative).unwrap();
    assert_eq!(
        Dataset::open(&out).unwrap().frame(0).unwrap().image,
        original.frame(0).unwrap().image
    );

    fs::write(&list, format!("{}\n\n{}\n", lines[0], lines[2])).unwrap();
    let e = open_err();
    assert!(e.contains("frames.txt:2: an empty line"), "{e}");

    fs::write(&list, format!("{}\n{}\n", lines[0], lines[1])).unwrap();
    let e = open_err();
    assert!(e.contains("frames.txt: 2 rows, but the manifest has 3 frames"), "{e}");

    fs::write(
        &list,
        format!("{}\n{}/missing.png\n{}\n", lines[0], src.parent().unwrap().display(), lines[2]),
    )
    .unwrap();
    let e = open_err();
    assert!(e.contains("frame 1 (") && e.contains("missing.png): missing"), "{e}");
    reset();

    let manifest_text = fs::read_to_string(&manifest).unwrap();
    let both = manifest_text.replace("frame_list = ", "frames_dir = \"frames\"\nframe_list = ");
    fs::write(&manifest, both).unwrap();
    let e = open_err();
    assert!(
        e.contains("dataset.toml:")
            && e.contains("frame_list: frames_dir and frame_list are exclusive"),
        "{e}"
    );
    let neither: String = manifest_text
        .lines()
        .filter(|l| !l.starts_with("frame_list"))
        .map(|l| format!("{l}\n"))
        .collect();
    fs::write(&manifest, neither).unwrap();
    let e = open_err();
    assert!(e.contains("frames_dir: missing: give frames_dir"), "{e}");
}
