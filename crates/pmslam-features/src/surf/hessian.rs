//! Fast-Hessian detection (Bay et al., CVIU 2008, §3): box-filter approximations of the
//! second-order Gaussian derivatives evaluated on an integral image, their determinant over
//! a pyramid of filter sizes, 3x3x3 non-maximum suppression and quadratic interpolation.

use rayon::prelude::*;

use super::IntegralImage;
use crate::FeatureError;

/// Relative weight of the `Dxy` box response in the determinant (§3.2: `0.9`, which balances
/// the box filters against the Gaussian derivatives they approximate at `L = 9`).
pub const HESSIAN_DXY_WEIGHT: f32 = 0.9;
/// Side of the smallest box filter (approximates a Gaussian of sigma 1.2).
pub const BASE_FILTER_SIDE: usize = 9;
/// Gaussian sigma per unit of filter side: `sigma = 1.2 L / 9` (§3.3).
pub const SIGMA_PER_FILTER_SIDE: f32 = 1.2 / 9.0;
/// Filter sizes per octave (§3.3: 9, 15, 21, 27 in the first).
pub const LAYERS_PER_OCTAVE: usize = 4;
/// Most octaves accepted (the 8th octave's largest filter is already 1539 px wide).
pub const MAX_OCTAVES: usize = 8;

/// Tuning of [`FastHessian`]; validated by [`FastHessian::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct HessianParams {
    /// Number of octaves (1..=8). Octave `o` uses filter sides `3 (2^(o+1) (i+1) + 1)`,
    /// `i = 0..4` (9, 15, 21, 27; 15, 27, 39, 51; 27, 51, 75, 99; ...). Default 4.
    pub octaves: usize,
    /// Sampling step of the first octave in pixels (1..=8); it doubles per octave. Bay et al.
    /// use 2, OpenCV 1. Default 1.
    pub initial_step: usize,
    /// Minimum determinant response, in units of intensity scaled to `[0, 1]` and filter
    /// responses normalised by the filter area. OpenCV's `hessianThreshold` `t` (0..255
    /// intensities) is `t / 255^2` here, so 0.0004 ≈ OpenCV 26. Default 0.0002.
    pub threshold: f32,
    /// Keep only the strongest `N` points (by response) when set. Default `None`.
    pub max_points: Option<usize>,
    /// Reject a maximum whose interpolated offset exceeds this many samples in x, y or scale
    /// (`(0, 1]`; 0.5 is Lowe's rule, 1 OpenCV's). Default 1.
    pub max_offset: f32,
    /// How the scale is interpolated between the three filter sizes around a maximum.
    /// Default [`ScaleInterpolation::LogLog`].
    pub scale_interpolation: ScaleInterpolation,
    /// After the interpolation, refine each kept point's scale on the continuum of filter
    /// sizes (see [`FastHessian::detect`]). Default `true`.
    pub refine_scale: bool,
    /// Then refine its position on the continuous image plane at that scale (and, with
    /// `refine_scale`, its scale once more there). Default `true`.
    pub refine_position: bool,
}

/// Sub-scale interpolation rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ScaleInterpolation {
    /// Bay et al.: the scale offset of the 3-D quadratic fit, linear in filter size `L`.
    /// Filter sizes 40 % apart make it biased: up to +13 % on Gaussian blobs (measured with
    /// the closed-form box responses; see `tests/localisation.rs`), outside the 5 %.
    /// On the peers' 15 warped pairs it nevertheless matched best without
    /// [`HessianParams::refine_scale`] (matching score 0.668, against 0.658 for `LogFit` and
    /// 0.634 for `LogLog`).
    Linear,
    /// A parabola through `(ln L, ln det)` of the three layers (the response of a blob is
    /// close to a Gaussian in log scale), falling back to `(ln L, det)` when a neighbour's
    /// determinant is not positive: within ~1 % on the same blobs (the 5 % criterion).
    /// The x, y offsets still come from the 3-D fit.
    #[default]
    LogLog,
    /// The 3-D quadratic fit itself with its scale axis in `ln L` (the three filter sizes
    /// are unevenly spaced there: 9, 15, 21 are 0.51 and 0.34 apart), the scale offset read
    /// as `L = L_m exp(ds)`. Within 5 % on the same Gaussian blobs (`tests/localisation.rs`)
    /// and the most consistent across images: on the peers' 15 warped pairs the log-ratio of
    /// matched scales to the homography's has a spread of 0.114 against 0.120 (`Linear`) and
    /// 0.130 (`LogLog`); matching score 0.658 against `LogLog`'s 0.634 (one-to-one
    /// repeatability 0.758 against 0.762). With [`HessianParams::refine_scale`] (the
    /// default) the refinement decides the scale and the three rules end within 0.001 of
    /// each other (0.677-0.678); `LogLog` keeps the better repeatability there.
    LogFit,
}

impl Default for HessianParams {
    fn default() -> Self {
        Self {
            octaves: 4,
            initial_step: 1,
            threshold: 0.0002,
            max_points: None,
            max_offset: 1.0,
            scale_interpolation: ScaleInterpolation::LogLog,
            refine_scale: true,
            refine_position: true,
        }
    }
}

impl HessianParams {
    /// Checks every field's range.
    ///
    /// # Errors
    /// [`FeatureError::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FeatureError> {
        if !(1..=MAX_OCTAVES).contains(&self.octaves) {
            return Err(FeatureError::invalid("hessian.octaves", self.octaves, "must be in 1..=8"));
        }
        if !(1..=8).contains(&self.initial_step) {
            return Err(FeatureError::invalid(
                "hessian.initial_step",
                self.initial_step,
                "must be in 1..=8",
            ));
        }
        if !(self.threshold.is_finite() && self.threshold >= 0.0) {
            return Err(FeatureError::invalid(
                "hessian.threshold",
                self.threshold,
                "must be finite and >= 0",
            ));
        }
        if self.max_points == Some(0) {
            return Err(FeatureError::invalid("hessian.max_points", 0, "must be >= 1 when set"));
        }
        if !(self.max_offset > 0.0 && self.max_offset <= 1.0) {
            return Err(FeatureError::invalid(
                "hessian.max_offset",
                self.max_offset,
                "must be in (0, 1]",
            ));
        }
        Ok(())
    }
}

/// A SURF interest point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypoint {
    /// Column in pixels, `(0, 0)` = centre of the top-left pixel.
    pub x: f32,
    /// Row in pixels.
    pub y: f32,
    /// Gaussian sigma of the (interpolated) filter size: `1.2 L / 9`, pixels.
    pub scale: f32,
    /// Interpolated determinant of the Hessian (see [`HessianParams::threshold`] for units).
    pub response: f32,
    /// `true` when the trace `Dxx + Dyy` is positive (a dark blob on a bright surround).
    pub laplacian_positive: bool,
    /// Dominant orientation in radians, `[0, 2 pi)`; `None` before description or for U-SURF.
    pub angle: Option<f32>,
    /// Octave the point was found in.
    pub octave: u8,
}

/// One response layer, sampled every `step` pixels.
#[derive(Debug, Clone, Default)]
struct Layer {
    side: usize,
    step: usize,
    cols: usize,
    rows: usize,
    /// Image size the layer was last filled for (its zero border depends on it).
    image: (usize, usize),
    det: Vec<f32>,
}

/// A layer seen on an octave's sampling grid (`ratio` = octave step / layer step, so
/// octave-grid index `(i, j)` is pixel `(i, j) * octave step`).
#[derive(Debug, Clone, Copy)]
struct View<'a> {
    det: &'a [f32],
    /// Layer samples per octave-grid row (`ratio * layer columns`).
    row: usize,
    ratio: usize,
    side: usize,
}

impl<'a> View<'a> {
    fn new(layer: &'a Layer, octave_step: usize) -> Self {
        let ratio = octave_step / layer.step;
        Self { det: &layer.det, row: ratio * layer.cols, ratio, side: layer.side }
    }

    #[inline]
    fn at(&self, i: usize, j: usize) -> f32 {
        self.det[j * self.row + i * self.ratio]
    }
}

/// The Fast-Hessian detector with its reusable response layers.
///
/// Runs on the current rayon pool (independent layers, rows of each layer and of the
/// suppression in parallel); install a one-thread pool to run it single-threaded.
#[derive(Debug, Clone)]
pub struct FastHessian {
    params: HessianParams,
    layers: Vec<Layer>,
    /// Per octave, the integral table split by column phase for its step (unused at step 1).
    phases: Vec<PhaseTable>,
}

/// Filter side of layer `i` of octave `o`.
#[must_use]
pub fn filter_side(octave: usize, layer: usize) -> usize {
    3 * ((1 << (octave + 1)) * (layer + 1) + 1)
}

impl FastHessian {
    /// A detector with validated parameters.
    ///
    /// # Errors
    /// When a parameter is out of range (see [`HessianParams::validate`]).
    pub fn new(params: HessianParams) -> Result<Self, FeatureError> {
        params.validate()?;
        Ok(Self { params, layers: Vec::new(), phases: Vec::new() })
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &HessianParams {
        &self.params
    }

    /// Index into `self.layers` of layer `i` of octave `o` (shared filter sizes are computed
    /// once, at the finest step that needs them: octave `o`'s layers 0 and 1 are octave
    /// `o - 1`'s layers 1 and 3).
    fn layer_index(octave: usize, layer: usize) -> usize {
        match (octave, layer) {
            (0, i) => i,
            (o, 0) => Self::layer_index(o - 1, 1),
            (o, 1) => Self::layer_index(o - 1, 3),
            (o, i) => 4 + 2 * (o - 1) + (i - 2),
        }
    }

    /// Finds the interest points of the image behind `integral`, strongest first.
    pub fn detect(&mut self, integral: &IntegralImage) -> Vec<Keypoint> {
        super::on_pool(|| self.detect_in_pool(integral))
    }

    fn detect_in_pool(&mut self, integral: &IntegralImage) -> Vec<Keypoint> {
        let (w, h) = (integral.width(), integral.height());
        // Smaller than the first filter (or empty): nothing to evaluate.
        if w < BASE_FILTER_SIDE + 2 || h < BASE_FILTER_SIDE + 2 {
            return Vec::new();
        }
        let mut points = strongest(self.layers_and_maxima(integral), self.params.max_points);
        let (scale, position) = (self.params.refine_scale, self.params.refine_position);
        if (scale || position) && super::simd::avx2() {
            // The same per-point steps, their determinants computed in lanes across points.
            points
                .par_chunks_mut(BATCH)
                .with_max_len(super::task_len(4))
                .for_each(|chunk| refine_batch(integral, chunk, scale, position));
            return points;
        }
        // The portable steps, point by point (tasks of at most 32 points, as the batches).
        let task = super::task_len(BATCH * 4);
        if self.params.refine_scale {
            points
                .par_iter_mut()
                .with_max_len(task)
                .for_each(|p| p.scale = refined_scale(integral, p));
        }
        if self.params.refine_position {
            points.par_iter_mut().with_max_len(task).for_each(|p| {
                refine_position(integral, p);
                if self.params.refine_scale {
                    // Once more at the refined position.
                    p.scale = refined_scale(integral, p);
                }
            });
        }
        points
    }

    /// Fills the layers and returns the interpolated maxima, octave by octave (each in row
    /// order). Independent work runs side by side: the first octave's layers with the phase
    /// tables of the others, its suppression with their layers, then the remaining
    /// suppressions.
    fn layers_and_maxima(&mut self, integral: &IntegralImage) -> Vec<Keypoint> {
        let octaves = self.params.octaves;
        self.prepare_layers(integral);
        self.phases.resize_with(octaves, PhaseTable::default);
        let avx2 = super::simd::avx2();
        let initial_step = self.params.initial_step;
        if initial_step > 1 {
            // The first octave's layers need their table first.
            self.phases[0].build(integral, initial_step);
        }
        let (first, rest) = self.layers.split_at_mut(LAYERS_PER_OCTAVE);
        let (first_table, phases) = self.phases.split_at_mut(1);
        let first_table = (initial_step > 1).then_some(&first_table[0]);
        rayon::join(
            || {
                first
                    .par_iter_mut()
                    .for_each(|layer| fill_layer(layer, integral, first_table, avx2))
            },
            || {
                // Octaves past the first: steps of 2 and more.
                phases
                    .par_iter_mut()
                    .enumerate()
                    .for_each(|(k, table)| table.build(integral, initial_step << (k + 1)));
            },
        );
        let phases = &self.phases;
        let params = &self.params;
        let (first, rest) = (&*first, rest);
        // The layers past the first octave's, by octave: two each.
        let (first_points, ()) = rayon::join(
            || suppress_octave(params, integral, 0, Self::octave_layers(first, &[], 0)),
            || {
                rest.par_chunks_mut(2).enumerate().for_each(|(k, pair)| {
                    // Octave k + 1: step 2 and more, always split.
                    let phases = Some(&phases[k + 1]);
                    pair.par_iter_mut().for_each(|layer| fill_layer(layer, integral, phases, avx2));
                });
            },
        );
        let rest = &*rest;
        let later: Vec<Vec<Keypoint>> = (1..octaves)
            .into_par_iter()
            .map(|o| suppress_octave(params, integral, o, Self::octave_layers(first, rest, o)))
            .collect();
        let mut points = first_points;
        points.extend(later.into_iter().flatten());
        points
    }

    /// The four layers of `octave` from the first octave's (`first`) and the later ones
    /// (`rest`, as in `self.layers`).
    fn octave_layers<'a>(first: &'a [Layer], rest: &'a [Layer], octave: usize) -> [&'a Layer; 4] {
        std::array::from_fn(|i| {
            let k = Self::layer_index(octave, i);
            if k < LAYERS_PER_OCTAVE { &first[k] } else { &rest[k - LAYERS_PER_OCTAVE] }
        })
    }

    /// Sets each layer's geometry for this image; a layer whose geometry changed is cleared
    /// (`fill_layer` writes the same interior for the same geometry, so the zero border left
    /// from the last frame is still valid: clearing the whole layer, a serial memset, is only
    /// needed when the geometry changes).
    fn prepare_layers(&mut self, integral: &IntegralImage) {
        let (w, h) = (integral.width(), integral.height());
        let n_layers = LAYERS_PER_OCTAVE + 2 * (self.params.octaves - 1);
        self.layers.resize_with(n_layers, Layer::default);
        for octave in 0..self.params.octaves {
            let step = self.params.initial_step << octave;
            let first_new = if octave == 0 { 0 } else { 2 };
            for i in first_new..LAYERS_PER_OCTAVE {
                let layer = &mut self.layers[Self::layer_index(octave, i)];
                let side = filter_side(octave, i);
                let (cols, rows) = ((w - 1) / step + 1, (h - 1) / step + 1);
                let same = layer.side == side
                    && layer.step == step
                    && layer.image == (w, h)
                    && layer.det.len() == cols * rows;
                if !same {
                    layer.side = side;
                    layer.step = step;
                    layer.cols = cols;
                    layer.rows = rows;
                    layer.image = (w, h);
                    layer.det.clear();
                    layer.det.resize(cols * rows, 0.0);
                }
            }
        }
    }

    /// Fills every layer (as [`FastHessian::detect`] does before the suppression).
    #[cfg(test)]
    fn compute_layers(&mut self, integral: &IntegralImage) {
        let _ = self.layers_and_maxima(integral);
    }
}

/// `points` ordered strongest first (by response; equal responses in their order in
/// `points`, as a stable sort), cut to the first `max_points` when set. Sorts (response,
/// index) keys, after selecting the strongest `max_points` of them.
fn strongest(points: Vec<Keypoint>, max_points: Option<usize>) -> Vec<Keypoint> {
    let mut keys: Vec<(f32, usize)> = points.iter().map(|p| p.response).zip(0..).collect();
    // Stronger first, then earlier: a total order, so the selected set is the stable sort's.
    let order = |a: &(f32, usize), b: &(f32, usize)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
    if let Some(n) = max_points.filter(|&n| n < keys.len()) {
        keys.select_nth_unstable_by(n, order);
        keys.truncate(n);
    }
    keys.sort_unstable_by(order);
    keys.iter().map(|&(_, k)| points[k]).collect()
}

/// The interpolated maxima of one octave (its four layers in `layers`), in row order.
fn suppress_octave(
    params: &HessianParams,
    integral: &IntegralImage,
    octave: usize,
    layers: [&Layer; 4],
) -> Vec<Keypoint> {
    let step = params.initial_step << octave;
    let Some((x, y)) = suppression_range(integral, step, layers[3].side) else {
        return Vec::new();
    };
    let views: [View<'_>; 4] = layers.map(|l| View::new(l, step));
    let ctx = Context::new(params, integral, octave);
    let threshold = params.threshold;
    if super::simd::avx2() && views.iter().all(|v| v.ratio == 1 || v.ratio == 2) {
        return maxima_in_bands(&ctx, &views, x, y, threshold);
    }
    maxima_by_rows(&ctx, &views, x, y, threshold)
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
fn maxima_by_rows(
    ctx: &Context<'_>,
    views: &[View<'_>; 4],
    (lo, hi_x): (usize, usize),
    (lo_y, hi_y): (usize, usize),
    threshold: f32,
) -> Vec<Keypoint> {
    // A half-open range: rayon's inclusive ranges are not indexed, so they take no task bound.
    (lo_y..hi_y + 1)
        .into_par_iter()
        .with_max_len(super::task_len(4))
        .flat_map_iter(|j| {
            let mut row_points = Vec::new();
            let mut maxima = Vec::new();
            for m in 1..=2 {
                let rows = Neighbourhood::new(views, m, j);
                maxima.clear();
                maxima.extend((lo..=hi_x).filter(|&i| {
                    let v = rows.centre(i);
                    v > threshold && rows.is_maximum(i, v)
                }));
                row_points.extend(maxima.iter().filter_map(|&i| interpolate(ctx, views, m, i, j)));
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
/// the same order as [`maxima_by_rows`] (the layers are finite: see `simd::hmax_row`).
fn maxima_in_bands(
    ctx: &Context<'_>,
    views: &[View<'_>; 4],
    (lo, hi_x): (usize, usize),
    (lo_y, hi_y): (usize, usize),
    threshold: f32,
) -> Vec<Keypoint> {
    let width = hi_x + 1;
    let bands = (hi_y - lo_y + 1).div_ceil(BAND);
    // Row `r` of layer `l` from its octave-grid start.
    let row = |l: usize, r: usize| &views[l].det[r * views[l].row..];
    (0..bands)
        .into_par_iter()
        .with_max_len(super::task_len(1))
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
                super::simd::hmax_row(row(l, r), views[l].ratio, lo, hi_x, &mut h[slot(l, r)]);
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
                for m in 1..=2 {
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
                    super::simd::row_maxima_hmax(
                        row(m, j),
                        views[m].ratio,
                        &around,
                        (lo, hi_x),
                        threshold,
                        &mut maxima,
                    );
                    points.extend(maxima.iter().filter_map(|&i| interpolate(ctx, views, m, i, j)));
                }
            }
            points
        })
        .collect()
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

/// What the interpolation needs besides the neighbourhood.
#[derive(Debug, Clone, Copy)]
struct Context<'a> {
    integral: &'a IntegralImage,
    step: usize,
    side_step: usize,
    octave: usize,
    max_offset: f32,
    rule: ScaleInterpolation,
}

impl<'a> Context<'a> {
    fn new(params: &HessianParams, integral: &'a IntegralImage, octave: usize) -> Self {
        Self {
            integral,
            step: params.initial_step << octave,
            side_step: filter_side(octave, 1) - filter_side(octave, 0),
            octave,
            max_offset: params.max_offset,
            rule: params.scale_interpolation,
        }
    }
}

/// Fits a 3-D quadratic to the 3x3x3 neighbourhood (Brown & Lowe 2002, as Bay et al. §3.3)
/// and returns the refined point, or `None` when the fit is degenerate or the offset exceeds
/// `max_offset` samples.
fn interpolate(
    ctx: &Context<'_>,
    views: &[View<'_>; 4],
    m: usize,
    i: usize,
    j: usize,
) -> Option<Keypoint> {
    let v = |l: usize, di: isize, dj: isize| -> f64 {
        f64::from(views[l].at((i as isize + di) as usize, (j as isize + dj) as usize))
    };
    let c = v(m, 0, 0);
    let gx = (v(m, 1, 0) - v(m, -1, 0)) / 2.0;
    let gy = (v(m, 0, 1) - v(m, 0, -1)) / 2.0;
    let hxx = v(m, 1, 0) + v(m, -1, 0) - 2.0 * c;
    let hyy = v(m, 0, 1) + v(m, 0, -1) - 2.0 * c;
    let hxy = (v(m, 1, 1) - v(m, -1, 1) - v(m, 1, -1) + v(m, -1, -1)) / 4.0;
    let (fa, fb) = (v(m - 1, 0, 0) - c, v(m + 1, 0, 0) - c);
    let sxs = v(m + 1, 1, 0) - v(m + 1, -1, 0) - v(m - 1, 1, 0) + v(m - 1, -1, 0);
    let sys = v(m + 1, 0, 1) - v(m + 1, 0, -1) - v(m - 1, 0, 1) + v(m - 1, 0, -1);
    // The 3-D fit with the layers below and above at scale coordinates -a and +b: one layer
    // each (sample units) or, for `LogFit`, their distances in ln L. On the scale axis the
    // parabola through (-a, f_a), (0, c), (b, f_b): with a = b = 1, the central differences.
    // Returns (dx, dy, ds, gs); `None` when degenerate.
    let fit = |a: f64, b: f64| -> Option<(f64, f64, f64, f64)> {
        let hss = 2.0 * (a * fb + b * fa) / (a * b * (a + b));
        let gs = (fb - hss * b * b / 2.0) / b;
        let hxs = sxs / (2.0 * (a + b));
        let hys = sys / (2.0 * (a + b));
        // Solve H d = -g by Cramer's rule (H symmetric).
        let det = hxx * (hyy * hss - hys * hys) - hxy * (hxy * hss - hys * hxs)
            + hxs * (hxy * hys - hyy * hxs);
        if !det.is_finite() || det.abs() < f64::MIN_POSITIVE {
            return None;
        }
        let (bx, by, bs) = (-gx, -gy, -gs);
        let dx = (bx * (hyy * hss - hys * hys) - hxy * (by * hss - hys * bs)
            + hxs * (by * hys - hyy * bs))
            / det;
        let dy = (hxx * (by * hss - hys * bs) - bx * (hxy * hss - hys * hxs)
            + hxs * (hxy * bs - by * hxs))
            / det;
        let ds = (hxx * (hyy * bs - by * hys) - hxy * (hxy * bs - by * hxs)
            + bx * (hxy * hys - hyy * hxs))
            / det;
        Some((dx, dy, ds, gs))
    };
    let (dx, dy, ds, gs, ds_layers) = match ctx.rule {
        ScaleInterpolation::Linear | ScaleInterpolation::LogLog => {
            let (dx, dy, ds, gs) = fit(1.0, 1.0)?;
            (dx, dy, ds, gs, ds)
        }
        ScaleInterpolation::LogFit => {
            let side_ln = |l: usize| (views[l].side as f64).ln();
            let (a, b) = (side_ln(m) - side_ln(m - 1), side_ln(m + 1) - side_ln(m));
            let (dx, dy, ds, gs) = fit(a, b)?;
            let ds_layers = if ds >= 0.0 { ds / b } else { ds / a };
            (dx, dy, ds, gs, ds_layers)
        }
    };
    let lim = f64::from(ctx.max_offset);
    if !(dx.abs() <= lim && dy.abs() <= lim && ds_layers.abs() <= lim) {
        return None;
    }
    let response = c + 0.5 * (gx * dx + gy * dy + gs * ds);
    let side = match ctx.rule {
        ScaleInterpolation::Linear => views[m].side as f64 + ds * ctx.side_step as f64,
        ScaleInterpolation::LogLog => {
            let xs = [m - 1, m, m + 1].map(|l| (views[l].side as f64).ln());
            let vs = [v(m - 1, 0, 0), c, v(m + 1, 0, 0)];
            let ys = if vs.iter().all(|&d| d > 0.0) { vs.map(f64::ln) } else { vs };
            parabola_vertex(xs, ys).map_or(views[m].side as f64, f64::exp)
        }
        ScaleInterpolation::LogFit => views[m].side as f64 * ds.exp(),
    };
    let (x, y, step) = (i * ctx.step, j * ctx.step, ctx.step as f64);
    Some(Keypoint {
        x: (x as f64 + dx * step) as f32,
        y: (y as f64 + dy * step) as f32,
        scale: (f64::from(SIGMA_PER_FILTER_SIDE) * side) as f32,
        response: response as f32,
        laplacian_positive: trace(ctx.integral, views[m].side, x, y) > 0,
        angle: None,
        octave: ctx.octave as u8,
    })
}

/// Area-normalised determinant of Bay et al.'s box-filter Hessian of real-valued side `side`
/// (lobes `side / 3` wide, `2 side / 3 - 1` long, the `Dxy` quadrants one pixel apart, as the
/// discrete filters) centred on the real-valued point `(x, y)`, from real-valued box sums.
/// At odd lobe widths and whole-pixel centres it is the detector's layer value.
fn det_at(integral: &IntegralImage, x: f64, y: f64, side: f64) -> f64 {
    let offsets = filter_offsets(side);
    let (xs, ys) = integral.axes(&offsets.map(|o| x + o), &offsets.map(|o| y + o));
    det_from_nodes(integral, &xs, &ys, side)
}

/// Edge offsets from the centre shared by the boxes of [`det_at`]: -half, -mid, -long,
/// -0.5 - l, -0.5, and their mirrors; one axis lookup each.
fn filter_offsets(side: f64) -> [f64; 10] {
    let l = side / 3.0;
    let (half, mid, long) = (side / 2.0, l / 2.0, l - 0.5);
    [-half, -mid, -long, -0.5 - l, -0.5, 0.5, 0.5 + l, long, mid, half]
}

/// [`det_at`] from the axis lookups of the centre plus [`filter_offsets`].
fn det_from_nodes(
    integral: &IntegralImage,
    xs: &[(usize, f64); 10],
    ys: &[(usize, f64); 10],
    side: f64,
) -> f64 {
    #[inline(always)]
    fn boxed(
        integral: &IntegralImage,
        xs: &[(usize, f64); 10],
        ys: &[(usize, f64); 10],
        (x0, y0, x1, y1): (usize, usize, usize, usize),
    ) -> f64 {
        integral.box_at_nodes(xs[x0], ys[y0], xs[x1], ys[y1])
    }
    let b = |x0: usize, y0: usize, x1: usize, y1: usize| boxed(integral, xs, ys, (x0, y0, x1, y1));
    // Indices into `offsets`.
    const HALF: (usize, usize) = (0, 9);
    const MID: (usize, usize) = (1, 8);
    const LONG: (usize, usize) = (2, 7);
    const OUT_L: usize = 3;
    const IN_L: usize = 4;
    const IN_R: usize = 5;
    const OUT_R: usize = 6;
    let dxx = b(HALF.0, LONG.0, HALF.1, LONG.1) - 3.0 * b(MID.0, LONG.0, MID.1, LONG.1);
    let dyy = b(LONG.0, HALF.0, LONG.1, HALF.1) - 3.0 * b(LONG.0, MID.0, LONG.1, MID.1);
    let dxy =
        b(OUT_L, OUT_L, IN_L, IN_L) - b(IN_R, OUT_L, OUT_R, IN_L) - b(OUT_L, IN_R, IN_L, OUT_R)
            + b(IN_R, IN_R, OUT_R, OUT_R);
    let norm = 1.0 / (255.0 * side * side);
    let w = f64::from(HESSIAN_DXY_WEIGHT);
    (dxx * norm) * (dyy * norm) - (w * dxy * norm).powi(2)
}

/// Samples each side of the interpolated size in [`refined_scale`].
const REFINE_SAMPLES: i32 = 4;
/// Ratio of successive filter sizes in [`refined_scale`].
const REFINE_RATIO: f64 = 1.12;

/// The scale of `p` refined on the continuum of filter sizes: the determinant at the point is
/// sampled at sizes `L r^k` (`L` the interpolated size, `r = 1.12`, `k = -4..=4`), and a
/// least-squares parabola (in `ln L`) through the strongest sample and two on each side gives
/// the scale. The interpolated scale is kept when that window does not fit in the samples or
/// the parabola does not bend down.
///
/// Why: the pyramid's filter sizes are 30-70 % apart, and the three-layer interpolation is
/// off by a different amount for the same structure seen at another zoom. Measured on the
/// peers' 15 warped pairs with `LogLog`: the spread of the log-ratio between matched scales
/// and the homography's falls from 0.130 to 0.112 (it was 0.10-0.22 on the zoom pairs), the
/// orientation (computed at this scale) is off by > 20 degrees for 5.0 % of the repeated
/// points instead of 6.2 %, and the matching score rises from 0.634 to 0.678 (the
/// homography's true scale instead, as an oracle: 0.686). On the Gaussian blobs of
/// `tests/localisation.rs` the worst scale error is 0.7 %. The five-sample fit matters: a
/// three-sample parabola follows the small steps the pixel grid puts in the response (5 %
/// errors on those blobs, 0.670 on the pairs). Costs ~10 % of a frame (9 filters of 8 boxes
/// per point).
fn refined_scale(integral: &IntegralImage, p: &Keypoint) -> f32 {
    let dets = scale_samples(p).map(|(x, y, side)| det_at(integral, x, y, side));
    scale_from_dets(p, &dets)
}

/// Samples of [`refined_scale`] and of [`refine_position`] per point.
const N_REFINE: usize = 2 * REFINE_SAMPLES as usize + 1;
/// Points refined together by [`refine_batch`] (`BATCH * N_REFINE` = 72 determinants: nine
/// vectors of eight).
const BATCH: usize = 8;

/// The points `(x, y, side)` where [`refined_scale`] evaluates the determinant.
fn scale_samples(p: &Keypoint) -> [(f64, f64, f64); N_REFINE] {
    let ratio_ln = REFINE_RATIO.ln();
    let l0 = f64::from(p.scale) / f64::from(SIGMA_PER_FILTER_SIDE);
    let (x, y) = (f64::from(p.x), f64::from(p.y));
    std::array::from_fn(|k| (x, y, l0 * ((k as f64 - f64::from(REFINE_SAMPLES)) * ratio_ln).exp()))
}

/// [`refined_scale`] from the determinants at [`scale_samples`].
fn scale_from_dets(p: &Keypoint, dets: &[f64; N_REFINE]) -> f32 {
    const N: usize = N_REFINE;
    let ratio_ln = REFINE_RATIO.ln();
    let best = (0..N).fold(0, |b, k| if dets[k] > dets[b] { k } else { b });
    if best < 2 || best + 2 >= N {
        return p.scale;
    }
    // Least squares y = c0 + c1 t + c2 t^2 on t = -2..=2: closed form (sum t^2 = 10,
    // sum t^4 = 34).
    let w = &dets[best - 2..=best + 2];
    let sum_y: f64 = w.iter().sum();
    let sum_ty: f64 = w.iter().zip(-2i32..).map(|(v, t)| f64::from(t) * v).sum();
    let sum_t2y: f64 = w.iter().zip(-2i32..).map(|(v, t)| f64::from(t * t) * v).sum();
    let c1 = sum_ty / 10.0;
    let c2 = (sum_t2y - 2.0 * sum_y) / 14.0;
    // Also rejects NaN.
    if c2.is_nan() || c2 >= 0.0 {
        return p.scale;
    }
    let t = (-c1 / (2.0 * c2)).clamp(-2.0, 2.0);
    let k = best as f64 - f64::from(REFINE_SAMPLES) + t;
    (f64::from(p.scale) * (k * ratio_ln).exp()) as f32
}

/// Spacing of the position samples of [`refine_position`], in units of the scale (sigma).
const REFINE_STEP: f64 = 0.7;

/// Moves `p` to the maximum of the determinant at its scale on the continuous image plane:
/// the real-valued filter ([`det_at`]) on a 3x3 grid of spacing `0.7 sigma` around the point,
/// a quadratic fit, the offset clamped to one spacing; unchanged when the fit does not peak.
///
/// Why: the detector's maxima are fitted on the octave's sampling grid (2, 4, 8 px apart
/// beyond the first octave), and the orientation, read at the point, is sensitive to its
/// position. Measured on the peers' 15 warped pairs (after [`refined_scale`], which is
/// repeated here at the new position): one-to-one repeatability 0.762 -> 0.768, orientation
/// off by > 20 degrees for 3.6 % of the repeated points instead of 5.0 %, matching score
/// 0.678 -> 0.700 (spacings 0.35, 0.5, 1.0 sigma: 0.692, 0.699, 0.695). On the Gaussian blobs
/// of `tests/localisation.rs` the worst position error falls from 0.053 to 0.011 px.
fn refine_position(integral: &IntegralImage, p: &mut Keypoint) {
    let side = f64::from(p.scale) / f64::from(SIGMA_PER_FILTER_SIDE);
    let d = REFINE_STEP * f64::from(p.scale);
    let (x, y) = (f64::from(p.x), f64::from(p.y));
    // The nine evaluations share three columns and three rows of axis lookups.
    let offsets = filter_offsets(side);
    let nodes: [_; 3] = std::array::from_fn(|k| {
        let t = f64::from(k as i32 - 1) * d;
        integral.axes(&offsets.map(|o| (x + t) + o), &offsets.map(|o| (y + t) + o))
    });
    let f = |i: i32, j: i32| {
        det_from_nodes(integral, &nodes[(i + 1) as usize].0, &nodes[(j + 1) as usize].1, side)
    };
    let c0 = f(0, 0);
    let axes = [f(1, 0), f(-1, 0), f(0, 1), f(0, -1)];
    move_to_peak(p, (x, y, d), c0, axes, [f(1, 1), f(-1, 1), f(1, -1), f(-1, -1)]);
}

/// The points `(x, y, side)` where [`refine_position`] evaluates the determinant, in the
/// order of [`position_from_dets`].
fn position_samples(p: &Keypoint) -> [(f64, f64, f64); N_REFINE] {
    let side = f64::from(p.scale) / f64::from(SIGMA_PER_FILTER_SIDE);
    let d = REFINE_STEP * f64::from(p.scale);
    let (x, y) = (f64::from(p.x), f64::from(p.y));
    let t = |k: i32| f64::from(k) * d;
    const GRID: [(i32, i32); N_REFINE] =
        [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, 1), (1, -1), (-1, -1)];
    GRID.map(|(i, j)| (x + t(i), y + t(j), side))
}

/// [`refine_position`] from the determinants at [`position_samples`].
fn position_from_dets(p: &mut Keypoint, v: &[f64; N_REFINE]) {
    let d = REFINE_STEP * f64::from(p.scale);
    let (x, y) = (f64::from(p.x), f64::from(p.y));
    let [c0, fxp, fxm, fyp, fym, fpp, fmp, fpm, fmm] = *v;
    move_to_peak(p, (x, y, d), c0, [fxp, fxm, fyp, fym], [fpp, fmp, fpm, fmm]);
}

/// [`refined_scale`] then [`refine_position`] and [`refined_scale`] once more (as enabled)
/// on each of up to [`BATCH`] points, every step's determinants computed together.
fn refine_batch(integral: &IntegralImage, points: &mut [Keypoint], scale: bool, position: bool) {
    let n = points.len().min(BATCH);
    let mut samples = [(0.0, 0.0, 0.0); BATCH * N_REFINE];
    let mut dets = [0.0f64; BATCH * N_REFINE];
    let mut step = |points: &mut [Keypoint],
                    make: fn(&Keypoint) -> [(f64, f64, f64); N_REFINE],
                    apply: &dyn Fn(&mut Keypoint, &[f64; N_REFINE])| {
        for (chunk, p) in samples.chunks_exact_mut(N_REFINE).zip(points.iter()) {
            chunk.copy_from_slice(&make(p));
        }
        dets_batch(integral, &samples[..n * N_REFINE], &mut dets[..n * N_REFINE]);
        for (chunk, p) in dets.chunks_exact(N_REFINE).zip(points.iter_mut()) {
            let d: &[f64; N_REFINE] = chunk.try_into().unwrap_or(&[f64::NAN; N_REFINE]);
            apply(p, d);
        }
    };
    let rescale = |p: &mut Keypoint, d: &[f64; N_REFINE]| p.scale = scale_from_dets(p, d);
    if scale {
        step(points, scale_samples, &rescale);
    }
    if position {
        step(points, position_samples, &position_from_dets);
        if scale {
            // Once more at the refined position.
            step(points, scale_samples, &rescale);
        }
    }
}

/// [`det_at`] at each of `points` into `out`: eight lanes at a time with AVX-512, four with
/// AVX2, the rest in the scalar code (the same bits).
fn dets_batch(integral: &IntegralImage, points: &[(f64, f64, f64)], out: &mut [f64]) {
    let (data, w, h) = (integral.data(), integral.width(), integral.height());
    let mut done =
        lanes_batch(points, out, |x, y, side| super::simd::det_lanes8(data, w, h, x, y, side));
    done += lanes_batch(&points[done..], &mut out[done..], |x, y, side| {
        super::simd::det_lanes(data, w, h, x, y, side)
    });
    for (&(x, y, side), o) in points[done..].iter().zip(&mut out[done..]) {
        *o = det_at(integral, x, y, side);
    }
}

/// `kernel` on whole groups of `N` of `points` (lane `k`: x, y, side of point `k`) into
/// `out`, until the points run out or the kernel declines (`None`); returns how many were done.
fn lanes_batch<const N: usize>(
    points: &[(f64, f64, f64)],
    out: &mut [f64],
    kernel: impl Fn([f64; N], [f64; N], [f64; N]) -> Option<[f64; N]>,
) -> usize {
    let mut done = 0;
    for (pts, o) in points.chunks_exact(N).zip(out.chunks_exact_mut(N)) {
        let lanes: [(f64, f64, f64); N] = std::array::from_fn(|k| pts[k]);
        let Some(d) = kernel(lanes.map(|p| p.0), lanes.map(|p| p.1), lanes.map(|p| p.2)) else {
            break;
        };
        o.copy_from_slice(&d);
        done += N;
    }
    done
}

/// The quadratic fit of [`refine_position`]: `c0` at the point, `axes` at `(+-d, 0)`,
/// `(0, +-d)` and `diagonal` at `(d, d)`, `(-d, d)`, `(d, -d)`, `(-d, -d)`.
fn move_to_peak(
    p: &mut Keypoint,
    (x, y, d): (f64, f64, f64),
    c0: f64,
    [fxp, fxm, fyp, fym]: [f64; 4],
    [fpp, fmp, fpm, fmm]: [f64; 4],
) {
    let (gx, gy) = ((fxp - fxm) / 2.0, (fyp - fym) / 2.0);
    let hxx = fxp + fxm - 2.0 * c0;
    let hyy = fyp + fym - 2.0 * c0;
    let hxy = (fpp - fmp - fpm + fmm) / 4.0;
    let det = hxx * hyy - hxy * hxy;
    // A maximum needs a negative-definite Hessian (this also rejects NaN).
    if !(hxx < 0.0 && det > 0.0) {
        return;
    }
    let dx = (-(hyy * gx - hxy * gy) / det).clamp(-1.0, 1.0);
    let dy = (-(hxx * gy - hxy * gx) / det).clamp(-1.0, 1.0);
    p.x = (x + dx * d) as f32;
    p.y = (y + dy * d) as f32;
}

/// Abscissa of the vertex of the parabola through three points with increasing `x`,
/// clamped to `[x0, x2]`; `None` when the points do not bend downwards.
fn parabola_vertex(x: [f64; 3], y: [f64; 3]) -> Option<f64> {
    // Divided differences: y = y1 + a (t - x1) + b (t - x1)(t - x0)... solved directly.
    let d01 = (y[1] - y[0]) / (x[1] - x[0]);
    let d12 = (y[2] - y[1]) / (x[2] - x[1]);
    let curvature = (d12 - d01) / (x[2] - x[0]);
    // Also rejects NaN.
    if curvature.is_nan() || curvature >= 0.0 {
        return None;
    }
    // y' = d01 + curvature (2 t - x0 - x1) = 0.
    let t = (x[0] + x[1]) / 2.0 - d01 / (2.0 * curvature);
    Some(t.clamp(x[0], x[2]))
}

/// `Dxx + Dyy` (unnormalised) of the filter of side `side` centred on pixel `(x, y)`.
fn trace(integral: &IntegralImage, side: usize, x: usize, y: usize) -> i64 {
    let (x, y) = (x as isize, y as isize);
    let l = (side / 3) as isize;
    let o = (side / 2) as isize;
    let half_mid = (l - 1) / 2;
    let b = |x0, y0, x1, y1| i64::from(integral.box_sum(x0, y0, x1, y1));
    let dxx = b(x - o, y - l + 1, x + o + 1, y + l)
        - 3 * b(x - half_mid, y - l + 1, x + half_mid + 1, y + l);
    let dyy = b(x - l + 1, y - o, x + l, y + o + 1)
        - 3 * b(x - l + 1, y - half_mid, x + l, y + half_mid + 1);
    dxx + dyy
}

/// The integral table split by column phase for a sampling step: row `r`, column `x` of the
/// table is at `r * row + (x % step) * phase + x / step`, so the columns a layer of that step
/// reads (`x0 + i step`, i = 0, 1, ...) are contiguous. For step 1 the table itself.
#[derive(Debug, Clone, Default)]
struct PhaseTable {
    step: usize,
    /// Entries per phase of a row (`ceil(stride / step)`).
    phase: usize,
    /// Entries per row (`step * phase`).
    row: usize,
    data: Vec<u32>,
}

impl PhaseTable {
    /// Rebuilds the split of `integral` for `step > 1` (reusing the allocation).
    fn build(&mut self, integral: &IntegralImage, step: usize) {
        let stride = integral.stride();
        let rows = integral.height() + 1;
        self.step = step;
        self.phase = stride.div_ceil(step);
        self.row = step * self.phase;
        // Every entry the layers read is rewritten below; the rest (past a phase's last
        // column) is never read, so the buffer is only zero-filled where it grows.
        self.data.resize(self.row * rows, 0);
        let table = integral.data();
        let phase = self.phase;
        self.data.par_chunks_mut(self.row).zip(table.par_chunks(stride)).for_each(|(out, src)| {
            // Constant steps (the default octaves) let the compiler unroll the split.
            match step {
                2 => split_row::<2>(out, src, phase),
                4 => split_row::<4>(out, src, phase),
                8 => split_row::<8>(out, src, phase),
                _ => {
                    for (p, dst) in out.chunks_mut(phase).enumerate() {
                        for (d, &v) in dst.iter_mut().zip(src.iter().skip(p).step_by(step)) {
                            *d = v;
                        }
                    }
                }
            }
        });
    }
}

/// One table row split into `S` phases of `phase` entries (`out.len() = S * phase`). With
/// AVX2 (`S` = 2, 4, 8) whole blocks of eight columns per phase go through vector shuffles
/// (`simd::split_blocks`; 1.6-2.2x faster than this scalar scatter at steps 8 and 4); the
/// rest runs here.
#[inline]
fn split_row<const S: usize>(out: &mut [u32], src: &[u32], phase: usize) {
    let (whole, rest) = src.as_chunks::<S>();
    let done = super::simd::split_blocks(out, whole.as_flattened(), phase, S);
    for (q, chunk) in whole.iter().enumerate().take(phase).skip(done) {
        for (p, &v) in chunk.iter().enumerate() {
            out[p * phase + q] = v;
        }
    }
    let q = whole.len();
    for (p, &v) in rest.iter().enumerate() {
        out[p * phase + q] = v;
    }
}

/// Computes the determinant layer over every grid point whose filter lies inside the image
/// (the others stay 0). `phases` is the table split for the layer's step (`None` for step 1);
/// `avx2` (only when `simd::avx2()`) runs the AVX2 build of the rows.
fn fill_layer(
    layer: &mut Layer,
    integral: &IntegralImage,
    phases: Option<&PhaseTable>,
    avx2: bool,
) {
    let (w, h) = (integral.width(), integral.height());
    let side = layer.side;
    let step = layer.step;
    let o = side / 2;
    if w < side || h < side {
        return;
    }
    // Grid indices k with k*step - o >= 0 and k*step + o <= w - 1.
    let k_lo = o.div_ceil(step);
    let kx_hi = (w - 1 - o) / step;
    let ky_hi = (h - 1 - o) / step;
    if kx_hi < k_lo || ky_hi < k_lo {
        return;
    }
    let n = kx_hi - k_lo + 1;
    let l = side / 3;
    // Eq. (area normalisation): responses divided by L^2, intensities by 255.
    let inv_area = 1.0 / (255.0 * (side * side) as f32);
    let cols = layer.cols;
    let (data, row_len, phase) = match phases {
        None => (integral.data(), integral.stride(), 0),
        Some(phases) => {
            debug_assert_eq!(phases.step, step);
            (&phases.data[..], phases.row, phases.phase)
        }
    };
    debug_assert_eq!(phases.is_none(), step == 1);
    let x_start = k_lo * step;
    let half_mid = (l - 1) / 2;
    let (l, o, hm) = (l as isize, o as isize, half_mid as isize);
    // Table columns relative to the centre pixel: the integral entry at column x + c is the
    // sum of the columns left of pixel x + c. Dxx: -o, -hm, hm + 1, o + 1; Dyy: -l + 1, l;
    // Dxy: -l, 0, 1, l + 1.
    // Where the taps of column offset `c` start within a table row (the phase split).
    let col = |c: isize| {
        let x = (x_start as isize + c) as usize;
        (x % step) * phase + x / step
    };
    let (cols_xx, cols_yy, cols_xy) =
        ([-o, -hm, hm + 1, o + 1].map(col), [-l + 1, l].map(col), [-l, 0, 1, l + 1].map(col));
    // The entries of each combined row (see `RowSums`) that the taps read.
    let spans = [Spans::new(&cols_xx, n), Spans::new(&cols_yy, n), Spans::new(&cols_xy, n)];
    let taps = Taps { xx: cols_xx, yy: cols_yy, xy: cols_xy, n };
    layer
        .det
        .par_chunks_mut(cols)
        .enumerate()
        .skip(k_lo)
        .take(ky_hi + 1 - k_lo)
        .with_max_len(super::task_len(16))
        .for_each_init(
            || RowSums::new(row_len),
            |sums, (j, out)| {
                let y = (j * step) as isize;
                // Table row `y + r`.
                let row = |r: isize| -> &[u32] {
                    let start = (y + r) as usize * row_len;
                    &data[start..start + row_len]
                };
                let rows = TapRows {
                    xx: [row(-l + 1), row(l)],
                    yy: [row(-o), row(-hm), row(hm + 1), row(o + 1)],
                    xy: [row(-l), row(0), row(1), row(l + 1)],
                };
                let out = &mut out[k_lo..k_lo + n];
                fill_row(avx2, out, &rows, &spans, &taps, sums, inv_area);
            },
        );
}

/// Up to four disjoint ranges `[start, end)` of a table row: the union of `[c, c + n)` over
/// the tap columns `c` of one filter.
#[derive(Debug, Clone, Copy)]
struct Spans {
    ranges: [(usize, usize); 4],
    len: usize,
}

impl Spans {
    fn new(cols: &[usize], n: usize) -> Self {
        let mut sorted = [0usize; 4];
        sorted[..cols.len()].copy_from_slice(cols);
        let sorted = &mut sorted[..cols.len()];
        sorted.sort_unstable();
        let mut spans = Self { ranges: [(0, 0); 4], len: 0 };
        for &c in sorted.iter() {
            match spans.ranges[..spans.len].last_mut() {
                Some(last) if c <= last.1 => last.1 = last.1.max(c + n),
                _ => {
                    spans.ranges[spans.len] = (c, c + n);
                    spans.len += 1;
                }
            }
        }
        spans
    }

    fn iter(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.ranges[..self.len].iter().copied()
    }
}

/// Where one layer row's taps start within a (phase-split) table row, and how many there are:
/// `Dxx` columns `-o`, `-hm`, `hm + 1`, `o + 1`; `Dyy` columns `-l + 1`, `l`; `Dxy` columns
/// `-l`, `0`, `1`, `l + 1` (relative to the centre pixel).
#[derive(Debug, Clone, Copy)]
struct Taps {
    xx: [usize; 4],
    yy: [usize; 2],
    xy: [usize; 4],
    n: usize,
}

/// The table rows one layer row reads: `Dxx` rows `-l + 1`, `l`; `Dyy` rows `-o`, `-hm`,
/// `hm + 1`, `o + 1`; `Dxy` rows `-l`, `0`, `1`, `l + 1` (relative to the centre row).
struct TapRows<'a> {
    xx: [&'a [u32]; 2],
    yy: [&'a [u32]; 4],
    xy: [&'a [u32]; 4],
}

/// Each filter's table rows combined with its row weights, entry by entry (wrapping `u32`,
/// exact for the box sums they end in; see `IntegralImage`): every box of a filter spans the
/// same rows, so its box sums are differences of one combined row at the tap columns.
/// `xx = T[l] - T[-l + 1]`, `yy = (T[o + 1] - T[-o]) - 3 (T[hm + 1] - T[-hm])`,
/// `xy = (T[0] - T[-l]) - (T[l + 1] - T[1])`.
#[derive(Debug, Clone)]
struct RowSums {
    xx: Vec<u32>,
    yy: Vec<u32>,
    xy: Vec<u32>,
}

impl RowSums {
    fn new(row_len: usize) -> Self {
        Self { xx: vec![0; row_len], yy: vec![0; row_len], xy: vec![0; row_len] }
    }
}

/// One row of a layer: the combined rows (see [`RowSums`]) over the spans the taps read,
/// then per grid point the box sums `Dxx = (xx[o + 1] - xx[-o]) - 3 (xx[hm + 1] - xx[-hm])`,
/// `Dyy = yy[l] - yy[-l + 1]`, `Dxy = (xy[0] - xy[-l]) - (xy[l + 1] - xy[1])` (the same
/// integers as the four-corner box sums) and the determinant. Runs the AVX2 build when
/// `avx2`.
fn fill_row(
    avx2: bool,
    out: &mut [f32],
    rows: &TapRows<'_>,
    spans: &[Spans; 3],
    taps: &Taps,
    sums: &mut RowSums,
    inv_area: f32,
) {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        #[allow(unsafe_code)]
        // SAFETY: `avx2` is `simd::avx2()`, true only when AVX2 was detected at run time.
        unsafe {
            fill_row_avx2(out, rows, spans, taps, sums, inv_area);
        }
        return;
    }
    let _ = avx2;
    fill_row_body(out, rows, spans, taps, sums, inv_area);
}

/// [`fill_row_body`] compiled for AVX2 (eight lanes where SSE2 has four; same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn fill_row_avx2(
    out: &mut [f32],
    rows: &TapRows<'_>,
    spans: &[Spans; 3],
    taps: &Taps,
    sums: &mut RowSums,
    inv_area: f32,
) {
    fill_row_body(out, rows, spans, taps, sums, inv_area);
}

#[inline(always)]
fn fill_row_body(
    out: &mut [f32],
    rows: &TapRows<'_>,
    spans: &[Spans; 3],
    taps: &Taps,
    sums: &mut RowSums,
    inv_area: f32,
) {
    for (a, b) in spans[0].iter() {
        let [t, u] = rows.xx.map(|r| &r[a..b]);
        for ((s, &t), &u) in sums.xx[a..b].iter_mut().zip(t).zip(u) {
            *s = u.wrapping_sub(t);
        }
    }
    for (a, b) in spans[1].iter() {
        let [t0, t1, u1, u0] = rows.yy.map(|r| &r[a..b]);
        for ((((s, &t0), &t1), &u1), &u0) in
            sums.yy[a..b].iter_mut().zip(t0).zip(t1).zip(u1).zip(u0)
        {
            *s = u0.wrapping_sub(t0).wrapping_sub(u1.wrapping_sub(t1).wrapping_mul(3));
        }
    }
    for (a, b) in spans[2].iter() {
        let [t0, m0, m1, u1] = rows.xy.map(|r| &r[a..b]);
        for ((((s, &t0), &m0), &m1), &u1) in
            sums.xy[a..b].iter_mut().zip(t0).zip(m0).zip(m1).zip(u1)
        {
            *s = m0.wrapping_sub(t0).wrapping_sub(u1.wrapping_sub(m1));
        }
    }
    let n = taps.n;
    let out = &mut out[..n];
    // Equal lengths: no bounds checks in the loop, which vectorises.
    let xx = taps.xx.map(|c| &sums.xx[c..c + n]);
    let yy = taps.yy.map(|c| &sums.yy[c..c + n]);
    let xy = taps.xy.map(|c| &sums.xy[c..c + n]);
    let wxy = HESSIAN_DXY_WEIGHT * HESSIAN_DXY_WEIGHT;
    for i in 0..n {
        // Dxx: three lobes (+1, -2, +1) = whole - 3 * middle; Dyy: the transpose.
        let sxx = xx[3][i]
            .wrapping_sub(xx[0][i])
            .wrapping_sub(xx[2][i].wrapping_sub(xx[1][i]).wrapping_mul(3)) as i32;
        let syy = yy[1][i].wrapping_sub(yy[0][i]) as i32;
        // Dxy: four l x l quadrants around the centre, one pixel apart (+, -, -, +).
        let sxy =
            xy[1][i].wrapping_sub(xy[0][i]).wrapping_sub(xy[3][i].wrapping_sub(xy[2][i])) as i32;
        let fxx = sxx as f32 * inv_area;
        let fyy = syy as f32 * inv_area;
        let fxy = sxy as f32 * inv_area;
        // Eq. (3) of Bay et al.: det(H_approx) = Dxx Dyy - (0.9 Dxy)^2.
        out[i] = fxx * fyy - wxy * fxy * fxy;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::GrayImage;

    #[test]
    fn the_real_valued_filter_equals_the_layers_at_their_sizes() {
        // Two implementations of the same filter: whole-pixel box rows (fill_layer) and
        // bilinear real-valued boxes (det_at), on a noise texture.
        let mut rng = crate::surf::xorshift(0x2545_f491_4f6c_dd1du64);
        let img = GrayImage::from_fn(96, 96, |_, _| {
            let state = rng();
            image::Luma([(state >> 56) as u8])
        });
        let integral = IntegralImage::from_gray(&img);
        let mut hessian = FastHessian::new(HessianParams { octaves: 1, ..Default::default() })
            .expect("valid parameters");
        hessian.compute_layers(&integral);
        let mut checked = 0;
        for layer in &hessian.layers {
            for j in (20..76).step_by(7) {
                for i in (20..76).step_by(5) {
                    let want = f64::from(layer.det[j * layer.cols + i]);
                    let got = det_at(&integral, i as f64, j as f64, layer.side as f64);
                    // f32 layers: relative 1e-5 of the typical magnitude.
                    assert!((got - want).abs() <= 1e-5 * want.abs().max(1e-4), "{got} vs {want}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 200);
    }

    fn noise(w: u32, h: u32) -> IntegralImage {
        let mut rng = crate::surf::xorshift(0x9e37_79b9_7f4a_7c15u64);
        IntegralImage::from_gray(&GrayImage::from_fn(w, h, |_, _| {
            let state = rng();
            image::Luma([(state >> 56) as u8])
        }))
    }

    #[test]
    fn vector_layers_equal_the_portable_layers_bit_for_bit() {
        // Every octave (steps 1, 2, 4, 8 and, from initial step 3, 3, 6, 12, 24); on a CPU
        // without AVX2 both sides are portable.
        let integral = noise(301, 245);
        for initial_step in [1, 3] {
            let params = HessianParams { octaves: 4, initial_step, ..Default::default() };
            let mut hessian = FastHessian::new(params).expect("valid parameters");
            hessian.compute_layers(&integral);
            for fast in &hessian.layers {
                let mut phases = PhaseTable::default();
                if fast.step > 1 {
                    phases.build(&integral, fast.step);
                }
                let mut layer = fast.clone();
                layer.det.iter_mut().for_each(|v| *v = 0.0);
                fill_layer(&mut layer, &integral, (fast.step > 1).then_some(&phases), false);
                assert!(fast.det.iter().zip(&layer.det).all(|(a, b)| a.to_bits() == b.to_bits()));
                assert!(layer.det.iter().any(|&v| v != 0.0));
                // And both equal the four-corner box sums of each filter, point by point.
                let want = boxed_layer(&integral, fast.side, fast.step, fast.cols, fast.rows);
                assert!(fast.det.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()));
            }
        }
    }

    #[test]
    fn banded_suppression_equals_the_per_row_scan() {
        // Octave counts, initial steps 1 and 2 (ratio-2 layers in every later octave) and
        // heights whose suppressed rows are fewer than a band, one more, and not a multiple.
        let mut checked = 0;
        for (w, h) in [(96, 50), (120, 97), (301, 245), (160, 130)] {
            let integral = noise(w, h);
            for initial_step in [1, 2] {
                for octaves in 1..=4 {
                    let params = HessianParams {
                        octaves,
                        initial_step,
                        threshold: 0.0,
                        ..Default::default()
                    };
                    let mut hessian = FastHessian::new(params.clone()).expect("valid parameters");
                    hessian.compute_layers(&integral);
                    let (first, rest) = hessian.layers.split_at(LAYERS_PER_OCTAVE);
                    for octave in 0..octaves {
                        let layers = FastHessian::octave_layers(first, rest, octave);
                        let step = initial_step << octave;
                        let Some((x, y)) = suppression_range(&integral, step, layers[3].side)
                        else {
                            continue;
                        };
                        let views = layers.map(|l| View::new(l, step));
                        let ctx = Context::new(&params, &integral, octave);
                        let bands = maxima_in_bands(&ctx, &views, x, y, 0.0);
                        let rows = maxima_by_rows(&ctx, &views, x, y, 0.0);
                        let bits = |p: &[Keypoint]| {
                            p.iter()
                                .map(|k| [k.x, k.y, k.scale, k.response].map(f32::to_bits))
                                .collect::<Vec<_>>()
                        };
                        assert_eq!(bits(&bands), bits(&rows), "{w}x{h} step {step}");
                        checked += rows.len();
                    }
                }
            }
        }
        assert!(checked > 1000, "{checked} maxima");
    }

    #[test]
    fn strongest_equals_a_stable_sort_and_cut() {
        let mut next = crate::surf::xorshift(0x9e37_79b9_7f4a_7c15u64);
        for len in [0, 1, 5, 100, 1000] {
            // Few distinct responses (many ties), -0.0 and 0.0 among them; x tells points apart.
            let points: Vec<Keypoint> = (0..len)
                .map(|k| Keypoint {
                    x: k as f32,
                    y: 0.0,
                    scale: 1.0,
                    response: [0.5, -0.0, 0.0, 0.25, 0.5, 1.0][(next() % 6) as usize],
                    laplacian_positive: false,
                    angle: None,
                    octave: 0,
                })
                .collect();
            for max in [None, Some(1), Some(3), Some(len / 2 + 1), Some(len), Some(len + 7)] {
                let mut want = points.clone();
                want.sort_by(|a, b| b.response.total_cmp(&a.response));
                want.truncate(max.unwrap_or(usize::MAX));
                let got = strongest(points.clone(), max);
                assert_eq!(got, want, "{len} points, max {max:?}");
            }
        }
    }

    #[test]
    fn phase_tables_hold_every_column_of_their_phase() {
        // Widths around the vector blocks (64 = 8 blocks of 8 at step 8) and steps with and
        // without the vector split.
        for w in [9, 15, 16, 17, 31, 63, 64, 65, 130, 301] {
            let integral = noise(w, 12);
            for step in [2, 3, 4, 6, 8] {
                let mut table = PhaseTable::default();
                table.build(&integral, step);
                let stride = integral.stride();
                for (r, row) in integral.data().chunks(stride).enumerate() {
                    for (x, &v) in row.iter().enumerate() {
                        let at = r * table.row + (x % step) * table.phase + x / step;
                        assert_eq!(table.data[at], v, "width {w} step {step} row {r} column {x}");
                    }
                }
            }
        }
    }

    /// The determinant layer of filter side `side` on the grid of `step` straight from the
    /// definition: each lobe a [`IntegralImage::box_sum`], 0 where the filter leaves the image.
    fn boxed_layer(
        integral: &IntegralImage,
        side: usize,
        step: usize,
        cols: usize,
        rows: usize,
    ) -> Vec<f32> {
        let (w, h) = (integral.width() as isize, integral.height() as isize);
        let (l, o) = ((side / 3) as isize, (side / 2) as isize);
        let hm = (l - 1) / 2;
        let b = |x0, y0, x1, y1| i64::from(integral.box_sum(x0, y0, x1, y1));
        let inv_area = 1.0 / (255.0 * (side * side) as f32);
        let wxy = HESSIAN_DXY_WEIGHT * HESSIAN_DXY_WEIGHT;
        let mut out = vec![0.0f32; cols * rows];
        for j in 0..rows {
            for i in 0..cols {
                let (x, y) = ((i * step) as isize, (j * step) as isize);
                if x - o < 0 || y - o < 0 || x + o > w - 1 || y + o > h - 1 {
                    continue;
                }
                let dxx = b(x - o, y - l + 1, x + o + 1, y + l)
                    - 3 * b(x - hm, y - l + 1, x + hm + 1, y + l);
                let dyy = b(x - l + 1, y - o, x + l, y + o + 1)
                    - 3 * b(x - l + 1, y - hm, x + l, y + hm + 1);
                let dxy = b(x - l, y - l, x, y)
                    - b(x + 1, y - l, x + l + 1, y)
                    - b(x - l, y + 1, x, y + l + 1)
                    + b(x + 1, y + 1, x + l + 1, y + l + 1);
                let [fxx, fyy, fxy] = [dxx, dyy, dxy].map(|v| v as f32 * inv_area);
                out[j * cols + i] = fxx * fyy - wxy * fxy * fxy;
            }
        }
        out
    }

    #[test]
    fn vector_determinants_equal_det_at_bit_for_bit() {
        let integral = noise(97, 83);
        let mut rng = crate::surf::xorshift(0x2545_f491_4f6c_dd1du64);
        let mut next = || {
            let state = rng();
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..500 {
            let points: [(f64, f64, f64); 9] = std::array::from_fn(|_| {
                (next() * 130.0 - 15.0, next() * 110.0 - 15.0, 3.0 + next() * 60.0)
            });
            let want = points.map(|(x, y, side)| det_at(&integral, x, y, side));
            // The batched path: 8 + 1 and 4 + 4 + 1 lanes.
            let mut got = [0.0f64; 9];
            dets_batch(&integral, &points, &mut got);
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{points:?}");
            #[cfg(target_arch = "x86_64")]
            if super::super::simd::avx2() {
                let mut got = [0.0f64; 9];
                for (c, o) in points.chunks(4).zip(got.chunks_mut(4)) {
                    if c.len() == 4 {
                        let lanes: [(f64, f64, f64); 4] = std::array::from_fn(|k| c[k]);
                        let d = super::super::simd::det_lanes(
                            integral.data(),
                            integral.width(),
                            integral.height(),
                            lanes.map(|p| p.0),
                            lanes.map(|p| p.1),
                            lanes.map(|p| p.2),
                        )
                        .expect("AVX2");
                        o.copy_from_slice(&d);
                    } else {
                        o[0] = det_at(&integral, c[0].0, c[0].1, c[0].2);
                    }
                }
                assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{points:?}");
            }
        }
    }
}
