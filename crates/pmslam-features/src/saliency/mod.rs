//! Visual saliency after Itti, Koch and Niebur ("A model of saliency-based visual attention
//! for rapid scene analysis", PAMI 20(11), 1998), as used for planetary rock detection at
//! Surrey, and the blobs cut out of it: the paper's second feature configuration (§2.3, §3.1,
//! Figure 2b).
//!
//! The model ([`Saliency`]):
//! 1. the frame is mapped to `[0, 1]`, optionally through a contrast equalisation
//!    ([`ContrastEqualisation`]; planetary frames use a narrow intensity range);
//! 2. a dyadic Gaussian pyramid of [`PYRAMID_LEVELS`] = 9 levels (Burt-Adelson REDUCE) of the
//!    intensity, and of the red-green and blue-yellow opponencies when the frame is RGB
//!    (Walther and Koch's definitions: `(r - g) / max(r, g, b)`, `(b - min(r, g)) / max(r, g,
//!    b)`, zero where `max(r, g, b) < 0.1`);
//! 3. orientation maps: the energy of a quadrature Gabor filter at 0°, 45°, 90°, 135°
//!    ([`ORIENTATIONS_DEG`]) on every intensity level from 2 on;
//! 4. feature maps `|X(c) ⊖ X(s)|` for the centres `c` in [`CENTRE_LEVELS`] = {2, 3, 4} and the
//!    surrounds `s = c + δ`, `δ` in [`SURROUND_DELTAS`] = {3, 4}: 6 intensity, 24 orientation and
//!    12 colour maps;
//! 5. each normalised by Itti's `N(·)`, added across scales (`⊕`, bilinear to the map level)
//!    into conspicuity maps (orientation: `N` per angle, then summed), and the three
//!    conspicuity maps, normalised again, averaged with [`ChannelWeights`] into the saliency map.
//!
//! Blobs ([`Blob`], [`BlobParams`]): the saliency map, resampled to `blob_level`, thresholded
//! (relative to its maximum, Otsu, or per region: maximally stable extremal regions), cut
//! into 8-connected components, filtered by area.
//!
//! [`SaliencyStage`] adds the k-NN tracker ([`KnnTracker`]) and is the
//! configuration's [`FeatureStage`].
//!
//! Two tunings: [`SaliencyParams::default`] (histogram equalisation, blobs = disjoint maximally
//! stable regions of the map, [`Threshold::Stable`]: the best repeatability on the peers'
//! photographs, `tests/saliency_repeatability.rs`) and [`SaliencyParams::planetary`]
//! (no equalisation, a lower cut and an intensity-variation filter: rocks on rendered
//! regolith, `tests/saliency_sim.rs`). Both use the intensity channel only by default (see
//! [`ChannelWeights::orientation`]).
//!
//! ```
//! use pmslam_features::saliency::{Saliency, SaliencyParams};
//!
//! // A bright disc (radius 10 px) on a dark, slightly textured ground.
//! let img = image::GrayImage::from_fn(128, 128, |x, y| {
//!     let d2 = (x as f32 - 70.0).powi(2) + (y as f32 - 50.0).powi(2);
//!     image::Luma([if d2 < 100.0 { 200 } else { 60 + ((x * 7 + y * 13) % 5) as u8 }])
//! });
//! let mut saliency = Saliency::new(SaliencyParams::default())?;
//! let blobs = saliency.detect(&img);
//! let best = &blobs[0];
//! assert!((best.centroid[0] - 70.0).abs() < 3.0 && (best.centroid[1] - 50.0).abs() < 3.0);
//! assert!(best.ground_contact[1] > best.centroid[1]); // the lowest row is below the centre
//! # Ok::<(), pmslam_features::FeatureError>(())
//! ```

mod blobs;
mod mser;
mod normalise;
mod plane;

use image::{GrayImage, RgbImage};
use rayon::prelude::*;

pub use blobs::{Blob, BlobDescriptor, BlobParams, CentroidWeight, Threshold};
pub use normalise::MapNormalisation;
pub use normalise::{ContrastEqualisation, LOCAL_MAX_THRESHOLD};
use normalise::{Norm, equalisation_lut, normalisation, normalise};
use plane::{Axis, Gabor, GaborScratch, Plane, atrous, centre_surround, reduce, upsample};

use crate::knn::{KnnParams, KnnTracker, Prediction};
use crate::{Detection, DetectionKind, FeatureError, FeatureStage, TrackedFeature};

/// Levels of the dyadic pyramid (level 0 = the frame, level 8 = 1/256 of its side).
pub const PYRAMID_LEVELS: usize = 9;
/// Centre levels `c` of the across-scale differences.
pub const CENTRE_LEVELS: [usize; 3] = [2, 3, 4];
/// Surround offsets `δ`: surround level `s = c + δ`.
pub const SURROUND_DELTAS: [usize; 2] = [3, 4];
/// Gabor orientations, degrees from +x towards +y (down the image).
pub const ORIENTATIONS_DEG: [f64; 4] = [0.0, 45.0, 90.0, 135.0];
/// Frames narrower or lower than this give no map (level 4, the coarsest centre, would be a
/// single pixel).
pub const MIN_SIDE_PX: u32 = 16;
/// Pixels per task of the parallel histogram.
const LUT_PAR_CHUNK: usize = 1 << 16;

/// The Gabor filter of the orientation channel, in pixels of the pyramid level it runs on.
#[derive(Debug, Clone, PartialEq)]
pub struct GaborParams {
    /// Wavelength of the carrier (> 2, the Nyquist limit). Default 4.
    pub wavelength_px: f64,
    /// Sigma of the isotropic Gaussian envelope (> 0). Default 1.5 (about one octave of
    /// bandwidth with the default wavelength).
    pub sigma_px: f64,
    /// Half-width of the kernel (1..=16). Default 4 (2.7 sigma).
    pub radius_px: usize,
}

impl Default for GaborParams {
    fn default() -> Self {
        Self { wavelength_px: 4.0, sigma_px: 1.5, radius_px: 4 }
    }
}

/// Weights of the conspicuity maps in the saliency map (>= 0, not all zero). The map is the
/// weighted mean; on a gray frame the colour weight is ignored.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelWeights {
    /// Intensity. Default 1.
    pub intensity: f32,
    /// Orientation. Default 0: measured on the peers' 15 warped pairs, the orientation
    /// channel lowers blob repeatability (rep_1to1 0.49 without it, 0.44 at weight 0.3, 0.37
    /// at 1, with the relative cut 0.4; 0.61 and 0.58 at 0.3 with the stable regions), and at
    /// weight 0 its 28 Gabor maps are not computed. Set it > 0 to use it.
    pub orientation: f32,
    /// Colour opponency (RGB frames only). Default 1.
    pub colour: f32,
}

impl Default for ChannelWeights {
    fn default() -> Self {
        Self { intensity: 1.0, orientation: 0.0, colour: 1.0 }
    }
}

/// All saliency tuning; validated by [`Saliency::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct SaliencyParams {
    /// Input contrast mapping. Default [`ContrastEqualisation::Histogram`].
    pub equalisation: ContrastEqualisation,
    /// Pyramid level of the saliency map, `0..=2` (Itti uses 4; 2, a quarter of the frame's
    /// side, keeps blobs of rocks a few pixels wide). Default 2.
    pub map_level: usize,
    /// Pyramid level the blobs are cut at, `0..=map_level` (the map is resampled bilinearly).
    /// Default 2, the map's own grid (the stable regions repeat as well there as at level 1,
    /// 0.622 against 0.612 over the peers' 15 pairs, for a quarter of the cost).
    pub blob_level: usize,
    /// The orientation channel's filter.
    pub gabor: GaborParams,
    /// Conspicuity weights.
    pub weights: ChannelWeights,
    /// Map normalisation. Default [`MapNormalisation::Itti`].
    pub normalisation: MapNormalisation,
    /// Intensity and colour levels coarser than `grid_level` are computed without decimation,
    /// on the `grid_level` grid (the "à trous" equivalent of the pyramid: the same blur, no
    /// aliasing), so the centres and surrounds do not jump when the scene moves by a fraction
    /// of their sample spacing. The orientation channel keeps the decimated pyramid. Default
    /// `true`.
    pub undecimated: bool,
    /// The grid of the undecimated levels, `map_level..=2`. Default 2.
    pub grid_level: usize,
    /// A feature map whose maximum is below this (in units of the `[0, 1]` input) is zero:
    /// rounding noise of a constant frame must not be normalised into features. Default 1e-4
    /// (a 1/255 step is 3.9e-3).
    pub contrast_floor: f32,
    /// Blob extraction.
    pub blobs: BlobParams,
    /// Spread channels, scales and rows over rayon's pool. Results are bit-identical either
    /// way. Default `true`.
    pub parallel: bool,
}

impl Default for SaliencyParams {
    fn default() -> Self {
        Self {
            equalisation: ContrastEqualisation::default(),
            map_level: 2,
            blob_level: 2,
            gabor: GaborParams::default(),
            weights: ChannelWeights::default(),
            normalisation: MapNormalisation::default(),
            undecimated: true,
            grid_level: 2,
            contrast_floor: 1e-4,
            blobs: BlobParams::default(),
            parallel: true,
        }
    }
}

impl SaliencyParams {
    /// The tuning for rendered planetary frames (measured on the `pmslam-sim` circle fixture,
    /// `tests/saliency_sim.rs`): no equalisation (stretching the narrow range of the regolith
    /// amplifies ground texture into blobs: precision 0.25 with histogram equalisation), a low
    /// relative threshold (0.15 of the maximum, so rocks far from the strongest one are kept)
    /// and blobs whose intensity varies (standard deviation >= 0.05: a rock's sunlit face and
    /// shadow) to drop smooth ground patches, cut at level 1 (half the frame's side: rocks of
    /// 8 px are 4 cells wide). The defaults are tuned on the peers' photographs.
    #[must_use]
    pub fn planetary() -> Self {
        let mut p =
            Self { equalisation: ContrastEqualisation::Off, blob_level: 1, ..Self::default() };
        p.blobs.threshold = Threshold::Relative(0.15);
        p.blobs.min_intensity_std = 0.05;
        p
    }

    /// Checks every field's range.
    ///
    /// # Errors
    /// [`FeatureError::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FeatureError> {
        if let ContrastEqualisation::Stretch { low_percent, high_percent } = self.equalisation
            && !(low_percent >= 0.0 && low_percent < high_percent && high_percent <= 100.0)
        {
            return Err(FeatureError::invalid(
                "saliency.equalisation",
                format!("{low_percent}..{high_percent}"),
                "percentiles must satisfy 0 <= low < high <= 100",
            ));
        }
        if self.map_level > CENTRE_LEVELS[0] {
            return Err(FeatureError::invalid(
                "saliency.map_level",
                self.map_level,
                "must be in 0..=2",
            ));
        }
        if self.undecimated && !(self.map_level..=CENTRE_LEVELS[0]).contains(&self.grid_level) {
            return Err(FeatureError::invalid(
                "saliency.grid_level",
                self.grid_level,
                "must be in map_level..=2",
            ));
        }
        if self.blob_level > self.map_level {
            return Err(FeatureError::invalid(
                "saliency.blob_level",
                self.blob_level,
                "must be <= map_level",
            ));
        }
        let g = &self.gabor;
        if !(g.wavelength_px.is_finite() && g.wavelength_px > 2.0) {
            return Err(FeatureError::invalid(
                "saliency.gabor.wavelength_px",
                g.wavelength_px,
                "must be finite and > 2",
            ));
        }
        if !(g.sigma_px.is_finite() && g.sigma_px > 0.0) {
            return Err(FeatureError::invalid(
                "saliency.gabor.sigma_px",
                g.sigma_px,
                "must be finite and > 0",
            ));
        }
        if !(1..=16).contains(&g.radius_px) {
            return Err(FeatureError::invalid(
                "saliency.gabor.radius_px",
                g.radius_px,
                "must be in 1..=16",
            ));
        }
        let w = &self.weights;
        for (name, v) in [
            ("saliency.weights.intensity", w.intensity),
            ("saliency.weights.orientation", w.orientation),
            ("saliency.weights.colour", w.colour),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(FeatureError::invalid(name, v, "must be finite and >= 0"));
            }
        }
        if w.intensity + w.orientation == 0.0 {
            return Err(FeatureError::invalid(
                "saliency.weights",
                "intensity 0, orientation 0",
                "a gray frame needs a positive intensity or orientation weight",
            ));
        }
        if !(self.contrast_floor.is_finite() && self.contrast_floor >= 0.0) {
            return Err(FeatureError::invalid(
                "saliency.contrast_floor",
                self.contrast_floor,
                "must be finite and >= 0",
            ));
        }
        self.blobs.validate()
    }
}

/// What a feature map is computed from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Source {
    Intensity,
    Orientation(usize),
    RedGreen,
    BlueYellow,
}

/// One across-scale difference `N(|X(c) ⊖ X(s)|)`, resampled to the map level.
#[derive(Debug, Clone)]
struct Job {
    source: Source,
    centre: usize,
    surround: usize,
    at_centre: Plane,
    out: Plane,
    ax: Axis,
    ay: Axis,
}

/// One orientation filtering task: angle index and level.
#[derive(Debug, Clone)]
struct GaborJob {
    angle: usize,
    level: usize,
    out: Plane,
    scratch: GaborScratch,
}

/// The Itti-Koch-Niebur saliency model with reusable buffers (see the module page).
#[derive(Debug, Clone)]
pub struct Saliency {
    params: SaliencyParams,
    gabors: Vec<Gabor>,
    intensity: Vec<Plane>,
    /// Decimated intensity levels 3.. for the orientation channel when `undecimated`.
    decimated: Vec<Plane>,
    red_green: Vec<Plane>,
    blue_yellow: Vec<Plane>,
    orientation_jobs: Vec<GaborJob>,
    jobs: Vec<Job>,
    conspicuity: [Plane; 3],
    angle_sum: Plane,
    map: Plane,
    blob_map: Plane,
    tmp: Plane,
    ax: Axis,
    ay: Axis,
    blob_scratch: blobs::BlobScratch,
    has_map: bool,
    full: (usize, usize),
}

/// A view of the last saliency map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SaliencyMap<'a> {
    /// Pyramid level: a map pixel `(i, j)` is centred on frame pixel `(2^level i, 2^level j)`.
    pub level: usize,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Row-major values, `>= 0`.
    pub values: &'a [f32],
}

impl Saliency {
    /// A model with validated parameters.
    ///
    /// # Errors
    /// When a parameter is out of range.
    pub fn new(params: SaliencyParams) -> Result<Self, FeatureError> {
        params.validate()?;
        let g = &params.gabor;
        let gabors = ORIENTATIONS_DEG
            .iter()
            .map(|deg| Gabor::new(deg.to_radians(), g.wavelength_px, g.sigma_px, g.radius_px))
            .collect();
        let mut orientation_jobs = Vec::new();
        for angle in 0..ORIENTATIONS_DEG.len() {
            for level in CENTRE_LEVELS[0]..PYRAMID_LEVELS {
                orientation_jobs.push(GaborJob {
                    angle,
                    level,
                    out: Plane::default(),
                    scratch: GaborScratch::default(),
                });
            }
        }
        Ok(Self {
            params,
            gabors,
            intensity: vec![Plane::default(); PYRAMID_LEVELS],
            decimated: vec![Plane::default(); PYRAMID_LEVELS],
            red_green: vec![Plane::default(); PYRAMID_LEVELS],
            blue_yellow: vec![Plane::default(); PYRAMID_LEVELS],
            orientation_jobs,
            jobs: Vec::new(),
            conspicuity: Default::default(),
            angle_sum: Plane::default(),
            map: Plane::default(),
            blob_map: Plane::default(),
            tmp: Plane::default(),
            ax: Axis::default(),
            ay: Axis::default(),
            blob_scratch: blobs::BlobScratch::default(),
            has_map: false,
            full: (0, 0),
        })
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &SaliencyParams {
        &self.params
    }

    /// The saliency map of the last frame; `None` before the first frame and after a frame
    /// too small for the model (below [`MIN_SIDE_PX`]).
    #[must_use]
    pub fn map(&self) -> Option<SaliencyMap<'_>> {
        self.has_map.then_some(SaliencyMap {
            level: self.params.map_level,
            width: self.map.w,
            height: self.map.h,
            values: &self.map.data,
        })
    }

    /// Computes the saliency map of a gray frame; `false` when the frame is too small.
    pub fn compute(&mut self, frame: &GrayImage) -> bool {
        let (w, h) = frame.dimensions();
        if !self.start(w, h) {
            return false;
        }
        let lut = self.lut(frame.as_raw());
        let base = &mut self.intensity[0];
        base.resize(w as usize, h as usize);
        let raw = frame.as_raw();
        plane::for_rows(self.params.parallel, &mut base.data, w as usize, |y, row| {
            let src = &raw[y * row.len()..(y + 1) * row.len()];
            for (d, &v) in row.iter_mut().zip(src) {
                *d = lut[usize::from(v)];
            }
        });
        self.run(false);
        true
    }

    /// Computes the saliency map of an RGB frame (intensity `(r + g + b) / 3`, equalised like
    /// a gray frame, plus the two colour-opponency channels); `false` when too small.
    pub fn compute_rgb(&mut self, frame: &RgbImage) -> bool {
        let (w, h) = frame.dimensions();
        if !self.start(w, h) {
            return false;
        }
        let gray: Vec<u8> = frame
            .as_raw()
            .chunks_exact(3)
            .map(|p| ((u16::from(p[0]) + u16::from(p[1]) + u16::from(p[2]) + 1) / 3) as u8)
            .collect();
        let lut = self.lut(&gray);
        let (w, h) = (w as usize, h as usize);
        self.intensity[0].reset(w, h);
        self.red_green[0].reset(w, h);
        self.blue_yellow[0].reset(w, h);
        for (k, p) in frame.as_raw().chunks_exact(3).enumerate() {
            self.intensity[0].data[k] = lut[usize::from(gray[k])];
            let (r, g, b) =
                (f32::from(p[0]) / 255.0, f32::from(p[1]) / 255.0, f32::from(p[2]) / 255.0);
            let m = r.max(g).max(b);
            // Walther and Koch (2006): opponencies relative to the brightest channel, off in
            // the dark where hue is noise.
            if m >= 0.1 {
                self.red_green[0].data[k] = (r - g) / m;
                self.blue_yellow[0].data[k] = (b - r.min(g)) / m;
            }
        }
        self.run(true);
        true
    }

    /// Saliency map and blobs of a gray frame (none when the frame is too small or flat).
    pub fn detect(&mut self, frame: &GrayImage) -> Vec<Blob> {
        if self.compute(frame) { self.blobs() } else { Vec::new() }
    }

    /// Saliency map and blobs of an RGB frame.
    pub fn detect_rgb(&mut self, frame: &RgbImage) -> Vec<Blob> {
        if self.compute_rgb(frame) { self.blobs() } else { Vec::new() }
    }

    /// Blobs of the last map (empty without one).
    pub fn blobs(&mut self) -> Vec<Blob> {
        if !self.has_map {
            return Vec::new();
        }
        let (bl, ml) = (self.params.blob_level, self.params.map_level);
        let map = if bl < ml {
            let (w, h) = (self.intensity[bl].w, self.intensity[bl].h);
            self.blob_map.resize(w, h);
            upsample(
                self.params.parallel,
                &self.map,
                (1usize << (ml - bl)) as f32,
                &mut self.blob_map,
                &mut self.ax,
                &mut self.ay,
            );
            &self.blob_map
        } else {
            &self.map
        };
        blobs::extract(
            map,
            &self.intensity[bl],
            bl,
            self.full,
            &self.params.blobs,
            &mut self.blob_scratch,
            self.params.parallel,
        )
    }

    fn start(&mut self, w: u32, h: u32) -> bool {
        self.has_map = false;
        self.full = (w as usize, h as usize);
        w >= MIN_SIDE_PX && h >= MIN_SIDE_PX
    }

    fn lut(&self, pixels: &[u8]) -> [f32; 256] {
        let count = |chunk: &[u8]| {
            let mut hist = [0u32; 256];
            for &v in chunk {
                hist[usize::from(v)] += 1;
            }
            hist
        };
        // Integer counts: the sum over chunks is exact in any order.
        let hist = if self.params.parallel && pixels.len() >= LUT_PAR_CHUNK {
            pixels.par_chunks(LUT_PAR_CHUNK).map(count).reduce(
                || [0u32; 256],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(b) {
                        *x += y;
                    }
                    a
                },
            )
        } else {
            count(pixels)
        };
        equalisation_lut(self.params.equalisation, &hist)
    }

    /// Everything after level 0 of the pyramids is filled.
    fn run(&mut self, colour: bool) {
        let par = self.params.parallel;
        let (und, gl) = (self.params.undecimated, self.params.grid_level);
        build_pyramid(par, und.then_some(gl), &mut self.intensity, &mut self.tmp);
        let orientation = self.params.weights.orientation > 0.0;
        if orientation && und {
            self.decimated[gl].clone_from(&self.intensity[gl]);
            build_pyramid_from(par, gl, &mut self.decimated, &mut self.tmp);
        }
        if colour {
            build_pyramid(par, und.then_some(gl), &mut self.red_green, &mut self.tmp);
            build_pyramid(par, und.then_some(gl), &mut self.blue_yellow, &mut self.tmp);
        }
        // Orientation: Gabor energy on intensity levels 2..=8, one task per (angle, level).
        {
            let (gabors, intensity, decimated) = (&self.gabors, &self.intensity, &self.decimated);
            let task = |job: &mut GaborJob| {
                // The decimated pyramid: the filter runs on each level's own grid (an
                // undecimated orientation channel costs 7x more for no measured gain).
                let src = if und && job.level > gl {
                    &decimated[job.level]
                } else {
                    &intensity[job.level]
                };
                gabors[job.angle].energy(src, &mut job.out, &mut job.scratch, 1)
            };
            let jobs = if orientation { &mut self.orientation_jobs[..] } else { &mut [] };
            if par {
                jobs.par_iter_mut().for_each(task);
            } else {
                jobs.iter_mut().for_each(task);
            }
        }
        self.plan_jobs(colour, orientation);
        let ml = self.params.map_level;
        let (map_w, map_h) = (self.intensity[ml].w, self.intensity[ml].h);
        {
            let (floor, how) = (self.params.contrast_floor, self.params.normalisation);
            let (intensity, rg, by, orient) =
                (&self.intensity, &self.red_green, &self.blue_yellow, &self.orientation_jobs);
            let levels_per_angle = PYRAMID_LEVELS - CENTRE_LEVELS[0];
            let task = |job: &mut Job| {
                let level = |l: usize| -> &Plane {
                    match job.source {
                        Source::Intensity => &intensity[l],
                        Source::RedGreen => &rg[l],
                        Source::BlueYellow => &by[l],
                        Source::Orientation(a) => {
                            &orient[a * levels_per_angle + l - CENTRE_LEVELS[0]].out
                        }
                    }
                };
                let (c, s) = (job.centre, job.surround);
                let (centre, surround) = (level(c), level(s));
                // The grid a level's plane is sampled on (see `undecimated`).
                let grid = |l: usize| match job.source {
                    Source::Orientation(_) => l,
                    _ if und => l.min(gl),
                    _ => l,
                };
                let gc = grid(c);
                centre_surround(
                    centre,
                    surround,
                    (1usize << (grid(s) - gc)) as f32,
                    &mut job.at_centre,
                    &mut job.ax,
                    &mut job.ay,
                );
                normalise(&mut job.at_centre, floor, how);
                job.out.resize(map_w, map_h);
                if gc == ml {
                    job.out.data.copy_from_slice(&job.at_centre.data);
                } else {
                    upsample(
                        false,
                        &job.at_centre,
                        (1usize << (gc - ml)) as f32,
                        &mut job.out,
                        &mut job.ax,
                        &mut job.ay,
                    );
                }
            };
            if par {
                self.jobs.par_iter_mut().for_each(task);
            } else {
                self.jobs.iter_mut().for_each(task);
            }
        }
        // Across-scale addition in a fixed order per pixel (rows on rayon's pool: the same
        // bits with and without threads).
        let channel = |src: Source| match src {
            Source::Intensity => 0,
            Source::Orientation(_) => 1,
            Source::RedGreen | Source::BlueYellow => 2,
        };
        for (ci, c) in self.conspicuity.iter_mut().enumerate() {
            let jobs = &self.jobs;
            // Orientation is summed per angle below; a channel without maps is zero.
            if ci == 1 || !jobs.iter().any(|j| channel(j.source) == ci) {
                c.reset(map_w, map_h);
                continue;
            }
            c.resize(map_w, map_h);
            let sum_rows = |y: usize, row: &mut [f32]| {
                row.fill(0.0);
                for job in jobs.iter().filter(|j| channel(j.source) == ci) {
                    let src = &job.out.data[y * row.len()..(y + 1) * row.len()];
                    for (d, s) in row.iter_mut().zip(src) {
                        *d += s;
                    }
                }
            };
            plane::for_rows(par, &mut c.data, map_w, sum_rows);
        }
        for angle in 0..if orientation { ORIENTATIONS_DEG.len() } else { 0 } {
            self.angle_sum.reset(map_w, map_h);
            for job in self.jobs.iter().filter(|j| j.source == Source::Orientation(angle)) {
                add(&mut self.angle_sum, &job.out);
            }
            normalise(&mut self.angle_sum, 0.0, self.params.normalisation);
            add(&mut self.conspicuity[1], &self.angle_sum);
        }
        let w = &self.params.weights;
        let weights = [w.intensity, w.orientation, if colour { w.colour } else { 0.0 }];
        let total: f32 = weights.iter().sum();
        // The map: the weighted sum of the normalised conspicuity maps, in channel order.
        let mut terms: Vec<(&Plane, f32, Norm)> = Vec::with_capacity(3);
        for (c, &wt) in self.conspicuity.iter().zip(&weights) {
            if wt == 0.0 {
                continue;
            }
            let max = plane::max(par, c);
            let norm = normalisation(par, c, max, 0.0, self.params.normalisation);
            terms.push((c, wt / total, norm));
        }
        self.map.resize(map_w, map_h);
        plane::for_rows(par, &mut self.map.data, map_w, |y, row| {
            row.fill(0.0);
            for &(c, k, norm) in &terms {
                let src = &c.data[y * row.len()..(y + 1) * row.len()];
                for (m, &v) in row.iter_mut().zip(src) {
                    *m += k * norm.apply(v);
                }
            }
        });
        self.has_map = true;
    }

    fn plan_jobs(&mut self, colour: bool, orientation: bool) {
        let mut sources = vec![Source::Intensity];
        if orientation {
            sources.extend((0..ORIENTATIONS_DEG.len()).map(Source::Orientation));
        }
        if colour {
            sources.extend([Source::RedGreen, Source::BlueYellow]);
        }
        let wanted: Vec<(Source, usize, usize)> = sources
            .iter()
            .flat_map(|&src| {
                CENTRE_LEVELS
                    .iter()
                    .flat_map(move |&c| SURROUND_DELTAS.iter().map(move |&d| (src, c, c + d)))
            })
            .collect();
        // Keep the buffers of jobs that are planned again (the usual case: same frame type).
        self.jobs.truncate(wanted.len());
        for (k, &(source, centre, surround)) in wanted.iter().enumerate() {
            if let Some(job) = self.jobs.get_mut(k) {
                (job.source, job.centre, job.surround) = (source, centre, surround);
            } else {
                self.jobs.push(Job {
                    source,
                    centre,
                    surround,
                    at_centre: Plane::default(),
                    out: Plane::default(),
                    ax: Axis::default(),
                    ay: Axis::default(),
                });
            }
        }
    }
}

fn add(dst: &mut Plane, src: &Plane) {
    for (d, s) in dst.data.iter_mut().zip(&src.data) {
        *d += s;
    }
}

/// Decimated levels `from + 1..` from level `from`.
fn build_pyramid_from(parallel: bool, from: usize, levels: &mut [Plane], tmp: &mut Plane) {
    for l in from + 1..levels.len() {
        let (lower, upper) = levels.split_at_mut(l);
        reduce(parallel, &lower[l - 1], &mut upper[0], tmp);
    }
}

/// Levels `1..` from level 0; with `grid = Some(g)`, levels above `g` stay on level `g`'s grid.
fn build_pyramid(parallel: bool, grid: Option<usize>, levels: &mut [Plane], tmp: &mut Plane) {
    for l in 1..levels.len() {
        let (lower, upper) = levels.split_at_mut(l);
        match grid {
            // Level l on the level-g grid: the REDUCE blur of level l - 1, whose samples
            // would be 2^(l - 1 - g) grid cells apart.
            Some(g) if l > g => {
                atrous(parallel, &lower[l - 1], &mut upper[0], tmp, 1 << (l - 1 - g))
            }
            _ => reduce(parallel, &lower[l - 1], &mut upper[0], tmp),
        }
    }
}

impl From<&Blob> for Detection {
    fn from(b: &Blob) -> Self {
        Self {
            x: b.centroid[0],
            y: b.centroid[1],
            scale: b.radius_px(),
            angle: None,
            response: b.mean_saliency,
            kind: DetectionKind::Blob {
                area_px: b.area_px,
                ground_contact: b.ground_contact,
                bbox: b.bbox,
                mean_saliency: b.mean_saliency,
                descriptor: b.descriptor,
            },
        }
    }
}

/// The saliency feature configuration: [`Saliency`] blobs + [`KnnTracker`].
///
/// [`FeatureStage::step`] predicts no motion; a caller with odometry uses
/// [`SaliencyStage::step_with`] and a [`Prediction`] (an offset, a ground-plane homography,
/// or any pixel map, e.g. Direct Depth through the rover motion).
#[derive(Debug, Clone)]
pub struct SaliencyStage {
    saliency: Saliency,
    tracker: KnnTracker,
    last: Vec<Detection>,
}

impl SaliencyStage {
    /// A stage with validated parameters.
    ///
    /// # Errors
    /// When a parameter is out of range.
    pub fn new(saliency: SaliencyParams, tracker: KnnParams) -> Result<Self, FeatureError> {
        Ok(Self {
            saliency: Saliency::new(saliency)?,
            tracker: KnnTracker::new(tracker)?,
            last: Vec::new(),
        })
    }

    /// The tracker (live tracks, births, deaths).
    #[must_use]
    pub fn tracker(&self) -> &KnnTracker {
        &self.tracker
    }

    /// The saliency model (e.g. its last map).
    #[must_use]
    pub fn saliency(&self) -> &Saliency {
        &self.saliency
    }

    /// [`FeatureStage::step`] with a motion prediction for the tracks.
    pub fn step_with(
        &mut self,
        frame: &GrayImage,
        prediction: &Prediction<'_>,
    ) -> Vec<TrackedFeature> {
        self.last = self.saliency.detect(frame).iter().map(Detection::from).collect();
        self.tracker.step(&self.last, prediction)
    }
}

impl FeatureStage for SaliencyStage {
    fn name(&self) -> &'static str {
        "saliency"
    }

    fn detect(&mut self, frame: &GrayImage) -> Vec<Detection> {
        self.saliency.detect(frame).iter().map(Detection::from).collect()
    }

    fn step(&mut self, frame: &GrayImage) -> Vec<TrackedFeature> {
        self.step_with(frame, &Prediction::Static)
    }

    fn step_predicted(
        &mut self,
        frame: &GrayImage,
        prediction: &Prediction<'_>,
    ) -> Vec<TrackedFeature> {
        self.step_with(frame, prediction)
    }

    fn last_detections(&self) -> &[Detection] {
        &self.last
    }

    fn reset(&mut self) {
        self.tracker.reset();
        self.last.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn textured(w: u32, h: u32) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            let (xf, yf) = (x as f32, y as f32);
            let rock = ((xf - 90.0).powi(2) + (yf - 70.0).powi(2)) < 144.0;
            image::Luma([if rock {
                190
            } else {
                (90.0 + 20.0 * (xf * 0.21).sin() * (yf * 0.17).cos()) as u8
            }])
        })
    }

    #[test]
    fn parallel_and_sequential_maps_are_bit_identical() {
        let img = textured(200, 150);
        let mut seq =
            Saliency::new(SaliencyParams { parallel: false, ..SaliencyParams::default() }).unwrap();
        let mut par = Saliency::new(SaliencyParams::default()).unwrap();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let a = seq.detect(&img);
        let b = pool.install(|| par.detect(&img));
        assert!(!a.is_empty());
        assert_eq!(a, b);
        assert_eq!(seq.map().unwrap().values, par.map().unwrap().values);
        // Buffers are reused: a second, different frame gives what a fresh model gives.
        let img2 = textured(64, 80);
        let again = seq.detect(&img2);
        let fresh = Saliency::new(SaliencyParams { parallel: false, ..SaliencyParams::default() })
            .unwrap()
            .detect(&img2);
        assert_eq!(again, fresh);
    }

    #[test]
    fn every_parallel_pass_is_bit_identical_on_a_frame_of_many_regions() {
        // 512 x 512: a 128 x 128 map (row-parallel passes), thousands of tree nodes (the
        // halved selection) and hundreds of stable regions (the halved blob statistics).
        // Rocks of many sizes and brightnesses on a 21 x 21 grid, on a rippled ground.
        let hash = |i: u32, j: u32| (i.wrapping_mul(2_654_435_761) ^ j.wrapping_mul(40_503)) >> 7;
        let img = GrayImage::from_fn(512, 512, |x, y| {
            let (i, j) = (x / 24, y / 24);
            let r = 2.0 + (hash(i, j) % 9) as f32;
            let (cx, cy) = (i as f32 * 24.0 + 12.0, j as f32 * 24.0 + 12.0);
            let (xf, yf) = (x as f32, y as f32);
            let v = if (xf - cx).powi(2) + (yf - cy).powi(2) < r * r {
                120.0 + (hash(j, i) % 120) as f32
            } else {
                70.0 + 10.0 * (xf * 0.3).sin() * (yf * 0.23).cos()
            };
            image::Luma([v as u8])
        });
        for base in [SaliencyParams::default(), SaliencyParams::planetary()] {
            let mut seq =
                Saliency::new(SaliencyParams { parallel: false, ..base.clone() }).unwrap();
            let mut par = Saliency::new(base).unwrap();
            let a = seq.detect(&img);
            for threads in [2, 3] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                let b = pool.install(|| par.detect(&img));
                assert!(a.len() > 64, "{}", a.len());
                assert_eq!(a, b, "{threads} threads");
                assert_eq!(seq.map().unwrap().values, par.map().unwrap().values);
            }
        }
    }

    #[test]
    fn the_rock_is_the_most_salient_blob() {
        // Disc of radius 12 at (90, 70); the centroid is weighted by saliency at level 1 or 2
        // (2 or 4 px cells), so allow 3 px.
        for params in [SaliencyParams::default(), SaliencyParams::planetary()] {
            let blobs = Saliency::new(params.clone()).unwrap().detect(&textured(200, 150));
            let b = &blobs[0];
            let near = (b.centroid[0] - 90.0).abs() < 3.0 && (b.centroid[1] - 70.0).abs() < 3.0;
            assert!(near, "{b:?}");
            assert!(b.ground_contact[1] > b.centroid[1], "{b:?}");
        }
        // The one cut of `planetary()` takes the whole disc: its lowest row is near the rim
        // (y = 82). The default's most stable region of this smooth bump is its core.
        let b = Saliency::new(SaliencyParams::planetary()).unwrap().detect(&textured(200, 150))[0];
        assert!(b.ground_contact[1] > 75.0, "{b:?}");
    }

    #[test]
    fn rgb_frames_use_the_colour_channels() {
        // A red disc on a green ground of the same intensity: invisible to the intensity
        // channel, salient in red-green.
        let img = RgbImage::from_fn(128, 128, |x, y| {
            let d2 = (x as f32 - 40.0).powi(2) + (y as f32 - 80.0).powi(2);
            if d2 < 64.0 { image::Rgb([150, 0, 0]) } else { image::Rgb([0, 150, 0]) }
        });
        let mut s = Saliency::new(SaliencyParams {
            equalisation: ContrastEqualisation::Off,
            ..SaliencyParams::default()
        })
        .unwrap();
        let blobs = s.detect_rgb(&img);
        assert!(!blobs.is_empty());
        assert!(
            (blobs[0].centroid[0] - 40.0).abs() < 3.0 && (blobs[0].centroid[1] - 80.0).abs() < 3.0,
            "{:?}",
            blobs[0]
        );
    }

    #[test]
    fn the_stage_keeps_ids_through_the_feature_stage_trait() {
        // Two rocks; the second frame is shifted 6 px right, which the prediction knows. The
        // stage as the pipeline configures it (`planetary()`: one cut for the frame, so the
        // two identical discs give blobs of one area; the default's stable regions of these
        // smooth bumps are cut at levels that differ with the sub-pixel position).
        let frame = |dx: f32| {
            GrayImage::from_fn(160, 120, |x, y| {
                let (xf, yf) = (x as f32 - dx, y as f32);
                let rock = |cx: f32, cy: f32| (xf - cx).powi(2) + (yf - cy).powi(2) < 64.0;
                image::Luma([if rock(50.0, 60.0) || rock(110.0, 50.0) { 200 } else { 70 }])
            })
        };
        let knn = KnnParams { confirm_after: 1, ..KnnParams::default() };
        let mut stage = SaliencyStage::new(SaliencyParams::planetary(), knn).unwrap();
        let first = stage.step(&frame(0.0));
        assert_eq!(first.len(), 2, "{:?}", stage.last_detections());
        let second = stage.step_with(&frame(6.0), &Prediction::Offset([6.0, 0.0]));
        assert_eq!(
            first.iter().map(|f| f.id).collect::<Vec<_>>(),
            second.iter().map(|f| f.id).collect::<Vec<_>>()
        );
        // The reported pixel is the ground contact: below the blob's centroid.
        let d = &stage.last_detections()[0];
        assert!(second.iter().any(|f| f.pixel[1] > d.y));
        let mut boxed: Box<dyn FeatureStage> = Box::new(stage);
        boxed.reset();
        assert_eq!(boxed.name(), "saliency");
        assert!(boxed.step(&frame(0.0)).iter().all(|f| f.id.0 >= 2), "ids are never reused");
    }

    #[test]
    fn bad_parameters_are_named() {
        let check = |p: SaliencyParams, name: &str| {
            let e = Saliency::new(p).unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        };
        check(SaliencyParams { map_level: 3, ..SaliencyParams::default() }, "saliency.map_level");
        check(
            SaliencyParams { blob_level: 2, map_level: 1, ..SaliencyParams::default() },
            "saliency.blob_level",
        );
        let mut p = SaliencyParams::default();
        p.gabor.wavelength_px = 2.0;
        check(p, "saliency.gabor.wavelength_px");
        let weights = ChannelWeights { intensity: 0.0, orientation: 0.0, colour: 1.0 };
        check(SaliencyParams { weights, ..SaliencyParams::default() }, "saliency.weights");
        check(
            SaliencyParams {
                equalisation: ContrastEqualisation::Stretch {
                    low_percent: 50.0,
                    high_percent: 10.0,
                },
                ..SaliencyParams::default()
            },
            "saliency.equalisation",
        );
    }
}
