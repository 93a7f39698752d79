//! Feature detection and tracking for pmslam: the paper's two feature configurations (§2.3,
//! §3.1) behind one interface.
//!
//! - [`surf`]: SURF after Bay et al. (CVIU 2008): Fast-Hessian detector on an integral image,
//!   orientation, 64-D descriptor, brute-force matcher; [`surf::SurfStage`] adds a tracker.
//! - [`track`]: trackers that keep track ids across frames ([`track::DescriptorTracker`]).
//! - [`saliency`]: Itti-Koch-Niebur saliency maps and their blobs; [`saliency::SaliencyStage`]
//!   adds the k-NN tracker of [`knn`] ([`knn::KnnTracker`], motion-predicted association).
//! - [`feature`]: the types every configuration shares ([`Detection`], [`TrackedFeature`])
//!   and the [`FeatureStage`] trait the pipeline drives, so it can switch configurations
//!   without knowing which one runs.
//! - [`gray`]: loading frames as 8-bit grayscale (what is converted, what is refused).
//!
//! ```
//! use pmslam_features::{FeatureStage, surf::{SurfParams, SurfStage}, track::TrackerParams};
//!
//! // A textured frame, then the same frame shifted right by 2 px.
//! let frame = |shift: u32| image::GrayImage::from_fn(96, 96, |x, y| {
//!     let (x, y) = (x.wrapping_sub(shift) as f32, y as f32);
//!     image::Luma([(128.0 + 60.0 * (x * 0.31).sin() * (y * 0.23).cos()) as u8])
//! });
//! let mut stage: Box<dyn FeatureStage> =
//!     Box::new(SurfStage::new(SurfParams::default(), TrackerParams::default())?);
//! assert!(!stage.detect(&frame(0)).is_empty());
//! let mut tracked = Vec::new();
//! for k in 0..3 {
//!     tracked = stage.step(&frame(k));
//! }
//! // After three frames the tracks matched in all of them are confirmed.
//! assert!(!tracked.is_empty());
//! # Ok::<(), pmslam_features::FeatureError>(())
//! ```
#![deny(missing_docs)]

mod error;
pub mod feature;
pub mod gray;
pub mod knn;
pub mod saliency;
pub mod surf;
pub mod track;

pub use error::FeatureError;
pub use feature::{Detection, DetectionKind, FeatureStage, TrackId, TrackedFeature};
