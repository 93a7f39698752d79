//! The saliency configuration's tracker (paper §3.1: "tracking is performed over subsequent
//! images using k-NN"): each track's pixel is predicted into the new frame from the rover's
//! motion, its `k` nearest detections within a gate (a `kiddo` k-d tree over the frame's
//! detections) are candidates, and candidates are assigned one to one, cheapest first, with a
//! cost that adds the predicted-position error and the change of blob size and brightness.
//!
//! The motion comes from the caller as a [`Prediction`] (an offset, a homography, or any
//! pixel map such as Direct Depth through the odometry), so this crate needs no camera model.

use std::num::NonZeroUsize;

use kiddo::{KdTree, SquaredEuclidean};

use crate::{Detection, DetectionKind, FeatureError, TrackId, TrackedFeature};

/// Where each track's pixel from the previous frame is expected in the current one.
#[derive(Clone, Copy)]
pub enum Prediction<'a> {
    /// No motion.
    Static,
    /// Every pixel moves by `[dx, dy]`.
    Offset([f64; 2]),
    /// `[x', y', w]^T = H [x, y, 1]^T` (row-major), e.g. the ground-plane homography of the
    /// rover's motion; a point mapped to `w <= 0` has no prediction.
    Homography([[f64; 3]; 3]),
    /// Any map; `None` means the point cannot be seen any more (the track is not matched).
    Map(&'a (dyn Fn([f64; 2]) -> Option<[f64; 2]> + Sync)),
}

impl std::fmt::Debug for Prediction<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Static => f.write_str("Static"),
            Self::Offset(d) => f.debug_tuple("Offset").field(d).finish(),
            Self::Homography(h) => f.debug_tuple("Homography").field(h).finish(),
            Self::Map(_) => f.write_str("Map(..)"),
        }
    }
}

impl Prediction<'_> {
    /// The predicted pixel of `p`.
    #[must_use]
    pub fn apply(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        let out = match self {
            Self::Static => Some(p),
            Self::Offset([dx, dy]) => Some([p[0] + dx, p[1] + dy]),
            Self::Homography(h) => {
                let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
                (w > 0.0).then(|| {
                    [
                        (h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w,
                        (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w,
                    ]
                })
            }
            Self::Map(f) => f(p),
        };
        out.filter(|q| q[0].is_finite() && q[1].is_finite())
    }
}

/// Which pixel of a blob the tracker predicts, gates and reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TrackPoint {
    /// The ground-contact point (blobs; other detections use their centre): on the ground
    /// plane, where a ground-plane prediction is exact and Direct Depth applies.
    #[default]
    GroundContact,
    /// The detection's `x`, `y` (a blob's centroid).
    Centre,
}

/// Tuning of [`KnnTracker`].
#[derive(Debug, Clone, PartialEq)]
pub struct KnnParams {
    /// Candidates per track (>= 1). Default 4.
    pub k: usize,
    /// Radius around the prediction within which a detection may match, pixels (> 0).
    /// Default 30 (on the simulated traverse, 2.5° and 0.22 m per frame with 4 % slip, 20 px
    /// gave 150 id switches in 40 frames, 30 px 135, 40 px 125 at 0.3 points less agreement).
    pub gate_px: f64,
    /// Largest accepted size change between frames as `|ln(area' / area)|` (> 0). Default
    /// `ln 2` (halved or doubled).
    pub max_log_area_ratio: f64,
    /// Largest accepted change of a blob's mean intensity (in `[0, 1]` units; > 0). Default 0.25.
    pub max_intensity_change: f64,
    /// Weight of the appearance terms against the position term in the cost (>= 0). Default 0.5.
    pub appearance_weight: f64,
    /// A track is reported once matched in this many consecutive frames (>= 1). Default 2.
    pub confirm_after: u32,
    /// A track survives this many frames without a match. Default 2.
    pub max_missed: u32,
    /// The pixel that is tracked. Default [`TrackPoint::GroundContact`].
    pub point: TrackPoint,
}

impl Default for KnnParams {
    fn default() -> Self {
        Self {
            k: 4,
            gate_px: 30.0,
            max_log_area_ratio: std::f64::consts::LN_2,
            max_intensity_change: 0.25,
            appearance_weight: 0.5,
            confirm_after: 2,
            max_missed: 2,
            point: TrackPoint::GroundContact,
        }
    }
}

impl KnnParams {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`FeatureError::InvalidParameter`] naming the bad field.
    pub fn validate(&self) -> Result<(), FeatureError> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(FeatureError::invalid(name, v, "must be finite and > 0"))
            }
        };
        if self.k == 0 {
            return Err(FeatureError::invalid("knn.k", 0, "must be >= 1"));
        }
        positive("knn.gate_px", self.gate_px)?;
        positive("knn.max_log_area_ratio", self.max_log_area_ratio)?;
        positive("knn.max_intensity_change", self.max_intensity_change)?;
        if !(self.appearance_weight.is_finite() && self.appearance_weight >= 0.0) {
            return Err(FeatureError::invalid(
                "knn.appearance_weight",
                self.appearance_weight,
                "must be finite and >= 0",
            ));
        }
        if self.confirm_after == 0 {
            return Err(FeatureError::invalid("knn.confirm_after", 0, "must be >= 1"));
        }
        Ok(())
    }
}

/// What the tracker compares between frames.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Observation {
    point: [f64; 2],
    area_px: f64,
    /// Mean intensity of a blob; `None` for other detections.
    intensity: Option<f64>,
}

impl Observation {
    fn of(d: &Detection, point: TrackPoint) -> Self {
        match (d.kind, point) {
            (DetectionKind::Blob { area_px, ground_contact, descriptor, .. }, p) => Self {
                point: if p == TrackPoint::GroundContact { ground_contact } else { [d.x, d.y] },
                area_px,
                intensity: Some(descriptor.mean_intensity),
            },
            _ => Self {
                point: [d.x, d.y],
                area_px: std::f64::consts::PI * d.scale * d.scale,
                intensity: None,
            },
        }
    }
}

#[derive(Debug, Clone)]
struct Track {
    id: TrackId,
    last: Observation,
    age: u32,
    missed: u32,
}

/// k-nearest-neighbour tracker with motion prediction, track confirmation, births and deaths.
///
/// ```
/// use pmslam_features::knn::{KnnParams, KnnTracker, Prediction};
/// use pmslam_features::{Detection, DetectionKind};
///
/// let point = |x: f64, y: f64| Detection {
///     x, y, scale: 3.0, angle: None, response: 1.0,
///     kind: DetectionKind::Surf { laplacian_positive: true },
/// };
/// let mut t = KnnTracker::new(KnnParams { confirm_after: 1, ..KnnParams::default() })?;
/// let first = t.step(&[point(100.0, 100.0), point(140.0, 100.0)], &Prediction::Static);
/// // The rover turned: everything moved 30 px left, which the odometry predicts.
/// let second = t.step(&[point(70.5, 100.0), point(110.0, 100.5)], &Prediction::Offset([-30.0, 0.0]));
/// assert_eq!(first[0].id, second[0].id);
/// assert_eq!(first[1].id, second[1].id);
/// # Ok::<(), pmslam_features::FeatureError>(())
/// ```
#[derive(Debug, Clone)]
pub struct KnnTracker {
    params: KnnParams,
    tracks: Vec<Track>,
    next_id: u64,
    births: u64,
    deaths: u64,
    assignments: Vec<TrackId>,
}

impl KnnTracker {
    /// A tracker with validated parameters.
    ///
    /// # Errors
    /// When a parameter is out of range.
    pub fn new(params: KnnParams) -> Result<Self, FeatureError> {
        params.validate()?;
        Ok(Self {
            params,
            tracks: Vec::new(),
            next_id: 0,
            births: 0,
            deaths: 0,
            assignments: Vec::new(),
        })
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &KnnParams {
        &self.params
    }

    /// Number of live tracks (confirmed or not).
    #[must_use]
    pub fn live_tracks(&self) -> usize {
        self.tracks.len()
    }

    /// Tracks started so far.
    #[must_use]
    pub fn births(&self) -> u64 {
        self.births
    }

    /// Tracks dropped so far (missed more than `max_missed` frames, or reset).
    #[must_use]
    pub fn deaths(&self) -> u64 {
        self.deaths
    }

    /// For each detection of the last [`KnnTracker::step`], the track it now belongs to
    /// (matched, or born from it; confirmed or not).
    #[must_use]
    pub fn assignments(&self) -> &[TrackId] {
        &self.assignments
    }

    /// Forgets all tracks (counted as deaths); ids keep increasing.
    pub fn reset(&mut self) {
        self.deaths += self.tracks.len() as u64;
        self.tracks.clear();
        self.assignments.clear();
    }

    /// Associates this frame's detections with the tracks, `prediction` mapping the previous
    /// frame's pixels into this one, and returns the confirmed tracks observed now, ordered by
    /// id. Their `pixel` is the tracked point ([`KnnParams::point`]); `quality` is
    /// `1 - cost / max_cost` of the match (1 = exactly where predicted, same size and
    /// brightness); a track confirmed on its birth frame (`confirm_after` 1) has quality 1.
    pub fn step(
        &mut self,
        detections: &[Detection],
        prediction: &Prediction<'_>,
    ) -> Vec<TrackedFeature> {
        let p = &self.params;
        let obs: Vec<Observation> =
            detections.iter().map(|d| Observation::of(d, p.point)).collect();
        let mut tree: KdTree<f64, 2> = KdTree::new();
        for (i, o) in obs.iter().enumerate() {
            tree.add(&o.point, i as u64);
        }
        let k = NonZeroUsize::new(p.k).unwrap_or(NonZeroUsize::MIN);
        let max_cost = 1.0 + 2.0 * p.appearance_weight;
        let mut candidates: Vec<(f64, usize, usize)> = Vec::new();
        for (j, track) in self.tracks.iter().enumerate() {
            let Some(q) = prediction.apply(track.last.point) else { continue };
            for nn in tree.nearest_n_within::<SquaredEuclidean>(&q, p.gate_px * p.gate_px, k, true)
            {
                let i = nn.item as usize;
                let o = &obs[i];
                let dist = nn.distance.sqrt() / p.gate_px;
                let log_area = (o.area_px / track.last.area_px).ln().abs() / p.max_log_area_ratio;
                let di = match (o.intensity, track.last.intensity) {
                    (Some(a), Some(b)) => (a - b).abs() / p.max_intensity_change,
                    _ => 0.0,
                };
                if !(log_area <= 1.0 && di <= 1.0) {
                    continue;
                }
                candidates.push((dist + p.appearance_weight * (log_area + di), j, i));
            }
        }
        // Cheapest first; ties by track then detection, so the result is deterministic.
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut track_matched = vec![false; self.tracks.len()];
        let mut det_track: Vec<Option<TrackId>> = vec![None; obs.len()];
        let mut out = Vec::new();
        for (cost, j, i) in candidates {
            if track_matched[j] || det_track[i].is_some() {
                continue;
            }
            track_matched[j] = true;
            let track = &mut self.tracks[j];
            det_track[i] = Some(track.id);
            track.age = if track.missed == 0 { track.age.saturating_add(1) } else { 1 };
            track.missed = 0;
            track.last = obs[i];
            if track.age >= p.confirm_after {
                let quality = (1.0 - cost / max_cost).clamp(0.0, 1.0);
                out.push(TrackedFeature {
                    id: track.id,
                    pixel: obs[i].point,
                    quality,
                    age: track.age,
                });
            }
        }
        let max_missed = p.max_missed;
        let mut died = 0u64;
        let mut j = 0;
        self.tracks.retain_mut(|t| {
            let keep = track_matched[j] || {
                t.missed += 1;
                t.missed <= max_missed
            };
            j += 1;
            died += u64::from(!keep);
            keep
        });
        self.deaths += died;
        let confirm_now = p.confirm_after <= 1;
        for (i, slot) in det_track.iter_mut().enumerate() {
            if slot.is_none() {
                let id = TrackId(self.next_id);
                self.next_id += 1;
                self.births += 1;
                self.tracks.push(Track { id, last: obs[i], age: 1, missed: 0 });
                *slot = Some(id);
                if confirm_now {
                    out.push(TrackedFeature { id, pixel: obs[i].point, quality: 1.0, age: 1 });
                }
            }
        }
        self.assignments = det_track.into_iter().flatten().collect();
        out.sort_by_key(|f| f.id);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::saliency::BlobDescriptor;

    fn blob(x: f64, y: f64, area_px: f64, intensity: f64) -> Detection {
        Detection {
            x,
            y: y - 5.0,
            scale: (area_px / std::f64::consts::PI).sqrt(),
            angle: None,
            response: 1.0,
            kind: DetectionKind::Blob {
                area_px,
                ground_contact: [x, y],
                bbox: [x - 5.0, y - 10.0, x + 5.0, y],
                mean_saliency: 1.0,
                descriptor: BlobDescriptor {
                    mean_intensity: intensity,
                    ..BlobDescriptor::default()
                },
            },
        }
    }

    fn ids(v: &[TrackedFeature]) -> Vec<u64> {
        v.iter().map(|f| f.id.0).collect()
    }

    #[test]
    fn the_prediction_decides_between_two_neighbours() {
        // Two equal blobs 16 px apart; all moved 16 px right. Without the prediction the
        // left track would take the right blob's old place; with it both keep their ids.
        let params = KnnParams { confirm_after: 1, gate_px: 30.0, ..KnnParams::default() };
        let frames = [
            [blob(100.0, 50.0, 100.0, 0.5), blob(116.0, 50.0, 100.0, 0.5)],
            [blob(116.0, 50.0, 100.0, 0.5), blob(132.0, 50.0, 100.0, 0.5)],
        ];
        let mut t = KnnTracker::new(params.clone()).unwrap();
        t.step(&frames[0], &Prediction::Static);
        let moved = t.step(&frames[1], &Prediction::Offset([16.0, 0.0]));
        assert_eq!(ids(&moved), vec![0, 1]);
        assert_eq!(moved[0].pixel, [116.0, 50.0]);
        assert!((moved[0].quality - 1.0).abs() < 1e-12);
        let mut t = KnnTracker::new(params).unwrap();
        t.step(&frames[0], &Prediction::Static);
        let naive = t.step(&frames[1], &Prediction::Static);
        // Static: track 1 (at 116) takes the blob at 116 (cost 0); track 0 has no other
        // candidate within 30 px except 132 (32 px away): unmatched; blob 132 is a birth.
        assert_eq!(ids(&naive), vec![1, 2]);
    }

    #[test]
    fn appearance_gates_reject_size_and_brightness_jumps() {
        let mut t =
            KnnTracker::new(KnnParams { confirm_after: 1, ..KnnParams::default() }).unwrap();
        t.step(&[blob(50.0, 50.0, 100.0, 0.5)], &Prediction::Static);
        // 2.5x the area: beyond ln 2 -> a new track.
        assert_eq!(ids(&t.step(&[blob(50.0, 50.0, 250.0, 0.5)], &Prediction::Static)), vec![1]);
        // A brightness jump of 0.3 > 0.25 -> a new track.
        assert_eq!(ids(&t.step(&[blob(50.0, 50.0, 250.0, 0.8)], &Prediction::Static)), vec![2]);
        assert_eq!(t.births(), 3);
    }

    #[test]
    fn confirmation_births_and_deaths() {
        let mut t = KnnTracker::new(KnnParams::default()).unwrap(); // confirm 2, max_missed 2
        assert!(t.step(&[blob(10.0, 10.0, 50.0, 0.5)], &Prediction::Static).is_empty());
        assert_eq!(ids(&t.step(&[blob(11.0, 10.0, 50.0, 0.5)], &Prediction::Static)), vec![0]);
        assert_eq!(t.assignments(), &[TrackId(0)]);
        for _ in 0..3 {
            t.step(&[], &Prediction::Static);
        }
        assert_eq!((t.live_tracks(), t.births(), t.deaths()), (0, 1, 1));
        // A prediction that leaves the image (None) leaves the track unmatched.
        let gone = |_: [f64; 2]| None;
        t.step(&[blob(10.0, 10.0, 50.0, 0.5)], &Prediction::Static);
        t.step(&[blob(10.0, 10.0, 50.0, 0.5)], &Prediction::Map(&gone));
        assert_eq!(t.assignments(), &[TrackId(2)]);
    }

    #[test]
    fn a_homography_prediction_is_applied_projectively() {
        let h = [[2.0, 0.0, 1.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]];
        assert_eq!(Prediction::Homography(h).apply([4.0, 6.0]), Some([4.5, 6.0]));
        let behind = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]];
        assert_eq!(Prediction::Homography(behind).apply([4.0, 6.0]), None);
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = KnnTracker::new(KnnParams { gate_px: 0.0, ..KnnParams::default() }).unwrap_err();
        assert!(e.to_string().contains("knn.gate_px"), "{e}");
        let e = KnnTracker::new(KnnParams { k: 0, ..KnnParams::default() }).unwrap_err();
        assert!(e.to_string().contains("knn.k"), "{e}");
    }
}
