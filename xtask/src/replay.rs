//! `cargo xtask replay FIXTURE [--out DIR] [--config FILE] [--measured]`: the paper's
//! experiment on a fixture. Renders the fixture if its frames are not cached, runs three
//! variants (reconfigurable, SURF only, saliency only) with the modelled computation time
//! (reproducible), prints a summary table and writes the paper's Figures 7-11 as SVG.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use pmslam::config::{Config, TimeSource};
use pmslam::dataset::Dataset;
use pmslam::pipeline::FrameRecord;
use pmslam::replay::{self, PAPER_CONFIG, VARIANTS, Variant};
use pmslam::scene::Scene;

use crate::plot::{self, Chart, Series};

struct Args {
    fixture: PathBuf,
    out: Option<PathBuf>,
    config: Option<PathBuf>,
    measured: bool,
}

fn parse(args: &[String]) -> Result<Args> {
    let mut fixture = None;
    let (mut out, mut config, mut measured) = (None, None, false);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = Some(PathBuf::from(it.next().context("--out needs a folder")?)),
            "--config" => {
                config = Some(crate::resolve(it.next().context("--config needs a file")?))
            }
            "--measured" => measured = true,
            s if s.starts_with("--") => bail!("replay: unknown option `{s}`"),
            s => fixture = Some(crate::resolve(s)),
        }
    }
    let fixture = fixture
        .context("usage: cargo xtask replay FIXTURE [--out DIR] [--config FILE] [--measured]")?;
    Ok(Args { fixture, out, config, measured })
}

/// A progress bar labelled `prefix` (the replay's steps line up under each other).
fn progress(prefix: &'static str, len: usize) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>16} [{bar:40}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(prefix);
    bar
}

fn run_variant(
    config: &Config,
    dataset: &Dataset,
    variant: (&'static str, &[&str]),
    out: &Path,
) -> Result<Variant> {
    let bar = progress(variant.0, dataset.len());
    let result =
        replay::run_variant(config, dataset, variant, out, |d, _| bar.set_position(d as u64));
    bar.finish_and_clear();
    Ok(result?)
}

fn series(name: &str, records: &[FrameRecord], f: impl Fn(&FrameRecord) -> Option<f64>) -> Series {
    Series {
        name: name.to_string(),
        points: records.iter().filter_map(|r| f(r).map(|y| (r.index as f64, y))).collect(),
        dashed: false,
    }
}

/// `cargo xtask replay`.
pub fn run(args: &[String]) -> Result<()> {
    replay(args, false)
}

/// `cargo xtask bless FIXTURE`: replays the fixture and stores each variant's trajectory and
/// per-frame log under `FIXTURE/expected/<variant>/`, which the regression test compares
/// with. The only way those files change.
/// With no fixture, every fixture of `fixtures/`.
pub fn bless(args: &[String]) -> Result<()> {
    if args.iter().any(|a| !a.starts_with("--")) {
        return replay(args, true);
    }
    for fixture in crate::suite::all_fixtures()? {
        let mut one = vec![fixture.display().to_string()];
        one.extend(args.iter().cloned());
        replay(&one, true)?;
    }
    Ok(())
}

/// The fixture's dataset (rendered if not cached), its configuration and the output folder.
struct Setup {
    args: Args,
    config: Config,
    dataset: Dataset,
    out: PathBuf,
}

fn setup(args: &[String], measured: bool) -> Result<Setup> {
    let args = parse(args)?;
    let root = crate::repo_root();
    let cache =
        std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
    let bar = progress("rendering", 0);
    // The paper's policy first (configs/paper.toml), then the user's files; the fixture's
    // config.toml comes last.
    let paper = root.join(PAPER_CONFIG);
    let configs: Vec<&Path> =
        std::iter::once(paper.as_path()).chain(args.config.iter().map(PathBuf::as_path)).collect();
    let scene = Scene::open(&args.fixture, &configs, &cache, &|d, n| {
        bar.set_length(n as u64);
        bar.set_position(d as u64);
    });
    bar.finish_and_clear();
    let Scene { name, dataset, mut config, config_files, .. } = scene?;
    if measured || args.measured {
        config.metrics.time = TimeSource::Measured;
    }
    config.features.kernels = crate::kernels_from_env();
    let out = args.out.clone().unwrap_or_else(|| root.join("target/replay").join(&name));
    let layers: Vec<String> = config_files.iter().map(|p| p.display().to_string()).collect();
    println!(
        "scene {name}: {} -> {} ({} frames), config: defaults{}",
        args.fixture.display(),
        dataset.root().display(),
        dataset.len(),
        layers.iter().map(|l| format!(" + {l}")).collect::<String>()
    );
    Ok(Setup { args, config, dataset, out })
}

/// `cargo xtask calibrate FIXTURE`: runs the three variants with the measured time and fits
/// the cost model's coefficients to it (see `pmslam::calibrate`), printing them with how
/// well the default and the fitted model follow the measured times.
pub fn calibrate(args: &[String]) -> Result<()> {
    let Setup { config, dataset, out, .. } = setup(args, true)?;
    let mut samples = Vec::new();
    for variant in VARIANTS {
        let v = run_variant(&config, &dataset, variant, &out.join("calibrate"))?;
        samples.extend(pmslam::calibrate::samples(&v.records));
    }
    let fitted = pmslam::calibrate::fit(&samples).context("no frames to fit")?;
    let names = pmslam::pipeline::TERM_NAMES;
    let default = pmslam::pipeline::CostModel::default();
    println!("{:<18} {:>12} {:>12}", "coefficient", "default", "fitted");
    for ((name, d), f) in names.iter().zip(default.as_array()).zip(fitted.as_array()) {
        println!("{name:<18} {d:>12.4e} {f:>12.4e}");
    }
    println!("fitted, to paste: [{}]", fitted.as_array().map(|c| format!("{c:.3e}")).join(", "));
    for (name, model) in [("default", &default), ("fitted", &fitted)] {
        let e = pmslam::calibrate::evaluate(model, &samples);
        println!(
            "{name:<8} over {} frames: median |modelled/measured - 1| = {:.3}, Pearson r = {}, total modelled / measured = {:.3}",
            e.frames,
            e.median_relative_error,
            e.pearson.map_or_else(|| "-".to_string(), |r| format!("{r:.3}")),
            e.total_ratio
        );
    }
    Ok(())
}

fn replay(args: &[String], bless: bool) -> Result<()> {
    let Setup { args, config, dataset, out } = setup(args, false)?;
    let started = std::time::Instant::now();
    let mut variants = Vec::new();
    for variant in VARIANTS {
        variants.push(run_variant(&config, &dataset, variant, &out)?);
    }
    let seconds = started.elapsed().as_secs_f64();

    println!();
    println!(
        "{:<16} {:>6} {:>8} {:>10} {:>10} {:>12} {:>12} {:>10} {:>8}",
        "variant",
        "frames",
        "switch",
        "ATE rmse",
        "final err",
        "mean α pre",
        "mean α post",
        "landmarks",
        "fps"
    );
    for v in &variants {
        let r = &v.report;
        println!(
            "{:<16} {:>6} {:>8} {:>9.3}m {:>9.3}m {:>11.4}s {:>12} {:>10} {:>8.1}",
            v.name,
            r.frames,
            r.switch_frame.map_or_else(|| "-".to_string(), |f| f.to_string()),
            r.ate_aligned.map_or(f64::NAN, |a| a.rmse_m),
            r.final_error_m.unwrap_or(f64::NAN),
            r.mean_time_before_s,
            r.mean_time_after_s.map_or_else(|| "-".to_string(), |t| format!("{t:.4}s")),
            r.landmarks,
            r.frames_per_s,
        );
    }
    println!("three variants in {seconds:.1} s");
    // Frames per second of each feature configuration on its own (the wall clock of detection,
    // tracking and filtering, over every frame it processed in the three runs).
    let mut per_config: Vec<(&str, f64, usize)> = Vec::new();
    for r in variants.iter().flat_map(|v| &v.records) {
        match per_config.iter_mut().find(|(c, _, _)| *c == r.configuration) {
            Some(e) => {
                e.1 += r.measured_time_s;
                e.2 += 1;
            }
            None => per_config.push((&r.configuration, r.measured_time_s, 1)),
        }
    }
    for (name, total, n) in &per_config {
        println!(
            "  {name:<16} {:>7.1} frames/s (mean {:.4} s of detection, tracking and filtering over {n} frames)",
            *n as f64 / total,
            total / *n as f64
        );
    }
    let model = pmslam::pipeline::CostModel::default();
    for v in &variants {
        let e = pmslam::calibrate::evaluate(&model, &pmslam::calibrate::samples(&v.records));
        println!(
            "  {:<16} modelled α against this run's wall clock: median |modelled/measured - 1| {:.2}, r {}, totals {:.2}",
            v.name,
            e.median_relative_error,
            e.pearson.map_or_else(|| "-".to_string(), |r| format!("{r:.2}")),
            e.total_ratio
        );
    }

    // The paper's claims, checked.
    let reconf = &variants[0];
    let surf = &variants[1];
    match reconf.report.switch_frame {
        None => println!(
            "claim: the reconfiguration triggers .......... NO (confidence never fell below the threshold)"
        ),
        Some(f) => {
            println!("claim: the reconfiguration triggers .......... yes, after frame {f}");
            let after = |rs: &[FrameRecord]| -> f64 {
                let v: Vec<f64> =
                    rs.iter().filter(|r| r.index > f).map(|r| r.decision.time).collect();
                v.iter().sum::<f64>() / v.len().max(1) as f64
            };
            let (a, b) = (after(&reconf.records), after(&surf.records));
            let drop = 100.0 * (1.0 - a / b);
            println!(
                "claim: mean α after the switch falls >= 30 % vs SURF only .. {} ({a:.4} s vs {b:.4} s: {drop:.0} %)",
                if drop >= 30.0 { "yes" } else { "NO" }
            );
        }
    }
    if let (Some(a), Some(b)) = (reconf.report.final_error_m, surf.report.final_error_m) {
        println!(
            "claim: the run ends with a lower error than SURF only ...... {} ({a:.3} m vs {b:.3} m)",
            if a < b { "yes" } else { "NO" }
        );
    }

    if let Some(f) = reconf.report.switch_frame {
        // "The error stops growing": the least-squares growth of the true error over the
        // frames after the switch, both runs over the same frames.
        let growth = |rs: &[FrameRecord]| -> Option<f64> {
            let (x, y): (Vec<f64>, Vec<f64>) = rs
                .iter()
                .filter(|r| r.index > f)
                .filter_map(|r| r.true_error_m.map(|e| (r.index as f64, e)))
                .unzip();
            pmslam::signals::slope(&x, &y)
        };
        if let (Some(a), Some(b)) = (growth(&reconf.records), growth(&surf.records)) {
            println!(
                "       error growth after the switch: {:+.2} mm/frame (reconfigurable) vs {:+.2} mm/frame (SURF only)",
                1e3 * a,
                1e3 * b
            );
        }
    }

    println!();
    println!(
        "online error signals against the true error (Pearson r / Spearman ρ / median error÷signal):"
    );
    println!(
        "{:<16} {:>34} {:>34}",
        "variant", "covariance (σ of position)", "innovation (NIS / dof)"
    );
    let cell = |a: &pmslam::signals::Agreement| -> String {
        let f = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.2}"));
        format!("{} / {} / {} ({} fr)", f(a.pearson), f(a.spearman), f(a.median_ratio), a.frames)
    };
    for v in &variants {
        let s = &v.report.signals;
        println!("{:<16} {:>34} {:>34}", v.name, cell(&s.covariance), cell(&s.innovation));
    }

    figures(&config, &variants, &out)?;
    println!("outputs and figures in {}", out.display());
    if bless {
        for v in &variants {
            let dir = args.fixture.join("expected").join(v.name);
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            for file in replay::COMPARED_FILES {
                let (from, to) = (out.join(v.name).join(file), dir.join(file));
                std::fs::copy(&from, &to)
                    .with_context(|| format!("copying {} to {}", from.display(), to.display()))?;
            }
        }
        println!("blessed: {}", args.fixture.join("expected").display());
        return Ok(());
    }
    if args.measured || args.config.is_some() {
        println!("regression: not compared (--measured or --config changes the runs)");
        return Ok(());
    }
    check_expected(&args.fixture, &variants, &out)
}

/// Compares each variant's outputs with the fixture's stored ones (`expected/<variant>/`,
/// written by `cargo xtask bless`), when it has them: an error on any difference.
fn check_expected(fixture: &Path, variants: &[Variant], out: &Path) -> Result<()> {
    let runs: Vec<(&str, PathBuf)> = variants.iter().map(|v| (v.name, out.join(v.name))).collect();
    check_runs(fixture, &runs)
}

/// Compares runs `(stored variant, run folder)` with `fixture/expected/<stored variant>/`,
/// printing each verdict: an error on any difference. A fixture without expected outputs
/// passes with a note.
pub fn check_runs(fixture: &Path, runs: &[(&str, PathBuf)]) -> Result<()> {
    let expected = fixture.join("expected");
    if !expected.is_dir() {
        println!(
            "regression: {} has no expected outputs (cargo xtask bless stores them)",
            fixture.display()
        );
        return Ok(());
    }
    let mut failed = 0;
    for (name, dir) in runs {
        let diffs = replay::compare_runs(&expected.join(name), dir)?;
        if diffs.is_empty() {
            println!("regression: {} matches {}", dir.display(), expected.join(name).display());
        } else {
            failed += 1;
            println!("regression: {} differs in {} places, first:", dir.display(), diffs.len());
            for d in diffs.iter().take(8) {
                println!("  {d}");
            }
        }
    }
    if failed > 0 {
        bail!(
            "{failed} of {} runs differ from {} (if the change is intended: cargo xtask bless {})",
            runs.len(),
            expected.display(),
            fixture.display()
        );
    }
    Ok(())
}

fn figures(config: &Config, variants: &[Variant], out: &Path) -> Result<()> {
    let engine = &config.fis;
    let s = engine.surface(0, 1, 61, 61, 0, &[0.0, 0.0])?;
    let def = engine.definition();
    plot::heatmap(
        &out.join("fig7_fis_surface.svg"),
        "Fig. 7: FIS output surface",
        (&def.inputs[0].name, &def.inputs[1].name),
        &s.x,
        &s.y,
        &s.z,
    )?;
    let reconf = &variants[0].records;
    let switch = variants[0].report.switch_frame;
    let vlines: Vec<(f64, String)> =
        switch.map(|f| (f as f64 + 0.5, format!("switch after frame {f}"))).into_iter().collect();

    let xy = |name: &str,
              rs: &[FrameRecord],
              f: &dyn Fn(&FrameRecord) -> Option<(f64, f64)>,
              dashed: bool| Series {
        name: name.to_string(),
        points: rs.iter().filter_map(f).collect(),
        dashed,
    };
    let mut traj = vec![
        xy("truth", reconf, &|r| r.truth.map(|t| (t.x_m, t.y_m)), false),
        xy("planned (commanded)", reconf, &|r| Some((r.commanded.x_m, r.commanded.y_m)), true),
    ];
    for v in variants {
        traj.push(xy(v.name, &v.records, &|r| Some((r.estimate.x_m, r.estimate.y_m)), false));
    }
    plot::line_chart(
        &out.join("fig8_trajectory.svg"),
        &Chart {
            title: "Fig. 8: pose estimate vs truth and planned path",
            x_label: "x (m)",
            y_label: "y (m)",
            series: traj,
            hlines: vec![],
            vlines: vec![],
            equal_aspect: true,
        },
    )?;
    plot::line_chart(
        &out.join("fig9_confidence.svg"),
        &Chart {
            title: "Fig. 9: FIS confidence",
            x_label: "frame",
            y_label: "confidence",
            series: vec![series("reconfigurable", reconf, |r| Some(r.decision.confidence))],
            hlines: vec![(
                config.reconf.policy.threshold,
                format!("threshold {}", config.reconf.policy.threshold),
            )],
            vlines: vlines.clone(),
            equal_aspect: false,
        },
    )?;
    plot::line_chart(
        &out.join("fig10_time.svg"),
        &Chart {
            title: "Fig. 10: computation time per frame (α)",
            x_label: "frame",
            y_label: "α (s)",
            series: vec![
                series("reconfigurable", reconf, |r| Some(r.decision.time)),
                series("SURF only", &variants[1].records, |r| Some(r.decision.time)),
            ],
            hlines: vec![],
            vlines: vlines.clone(),
            equal_aspect: false,
        },
    )?;
    plot::line_chart(
        &out.join("fig11_error.svg"),
        &Chart {
            title: "Fig. 11: position error per frame",
            x_label: "frame",
            y_label: "error (m)",
            series: vec![
                series("reconfigurable", reconf, |r| r.true_error_m),
                series("SURF only", &variants[1].records, |r| r.true_error_m),
            ],
            hlines: vec![],
            vlines,
            equal_aspect: false,
        },
    )?;
    Ok(())
}
