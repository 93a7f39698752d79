//! The `pmslam` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use pmslam::config::{Config, ErrorSource, TimeSource};
use pmslam::dataset::Dataset;
use pmslam::pipeline::{CostModel, Pipeline};
use pmslam::run::{pose_of, run_dataset};

/// Reconfigurable planetary monocular SLAM (Shaukat, Bajpai and Gao): SURF or saliency
/// features, Direct Depth, an EKF, and a fuzzy confidence that switches the feature stage.
#[derive(Parser, Debug)]
#[command(name = "pmslam", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum TimeArg {
    /// Wall-clock time of each frame (not reproducible).
    Measured,
    /// A deterministic cost from operation counts (reproducible).
    Modelled,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ErrorArg {
    /// Position error against the dataset's ground truth.
    GroundTruth,
    /// Position standard deviation from the EKF covariance.
    Covariance,
    /// Normalised innovation squared of the frame's measurements.
    Innovation,
}

const RUN_EXAMPLES: &str = "\
Examples:
  # Render the embedded circular traverse (prints the dataset folder), then run on it:
  cargo xtask render fixtures/circle
  pmslam run --config configs/default.toml --dataset target/pmslam-sim/circle-<hash> --out out/circle

  # Reproducible run (modelled time) with an online error signal, SURF only:
  pmslam run --config configs/default.toml --dataset DIR --out OUT \\
      --time-source modelled --error-source covariance --only surf

  # Your own sequence: write the folder layout of docs/dataset-format.md (dataset.toml with the
  # camera, frames/NNNNNN.png, odometry.tum, optionally groundtruth.tum).

Exit status: 0 on success; 1 with a message naming the file, key or frame otherwise.";

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the pipeline over a dataset folder (see docs/dataset-format.md).
    ///
    /// Writes, frame by frame, into OUT: trajectory.tum (the estimate, TUM format for evo),
    /// frames.csv (one row per frame), events.csv (the reconfigurations) and, at the end,
    /// summary.json. A run stopped half-way leaves valid files for the frames done. The
    /// camera comes from the dataset's manifest; everything else from CONFIG.
    #[command(after_long_help = RUN_EXAMPLES)]
    Run {
        /// Configuration file (e.g. configs/default.toml).
        #[arg(long, value_name = "FILE")]
        config: PathBuf,
        /// Dataset folder (dataset.toml, frames/, odometry.tum, optional groundtruth.tum).
        #[arg(long, value_name = "DIR")]
        dataset: PathBuf,
        /// Output folder (created if needed; existing files are overwritten).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Override [metrics] time_source.
        #[arg(long, value_enum)]
        time_source: Option<TimeArg>,
        /// Override [metrics] error_source.
        #[arg(long, value_enum)]
        error_source: Option<ErrorArg>,
        /// Run a single configuration (e.g. `surf`) instead of [reconf] order.
        #[arg(long, value_name = "NAME")]
        only: Option<String>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run { config, dataset, out, time_source, error_source, only, quiet } => {
            let mut cfg = Config::from_file(&config)?;
            if let Some(t) = time_source {
                cfg.metrics.time = match t {
                    TimeArg::Measured => TimeSource::Measured,
                    TimeArg::Modelled => TimeSource::Modelled,
                };
            }
            if let Some(e) = error_source {
                cfg.metrics.error = match e {
                    ErrorArg::GroundTruth => ErrorSource::GroundTruth,
                    ErrorArg::Covariance => ErrorSource::Covariance,
                    ErrorArg::Innovation => ErrorSource::Innovation,
                };
            }
            if let Some(name) = only {
                cfg.reconf.order = vec![name];
            }
            let data = Dataset::open(&dataset)?;
            cfg.camera = data.camera_params();
            let start = data
                .odometry()
                .first()
                .map(pose_of)
                .with_context(|| format!("{}: the dataset has no frames", dataset.display()))?;
            let stages = pmslam::stages::build(&cfg.reconf.order, &cfg.features)?;
            let mut pipeline = Pipeline::new(&cfg, stages, start, CostModel::default())?;
            let bar =
                if quiet { ProgressBar::hidden() } else { ProgressBar::new(data.len() as u64) };
            bar.set_style(
                ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:40}] {pos}/{len} frames {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            let result = run_dataset(&mut pipeline, &data, &out, |done, _| {
                bar.set_position(done as u64);
            });
            bar.finish_and_clear();
            let (report, _) = result?;
            println!("frames:             {}", report.frames);
            println!("configurations:     {}", report.configurations.join(" -> "));
            match report.switch_frame {
                Some(f) => println!("switched after:     frame {f}"),
                None => println!("switched after:     never"),
            }
            if let Some(a) = report.ate_aligned {
                println!("ATE (aligned) RMSE: {:.4} m (max {:.4} m)", a.rmse_m, a.max_m);
            }
            if let Some(e) = report.final_error_m {
                println!("final error:        {e:.4} m");
            }
            println!("mean time before:   {:.4} s", report.mean_time_before_s);
            if let Some(t) = report.mean_time_after_s {
                println!("mean time after:    {t:.4} s");
            }
            println!("landmarks:          {}", report.landmarks);
            println!("frames per second:  {:.1}", report.frames_per_s);
            println!("outputs:            {}", out.display());
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The library errors already quote their cause; print a cause only when it adds.
            let mut message = String::new();
            for cause in e.chain() {
                let text = cause.to_string();
                if !message.contains(&text) {
                    if !message.is_empty() {
                        message.push_str(": ");
                    }
                    message.push_str(&text);
                }
            }
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
