//! Repeatability of saliency-blob centroids on the peers' warped pairs (3 photographs x 5
//! warps, `../shared/peers/vision/images`), scored with the harness's one-to-one definition
//! (`repeatability.py --batch DIR --topk 1000`, re-implemented in `saliency_common`). The
//! peer to beat: OpenCV fine-grained saliency + Otsu + components, 0.534 over the 15 pairs
//! (`../shared/peers/vision/RESULTS.md`). Skipped with a note when the folder is absent.
//!
//! `cargo test -p pmslam-features --release --test saliency_repeatability -- --nocapture`
//! prints the per-pair table; the ignored `sweep` scores parameters from the environment
//! (see `saliency_common::params_from_env`).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "tests")]

mod saliency_common;

use pmslam_features::gray::load_gray;
use pmslam_features::saliency::{Saliency, SaliencyParams};
use saliency_common::{
    EPS_PX, PairScore, STEMS, WARPS, images_dir, points, project, read_homography, rep_1to1,
};

/// Fine-grained saliency blobs, mean rep_1to1 over the 15 pairs (RESULTS.md, section 3c).
const FINE_GRAINED_REP: f64 = 0.534;

/// Scores every pair; `None` when the images are absent.
fn score_all(params: &SaliencyParams) -> Option<Vec<(String, PairScore)>> {
    let dir = images_dir();
    if !dir.is_dir() {
        println!("note: {} is absent; skipping the repeatability test", dir.display());
        return None;
    }
    let mut sal = Saliency::new(params.clone()).unwrap();
    let mut out = Vec::new();
    for stem in STEMS {
        let a = load_gray(&dir.join(format!("{stem}.png"))).unwrap();
        let pa = points(&sal.detect(&a));
        for warp in WARPS {
            let b = load_gray(&dir.join(format!("{stem}__{warp}.png"))).unwrap();
            let pb = points(&sal.detect(&b));
            let h = read_homography(&dir.join(format!("{stem}__{warp}.H.txt")));
            let size = (f64::from(a.width()), f64::from(a.height()));
            out.push((format!("{stem}__{warp}"), rep_1to1(&pa, &pb, &h, size)));
        }
    }
    Some(out)
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    s / n.max(1) as f64
}

/// Prints the per-pair table, the per-warp means and where the unmatched points are; returns
/// the mean rep_1to1.
fn report(scores: &[(String, PairScore)]) -> f64 {
    println!("pair                 n_a   n_b  rep_1to1   nearest <1  <2.5  <5  <10  >=10 (px)");
    for (name, s) in scores {
        let bins = [1.0, EPS_PX, 5.0, 10.0, f64::INFINITY];
        let mut counts = [0usize; 5];
        for d in &s.nearest_px {
            counts[bins.iter().position(|b| d < b).unwrap_or(4)] += 1;
        }
        println!(
            "{name:20} {:4}  {:4}  {:.3}             {:3} {:4} {:4} {:4} {:4}",
            s.n_a, s.n_b, s.rep_1to1, counts[0], counts[1], counts[2], counts[3], counts[4]
        );
    }
    for warp in WARPS {
        let m = mean(scores.iter().filter(|(n, _)| n.ends_with(warp)).map(|(_, s)| s.rep_1to1));
        println!("warp {warp:9} mean rep_1to1 {m:.3}");
    }
    for stem in STEMS {
        let m = mean(scores.iter().filter(|(n, _)| n.starts_with(stem)).map(|(_, s)| s.rep_1to1));
        println!("image {stem:8} mean rep_1to1 {m:.3}");
    }
    let rep = mean(scores.iter().map(|(_, s)| s.rep_1to1));
    let n_a = mean(scores.iter().map(|(_, s)| s.n_a as f64));
    println!("MEAN over {} pairs: rep_1to1 {rep:.3}, n_a {n_a:.1}", scores.len());
    rep
}

/// The photographs' setting ([`SaliencyParams::default`]) beats fine-grained saliency.
#[test]
fn blob_centroids_repeat_better_than_fine_grained_saliency() {
    let Some(scores) = score_all(&SaliencyParams::default()) else { return };
    assert_eq!(scores.len(), 15);
    let rep = report(&scores);
    let n_a = mean(scores.iter().map(|(_, s)| s.n_a as f64));
    assert!(n_a >= 50.0, "too few blobs to score ({n_a:.1} per image)");
    assert!(rep > FINE_GRAINED_REP, "rep_1to1 {rep:.3} <= fine-grained {FINE_GRAINED_REP}");
}

/// On a 512 x 512 photograph (a map of 128 rows: the stable regions' tree is built in two
/// bands), the blobs are the same without rayon and on one- and two-thread pools, for both
/// tunings.
#[test]
fn blobs_are_bit_identical_for_one_and_two_threads() {
    let path = images_dir().join("gravel.png");
    let Ok(img) = load_gray(&path) else {
        println!("note: {} is absent; skipping", path.display());
        return;
    };
    for params in [SaliencyParams::default(), SaliencyParams::planetary()] {
        let seq = Saliency::new(SaliencyParams { parallel: false, ..params.clone() })
            .unwrap()
            .detect(&img);
        assert!(seq.len() > 20, "{}", seq.len());
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut sal = Saliency::new(params.clone()).unwrap();
            let par = pool.install(|| sal.detect(&img));
            assert_eq!(par, seq, "{threads} threads");
        }
    }
}

/// The metric against hand-worked cases: a covariant detector scores 1, a 4 px shift 0, and
/// points outside the common area do not count.
#[test]
fn the_metric_matches_hand_worked_cases() {
    let h = [[1.0, 0.0, 20.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let a: Vec<([f64; 2], f64)> = (0..10).map(|k| ([50.0 + 30.0 * k as f64, 100.0], 1.0)).collect();
    let moved = |d: f64| -> Vec<([f64; 2], f64)> {
        a.iter()
            .map(|(p, r)| {
                let q = project(&h, *p);
                ([q[0] + d, q[1]], *r)
            })
            .collect()
    };
    let size = (512.0, 512.0);
    // 50 + 30 * 9 + 20 = 340 < 501: all ten in the common area.
    let s = rep_1to1(&a, &moved(0.0), &h, size);
    assert_eq!((s.n_a, s.n_b, s.matches), (10, 10, 10));
    assert_eq!(rep_1to1(&a, &moved(4.0), &h, size).matches, 0);
    let s = rep_1to1(&a, &moved(2.0), &h, size);
    assert_eq!(s.rep_1to1, 1.0);
    // One A point near the left edge maps inside B but is not 10 px inside A.
    let mut a2 = a.clone();
    a2.push(([5.0, 200.0], 1.0));
    assert_eq!(rep_1to1(&a2, &moved(0.0), &h, size).n_a, 10);
}

/// Scores the parameters of the environment (a developer tool):
/// `SAL_BASE=planetary|default SAL_THRESH=... cargo test -p pmslam-features --release --test
/// saliency_repeatability sweep -- --ignored --nocapture`.
#[test]
#[ignore = "a developer tool"]
fn sweep() {
    let base = match std::env::var("SAL_BASE").as_deref() {
        Ok("planetary") => SaliencyParams::planetary(),
        _ => SaliencyParams::default(),
    };
    let params = saliency_common::params_from_env(base);
    println!("{params:?}");
    if let Some(scores) = score_all(&params) {
        report(&scores);
    }
}
