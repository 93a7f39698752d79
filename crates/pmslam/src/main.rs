//! The `pmslam` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use pmslam::config::{Config, DEFAULT_TOML, ErrorSource, FeatureKind, FeaturesConfig, TimeSource};
use pmslam::dataset::import::{HEADING_BASELINE_M, ImportKind, ImportOptions, import};
use pmslam::export::write_features;
use pmslam::features::surf::{KernelChoice, Kernels};
use pmslam::pipeline::Pipeline;
use pmslam::run::{RunOptions, RunStatus, run_dataset};
use pmslam::scene::Scene;
use signal_hook::consts::{SIGINT, SIGTERM};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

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
  # The embedded circular traverse (rendered into target/ on first use), exactly as
  # `cargo xtask replay fixtures/circle` runs its reconfigurable variant:
  pmslam run --dataset fixtures/circle --out out/circle

  # Reproducible run (modelled time) with an online error signal, SURF only:
  pmslam run --config configs/default.toml --dataset DIR --out OUT \\
      --time-source modelled --error-source covariance --only surf

  # Your own sequence: write the folder layout of docs/dataset-format.md (dataset.toml with the
  # camera, frames/NNNNNN.png, odometry.tum, optionally groundtruth.tum).

Exit status: 0 on success; 1 with a message naming the file, key or frame otherwise.";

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

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ImportArg {
    /// A plain folder: images/ (frames in name order), odometry.tum (one row per frame),
    /// optional groundtruth.tum, camera.toml ([camera]).
    Folder,
    /// The Devon Island rover navigation dataset (Furgale et al., IJRR 2012).
    Devon,
    /// ESA's Katwijk beach dataset (Hewitt et al., IJRR 2018), one TraverseN/PartM folder.
    Katwijk,
    /// MADMAX (Meyer et al., JFR 2021), one sequence folder.
    Madmax,
}

impl From<ImportArg> for ImportKind {
    fn from(kind: ImportArg) -> Self {
        match kind {
            ImportArg::Folder => ImportKind::Folder,
            ImportArg::Devon => ImportKind::Devon,
            ImportArg::Katwijk => ImportKind::Katwijk,
            ImportArg::Madmax => ImportKind::Madmax,
        }
    }
}

const IMPORT_EXAMPLES: &str = "\
Examples:
  # Your own sequence: SRC/images/, SRC/odometry.tum, SRC/camera.toml ([camera] keys):
  pmslam import folder my-sequence --out data/my-sequence

  # Devon Island: the unzipped grey-rectified-512x384 sections and logs/; the camera's
  # height and pitch on the pushcart are not published, so give them:
  pmslam import devon devon-island --out data/devon --camera devon-camera.toml

  # Katwijk: one part folder; the wheel odometry needs the wheel radius, the LocCam
  # intrinsics come from --camera:
  pmslam import katwijk Traverse1/Part1 --out data/katwijk-1-1 \\
      --camera loccam.toml --wheel-radius 0.1

  # then
  pmslam run --dataset data/devon --out out/devon

A camera file is TOML with a [camera] table of any of the keys of configs/default.toml's
[camera]; its keys replace what the dataset publishes. The manifest's [source] says what
was read, made and assumed (docs/dataset-format.md has a section per dataset).

Exit status: 0 on success; 1 with a message naming the file, line or option otherwise.";

#[derive(Subcommand, Debug)]
enum Command {
    /// Detect features on images and write them in the peers' CSV formats.
    ///
    /// The detector's tuning comes from the [surf] or [saliency] section of CONFIG (every key
    /// optional, the other sections ignored; without --config, the defaults of
    /// configs/default.toml, i.e. the SLAM's).
    #[command(after_long_help = FEATURES_EXAMPLES)]
    Features {
        /// Which detector to run: surf (keypoints and 64-D descriptors, [surf]) or saliency
        /// (blobs, [saliency]).
        #[arg(long, value_name = "KIND")]
        detector: FeatureKind,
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
    /// Run the pipeline over a dataset folder or a fixture (see docs/dataset-format.md).
    ///
    /// Writes, frame by frame, into OUT: trajectory.tum (the estimate, TUM format for evo),
    /// frames.csv (one row per frame), events.csv (the reconfigurations) and summary.json,
    /// whose status is "running" until the run ends "ok", "interrupted" (SIGINT or SIGTERM:
    /// the current frame is finished and every file flushed) or "failed" (with the error). A
    /// run stopped half-way leaves valid files for the frames done. The
    /// configuration is the defaults (configs/default.toml), then each --config file, then
    /// the scene folder's config.toml if it has one; the camera is the dataset's.
    #[command(after_long_help = RUN_EXAMPLES)]
    Run {
        /// Configuration file over the defaults (repeat to layer several, later ones win).
        #[arg(long, value_name = "FILE")]
        config: Vec<PathBuf>,
        /// Dataset folder (dataset.toml, frames/, odometry.tum, optional groundtruth.tum), or
        /// a fixture folder (recipe.toml, optional config.toml).
        #[arg(long, value_name = "DIR")]
        dataset: PathBuf,
        /// Output folder (created if needed; a previous run's outputs there need --force).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Where fixtures are rendered (default: $CARGO_TARGET_DIR, else ./target).
        #[arg(long, value_name = "DIR")]
        cache: Option<PathBuf>,
        /// Override [metrics] time_source.
        #[arg(long, value_enum)]
        time_source: Option<TimeArg>,
        /// Override [metrics] error_source.
        #[arg(long, value_enum)]
        error_source: Option<ErrorArg>,
        /// Run a single feature configuration instead of [reconf] order: surf, saliency, or
        /// a [rung.NAME] of the configuration.
        #[arg(long, value_name = "NAME")]
        only: Option<String>,
        /// Replace a previous run's outputs in OUT (without it such a folder is refused).
        #[arg(long)]
        force: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Convert a real rover dataset into a dataset folder (see docs/dataset-format.md).
    ///
    /// Reads the dataset of KIND in SRC as it is published and writes DIR: dataset.toml (with
    /// the camera and a [source] saying what was read, made and assumed), frames.txt (the
    /// frames, read in place) or frames/ (--copy-frames), odometry.tum and groundtruth.tum,
    /// one row per frame.
    #[command(after_long_help = IMPORT_EXAMPLES)]
    Import {
        /// The dataset's kind.
        #[arg(value_enum)]
        kind: ImportArg,
        /// The dataset's folder as published (a sequence, part or section folder).
        #[arg(value_name = "SRC")]
        src: PathBuf,
        /// Output folder (created if needed).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Camera file ([camera] keys) over what the dataset publishes.
        #[arg(long, value_name = "FILE")]
        camera: Option<PathBuf>,
        /// The dataset's name (default: KIND-<SRC's folder name>).
        #[arg(long)]
        name: Option<String>,
        /// Decode the frames and write them as frames/NNNNNN.png instead of listing them.
        #[arg(long)]
        copy_frames: bool,
        /// Seed of a made odometry's slip and heading noise (Devon Island, MADMAX).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Katwijk: the rover's wheel radius in metres (its odometry is in wheel angles).
        #[arg(long, value_name = "METRES")]
        wheel_radius: Option<f64>,
        /// Devon Island, Katwijk: the heading of the GPS track is the direction of the chord
        /// between the positions this far before and after each frame, metres.
        #[arg(long, value_name = "METRES", default_value_t = HEADING_BASELINE_M)]
        heading_baseline: f64,
        /// Replace a dataset already in DIR.
        #[arg(long)]
        force: bool,
    },
    /// Show or check configurations.
    #[command(subcommand)]
    Config(ConfigCommand),
}

#[derive(Subcommand, Debug)]
enum ConfigCommand {
    /// Print the default configuration (configs/default.toml: every section and key with its
    /// default and the reason for it).
    Defaults,
    /// Validate configuration files (layered in the order given, as `run --config` layers
    /// them); prints the first error with its file, line and key.
    Check {
        /// The files.
        #[arg(required = true, value_name = "FILE")]
        files: Vec<PathBuf>,
    },
}

/// A run stopped by SIGINT or SIGTERM: its outputs are complete for the frames done.
#[derive(Debug)]
struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted (summary.json says so; the rows written are complete)")
    }
}

impl std::error::Error for Interrupted {}

/// The SURF kernels to run: all this CPU has, unless `PMSLAM_SURF_PORTABLE` (the portable
/// code only) or `PMSLAM_SURF_NO_AVX512` (AVX2 only) is set. The bits are the same either way.
fn kernels_from_env() -> Kernels {
    let set = |name: &str| std::env::var_os(name).is_some();
    Kernels::from_choice(KernelChoice::from_flags(
        set("PMSLAM_SURF_PORTABLE"),
        set("PMSLAM_SURF_NO_AVX512"),
    ))
}

/// Exit status of a run stopped by a signal: 128 + SIGINT, as shells report it.
const EXIT_INTERRUPTED: u8 = 130;

/// For the tests of the signal handling: `PMSLAM_TEST_INTERRUPT=N:INT` (or `:TERM`) makes
/// the process send itself that signal after N frames.
fn test_interrupt() -> Result<Option<(usize, i32)>> {
    let Some(value) = std::env::var_os("PMSLAM_TEST_INTERRUPT") else { return Ok(None) };
    let value = value.to_string_lossy();
    let parsed = value.split_once(':').and_then(|(n, s)| {
        let signal = match s {
            "INT" => SIGINT,
            "TERM" => SIGTERM,
            _ => return None,
        };
        n.parse().ok().map(|n| (n, signal))
    });
    parsed.map(Some).ok_or_else(|| {
        anyhow::anyhow!("PMSLAM_TEST_INTERRUPT: expected N:INT or N:TERM, found {value}")
    })
}

fn progress_bar(quiet: bool, template: &str) -> ProgressBar {
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(0) };
    bar.set_style(
        ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Features { detector, config, out, max_points, quiet, images } => {
            let mut features = match &config {
                Some(path) => Config::from_file(path)?.features,
                None => FeaturesConfig::default(),
            };
            features.kernels = kernels_from_env();
            if max_points.is_some() {
                features.surf.hessian.max_points = max_points;
            }
            let written = write_features(detector, &features, &images, &out, |w| {
                if !quiet {
                    eprintln!("{}: {} features", w.image.display(), w.features);
                }
            })?;
            let total: usize = written.iter().map(|w| w.features).sum();
            println!(
                "{} images, {total} {detector} features, written to {}",
                written.len(),
                out.display()
            );
            Ok(())
        }
        Command::Import {
            kind,
            src,
            out,
            camera,
            name,
            copy_frames,
            seed,
            wheel_radius,
            heading_baseline,
            force,
        } => {
            let mut options = ImportOptions {
                camera,
                name,
                copy_frames,
                force,
                wheel_radius_m: wheel_radius,
                heading_baseline_m: heading_baseline,
                ..ImportOptions::default()
            };
            options.slip.seed = seed;
            let dataset = import(kind.into(), &src, &out, &options)?;
            let manifest = dataset.manifest();
            println!("dataset:            {}", manifest.name);
            println!("frames:             {}", dataset.len());
            let [w, h] = dataset.camera().image_size_px();
            println!("frame size:         {w}x{h}");
            if let Some(source) = &manifest.source {
                for (what, text) in [
                    ("frames", &source.frames),
                    ("odometry", &source.odometry),
                    ("ground truth", &source.ground_truth),
                    ("camera", &source.camera),
                ] {
                    if let Some(text) = text {
                        println!("{:<20}{text}", format!("{what}:"));
                    }
                }
                for note in &source.notes {
                    println!("note:               {note}");
                }
            }
            println!("written to:         {}", out.display());
            Ok(())
        }
        Command::Config(ConfigCommand::Defaults) => {
            print!("{DEFAULT_TOML}");
            Ok(())
        }
        Command::Config(ConfigCommand::Check { files }) => {
            let paths: Vec<&std::path::Path> = files.iter().map(PathBuf::as_path).collect();
            Config::from_files(&paths)?;
            let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
            println!("ok: {}", names.join(" + "));
            Ok(())
        }
        Command::Run {
            config,
            dataset,
            out,
            cache,
            time_source,
            error_source,
            only,
            force,
            quiet,
        } => {
            let cache = cache
                .or_else(|| std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from))
                .unwrap_or_else(|| PathBuf::from("target"));
            let render =
                progress_bar(quiet, "rendering {elapsed_precise} [{bar:40}] {pos}/{len} frames");
            let configs: Vec<&std::path::Path> = config.iter().map(PathBuf::as_path).collect();
            let scene = Scene::open(&dataset, &configs, &cache, &|done, total| {
                render.set_length(total as u64);
                render.set_position(done as u64);
            });
            render.finish_and_clear();
            let Scene { mut config, dataset: data, .. } = scene?;
            if let Some(t) = time_source {
                config.metrics.time = match t {
                    TimeArg::Measured => TimeSource::Measured,
                    TimeArg::Modelled => TimeSource::Modelled,
                };
            }
            if let Some(e) = error_source {
                config.metrics.error = match e {
                    ErrorArg::GroundTruth => ErrorSource::GroundTruth,
                    ErrorArg::Covariance => ErrorSource::Covariance,
                    ErrorArg::Innovation => ErrorSource::Innovation,
                };
            }
            if let Some(name) = only {
                config.reconf.order = vec![name];
                if let Err(pmslam::Error::Stages(message)) = config.ladder() {
                    anyhow::bail!("--only: {message}");
                }
            }
            config.features.kernels = kernels_from_env();
            let mut pipeline = Pipeline::from_config(&config, &data)?;
            let bar = progress_bar(quiet, "{elapsed_precise} [{bar:40}] {pos}/{len} frames {msg}");
            bar.set_length(data.len() as u64);
            // SIGINT or SIGTERM: finish the frame, flush, and say "interrupted"; a second one
            // ends the process at once.
            let stop = Arc::new(AtomicBool::new(false));
            for signal in [SIGINT, SIGTERM] {
                signal_hook::flag::register_conditional_shutdown(signal, 130, Arc::clone(&stop))?;
                signal_hook::flag::register(signal, Arc::clone(&stop))?;
            }
            let interrupt_after = test_interrupt()?;
            let options = RunOptions { out_dir: &out, force, stop: Some(&stop) };
            let mut done = 0;
            let result = run_dataset(&mut pipeline, &data, &options, |_, _| {
                done += 1;
                bar.set_position(done as u64);
                if let Some((frames, signal)) = interrupt_after
                    && frames == done
                {
                    let _ = signal_hook::low_level::raise(signal);
                }
            });
            bar.finish_and_clear();
            let report = result?;
            if report.status == RunStatus::Interrupted {
                println!(
                    "interrupted:        after {} of {} frames",
                    report.frames, report.dataset_frames
                );
            }
            println!("frames:             {}", report.frames);
            let names: Vec<&str> = report.configurations.iter().map(String::as_str).collect();
            println!("configurations:     {}", names.join(" -> "));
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
            if report.status == RunStatus::Interrupted {
                return Err(Interrupted.into());
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is::<Interrupted>() => {
            eprintln!("{e}");
            ExitCode::from(EXIT_INTERRUPTED)
        }
        Err(e) => {
            eprintln!("error: {}", pmslam::error_message(e.as_ref()));
            ExitCode::FAILURE
        }
    }
}
