//! Itti's map normalisation operator `N(·)` and the contrast equalisation of the input.

use rayon::prelude::*;

use super::plane::Plane;

/// Local maxima below this fraction of the map's maximum are ignored by `N(·)` (Walther and
/// Koch's SaliencyToolbox uses the same 0.1: without it, noise maxima of a flat map would all
/// count and pull the mean towards zero).
pub const LOCAL_MAX_THRESHOLD: f32 = 0.1;

/// Itti, Koch and Niebur's `N(·)` (PAMI 1998, §2.2), in place: (1) scale the map to `[0, 1]`,
/// (2) find the mean `m` of its local maxima other than the global one, (3) multiply by
/// `(1 - m)^2`. A map with one strong peak keeps it; a map with many comparable peaks is
/// suppressed. A map whose maximum is below `floor` (no contrast the input can carry) is set
/// to zero, so that rounding noise is never amplified into features.
pub(crate) fn normalise(map: &mut Plane, floor: f32, how: MapNormalisation) {
    normalisation(false, map, map.max(), floor, how).apply_to(map);
}

/// How feature and conspicuity maps are normalised before they are added.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MapNormalisation {
    /// Itti's `N(·)`: scale to `[0, 1]`, then weight by `(1 - m)^2`, `m` the mean of the other
    /// local maxima (promotes maps with few strong peaks).
    #[default]
    Itti,
    /// Scale to `[0, 1]` only (Itti and Koch's "linear combination" baseline, 2001).
    Range,
}

#[cfg(test)]
pub(crate) fn itti_normalise(map: &mut Plane, floor: f32) {
    let n = normalisation(false, map, map.max(), floor, MapNormalisation::Itti);
    n.apply_to(map);
}

/// `N(·)` of a map as the per-pixel function it applies (see [`normalisation`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Norm {
    /// A map without contrast: every pixel becomes 0.
    Zero,
    /// `v * inv` ([`MapNormalisation::Range`]).
    Scale(f32),
    /// `(v * inv) * gain` (Itti): the values of the two in-place passes, bit for bit.
    ScaleGain(f32, f32),
}

impl Norm {
    #[inline]
    pub(crate) fn apply(self, v: f32) -> f32 {
        match self {
            Norm::Zero => 0.0,
            Norm::Scale(inv) => v * inv,
            Norm::ScaleGain(inv, gain) => (v * inv) * gain,
        }
    }

    fn apply_to(self, map: &mut Plane) {
        match self {
            Norm::Zero => map.data.fill(0.0),
            Norm::Scale(inv) => map.data.iter_mut().for_each(|v| *v *= inv),
            Norm::ScaleGain(inv, gain) => map.data.iter_mut().for_each(|v| *v = (*v * inv) * gain),
        }
    }
}

/// Rows per task of the parallel local-maximum search.
const PAR_ROWS: usize = 32;

/// `N(·)` of `map` (whose maximum is `max`, `Plane::max`) as a function of the pixel value,
/// without changing the map; with `parallel`, the local maxima of bands of rows are found
/// on rayon's pool and summed in row-major order (the same sum as one pass).
pub(crate) fn normalisation(
    parallel: bool,
    map: &Plane,
    max: f32,
    floor: f32,
    how: MapNormalisation,
) -> Norm {
    if !(max.is_finite() && max > floor) {
        return Norm::Zero;
    }
    let inv = 1.0 / max;
    if how == MapNormalisation::Range {
        return Norm::Scale(inv);
    }
    let (mut sum, mut count) = (0.0f64, 0usize);
    if parallel && map.h >= 2 * PAR_ROWS {
        let bands: Vec<Vec<f32>> = (0..map.h.div_ceil(PAR_ROWS))
            .into_par_iter()
            .map(|b| {
                let mut out = Vec::new();
                let (y0, y1) = (b * PAR_ROWS, ((b + 1) * PAR_ROWS).min(map.h));
                local_maxima(map, inv, LOCAL_MAX_THRESHOLD, y0, y1, |v| out.push(v));
                out
            })
            .collect();
        for v in bands.iter().flatten() {
            sum += f64::from(*v);
            count += 1;
        }
    } else {
        local_maxima(map, inv, LOCAL_MAX_THRESHOLD, 0, map.h, |v| {
            sum += f64::from(v);
            count += 1;
        });
    }
    // The global maximum (value 1) is one of the local maxima; leave it out of the mean.
    let mean_others = if count > 1 { ((sum - 1.0) / (count - 1) as f64) as f32 } else { 0.0 };
    Norm::ScaleGain(inv, (1.0 - mean_others).powi(2))
}

/// Calls `f(v)`, in row-major order, for every pixel of rows `y0..y1` of the map scaled by
/// `inv` (`v = map * inv`) that is `>= threshold` and that no 8-neighbour exceeds.
fn local_maxima(
    map: &Plane,
    inv: f32,
    threshold: f32,
    y0: usize,
    y1: usize,
    mut f: impl FnMut(f32),
) {
    let (w, h) = (map.w, map.h);
    if w == 0 || y0 >= y1 {
        return;
    }
    let d = &map.data;
    // Scaling by `inv > 0` is monotone, so the largest scaled 8-neighbour is the scaled
    // largest one: the maxima are found on the map itself. The horizontal 3-max of the rows
    // above and below (borders: the pixels that exist) makes a pixel's 8-neighbour maximum
    // max(hmax above, hmax below, left, right): branch-free inner loops.
    let hmax = |y: usize, out: &mut [f32]| {
        if y >= h {
            out.fill(f32::NEG_INFINITY);
            return;
        }
        let row = &d[y * w..(y + 1) * w];
        for x in 0..w {
            let l = if x > 0 { row[x - 1] } else { f32::NEG_INFINITY };
            let r = if x + 1 < w { row[x + 1] } else { f32::NEG_INFINITY };
            out[x] = l.max(row[x]).max(r);
        }
    };
    let (mut up, mut mid, mut down) = (vec![0.0f32; w], vec![0.0f32; w], vec![0.0f32; w]);
    // `y0 - 1` wraps to a row past the end when y0 is 0: no row above.
    hmax(y0.wrapping_sub(1), &mut up);
    hmax(y0, &mut mid);
    for y in y0..y1 {
        hmax(y + 1, &mut down);
        let row = &d[y * w..(y + 1) * w];
        for x in 0..w {
            let l = if x > 0 { row[x - 1] } else { f32::NEG_INFINITY };
            let r = if x + 1 < w { row[x + 1] } else { f32::NEG_INFINITY };
            let m = up[x].max(down[x]).max(l).max(r);
            let v = row[x] * inv;
            if v >= threshold && v >= m * inv {
                f(v);
            }
        }
        std::mem::swap(&mut up, &mut mid);
        std::mem::swap(&mut mid, &mut down);
    }
}

/// How the 8-bit input is mapped to `[0, 1]` before the pyramid.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ContrastEqualisation {
    /// `v / 255`.
    Off,
    /// Linear stretch between two percentiles of the frame's histogram (clipped outside):
    /// keeps the order and the ratios of contrasts, widens a narrow intensity range.
    Stretch {
        /// Lower percentile in `[0, 100)`, e.g. 1.
        low_percent: f64,
        /// Upper percentile in `(low_percent, 100]`, e.g. 99.
        high_percent: f64,
    },
    /// Global histogram equalisation (the cumulative histogram as the intensity map), as in
    /// the Surrey rock-detection work for the narrow range of planetary scenes.
    #[default]
    Histogram,
}

/// The `u8 -> [0, 1]` look-up table of `eq` for a frame with histogram `hist` (256 bins).
pub(crate) fn equalisation_lut(eq: ContrastEqualisation, hist: &[u32; 256]) -> [f32; 256] {
    let mut lut = [0.0f32; 256];
    let total: u64 = hist.iter().map(|&c| u64::from(c)).sum();
    match eq {
        ContrastEqualisation::Off => {
            for (i, l) in lut.iter_mut().enumerate() {
                *l = i as f32 / 255.0;
            }
        }
        _ if total == 0 => {}
        ContrastEqualisation::Stretch { low_percent, high_percent } => {
            let level_at = |percent: f64| -> usize {
                let target = (percent / 100.0 * total as f64).ceil().max(1.0) as u64;
                let mut cum = 0u64;
                for (i, &c) in hist.iter().enumerate() {
                    cum += u64::from(c);
                    if cum >= target {
                        return i;
                    }
                }
                255
            };
            let (lo, hi) = (level_at(low_percent), level_at(high_percent));
            if hi <= lo {
                // A (nearly) constant frame: nothing to stretch, all one value.
                lut.fill(0.5);
                return lut;
            }
            let span = (hi - lo) as f32;
            for (i, l) in lut.iter_mut().enumerate() {
                *l = ((i as f32 - lo as f32) / span).clamp(0.0, 1.0);
            }
        }
        ContrastEqualisation::Histogram => {
            // cdf(v) mapped so the darkest occupied level goes to 0 and the brightest to 1;
            // a constant frame maps to one value (no contrast is created).
            let first = hist.iter().position(|&c| c > 0).unwrap_or(0);
            let mut cum = 0u64;
            let first_count = u64::from(hist[first]);
            let denom = total.saturating_sub(first_count);
            for (i, l) in lut.iter_mut().enumerate() {
                cum += u64::from(hist[i]);
                *l = if denom == 0 {
                    0.5
                } else {
                    (cum.saturating_sub(first_count)) as f32 / denom as f32
                };
            }
        }
    }
    lut
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(w: usize, h: usize, data: Vec<f32>) -> Plane {
        Plane { w, h, data }
    }

    #[test]
    fn one_peak_is_kept_and_many_equal_peaks_are_suppressed() {
        let mut one = plane(5, 1, vec![0.0, 0.0, 2.0, 0.0, 0.0]);
        itti_normalise(&mut one, 1e-4);
        assert_eq!(one.data, vec![0.0, 0.0, 1.0, 0.0, 0.0]);
        // Three equal peaks: mean of the others is 1, the map is zeroed (gain (1 - 1)^2).
        let mut three = plane(7, 1, vec![1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
        itti_normalise(&mut three, 1e-4);
        assert!(three.data.iter().all(|&v| v == 0.0));
        // Peaks 1 and 0.5: gain (1 - 0.5)^2 = 0.25.
        let mut two = plane(5, 1, vec![4.0, 0.0, 0.0, 0.0, 2.0]);
        itti_normalise(&mut two, 1e-4);
        assert_eq!(two.data, vec![0.25, 0.0, 0.0, 0.0, 0.125]);
    }

    #[test]
    fn a_map_below_the_floor_is_zeroed() {
        let mut m = plane(3, 1, vec![1e-6, 0.0, 5e-7]);
        itti_normalise(&mut m, 1e-4);
        assert!(m.data.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn histogram_equalisation_spreads_a_narrow_range_over_0_1() {
        let mut hist = [0u32; 256];
        hist[100] = 10;
        hist[101] = 10;
        hist[102] = 20;
        let lut = equalisation_lut(ContrastEqualisation::Histogram, &hist);
        assert_eq!((lut[100], lut[101], lut[102]), (0.0, 1.0 / 3.0, 1.0));
        let flat = equalisation_lut(ContrastEqualisation::Histogram, &{
            let mut h = [0u32; 256];
            h[7] = 99;
            h
        });
        assert_eq!(flat[7], 0.5);
        let s = equalisation_lut(
            ContrastEqualisation::Stretch { low_percent: 0.0, high_percent: 100.0 },
            &hist,
        );
        assert_eq!((s[100], s[101], s[102]), (0.0, 0.5, 1.0));
    }
}
