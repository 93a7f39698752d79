//! Orientation assignment and the 64-D SURF descriptor (Bay et al., CVIU 2008, §4).

use std::f32::consts::{PI, TAU};

use rayon::prelude::*;

use super::{IntegralImage, Keypoint, simd};
use crate::FeatureError;

/// Orientation: Haar responses are sampled within this radius, in units of the scale `s`.
pub const ORIENTATION_RADIUS: i32 = 6;
/// Orientation: side of the Haar wavelets, in units of `s`.
pub const ORIENTATION_HAAR_SIDE: f32 = 4.0;
/// Orientation: sigma of the Gaussian weighting the responses, in units of `s`.
pub const ORIENTATION_SIGMA: f32 = 2.5;
/// Orientation: width of the sliding angular window of [`OrientationMethod::SlidingWindow`].
pub const ORIENTATION_WINDOW: f32 = PI / 3.0;
/// Descriptor: side of the square window, in units of `s`.
pub const DESCRIPTOR_WINDOW: usize = 20;
/// Descriptor: sub-regions per side of the window.
pub const SUBREGIONS: usize = 4;
/// Descriptor: samples per side of a sub-region (spaced `s` apart).
pub const SAMPLES_PER_SUBREGION: usize = 5;
// The descriptor sums index sub-regions with a mask.
const _: () = assert!(SUBREGIONS.is_power_of_two());

/// Descriptor: side of the Haar wavelets, in units of `s`.
pub const DESCRIPTOR_HAAR_SIDE: f32 = 2.0;
/// Descriptor: sigma of the Gaussian centred on the keypoint, in units of `s`. Bay et al.
/// use 3.3; measured on the peers' 15 warped pairs, 4.5 raises the matching score by 0.02-0.03
/// (0.633 -> 0.658 with the other defaults; 2.5: 0.637 -> 0.612 direction, 6: flat): the
/// outer sub-regions, which a small orientation error moves the most, are still worth weight.
pub const DESCRIPTOR_SIGMA: f32 = 4.5;
/// Length of a descriptor: 4x4 sub-regions x (Σdx, Σ|dx|, Σdy, Σ|dy|).
pub const DESCRIPTOR_LEN: usize = SUBREGIONS * SUBREGIONS * 4;

/// Orientation samples per `s` along each axis (Bay et al.: 1). 2 reduces the sampling noise
/// of the sliding window's winner (measured: matching score +0.02 on the peers' pairs) at 4x
/// the orientation cost, so Bay's 1 is kept.
pub const ORIENTATION_SUBSTEPS: usize = 1;
const SAMPLES: usize = DESCRIPTOR_WINDOW; // 20 samples per side of the window

/// How the dominant orientation is found (§4.1 of Bay et al. for both).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OrientationMethod {
    /// The direction of the sum of all the Gaussian-weighted Haar responses (side 4s, radius
    /// 6s, sigma 2.5s), i.e. of the image gradient smoothed at about 2.7s. Measured on the
    /// peers' 15 warped pairs against the homography's rotation: 6 % of the repeated points
    /// off by more than 20 degrees (10 % with the sliding window), and the matching score
    /// 0.61 against 0.55 with Bay's descriptor. The sliding window's winner jumps between
    /// windows when two gradient clusters are of similar strength; the sum moves continuously.
    /// One linear filter: about a tenth of the sliding window's cost.
    #[default]
    GradientSum,
    /// Bay et al.: the longest sum of the responses over a window of pi/3 slid around the
    /// circle.
    SlidingWindow,
}

/// Tuning of [`SurfDescriptor`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DescriptorParams {
    /// U-SURF: skip the orientation assignment and describe every point upright (angle 0).
    /// Faster and more distinctive when the camera does not roll. Default `false`.
    pub upright: bool,
    /// Read every s x s descriptor cell at its exact real-valued position and size (bilinear
    /// integral image) instead of rounding it to whole pixels as Bay et al. do. It reads 4x
    /// the table entries, but only it has an AVX2 build: with AVX2 it is the faster of the
    /// two (describe 3.5 ms against 6.3 ms for 1000 points on the peers' 512x512 gravel
    /// frame, one thread); the portable code pays for it (237 -> 275 M instructions per
    /// frame). Measured on the peers' 15 pairs it raised the matching score from 0.515 to
    /// 0.554 with the sliding-window orientation, and from 0.691 to 0.700 with the current
    /// defaults. Default `true`.
    pub exact_sampling: bool,
    /// How the orientation is found (unless upright). Default
    /// [`OrientationMethod::GradientSum`].
    pub orientation: OrientationMethod,
    /// Spread each of the 20x20 samples over the (up to) four nearest sub-regions with
    /// bilinear weights (as SIFT's histograms) instead of only its own, so a sample crossing a
    /// sub-region border under a small shift, rotation or scale error changes the descriptor
    /// gradually. Measured on the peers' 15 pairs: matching score +0.005 to +0.015 (the
    /// descriptor sums cost ~1 % of the frame). Default `true`.
    pub soft_binning: bool,
}

impl Default for DescriptorParams {
    fn default() -> Self {
        Self {
            upright: false,
            exact_sampling: true,
            orientation: OrientationMethod::GradientSum,
            soft_binning: true,
        }
    }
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
    /// Orientation samples: lattice offsets (units of `s / ORIENTATION_SUBSTEPS`) and
    /// Gaussian weights.
    orientation_samples: Vec<(usize, usize, f32)>,
    /// [`OrientationMethod::GradientSum`] as weights on the orientation lattice (x and y).
    gradient_mask: Box<[[[f64; 2]; LATTICE]; LATTICE]>,
    /// Per sample index (0..20): the one-axis Gaussian weight times the bilinear weights of
    /// the two nearest sub-regions (`soft_binning`), or of its own sub-region only.
    bins: [[(usize, f32); 2]; SAMPLES],
    /// With `soft_binning` (two distinct bins per sample): the same weights dense, per sample
    /// `u` the weight of bin `b` repeated for the four sums at `[4 b..4 b + 4]` (0 for the
    /// other bins).
    dense_bins: Option<Box<[[f32; 4 * SUBREGIONS]; SAMPLES]>>,
}

/// Half-side of a Haar wavelet of the orientation, in lattice steps.
const HALF: usize = ORIENTATION_HAAR_SIDE as usize / 2 * ORIENTATION_SUBSTEPS;
/// Lattice half-width (nodes from the centre to the edge) of the orientation.
const LATTICE_R: usize = ORIENTATION_RADIUS as usize * ORIENTATION_SUBSTEPS + HALF;
/// Orientation lattice nodes per side.
const LATTICE: usize = 2 * LATTICE_R + 1;

/// The x (`k = 0`) and y (`k = 1`) Haar wavelets of side `2 HALF` lattice steps centred on
/// lattice node (row `r`, column `c`), as (row, column, weight) corner terms: right minus
/// left, bottom minus top.
fn wavelet_terms(r: usize, c: usize, k: usize) -> [(usize, usize, i32); 6] {
    let at = |dr: isize, dc: isize| {
        ((r as isize + dr * HALF as isize) as usize, (c as isize + dc * HALF as isize) as usize)
    };
    let t = |(rr, cc): (usize, usize), w: i32| (rr, cc, w);
    if k == 0 {
        [
            t(at(1, 1), 1),
            t(at(-1, 1), -1),
            t(at(1, 0), -2),
            t(at(-1, 0), 2),
            t(at(1, -1), 1),
            t(at(-1, -1), -1),
        ]
    } else {
        [
            t(at(1, 1), 1),
            t(at(1, -1), -1),
            t(at(0, 1), -2),
            t(at(0, -1), 2),
            t(at(-1, 1), 1),
            t(at(-1, -1), -1),
        ]
    }
}

impl SurfDescriptor {
    /// A descriptor with validated parameters.
    ///
    /// # Errors
    /// When a parameter is out of range.
    pub fn new(params: DescriptorParams) -> Result<Self, FeatureError> {
        params.validate()?;
        let sub = ORIENTATION_SUBSTEPS as i32;
        let r = ORIENTATION_RADIUS * sub;
        let mut orientation_samples = Vec::new();
        for j in -r..=r {
            for i in -r..=r {
                if i * i + j * j <= r * r {
                    let (x, y) = (i as f32 / sub as f32, j as f32 / sub as f32);
                    let wgt =
                        (-(x * x + y * y) / (2.0 * ORIENTATION_SIGMA * ORIENTATION_SIGMA)).exp();
                    // Stored relative to the lattice origin (offset -r).
                    orientation_samples.push(((i + r) as usize, (j + r) as usize, wgt));
                }
            }
        }
        let mut gradient_mask = Box::new([[[0.0f64; 2]; LATTICE]; LATTICE]);
        for &(i, j, wgt) in &orientation_samples {
            for k in 0..2 {
                for (rr, cc, w) in wavelet_terms(j + HALF, i + HALF, k) {
                    gradient_mask[rr][cc][k] += f64::from(wgt) * f64::from(w);
                }
            }
        }
        let bins = std::array::from_fn(|u| {
            let g = (-sample_offset(u).powi(2) / (2.0 * DESCRIPTOR_SIGMA * DESCRIPTOR_SIGMA)).exp();
            if params.soft_binning {
                // Sub-region centres at t = 0..=3 in units of a sub-region; clamped at the
                // outer half sub-regions, so every sample keeps its full weight.
                let t = ((u as f32 + 0.5) / SAMPLES_PER_SUBREGION as f32 - 0.5)
                    .clamp(0.0, (SUBREGIONS - 1) as f32);
                let i0 = (t as usize).min(SUBREGIONS - 2);
                let f = t - i0 as f32;
                [(i0, g * (1.0 - f)), (i0 + 1, g * f)]
            } else {
                [(u / SAMPLES_PER_SUBREGION, g), (u / SAMPLES_PER_SUBREGION, 0.0)]
            }
        });
        let dense_bins = params.soft_binning.then(|| {
            let mut dense = Box::new([[0.0f32; 4 * SUBREGIONS]; SAMPLES]);
            for (row, entries) in dense.iter_mut().zip(&bins) {
                for &(b, w) in entries {
                    row[4 * b..4 * b + 4].fill(w);
                }
            }
            dense
        });
        Ok(Self { params, orientation_samples, gradient_mask, bins, dense_bins })
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &DescriptorParams {
        &self.params
    }

    /// Assigns each keypoint's orientation (unless upright) and returns its descriptor, in the
    /// same order.
    pub fn describe(
        &self,
        integral: &IntegralImage,
        keypoints: &mut [Keypoint],
    ) -> Vec<Descriptor> {
        super::on_pool(|| self.describe_in_pool(integral, keypoints))
    }

    fn describe_in_pool(
        &self,
        integral: &IntegralImage,
        keypoints: &mut [Keypoint],
    ) -> Vec<Descriptor> {
        if integral.width() == 0 || integral.height() == 0 {
            // Nothing to sample: every descriptor is the all-zero vector.
            return keypoints
                .iter()
                .map(|kp| Descriptor {
                    values: [0.0; DESCRIPTOR_LEN],
                    laplacian_positive: kp.laplacian_positive,
                })
                .collect();
        }
        keypoints
            .par_iter_mut()
            .with_max_len(super::task_len(16))
            .map_init(
                || Vec::with_capacity(self.orientation_samples.len()),
                |scratch, kp| {
                    let angle = if self.params.upright {
                        kp.angle = None;
                        0.0
                    } else {
                        let a = self.orientation_with(integral, kp, scratch);
                        kp.angle = Some(a);
                        a
                    };
                    self.descriptor(integral, kp, angle)
                },
            )
            .collect()
    }

    /// Dominant orientation of `kp` in `[0, 2 pi)` (§4.1): Gaussian-weighted Haar responses
    /// (side 4s) within radius 6s, summed over a sliding window of pi/3; the longest sum wins.
    ///
    /// Samples are spaced `s / ORIENTATION_SUBSTEPS` (Bay et al.: `s`), each wavelet centred
    /// on its exact position; all wavelet corners then lie on one lattice around the point,
    /// so the integral image is read once per lattice node.
    #[must_use]
    pub fn orientation(&self, integral: &IntegralImage, kp: &Keypoint) -> f32 {
        if integral.width() == 0 || integral.height() == 0 {
            return 0.0;
        }
        self.orientation_with(integral, kp, &mut Vec::new())
    }

    fn orientation_with(
        &self,
        integral: &IntegralImage,
        kp: &Keypoint,
        samples: &mut Vec<(f32, f32, f32)>,
    ) -> f32 {
        const R: usize = LATTICE_R;
        const N: usize = LATTICE;
        let step = kp.scale / ORIENTATION_SUBSTEPS as f32;
        // Lattice of integral values at (x + k step, y + l step), k, l in -R..=R; nodes of one
        // column share their horizontal interpolation, nodes of one row the vertical one.
        let axis = |centre: f32, n: usize| -> [(usize, f32); N] {
            let edges = std::array::from_fn(|k| centre + (k as f32 - R as f32) * step);
            let (mut index, mut frac) = ([0usize; N], [0.0f32; N]);
            axis_batch(&edges, n, 1, &mut index, &mut frac);
            std::array::from_fn(|k| (index[k], frac[k]))
        };
        let cols = axis(kp.x, integral.width());
        let rows = axis(kp.y, integral.height());
        if self.params.orientation == OrientationMethod::GradientSum {
            // Every row of the mask sums to zero (each wavelet's rows do), so subtracting the
            // row's first node is exact and leaves box sums, small non-negative integers.
            // Nodes are read and summed in one pass, row by row, in lattice order.
            let simd = simd::gradient_sum(
                integral.data(),
                integral.width(),
                integral.height(),
                &cols,
                &rows,
                &self.gradient_mask,
            );
            let (sx, sy) =
                simd.unwrap_or_else(|| gradient_sum(integral, &cols, &rows, &self.gradient_mask));
            if sx == 0.0 && sy == 0.0 {
                return 0.0;
            }
            let a = sy.atan2(sx) as f32;
            return if a < 0.0 { (a + TAU).min(TAU - f32::EPSILON * 4.0) } else { a };
        }
        let mut lattice = [[Corner::default(); N]; N];
        for (row, &(iv, fv)) in lattice.iter_mut().zip(&rows) {
            for (c, &(iu, fu)) in row.iter_mut().zip(&cols) {
                *c = Corner::from_cell(integral, iu, fu, iv, fv);
            }
        }
        samples.clear();
        for &(i, j, wgt) in &self.orientation_samples {
            // Stored offsets start at -radius; the lattice at -R = -(radius + HALF).
            let (c, r) = (i + HALF, j + HALF);
            let f = |dr: isize, dc: isize| {
                lattice[(r as isize + dr * HALF as isize) as usize]
                    [(c as isize + dc * HALF as isize) as usize]
            };
            // Wavelets of side 2 HALF lattice steps: right - left, bottom - top.
            let dx = Corner::combine(&[
                (f(1, 1), 1),
                (f(-1, 1), -1),
                (f(1, 0), -2),
                (f(-1, 0), 2),
                (f(1, -1), 1),
                (f(-1, -1), -1),
            ]);
            let dy = Corner::combine(&[
                (f(1, 1), 1),
                (f(1, -1), -1),
                (f(0, 1), -2),
                (f(0, -1), 2),
                (f(-1, 1), 1),
                (f(-1, -1), -1),
            ]);
            if dx != 0.0 || dy != 0.0 {
                let (dx, dy) = (dx * wgt, dy * wgt);
                samples.push((fast_atan2(dy, dx), dx, dy));
            }
        }
        dominant_direction(samples)
    }

    /// The descriptor of `kp` at orientation `angle` (§4.2).
    ///
    /// The Haar wavelets (side 2s) are taken in the keypoint's rotated frame: the window is
    /// covered by a 21x21 lattice of s x s cells (spacing s, rotated by `angle`), each cell's
    /// integral read from the integral image at its exact real-valued position, and each of the
    /// 20x20 samples is the wavelet made of the 2x2 cells around it. Bay et al. instead take
    /// axis-aligned wavelets at rounded positions and rotate the responses, which is cheaper
    /// but not sub-pixel-covariant (measured on the peers' 15 pairs: matching score 0.46 with
    /// Bay's rounding in both orientation and descriptor, 0.515 with exact orientation only,
    /// 0.554 with both exact, all with the sliding-window orientation and hard sub-region
    /// bins). [`DescriptorParams::exact_sampling`] `= false` rounds the cells.
    #[must_use]
    pub fn descriptor(&self, integral: &IntegralImage, kp: &Keypoint, angle: f32) -> Descriptor {
        if integral.width() == 0 || integral.height() == 0 {
            return Descriptor {
                values: [0.0; DESCRIPTOR_LEN],
                laplacian_positive: kp.laplacian_positive,
            };
        }
        let s = kp.scale;
        let (sin, cos) = angle.sin_cos();
        let half = s / 2.0;
        let mut cell = [[0.0f32; CELLS]; CELLS];
        if self.params.exact_sampling {
            exact_cells(integral, kp, s, sin, cos, half, &mut cell, false);
        } else {
            // Bay et al.: whole-pixel cells of side round(s) at rounded positions.
            let side = (s.round() as isize).max(1);
            for (b, row) in cell.iter_mut().enumerate() {
                let ov = (b as f32 - SAMPLES as f32 / 2.0) * s;
                for (a, c) in row.iter_mut().enumerate() {
                    let ou = (a as f32 - SAMPLES as f32 / 2.0) * s;
                    let cx = kp.x + cos * ou - sin * ov;
                    let cy = kp.y + sin * ou + cos * ov;
                    let x0 = (cx + 0.5 - side as f32 / 2.0).round() as isize;
                    let y0 = (cy + 0.5 - side as f32 / 2.0).round() as isize;
                    *c = integral.box_sum(x0, y0, x0 + side, y0 + side) as f32;
                }
            }
        }
        // The Gaussian and the sub-region weights are products of one-axis factors: each row
        // of samples is summed into four column bins first, then the rows into row bins.
        let mut sums = [[0.0f32; 4]; SUBREGIONS * SUBREGIONS];
        if let Some(dense) = &self.dense_bins {
            descriptor_sums(&cell, dense, &self.bins, &mut sums);
        } else {
            self.hard_sums(&cell, &mut sums);
        }
        let mut values = [0.0f32; DESCRIPTOR_LEN];
        for (chunk, sub) in values.chunks_exact_mut(4).zip(&sums) {
            chunk.copy_from_slice(sub);
        }
        let norm = values.iter().map(|v| v * v).sum::<f32>().sqrt();
        if norm > 0.0 {
            values.iter_mut().for_each(|v| *v /= norm);
        }
        Descriptor { values, laplacian_positive: kp.laplacian_positive }
    }

    /// The 4x4x4 sums of the 20x20 samples with hard or shared bins, entry by entry (the
    /// reference order of [`descriptor_sums`]).
    fn hard_sums(
        &self,
        cell: &[[f32; CELLS]; CELLS],
        sums: &mut [[f32; 4]; SUBREGIONS * SUBREGIONS],
    ) {
        for v in 0..SAMPLES {
            let mut row_bins = [[0.0f32; 4]; SUBREGIONS];
            for u in 0..SAMPLES {
                let (c00, c01) = (cell[v][u], cell[v][u + 1]);
                let (c10, c11) = (cell[v + 1][u], cell[v + 1][u + 1]);
                // Wavelets in the keypoint's frame: right minus left, lower minus upper.
                let rx = c01 + c11 - c00 - c10;
                let ry = c10 + c11 - c00 - c01;
                let r = [rx, rx.abs(), ry, ry.abs()];
                for &(b, wu) in &self.bins[u] {
                    // b < SUBREGIONS (a power of two): the mask only drops the bounds check.
                    for (acc, x) in row_bins[b & (SUBREGIONS - 1)].iter_mut().zip(r) {
                        *acc += wu * x;
                    }
                }
            }
            for &(bv, wv) in &self.bins[v] {
                for (bu, rb) in row_bins.iter().enumerate() {
                    let k = (bv & (SUBREGIONS - 1)) * SUBREGIONS + bu;
                    for (acc, x) in sums[k].iter_mut().zip(rb) {
                        *acc += wv * x;
                    }
                }
            }
        }
    }
}

/// The descriptor sums with soft bins ([`SurfDescriptor::hard_sums`] with the same bits):
/// per row of samples the four column bins accumulate every sample with the dense weights
/// (the zero weights add ±0 to sums that are never -0, which leaves them unchanged), then
/// the row goes to its two row bins. Runs the AVX2 build when available.
fn descriptor_sums(
    cell: &[[f32; CELLS]; CELLS],
    dense: &[[f32; 4 * SUBREGIONS]; SAMPLES],
    bins: &[[(usize, f32); 2]; SAMPLES],
    sums: &mut [[f32; 4]; SUBREGIONS * SUBREGIONS],
) {
    if !simd::descriptor_sums(cell, dense, bins, sums) {
        descriptor_sums_body(cell, dense, bins, sums);
    }
}

fn descriptor_sums_body(
    cell: &[[f32; CELLS]; CELLS],
    dense: &[[f32; 4 * SUBREGIONS]; SAMPLES],
    bins: &[[(usize, f32); 2]; SAMPLES],
    sums: &mut [[f32; 4]; SUBREGIONS * SUBREGIONS],
) {
    for v in 0..SAMPLES {
        let (top, bottom) = (&cell[v], &cell[v + 1]);
        // Wavelets in the keypoint's frame, as in `hard_sums`: (Σdx, Σ|dx|, Σdy, Σ|dy|).
        let mut r = [[0.0f32; 4]; SAMPLES];
        for (u, ru) in r.iter_mut().enumerate() {
            let (c00, c01, c10, c11) = (top[u], top[u + 1], bottom[u], bottom[u + 1]);
            let rx = c01 + c11 - c00 - c10;
            let ry = c10 + c11 - c00 - c01;
            *ru = [rx, rx.abs(), ry, ry.abs()];
        }
        let mut row_bins = [0.0f32; 4 * SUBREGIONS];
        for (w, ru) in dense.iter().zip(&r) {
            for (j, acc) in row_bins.iter_mut().enumerate() {
                *acc += w[j] * ru[j % 4];
            }
        }
        for &(bv, wv) in &bins[v] {
            let k = (bv & (SUBREGIONS - 1)) * SUBREGIONS;
            for (acc, x) in sums[k..k + SUBREGIONS].as_flattened_mut().iter_mut().zip(&row_bins) {
                *acc += wv * x;
            }
        }
    }
}

/// The orientation's gradient sum on the 17x17 lattice at `cols` x `rows` (each row's nodes
/// less its first, weighted by `mask`, summed in lattice order); the portable reference of
/// `simd::gradient_sum`.
fn gradient_sum(
    integral: &IntegralImage,
    cols: &[(usize, f32); LATTICE],
    rows: &[(usize, f32); LATTICE],
    mask: &[[[f64; 2]; LATTICE]; LATTICE],
) -> (f64, f64) {
    let (mut sx, mut sy) = (0.0f64, 0.0f64);
    let term = |c: Corner, base: u32, m: &[f64; 2], sx: &mut f64, sy: &mut f64| {
        let v = f64::from(c.base.wrapping_sub(base)) + f64::from(c.frac);
        *sx += m[0] * v;
        *sy += m[1] * v;
    };
    for (&(iv, fv), mask) in rows.iter().zip(mask.iter()) {
        let first = Corner::from_cell(integral, cols[0].0, cols[0].1, iv, fv);
        let base = first.base;
        term(first, base, &mask[0], &mut sx, &mut sy);
        for (&(iu, fu), m) in cols[1..].iter().zip(&mask[1..]) {
            let c = Corner::from_cell(integral, iu, fu, iv, fv);
            term(c, base, m, &mut sx, &mut sy);
        }
    }
    (sx, sy)
}

/// Cells of the descriptor lattice (per side).
const CELLS: usize = SAMPLES + 1;
/// Box edges of one row of cells along one axis: the low edges, then the high ones.
const EDGES: usize = 2 * CELLS;

/// [`Corner::axis`] on each of `edges`, the index scaled by `scale` (1 for columns, the
/// table stride for rows): a loop the compiler vectorises.
#[inline(always)]
fn axis_batch<const N: usize>(
    edges: &[f32; N],
    n: usize,
    scale: usize,
    index: &mut [usize; N],
    frac: &mut [f32; N],
) {
    if n >= 1 << 23 || u32::try_from(scale).is_err() {
        // Beyond the exact range of the bit trick below (no such frames in practice).
        for ((&e, o), f) in edges.iter().zip(index.iter_mut()).zip(frac.iter_mut()) {
            let (k, fr) = Corner::axis(e, n);
            *o = k * scale;
            *f = fr;
        }
        return;
    }
    let nf = n as f32;
    let last = (n - 1) as i32;
    let mut ints = [0i32; N];
    for ((e, i), f) in edges.iter().zip(ints.iter_mut()).zip(frac.iter_mut()) {
        // Exactly `Corner::axis`: `e + 0.5` is never -0, so the comparisons equal max/min
        // (NaN included: it becomes 0).
        let u = e + 0.5;
        let u = if u > 0.0 { u } else { 0.0 };
        let u = if u < nf { u } else { nf };
        // Truncation of 0 <= u < 2^23 without the (scalar) saturating cast: u + 2^23 is u
        // rounded to an integer, exactly, in the low mantissa bits; one less when that
        // rounded up.
        let t = u + MAGIC;
        let k = (t.to_bits() as i32 - MAGIC_BITS) - i32::from(t - MAGIC > u);
        let k = if k < last { k } else { last };
        *i = k;
        *f = u - k as f32;
    }
    // 0 <= k < 2^23 and scale < 2^32: a 32 x 32 -> 64-bit product (vectorises on SSE2).
    let scale = u64::from(scale as u32);
    for (o, &k) in index.iter_mut().zip(&ints) {
        *o = (u64::from(k as u32) * scale) as usize;
    }
}

/// 2^23: `u + MAGIC` rounds `0 <= u < 2^23` to an integer.
const MAGIC: f32 = 8_388_608.0;
/// The bits of [`MAGIC`].
const MAGIC_BITS: i32 = 0x4B00_0000;

/// A box corner at table index `k` with fractions `fu`, `fv`: the entry `T[k]` and the
/// bilinear increment over it (see [`Corner`]); the one scalar corner read of the crate.
#[inline(always)]
pub(super) fn corner_at(d: &[u32], stride: usize, k: usize, fu: f32, fv: f32) -> (u32, f32) {
    // The far corner first: its bounds check is the one that fails, if any.
    let e = d[k + stride + 1];
    let (a, b, c) = (d[k], d[k + 1], d[k + stride]);
    let db = b.wrapping_sub(a) as i32 as f32;
    let dc = c.wrapping_sub(a) as i32 as f32;
    let de = e.wrapping_sub(c).wrapping_sub(b.wrapping_sub(a)) as i32 as f32;
    (a, fu * db + fv * dc + fu * fv * de)
}

/// The 21x21 exact (bilinear integral-image) cells of the descriptor window, as the loop of
/// [`SurfDescriptor::descriptor`] computed them one by one: same operations in the same
/// order, batched by stage per row of cells (positions, axis interpolations, corners).
#[allow(clippy::too_many_arguments)]
fn exact_cells(
    integral: &IntegralImage,
    kp: &Keypoint,
    s: f32,
    sin: f32,
    cos: f32,
    half: f32,
    cell: &mut [[f32; CELLS]; CELLS],
    force_portable: bool,
) {
    let (w, h) = (integral.width(), integral.height());
    let stride = integral.stride();
    let d = integral.data();
    if !force_portable {
        let lattice =
            simd::CellLattice { data: d, width: w, height: h, x: kp.x, y: kp.y, s, sin, cos, half };
        if simd::exact_cells(&lattice, cell) {
            return;
        }
    }
    let off: [f32; CELLS] = std::array::from_fn(|a| (a as f32 - SAMPLES as f32 / 2.0) * s);
    // cx = kp.x + cos ou - sin ov, cy = kp.y + sin ou + cos ov, evaluated left to right.
    let px: [f32; CELLS] = std::array::from_fn(|a| kp.x + cos * off[a]);
    let py: [f32; CELLS] = std::array::from_fn(|a| kp.y + sin * off[a]);
    // Every row overwrites all of these: initialised once per point.
    let mut ex = [0.0f32; EDGES];
    let mut ey = [0.0f32; EDGES];
    let mut ix = [0usize; EDGES];
    let mut fx = [0.0f32; EDGES];
    let mut iy = [0usize; EDGES];
    let mut fy = [0.0f32; EDGES];
    for (row, &ov) in cell.iter_mut().zip(&off) {
        let (sv, cv) = (sin * ov, cos * ov);
        {
            let (ex0, ex1) = ex.split_at_mut(CELLS);
            let (ey0, ey1) = ey.split_at_mut(CELLS);
            for ((((e0, e1), f0), f1), (&qx, &qy)) in ex0
                .iter_mut()
                .zip(ex1.iter_mut())
                .zip(ey0.iter_mut())
                .zip(ey1.iter_mut())
                .zip(px.iter().zip(&py))
            {
                let cx = qx - sv;
                let cy = qy + cv;
                *e0 = cx - half;
                *e1 = cx + half;
                *f0 = cy - half;
                *f1 = cy + half;
            }
        }
        axis_batch(&ex, w, 1, &mut ix, &mut fx);
        axis_batch(&ey, h, stride, &mut iy, &mut fy);
        // The four corners of each cell, combined as `Corner::combine` with weights
        // +1, -1, -1, +1.
        for (a, out) in row.iter_mut().enumerate() {
            let (x0, x1, u0, u1) = (ix[a], ix[CELLS + a], fx[a], fx[CELLS + a]);
            let (y0, y1, v0, v1) = (iy[a], iy[CELLS + a], fy[a], fy[CELLS + a]);
            let (b11, f11) = corner_at(d, stride, y1 + x1, u1, v1);
            let (b01, f01) = corner_at(d, stride, y1 + x0, u0, v1);
            let (b10, f10) = corner_at(d, stride, y0 + x1, u1, v0);
            let (b00, f00) = corner_at(d, stride, y0 + x0, u0, v0);
            let base = b11.wrapping_sub(b01).wrapping_sub(b10).wrapping_add(b00);
            let frac = 0.0 + f11 - f01 - f10 + f00;
            *out = base as i32 as f32 + frac;
        }
    }
}

/// Offset of descriptor sample `u` (0..20) from the keypoint, in units of `s`.
#[inline]
fn sample_offset(u: usize) -> f32 {
    u as f32 - (SAMPLES as f32 - 1.0) / 2.0
}

/// The integral table at a real-valued position, split into the table entry at the cell's
/// top-left node (`base`, exact) and the bilinear increment over it (`frac`, small): box sums
/// of nearby corners then cancel the large bases exactly in integer arithmetic and keep `f32`
/// precision for the fractions (the raw entries reach 2^26 on a 512x512 frame, beyond `f32`'s
/// 24-bit mantissa).
#[derive(Debug, Clone, Copy, Default)]
struct Corner {
    base: u32,
    frac: f32,
}

impl Corner {
    /// Table cell index and fraction along one axis of length `n >= 1` for the pixel-edge
    /// position `e` (pixel-centre coordinates: the edge left of column `k` is at `k - 0.5`),
    /// clamped to the image so area outside counts as 0. Bilinear interpolation of the table
    /// is exact for the piecewise-constant image.
    #[inline]
    fn axis(e: f32, n: usize) -> (usize, f32) {
        let u = (e + 0.5).max(0.0).min(n as f32);
        // Truncation is floor here (u >= 0); NaN becomes 0. Through i32, which is one
        // instruction (a float to usize cast is several); frames are far below 2^31 px.
        let i = (u as i32 as usize).min(n - 1);
        (i, u - i as f32)
    }

    #[inline]
    fn from_cell(integral: &IntegralImage, iu: usize, fu: f32, iv: usize, fv: f32) -> Self {
        let stride = integral.stride();
        let (base, frac) = corner_at(integral.data(), stride, iv * stride + iu, fu, fv);
        Self { base, frac }
    }

    /// `sum(weight * value)` over corners whose weights sum to zero (a box or a wavelet): the
    /// bases cancel to a small exact integer.
    #[inline]
    fn combine(terms: &[(Corner, i32)]) -> f32 {
        let mut base = 0u32;
        let mut frac = 0.0f32;
        for &(c, wgt) in terms {
            base = base.wrapping_add(c.base.wrapping_mul(wgt as u32));
            frac += wgt as f32 * c.frac;
        }
        base as i32 as f32 + frac
    }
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
            let (_, dx, dy) = samples[if end < n { end } else { end - n }];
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
            + t2 * (0.193_543_46 + t2 * (-0.116_432_87 + t2 * (0.052_653_32 - t2 * 0.011_721_2))));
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
    fn batched_axis_equals_corner_axis_bit_for_bit() {
        let mut es: Vec<f32> = (-600..=600).map(|k| k as f32 / 37.0).collect();
        es.extend([-0.5, -0.0, 0.0, 0.5, 6.5, 4.5, 6.499_999, f32::NAN, 1e30, -1e30]);
        es.extend([f32::INFINITY, f32::NEG_INFINITY, 3.5 - f32::EPSILON * 4.0, 2.500_001]);
        for n in [1usize, 5, 7, 512] {
            for chunk in es.chunks(EDGES) {
                let mut e = [0.0f32; EDGES];
                e[..chunk.len()].copy_from_slice(chunk);
                let (mut idx, mut frac) = ([0usize; EDGES], [0.0f32; EDGES]);
                axis_batch(&e, n, 3, &mut idx, &mut frac);
                for k in 0..EDGES {
                    let (i, f) = Corner::axis(e[k], n);
                    assert_eq!((idx[k], frac[k].to_bits()), (3 * i, f.to_bits()), "{} {n}", e[k]);
                }
            }
        }
    }

    /// A noise texture and its table (tests of the vector kernels).
    fn noise_table(w: u32, h: u32, seed: u64) -> IntegralImage {
        let mut rng = crate::surf::xorshift(seed | 1);
        let img = image::GrayImage::from_fn(w, h, |_, _| {
            let state = rng();
            image::Luma([(state >> 56) as u8])
        });
        IntegralImage::from_gray(&img)
    }

    #[test]
    fn vector_descriptor_sums_equal_the_reference_sums_bit_for_bit() {
        let d = SurfDescriptor::new(DescriptorParams::default()).expect("valid parameters");
        let dense = d.dense_bins.as_ref().expect("soft bins by default");
        let mut rng = crate::surf::xorshift(0x2545_f491_4f6c_dd1du64);
        for round in 0..200 {
            let cell: [[f32; CELLS]; CELLS] = std::array::from_fn(|_| {
                std::array::from_fn(|_| {
                    let state = rng();
                    // Signed values of mixed magnitude, with exact zeros and -0.0.
                    match state % 9 {
                        0 => 0.0,
                        1 => -0.0,
                        k => (state >> 40) as f32 * if k % 2 == 0 { 1e-3 } else { -7.5 },
                    }
                })
            });
            let mut reference = [[0.0f32; 4]; SUBREGIONS * SUBREGIONS];
            d.hard_sums(&cell, &mut reference);
            let mut body = [[0.0f32; 4]; SUBREGIONS * SUBREGIONS];
            descriptor_sums_body(&cell, dense, &d.bins, &mut body);
            let bits = |s: &[[f32; 4]; 16]| {
                s.as_flattened().iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            };
            assert_eq!(bits(&body), bits(&reference), "round {round}");
            let mut vector = [[0.0f32; 4]; SUBREGIONS * SUBREGIONS];
            if simd::descriptor_sums(&cell, dense, &d.bins, &mut vector) {
                assert_eq!(bits(&vector), bits(&reference), "round {round}");
            }
        }
    }

    #[test]
    fn vector_cells_equal_the_portable_cells_bit_for_bit() {
        // Points inside, across the border and outside, at many scales and angles; on a CPU
        // without AVX2 both runs take the portable path.
        let table = noise_table(67, 45, 0x9e37_79b9_7f4a_7c15);
        let mut rng = crate::surf::xorshift(0x2545_f491_4f6c_dd1du64);
        let mut next = || {
            let state = rng();
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for _ in 0..400 {
            let kp = Keypoint {
                x: next() * 100.0 - 16.0,
                y: next() * 80.0 - 16.0,
                scale: 0.3 + next() * 5.0,
                response: 1.0,
                laplacian_positive: true,
                angle: None,
                octave: 0,
            };
            let (sin, cos) = (next() * TAU).sin_cos();
            let s = kp.scale;
            let (mut fast, mut portable) = ([[0.0f32; CELLS]; CELLS], [[0.0f32; CELLS]; CELLS]);
            exact_cells(&table, &kp, s, sin, cos, s / 2.0, &mut fast, false);
            exact_cells(&table, &kp, s, sin, cos, s / 2.0, &mut portable, true);
            for (a, b) in fast.iter().flatten().zip(portable.iter().flatten()) {
                assert_eq!(a.to_bits(), b.to_bits(), "{kp:?}");
            }
        }
    }

    #[test]
    fn vector_gradient_sums_equal_the_portable_sums_bit_for_bit() {
        let table = noise_table(61, 53, 0x2545_f491_4f6c_dd1d);
        let surf = SurfDescriptor::new(DescriptorParams::default()).expect("valid parameters");
        let mut rng = crate::surf::xorshift(0x9e37_79b9_7f4a_7c15u64);
        let mut next = || {
            let state = rng();
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for _ in 0..300 {
            let (x, y, step) = (next() * 90.0 - 15.0, next() * 80.0 - 15.0, 0.3 + next() * 4.0);
            let axis = |centre: f32, n: usize| -> [(usize, f32); LATTICE] {
                std::array::from_fn(|k| {
                    Corner::axis(centre + (k as f32 - LATTICE_R as f32) * step, n)
                })
            };
            let (cols, rows) = (axis(x, table.width()), axis(y, table.height()));
            let want = gradient_sum(&table, &cols, &rows, &surf.gradient_mask);
            let got = simd::gradient_sum(
                table.data(),
                table.width(),
                table.height(),
                &cols,
                &rows,
                &surf.gradient_mask,
            );
            if let Some(got) = got {
                assert_eq!(
                    (got.0.to_bits(), got.1.to_bits()),
                    (want.0.to_bits(), want.1.to_bits())
                );
            }
        }
    }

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
        let mut s: Vec<(f32, f32, f32)> =
            [deg(170.0), deg(-170.0), 0.0].iter().map(|&a| (a, a.cos(), a.sin())).collect();
        let a = dominant_direction(&mut s);
        assert!((a - PI).abs() < 1e-4, "{a}");
    }
}
