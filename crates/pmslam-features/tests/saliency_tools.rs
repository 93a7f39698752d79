//! Command-line stand-ins (ignored tests) for exploring the saliency parameters: write the
//! peers' `<stem>.kp.csv` for every image of a folder, and the saliency map as a PNG.
//!
//! `SAL_IN=DIR SAL_OUT=DIR [SAL_THRESH=0.5|otsu] [SAL_MAP_LEVEL=2] [SAL_BLOB_LEVEL=1]
//! [SAL_EQ=hist|off|stretch] [SAL_MIN_AREA=16] cargo test -p pmslam-features --release
//! --test saliency_tools -- --ignored`
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a developer tool, not library code")]

use std::fmt::Write as _;
use std::path::PathBuf;

use pmslam_features::saliency::{ContrastEqualisation, Saliency, SaliencyParams, Threshold};

fn env(name: &str) -> Option<String> {
    std::env::var(name).ok().filter(|s| !s.is_empty())
}

/// Parameters from the environment (defaults otherwise).
pub fn params_from_env() -> SaliencyParams {
    let mut p = SaliencyParams::default();
    if let Some(t) = env("SAL_THRESH") {
        p.blobs.threshold = if t == "otsu" {
            Threshold::Otsu
        } else if let Some(rest) = t.strip_prefix("peak:") {
            let (f, m) = rest.split_once(':').unwrap();
            Threshold::Peak { fraction: f.parse().unwrap(), min_peak: m.parse().unwrap() }
        } else {
            Threshold::Relative(t.parse().unwrap())
        };
    }
    if let Some(v) = env("SAL_MAP_LEVEL") {
        p.map_level = v.parse().unwrap();
    }
    if let Some(v) = env("SAL_BLOB_LEVEL") {
        p.blob_level = v.parse().unwrap();
    }
    if let Some(v) = env("SAL_MIN_AREA") {
        p.blobs.min_area_px = v.parse().unwrap();
    }
    if env("SAL_NORM").is_some_and(|v| v == "range") {
        p.normalisation = pmslam_features::saliency::MapNormalisation::Range;
    }
    if let Some(v) = env("SAL_CW") {
        p.blobs.centroid = match v.as_str() {
            "sal" => pmslam_features::saliency::CentroidWeight::Saliency,
            "uni" => pmslam_features::saliency::CentroidWeight::Uniform,
            _ => pmslam_features::saliency::CentroidWeight::AboveThreshold,
        };
    }
    if let Some(v) = env("SAL_MAX") {
        p.blobs.max_blobs = Some(v.parse().unwrap());
    }
    if let Some(v) = env("SAL_STD") {
        p.blobs.min_intensity_std = v.parse().unwrap();
    }
    if let Some(v) = env("SAL_GRID") {
        p.grid_level = v.parse().unwrap();
    }
    if env("SAL_DEC").is_some() {
        p.undecimated = false;
    }
    if let Some(v) = env("SAL_WO") {
        p.weights.orientation = v.parse().unwrap();
    }
    if let Some(v) = env("SAL_EQ") {
        p.equalisation = match v.as_str() {
            "off" => ContrastEqualisation::Off,
            "stretch" => ContrastEqualisation::Stretch { low_percent: 1.0, high_percent: 99.0 },
            _ => ContrastEqualisation::Histogram,
        };
    }
    p
}

#[test]
#[ignore = "a developer tool: writes files"]
fn write_keypoints_and_maps() {
    let (Some(input), Some(out)) = (env("SAL_IN"), env("SAL_OUT")) else { return };
    let out = PathBuf::from(out);
    std::fs::create_dir_all(&out).unwrap();
    let params = params_from_env();
    eprintln!("{params:?}");
    let mut sal = Saliency::new(params).unwrap();
    let mut total = 0;
    let mut files: Vec<_> = std::fs::read_dir(&input).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    for path in files.into_iter().filter(|p| p.extension().is_some_and(|e| e == "png")) {
        let img = pmslam_features::gray::load_gray(&path).unwrap();
        let blobs = sal.detect(&img);
        let stem = path.file_stem().unwrap().to_str().unwrap().to_owned();
        let mut s = String::from("x,y,scale,angle,response\n");
        for b in &blobs {
            writeln!(
                s,
                "{},{},{},-1,{}",
                b.centroid[0],
                b.centroid[1],
                b.radius_px(),
                b.mean_saliency
            )
            .unwrap();
        }
        std::fs::write(out.join(format!("{stem}.kp.csv")), s).unwrap();
        if env("SAL_PNG").is_some() {
            let m = sal.map().unwrap();
            let max = m.values.iter().copied().fold(0.0f32, f32::max).max(1e-12);
            let png = image::GrayImage::from_fn(m.width as u32, m.height as u32, |x, y| {
                image::Luma([(255.0 * m.values[y as usize * m.width + x as usize] / max) as u8])
            });
            png.save(out.join(format!("{stem}.map.png"))).unwrap();
        }
        total += blobs.len();
        eprintln!("{stem}: {} blobs", blobs.len());
    }
    eprintln!("total {total}");
}
