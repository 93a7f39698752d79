//! Project chores: `cargo xtask <command> [args]`.
//!
//! Every chore is a subcommand; the repository root is found from this crate's manifest
//! directory, so the commands work from anywhere inside the checkout.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};

mod features;
mod fuzz;
mod plot;
mod render;
mod replay;
mod suite;

const USAGE: &str = "\
usage: cargo xtask <command> [args]

commands:
  fis-surface [CONFIG] [--out FILE] [--svg FILE] [--n N]
        sample the confidence surface of CONFIG's [fis] section (default
        configs/default.toml) over an N x N grid of (time, error) (default 31), the
        paper's Figure 7; writes CSV (time,error,performance) to FILE or stdout,
        and with --svg a heat map
  render FIXTURE [--force]
        render a fixture's frames into the cache under target/ (e.g. fixtures/circle)
  features --detector surf IMAGE... --out DIR
        detect and describe features, writing the peers' CSV formats
  replay FIXTURE [--out DIR] [--config FILE] [--measured]
        the paper's experiment: render FIXTURE if needed, run it reconfigurable,
        SURF only and saliency only (configs/paper.toml), print a summary, write
        Figures 7-11 (SVG) and compare each run with FIXTURE/expected when it has
        one (a difference is an error)
  calibrate FIXTURE [--config FILE]
        run FIXTURE's three variants with the measured time and fit the cost model
        of the modelled time to it (prints the coefficients and the fit)
  fuzz [TARGET...] [--cases N] [--seed S]
        mutation fuzzing of the file readers (config, fis, fll, matlab, fcl, manifest,
        tum, recipe, frame; default all, 100000 cases each), each target in a child process so that
        aborts and hangs count; failing inputs are saved under fixtures/fuzz/
  suite [FIXTURE...] [--out DIR]
        every fixture (default: all of fixtures/) as the default ladder, the paper's
        policy and each rung alone; writes target/suite/scoreboard.md and .json (ATE,
        its share of the distance, final error, α total, mean and p95, steps, the
        ladder's verdicts) and an error-against-cost SVG per fixture
  bless [FIXTURE]
        replay FIXTURE (default: every fixture) and store its trajectories and
        per-frame logs in FIXTURE/expected/, which the replay, the suite and the
        regression test compare with
";

/// A command line written as one string, split at whitespace (for the subcommands' tests).
#[cfg(test)]
fn words(s: &str) -> Vec<String> {
    s.split_whitespace().map(str::to_owned).collect()
}

/// The SURF kernels, as `pmslam run` chooses them: all this CPU has, unless
/// `PMSLAM_SURF_PORTABLE` (portable code only) or `PMSLAM_SURF_NO_AVX512` (AVX2 only) is set.
/// The bits are the same either way.
pub fn kernels_from_env() -> pmslam::features::surf::Kernels {
    use pmslam::features::surf::{KernelChoice, Kernels};
    let set = |name: &str| std::env::var_os(name).is_some();
    Kernels::from_choice(KernelChoice::from_flags(
        set("PMSLAM_SURF_PORTABLE"),
        set("PMSLAM_SURF_NO_AVX512"),
    ))
}

/// The repository root (xtask lives one level below it).
pub fn repo_root() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().map_or_else(|| manifest.to_path_buf(), Path::to_path_buf)
}

/// Resolves a user-given path against the current directory, falling back to the repo root
/// (so `cargo xtask render fixtures/circle` works from any subdirectory).
pub fn resolve(path: &str) -> PathBuf {
    let p = PathBuf::from(path);
    if p.is_absolute() || p.exists() { p } else { repo_root().join(p) }
}

fn fis_surface(args: &[String]) -> Result<()> {
    let mut config = None;
    let mut out = None;
    let mut svg = None;
    let mut n = 31usize;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = Some(it.next().context("--out needs a file")?.clone()),
            "--svg" => svg = Some(PathBuf::from(it.next().context("--svg needs a file")?)),
            "--n" => {
                let v = it.next().context("--n needs a number")?;
                n = v.parse().with_context(|| format!("--n: `{v}` is not a whole number"))?;
                if n < 2 {
                    bail!("--n: the grid needs at least 2 points a side, found {n}");
                }
            }
            s if s.starts_with("--") => bail!("fis-surface: unknown option `{s}`\n\n{USAGE}"),
            s => config = Some(s.to_string()),
        }
    }
    let path = resolve(config.as_deref().unwrap_or("configs/default.toml"));
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let table: toml::Table =
        text.parse().with_context(|| format!("{}: invalid toml", path.display()))?;
    let fis = table
        .get("fis")
        .and_then(|v| v.as_table())
        .with_context(|| format!("{}: no [fis] section", path.display()))?;
    let engine = pmslam::fuzzy::Engine::from_toml_table(fis, "fis")
        .with_context(|| format!("{}", path.display()))?;
    if engine.num_inputs() != 2 {
        bail!(
            "{}: fis-surface needs a FIS with two inputs, found {}",
            path.display(),
            engine.num_inputs()
        );
    }
    let surface = engine.surface(0, 1, n, n, 0, &[0.0, 0.0])?;
    let def = engine.definition();
    let mut csv =
        format!("{},{},{}\n", def.inputs[0].name, def.inputs[1].name, def.outputs[0].name);
    for (j, y) in surface.y.iter().enumerate() {
        for (i, x) in surface.x.iter().enumerate() {
            csv.push_str(&format!("{x},{y},{}\n", surface.z[j * surface.x.len() + i]));
        }
    }
    if let Some(file) = &svg {
        create_parent(file)?;
        plot::heatmap(
            file,
            &format!("Confidence `{}` of the FIS in {}", def.outputs[0].name, path.display()),
            (&def.inputs[0].name, &def.inputs[1].name),
            &surface.x,
            &surface.y,
            &surface.z,
        )?;
        // Slices of the surface: confidence against time at a few errors.
        let slices = file.with_extension("slices.svg");
        let nx = surface.x.len();
        let picks = [0, (n - 1) / 4, (n - 1) / 2, 3 * (n - 1) / 4, n - 1];
        let series = picks
            .iter()
            .map(|&j| plot::Series {
                name: format!("{} = {:.3}", def.inputs[1].name, surface.y[j]),
                points: (0..nx).map(|i| (surface.x[i], surface.z[j * nx + i])).collect(),
                dashed: false,
            })
            .collect();
        plot::line_chart(
            &slices,
            &plot::Chart {
                title: &format!("`{}` against `{}`", def.outputs[0].name, def.inputs[0].name),
                x_label: &def.inputs[0].name,
                y_label: &def.outputs[0].name,
                series,
                hlines: Vec::new(),
                vlines: Vec::new(),
                equal_aspect: false,
            },
        )?;
        println!("wrote {} and {}", file.display(), slices.display());
    }
    match out {
        Some(file) => {
            let file = PathBuf::from(file);
            if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
            }
            std::fs::write(&file, csv).with_context(|| format!("writing {}", file.display()))?;
            let (lo, hi) = surface
                .z
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &z| (l.min(z), h.max(z)));
            println!(
                "wrote {} ({n} x {n} points of `{}` from {}; range [{lo:.6}, {hi:.6}])",
                file.display(),
                def.outputs[0].name,
                path.display()
            );
        }
        None if svg.is_none() => print!("{csv}"),
        None => {}
    }
    Ok(())
}

/// Creates the folder a file will be written to.
pub fn create_parent(file: &Path) -> Result<()> {
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    Ok(())
}

fn run(args: &[String]) -> Result<()> {
    let Some((cmd, rest)) = args.split_first() else {
        print!("{USAGE}");
        return Ok(());
    };
    match cmd.as_str() {
        "fis-surface" => fis_surface(rest),
        "render" => render::run(rest),
        "features" => features::run(rest),
        "replay" => replay::run(rest),
        "bless" => replay::bless(rest),
        "calibrate" => replay::calibrate(rest),
        "fuzz" => fuzz::run(rest),
        "suite" => suite::run(rest),
        "fuzz-child" => fuzz::child(rest),
        "help" | "--help" | "-h" => {
            print!("{USAGE}");
            Ok(())
        }
        other => bail!("unknown command `{other}`\n\n{USAGE}"),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", pmslam::error_message(e.as_ref()));
            ExitCode::FAILURE
        }
    }
}
