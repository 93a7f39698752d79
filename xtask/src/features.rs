//! `cargo xtask features --detector surf IMAGE... --out DIR [options]`: runs a feature
//! detector on images and writes, per image, `<stem>.kp.csv` and `<stem>.desc.csv` in the
//! formats of `../shared/peers/vision/README.md`, so `repeatability.py --batch DIR` scores
//! them next to the peers.
//!
//! Options: `--threshold T` (Hessian threshold, intensities in [0, 1]), `--max-points N`
//! (keep the strongest N), `--octaves N`, `--initial-step N`, `--upright` (U-SURF),
//! `--linear-scale` (Bay's linear sub-scale interpolation instead of log-log).
// Until `main.rs` dispatches the `features` subcommand to `run`, only the tests call it.
#![cfg_attr(not(test), allow(dead_code))]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use pmslam::features::gray::load_gray;
use pmslam::features::surf::{Descriptor, Keypoint, ScaleInterpolation, Surf, SurfParams};

const USAGE: &str = "usage: cargo xtask features --detector surf|saliency IMAGE... --out DIR \
[--threshold T] [--max-points N] [--octaves N] [--initial-step N] [--upright] [--linear-scale]";

/// Parsed command line.
#[derive(Debug)]
struct Args {
    images: Vec<PathBuf>,
    out: PathBuf,
    params: SurfParams,
    /// `surf` or `saliency` (blobs: centroid, equivalent radius, mean saliency; no descriptors).
    detector: String,
}

fn value<'a>(it: &mut impl Iterator<Item = &'a String>, flag: &str) -> anyhow::Result<&'a str> {
    it.next().map(String::as_str).with_context(|| format!("{flag} needs a value\n{USAGE}"))
}

fn parse(args: &[String]) -> anyhow::Result<Args> {
    let mut images = Vec::new();
    let mut out = None;
    let mut detector = None;
    let mut params = SurfParams::default();
    let mut it = args.iter();
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--detector" => detector = Some(value(&mut it, arg)?.to_owned()),
            "--out" => out = Some(PathBuf::from(value(&mut it, arg)?)),
            "--threshold" => {
                let v = value(&mut it, arg)?;
                params.hessian.threshold =
                    v.parse().with_context(|| format!("--threshold: not a number: {v}"))?;
            }
            "--max-points" => {
                let v = value(&mut it, arg)?;
                params.hessian.max_points =
                    Some(v.parse().with_context(|| format!("--max-points: not a count: {v}"))?);
            }
            "--octaves" => {
                let v = value(&mut it, arg)?;
                params.hessian.octaves =
                    v.parse().with_context(|| format!("--octaves: not a count: {v}"))?;
            }
            "--initial-step" => {
                let v = value(&mut it, arg)?;
                params.hessian.initial_step =
                    v.parse().with_context(|| format!("--initial-step: not a count: {v}"))?;
            }
            "--upright" => params.descriptor.upright = true,
            "--linear-scale" => params.hessian.scale_interpolation = ScaleInterpolation::Linear,
            "-h" | "--help" => bail!("{USAGE}"),
            flag if flag.starts_with("--") => bail!("unknown option {flag}\n{USAGE}"),
            image => images.push(PathBuf::from(image)),
        }
    }
    match detector.as_deref() {
        Some("surf" | "saliency") => {}
        Some(other) => bail!("unknown detector {other} (available: surf, saliency)\n{USAGE}"),
        None => bail!("--detector is required\n{USAGE}"),
    }
    let out = out.with_context(|| format!("--out is required\n{USAGE}"))?;
    if images.is_empty() {
        bail!("no images given\n{USAGE}");
    }
    let detector = detector.unwrap_or_default();
    Ok(Args { images, out, params, detector })
}

/// Runs the subcommand; `args` are the words after `features`.
pub fn run(args: &[String]) -> anyhow::Result<()> {
    let args = parse(args)?;
    if args.detector == "saliency" {
        return run_saliency(&args);
    }
    let mut surf = Surf::new(args.params.clone())?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    for path in &args.images {
        let image = load_gray(path)?;
        let found = surf.detect_and_describe(&image);
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .with_context(|| format!("{}: no file name", path.display()))?;
        let provenance =
            format!("# pmslam-features surf {:?} on {}\n", args.params, path.display());
        write_file(
            &args.out.join(format!("{stem}.kp.csv")),
            &keypoints_csv(&provenance, &found.keypoints),
        )?;
        write_file(
            &args.out.join(format!("{stem}.desc.csv")),
            &descriptors_csv(&provenance, &found.descriptors),
        )?;
        eprintln!("{}: {} points", path.display(), found.keypoints.len());
    }
    Ok(())
}

/// `--detector saliency`: default [`SaliencyParams`]; per image `<stem>.kp.csv` with the blob
/// centroid as `x,y`, the equivalent radius `sqrt(area / pi)` as `scale`, `angle` -1 and the
/// mean saliency as `response` (the SURF options do not apply).
fn run_saliency(args: &Args) -> anyhow::Result<()> {
    use pmslam::features::saliency::{Saliency, SaliencyParams};
    let params = SaliencyParams::default();
    let mut saliency = Saliency::new(params.clone())?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    for path in &args.images {
        let blobs = saliency.detect(&load_gray(path)?);
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .with_context(|| format!("{}: no file name", path.display()))?;
        let mut s = format!("# pmslam-features saliency {params:?} on {}\n", path.display());
        s.push_str("x,y,scale,angle,response\n");
        for b in &blobs {
            let _ = writeln!(
                s,
                "{},{},{},-1,{:e}",
                b.centroid[0],
                b.centroid[1],
                b.radius_px(),
                b.mean_saliency
            );
        }
        write_file(&args.out.join(format!("{stem}.kp.csv")), &s)?;
        eprintln!("{}: {} blobs", path.display(), blobs.len());
    }
    Ok(())
}

fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// `x,y,scale,angle,response`; scale = 1.2 L / 9, angle in degrees [0, 360) or -1.
fn keypoints_csv(provenance: &str, keypoints: &[Keypoint]) -> String {
    let mut s = String::with_capacity(64 * (keypoints.len() + 2));
    s.push_str(provenance);
    s.push_str("x,y,scale,angle,response\n");
    for kp in keypoints {
        let angle = kp.angle.map_or(-1.0, |a| f64::from(a).to_degrees().rem_euclid(360.0));
        let _ = writeln!(s, "{},{},{},{:.4},{:e}", kp.x, kp.y, kp.scale, angle, kp.response);
    }
    s
}

/// `d0,...,d63`, one row per keypoint.
fn descriptors_csv(provenance: &str, descriptors: &[Descriptor]) -> String {
    let mut s = String::with_capacity(64 * 10 * (descriptors.len() + 2));
    s.push_str(provenance);
    let header: Vec<String> = (0..64).map(|k| format!("d{k}")).collect();
    s.push_str(&header.join(","));
    s.push('\n');
    for d in descriptors {
        let row: Vec<String> = d.values.iter().map(|v| format!("{v}")).collect();
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(s: &str) -> Vec<String> {
        s.split_whitespace().map(str::to_owned).collect()
    }

    #[test]
    fn writes_keypoints_and_descriptors_in_the_peer_formats() {
        let dir = std::env::temp_dir().join(format!("xtask-features-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let img = image::GrayImage::from_fn(96, 96, |x, y| {
            image::Luma(
                [(128.0 + 80.0 * ((x as f32) * 0.3).sin() * ((y as f32) * 0.2).cos()) as u8],
            )
        });
        let png = dir.join("frame.png");
        img.save(&png).unwrap();
        let out = dir.join("out");
        run(&words(&format!("--detector surf {} --out {}", png.display(), out.display()))).unwrap();
        let kp = std::fs::read_to_string(out.join("frame.kp.csv")).unwrap();
        let desc = std::fs::read_to_string(out.join("frame.desc.csv")).unwrap();
        let kp_rows: Vec<&str> = kp.lines().filter(|l| !l.starts_with('#')).collect();
        let desc_rows: Vec<&str> = desc.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(kp_rows[0], "x,y,scale,angle,response");
        assert!(desc_rows[0].starts_with("d0,d1,") && desc_rows[0].ends_with(",d63"));
        assert!(kp_rows.len() > 1, "no keypoints");
        assert_eq!(kp_rows.len(), desc_rows.len());
        let fields: Vec<f64> = kp_rows[1].split(',').map(|f| f.parse().unwrap()).collect();
        assert_eq!(fields.len(), 5);
        assert!(fields[2] > 0.0 && (0.0..360.0).contains(&fields[3]));
        let norm: f64 =
            desc_rows[1].split(',').map(|f| f.parse::<f64>().unwrap().powi(2)).sum::<f64>();
        assert!((norm - 1.0).abs() < 1e-4, "descriptor norm^2 {norm}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_command_lines_are_refused_with_a_message() {
        let err = |s: &str| parse(&words(s)).unwrap_err().to_string();
        assert!(err("--detector sift a.png --out d").starts_with("unknown detector sift"));
        assert!(err("--detector surf --out d").starts_with("no images given"));
        assert!(err("--detector surf a.png").starts_with("--out is required"));
        assert!(err("--detector surf a.png --out d --threshold x").contains("not a number"));
        assert!(err("--detector surf a.png --out d --bogus").starts_with("unknown option --bogus"));
    }

    /// Runs the subcommand with the words of `PMSLAM_XTASK_FEATURES` (a stand-in for
    /// `cargo xtask features ...` until main.rs dispatches to `run`):
    /// `PMSLAM_XTASK_FEATURES="--detector surf ... --out DIR" cargo test -p xtask --release
    /// features::tests::run_from_env -- --ignored`.
    #[test]
    #[ignore = "a command-line stand-in, not a test"]
    fn run_from_env() {
        let words = words(&std::env::var("PMSLAM_XTASK_FEATURES").unwrap_or_default());
        run(&words).unwrap();
    }
}
