//! The 3x3x3 non-maximum suppression of an octave's layers (Bay et al. §3.3): every sample
//! above the threshold that exceeds its 26 neighbours, fitted to sub-sample precision
//! ([`super::refine::interpolate`]). The portable scan compares each centre with each
//! neighbour; the banded scan (with AVX2) compares it with the maxima of the neighbouring
//! rows, computed once per band (`suppression_avx2.rs`).

use rayon::prelude::*;

use super::layers::{Layer, View};
use super::params::{HessianParams, Keypoint};
use super::refine::{Context, interpolate};
use crate::surf::integral::IntegralImage;
use crate::surf::kernels::{Avx2, Kernels};
use crate::surf::pool::task_len;

/// One octave's scan: the layers seen on its grid and the grid indices the suppression
/// visits.
pub(super) struct Scan<'a> {
    pub ctx: Context<'a>,
    pub views: [View<'a>; 4],
    /// Columns `lo..=hi` of the octave grid.
    pub x: (usize, usize),
    /// Rows `lo..=hi`.
    pub y: (usize, usize),
    pub threshold: f32,
}

impl<'a> Scan<'a> {
    /// The scan of `octave` (its four layers in `layers`); `None` when no point of the
    /// octave has all four filters inside the image.
    pub fn new(
        params: &HessianParams,
        integral: &'a IntegralImage,
        octave: usize,
        layers: [&'a Layer; 4],
    ) -> Option<Self> {
        let step = params.initial_step << octave;
        let (x, y) = suppression_range(integral, step, layers[3].side)?;
        let views = layers.map(|l| View::new(l, step));
        let ctx = Context::new(params, integral, octave);
        Some(Self { ctx, views, x, y, threshold: params.threshold })
    }

    /// The interpolated maxima among `maxima` (columns of row `j` of layer `m`) into `out`.
    fn fit(&self, m: usize, j: usize, maxima: &[usize], out: &mut Vec<Keypoint>) {
        out.extend(maxima.iter().filter_map(|&i| interpolate(&self.ctx, &self.views, m, i, j)));
    }
}

/// The interpolated maxima of one octave (its four layers in `layers`), in row order.
pub(super) fn suppress_octave(
    params: &HessianParams,
    kernels: Kernels,
    integral: &IntegralImage,
    octave: usize,
    layers: [&Layer; 4],
) -> Vec<Keypoint> {
    let Some(scan) = Scan::new(params, integral, octave, layers) else {
        return Vec::new();
    };
    if let Some(t) = kernels.avx2_token()
        && scan.views.iter().all(|v| v.ratio == 1 || v.ratio == 2)
    {
        return maxima_in_bands(&scan, Some(t));
    }
    maxima_by_rows(&scan)
}

/// The octave-grid indices the suppression visits at sampling step `step` with largest filter
/// side `side`: `((lo, hi_x), (lo, hi_y))`, the points whose 3x3 neighbourhood has all four
/// filters inside the image; `None` when there are none.
fn suppression_range(
    integral: &IntegralImage,
    step: usize,
    side: usize,
) -> Option<((usize, usize), (usize, usize))> {
    let (w, h) = (integral.width(), integral.height());
    let margin = side / 2 + step;
    if w <= 2 * margin || h <= 2 * margin {
        return None;
    }
    let lo = margin.div_ceil(step);
    let hi_x = (w - 1 - margin) / step;
    let hi_y = (h - 1 - margin) / step;
    (hi_x >= lo && hi_y >= lo).then_some(((lo, hi_x), (lo, hi_y)))
}

/// [`suppress_octave`]'s portable scan (the reference of [`maxima_in_bands`]): row by row,
/// each centre against its 26 neighbours.
pub(super) fn maxima_by_rows(scan: &Scan<'_>) -> Vec<Keypoint> {
    let ((lo, hi_x), (lo_y, hi_y)) = (scan.x, scan.y);
    // A half-open range: rayon's inclusive ranges are not indexed, so they take no task bound.
    (lo_y..hi_y + 1)
        .into_par_iter()
        .with_max_len(task_len(4))
        .flat_map_iter(|j| {
            let mut row_points = Vec::new();
            let mut maxima = Vec::new();
            for m in [1, 2] {
                let rows = Neighbourhood::new(&scan.views, m, j);
                maxima.clear();
                maxima.extend((lo..=hi_x).filter(|&i| {
                    let v = rows.centre(i);
                    v > scan.threshold && rows.is_maximum(i, v)
                }));
                scan.fit(m, j, &maxima, &mut row_points);
            }
            row_points
        })
        .collect()
}

/// Rows of the suppression per task of [`maxima_in_bands`].
const BAND: usize = 16;

/// [`suppress_octave`]'s scan with the vector kernels, in bands of [`BAND`] rows: each task
/// keeps the horizontal 3-maxima of the rows around its current one for every layer (three
/// per layer, each computed once per band and used by up to six centre rows), so a centre
/// meets the eight other rows of its neighbourhood as one maximum each. The same maxima in
/// the same order as [`maxima_by_rows`] (the layers are finite: see [`hmax_row`]). The
/// kernels run with `avx2`; without, the same bands in portable code.
pub(super) fn maxima_in_bands(scan: &Scan<'_>, avx2: Option<Avx2>) -> Vec<Keypoint> {
    let (views, ((lo, hi_x), (lo_y, hi_y))) = (&scan.views, (scan.x, scan.y));
    let width = hi_x + 1;
    let bands = (hi_y - lo_y + 1).div_ceil(BAND);
    // Row `r` of layer `l` from its octave-grid start.
    let row = |l: usize, r: usize| &views[l].det[r * views[l].row..];
    (0..bands)
        .into_par_iter()
        .with_max_len(task_len(1))
        .flat_map_iter(|b| {
            let j0 = lo_y + b * BAND;
            let j1 = (j0 + BAND - 1).min(hi_y);
            // Slot (layer l, row r): the entries `slot(l, r)` of `h`.
            let mut h = vec![0.0f32; 4 * 3 * width];
            let slot = |l: usize, r: usize| {
                let at = (3 * l + r % 3) * width;
                at..at + width
            };
            let fill = |h: &mut [f32], l: usize, r: usize| {
                hmax_row(avx2, row(l, r), views[l].ratio, (lo, hi_x), &mut h[slot(l, r)]);
            };
            for l in 0..4 {
                fill(&mut h, l, j0 - 1);
                fill(&mut h, l, j0);
            }
            let mut points = Vec::new();
            let mut maxima = Vec::new();
            for j in j0..=j1 {
                for l in 0..4 {
                    fill(&mut h, l, j + 1);
                }
                for m in [1, 2] {
                    let at = |l: usize, r: usize| &h[slot(l, r)];
                    let around = [
                        at(m - 1, j - 1),
                        at(m - 1, j),
                        at(m - 1, j + 1),
                        at(m, j - 1),
                        at(m, j + 1),
                        at(m + 1, j - 1),
                        at(m + 1, j),
                        at(m + 1, j + 1),
                    ];
                    maxima.clear();
                    let rows = Rows { own: row(m, j), q: views[m].ratio, hmax: &around };
                    rows.maxima(avx2, (lo, hi_x), scan.threshold, &mut maxima);
                    scan.fit(m, j, &maxima, &mut points);
                }
            }
            points
        })
        .collect()
}

/// One row of horizontal 3-maxima of a layer seen on its octave's grid: `out[i] =
/// max(row[(i - 1) q], row[i q], row[(i + 1) q])` for `i` in `lo..=hi` (`lo >= 1`, `hi <
/// out.len()`; other entries untouched), with `avx2` for `q` = 1 or 2.
///
/// For finite values only (the maximum then decides "greater than every neighbour" as the
/// 26 comparisons do; the vector and `f32::max` may differ in the sign of a zero maximum,
/// which no comparison sees). The layers are finite: each box response is an `i32` times
/// `1 / (255 L^2)`, at most 2^31 / (255 * 81) ≈ 1.04e5 in magnitude, so a determinant stays
/// below 2.2e10, and the border is 0.
pub(super) fn hmax_row(
    avx2: Option<Avx2>,
    row: &[f32],
    q: usize,
    (lo, hi): (usize, usize),
    out: &mut [f32],
) {
    let fits = hi < out.len();
    #[cfg(target_arch = "x86_64")]
    let start = vector_prefix(avx2, q, lo, fits, |t| {
        super::suppression_avx2::hmax_row(t, row, q, (lo, hi), out)
    });
    #[cfg(not(target_arch = "x86_64"))]
    let start = {
        let _ = (avx2, fits);
        lo
    };
    for i in start..=hi {
        out[i] = row[(i - 1) * q].max(row[i * q]).max(row[(i + 1) * q]);
    }
}

/// Where a row's portable loop starts: `lo`, or where the AVX2 kernel stopped when the vector
/// scan applies (a token, `q` 1 or 2, a left neighbour, `lo >= 1`, and rows long enough,
/// `fits`).
#[cfg(target_arch = "x86_64")]
#[inline]
fn vector_prefix(
    avx2: Option<Avx2>,
    q: usize,
    lo: usize,
    fits: bool,
    kernel: impl FnOnce(Avx2) -> usize,
) -> usize {
    match avx2 {
        Some(t) if (q == 1 || q == 2) && lo >= 1 && fits => kernel(t),
        _ => lo,
    }
}

/// A centre row of the suppression and the horizontal 3-maxima ([`hmax_row`]) of the other
/// eight rows of its 3x3x3 neighbourhood.
pub(super) struct Rows<'a> {
    /// The own layer's row, on the layer's grid.
    pub own: &'a [f32],
    /// Layer samples per octave-grid sample (1 or 2 for the vector scan).
    pub q: usize,
    pub hmax: &'a [&'a [f32]; 8],
}

impl Rows<'_> {
    /// Appends to `out`, in increasing order, every `i` in `lo..=hi` (`lo >= 1`) whose centre
    /// `v = own[i q]` exceeds `threshold`, its row neighbours `own[(i - 1) q]`,
    /// `own[(i + 1) q]` and `hmax[k][i]` for every `k`. The same maxima as the 26-neighbour
    /// test ([`Neighbourhood::is_maximum`]) for finite values (the layers are; see
    /// [`hmax_row`]). With `avx2` for `q` = 1 or 2.
    pub fn maxima(
        &self,
        avx2: Option<Avx2>,
        (lo, hi): (usize, usize),
        threshold: f32,
        out: &mut Vec<usize>,
    ) {
        let (own, q, hmax) = (self.own, self.q, self.hmax);
        let fits = hmax.iter().all(|h| hi < h.len());
        #[cfg(target_arch = "x86_64")]
        let start = vector_prefix(avx2, q, lo, fits, |t| {
            super::suppression_avx2::row_maxima(t, (own, q, hmax), (lo, hi), threshold, out)
        });
        #[cfg(not(target_arch = "x86_64"))]
        let start = {
            let _ = (avx2, fits);
            lo
        };
        for i in start..=hi {
            let v = own[i * q];
            if v > threshold
                && v > own[(i - 1) * q]
                && v > own[(i + 1) * q]
                && hmax.iter().all(|h| v > h[i])
            {
                out.push(i);
            }
        }
    }
}

/// Rows `j - 1, j, j + 1` of layers `m - 1, m, m + 1` (one row of the portable suppression,
/// [`maxima_by_rows`]): the row offsets hoisted out of the scan along `i`.
struct Neighbourhood<'a> {
    /// `[layer below, own layer, layer above][row]`, each starting at column 0.
    rows: [[&'a [f32]; 3]; 3],
    ratio: [usize; 3],
}

impl<'a> Neighbourhood<'a> {
    fn new(views: &[View<'a>; 4], m: usize, j: usize) -> Self {
        let layers = [&views[m - 1], &views[m], &views[m + 1]];
        Self {
            rows: layers.map(|v| std::array::from_fn(|r| &v.det[(j - 1 + r) * v.row..])),
            ratio: layers.map(|v| v.ratio),
        }
    }

    /// The own layer at `(i, j)` (as `View::at`).
    #[inline]
    fn centre(&self, i: usize) -> f32 {
        self.rows[1][1][i * self.ratio[1]]
    }

    /// `true` when `v` (the own layer at `(i, j)`) exceeds its 26 neighbours; the own row
    /// first, then the own layer, where most candidates fail.
    #[inline]
    fn is_maximum(&self, i: usize, v: f32) -> bool {
        let own = &self.rows[1];
        let r = self.ratio[1];
        let c = i * r;
        if own[1][c - r] >= v || own[1][c + r] >= v {
            return false;
        }
        for row in [own[0], own[2]] {
            if row[c - r] >= v || row[c] >= v || row[c + r] >= v {
                return false;
            }
        }
        for l in [2, 0] {
            let r = self.ratio[l];
            let c = i * r;
            for row in self.rows[l] {
                if row[c - r] >= v || row[c] >= v || row[c + r] >= v {
                    return false;
                }
            }
        }
        true
    }
}
