//! Trackers: turn per-frame detections into tracks with stable ids.
//!
//! [`DescriptorTracker`] is the SURF configuration's tracker (paper §3.1): descriptors are
//! matched frame to frame, and the Euclidean distance threshold rejects outliers over several
//! frames, since a track is only reported once it has been matched in `confirm_after`
//! consecutive frames.

use crate::surf::{Descriptor, Matcher, MatcherParams};
use crate::{FeatureError, TrackId, TrackedFeature};

/// Tuning of [`DescriptorTracker`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerParams {
    /// Frame-to-frame matching. Default: Laplacian check, distance threshold 0.4, ratio 0.8,
    /// mutual check.
    pub matcher: MatcherParams,
    /// A track is reported once matched in this many consecutive frames (>= 1; 1 reports
    /// every detection). Default 3.
    pub confirm_after: u32,
    /// A track survives this many frames without a match before it is dropped; a missed
    /// frame resets the consecutive count. Default 1.
    pub max_missed: u32,
    /// Reject a match that moved more than this many pixels since the track's last
    /// observation. Default `None` (descriptor tests only, as in the paper).
    pub max_motion_px: Option<f64>,
}

impl Default for TrackerParams {
    fn default() -> Self {
        Self {
            matcher: MatcherParams { max_distance: Some(0.4), ..MatcherParams::default() },
            confirm_after: 3,
            max_missed: 1,
            max_motion_px: None,
        }
    }
}

impl TrackerParams {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`FeatureError::InvalidParameter`] naming the bad field.
    pub fn validate(&self) -> Result<(), FeatureError> {
        self.matcher.validate()?;
        if self.confirm_after == 0 {
            return Err(FeatureError::invalid("tracker.confirm_after", 0, "must be >= 1"));
        }
        if let Some(m) = self.max_motion_px
            && !(m.is_finite() && m > 0.0)
        {
            return Err(FeatureError::invalid(
                "tracker.max_motion_px",
                m,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }
}

#[derive(Debug, Clone)]
struct Track {
    id: TrackId,
    descriptor: Descriptor,
    pixel: [f64; 2],
    /// Consecutive frames matched (1 = created this frame).
    age: u32,
    /// Frames since the last match.
    missed: u32,
}

/// Descriptor-matching tracker with track confirmation.
#[derive(Debug, Clone)]
pub struct DescriptorTracker {
    params: TrackerParams,
    matcher: Matcher,
    tracks: Vec<Track>,
    next_id: u64,
}

impl DescriptorTracker {
    /// A tracker with validated parameters.
    ///
    /// # Errors
    /// When a parameter is out of range.
    pub fn new(params: TrackerParams) -> Result<Self, FeatureError> {
        params.validate()?;
        Ok(Self {
            matcher: Matcher::new(params.matcher.clone())?,
            params,
            tracks: Vec::new(),
            next_id: 0,
        })
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &TrackerParams {
        &self.params
    }

    /// Number of live tracks (confirmed or not).
    #[must_use]
    pub fn live_tracks(&self) -> usize {
        self.tracks.len()
    }

    /// Forgets all tracks; ids keep increasing.
    pub fn reset(&mut self) {
        self.tracks.clear();
    }

    /// Associates this frame's detections (`pixels[i]` described by `descriptors[i]`) with
    /// the tracks and returns the confirmed tracks observed now, ordered by id.
    ///
    /// `quality` = `1 - d / d_max`, `d` the descriptor distance of this frame's match and
    /// `d_max` the matcher's `max_distance` (2, the largest distance between unit vectors,
    /// when unset). Extra pixels or descriptors beyond the shorter slice are ignored.
    pub fn step(&mut self, pixels: &[[f64; 2]], descriptors: &[Descriptor]) -> Vec<TrackedFeature> {
        let n = pixels.len().min(descriptors.len());
        let (pixels, descriptors) = (&pixels[..n], &descriptors[..n]);
        let train: Vec<Descriptor> = self.tracks.iter().map(|t| t.descriptor).collect();
        let matches = self.matcher.match_descriptors(descriptors, &train);
        let d_max = f64::from(self.params.matcher.max_distance.unwrap_or(2.0));
        let mut matched_track = vec![false; self.tracks.len()];
        let mut used_detection = vec![false; n];
        let mut out = Vec::new();
        for m in matches {
            let track = &mut self.tracks[m.train];
            let p = pixels[m.query];
            if let Some(limit) = self.params.max_motion_px
                && (p[0] - track.pixel[0]).hypot(p[1] - track.pixel[1]) > limit
            {
                continue;
            }
            matched_track[m.train] = true;
            used_detection[m.query] = true;
            track.age = if track.missed == 0 { track.age.saturating_add(1) } else { 1 };
            track.missed = 0;
            track.pixel = p;
            track.descriptor = descriptors[m.query];
            if track.age >= self.params.confirm_after {
                let quality = (1.0 - f64::from(m.distance) / d_max).clamp(0.0, 1.0);
                out.push(TrackedFeature { id: track.id, pixel: p, quality, age: track.age });
            }
        }
        // Unmatched tracks age out; unmatched detections start tentative tracks.
        let max_missed = self.params.max_missed;
        let mut k = 0;
        self.tracks.retain_mut(|t| {
            let keep = if matched_track[k] {
                true
            } else {
                t.missed += 1;
                t.missed <= max_missed
            };
            k += 1;
            keep
        });
        for (i, used) in used_detection.iter().enumerate() {
            if !used {
                let id = TrackId(self.next_id);
                self.next_id += 1;
                self.tracks.push(Track {
                    id,
                    descriptor: descriptors[i],
                    pixel: pixels[i],
                    age: 1,
                    missed: 0,
                });
                if self.params.confirm_after <= 1 {
                    out.push(TrackedFeature { id, pixel: pixels[i], quality: 1.0, age: 1 });
                }
            }
        }
        out.sort_by_key(|f| f.id);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surf::DESCRIPTOR_LEN;

    fn desc(k: usize) -> Descriptor {
        let mut values = [0.0f32; DESCRIPTOR_LEN];
        values[k % DESCRIPTOR_LEN] = 1.0;
        Descriptor { values, laplacian_positive: true }
    }

    #[test]
    fn a_track_is_confirmed_after_k_frames_and_keeps_its_id() {
        let mut t = DescriptorTracker::new(TrackerParams::default()).unwrap();
        let d = [desc(0), desc(1)];
        assert!(t.step(&[[1.0, 1.0], [5.0, 5.0]], &d).is_empty()); // age 1
        assert!(t.step(&[[2.0, 1.0], [6.0, 5.0]], &d).is_empty()); // age 2
        let third = t.step(&[[3.0, 1.0], [7.0, 5.0]], &d); // age 3: confirmed
        assert_eq!(third.len(), 2);
        assert_eq!(third[0].id, TrackId(0));
        assert_eq!(third[0].pixel, [3.0, 1.0]);
        assert_eq!(third[0].age, 3);
        assert!((third[0].quality - 1.0).abs() < 1e-9); // identical descriptors
        assert_eq!(third[1].id, TrackId(1));
    }

    #[test]
    fn a_one_frame_outlier_is_never_reported() {
        let mut t = DescriptorTracker::new(TrackerParams::default()).unwrap();
        t.step(&[[1.0, 1.0]], &[desc(0)]);
        t.step(&[[1.0, 1.0], [9.0, 9.0]], &[desc(0), desc(7)]); // desc(7): a one-frame ghost
        let out = t.step(&[[1.0, 1.0]], &[desc(0)]);
        assert_eq!(out.iter().map(|f| f.id).collect::<Vec<_>>(), vec![TrackId(0)]);
    }

    #[test]
    fn a_missed_frame_resets_confirmation_and_a_long_gap_drops_the_track() {
        let mut t = DescriptorTracker::new(TrackerParams::default()).unwrap();
        for _ in 0..3 {
            t.step(&[[1.0, 1.0]], &[desc(0)]);
        }
        t.step(&[], &[]); // missed once: kept (max_missed = 1), count reset
        let back = t.step(&[[1.0, 1.0]], &[desc(0)]);
        assert!(back.is_empty(), "{back:?}");
        assert_eq!(t.live_tracks(), 1);
        t.step(&[], &[]);
        t.step(&[], &[]); // second consecutive miss: dropped
        assert_eq!(t.live_tracks(), 0);
        t.step(&[[1.0, 1.0]], &[desc(0)]);
        assert_eq!(t.tracks[0].id, TrackId(1), "a new id, never a reused one");
    }

    #[test]
    fn the_motion_gate_rejects_a_jump() {
        let params = TrackerParams {
            confirm_after: 1,
            max_motion_px: Some(5.0),
            ..TrackerParams::default()
        };
        let mut t = DescriptorTracker::new(params).unwrap();
        t.step(&[[0.0, 0.0]], &[desc(0)]);
        let out = t.step(&[[50.0, 0.0]], &[desc(0)]);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].id, TrackId(1), "the jump starts a new track");
    }
}
