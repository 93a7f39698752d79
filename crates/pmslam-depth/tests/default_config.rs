//! `CameraParams` mirrors the `[camera]` section of `configs/default.toml` key for key, and the
//! shipped values are the paper's camera. (The facade parses TOML; this crate has no serde, so
//! the test reads the section's `key = value` lines itself.)

#![allow(
    clippy::unwrap_used,
    reason = "test code: a failed unwrap is a failed test (clippy.toml only covers #[test] fns)"
)]

use std::collections::BTreeMap;
use std::path::Path;

use pmslam_depth::{Camera, CameraParams};

/// The `key = value` pairs of one `[section]`, comments and blank lines skipped.
fn section(text: &str, name: &str) -> BTreeMap<String, String> {
    let header = format!("[{name}]");
    let mut in_section = false;
    let mut pairs = BTreeMap::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            in_section = line == header;
        } else if in_section && !line.is_empty() && !line.starts_with('#') {
            let (key, value) = line.split_once('=').unwrap();
            let value = value.split('#').next().unwrap().trim();
            pairs.insert(key.trim().to_owned(), value.to_owned());
        }
    }
    pairs
}

#[test]
fn default_config_camera_section_is_the_paper_camera_field_for_field() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/default.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut pairs = section(&text, "camera");
    let mut take = |key: &str| -> String {
        pairs.remove(key).unwrap_or_else(|| panic!("configs/default.toml: [camera] has no {key}"))
    };
    let params = CameraParams {
        height_m: take("height_m").parse().unwrap(),
        pitch_deg: take("pitch_deg").parse().unwrap(),
        hfov_deg: take("hfov_deg").parse().unwrap(),
        vfov_deg: take("vfov_deg").parse().unwrap(),
        width_px: take("width_px").parse().unwrap(),
        height_px: take("height_px").parse().unwrap(),
        mount_x_m: take("mount_x_m").parse().unwrap(),
        mount_y_m: take("mount_y_m").parse().unwrap(),
    };
    assert!(pairs.is_empty(), "keys with no CameraParams field: {pairs:?}");
    assert_eq!(params, CameraParams::PAPER);
    assert!(Camera::new(params).is_ok());
}
