//! Orientation assignment and the 64-D SURF descriptor (Bay et al., CVIU 2008, §4).

use std::f32::consts::{PI, TAU};

use rayon::prelude::*;

use super::{IntegralImage, Keypoint};
use crate::FeatureError;

/// Orientation: Haar responses are sampled within this radius, in units of the scale `s`.
pub const ORIENTATION_RADIUS: i32 = 6;
/// Orientation: side of the Haar wavelets, in units of `s`.
pub const ORIENTATION_HAAR_SIDE: f32 = 4.0;
/// Orientation: sigma of the Gaussian weighting the responses, in units of `s`.
pub const ORIENTATION_SIGMA: f32 = 2.5;
/// Orientation: width of the sliding angular window.
pub const ORIENTATION_WINDOW: f32 = PI / 3.0;
/// Descriptor: side of the square window, in units of `s`.
pub const DESCRIPTOR_WINDOW: usize = 20;
/// Descriptor: sub-regions per side of the window.
pub const SUBREGIONS: usize = 4;
/// Descriptor: samples per side of a sub-region (spaced `s` apart).
pub const SAMPLES_PER_SUBREGION: usize = 5;
/// Descriptor: side of the Haar wavelets, in units of `s`.
pub const DESCRIPTOR_HAAR_SIDE: f32 = 2.0;
/// Descriptor: sigma of the Gaussian centred on the keypoint, in units of `s`.
pub const DESCRIPTOR_SIGMA: f32 = 3.3;
/// Length of a descriptor: 4x4 sub-regions x (Σdx, Σ|dx|, Σdy, Σ|dy|).
pub const DESCRIPTOR_LEN: usize = SUBREGIONS * SUBREGIONS * 4;

const SAMPLES: usize = DESCRIPTOR_WINDOW; // 20 samples per side of the window

/// Tuning of [`SurfDescriptor`].
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct DescriptorParams {
    /// U-SURF: skip the orientation assignment and describe every point upright (angle 0).
    /// Faster and more distinctive when the camera does not roll. Default `false`.
    pub upright: bool,
}

impl DescriptorParams {
    /// Checks the parameters (all values are currently valid).
    ///
    /// # Errors
    /// Never at present; kept for parameters to come.
    pub fn validate(&self) -> Result<(), FeatureError> {
        Ok(())
    }
}

/// A 64-D SURF descriptor with the sign of the Laplacian of its keypoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Descriptor {
    /// Unit-length vector (all zeros for a perfectly flat window); entry
    /// `4 (4 row + col) + k` holds sub-region (row, col)'s `k`-th sum,
    /// `k` = Σdx, Σ|dx|, Σdy, Σ|dy| in the keypoint's rotated frame.
    pub values: [f32; DESCRIPTOR_LEN],
    /// The keypoint's Laplacian sign (matching compares only equal signs).
    pub laplacian_positive: bool,
}

/// Computes orientations and descriptors on an integral image.
///
/// Keypoints are described in parallel on the current rayon pool.
#[derive(Debug, Clone)]
pub struct SurfDescriptor {
    params: DescriptorParams,
    /// Orientation samples: offsets in units of `s` and Gaussian weights.
    orientation_samples: Vec<(f32, f32, f32)>,
    /// Gaussian weights of the 20x20 descriptor samples.
    weights: [[f32; SAMPLES]; SAMPLES],
}

impl SurfDescriptor {
    /// A descriptor with validated parameters.
    ///
    /// # Errors
    /// When a parameter is out of range.
    pub fn new(params: DescriptorParams) -> Result<Self, FeatureError> {
        params.validate()?;
        let r = ORIENTATION_RADIUS;
        let mut orientation_samples = Vec::new();
        for j in -r..=r {
            for i in -r..=r {
                if i * i + j * j <= r * r {
                    let d2 = (i * i + j * j) as f32;
                    let wgt = (-d2 / (2.0 * ORIENTATION_SIGMA * ORIENTATION_SIGMA)).exp();
                    orientation_samples.push((i as f32, j as f32, wgt));
                }
            }
        }
        let mut weights = [[0.0; SAMPLES]; SAMPLES];
        for (v, row) in weights.iter_mut().enumerate() {
            for (u, wgt) in row.iter_mut().enumerate() {
                let (ou, ov) = (sample_offset(u), sample_offset(v));
                *wgt = (-(ou * ou + ov * ov) / (2.0 * DESCRIPTOR_SIGMA * DESCRIPTOR_SIGMA)).exp();
            }
        }
        Ok(Self { params, orientation_samples, weights })
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &DescriptorParams {
        &self.params
    }

    /// Assigns each keypoint's orientation (unless upright) and returns its descriptor, in the
    /// same order.
    pub fn describe(&self, integral: &IntegralImage, keypoints: &mut [Keypoint]) -> Vec<Descriptor> {
        keypoints
            .par_iter_mut()
            .map(|kp| {
                let angle = if self.params.upright {
                    kp.angle = None;
                    0.0
                } else {
                    let a = self.orientation(integral, kp);
                    kp.angle = Some(a);
                    a
                };
                self.descriptor(integral, kp, angle)
            })
            .collect()
    }

    /// Dominant orientation of `kp` in `[0, 2 pi)` (§4.1): Gaussian-weighted Haar responses
    /// (side 4s) within radius 6s, summed over a sliding window of pi/3; the longest sum wins.
    #[must_use]
    pub fn orientation(&self, integral: &IntegralImage, kp: &Keypoint) -> f32 {
        let s = kp.scale;
        let half = haar_half_side(ORIENTATION_HAAR_SIDE * s);
        let reach = ORIENTATION_RADIUS as f32 * s + half as f32 + 2.0;
        let inside = window_inside(integral, kp, reach);
        let mut samples: Vec<(f32, f32, f32)> = Vec::with_capacity(self.orientation_samples.len());
        for &(i, j, wgt) in &self.orientation_samples {
            let (px, py) = (kp.x + i * s, kp.y + j * s);
            let (dx, dy) =
                if inside { haar::<false>(integral, px, py, half) } else { haar::<true>(integral, px, py, half) };
            if dx != 0.0 || dy != 0.0 {
                let (dx, dy) = (dx * wgt, dy * wgt);
                samples.push((fast_atan2(dy, dx), dx, dy));
            }
        }
        dominant_direction(&mut samples)
    }

    /// The descriptor of `kp` at orientation `angle` (§4.2).
    #[must_use]
    pub fn descriptor(&self, integral: &IntegralImage, kp: &Keypoint, angle: f32) -> Descriptor {
        let s = kp.scale;
        let half = haar_half_side(DESCRIPTOR_HAAR_SIDE * s);
        let (sin, cos) = angle.sin_cos();
        let reach = sample_offset(0).abs() * s * std::f32::consts::SQRT_2 + half as f32 + 2.0;
        let inside = window_inside(integral, kp, reach);
        let mut sums = [[0.0f32; 4]; SUBREGIONS * SUBREGIONS];
        for v in 0..SAMPLES {
            let ov = sample_offset(v) * s;
            for u in 0..SAMPLES {
                let ou = sample_offset(u) * s;
                let px = kp.x + cos * ou - sin * ov;
                let py = kp.y + sin * ou + cos * ov;
                let (dx, dy) = if inside {
                    haar::<false>(integral, px, py, half)
                } else {
                    haar::<true>(integral, px, py, half)
                };
                let wgt = self.weights[v][u];
                // Responses in the keypoint's frame.
                let rx = wgt * (cos * dx + sin * dy);
                let ry = wgt * (-sin * dx + cos * dy);
                let cell = &mut sums[(v / SAMPLES_PER_SUBREGION) * SUBREGIONS + u / SAMPLES_PER_SUBREGION];
                cell[0] += rx;
                cell[1] += rx.abs();
                cell[2] += ry;
                cell[3] += ry.abs();
            }
        }
        let mut values = [0.0f32; DESCRIPTOR_LEN];
        for (chunk, cell) in values.chunks_exact_mut(4).zip(&sums) {
            chunk.copy_from_slice(cell);
        }
        let norm = values.iter().map(|v| v * v).sum::<f32>().sqrt();
        if norm > 0.0 {
            values.iter_mut().for_each(|v| *v /= norm);
        }
        Descriptor { values, laplacian_positive: kp.laplacian_positive }
    }
}

/// Offset of descriptor sample `u` (0..20) from the keypoint, in units of `s`.
#[inline]
fn sample_offset(u: usize) -> f32 {
    u as f32 - (SAMPLES as f32 - 1.0) / 2.0
}

/// Half the side of a Haar wavelet of nominal side `side` px, rounded so the side is even
/// (the two halves balanced around the centre) and at least 2.
#[inline]
fn haar_half_side(side: f32) -> i32 {
    ((side / 2.0).round() as i32).max(1)
}

/// Whether every box of a window reaching `reach` px from `kp` lies inside the image.
#[inline]
fn window_inside(integral: &IntegralImage, kp: &Keypoint, reach: f32) -> bool {
    kp.x - reach >= 0.0
        && kp.y - reach >= 0.0
        && kp.x + reach <= integral.width() as f32
        && kp.y + reach <= integral.height() as f32
}

/// Haar wavelet responses `(dx, dy)` (right minus left, bottom minus top) of side `2 half`
/// centred on the pixel corner nearest to `(px, py)`; with `CLAMP` the boxes are clipped to
/// the image (outside counts as 0), without it the caller guarantees they are inside.
#[inline]
fn haar<const CLAMP: bool>(integral: &IntegralImage, px: f32, py: f32, half: i32) -> (f32, f32) {
    // The split between columns k-1 and k lies at x = k - 0.5 (pixel-centre coordinates).
    let kx = (px + 0.5).round() as i32;
    let ky = (py + 0.5).round() as i32;
    let (w, h) = (integral.width() as i32, integral.height() as i32);
    let clamp = |v: i32, hi: i32| if CLAMP { v.clamp(0, hi) } else { v };
    let (x0, x1, x2) = (clamp(kx - half, w), clamp(kx, w), clamp(kx + half, w));
    let (y0, y1, y2) = (clamp(ky - half, h), clamp(ky, h), clamp(ky + half, h));
    let stride = integral.stride();
    let d = integral.data();
    let at = |x: i32, y: i32| -> u32 { d.get(y as usize * stride + x as usize).copied().unwrap_or(0) };
    let (a00, a01, a02) = (at(x0, y0), at(x1, y0), at(x2, y0));
    let (a10, a12) = (at(x0, y1), at(x2, y1));
    let (a20, a21, a22) = (at(x0, y2), at(x1, y2), at(x2, y2));
    // right - left = (I[y2][x2] - I[y0][x2] - I[y2][x1] + I[y0][x1]) - (I[y2][x1] - I[y0][x1] - I[y2][x0] + I[y0][x0])
    let dx = a22.wrapping_sub(a02).wrapping_sub(a21.wrapping_mul(2)).wrapping_add(a01.wrapping_mul(2)).wrapping_add(a20).wrapping_sub(a00);
    let dy = a22.wrapping_sub(a20).wrapping_sub(a12.wrapping_mul(2)).wrapping_add(a10.wrapping_mul(2)).wrapping_add(a02).wrapping_sub(a00);
    (dx as i32 as f32, dy as i32 as f32)
}

/// The direction of the longest sum of `(dx, dy)` over all windows of width pi/3 of the
/// sorted sample angles; `samples` = `(angle, dx, dy)`, angle in `(-pi, pi]`. Returns an
/// angle in `[0, 2 pi)`; 0 when there are no samples.
fn dominant_direction(samples: &mut [(f32, f32, f32)]) -> f32 {
    let n = samples.len();
    if n == 0 {
        return 0.0;
    }
    samples.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    // Two pointers over the angles doubled by +2 pi (the window wraps around).
    let angle_at = |k: usize| if k < n { samples[k].0 } else { samples[k - n].0 + TAU };
    let (mut sx, mut sy) = (0.0f64, 0.0f64);
    let mut end = 0usize;
    let (mut best, mut best_x, mut best_y) = (-1.0f64, 0.0f64, 0.0f64);
    for start in 0..n {
        while end < start + n && angle_at(end) < angle_at(start) + ORIENTATION_WINDOW {
            let (_, dx, dy) = samples[end % n];
            sx += f64::from(dx);
            sy += f64::from(dy);
            end += 1;
        }
        let len = sx * sx + sy * sy;
        if len > best {
            (best, best_x, best_y) = (len, sx, sy);
        }
        let (_, dx, dy) = samples[start];
        sx -= f64::from(dx);
        sy -= f64::from(dy);
    }
    let a = best_y.atan2(best_x) as f32;
    if a < 0.0 { (a + TAU).min(TAU - f32::EPSILON * 4.0) } else { a }
}

/// `atan2(y, x)` to within ~1e-5 rad (minimax polynomial on `[0, 1]` plus octant folding);
/// the sliding window only needs the angles to sort them into pi/3 windows.
#[inline]
fn fast_atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (num, den) = if ax >= ay { (ay, ax) } else { (ax, ay) };
    if den == 0.0 {
        return 0.0;
    }
    let t = num / den;
    let t2 = t * t;
    // Minimax polynomial for atan(t) / t in t^2, t in [0, 1] (max error ~1e-5 rad).
    let mut r = 0.999_977_26
        + t2 * (-0.332_623_47
            + t2 * (0.193_543_46 + t2 * (-0.116_432_87 + t2 * (0.052_653_32 - t2 * 0.011_721_20))));
    r *= t;
    if ay > ax {
        r = PI / 2.0 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 { -r } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_atan2_agrees_with_std() {
        // Tolerance 2e-5 rad: the polynomial's stated error plus f32 rounding.
        let mut worst = 0.0f32;
        for k in 0..3600 {
            let a = (k as f32 / 3600.0) * TAU - PI + 1e-4;
            for r in [1e-3f32, 1.0, 1e4] {
                let (y, x) = (r * a.sin(), r * a.cos());
                worst = worst.max((fast_atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 2e-5, "worst error {worst}");
    }

    #[test]
    fn dominant_direction_finds_the_cluster_across_the_wrap() {
        // Two samples at +-170 deg (the window wraps through 180) outweigh one at 0 deg.
        let deg = |d: f32| d.to_radians();
        let mut s: Vec<(f32, f32, f32)> = [deg(170.0), deg(-170.0), 0.0]
            .iter()
            .map(|&a| (a, a.cos(), a.sin()))
            .collect();
        let a = dominant_direction(&mut s);
        assert!((a - PI).abs() < 1e-4, "{a}");
    }
}
