//! Command-line stand-ins (ignored tests) for exploring the saliency parameters: write the
//! peers' `<stem>.kp.csv` for every image of a folder, and the saliency map as a PNG.
//!
//! `SAL_IN=DIR SAL_OUT=DIR [SAL_PNG=1] [overrides of saliency_common::params_from_env]
//! cargo test -p pmslam-features --release
//! --test saliency_tools -- --ignored`
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a developer tool, not library code")]

use std::fmt::Write as _;
use std::path::PathBuf;

mod saliency_common;

use pmslam_features::saliency::{Saliency, SaliencyParams};

fn env(name: &str) -> Option<String> {
    std::env::var(name).ok().filter(|s| !s.is_empty())
}

#[test]
#[ignore = "a developer tool: writes files"]
fn write_keypoints_and_maps() {
    let (Some(input), Some(out)) = (env("SAL_IN"), env("SAL_OUT")) else { return };
    let out = PathBuf::from(out);
    std::fs::create_dir_all(&out).unwrap();
    let params = saliency_common::params_from_env(SaliencyParams::default());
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

/// A profiling target (a developer tool): `SAL_ITERS` (default 10) maps and blob extractions
/// of the peers' `gravel.png` with the parameters of the environment (`SAL_BASE=planetary`
/// starts from [`SaliencyParams::planetary`]), sequential
/// (`parallel: false`) unless `SAL_PAR` is set, e.g. under
/// `valgrind --tool=callgrind TEST_BINARY profile_gravel --ignored`.
#[test]
#[ignore = "a developer tool"]
fn profile_gravel() {
    let path = saliency_common::images_dir().join("gravel.png");
    let Ok(img) = pmslam_features::gray::load_gray(&path) else { return };
    let base = if env("SAL_BASE").is_some_and(|b| b == "planetary") {
        SaliencyParams::planetary()
    } else {
        SaliencyParams::default()
    };
    let mut p = saliency_common::params_from_env(base);
    p.parallel = env("SAL_PAR").is_some();
    let iters: usize = env("SAL_ITERS").and_then(|v| v.parse().ok()).unwrap_or(10);
    let mut sal = Saliency::new(p).unwrap();
    // Inside a pool (as the criterion bench), so parallel passes do not inject work from
    // outside it; `RAYON_NUM_THREADS` sets its size.
    let threads: usize = env("RAYON_NUM_THREADS").and_then(|v| v.parse().ok()).unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| run_profile(&mut sal, &img, iters));
}

fn run_profile(sal: &mut Saliency, img: &image::GrayImage, iters: usize) {
    let mut n = 0;
    let (mut t_map, mut t_blobs) = (std::time::Duration::ZERO, std::time::Duration::ZERO);
    let (mut min_map, mut min_all) = (std::time::Duration::MAX, std::time::Duration::MAX);
    let mut min_blobs = std::time::Duration::MAX;
    for _ in 0..iters {
        let t0 = std::time::Instant::now();
        sal.compute(img);
        let t1 = std::time::Instant::now();
        n += sal.blobs().len();
        let t2 = std::time::Instant::now();
        t_map += t1 - t0;
        t_blobs += t2 - t1;
        min_map = min_map.min(t1 - t0);
        min_all = min_all.min(t2 - t0);
        min_blobs = min_blobs.min(t2 - t1);
    }
    let per = |d: std::time::Duration| d.as_secs_f64() * 1e3 / iters.max(1) as f64;
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    eprintln!(
        "{n} blobs over {iters} runs; mean map {:.3} ms, blobs {:.3} ms; min map {:.3} ms, \
         blobs {:.3} ms, map + blobs {:.3} ms",
        per(t_map),
        per(t_blobs),
        ms(min_map),
        ms(min_blobs),
        ms(min_all)
    );
}
