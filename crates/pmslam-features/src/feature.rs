//! The feature types every configuration produces, and the [`FeatureStage`] trait the pipeline
//! drives, so it can swap SURF for saliency blobs without knowing which one runs.

use image::GrayImage;

/// Which detector produced a [`Detection`], with what only that detector knows.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum DetectionKind {
    /// A SURF (Fast-Hessian) interest point.
    Surf {
        /// Sign of the Laplacian (trace of the Hessian) at the point: `true` when
        /// `Dxx + Dyy > 0`, i.e. a dark blob on a brighter surround; `false` for a bright blob.
        laplacian_positive: bool,
    },
    /// A saliency blob (region of interest); the [`Detection`]'s `x`, `y` are its centroid.
    /// See [`crate::saliency::Blob`] for the conventions.
    Blob {
        /// Area of the region in pixels.
        area_px: f64,
        /// The lowest pixel `[x, y]` of the region (where a rock meets the ground: the point
        /// Direct Depth can map).
        ground_contact: [f64; 2],
        /// Bounding box `[x_min, y_min, x_max, y_max]`, pixel edges.
        bbox: [f64; 4],
        /// Mean saliency over the region (also the detection's `response`).
        mean_saliency: f64,
        /// Shape and intensity statistics.
        descriptor: crate::saliency::BlobDescriptor,
    },
}

/// One feature found in one frame, in pixel coordinates.
///
/// Pixel convention (as the peers' CSV files): `x` = column, `y` = row, `(0, 0)` = the centre
/// of the top-left pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Column, pixels.
    pub x: f64,
    /// Row, pixels.
    pub y: f64,
    /// Characteristic scale in pixels: for SURF the Gaussian sigma `1.2 L / 9` of the box
    /// filter side `L`; for a blob the equivalent radius `sqrt(area / pi)`.
    pub scale: f64,
    /// Orientation in radians in `[0, 2 pi)`, measured from the +x (column) axis towards +y
    /// (down the image); `None` when the detector assigns none (U-SURF, blobs).
    pub angle: Option<f64>,
    /// Detector strength; larger is stronger (SURF: the Hessian determinant).
    pub response: f64,
    /// The detector and its extra data.
    pub kind: DetectionKind,
}

/// Identifier of a track; unique within one tracker (one [`FeatureStage`]) for its lifetime.
///
/// A pipeline that switches between stages namespaces the ids itself (e.g. by stage index).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TrackId(pub u64);

/// A confirmed track's observation in the current frame: what the EKF consumes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedFeature {
    /// The track; the same physical feature keeps its id from frame to frame.
    pub id: TrackId,
    /// `[x, y]` in pixels (convention of [`Detection`]).
    pub pixel: [f64; 2],
    /// Match quality in `[0, 1]`, 1 = best; each tracker documents its definition.
    pub quality: f64,
    /// Number of consecutive frames the track has been matched in (1 = first seen now).
    pub age: u32,
}

/// One feature configuration (detector + tracker) as the pipeline sees it.
///
/// Both calls are infallible: a frame without usable features (empty, too small, constant)
/// gives empty vectors.
pub trait FeatureStage: std::fmt::Debug + Send {
    /// Short stable name, e.g. `"surf"`, for logs and reports.
    fn name(&self) -> &'static str;

    /// Detects features in `frame` without touching the tracker's state.
    fn detect(&mut self, frame: &GrayImage) -> Vec<Detection>;

    /// Processes the next frame of a sequence: detects, associates with the existing tracks
    /// and returns the confirmed tracks observed in this frame.
    fn step(&mut self, frame: &GrayImage) -> Vec<TrackedFeature>;

    /// [`FeatureStage::step`] with a prediction of where each pixel of the previous frame
    /// appears in this one (from the rover's odometry). Stages that track by position (the
    /// saliency blobs' k-NN tracker) use it; the default ignores it.
    fn step_predicted(
        &mut self,
        frame: &GrayImage,
        prediction: &crate::knn::Prediction<'_>,
    ) -> Vec<TrackedFeature> {
        let _ = prediction;
        self.step(frame)
    }

    /// The detections of the last [`FeatureStage::step`] (for display and logs).
    fn last_detections(&self) -> &[Detection];

    /// Forgets all tracks (e.g. when the pipeline switches back to this stage); ids keep
    /// increasing, so an old id is never reused.
    fn reset(&mut self);
}
