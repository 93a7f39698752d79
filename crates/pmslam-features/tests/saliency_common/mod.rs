//! Shared by the test files: the peers' one-to-one repeatability
//! (`../shared/peers/vision/repeatability.py`, used by the SURF and the saliency tests) and
//! saliency parameters from the environment.
#![allow(dead_code, reason = "each test file uses a part")]
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "tests")]

use std::path::{Path, PathBuf};

use pmslam_features::saliency::{
    Blob, CentroidWeight, ContrastEqualisation, MapNormalisation, SaliencyParams, Threshold,
};

/// The harness's settings: strongest 1000 per image, 2.5 px, 10 px common-area margin.
pub const TOPK: usize = 1000;
pub const EPS_PX: f64 = 2.5;
pub const MARGIN_PX: f64 = 10.0;
pub const STEMS: [&str; 3] = ["brick", "camera", "gravel"];
pub const WARPS: [&str; 5] = ["persp", "rot10", "rot30", "scale0.8", "scale1.2"];

pub fn images_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers/vision/images")
}

pub type H = [[f64; 3]; 3];

pub fn read_homography(path: &Path) -> H {
    let text = std::fs::read_to_string(path).unwrap();
    let v: Vec<f64> = text.split_whitespace().map(|t| t.parse().unwrap()).collect();
    assert_eq!(v.len(), 9, "{}", path.display());
    [[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]]
}

pub fn invert(m: &H) -> H {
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

pub fn project(h: &H, p: [f64; 2]) -> [f64; 2] {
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

/// One pair's score.
#[derive(Debug, Clone, Default)]
pub struct PairScore {
    pub n_a: usize,
    pub n_b: usize,
    pub matches: usize,
    pub rep_1to1: f64,
    /// Distance (in B) from each common-area A point to its nearest common-area B point.
    pub nearest_px: Vec<f64>,
}

/// The strongest `TOPK` by response, stable on ties (`repeatability.py`'s `top_k`), in row
/// order.
fn top_k(points: &[([f64; 2], f64)]) -> Vec<[f64; 2]> {
    if points.len() <= TOPK {
        return points.iter().map(|p| p.0).collect();
    }
    let mut idx: Vec<usize> = (0..points.len()).collect();
    idx.sort_by(|&a, &b| points[b].1.total_cmp(&points[a].1));
    idx.truncate(TOPK);
    idx.sort_unstable();
    idx.into_iter().map(|i| points[i].0).collect()
}

/// One-to-one repeatability of points `(position, response)` of A and B under `h` (A -> B),
/// the harness's definition: greedy pairs, closest first, within `EPS_PX`, over
/// `min(n_a, n_b)`.
pub fn rep_1to1(
    a: &[([f64; 2], f64)],
    b: &[([f64; 2], f64)],
    h: &H,
    size: (f64, f64),
) -> PairScore {
    let (w, hh) = size;
    let hinv = invert(h);
    let ka: Vec<[f64; 2]> = top_k(a)
        .into_iter()
        .filter(|p| inside(*p, w, hh) && inside(project(h, *p), w, hh))
        .map(|p| project(h, p))
        .collect();
    let kb: Vec<[f64; 2]> = top_k(b)
        .into_iter()
        .filter(|q| inside(*q, w, hh) && inside(project(&hinv, *q), w, hh))
        .collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    let mut nearest_px = vec![f64::INFINITY; ka.len()];
    for (i, p) in ka.iter().enumerate() {
        for (j, q) in kb.iter().enumerate() {
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            nearest_px[i] = nearest_px[i].min(d);
            if d < EPS_PX {
                pairs.push((d, i, j));
            }
        }
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let (mut used_a, mut used_b) = (vec![false; ka.len()], vec![false; kb.len()]);
    let mut matches = 0;
    for (_, i, j) in pairs {
        if !used_a[i] && !used_b[j] {
            used_a[i] = true;
            used_b[j] = true;
            matches += 1;
        }
    }
    let nmin = ka.len().min(kb.len());
    PairScore {
        n_a: ka.len(),
        n_b: kb.len(),
        matches,
        rep_1to1: if nmin == 0 { 0.0 } else { matches as f64 / nmin as f64 },
        nearest_px,
    }
}

/// Blobs as the harness's keypoints: centroid, mean saliency as the response.
pub fn points(blobs: &[Blob]) -> Vec<([f64; 2], f64)> {
    blobs.iter().map(|b| (b.centroid, b.mean_saliency)).collect()
}

fn env(name: &str) -> Option<String> {
    std::env::var(name).ok().filter(|s| !s.is_empty())
}

/// `p` with overrides from the environment (exploration only):
/// `SAL_THRESH=0.5|otsu|peak:F:M`, `SAL_MAP_LEVEL`, `SAL_BLOB_LEVEL`, `SAL_MIN_AREA`,
/// `SAL_NORM=range`, `SAL_CW=sal|uni|thr`, `SAL_MAX`, `SAL_STD`, `SAL_GRID`, `SAL_DEC`,
/// `SAL_WO`, `SAL_EQ=hist|off|stretch`.
pub fn params_from_env(mut p: SaliencyParams) -> SaliencyParams {
    if let Some(t) = env("SAL_THRESH") {
        p.blobs.threshold = if t == "otsu" {
            Threshold::Otsu
        } else if let Some(rest) = t.strip_prefix("stable:") {
            let v: Vec<f32> = rest.split(':').map(|x| x.parse().unwrap()).collect();
            Threshold::Stable {
                delta: v[0],
                max_variation: v[1],
                min_diversity: v[2],
                disjoint: v.get(3).is_some_and(|d| *d > 0.0),
            }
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
        p.normalisation = MapNormalisation::Range;
    }
    if let Some(v) = env("SAL_CW") {
        p.blobs.centroid = match v.as_str() {
            "sal" => CentroidWeight::Saliency,
            "uni" => CentroidWeight::Uniform,
            _ => CentroidWeight::AboveThreshold,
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
