//! `cargo xtask render RECIPE [options]`: renders a scene recipe (a `recipe.toml`, or a folder
//! holding one, e.g. `fixtures/circle`) into the dataset cache with a progress bar, and prints
//! the dataset folder. Nothing is rendered when the cache already holds the recipe.
//!
//! Options: `--cache DIR` (cache root; default `$CARGO_TARGET_DIR`, else `<repo>/target`),
//! `--force` (render again), `--contact-sheet PNG` (also tile some frames, shrunk, into a PNG),
//! `--frames I,J,...` (the sheet's frames; default six spread over the path), `--columns N`,
//! `--shrink N` (integer downscale factor of the sheet, default 2), `--verify` (decode every
//! frame through the loader and report the time).
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use pmslam::dataset::{Dataset, save_png};
use pmslam::sim::dataset::{contact_sheet, ensure_rendered_with_progress};

const USAGE: &str = "usage: cargo xtask render RECIPE_OR_DIR [--cache DIR] [--force] \
[--contact-sheet PNG] [--frames I,J,...] [--columns N] [--shrink N] [--verify]";

/// Frames of the default contact sheet, as fractions of the path.
const SHEET_FRACTIONS: [f64; 6] = [0.0, 1.0 / 6.0, 2.0 / 6.0, 3.0 / 6.0, 4.0 / 6.0, 5.0 / 6.0];

/// Parsed command line.
#[derive(Debug, PartialEq)]
struct Args {
    recipe: PathBuf,
    cache: Option<PathBuf>,
    force: bool,
    sheet: Option<PathBuf>,
    frames: Option<Vec<usize>>,
    columns: usize,
    shrink: u32,
    verify: bool,
}

fn value<'a>(it: &mut impl Iterator<Item = &'a String>, flag: &str) -> anyhow::Result<&'a str> {
    it.next().map(String::as_str).with_context(|| format!("{flag} needs a value\n{USAGE}"))
}

fn parse(args: &[String]) -> anyhow::Result<Args> {
    let mut recipe = None;
    let mut parsed = Args {
        recipe: PathBuf::new(),
        cache: None,
        force: false,
        sheet: None,
        frames: None,
        columns: 3,
        shrink: 2,
        verify: false,
    };
    let mut it = args.iter();
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--cache" => parsed.cache = Some(value(&mut it, arg)?.into()),
            "--force" => parsed.force = true,
            "--verify" => parsed.verify = true,
            "--contact-sheet" => parsed.sheet = Some(value(&mut it, arg)?.into()),
            "--frames" => {
                let list = value(&mut it, arg)?;
                let frames = list
                    .split(',')
                    .map(|s| {
                        s.trim()
                            .parse::<usize>()
                            .with_context(|| format!("--frames: not a frame index: {s:?}"))
                    })
                    .collect::<anyhow::Result<Vec<_>>>()?;
                parsed.frames = Some(frames);
            }
            "--columns" => {
                parsed.columns = value(&mut it, arg)?.parse().context("--columns: not a number")?;
            }
            "--shrink" => {
                parsed.shrink = value(&mut it, arg)?.parse().context("--shrink: not a number")?
            }
            "-h" | "--help" => bail!("{USAGE}"),
            flag if flag.starts_with("--") => bail!("unknown option {flag}\n{USAGE}"),
            path => {
                if recipe.replace(PathBuf::from(path)).is_some() {
                    bail!("one recipe at a time\n{USAGE}");
                }
            }
        }
    }
    parsed.recipe = recipe.with_context(|| format!("no recipe given\n{USAGE}"))?;
    if parsed.columns == 0 || parsed.shrink == 0 {
        bail!("--columns and --shrink must be at least 1");
    }
    Ok(parsed)
}

/// Renders (or finds) the dataset and optionally writes a contact sheet.
pub fn run(args: &[String]) -> anyhow::Result<()> {
    let args = parse(args)?;
    let root = crate::repo_root();
    let recipe = crate::resolve(&args.recipe.to_string_lossy());
    let cache = args
        .cache
        .clone()
        .or_else(|| std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from))
        .unwrap_or_else(|| root.join("target"));

    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames, {elapsed} (eta {eta})")
            .map(|s| s.progress_chars("=> "))
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message(format!("rendering {}", recipe.display()));
    let start = Instant::now();
    let dir = ensure_rendered_with_progress(&recipe, &cache, args.force, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })
    .with_context(|| format!("rendering {}", recipe.display()))?;
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();

    // Read it back through the facade's loader: the dataset must open cleanly.
    let dataset = Dataset::open(&dir).with_context(|| format!("opening {}", dir.display()))?;
    println!("{} ({} frames, {:.2} s)", dir.display(), dataset.len(), elapsed);

    if args.verify {
        let start = Instant::now();
        for frame in dataset.frames() {
            frame?;
        }
        let s = start.elapsed().as_secs_f64();
        println!(
            "decoded {} frames in {:.2} s ({:.1} ms a frame)",
            dataset.len(),
            s,
            1e3 * s / dataset.len().max(1) as f64
        );
    }

    if let Some(sheet_path) = &args.sheet {
        let frames = args.frames.clone().unwrap_or_else(|| {
            SHEET_FRACTIONS.iter().map(|f| (f * dataset.len() as f64) as usize).collect()
        });
        let images = frames
            .iter()
            .map(|&i| dataset.frame(i).map(|f| f.image))
            .collect::<Result<Vec<_>, _>>()
            .context("loading the contact sheet's frames")?;
        let sheet = contact_sheet(&images, args.columns, args.shrink, 4);
        save_png(&sheet, sheet_path)?;
        println!("contact sheet of frames {frames:?}: {}", sheet_path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::words as args;

    #[test]
    fn parses_a_full_command_line() {
        let a = parse(&args("fixtures/circle --force --cache /tmp/c --contact-sheet s.png --frames 0,5,9 --shrink 4")).unwrap();
        assert_eq!(a.recipe, PathBuf::from("fixtures/circle"));
        assert!(a.force);
        assert_eq!(a.cache, Some(PathBuf::from("/tmp/c")));
        assert_eq!(a.sheet, Some(PathBuf::from("s.png")));
        assert_eq!(a.frames, Some(vec![0, 5, 9]));
        assert_eq!((a.columns, a.shrink), (3, 4));
    }

    #[test]
    fn renders_a_tiny_recipe_and_writes_a_contact_sheet() {
        let dir = std::env::temp_dir().join(format!("xtask-render-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let recipe = dir.join("recipe.toml");
        std::fs::write(&recipe, pmslam::sim::recipe::EXAMPLE_TINY).unwrap();
        let sheet = dir.join("sheet.png");
        let line = format!(
            "{} --cache {} --contact-sheet {} --frames 0,2 --columns 2 --shrink 2",
            dir.display(),
            dir.join("cache").display(),
            sheet.display()
        );
        run(&args(&line)).unwrap();
        // Two 64x64 frames shrunk to 32x32, side by side, with 4-pixel gaps.
        let img = image::open(&sheet).unwrap();
        assert_eq!((img.width(), img.height()), (4 + 2 * (32 + 4), 4 + 32 + 4));
        // A frame index past the end is an error, not a panic.
        let bad = format!(
            "{} --cache {} --contact-sheet {} --frames 7",
            dir.display(),
            dir.join("cache").display(),
            sheet.display()
        );
        assert!(run(&args(&bad)).unwrap_err().to_string().contains("contact sheet"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn rejects_bad_command_lines() {
        for (line, needle) in [
            ("", "no recipe given"),
            ("a b", "one recipe at a time"),
            ("a --bogus", "unknown option --bogus"),
            ("a --frames 1,x", "not a frame index"),
            ("a --cache", "--cache needs a value"),
            ("a --shrink 0", "at least 1"),
        ] {
            let e = parse(&args(line)).unwrap_err().to_string();
            assert!(e.contains(needle), "{line:?}: {e}");
        }
    }
}
