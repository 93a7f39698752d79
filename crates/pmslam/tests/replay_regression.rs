//! Regression: a fresh run of `fixtures/circle` reproduces the stored trajectories and
//! per-frame logs in `fixtures/circle/expected/` (modelled computation time, so the runs are
//! deterministic). Only `cargo xtask bless fixtures/circle` rewrites those files. Here:
//! `pmslam run` with the paper's policy against the stored reconfigurable variant, and the
//! comparison itself; `cargo xtask replay fixtures/circle` (which CI runs) checks all three
//! variants.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::path::{Path, PathBuf};

use pmslam::replay::{COMPARED_FILES, PAPER_CONFIG, VARIANTS, compare_runs, run_variant};
use pmslam::scene::Scene;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fixture() -> PathBuf {
    root().join("fixtures/circle")
}

// `cargo xtask replay fixtures/circle` makes the same comparison, and CI runs that (in the
// dev profile the three variants take minutes, so the test suite leaves it to the replay).
#[test]
#[ignore = "cargo xtask replay fixtures/circle checks the same; run with --ignored"]
fn replay_of_the_circle_matches_the_stored_outputs() {
    // The frames are cached where `cargo xtask render` puts them: the target directory.
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let cache = tmp.parent().unwrap().to_path_buf();
    let paper = root().join(PAPER_CONFIG);
    let scene = Scene::open(&fixture(), &[&paper], &cache, &|_, _| {}).unwrap();
    let out = tmp.join("replay_regression");
    for variant in VARIANTS {
        run_variant(&scene.config, &scene.dataset, variant, &out, |_, _| {}).unwrap();
        let expected = fixture().join("expected").join(variant.0);
        let diffs = compare_runs(&expected, &out.join(variant.0)).unwrap();
        assert!(
            diffs.is_empty(),
            "{}: {} differences, first: {:#?}\n(if the change is intended: cargo xtask bless fixtures/circle)",
            variant.0,
            diffs.len(),
            &diffs[..diffs.len().min(8)]
        );
    }
}

/// One run path: `pmslam run --dataset fixtures/circle` opens the fixture as the replay does
/// (recipe rendered into the same cache, the fixture's config.toml over the defaults) and
/// gives the replay's reconfigurable run, file for file.
#[test]
fn pmslam_run_with_the_paper_policy_gives_the_replay_s_reconfigurable_run() {
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let cache = tmp.parent().unwrap().to_path_buf();
    let out = tmp.join("pmslam_run_circle");
    let _ = std::fs::remove_dir_all(&out);
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_pmslam"))
        .args(["run", "--quiet", "--dataset"])
        .arg(fixture())
        .arg("--out")
        .arg(&out)
        .arg("--cache")
        .arg(&cache)
        .arg("--config")
        .arg(root().join(PAPER_CONFIG))
        .status()
        .unwrap();
    assert!(status.success());
    let diffs = compare_runs(&fixture().join("expected/reconfigurable"), &out).unwrap();
    assert!(
        diffs.is_empty(),
        "{} differences, first: {:#?}",
        diffs.len(),
        &diffs[..diffs.len().min(8)]
    );
}

/// Copies the stored reconfigurable run and changes one thing in it.
fn perturbed(name: &str, edit: impl Fn(&str) -> String, file: &str) -> PathBuf {
    let from = fixture().join("expected/reconfigurable");
    let to = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("replay_perturbed").join(name);
    std::fs::create_dir_all(&to).unwrap();
    for f in COMPARED_FILES {
        let text = std::fs::read_to_string(from.join(f)).unwrap();
        std::fs::write(to.join(f), if f == file { edit(&text) } else { text }).unwrap();
    }
    to
}

#[test]
fn the_comparison_fails_on_a_perturbed_run() {
    let expected = fixture().join("expected/reconfigurable");
    assert!(compare_runs(&expected, &expected).unwrap().is_empty());
    // Move pose 70 by 1 mm east.
    let moved = perturbed(
        "trajectory",
        |t| {
            let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
            let row = lines.iter().position(|l| !l.starts_with('#')).unwrap() + 70;
            let mut f: Vec<String> = lines[row].split(' ').map(str::to_string).collect();
            f[1] = format!("{:.9}", f[1].parse::<f64>().unwrap() + 1e-3);
            lines[row] = f.join(" ");
            lines.join("\n") + "\n"
        },
        "trajectory.tum",
    );
    let diffs = compare_runs(&expected, &moved).unwrap();
    assert_eq!(diffs.len(), 1, "{diffs:?}");
    assert!(diffs[0].starts_with("trajectory.tum pose 70"), "{diffs:?}");
    // One more landmark in the log of frame 30.
    let log = perturbed(
        "frames",
        |t| {
            let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
            let header: Vec<&str> = lines[0].split(',').collect();
            let col = header.iter().position(|c| *c == "landmarks").unwrap();
            let mut f: Vec<String> = lines[31].split(',').map(str::to_string).collect();
            f[col] = (f[col].parse::<u64>().unwrap() + 1).to_string();
            lines[31] = f.join(",");
            lines.join("\n") + "\n"
        },
        "frames.csv",
    );
    let diffs = compare_runs(&expected, &log).unwrap();
    assert!(
        diffs.len() == 1 && diffs[0].starts_with("frames.csv row 30 column landmarks"),
        "{diffs:?}"
    );
}
