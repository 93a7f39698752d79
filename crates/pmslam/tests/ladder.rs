//! The ladder in a whole run: three rungs with real stages, named steps in `events.csv`, and
//! the same decisions, trajectory and logs on one thread and on two. (The policy's rules,
//! down, up, dwell, hysteresis and the paper's one-way mode, are unit-tested in
//! `pmslam-reconf`.)

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::path::{Path, PathBuf};

use pmslam::config::Config;
use pmslam::dataset::Dataset;
use pmslam::pipeline::Pipeline;
use pmslam::run::{RunOptions, run_dataset};
use pmslam::sim::{Recipe, Scene};

fn dataset(dir: &Path, frames: usize) -> Dataset {
    let text =
        pmslam::sim::recipe::EXAMPLE_TINY.replace("frames = 3", &format!("frames = {frames}"));
    let scene = Scene::build(Recipe::from_toml_str(&text, "tiny").unwrap()).unwrap();
    pmslam::sim::dataset::write_dataset(&scene, dir, &|| {}).unwrap();
    Dataset::open(dir).unwrap()
}

/// A ladder whose threshold is above anything the paper's engine gives (5/6 at best), so it
/// steps down on every settled frame until the cheapest rung.
const LADDER: &str = r#"
[reconf]
order = ["surf", "surf_bounded", "saliency"]
direction = "by_cause"
threshold = 0.84
min_dwell_frames = 1
[rung.surf_bounded.surf]
max_points = 20
[metrics]
time_source = "modelled"
error_source = "ground_truth"
"#;

/// Runs the ladder on `threads` threads into `out`; returns frames.csv without the
/// wall-clock column, and events.csv.
fn run(data: &Dataset, out: &Path, threads: usize) -> (Vec<String>, String) {
    let config = Config::from_toml_str(LADDER, "ladder.toml").unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut pipeline = Pipeline::from_config(&config, data).unwrap();
        let options = RunOptions { force: true, ..RunOptions::new(out) };
        run_dataset(&mut pipeline, data, &options, |_, _| {}).unwrap();
    });
    let frames = std::fs::read_to_string(out.join("frames.csv")).unwrap();
    let header: Vec<&str> = frames.lines().next().unwrap().split(',').collect();
    let wall = header.iter().position(|c| *c == "measured_time_s").unwrap();
    let rows = frames
        .lines()
        .map(|l| {
            let mut cells: Vec<&str> = l.split(',').collect();
            cells.remove(wall);
            cells.join(",")
        })
        .collect();
    (rows, std::fs::read_to_string(out.join("events.csv")).unwrap())
}

#[test]
fn the_ladder_runs_its_rungs_with_named_steps_and_the_same_decisions_on_one_and_two_threads() {
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ladder");
    let data = dataset(&root.join("data"), 8);
    let (one, events_one) = run(&data, &root.join("one"), 1);
    let (two, events_two) = run(&data, &root.join("two"), 2);
    assert_eq!(one, two);
    assert_eq!(events_one, events_two);
    // Named steps with their causes, and more than one rung used.
    let events: Vec<&str> = events_one.lines().collect();
    assert_eq!(events[0], "frame,event,from,to,cause,confidence,alpha_s,beta");
    assert!(events.len() > 1, "no step: {events_one}");
    for e in &events[1..] {
        let cells: Vec<&str> = e.split(',').collect();
        assert!(["step_down", "step_up"].contains(&cells[1]), "{e}");
        assert!(["surf", "surf_bounded", "saliency"].contains(&cells[2]), "{e}");
        assert!(["slow", "inaccurate", "slow_and_inaccurate", "recovered"].contains(&cells[4]));
    }
    let used: std::collections::BTreeSet<&str> =
        one[1..].iter().map(|r| r.split(',').nth(2).unwrap()).collect();
    assert!(used.len() >= 2, "{used:?}");
    let _ = std::fs::remove_dir_all(&root);
}
