//! Repeatability on the peers' warped pairs, computed in Rust with the harness's definition
//! (`../shared/peers/vision/repeatability.py`: strongest 1000 per image, common area with a
//! 10 px margin, one-to-one pairs closest first within 2.5 px, divided by min(n_a, n_b)).
//! Skipped with a note when the peers' folder is absent.
// Test and bench code: a panic (unwrap) is how a failure is reported.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use pmslam_features::gray::load_gray;
use pmslam_features::surf::{Keypoint, Surf, SurfParams};

const TOPK: usize = 1000;
const EPS_PX: f64 = 2.5;
const MARGIN_PX: f64 = 10.0;

fn images_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers/vision/images")
}

fn read_homography(path: &Path) -> [[f64; 3]; 3] {
    let text = std::fs::read_to_string(path).unwrap();
    let v: Vec<f64> = text.split_whitespace().map(|t| t.parse().unwrap()).collect();
    assert_eq!(v.len(), 9, "{}", path.display());
    [[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]]
}

fn invert(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c = |r: usize, k: usize| {
        m[(r + 1) % 3][(k + 1) % 3] * m[(r + 2) % 3][(k + 2) % 3]
            - m[(r + 1) % 3][(k + 2) % 3] * m[(r + 2) % 3][(k + 1) % 3]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate() {
            *v = c(k, r) / det;
        }
    }
    out
}

fn project(h: &[[f64; 3]; 3], p: [f64; 2]) -> [f64; 2] {
    let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
    [
        (h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w,
        (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w,
    ]
}

fn inside(p: [f64; 2], w: f64, h: f64) -> bool {
    p[0] >= MARGIN_PX
        && p[0] <= w - 1.0 - MARGIN_PX
        && p[1] >= MARGIN_PX
        && p[1] <= h - 1.0 - MARGIN_PX
}

/// One-to-one repeatability of the strongest `TOPK` points of A and B under `h` (A -> B).
fn rep_1to1(a: &[Keypoint], b: &[Keypoint], h: &[[f64; 3]; 3], size: (f64, f64)) -> (f64, usize) {
    let (w, hh) = size;
    let hinv = invert(h);
    let pa: Vec<[f64; 2]> = a.iter().take(TOPK).map(|k| [f64::from(k.x), f64::from(k.y)]).collect();
    let pb: Vec<[f64; 2]> = b.iter().take(TOPK).map(|k| [f64::from(k.x), f64::from(k.y)]).collect();
    let ka: Vec<[f64; 2]> = pa
        .iter()
        .filter(|p| inside(**p, w, hh) && inside(project(h, **p), w, hh))
        .map(|p| project(h, *p))
        .collect();
    let kb: Vec<[f64; 2]> = pb
        .iter()
        .filter(|q| inside(**q, w, hh) && inside(project(&hinv, **q), w, hh))
        .copied()
        .collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, p) in ka.iter().enumerate() {
        for (j, q) in kb.iter().enumerate() {
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            if d < EPS_PX {
                pairs.push((d, i, j));
            }
        }
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    let (mut used_a, mut used_b) = (vec![false; ka.len()], vec![false; kb.len()]);
    let mut n = 0;
    for (_, i, j) in pairs {
        if !used_a[i] && !used_b[j] {
            used_a[i] = true;
            used_b[j] = true;
            n += 1;
        }
    }
    let nmin = ka.len().min(kb.len());
    (if nmin == 0 { 0.0 } else { n as f64 / nmin as f64 }, nmin)
}

fn check(stem: &str, warp: &str, floor: f64) {
    let dir = images_dir();
    if !dir.is_dir() {
        println!("note: {} is absent; skipping the repeatability test", dir.display());
        return;
    }
    let a = load_gray(&dir.join(format!("{stem}.png"))).unwrap();
    let b = load_gray(&dir.join(format!("{stem}__{warp}.png"))).unwrap();
    let h = read_homography(&dir.join(format!("{stem}__{warp}.H.txt")));
    let mut surf = Surf::new(SurfParams::default()).unwrap();
    let (ka, kb) = (surf.detect(&a), surf.detect(&b));
    let (rep, nmin) = rep_1to1(&ka, &kb, &h, (f64::from(a.width()), f64::from(a.height())));
    println!("{stem}__{warp}: rep_1to1 {rep:.3} over min(n_a, n_b) = {nmin}");
    assert!(nmin >= 700, "only {nmin} common-area points");
    assert!(rep >= floor, "{stem}__{warp}: rep_1to1 {rep:.3} < {floor}");
}

// Floor 0.75: above OpenCV SIFT's 15-pair mean (0.734 in the peers' RESULTS.md); the harness
// gives 0.85 (gravel__rot10) and 0.88 (brick__persp) for this detector, so the floor leaves
// room for platform rounding but catches a real regression (a 1 px bias drops it below 0.5).
#[test]
fn gravel_rot10_repeatability_beats_the_floor() {
    check("gravel", "rot10", 0.75);
}

#[test]
fn brick_persp_repeatability_beats_the_floor() {
    check("brick", "persp", 0.75);
}
