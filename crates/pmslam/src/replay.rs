//! The paper's experiment on a scene: the same dataset run three ways (reconfigurable, SURF
//! only, saliency only), and the comparison of a run with stored expected outputs.
//!
//! `cargo xtask replay` prints and plots these runs; `cargo xtask bless` stores them under
//! `fixtures/<name>/expected/`; the regression test compares a fresh replay with them.

use std::path::Path;

use crate::config::Config;
use crate::dataset::{Dataset, tum};
use crate::error::Error;
use crate::pipeline::{FrameRecord, Pipeline};
use crate::run::{RunOptions, RunReport, run_dataset};

/// The variants of the experiment: a name and the ladder it runs (rung names).
pub const VARIANTS: [(&str, &[&str]); 3] = [
    ("reconfigurable", &["surf", "saliency"]),
    ("surf_only", &["surf"]),
    ("saliency_only", &["saliency"]),
];

/// The paper's policy (two rungs, one way), from the repository root: the experiment's first
/// configuration layer, under the user's files and the fixture's `config.toml`.
pub const PAPER_CONFIG: &str = "configs/paper.toml";

/// Files of a run that the regression compares (the others are derived or wall-clock).
pub const COMPARED_FILES: [&str; 2] = ["trajectory.tum", "frames.csv"];

/// Columns of `frames.csv` that hold wall-clock time: never compared.
const WALL_CLOCK_COLUMNS: [&str; 1] = ["measured_time_s"];

/// One variant's run.
#[derive(Debug, Clone)]
pub struct Variant {
    /// The variant's name (a folder of the output).
    pub name: &'static str,
    /// The summary.
    pub report: RunReport,
    /// Every frame.
    pub records: Vec<FrameRecord>,
}

fn read(path: &Path) -> crate::Result<String> {
    Ok(crate::dataset::read_text(path)?)
}

/// Runs one variant of `dataset` into `out/<name>` (the replay owns that folder: a previous
/// replay's outputs there are replaced), calling `progress(done, total)`.
pub fn run_variant(
    config: &Config,
    dataset: &Dataset,
    (name, order): (&'static str, &[&str]),
    out: &Path,
    mut progress: impl FnMut(usize, usize),
) -> crate::Result<Variant> {
    let mut cfg = config.clone();
    cfg.reconf.order = order.iter().map(|n| (*n).to_string()).collect();
    let variant_error = |source| Error::Variant { variant: name, source: Box::new(source) };
    let mut pipeline = Pipeline::from_config(&cfg, dataset).map_err(variant_error)?;
    let dir = out.join(name);
    let options = RunOptions { force: true, ..RunOptions::new(&dir) };
    let mut records = Vec::with_capacity(dataset.len());
    let report = run_dataset(&mut pipeline, dataset, &options, |record, total| {
        records.push(record.clone());
        progress(records.len(), total);
    })
    .map_err(variant_error)?;
    Ok(Variant { name, report, records })
}

/// Tolerance of the regression comparison: absolute plus relative to the stored value.
/// The same binary on the same machine reproduces every bit (the runs are deterministic);
/// this leaves room only for libm differences between machines, far below anything a change
/// of behaviour produces (a trajectory that moves by 1 mm fails).
pub const TOLERANCE: f64 = 1e-9;

/// Compares one run folder's files with the expected folder's; returns a description of every
/// difference (empty when they agree).
pub fn compare_runs(expected: &Path, actual: &Path) -> crate::Result<Vec<String>> {
    let mut diffs = Vec::new();
    let close = |a: f64, b: f64| (a - b).abs() <= TOLERANCE * (1.0 + b.abs());
    // Trajectories: pose by pose.
    let (e, a) =
        (tum::read(&expected.join("trajectory.tum"))?, tum::read(&actual.join("trajectory.tum"))?);
    if e.len() != a.len() {
        diffs.push(format!("trajectory.tum: {} poses expected, {} found", e.len(), a.len()));
    }
    for (i, (pe, pa)) in e.iter().zip(&a).enumerate() {
        let ve = [pe.timestamp_s, pe.position_m[0], pe.position_m[1], pe.position_m[2]];
        let va = [pa.timestamp_s, pa.position_m[0], pa.position_m[1], pa.position_m[2]];
        if ve.iter().zip(&va).any(|(x, y)| !close(*y, *x))
            || (pe.heading_rad() - pa.heading_rad()).abs() > TOLERANCE
        {
            diffs.push(format!("trajectory.tum pose {i}: expected {pe:?}, found {pa:?}"));
        }
    }
    // Per-frame log: cell by cell, numbers with the tolerance, text exactly.
    let (fe, fa) = (read(&expected.join("frames.csv"))?, read(&actual.join("frames.csv"))?);
    let (mut le, mut la) = (fe.lines(), fa.lines());
    let header = le.next().unwrap_or_default();
    if la.next() != Some(header) {
        diffs.push("frames.csv: the header differs".into());
        return Ok(diffs);
    }
    let columns: Vec<&str> = header.split(',').collect();
    let (re, ra): (Vec<&str>, Vec<&str>) = (le.collect(), la.collect());
    if re.len() != ra.len() {
        diffs.push(format!("frames.csv: {} rows expected, {} found", re.len(), ra.len()));
    }
    for (row, (x, y)) in re.iter().zip(&ra).enumerate() {
        for ((col, ce), ca) in columns.iter().zip(x.split(',')).zip(y.split(',')) {
            if WALL_CLOCK_COLUMNS.contains(col) {
                continue;
            }
            let same = match (ce.parse::<f64>(), ca.parse::<f64>()) {
                (Ok(p), Ok(q)) => close(q, p),
                _ => ce == ca,
            };
            if !same {
                diffs.push(format!("frames.csv row {row} column {col}: expected {ce}, found {ca}"));
            }
        }
    }
    Ok(diffs)
}
