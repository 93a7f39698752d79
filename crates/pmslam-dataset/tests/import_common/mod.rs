//! What the importer tests share: scratch folders, a simulated traverse to write samples in
//! the datasets' published layouts from, and a pipeline run on an imported folder.

#![allow(dead_code, reason = "each test file uses a part of it")]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test code: a failed unwrap is a failed test"
)]

use std::fs;
use std::path::{Path, PathBuf};

use pmslam::config::{Config, TimeSource};
use pmslam::pipeline::Pipeline;
use pmslam::run::{RunOptions, RunReport, RunStatus, run_dataset};
use pmslam_dataset::Dataset;

/// A scratch folder under the target's temporary folder, emptied first.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("import-{name}"));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// A recipe of `frames` frames on a line (1 cm of slip-bent steps) seen by a camera with the
/// `[camera]` keys `camera` (TOML lines), over a 24 m terrain like the circle fixture's.
pub fn recipe(name: &str, camera: &str, frames: usize, length_m: f64) -> pmslam_sim::Recipe {
    // The scene in inline tables (a line a section); the camera's keys as given.
    let text = format!(
        r#"
name = "{name}"
seed = 5
terrain = {{ size_m = 24.0, cell_m = 0.04, roughness_m = 0.04, hurst = 0.65, largest_scale_m = 6.0, albedo = 0.12, albedo_variation = 0.25 }}
craters = {{ count = 60, min_radius_m = 0.15, max_radius_m = 1.5, slope = 2.0, depth_ratio = 0.16, rim_ratio = 0.035 }}
boulders = {{ count = 500, min_radius_m = 0.04, max_radius_m = 0.35, slope = 2.2, height_ratio = 0.8, burial_min = 0.45, burial_max = 0.75, irregularity = 0.6, albedo_factor = 1.15, path_clearance_m = 0.3 }}
sun = {{ azimuth_deg = 120.0, elevation_deg = 25.0 }}
path = {{ kind = "line", frames = {frames}, period_s = 0.5, length_m = {length_m}, centre_x_m = -4.0, heading_deg = 20.0, slip_mean = 0.04, slip_sigma = 0.03, heading_sigma_deg = 0.4 }}
render = {{ noise_sigma = 1.0 }}
[camera]
{camera}
"#
    );
    pmslam_sim::Recipe::from_toml_str(&text, name).unwrap()
}

/// Renders `recipe` into `dir` (the simulator's dataset folder) and opens it.
pub fn render(recipe: pmslam_sim::Recipe, dir: &Path) -> Dataset {
    let scene = pmslam_sim::Scene::build(recipe).unwrap();
    pmslam_sim::dataset::write_dataset(&scene, dir, &|| {}).unwrap();
    Dataset::open(dir).unwrap()
}

/// The default configuration with the modelled time (reruns bit-identical) and the
/// pruning of the circle fixture.
pub fn config() -> Config {
    let mut config = Config::from_toml_str("[ekf]\nprune_unseen_frames = 10\n", "test").unwrap();
    config.metrics.time = TimeSource::Modelled;
    config
}

/// Runs the pipeline over `dataset` into `out`: the report and the trajectory's text.
pub fn run(dataset: &Dataset, out: &Path) -> (RunReport, String) {
    let mut pipeline = Pipeline::from_config(&config(), dataset).unwrap();
    let report = run_dataset(&mut pipeline, dataset, &RunOptions::new(out), |_, _| {}).unwrap();
    assert_eq!(report.status, RunStatus::Finished);
    assert_eq!(report.frames, dataset.len());
    (report, fs::read_to_string(out.join("trajectory.tum")).unwrap())
}

/// Writes `text` to `path`, creating its folder.
pub fn write(path: &Path, text: &str) {
    fs::create_dir_all(path.parent().unwrap()).unwrap();
    fs::write(path, text).unwrap();
}

/// The error text of `result`.
pub fn err<T: std::fmt::Debug>(result: Result<T, pmslam_dataset::import::ImportError>) -> String {
    result.unwrap_err().to_string()
}

/// The planar pose `(x, y, z, heading)` of `poses` at `t_s`: position linear in time between
/// the two poses around it (extrapolated along the first or last step outside), heading on
/// the circle. How a sample's denser logs are made from a simulated traverse.
pub fn pose_at(poses: &[pmslam_dataset::TumPose], t_s: f64) -> [f64; 4] {
    let n = poses.len();
    let j = poses.partition_point(|p| p.timestamp_s <= t_s).clamp(1, n - 1) - 1;
    let (a, b) = (&poses[j], &poses[j + 1]);
    let s = (t_s - a.timestamp_s) / (b.timestamp_s - a.timestamp_s);
    let lerp = |k: usize| a.position_m[k] + s * (b.position_m[k] - a.position_m[k]);
    let turn = pmslam_depth::wrap_angle(b.heading_rad() - a.heading_rad());
    [lerp(0), lerp(1), lerp(2), pmslam_depth::wrap_angle(a.heading_rad() + s * turn)]
}

/// `base` (hours, minutes) plus `ms` milliseconds as hours, minutes, seconds, milliseconds.
pub fn clock(base: (u64, u64), ms: u64) -> (u64, u64, u64, u64) {
    let total = (base.0 * 60 + base.1) * 60_000 + ms;
    (total / 3_600_000, total / 60_000 % 60, total / 1000 % 60, total % 1000)
}

/// `dataset`'s frames, each written by `save` to the path `name` gives for its index.
pub fn save_frames(dataset: &Dataset, name: &dyn Fn(usize) -> PathBuf, format: image::ImageFormat) {
    for i in 0..dataset.len() {
        let path = name(i);
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        dataset.frame(i).unwrap().image.save_with_format(&path, format).unwrap();
    }
}

/// Copies the importer's sample `src` (a fresh copy `name` beside it) for a malformed variant.
pub fn copy_tree(src: &Path, dst: &Path) {
    let _ = fs::remove_dir_all(dst);
    fs::create_dir_all(dst).unwrap();
    for entry in fs::read_dir(src).unwrap() {
        let entry = entry.unwrap();
        let to = dst.join(entry.file_name());
        if entry.path().is_dir() {
            copy_tree(&entry.path(), &to);
        } else {
            fs::copy(entry.path(), to).unwrap();
        }
    }
}

/// Replaces the first occurrence of `from` in the file `path` by `to` (which must change it).
pub fn edit(path: &Path, from: &str, to: &str) {
    let text = fs::read_to_string(path).unwrap();
    assert!(text.contains(from), "{}: no `{from}`", path.display());
    fs::write(path, text.replacen(from, to, 1)).unwrap();
}

/// The line (1-based) of `path` that starts with `prefix`.
pub fn line_of(path: &Path, prefix: &str) -> usize {
    fs::read_to_string(path).unwrap().lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}

/// A sample made for an importer's test: its scratch folder, the simulated traverse, the
/// sample written from it, and a camera file.
pub struct Prepared {
    pub root: PathBuf,
    pub sim: Dataset,
    pub src: PathBuf,
    pub given: PathBuf,
}

/// Renders `frames` frames over `length_m` with the camera keys `camera` into a scratch folder
/// `name`, writes the sample with `sample` at `src` (relative to the folder), and the camera
/// file `given` (TOML text).
pub fn prepare(
    name: &str,
    camera: &str,
    (frames, length_m): (usize, f64),
    src: &str,
    given: &str,
    sample: &dyn Fn(&Dataset, &Path),
) -> Prepared {
    let root = scratch(name);
    let sim = render(recipe(name, camera, frames, length_m), &root.join("sim"));
    let src = root.join(src);
    sample(&sim, &src);
    let path = root.join("camera-given.toml");
    write(&path, given);
    Prepared { root, sim, src, given: path }
}

impl Prepared {
    /// A copy of the sample, `name`, to break.
    pub fn variant(&self, name: &str) -> PathBuf {
        let dir = self.root.join(name);
        copy_tree(&self.src, &dir);
        dir
    }
}

/// The error of importing `dir` as `kind` (into a folder beside it).
pub fn attempt(
    kind: pmslam_dataset::import::ImportKind,
    dir: &Path,
    options: &pmslam_dataset::import::ImportOptions,
) -> String {
    err(pmslam_dataset::import::import(kind, dir, &dir.with_extension("out"), options))
}

/// Asserts that two cameras agree key by key to `tol` (their derived angles are sums of
/// trigonometric terms, so an exact equality is not to be had).
pub fn assert_camera_near(a: &pmslam_depth::Camera, b: &pmslam_depth::Camera, tol: f64) {
    let (p, q) = (a.params(), b.params());
    let pairs = [
        ("height_m", p.height_m, q.height_m),
        ("pitch_deg", p.pitch_deg, q.pitch_deg),
        ("roll_deg", p.roll_deg, q.roll_deg),
        ("yaw_deg", p.yaw_deg, q.yaw_deg),
        ("mount_x_m", p.mount_x_m, q.mount_x_m),
        ("mount_y_m", p.mount_y_m, q.mount_y_m),
        ("fx", a.focal_px()[0], b.focal_px()[0]),
        ("fy", a.focal_px()[1], b.focal_px()[1]),
        ("cx", a.principal_point_px()[0], b.principal_point_px()[0]),
        ("cy", a.principal_point_px()[1], b.principal_point_px()[1]),
    ];
    for (key, x, y) in pairs {
        assert!((x - y).abs() <= tol, "{key}: {x} vs {y}");
    }
    assert_eq!(a.image_size_px(), b.image_size_px());
}
