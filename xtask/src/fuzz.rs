//! `cargo xtask fuzz [TARGET...] [--cases N] [--seed S]`: mutation fuzzing of the inputs pmslam
//! reads from files, on the stable toolchain.
//!
//! Targets: `config` (a run configuration, `Config::from_toml_str`), `fis` (a fuzzy engine's
//! TOML, `Engine::from_toml_str`), `fll`, `matlab` and `fcl` (a fuzzy engine in fuzzylite's
//! FLL, MATLAB's FIS or IEC 61131-7 FCL, read and built into an `Engine`, which analyses its
//! coverage), `manifest` (`dataset.toml`), `tum` (a TUM trajectory),
//! `recipe` (a scene recipe) and `frame` (an image file, `decode_frame`). Each starts from
//! real files (the configurations, the fixture's recipe, a rendered dataset's manifest,
//! trajectory and frames) and mutates them: bytes flipped, set, inserted, deleted, repeated or
//! spliced from another seed; lines repeated or dropped; numbers replaced by extreme values
//! (0, -1, 1e308, nan, inf, i64::MAX, 1e-300); strings by very long ones. A case passes when
//! the parser returns (`Ok` or `Err`) without panicking.
//!
//! Each target runs in a child process (`xtask fuzz-child`), so an abort (an allocation
//! failure, a stack overflow) is caught too; the parent reads the child's progress, and a case
//! that takes more than [`HANG_SECONDS`] is a hang. A failing input is saved under
//! `fixtures/fuzz/<target>/`, and `cargo test -p xtask` replays every saved input and runs a
//! bounded number of fresh cases per target (see the tests below).

use std::io::{BufRead as _, BufReader, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use rand::Rng;
use rand_pcg::Pcg64;

/// A case running longer than this is a hang, seconds.
pub const HANG_SECONDS: u64 = 10;

/// The fuzz targets.
pub const TARGETS: [&str; 9] =
    ["config", "fis", "fll", "matlab", "fcl", "manifest", "tum", "recipe", "frame"];

/// Runs one input through a target; `Ok(())` whatever the parser answered.
pub fn run_case(target: &str, bytes: &[u8]) -> Result<()> {
    let text = || String::from_utf8_lossy(bytes).into_owned();
    match target {
        "config" => drop(pmslam::config::Config::from_toml_str(&text(), "fuzz.toml")),
        "fis" => drop(pmslam::fuzzy::Engine::from_toml_str(&text())),
        "fll" | "matlab" | "fcl" => {
            if let Ok(def) = pmslam::fuzzy::EngineDef::parse(&text(), engine_format(target)) {
                drop(pmslam::fuzzy::Engine::new(def));
            }
        }
        "manifest" => drop(pmslam::dataset::toml_file::from_str::<pmslam::dataset::Manifest>(
            &text(),
            "dataset.toml",
        )),
        "tum" => drop(pmslam::dataset::tum::parse(&text(), Path::new("fuzz.tum"))),
        "recipe" => drop(pmslam::sim::Recipe::from_toml_str(&text(), "recipe.toml")),
        "frame" => drop(pmslam::dataset::decode_frame(bytes)),
        other => bail!("unknown fuzz target `{other}` (known: {})", TARGETS.join(", ")),
    }
    Ok(())
}

/// The seed inputs of a target: real files of the repository and of a small rendered dataset.
pub fn seeds(target: &str) -> Result<Vec<Vec<u8>>> {
    let root = crate::repo_root();
    let read = |p: &str| std::fs::read(root.join(p)).with_context(|| format!("reading {p}"));
    Ok(match target {
        "config" => vec![
            read("configs/default.toml")?,
            read("configs/photographs.toml")?,
            read("fixtures/circle/config.toml")?,
        ],
        "fis" => vec![
            read("crates/fuzzy-mamdani/examples/paper.toml")?,
            read("crates/fuzzy-mamdani/tests/data/everything.toml")?,
        ],
        "fll" | "matlab" | "fcl" => {
            // The repository's own engines written in the format (the ones it can hold).
            let format = engine_format(target);
            let mut out = Vec::new();
            for p in [
                "crates/fuzzy-mamdani/examples/paper.toml",
                "crates/fuzzy-mamdani/tests/data/everything.toml",
            ] {
                let text = String::from_utf8(read(p)?)?;
                let def = pmslam::fuzzy::EngineDef::from_toml_str(&text)
                    .map_err(|e| anyhow::anyhow!("{p}: {e}"))?;
                if let Ok(written) = def.to_format(format) {
                    out.push(written.into_bytes());
                }
            }
            if out.is_empty() {
                bail!("no seed engine can be written as {target}");
            }
            out
        }
        "recipe" => vec![
            read("fixtures/circle/recipe.toml")?,
            pmslam::sim::recipe::EXAMPLE_TINY.as_bytes().to_vec(),
        ],
        "manifest" | "tum" | "frame" => {
            let dir = tiny_dataset()?;
            match target {
                "manifest" => vec![std::fs::read(dir.join("dataset.toml"))?],
                "tum" => vec![
                    std::fs::read(dir.join("odometry.tum"))?,
                    std::fs::read(dir.join("groundtruth.tum"))?,
                ],
                _ => {
                    let png = std::fs::read(dir.join("frames/000000.png"))?;
                    let image = pmslam::dataset::decode_frame(&png).map_err(anyhow::Error::msg)?;
                    let mut pgm = Vec::new();
                    image.write_to(&mut std::io::Cursor::new(&mut pgm), image::ImageFormat::Pnm)?;
                    let mut jpg = Vec::new();
                    image
                        .write_to(&mut std::io::Cursor::new(&mut jpg), image::ImageFormat::Jpeg)?;
                    vec![png, pgm, jpg]
                }
            }
        }
        other => bail!("unknown fuzz target `{other}` (known: {})", TARGETS.join(", ")),
    })
}

/// The engine format a fuzzy target reads.
fn engine_format(target: &str) -> pmslam::fuzzy::Format {
    match target {
        "fll" => pmslam::fuzzy::Format::Fll,
        "fcl" => pmslam::fuzzy::Format::Fcl,
        _ => pmslam::fuzzy::Format::Fis,
    }
}

/// The tiny example dataset, rendered once into the target directory.
fn tiny_dataset() -> Result<PathBuf> {
    let cache = std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(|| crate::repo_root().join("target"), PathBuf::from);
    let dir = cache.join("fuzz-seeds").join("tiny");
    let recipe = dir.join("recipe.toml");
    std::fs::create_dir_all(&dir)?;
    std::fs::write(&recipe, pmslam::sim::recipe::EXAMPLE_TINY)?;
    Ok(pmslam::sim::dataset::ensure_rendered(&recipe, &cache.join("fuzz-seeds"))?)
}

/// Extreme values a number is replaced by.
const NUMBERS: [&str; 9] =
    ["0", "-1", "1e308", "-1e308", "nan", "inf", "9223372036854775807", "1e-300", "4294967296"];

/// The `case`-th input of a target: a mutation (1 to 4 steps) of one of its seeds. The same
/// `(seed, case)` gives the same bytes.
pub fn mutate(seeds: &[Vec<u8>], seed: u64, case: u64) -> Vec<u8> {
    let mut rng = Pcg64::new(u128::from(seed), u128::from(case) << 1 | 1);
    let mut bytes = seeds[rng.random_range(0..seeds.len())].clone();
    for _ in 0..rng.random_range(1..=4) {
        let n = bytes.len();
        let at = if n == 0 { 0 } else { rng.random_range(0..n) };
        match rng.random_range(0..9) {
            0 if n > 0 => bytes[at] ^= 1 << rng.random_range(0..8),
            1 if n > 0 => bytes[at] = rng.random(),
            2 => {
                let len = rng.random_range(1..=16);
                let insert: Vec<u8> = (0..len).map(|_| rng.random()).collect();
                bytes.splice(at..at, insert);
            }
            3 if n > 0 => {
                let end = (at + rng.random_range(1..=64)).min(n);
                bytes.drain(at..end);
            }
            4 if n > 0 => {
                let end = (at + rng.random_range(1..=256)).min(n);
                let chunk = bytes[at..end].to_vec();
                let times = rng.random_range(1..=8);
                for _ in 0..times {
                    bytes.splice(at..at, chunk.iter().copied());
                }
            }
            5 => {
                let other = &seeds[rng.random_range(0..seeds.len())];
                if !other.is_empty() {
                    let from = rng.random_range(0..other.len());
                    let end = (from + rng.random_range(1..=512)).min(other.len());
                    bytes.splice(at..at, other[from..end].iter().copied());
                }
            }
            6 => replace_number(&mut bytes, &mut rng),
            7 => {
                // A line repeated or dropped.
                let starts: Vec<usize> = std::iter::once(0)
                    .chain(
                        bytes.iter().enumerate().filter(|(_, b)| **b == b'\n').map(|(i, _)| i + 1),
                    )
                    .filter(|&i| i < n)
                    .collect();
                if !starts.is_empty() {
                    let s = starts[rng.random_range(0..starts.len())];
                    let e = bytes[s..].iter().position(|b| *b == b'\n').map_or(n, |p| s + p + 1);
                    if rng.random() {
                        let line = bytes[s..e].to_vec();
                        bytes.splice(s..s, line);
                    } else {
                        bytes.drain(s..e);
                    }
                }
            }
            _ => {
                // A long string or key.
                let long = vec![b'x'; rng.random_range(1..=4) * 4096];
                bytes.splice(at..at, long);
            }
        }
    }
    bytes
}

/// Replaces one number of the text (a run of digits, `.`, `-`, `e`) by an extreme value.
fn replace_number(bytes: &mut Vec<u8>, rng: &mut Pcg64) {
    let numbers: Vec<(usize, usize)> = {
        let mut out = Vec::new();
        let mut i = 0;
        while i < bytes.len() {
            if bytes[i].is_ascii_digit() {
                let s = i;
                while i < bytes.len()
                    && (bytes[i].is_ascii_digit() || matches!(bytes[i], b'.' | b'e' | b'-' | b'+'))
                {
                    i += 1;
                }
                out.push((s, i));
            } else {
                i += 1;
            }
        }
        out
    };
    if !numbers.is_empty() {
        let (s, e) = numbers[rng.random_range(0..numbers.len())];
        let value = NUMBERS[rng.random_range(0..NUMBERS.len())];
        bytes.splice(s..e, value.bytes());
    }
}

/// What one target's run found.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Findings {
    /// Cases run.
    pub cases: u64,
    /// Cases that panicked.
    pub panics: u64,
    /// Cases that ended the child process (abort, stack overflow, a signal).
    pub aborts: u64,
    /// Cases that ran longer than [`HANG_SECONDS`].
    pub hangs: u64,
    /// The slowest case, seconds.
    pub slowest_s: f64,
}

/// Saves a failing input under `fixtures/fuzz/<target>/`, named by its hash.
fn save(target: &str, kind: &str, bytes: &[u8]) -> Result<PathBuf> {
    let dir = crate::repo_root().join("fixtures/fuzz").join(target);
    std::fs::create_dir_all(&dir)?;
    let path = dir.join(format!("{kind}-{:016x}.bin", pmslam::sim::dataset::fnv1a64(bytes)));
    std::fs::write(&path, bytes)?;
    Ok(path)
}

/// `xtask fuzz-child TARGET SEED FIRST COUNT`: runs the cases `FIRST..FIRST+COUNT` in this
/// process, printing `start K` before case K and `panic K` after one that panicked.
pub fn child(args: &[String]) -> Result<()> {
    let [target, seed, first, count] = args else {
        bail!("usage: xtask fuzz-child TARGET SEED FIRST COUNT")
    };
    let (seed, first, count): (u64, u64, u64) = (seed.parse()?, first.parse()?, count.parse()?);
    let seeds = seeds(target)?;
    // The default hook would print every panic's message: the parent reports them instead.
    std::panic::set_hook(Box::new(|_| {}));
    let mut out = std::io::stdout().lock();
    for case in first..first + count {
        writeln!(out, "start {case}")?;
        out.flush()?;
        let bytes = mutate(&seeds, seed, case);
        if std::panic::catch_unwind(|| run_case(target, &bytes)).is_err() {
            writeln!(out, "panic {case}")?;
        }
    }
    writeln!(out, "done")?;
    Ok(())
}

/// Runs `cases` cases of `target` in child processes; returns what was found.
pub fn fuzz_target(target: &str, cases: u64, seed: u64) -> Result<Findings> {
    let seeds = seeds(target)?;
    let exe = std::env::current_exe()?;
    let mut found = Findings::default();
    let mut next = 0;
    while next < cases {
        let mut child = Command::new(&exe)
            .args([
                "fuzz-child",
                target,
                &seed.to_string(),
                &next.to_string(),
                &(cases - next).to_string(),
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()?;
        let stdout = child.stdout.take().context("no stdout from the fuzz child")?;
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut current: Option<(u64, Instant)> = None;
        let mut finished = false;
        loop {
            match rx.recv_timeout(Duration::from_secs(HANG_SECONDS)) {
                Ok(Ok(line)) => {
                    if let Some((case, started)) = current.take() {
                        found.slowest_s = found.slowest_s.max(started.elapsed().as_secs_f64());
                        found.cases = found.cases.max(case + 1);
                    }
                    if let Some(k) = line.strip_prefix("start ") {
                        current = Some((k.parse()?, Instant::now()));
                    } else if let Some(k) = line.strip_prefix("panic ") {
                        let case: u64 = k.parse()?;
                        found.panics += 1;
                        let path = save(target, "panic", &mutate(&seeds, seed, case))?;
                        eprintln!("{target}: case {case} panicked, saved as {}", path.display());
                    } else if line == "done" {
                        finished = true;
                    }
                }
                Ok(Err(_)) | Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if let Some((case, _)) = current.take() {
                        found.hangs += 1;
                        let path = save(target, "hang", &mutate(&seeds, seed, case))?;
                        eprintln!(
                            "{target}: case {case} ran over {HANG_SECONDS} s, saved as {}",
                            path.display()
                        );
                        let _ = child.kill();
                        next = case + 1;
                    }
                    break;
                }
            }
        }
        let status = child.wait()?;
        if finished {
            found.cases = cases;
            break;
        }
        if let Some((case, _)) = current {
            // The child died inside a case: an abort.
            found.aborts += 1;
            let path = save(target, "abort", &mutate(&seeds, seed, case))?;
            eprintln!(
                "{target}: case {case} ended the process ({status}), saved as {}",
                path.display()
            );
            next = case + 1;
        } else if next <= found.cases {
            next = found.cases.max(next + 1);
        }
    }
    Ok(found)
}

/// `cargo xtask fuzz [TARGET...] [--cases N] [--seed S]`.
pub fn run(args: &[String]) -> Result<()> {
    let (mut targets, mut cases, mut seed) = (Vec::new(), 100_000u64, 1u64);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--cases" => {
                cases = it
                    .next()
                    .context("--cases needs a number")?
                    .parse()
                    .context("--cases: not a number")?
            }
            "--seed" => {
                seed = it
                    .next()
                    .context("--seed needs a number")?
                    .parse()
                    .context("--seed: not a number")?
            }
            s if s.starts_with("--") => bail!("fuzz: unknown option `{s}`"),
            s if TARGETS.contains(&s) => targets.push(s.to_string()),
            s => bail!("unknown fuzz target `{s}` (known: {})", TARGETS.join(", ")),
        }
    }
    if targets.is_empty() {
        targets = TARGETS.iter().map(|s| (*s).to_string()).collect();
    }
    println!(
        "{:<10} {:>9} {:>7} {:>7} {:>6} {:>12}",
        "target", "cases", "panics", "aborts", "hangs", "slowest"
    );
    let mut bad = false;
    for target in &targets {
        let started = Instant::now();
        let f = fuzz_target(target, cases, seed)?;
        bad |= f.panics + f.aborts + f.hangs > 0;
        println!(
            "{target:<10} {:>9} {:>7} {:>7} {:>6} {:>10.3} s   ({:.0} s)",
            f.cases,
            f.panics,
            f.aborts,
            f.hangs,
            f.slowest_s,
            started.elapsed().as_secs_f64()
        );
    }
    if bad {
        bail!("fuzzing found failures (saved under fixtures/fuzz/)");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cases per target in `cargo test` (the CI bound); `PMSLAM_FUZZ_CASES` sets another.
    fn ci_cases() -> u64 {
        std::env::var("PMSLAM_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000)
    }

    #[test]
    fn mutations_are_deterministic_and_change_the_seed() {
        let seeds = vec![b"a = 1\nb = [2.5, 3]\n".to_vec()];
        assert_eq!(mutate(&seeds, 7, 42), mutate(&seeds, 7, 42));
        let changed = (0..100).filter(|&c| mutate(&seeds, 7, c) != seeds[0]).count();
        assert!(changed > 90, "{changed} of 100 mutations changed the input");
    }

    #[test]
    fn saved_failures_still_pass() {
        // Every input ever saved by `cargo xtask fuzz` is a regression case.
        let root = crate::repo_root().join("fixtures/fuzz");
        for target in TARGETS {
            let Ok(entries) = std::fs::read_dir(root.join(target)) else { continue };
            for entry in entries {
                let path = entry.unwrap().path();
                let bytes = std::fs::read(&path).unwrap();
                run_case(target, &bytes).unwrap();
            }
        }
    }

    #[test]
    fn a_bounded_run_of_every_target_never_panics() {
        // In-process (a panic fails the test with the case number); `cargo xtask fuzz` runs
        // the long campaign in child processes, catching aborts and hangs too.
        for target in TARGETS {
            let seeds = seeds(target).unwrap();
            for case in 0..ci_cases() {
                let bytes = mutate(&seeds, 2026, case);
                let ok = std::panic::catch_unwind(|| run_case(target, &bytes)).is_ok();
                assert!(ok, "{target}: case {case} panicked (seed 2026)");
            }
        }
    }
}
