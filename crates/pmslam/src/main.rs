//! The `pmslam` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use pmslam::config::{Config, ErrorSource, TimeSource};
use pmslam::dataset::Dataset;
use pmslam::export::{Detector, write_features};
use pmslam::features_config::FeaturesConfig;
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

#[derive(Clone, Copy, Debug, ValueEnum)]
enum DetectorArg {
    /// SURF keypoints and 64-D descriptors ([surf] of the configuration).
    Surf,
    /// Visual-saliency blobs ([saliency] of the configuration).
    Saliency,
}

const FEATURES_EXAMPLES: &str = "\
Examples:
  # SURF on the peers' images, then score them next to OpenCV's SIFT:
  pmslam features --detector surf ../shared/peers/vision/images/*.png --out /tmp/kp-surf
  cd ../shared/peers/vision && ../run.sh repeatability.py --batch /tmp/kp-surf --topk 1000

  # Saliency blobs tuned for photographs rather than planetary frames:
  pmslam features --detector saliency --config configs/photographs.toml IMAGE... --out /tmp/kp-sal

Outputs per image <stem>.png: <stem>.kp.csv (x,y,scale,angle,response) and, for SURF,
<stem>.desc.csv (d0..d63). Images are done in order; an unreadable one stops the command with
its name, after the files of the images before it are complete.

Exit status: 0 on success; 1 with a message naming the file or key otherwise.";

#[derive(Subcommand, Debug)]
enum Command {
    /// Detect features on images and write them in the peers' CSV formats.
    ///
    /// The detector's tuning comes from the [surf] or [saliency] section of CONFIG (every key
    /// optional, the other sections ignored; without --config, the defaults of
    /// configs/default.toml, i.e. the SLAM's).
    #[command(after_long_help = FEATURES_EXAMPLES)]
    Features {
        /// Which detector to run.
        #[arg(long, value_enum)]
        detector: DetectorArg,
        /// Configuration file whose [surf] / [saliency] section tunes the detector.
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Output folder (created if needed; existing files are overwritten).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Keep only the strongest N SURF points (overrides [surf] max_points).
        #[arg(long, value_name = "N")]
        max_points: Option<usize>,
        /// No per-image lines on standard error.
        #[arg(long)]
        quiet: bool,
        /// Images (PNG; 16-bit and colour are converted to 8-bit gray).
        #[arg(required = true, value_name = "IMAGE")]
        images: Vec<PathBuf>,
    },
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
        Command::Features { detector, config, out, max_points, quiet, images } => {
            let mut features = match &config {
                Some(path) => Config::features_from_file(path)?,
                None => FeaturesConfig::default(),
            };
            if max_points.is_some() {
                features.surf.hessian.max_points = max_points;
            }
            let detector = match detector {
                DetectorArg::Surf => Detector::Surf,
                DetectorArg::Saliency => Detector::Saliency,
            };
            let written = write_features(detector, &features, &images, &out, |w| {
                if !quiet {
                    eprintln!("{}: {} features", w.image.display(), w.features);
                }
            })?;
            let total: usize = written.iter().map(|w| w.features).sum();
            println!(
                "{} images, {total} {} features, written to {}",
                written.len(),
                detector.name(),
                out.display()
            );
            Ok(())
        }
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
