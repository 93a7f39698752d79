//! The `[fis]` section of `configs/default.toml` is the paper's FIS (§3.2, Eqs. 5-10), as
//! shipped in `fuzzy-mamdani`'s `EngineDef::paper()` and checked there against the peers.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::path::Path;

use pmslam::fuzzy::{Engine, EngineDef};

fn default_fis() -> Engine {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/default.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let table: toml::Table = text.parse().unwrap();
    let fis = table["fis"].as_table().unwrap();
    Engine::from_toml_table(fis, "fis").unwrap()
}

#[test]
fn default_fis_is_the_paper_fis() {
    let shipped = default_fis();
    let paper = Engine::new(EngineDef::paper()).unwrap();
    assert_eq!(shipped.definition().inputs, paper.definition().inputs);
    assert_eq!(shipped.definition().outputs, paper.definition().outputs);
    assert_eq!(shipped.definition().rules, paper.definition().rules);
    // And they evaluate identically (bit for bit) over the peers' grid and beyond its range.
    let (mut a, mut b) = (shipped.state(), paper.state());
    for i in 0..=40 {
        for j in 0..=30 {
            let x = [0.01 * f64::from(i), 0.1 * f64::from(j)];
            assert_eq!(shipped.evaluate(&mut a, &x).unwrap(), paper.evaluate(&mut b, &x).unwrap());
        }
    }
}

#[test]
fn default_fis_confidence_falls_as_time_and_error_grow() {
    let e = default_fis();
    let mut s = e.state();
    let mut at = |t: f64, err: f64| e.evaluate(&mut s, &[t, err]).unwrap()[0];
    // Both fully low: only "good" at full strength, centroid of the rising ramp on [0.5, 1].
    assert!((at(0.01, 0.1) - 5.0 / 6.0).abs() < 1e-12);
    // Either fully high: only "bad", centroid of the falling ramp on [0, 0.5].
    assert!((at(0.30, 0.1) - 1.0 / 6.0).abs() < 1e-12);
    assert!((at(0.01, 2.4) - 1.0 / 6.0).abs() < 1e-12);
    assert!(at(0.10, 0.1) > at(0.15, 0.1) && at(0.15, 0.1) > at(0.20, 0.1));
}

/// A shipped configuration file over the defaults.
fn shipped(name: &str) -> pmslam::config::Config {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs").join(name);
    pmslam::config::Config::from_file(&path).unwrap()
}

#[test]
fn the_frame_budget_fis_is_the_paper_fis_with_the_time_rescaled() {
    // frame-budget.toml's time ramps over [0.25, 1.0] periods where the paper's ramp over
    // [0.05, 0.25] s: a time with the same membership gives the same confidence.
    let budget = shipped("frame-budget.toml");
    assert_eq!(budget.metrics.time_unit, pmslam::config::TimeUnit::FramePeriod);
    let paper = Engine::new(EngineDef::paper()).unwrap();
    let (mut a, mut b) = (budget.fis.state(), paper.state());
    for i in 0..=30 {
        for j in 0..=25 {
            let (t, e) = (0.01 * f64::from(i), 0.1 * f64::from(j));
            let high = ((t - 0.05) / 0.20).clamp(0.0, 1.0);
            let periods = 0.25 + 0.75 * high;
            let x = budget.fis.evaluate(&mut a, &[periods, e]).unwrap()[0];
            let y = paper.evaluate(&mut b, &[t, e]).unwrap()[0];
            // Exact centroids of the same clipped sets: equal to rounding.
            assert!((x - y).abs() < 1e-12, "t = {t}, e = {e}: {x} against {y}");
        }
    }
}

#[test]
fn the_paper_configuration_is_two_rungs_one_way() {
    let paper = shipped("paper.toml");
    assert_eq!(paper.reconf.order, ["surf", "saliency"].map(String::from));
    assert_eq!(paper.reconf.policy, pmslam::reconf::Policy::default());
}
