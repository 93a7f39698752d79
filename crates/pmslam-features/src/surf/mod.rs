//! SURF (Bay, Ess, Tuytelaars, Van Gool, "Speeded-Up Robust Features", CVIU 110(3), 2008):
//! the Fast-Hessian detector, orientation, the 64-D descriptor, brute-force matching, and
//! [`SurfStage`], the SURF [`FeatureStage`].
//!
//! Start from [`Surf`] (detector + descriptor sharing one integral image) or [`SurfStage`]
//! (that plus a [`DescriptorTracker`]).
//!
//! Threads: each call runs on the current rayon pool, the global one unless it is made
//! inside [`rayon::ThreadPool::install`] (install a one-thread pool to run single-threaded);
//! a call from outside any pool enters it once. The output is the same bit for bit on any
//! number of threads. CPU kernels: AVX2 (and AVX-512F for the refinement) are chosen at run
//! time, with the same bits as the portable code; the environment variables
//! `PMSLAM_SURF_PORTABLE` (portable code only) and `PMSLAM_SURF_NO_AVX512` (AVX2 only) force
//! the others.

mod descriptor;
mod hessian;
mod integral;
mod matcher;
mod simd;

use image::GrayImage;

pub use descriptor::{
    DESCRIPTOR_HAAR_SIDE, DESCRIPTOR_LEN, DESCRIPTOR_SIGMA, DESCRIPTOR_WINDOW, Descriptor,
    DescriptorParams, ORIENTATION_HAAR_SIDE, ORIENTATION_RADIUS, ORIENTATION_SIGMA,
    ORIENTATION_WINDOW, OrientationMethod, SAMPLES_PER_SUBREGION, SUBREGIONS, SurfDescriptor,
};
pub use hessian::{
    BASE_FILTER_SIDE, FastHessian, HESSIAN_DXY_WEIGHT, HessianParams, Keypoint, LAYERS_PER_OCTAVE,
    MAX_OCTAVES, SIGMA_PER_FILTER_SIDE, ScaleInterpolation, filter_side,
};
pub use integral::IntegralImage;
pub use matcher::{Match, Matcher, MatcherParams, squared_distance};

use crate::track::{DescriptorTracker, TrackerParams};
use crate::{Detection, DetectionKind, FeatureError, FeatureStage, TrackedFeature};

/// The most items one rayon task of a SURF loop takes, `items`, when the pool has more than
/// one worker. Short tasks keep the workers even when one of them is slowed or preempted part
/// way through a loop (a shared machine): the other takes the rest instead of waiting at the
/// join for a long task. With one worker each loop stays one task.
pub(crate) fn task_len(items: usize) -> usize {
    if rayon::current_num_threads() > 1 { items } else { usize::MAX }
}

/// Runs `op` on a worker of the current rayon pool (the global one when called from outside
/// any pool), entering the pool once for all of `op`'s parallel loops: from outside, each loop
/// would enter it by itself (a cross-thread hand-over and wake-up each), and the serial steps
/// between them would run while the workers sleep. Inside a pool `op` just runs.
pub(crate) fn on_pool<R: Send>(op: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() { op() } else { rayon::scope(|_| op()) }
}

/// The xorshift64 generator (shifts 13, 7, 17) the unit tests draw their data from: each call
/// steps the state and returns it.
#[cfg(test)]
pub(crate) fn xorshift(seed: u64) -> impl FnMut() -> u64 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}

/// All SURF tuning: detector and descriptor.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SurfParams {
    /// Fast-Hessian detector.
    pub hessian: HessianParams,
    /// Orientation and descriptor.
    pub descriptor: DescriptorParams,
}

/// Keypoints and their descriptors, in the same order (strongest first).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SurfFeatures {
    /// The interest points, with orientation set (unless upright).
    pub keypoints: Vec<Keypoint>,
    /// One descriptor per keypoint.
    pub descriptors: Vec<Descriptor>,
}

/// SURF detector + descriptor with a reusable integral image and response layers.
///
/// ```
/// use pmslam_features::surf::{Surf, SurfParams};
///
/// // A dark disc on a bright background: one blob.
/// let img = image::GrayImage::from_fn(64, 64, |x, y| {
///     let d2 = (x as f32 - 31.0).powi(2) + (y as f32 - 30.0).powi(2);
///     image::Luma([if d2 < 16.0 { 40 } else { 200 }])
/// });
/// let mut surf = Surf::new(SurfParams::default())?;
/// let found = surf.detect_and_describe(&img);
/// let best = &found.keypoints[0];
/// assert!((best.x - 31.0).abs() < 0.5 && (best.y - 30.0).abs() < 0.5);
/// assert!(best.laplacian_positive); // dark blob
/// # Ok::<(), pmslam_features::FeatureError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Surf {
    hessian: FastHessian,
    descriptor: SurfDescriptor,
    integral: IntegralImage,
}

impl Surf {
    /// A SURF extractor with validated parameters.
    ///
    /// # Errors
    /// When a parameter is out of range.
    pub fn new(params: SurfParams) -> Result<Self, FeatureError> {
        Ok(Self {
            hessian: FastHessian::new(params.hessian)?,
            descriptor: SurfDescriptor::new(params.descriptor)?,
            integral: IntegralImage::new(),
        })
    }

    /// Detector parameters.
    #[must_use]
    pub fn hessian_params(&self) -> &HessianParams {
        self.hessian.params()
    }

    /// Descriptor parameters.
    #[must_use]
    pub fn descriptor_params(&self) -> &DescriptorParams {
        self.descriptor.params()
    }

    /// Interest points only (no orientation), strongest first.
    pub fn detect(&mut self, image: &GrayImage) -> Vec<Keypoint> {
        on_pool(|| {
            self.integral.compute(image);
            self.hessian.detect(&self.integral)
        })
    }

    /// Orientations and descriptors of `keypoints` found in the image last passed to
    /// [`Surf::detect`] (its integral image is kept).
    pub fn describe(&self, keypoints: &mut [Keypoint]) -> Vec<Descriptor> {
        self.descriptor.describe(&self.integral, keypoints)
    }

    /// Detection followed by description.
    pub fn detect_and_describe(&mut self, image: &GrayImage) -> SurfFeatures {
        on_pool(|| {
            let mut keypoints = self.detect(image);
            let descriptors = self.describe(&mut keypoints);
            SurfFeatures { keypoints, descriptors }
        })
    }

    /// The integral image of the last frame.
    #[must_use]
    pub fn integral(&self) -> &IntegralImage {
        &self.integral
    }
}

impl From<&Keypoint> for Detection {
    fn from(kp: &Keypoint) -> Self {
        Self {
            x: f64::from(kp.x),
            y: f64::from(kp.y),
            scale: f64::from(kp.scale),
            angle: kp.angle.map(f64::from),
            response: f64::from(kp.response),
            kind: DetectionKind::Surf { laplacian_positive: kp.laplacian_positive },
        }
    }
}

/// The SURF feature configuration: [`Surf`] + [`DescriptorTracker`].
#[derive(Debug, Clone)]
pub struct SurfStage {
    surf: Surf,
    tracker: DescriptorTracker,
    last: Vec<Detection>,
}

impl SurfStage {
    /// A stage with validated parameters.
    ///
    /// # Errors
    /// When a parameter is out of range.
    pub fn new(surf: SurfParams, tracker: TrackerParams) -> Result<Self, FeatureError> {
        Ok(Self {
            surf: Surf::new(surf)?,
            tracker: DescriptorTracker::new(tracker)?,
            last: Vec::new(),
        })
    }

    /// The tracker (e.g. to inspect the number of live tracks).
    #[must_use]
    pub fn tracker(&self) -> &DescriptorTracker {
        &self.tracker
    }
}

impl FeatureStage for SurfStage {
    fn name(&self) -> &'static str {
        "surf"
    }

    fn detect(&mut self, frame: &GrayImage) -> Vec<Detection> {
        self.surf.detect_and_describe(frame).keypoints.iter().map(Detection::from).collect()
    }

    fn step(&mut self, frame: &GrayImage) -> Vec<TrackedFeature> {
        let found = self.surf.detect_and_describe(frame);
        self.last = found.keypoints.iter().map(Detection::from).collect();
        let pixels: Vec<[f64; 2]> = self.last.iter().map(|d| [d.x, d.y]).collect();
        self.tracker.step(&pixels, &found.descriptors)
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
    use super::{on_pool, task_len};

    #[test]
    fn on_pool_runs_on_a_worker_from_outside_and_in_place_inside() {
        // The test thread is no rayon worker: `on_pool` moves the work onto one.
        assert!(rayon::current_thread_index().is_none());
        assert!(on_pool(|| rayon::current_thread_index().is_some()));
        // Inside a pool it stays on the calling worker.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        pool.install(|| {
            let here = rayon::current_thread_index();
            assert_eq!(on_pool(rayon::current_thread_index), here);
        });
    }

    #[test]
    fn task_len_bounds_tasks_only_with_several_workers() {
        for (threads, expected) in [(1, usize::MAX), (2, 16)] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            assert_eq!(pool.install(|| task_len(16)), expected);
        }
    }
}
