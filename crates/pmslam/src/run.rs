//! Running a pipeline over a dataset, writing as it goes.
//!
//! Outputs in the run folder, each flushed after every frame so that a run stopped half-way
//! leaves complete rows for the frames done:
//!
//! - `summary.json`: written first with `"status": "running"`, rewritten at the end with
//!   `"ok"`, `"interrupted"` (the stop flag was raised: by SIGINT or SIGTERM in `pmslam run`)
//!   or `"failed"` (with the error), and the figures of the frames done;
//! - `trajectory.tum`: the filter's pose per frame (TUM, readable by `evo`);
//! - `frames.csv`: one row per frame (the rung that ran it, features, landmarks, α, β,
//!   confidence, the action: `stay`, `hold`, `step_down` or `step_up`, estimated and true
//!   pose; header first);
//! - `events.csv`: one row per step along the ladder: `frame,event,from,to,cause,confidence,
//!   alpha_s,beta`, with the rungs by name and the cause `slow`, `inaccurate`,
//!   `slow_and_inaccurate` or `recovered` (see `pmslam_reconf::Cause`).
//!
//! A folder that holds a previous run's outputs is refused unless [`RunOptions::force`] is
//! set, which removes them first: a reused folder never mixes two runs.
//!
//! Memory: a run keeps one frame's image and records at a time, and a dozen numbers per
//! frame for the summary (its ATE and signal statistics), not the frames' records.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::dataset::tum::Precision;
use crate::dataset::{Dataset, FileError, TumPose};
use crate::depth::Pose2;
use crate::error::Error;
use crate::pipeline::{FrameInput, FrameRecord, Pipeline};
use crate::reconf::Action;
use crate::signals::{Agreement, OnlineSignals, SignalSample, online_signals, sample};
use crate::trajectory::{Ate, ate};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// Every frame was processed.
    Finished,
    /// The stop flag was raised; the frames before it are complete.
    Interrupted,
}

/// What a run did, in numbers (also written as `summary.json`).
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// Whether the run processed every frame.
    pub status: RunStatus,
    /// Frames processed.
    pub frames: usize,
    /// Frames in the dataset.
    pub dataset_frames: usize,
    /// Configurations (rungs, by name) that processed the frames, in order of first use.
    pub configurations: Vec<String>,
    /// Steps taken along the ladder (down and up).
    pub switches: usize,
    /// Sum of α over the frames (seconds).
    pub total_time_s: f64,
    /// Frame after which the first switch happened.
    pub switch_frame: Option<usize>,
    /// Absolute trajectory error after a rigid alignment (with ground truth).
    pub ate_aligned: Option<Ate>,
    /// Position error of the last frame against the truth, unaligned (metres).
    pub final_error_m: Option<f64>,
    /// Mean α over the frames before the first switch (all frames when none).
    pub mean_time_before_s: f64,
    /// Mean α over the frames after the first switch.
    pub mean_time_after_s: Option<f64>,
    /// Landmarks in the map at the end.
    pub landmarks: usize,
    /// Wall-clock frames per second of the whole loop (loading included).
    pub frames_per_s: f64,
    /// How the online error signals agreed with the true error (runs with ground truth).
    pub signals: OnlineSignals,
}

/// Where and how a run writes.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions<'a> {
    /// The output folder (created if needed).
    pub out_dir: &'a Path,
    /// Remove a previous run's outputs from the folder instead of refusing it.
    pub force: bool,
    /// Checked before each frame: when raised, the run stops after the current frame, with
    /// status `"interrupted"`.
    pub stop: Option<&'a AtomicBool>,
}

impl<'a> RunOptions<'a> {
    /// Write into `out_dir`, refusing a folder with a previous run's outputs, never stopped.
    #[must_use]
    pub fn new(out_dir: &'a Path) -> Self {
        RunOptions { out_dir, force: false, stop: None }
    }
}

/// The files a run writes into its folder.
pub const OUTPUT_FILES: [&str; 4] = ["summary.json", "trajectory.tum", "frames.csv", "events.csv"];

/// What the summary needs of a frame.
#[derive(Debug, Clone)]
struct Trace {
    index: usize,
    timestamp_s: f64,
    estimate: Pose2,
    truth: Option<Pose2>,
    alpha: f64,
    switched: bool,
    true_error_m: Option<f64>,
    signals: Option<SignalSample>,
    landmarks: usize,
    configuration: String,
}

impl Trace {
    fn of(r: &FrameRecord) -> Self {
        Trace {
            index: r.index,
            timestamp_s: r.timestamp_s,
            estimate: r.estimate,
            truth: r.truth,
            alpha: r.decision.time,
            switched: matches!(r.decision.action, Action::Switch { .. }),
            true_error_m: r.true_error_m,
            signals: sample(r),
            landmarks: r.landmarks,
            configuration: r.configuration.clone(),
        }
    }
}

struct Outputs {
    trajectory: BufWriter<File>,
    frames: BufWriter<File>,
    events: BufWriter<File>,
    dir: PathBuf,
    /// The ladder's rung names, for the events.
    names: Vec<String>,
}

const FRAMES_HEADER: &str = "frame,timestamp_s,configuration,detections,tracked,off_ground,too_far,accepted,rejected,augmented,landmarks,measured_time_s,modelled_time_s,alpha_s,beta,confidence,action,est_x_m,est_y_m,est_heading_rad,true_x_m,true_y_m,true_heading_rad,true_error_m,position_std_m,nis_normalised";
const EVENTS_HEADER: &str = "frame,event,from,to,cause,confidence,alpha_s,beta";

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| format!("{x}"))
}

impl Outputs {
    fn create(dir: &Path, names: Vec<String>) -> crate::Result<Self> {
        let io = |path: PathBuf| move |source| Error::Io(FileError { path, source });
        std::fs::create_dir_all(dir).map_err(io(dir.to_path_buf()))?;
        let open = |name: &str, header: Option<&str>| -> crate::Result<BufWriter<File>> {
            let path = dir.join(name);
            let mut w = BufWriter::new(File::create(&path).map_err(io(path.clone()))?);
            if let Some(h) = header {
                writeln!(w, "{h}").and_then(|()| w.flush()).map_err(io(path))?;
            }
            Ok(w)
        };
        Ok(Outputs {
            trajectory: open("trajectory.tum", Some("# timestamp tx ty tz qx qy qz qw"))?,
            frames: open("frames.csv", Some(FRAMES_HEADER))?,
            events: open("events.csv", Some(EVENTS_HEADER))?,
            dir: dir.to_path_buf(),
            names,
        })
    }

    fn write(&mut self, r: &FrameRecord) -> crate::Result<()> {
        let io = |name: &str| {
            let path = self.dir.join(name);
            move |source| Error::Io(FileError { path, source })
        };
        let e = r.estimate;
        let line = TumPose::planar(r.timestamp_s, e, 0.0).to_line(Precision::TRAJECTORY);
        self.trajectory
            .write_all(line.as_bytes())
            .and_then(|()| self.trajectory.flush())
            .map_err(io("trajectory.tum"))?;
        let d = &r.decision;
        let action = d.action.name();
        let t = r.truth;
        writeln!(
            self.frames,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.index,
            r.timestamp_s,
            r.configuration,
            r.detections,
            r.tracked,
            r.off_ground,
            r.too_far,
            r.ekf.accepted,
            r.ekf.rejected,
            r.ekf.augmented,
            r.landmarks,
            r.measured_time_s,
            r.modelled_time_s,
            d.time,
            d.error,
            d.confidence,
            action,
            e.x_m,
            e.y_m,
            e.heading_rad,
            opt(t.map(|t| t.x_m)),
            opt(t.map(|t| t.y_m)),
            opt(t.map(|t| t.heading_rad)),
            opt(r.true_error_m),
            r.ekf.position_std.sqrt_trace_m,
            opt(r.ekf.nis_normalised()),
        )
        .and_then(|()| self.frames.flush())
        .map_err(io("frames.csv"))?;
        if let Action::Switch { from, to, cause } = d.action {
            writeln!(
                self.events,
                "{},{},{},{},{},{},{},{}",
                r.index,
                d.action.name(),
                self.names.get(from).map_or("", String::as_str),
                self.names.get(to).map_or("", String::as_str),
                cause.name(),
                d.confidence,
                d.time,
                d.error
            )
            .and_then(|()| self.events.flush())
            .map_err(io("events.csv"))?;
        }
        Ok(())
    }
}

fn json_num(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x}"),
        _ => "null".into(),
    }
}

fn agreement_json(a: &Agreement) -> String {
    format!(
        "{{ \"frames\": {}, \"pearson\": {}, \"spearman\": {}, \"median_true_over_signal\": {} }}",
        a.frames,
        json_num(a.pearson),
        json_num(a.spearman),
        json_num(a.median_ratio)
    )
}

/// The summary's `status` field and, for a failed run, its error.
enum Status<'e> {
    Running,
    Done(RunStatus),
    Failed(&'e str),
}

fn write_summary(dir: &Path, report: &RunReport, status: &Status<'_>) -> crate::Result<()> {
    let path = dir.join("summary.json");
    let names: Vec<String> = report.configurations.iter().map(|c| format!("\"{c}\"")).collect();
    let ate = report.ate_aligned;
    let (status, error) = match status {
        Status::Running => ("running", None),
        Status::Done(RunStatus::Finished) => ("ok", None),
        Status::Done(RunStatus::Interrupted) => ("interrupted", None),
        Status::Failed(e) => ("failed", Some(*e)),
    };
    let text = format!(
        "{{\n  \"status\": \"{status}\",\n  \"error\": {},\n  \"frames\": {},\n  \"dataset_frames\": {},\n  \"configurations\": [{}],\n  \"switches\": {},\n  \"switch_frame\": {},\n  \"ate_aligned_rmse_m\": {},\n  \"ate_aligned_max_m\": {},\n  \"final_error_m\": {},\n  \"mean_time_before_s\": {},\n  \"mean_time_after_s\": {},\n  \"total_time_s\": {},\n  \"landmarks\": {},\n  \"frames_per_s\": {},\n  \"error_signals\": {{\n    \"covariance\": {},\n    \"innovation\": {}\n  }}\n}}\n",
        error.map_or_else(|| "null".to_string(), |e| format!("{e:?}")),
        report.frames,
        report.dataset_frames,
        names.join(", "),
        report.switches,
        report.switch_frame.map_or_else(|| "null".to_string(), |f| f.to_string()),
        json_num(ate.map(|a| a.rmse_m)),
        json_num(ate.map(|a| a.max_m)),
        json_num(report.final_error_m),
        json_num(Some(report.mean_time_before_s)),
        json_num(report.mean_time_after_s),
        json_num(Some(report.total_time_s)),
        report.landmarks,
        json_num(Some(report.frames_per_s)),
        agreement_json(&report.signals.covariance),
        agreement_json(&report.signals.innovation),
    );
    // Written beside and renamed over: a reader never sees half a summary.
    let tmp = dir.join("summary.json.part");
    std::fs::write(&tmp, text).map_err(FileError::at(&tmp))?;
    std::fs::rename(&tmp, &path).map_err(|source| Error::Io(FileError { path, source }))
}

/// Summarises the records of a run (all of its frames, in order).
pub fn summarise(records: &[FrameRecord], seconds: f64) -> RunReport {
    let traces: Vec<Trace> = records.iter().map(Trace::of).collect();
    summary(&traces, records.len(), RunStatus::Finished, seconds)
}

fn summary(traces: &[Trace], dataset_frames: usize, status: RunStatus, seconds: f64) -> RunReport {
    let mut configurations: Vec<String> = Vec::new();
    for r in traces {
        if !configurations.contains(&r.configuration) {
            configurations.push(r.configuration.clone());
        }
    }
    let switch_frame = traces.iter().find(|r| r.switched).map(|r| r.index);
    let mean = |rs: &[Trace]| -> Option<f64> {
        (!rs.is_empty()).then(|| rs.iter().map(|r| r.alpha).sum::<f64>() / rs.len() as f64)
    };
    let split = switch_frame
        .map_or(traces.len(), |f| traces.iter().position(|r| r.index > f).unwrap_or(traces.len()));
    let est: Vec<TumPose> =
        traces.iter().map(|r| TumPose::planar(r.timestamp_s, r.estimate, 0.0)).collect();
    let truth: Vec<TumPose> = traces
        .iter()
        .filter_map(|r| r.truth.map(|t| TumPose::planar(r.timestamp_s, t, 0.0)))
        .collect();
    let ate_aligned =
        (truth.len() == est.len()).then(|| ate(&truth, &est, true, 1e-6).ok()).flatten();
    let samples: Vec<SignalSample> = traces.iter().filter_map(|r| r.signals).collect();
    RunReport {
        status,
        frames: traces.len(),
        dataset_frames,
        configurations,
        switches: traces.iter().filter(|r| r.switched).count(),
        total_time_s: traces.iter().map(|r| r.alpha).sum(),
        switch_frame,
        ate_aligned,
        final_error_m: traces.last().and_then(|r| r.true_error_m),
        mean_time_before_s: mean(&traces[..split]).unwrap_or(0.0),
        mean_time_after_s: mean(&traces[split..]),
        landmarks: traces.last().map_or(0, |r| r.landmarks),
        frames_per_s: if seconds > 0.0 { traces.len() as f64 / seconds } else { 0.0 },
        signals: online_signals(&samples),
    }
}

/// Makes the output folder ready: created, and a previous run's files removed when `force`,
/// refused otherwise.
fn prepare(options: &RunOptions<'_>) -> crate::Result<()> {
    let dir = options.out_dir;
    std::fs::create_dir_all(dir).map_err(FileError::at(dir))?;
    let previous: Vec<PathBuf> =
        OUTPUT_FILES.iter().map(|f| dir.join(f)).filter(|p| p.exists()).collect();
    if previous.is_empty() {
        return Ok(());
    }
    if !options.force {
        return Err(Error::OutputExists(dir.to_path_buf()));
    }
    for p in previous {
        std::fs::remove_file(&p).map_err(FileError::at(&p))?;
    }
    Ok(())
}

/// Frame `i`'s period: the gap to the previous frame's timestamp, to the next one's for the
/// first frame, 1 s for a dataset of one frame (the timestamps increase strictly, so it is
/// positive).
fn frame_period(dataset: &Dataset, i: usize) -> f64 {
    let t = |k: usize| dataset.odometry().get(k).map(|p| p.timestamp_s);
    let k = i.max(1);
    t(k).zip(t(k - 1)).map_or(1.0, |(b, a)| b - a)
}

/// Runs `pipeline` over the frames of `dataset`, writing into the options' folder as it goes;
/// `on_frame(record, total)` sees each frame's record once it is written. Stops early, with
/// status [`RunStatus::Interrupted`], when the stop flag is raised. On a bad frame it stops
/// with the frame's error, after writing the outputs of the frames before it and a summary
/// saying `"failed"`.
///
/// # Errors
/// [`Error::OutputExists`] for a folder with a previous run's outputs (without `force`); the
/// first frame's or file's error.
pub fn run_dataset(
    pipeline: &mut Pipeline,
    dataset: &Dataset,
    options: &RunOptions<'_>,
    mut on_frame: impl FnMut(&FrameRecord, usize),
) -> crate::Result<RunReport> {
    let out_dir = options.out_dir;
    prepare(options)?;
    let started = std::time::Instant::now();
    let total = dataset.len();
    let mut traces: Vec<Trace> = Vec::new();
    let seconds = || started.elapsed().as_secs_f64();
    write_summary(out_dir, &summary(&traces, total, RunStatus::Finished, 0.0), &Status::Running)?;
    let mut out = Outputs::create(out_dir, pipeline.configurations().to_vec())?;
    let mut status = RunStatus::Finished;
    for i in 0..total {
        if options.stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
            status = RunStatus::Interrupted;
            break;
        }
        let result = dataset.frame(i).map_err(Error::from).and_then(|frame| {
            let input = FrameInput {
                index: frame.index,
                timestamp_s: frame.timestamp_s,
                period_s: frame_period(dataset, i),
                image: &frame.image,
                commanded: frame.odometry.to_planar(),
                truth: frame.ground_truth.as_ref().map(TumPose::to_planar),
            };
            pipeline.step(&input)
        });
        let written = result.and_then(|record| out.write(&record).map(|()| record));
        match written {
            Ok(record) => {
                traces.push(Trace::of(&record));
                on_frame(&record, total);
            }
            Err(e) => {
                let report = summary(&traces, total, RunStatus::Interrupted, seconds());
                write_summary(out_dir, &report, &Status::Failed(&e.to_string()))?;
                return Err(e);
            }
        }
    }
    let report = summary(&traces, total, status, seconds());
    write_summary(out_dir, &report, &Status::Done(status))?;
    Ok(report)
}
