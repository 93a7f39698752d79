//! The paper's experiment on a fixture: the same dataset run three ways (reconfigurable,
//! SURF only, saliency only), and the comparison of a run with stored expected outputs.
//!
//! `cargo xtask replay` prints and plots these runs; `cargo xtask bless` stores them under
//! `fixtures/<name>/expected/`; the regression test compares a fresh replay with them.

use std::path::{Path, PathBuf};

use crate::config::{Config, ConfigError, TimeSource};
use crate::dataset::Dataset;
use crate::pipeline::{CostModel, FrameRecord, Pipeline, PipelineError};
use crate::run::{RunError, RunReport, pose_of, run_dataset};
use crate::trajectory::{TrajectoryError, read_tum};

/// The variants of the experiment: a name and the feature configurations it may use.
pub const VARIANTS: [(&str, &[&str]); 3] = [
    ("reconfigurable", &["surf", "saliency"]),
    ("surf_only", &["surf"]),
    ("saliency_only", &["saliency"]),
];

/// Files of a run that the regression compares (the others are derived or wall-clock).
pub const COMPARED_FILES: [&str; 2] = ["trajectory.tum", "frames.csv"];

/// Columns of `frames.csv` that hold wall-clock time: never compared.
const WALL_CLOCK_COLUMNS: [&str; 1] = ["measured_time_s"];

/// Why a replay or a comparison failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// The configuration (or the fixture's overrides) is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The fixture's override file is not valid TOML.
    #[error("{}: invalid toml: {message}", path.display())]
    Toml {
        /// The file.
        path: PathBuf,
        /// Parser message.
        message: String,
    },
    /// The pipeline could not be built.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    /// A run failed.
    #[error("variant {variant}: {source}")]
    Run {
        /// The variant.
        variant: &'static str,
        /// The cause.
        #[source]
        source: RunError,
    },
    /// A trajectory could not be read.
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
    /// The dataset has no frames.
    #[error("the dataset has no frames")]
    Empty,
}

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

fn read(path: &Path) -> Result<String, ReplayError> {
    std::fs::read_to_string(path)
        .map_err(|source| ReplayError::Io { path: path.to_path_buf(), source })
}

fn parse(path: &Path) -> Result<toml::Table, ReplayError> {
    read(path)?.parse().map_err(|e: toml::de::Error| ReplayError::Toml {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().to_string(),
    })
}

/// Merges `over` into `base`, table by table (values of `over` win).
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// The configuration `path` with the fixture's `config.toml` (when it exists) merged over it,
/// and the computation time `modelled` unless `measured`.
pub fn fixture_config(path: &Path, fixture: &Path, measured: bool) -> Result<Config, ReplayError> {
    let overrides = fixture.join("config.toml");
    let mut config = if overrides.exists() {
        let mut base = parse(path)?;
        merge(&mut base, parse(&overrides)?);
        let name = format!("{} + {}", path.display(), overrides.display());
        Config::from_toml_str(&base.to_string(), &name)?
    } else {
        Config::from_file(path)?
    };
    config.metrics.time = if measured { TimeSource::Measured } else { TimeSource::Modelled };
    Ok(config)
}

/// Runs one variant of `dataset` into `out/<name>`, calling `progress(done, total)`.
pub fn run_variant(
    config: &Config,
    dataset: &Dataset,
    (name, order): (&'static str, &[&str]),
    out: &Path,
    progress: impl FnMut(usize, usize),
) -> Result<Variant, ReplayError> {
    let mut cfg = config.clone();
    cfg.reconf.order = order.iter().map(|s| (*s).to_string()).collect();
    cfg.camera = dataset.camera_params();
    let start = dataset.odometry().first().map(pose_of).ok_or(ReplayError::Empty)?;
    let stages = crate::stages::build(&cfg.reconf.order, &cfg.features)?;
    let mut pipeline = Pipeline::new(&cfg, stages, start, CostModel::default())?;
    let (report, records) = run_dataset(&mut pipeline, dataset, &out.join(name), progress)
        .map_err(|source| ReplayError::Run { variant: name, source })?;
    Ok(Variant { name, report, records })
}

/// Tolerance of the regression comparison: absolute plus relative to the stored value.
/// The same binary on the same machine reproduces every bit (the runs are deterministic);
/// this leaves room only for libm differences between machines, far below anything a change
/// of behaviour produces (a trajectory that moves by 1 mm fails).
pub const TOLERANCE: f64 = 1e-9;

/// Compares one run folder's files with the expected folder's; returns a description of every
/// difference (empty when they agree).
pub fn compare_runs(expected: &Path, actual: &Path) -> Result<Vec<String>, ReplayError> {
    let mut diffs = Vec::new();
    let close = |a: f64, b: f64| (a - b).abs() <= TOLERANCE * (1.0 + b.abs());
    // Trajectories: pose by pose.
    let (e, a) =
        (read_tum(&expected.join("trajectory.tum"))?, read_tum(&actual.join("trajectory.tum"))?);
    if e.len() != a.len() {
        diffs.push(format!("trajectory.tum: {} poses expected, {} found", e.len(), a.len()));
    }
    for (i, (pe, pa)) in e.iter().zip(&a).enumerate() {
        let ve = [pe.timestamp_s, pe.position_m[0], pe.position_m[1], pe.position_m[2]];
        let va = [pa.timestamp_s, pa.position_m[0], pa.position_m[1], pa.position_m[2]];
        if ve.iter().zip(&va).any(|(x, y)| !close(*y, *x))
            || (pe.yaw_rad() - pa.yaw_rad()).abs() > TOLERANCE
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_overrides_section_by_section() {
        let mut base: toml::Table = "[ekf]\na = 1\nb = 2\n[fis]\nx = 1\n".parse().unwrap();
        merge(&mut base, "[ekf]\nb = 3\nc = 4\n".parse().unwrap());
        assert_eq!(base.to_string(), "[ekf]\na = 1\nb = 3\nc = 4\n\n[fis]\nx = 1\n");
    }
}
