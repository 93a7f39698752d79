//! The paper's FIS against the peers' stored numbers (tests/data/paper_grid.csv, copied from
//! ../shared/peers/fuzzy/reference_output.txt) and against a closed form.
#![allow(clippy::unwrap_used, reason = "test helpers outside #[test] functions may unwrap")]

use fuzzy_mamdani::{Engine, EngineDef, Integration};

struct Row {
    time: f64,
    error: f64,
    exact: f64,
    pyfuzzylite: f64,
}

fn grid() -> Vec<Row> {
    let text = include_str!("data/paper_grid.csv");
    let mut rows = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let v: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
        rows.push(Row { time: v[0], error: v[1], exact: v[2], pyfuzzylite: v[3] });
    }
    assert_eq!(rows.len(), 31 * 26, "the peers' grid is 31 x 26 points");
    rows
}

fn paper_toml() -> Engine {
    let text = include_str!("../examples/paper.toml");
    Engine::from_toml_str(text).unwrap()
}

#[test]
fn examples_paper_toml_is_the_paper_definition() {
    assert_eq!(paper_toml().definition().inputs, EngineDef::paper().inputs);
    assert_eq!(paper_toml().definition().outputs, EngineDef::paper().outputs);
    assert_eq!(paper_toml().definition().rules, EngineDef::paper().rules);
}

#[test]
fn exact_centroid_matches_the_harness_and_pyfuzzylite() {
    let engine = paper_toml();
    let mut state = engine.state();
    let (mut worst_exact, mut worst_fl) = (0.0f64, 0.0f64);
    for r in grid() {
        let y = engine.evaluate(&mut state, &[r.time, r.error]).unwrap()[0];
        worst_exact = worst_exact.max((y - r.exact).abs());
        worst_fl = worst_fl.max((y - r.pyfuzzylite).abs());
    }
    // The bounds. The stored values have 12 decimals (rounding <= 5e-13), so the
    // exact comparison is in fact limited by the printing, not by either computation.
    assert!(worst_exact <= 1e-9, "vs harness exact: {worst_exact:e}");
    assert!(worst_exact <= 1e-12, "vs harness exact (printing-limited): {worst_exact:e}");
    // pyfuzzylite samples 1000 midpoints; its error on this grid is 3.3e-7.
    assert!(worst_fl <= 1e-6, "vs pyfuzzylite: {worst_fl:e}");
    assert!(worst_fl > 1e-8, "pyfuzzylite is sampled; identical values would mean we sample too");
}

#[test]
fn midpoint_mode_reproduces_pyfuzzylite_sample_for_sample() {
    let mut def = EngineDef::paper();
    def.outputs[0].integration = Integration::Midpoint { resolution: 1000 };
    let engine = Engine::new(def).unwrap();
    let mut state = engine.state();
    let mut worst = 0.0f64;
    for r in grid() {
        let y = engine.evaluate(&mut state, &[r.time, r.error]).unwrap()[0];
        worst = worst.max((y - r.pyfuzzylite).abs());
    }
    // 12 printed decimals (5e-13) plus summation-order rounding over 1000 samples.
    assert!(worst <= 1e-11, "midpoint(1000) vs pyfuzzylite: {worst:e}");
}

/// The harness's closed form for this FIS (reference.py `closed_form`): with low = 1 - high on
/// both inputs, R1 fires at 1 - w and R2 at w = max(time.high, error.high).
fn closed_form(w: f64) -> f64 {
    let u = 1.0 - w;
    let area_b = w / 2.0 - w * w / 4.0;
    let area_g = u / 2.0 - u * u / 4.0;
    let yb = (1.0 - w) / 2.0;
    let mom_b = w * yb * yb / 2.0
        + ((0.25 / 2.0 - 2.0 * 0.125 / 3.0) - (yb * yb / 2.0 - 2.0 * yb.powi(3) / 3.0));
    let yg = (1.0 + u) / 2.0;
    let mom_g = ((2.0 * yg.powi(3) / 3.0 - yg * yg / 2.0) - (2.0 * 0.125 / 3.0 - 0.25 / 2.0))
        + u * (1.0 - yg * yg) / 2.0;
    (mom_b + mom_g) / (area_b + area_g)
}

#[test]
fn exact_centroid_matches_the_closed_form_everywhere() {
    let engine = Engine::new(EngineDef::paper()).unwrap();
    let mut state = engine.state();
    let mut worst = 0.0f64;
    // A deterministic low-discrepancy sweep of the input square (golden-ratio sequence).
    let phi = 0.618_033_988_749_894_9;
    for k in 0..20_000 {
        let t = 0.3 * ((k as f64 * phi) % 1.0);
        let e = 2.5 * ((k as f64 * phi * phi) % 1.0);
        let y = engine.evaluate(&mut state, &[t, e]).unwrap()[0];
        let th = ((t - 0.05) / 0.2).clamp(0.0, 1.0);
        let eh = ((e - 0.5) / 1.5).clamp(0.0, 1.0);
        worst = worst.max((y - closed_form(th.max(eh))).abs());
    }
    // The bound: 1e-12 against a closed form (the values are O(1)).
    assert!(worst <= 1e-12, "max error vs closed form: {worst:e}");
}

#[test]
fn midpoint_mode_reproduces_pyfuzzylite_bisector_and_maxima() {
    let text = include_str!("data/paper_grid_fuzzylite_defuzzifiers.csv");
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').map(|f| f.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 31 * 26);
    for (col, name) in header.iter().enumerate().skip(2) {
        let mut def = EngineDef::paper();
        def.outputs[0].defuzzifier = fuzzy_mamdani::Defuzzifier::from_name(name).unwrap();
        def.outputs[0].integration = Integration::Midpoint { resolution: 1000 };
        let engine = Engine::new(def).unwrap();
        let mut state = engine.state();
        let mut worst = 0.0f64;
        for r in &rows {
            let y = engine.evaluate(&mut state, &[r[0], r[1]]).unwrap()[0];
            worst = worst.max((y - r[col]).abs());
        }
        // Same samples, same formulas: only summation-order rounding differs.
        assert!(worst <= 1e-12, "{name}: midpoint(1000) vs pyfuzzylite {worst:e}");
    }
}
