//! `cargo xtask features --detector surf IMAGE... --out DIR [options]`: runs a feature
//! detector on images and writes, per image, `<stem>.kp.csv` and `<stem>.desc.csv` in the
//! formats of `../shared/peers/vision/README.md`, so `repeatability.py --batch DIR` scores
//! them next to the peers.
//!
//! Options: `--threshold T` (Hessian threshold, intensities in [0, 1]), `--max-points N`
//! (keep the strongest N), `--octaves N`, `--initial-step N`, `--upright` (U-SURF),
//! `--linear-scale` (Bay's linear sub-scale interpolation instead of log-log).

use std::path::PathBuf;
use std::str::FromStr;

use anyhow::{Context, bail};
use pmslam::config::{FeatureKind, FeaturesConfig};
use pmslam::export::write_features;
use pmslam::features::saliency::SaliencyParams;
use pmslam::features::surf::{ScaleInterpolation, SurfParams};

const USAGE: &str = "usage: cargo xtask features --detector surf|saliency IMAGE... --out DIR \
[--threshold T] [--max-points N] [--octaves N] [--initial-step N] [--upright] [--linear-scale]";

/// Parsed command line.
#[derive(Debug)]
struct Args {
    images: Vec<PathBuf>,
    out: PathBuf,
    params: SurfParams,
    /// `--detector surf` or `saliency` (blobs: centroid, equivalent radius, mean saliency; no
    /// descriptors).
    detector: FeatureKind,
}

fn value<'a>(it: &mut impl Iterator<Item = &'a String>, flag: &str) -> anyhow::Result<&'a str> {
    it.next().map(String::as_str).with_context(|| format!("{flag} needs a value\n{USAGE}"))
}

/// The value after `flag` read as a `T`; `what` names the kind of value (`number`, `count`) in
/// the error.
fn parsed<'a, T: FromStr>(
    it: &mut impl Iterator<Item = &'a String>,
    flag: &str,
    what: &str,
) -> anyhow::Result<T>
where
    T::Err: std::error::Error + Send + Sync + 'static,
{
    let v = value(it, flag)?;
    v.parse().with_context(|| format!("{flag}: not a {what}: {v}"))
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
            "--threshold" => params.hessian.threshold = parsed(&mut it, arg, "number")?,
            "--max-points" => params.hessian.max_points = Some(parsed(&mut it, arg, "count")?),
            "--octaves" => params.hessian.octaves = parsed(&mut it, arg, "count")?,
            "--initial-step" => params.hessian.initial_step = parsed(&mut it, arg, "count")?,
            "--upright" => params.descriptor.upright = true,
            "--linear-scale" => params.hessian.scale_interpolation = ScaleInterpolation::Linear,
            "-h" | "--help" => bail!("{USAGE}"),
            flag if flag.starts_with("--") => bail!("unknown option {flag}\n{USAGE}"),
            image => images.push(PathBuf::from(image)),
        }
    }
    let detector: FeatureKind = match detector.as_deref() {
        Some(name) => name.parse().map_err(|e| anyhow::anyhow!("--detector: {e}\n{USAGE}"))?,
        None => bail!("--detector is required\n{USAGE}"),
    };
    let out = out.with_context(|| format!("--out is required\n{USAGE}"))?;
    if images.is_empty() {
        bail!("no images given\n{USAGE}");
    }
    Ok(Args { images, out, params, detector })
}

/// Runs the subcommand; `args` are the words after `features`. The work is
/// [`pmslam::export::write_features`], as `pmslam features`; here the SURF options are flags
/// and saliency runs the photograph preset (`SaliencyParams::default()`), the tuning the peers'
/// images are scored with.
pub fn run(args: &[String]) -> anyhow::Result<()> {
    let args = parse(args)?;
    let features = FeaturesConfig {
        surf: args.params,
        saliency: SaliencyParams::default(),
        ..FeaturesConfig::default()
    };
    write_features(args.detector, &features, &args.images, &args.out, |w| {
        eprintln!("{}: {} features", w.image.display(), w.features);
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::words;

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
        assert!(
            err("--detector sift a.png --out d")
                .starts_with("--detector: unknown feature configuration `sift`")
        );
        assert!(err("--detector surf --out d").starts_with("no images given"));
        assert!(err("--detector surf a.png").starts_with("--out is required"));
        assert!(err("--detector surf a.png --out d --threshold x").contains("not a number"));
        assert!(err("--detector surf a.png --out d --bogus").starts_with("unknown option --bogus"));
    }
}
