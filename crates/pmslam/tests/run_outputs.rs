//! A run writes its outputs as it goes and says in its summary how it ended: "running" from
//! the start, then "ok", "interrupted" (a stop flag, or SIGINT / SIGTERM in `pmslam run`) or
//! "failed" (a corrupt frame, named), always with complete rows for the frames done. A folder
//! holding a previous run is refused unless forced.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use image::GrayImage;
use pmslam::config::Config;
use pmslam::dataset::Dataset;
use pmslam::features::track::Prediction;
use pmslam::features::{Detection, FeatureKind, FeatureStage, TrackedFeature};
use pmslam::pipeline::{CostModel, Pipeline};
use pmslam::run::{RunOptions, RunStatus, run_dataset};
use pmslam::sim::{Recipe, Scene};

/// A stage that sees nothing: the filter runs on odometry alone.
#[derive(Debug)]
struct Blind(FeatureKind);

impl FeatureStage for Blind {
    fn kind(&self) -> FeatureKind {
        self.0
    }
    fn step_predicted(&mut self, _: &GrayImage, _: &Prediction<'_>) -> Vec<TrackedFeature> {
        Vec::new()
    }
    fn last_detections(&self) -> &[Detection] {
        &[]
    }
    fn reset(&mut self) {}
}

/// The tiny recipe with `frames` frames, written into `dir`.
fn tiny_dataset(dir: &Path, frames: usize) -> Dataset {
    let text =
        pmslam::sim::recipe::EXAMPLE_TINY.replace("frames = 3", &format!("frames = {frames}"));
    let recipe = Recipe::from_toml_str(&text, "tiny").unwrap();
    let scene = Scene::build(recipe).unwrap();
    pmslam::sim::dataset::write_dataset(&scene, dir, &|| {}).unwrap();
    Dataset::open(dir).unwrap()
}

fn pipeline(dataset: &Dataset) -> Pipeline {
    let text = "[metrics]\ntime_source = \"modelled\"\nerror_source = \"ground_truth\"\n[reconf]\norder = [\"surf\", \"saliency\"]\n";
    let config = Config::from_toml_str(text, "test.toml").unwrap();
    let stages: Vec<Box<dyn FeatureStage>> =
        vec![Box::new(Blind(FeatureKind::Surf)), Box::new(Blind(FeatureKind::Saliency))];
    let start = dataset.odometry()[0].to_planar();
    Pipeline::new(&config, *dataset.camera(), stages, start, CostModel::default()).unwrap()
}

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path).unwrap().lines().map(str::to_string).collect()
}

fn summary(out: &Path) -> String {
    std::fs::read_to_string(out.join("summary.json")).unwrap()
}

/// The run's summary holds every one of `fields` (`"key": value` text).
fn assert_summary(out: &Path, fields: &[&str]) {
    let s = summary(out);
    for f in fields {
        assert!(s.contains(f), "no {f} in {s}");
    }
}

/// Every data row of the run's files is complete: frames.csv rows have the header's number of
/// fields, the trajectory parses as TUM with finite numbers.
fn assert_complete_rows(out: &Path, frames: usize) {
    let csv = lines(&out.join("frames.csv"));
    assert_eq!(csv.len(), 1 + frames);
    let columns = csv[0].split(',').count();
    assert!(csv.iter().all(|l| l.split(',').count() == columns));
    let tum = pmslam::dataset::tum::read(&out.join("trajectory.tum")).unwrap();
    assert_eq!(tum.len(), frames);
}

fn root(name: &str) -> PathBuf {
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&root);
    root
}

#[test]
fn outputs_are_written_frame_by_frame_and_survive_a_corrupt_frame() {
    let root = root("run_outputs");
    let dataset = tiny_dataset(&root.join("data"), 3);

    let out = root.join("ok");
    let mut records = 0;
    let report =
        run_dataset(&mut pipeline(&dataset), &dataset, &RunOptions::new(&out), |_, _| records += 1)
            .unwrap();
    assert_eq!((report.frames, records, report.status), (3, 3, RunStatus::Finished));
    assert_complete_rows(&out, 3);
    assert_summary(&out, &["\"status\": \"ok\"", "\"frames\": 3", "\"error\": null"]);
    // Blind stages: the estimate is the commanded path, so the error is the slip.
    assert!(report.final_error_m.unwrap() > 0.0);

    // Truncate frame 1: the run stops there, naming it, with frame 0 written.
    let frame1 = dataset.frame_path(1);
    let bytes = std::fs::read(&frame1).unwrap();
    std::fs::write(&frame1, &bytes[..bytes.len() / 2]).unwrap();
    let out = root.join("corrupt");
    let err = run_dataset(&mut pipeline(&dataset), &dataset, &RunOptions::new(&out), |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("frame 1") && err.contains("000001.png"), "{err}");
    assert_complete_rows(&out, 1);
    assert_summary(&out, &["\"status\": \"failed\"", "\"error\": \"frame 1", "\"frames\": 1"]);
}

#[test]
fn a_raised_stop_flag_ends_the_run_as_interrupted_after_the_current_frame() {
    let root = root("run_stop");
    let dataset = tiny_dataset(&root.join("data"), 5);
    let out = root.join("out");
    let stop = AtomicBool::new(false);
    let options = RunOptions { stop: Some(&stop), ..RunOptions::new(&out) };
    let mut seen = Vec::new();
    let report = run_dataset(&mut pipeline(&dataset), &dataset, &options, |r, _| {
        // The summary says "running" while frames are processed.
        seen.push(summary(&out).contains("\"status\": \"running\""));
        if r.index == 1 {
            stop.store(true, Ordering::SeqCst);
        }
    })
    .unwrap();
    assert_eq!(
        (report.status, report.frames, report.dataset_frames),
        (RunStatus::Interrupted, 2, 5)
    );
    assert_eq!(seen, vec![true, true]);
    assert_complete_rows(&out, 2);
    assert_summary(
        &out,
        &["\"status\": \"interrupted\"", "\"frames\": 2", "\"dataset_frames\": 5"],
    );
}

#[test]
fn a_folder_with_a_previous_run_is_refused_unless_forced() {
    // Regression: a reused folder kept the previous run's "ok, 145 frames" beside a shorter
    // trajectory.
    let root = root("run_reuse");
    let dataset = tiny_dataset(&root.join("data"), 3);
    let out = root.join("out");
    run_dataset(&mut pipeline(&dataset), &dataset, &RunOptions::new(&out), |_, _| {}).unwrap();
    let e = run_dataset(&mut pipeline(&dataset), &dataset, &RunOptions::new(&out), |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("holds a previous run's outputs") && e.contains("--force"), "{e}");
    assert_complete_rows(&out, 3);
    // Forced: the previous files go, and a shorter run leaves no trace of the longer one.
    std::fs::write(out.join("events.csv"), "stale\n").unwrap();
    let stop = AtomicBool::new(true);
    let options = RunOptions { force: true, stop: Some(&stop), ..RunOptions::new(&out) };
    let report = run_dataset(&mut pipeline(&dataset), &dataset, &options, |_, _| {}).unwrap();
    assert_eq!(report.frames, 0);
    assert_complete_rows(&out, 0);
    assert_eq!(lines(&out.join("events.csv")).len(), 1);
}

/// `pmslam run` on `dataset` into `out`, sending itself `signal` after `after` frames.
fn interrupted_cli_run(
    dataset: &Path,
    out: &Path,
    after: usize,
    signal: &str,
) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_pmslam"))
        .args(["run", "--quiet", "--dataset"])
        .arg(dataset)
        .arg("--out")
        .arg(out)
        .env("PMSLAM_TEST_INTERRUPT", format!("{after}:{signal}"))
        .output()
        .unwrap()
}

#[test]
fn sigint_and_sigterm_finish_the_frame_and_say_interrupted() {
    let root = root("run_signals");
    tiny_dataset(&root.join("data"), 6);
    for signal in ["INT", "TERM"] {
        let out = root.join(signal);
        let o = interrupted_cli_run(&root.join("data"), &out, 2, signal);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(130), "SIG{signal}: {stderr}");
        assert!(stderr.contains("interrupted"), "{stderr}");
        // Frames 0 and 1 complete; the signal came after frame 1's rows were flushed.
        assert_complete_rows(&out, 2);
        assert_summary(&out, &["\"status\": \"interrupted\"", "\"frames\": 2"]);
    }
}

/// evo's `evo_ape`, where the peers' venv is installed (`bash ../shared/peers/setup.sh`;
/// `$PEERS_VENV`, default `~/.cache/pmslam-peers/venv`).
fn evo_ape() -> Option<PathBuf> {
    let venv = std::env::var_os("PEERS_VENV").map(PathBuf::from).or_else(|| {
        Some(PathBuf::from(std::env::var_os("HOME")?).join(".cache/pmslam-peers/venv"))
    })?;
    Some(venv.join("bin/evo_ape")).filter(|p| p.exists())
}

#[test]
fn evo_reads_the_trajectory_of_an_interrupted_run() {
    let Some(evo) = evo_ape() else {
        eprintln!("skipped: no evo_ape (install the peers: bash ../shared/peers/setup.sh)");
        return;
    };
    let root = root("run_evo");
    tiny_dataset(&root.join("data"), 8);
    let out = root.join("out");
    let o = interrupted_cli_run(&root.join("data"), &out, 5, "INT");
    assert_eq!(o.status.code(), Some(130), "{}", String::from_utf8_lossy(&o.stderr));
    assert_complete_rows(&out, 5);
    let ape = std::process::Command::new(evo)
        // No alignment: the tiny traverse is a straight line, which Umeyama cannot align.
        .args(["tum", "--no_warnings", "--verbose"])
        .arg(root.join("data/groundtruth.tum"))
        .arg(out.join("trajectory.tum"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&ape.stdout);
    assert!(ape.status.success(), "evo_ape: {text}{}", String::from_utf8_lossy(&ape.stderr));
    // evo read the 5 poses written, matched each to the truth and printed a finite RMSE.
    let rmse: f64 = text
        .lines()
        .find_map(|l| l.trim().strip_prefix("rmse"))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(f64::NAN);
    assert!(rmse.is_finite(), "{text}");
    assert!(text.contains("Loaded 5 stamps and poses"), "{text}");
    assert!(text.contains("Compared 5 absolute pose pairs"), "{text}");
}

#[test]
fn only_names_a_rung_and_an_unknown_one_is_refused_naming_the_flag() {
    let root = root("run_only");
    tiny_dataset(&root.join("data"), 3);
    let run = |only: &str, out: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_pmslam"))
            .args(["run", "--quiet", "--only", only, "--dataset"])
            .arg(root.join("data"))
            .arg("--out")
            .arg(root.join(out))
            .output()
            .unwrap()
    };
    let o = run("orb", "orb");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        stderr.contains(
            "--only: unknown configuration `orb`: expected `surf`, `saliency`, `surf_bounded`"
        ),
        "{stderr}"
    );
    assert!(!stderr.contains("reconf.order"), "{stderr}");
    // The default ladder's bounded SURF runs on its own.
    let o = run("surf_bounded", "bounded");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_summary(
        &root.join("bounded"),
        &["\"status\": \"ok\"", "\"configurations\": [\"surf_bounded\"]"],
    );
}
