//! `pmslam::export` and `pmslam features`: the peers' CSV formats, checked against the
//! detectors called directly, and the bad-input contract (earlier images' files complete, the
//! failing file named, colliding outputs refused before anything is written).

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test code: a failed unwrap is a failed test"
)]

use std::path::{Path, PathBuf};
use std::process::Command;

use image::{GrayImage, Luma};
use pmslam::Error;
use pmslam::config::{FeatureKind, FeaturesConfig};
use pmslam::export::write_features;
use pmslam::features::saliency::{Saliency, SaliencyParams};
use pmslam::features::surf::{Kernels, Surf};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pmslam-export-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A textured frame with dark blobs (SURF points and saliency blobs both).
fn frame(seed: u32) -> GrayImage {
    GrayImage::from_fn(160, 128, |x, y| {
        let (xf, yf) = (x as f32, y as f32);
        let mut v = 128.0 + 40.0 * (xf * 0.21 + seed as f32).sin() * (yf * 0.17).cos();
        for (cx, cy, r) in [(40.0, 40.0, 7.0), (110.0, 70.0, 10.0), (70.0, 100.0, 5.0)] {
            let d2 = (xf - cx - seed as f32).powi(2) + (yf - cy).powi(2);
            v -= 90.0 * (-d2 / (2.0 * r * r)).exp();
        }
        Luma([v.clamp(0.0, 255.0) as u8])
    })
}

fn save(dir: &Path, name: &str, img: &GrayImage) -> PathBuf {
    let p = dir.join(name);
    img.save(&p).unwrap();
    p
}

/// The data rows of a CSV (no `#` line, no header).
fn rows(path: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    lines.next().expect("a header");
    lines.map(|l| l.split(',').map(|f| f.parse().unwrap()).collect()).collect()
}

/// A scratch folder `name` holding test frame `k` as `file`: the folder, the frame, its path
/// and the output folder to write into.
fn one_frame(name: &str, k: u32, file: &str) -> (PathBuf, GrayImage, PathBuf, PathBuf) {
    let dir = scratch(name);
    let img = frame(k);
    let png = save(&dir, file, &img);
    let out = dir.join("out");
    (dir, img, png, out)
}

#[test]
fn surf_files_hold_exactly_what_the_detector_returns() {
    let (dir, img, png, out) = one_frame("surf", 0, "a.png");
    let cfg = FeaturesConfig::default();
    let written = write_features(FeatureKind::Surf, &cfg, &[png], &out, |_| {}).unwrap();
    let direct = Surf::new(cfg.surf.clone(), Kernels::detect()).unwrap().detect_and_describe(&img);
    assert!(!direct.keypoints.is_empty());
    assert_eq!(written[0].features, direct.keypoints.len());
    let kp = rows(&out.join("a.kp.csv"));
    let desc = rows(&out.join("a.desc.csv"));
    assert_eq!((kp.len(), desc.len()), (direct.keypoints.len(), direct.keypoints.len()));
    // `{}` prints the shortest representation that parses back to the same f32: exact.
    for ((row, k), (d, e)) in
        kp.iter().zip(&direct.keypoints).zip(desc.iter().zip(&direct.descriptors))
    {
        assert_eq!((row[0] as f32, row[1] as f32, row[2] as f32), (k.x, k.y, k.scale));
        let degrees = f64::from(k.angle.unwrap()).to_degrees().rem_euclid(360.0);
        assert!((row[3] - degrees).abs() <= 5e-5, "angle printed to 4 decimals");
        assert_eq!(d.len(), 64);
        assert!(d.iter().zip(&e.values).all(|(a, b)| *a as f32 == *b));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn saliency_files_hold_the_blobs_as_keypoints() {
    let (dir, img, png, out) = one_frame("sal", 1, "b.png");
    let cfg = FeaturesConfig { saliency: SaliencyParams::default(), ..FeaturesConfig::default() };
    write_features(FeatureKind::Saliency, &cfg, &[png], &out, |_| {}).unwrap();
    let blobs = Saliency::new(cfg.saliency.clone()).unwrap().detect(&img);
    assert!(!blobs.is_empty());
    let kp = rows(&out.join("b.kp.csv"));
    assert_eq!(kp.len(), blobs.len());
    for (row, b) in kp.iter().zip(&blobs) {
        assert_eq!(
            [row[0], row[1], row[2], row[3]],
            [b.centroid[0], b.centroid[1], b.radius_px(), -1.0]
        );
    }
    assert!(!out.join("b.desc.csv").exists(), "blobs have no 64-D descriptor file");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_corrupt_image_is_named_after_the_earlier_images_are_written() {
    let dir = scratch("corrupt");
    let good = save(&dir, "good.png", &frame(2));
    let bad = dir.join("bad.png");
    std::fs::write(&bad, b"\x89PNG\r\n\x1a\n not really").unwrap();
    let missing = dir.join("missing.png");
    let cfg = FeaturesConfig::default();
    for (second, name) in [(&bad, "bad.png"), (&missing, "missing.png")] {
        let out = dir.join(format!("out-{name}"));
        let mut done = Vec::new();
        let err =
            write_features(FeatureKind::Surf, &cfg, &[good.clone(), second.clone()], &out, |w| {
                done.push(w.image.clone());
            })
            .unwrap_err();
        assert!(matches!(err, Error::Image(_)), "{err:?}");
        assert!(err.to_string().contains(name), "{err}");
        assert_eq!(done, vec![good.clone()]);
        // The good image's files are complete: the same as a run on it alone.
        let alone = dir.join(format!("alone-{name}"));
        write_features(FeatureKind::Surf, &cfg, std::slice::from_ref(&good), &alone, |_| {})
            .unwrap();
        for file in ["good.kp.csv", "good.desc.csv"] {
            assert_eq!(
                std::fs::read(out.join(file)).unwrap(),
                std::fs::read(alone.join(file)).unwrap()
            );
        }
        let stem = name.trim_end_matches(".png");
        assert!(!out.join(format!("{stem}.kp.csv")).exists());
        assert!(
            std::fs::read_dir(&out)
                .unwrap()
                .all(|e| { !e.unwrap().file_name().to_string_lossy().ends_with(".part") })
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn images_that_would_overwrite_each_other_are_refused_before_any_work() {
    let dir = scratch("stem");
    std::fs::create_dir_all(dir.join("x")).unwrap();
    let a = save(&dir, "f.png", &frame(0));
    let b = save(&dir.join("x"), "f.png", &frame(1));
    let out = dir.join("out");
    let err = write_features(FeatureKind::Surf, &FeaturesConfig::default(), &[a, b], &out, |_| {})
        .unwrap_err();
    assert!(matches!(err, Error::SameStem { .. }), "{err:?}");
    assert!(err.to_string().contains("`f`"), "{err}");
    assert!(!out.exists(), "nothing is written");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn pmslam(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pmslam")).args(args).output().unwrap()
}

/// `pmslam features --detector DETECTOR --config CONFIG --quiet IMAGE --out OUT`.
fn features_cli(detector: &str, config: &Path, image: &Path, out: &Path) -> std::process::Output {
    let path = |p: &Path| p.to_str().unwrap().to_owned();
    let (config, image, out) = (path(config), path(image), path(out));
    pmslam(&[
        "features",
        "--detector",
        detector,
        "--config",
        &config,
        "--quiet",
        &image,
        "--out",
        &out,
    ])
}

#[test]
fn the_command_line_reads_the_feature_sections_of_a_config() {
    let dir = scratch("cli");
    let png = save(&dir, "c.png", &frame(3));
    let photographs = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/photographs.toml");
    let out = dir.join("out");
    let o = features_cli("saliency", Path::new(photographs), &png, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The preset "photographs" is SaliencyParams::default().
    let lib = dir.join("lib");
    let cfg = FeaturesConfig { saliency: SaliencyParams::default(), ..FeaturesConfig::default() };
    write_features(FeatureKind::Saliency, &cfg, std::slice::from_ref(&png), &lib, |_| {}).unwrap();
    assert_eq!(rows(&out.join("c.kp.csv")), rows(&lib.join("c.kp.csv")));

    // Bad configurations are refused naming the file and the key, before any image is read.
    let bad = dir.join("bad.toml");
    for (text, expected) in [
        ("[surf]\noctaves = 0\n", "surf.octaves"),
        ("[surf]\nocttaves = 4\n", "bad.toml:2:1: surf.octtaves: unknown field `octtaves`"),
        ("[surff]\n", "bad.toml:1:2: surff: unknown field `surff`"),
    ] {
        std::fs::write(&bad, text).unwrap();
        let out = dir.join("never");
        let o = features_cli("surf", &bad, &png, &out);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains("bad.toml") && stderr.contains(expected), "{stderr}");
        assert!(!out.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
