//! Trajectories as the importers build them: planar poses at times, resampled at the frames'
//! times, a heading made from a position-only track, and a "made" odometry for datasets that
//! ship none.

use std::f64::consts::PI;

use pmslam_depth::Pose2;

use crate::TumPose;

/// A planar pose at a time (the height kept for the record).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Seconds.
    pub t_s: f64,
    /// East, m.
    pub x_m: f64,
    /// North, m.
    pub y_m: f64,
    /// Up, m.
    pub z_m: f64,
    /// Heading, counter-clockwise from east, radians.
    pub heading_rad: f64,
}

impl Sample {
    /// As a level TUM pose.
    #[must_use]
    pub fn to_tum(&self) -> TumPose {
        TumPose::planar(self.t_s, Pose2::new(self.x_m, self.y_m, self.heading_rad), self.z_m)
    }
}

/// `angle` in (−π, π].
#[must_use]
pub fn wrap_angle(angle: f64) -> f64 {
    let a = (angle + PI).rem_euclid(2.0 * PI) - PI;
    if a <= -PI { a + 2.0 * PI } else { a }
}

/// The pose at time `t_s` on `track` (timestamps strictly increasing): position and height
/// interpolated linearly between the two samples around it, heading on the circle (along the
/// shorter arc). `None` outside the track's time span.
#[must_use]
pub fn interpolate(track: &[Sample], t_s: f64) -> Option<Sample> {
    let first = track.first()?;
    let last = track.last()?;
    if !(t_s >= first.t_s && t_s <= last.t_s) {
        return None;
    }
    // The first sample at or after t_s.
    let j = track.partition_point(|s| s.t_s < t_s);
    let b = *track.get(j)?;
    if b.t_s == t_s || j == 0 {
        return Some(Sample { t_s, ..b });
    }
    let a = track[j - 1];
    let s = (t_s - a.t_s) / (b.t_s - a.t_s);
    let lerp = |p: f64, q: f64| p + s * (q - p);
    Some(Sample {
        t_s,
        x_m: lerp(a.x_m, b.x_m),
        y_m: lerp(a.y_m, b.y_m),
        z_m: lerp(a.z_m, b.z_m),
        heading_rad: wrap_angle(a.heading_rad + s * wrap_angle(b.heading_rad - a.heading_rad)),
    })
}

/// The headings of a position-only track (`points` in order, one per frame): at point `i`,
/// the direction of the chord from the last point before `i` that is at least `baseline_m`
/// away from it to the first point after `i` that is (a central difference over the arc, not
/// over the samples, so it does not jitter with GPS noise or sample spacing). Where only one
/// side has such a point (the ends of the track) the chord runs from or to point `i` itself.
/// While the rover stands still the chord spans the stop, so the heading holds the line
/// from where it came to where it goes. Returns the headings and how many points had no
/// point `baseline_m` away on either side (a track that never moves): those get the heading
/// of the nearest point that has one, or 0 when none does.
#[must_use]
pub fn headings_from_track(points: &[[f64; 2]], baseline_m: f64) -> (Vec<f64>, usize) {
    let far = |i: usize, j: usize| {
        let (p, q) = (points[i], points[j]);
        (q[0] - p[0]).hypot(q[1] - p[1]) >= baseline_m
    };
    let mut headings: Vec<Option<f64>> = Vec::with_capacity(points.len());
    for i in 0..points.len() {
        let after = (i + 1..points.len()).find(|&j| far(i, j));
        let before = (0..i).rev().find(|&j| far(i, j));
        let (from, to) = match (before, after) {
            (Some(b), Some(a)) => (b, a),
            (None, Some(a)) => (i, a),
            (Some(b), None) => (b, i),
            (None, None) => {
                headings.push(None);
                continue;
            }
        };
        let (p, q) = (points[from], points[to]);
        headings.push(Some((q[1] - p[1]).atan2(q[0] - p[0])));
    }
    let unknown = headings.iter().filter(|h| h.is_none()).count();
    // Fill the gaps from the nearest known heading (forward, then backward).
    let mut last = None;
    let mut filled: Vec<Option<f64>> = headings
        .iter()
        .map(|h| {
            if h.is_some() {
                last = *h;
            }
            h.or(last)
        })
        .collect();
    let mut next = None;
    for h in filled.iter_mut().rev() {
        if h.is_some() {
            next = *h;
        }
        *h = h.or(next);
    }
    (filled.into_iter().map(|h| h.unwrap_or(0.0)).collect(), unknown)
}

/// The seeded wheel slip and heading noise of a made odometry (the simulator's model: the
/// true step is `(1 − slip)` times the commanded one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipModel {
    /// Seed of the noise (SplitMix64, then Box–Muller: the same seed gives the same bytes).
    pub seed: u64,
    /// Mean of the per-step slip.
    pub slip_mean: f64,
    /// Standard deviation of the per-step slip.
    pub slip_sigma: f64,
    /// Standard deviation of the per-step heading error, degrees.
    pub heading_sigma_deg: f64,
}

impl SlipModel {
    /// The circle fixture's slip: 4 % ± 3 % per step, 0.4° of heading noise per step.
    pub const DEFAULT: Self =
        Self { seed: 1, slip_mean: 0.04, slip_sigma: 0.03, heading_sigma_deg: 0.4 };
}

impl SlipModel {
    /// How a made odometry is made, for the manifest's `[source] odometry`.
    #[must_use]
    pub fn describe(&self) -> String {
        format!(
            "the ground truth's steps divided by 1 - slip, slip ~ N({}, {}), heading noise ~ N(0, {} deg) per step, seed {}",
            self.slip_mean, self.slip_sigma, self.heading_sigma_deg, self.seed
        )
    }
}

impl Default for SlipModel {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// SplitMix64 (Steele, Lea and Flood 2014): a small, value-stable seeded generator.
#[derive(Debug, Clone)]
pub(crate) struct SplitMix64(u64);

impl SplitMix64 {
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1]: the top 53 bits, plus one ulp so that 0 never comes out.
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / 9_007_199_254_740_992.0
    }

    /// A standard normal deviate (Box–Muller, one of the pair).
    pub(crate) fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }
}

/// `b` in the frame of `a`: forward, left and heading change.
fn relative(a: &Sample, b: &Sample) -> [f64; 3] {
    let (s, c) = a.heading_rad.sin_cos();
    let (dx, dy) = (b.x_m - a.x_m, b.y_m - a.y_m);
    [c * dx + s * dy, -s * dx + c * dy, wrap_angle(b.heading_rad - a.heading_rad)]
}

/// `a` moved by `step` (forward, left, heading change) in its own frame, at time `t_s`.
fn compose(a: &Sample, step: [f64; 3], t_s: f64) -> Sample {
    let (s, c) = a.heading_rad.sin_cos();
    Sample {
        t_s,
        x_m: a.x_m + c * step[0] - s * step[1],
        y_m: a.y_m + s * step[0] + c * step[1],
        z_m: 0.0,
        heading_rad: wrap_angle(a.heading_rad + step[2]),
    }
}

/// A commanded odometry made from a true trajectory: it starts at the first true pose and
/// repeats each true step (in the rover's frame) divided by `1 − slip` (slip drawn per step
/// from N(`slip_mean`, `slip_sigma`), kept in [−0.5, 0.5]) and turned by a heading error drawn
/// from N(0, `heading_sigma_deg`): a dead reckoning that drifts from the truth as wheel
/// odometry does, so that the filter has something to correct. Planar (`z = 0`).
#[must_use]
pub fn made_odometry(truth: &[Sample], model: &SlipModel) -> Vec<Sample> {
    let mut rng = SplitMix64::new(model.seed);
    let Some(first) = truth.first() else { return Vec::new() };
    let mut out = Vec::with_capacity(truth.len());
    out.push(Sample { z_m: 0.0, ..*first });
    for pair in truth.windows(2) {
        let [dx, dy, dh] = relative(&pair[0], &pair[1]);
        let slip = (model.slip_mean + model.slip_sigma * rng.normal()).clamp(-0.5, 0.5);
        let heading_error = model.heading_sigma_deg.to_radians() * rng.normal();
        let scale = 1.0 / (1.0 - slip);
        if let Some(previous) = out.last().copied() {
            out.push(compose(&previous, [dx * scale, dy * scale, dh + heading_error], pair[1].t_s));
        }
    }
    out
}

/// `track` moved rigidly so that its first pose is `start` (position and heading): a dead
/// reckoning in its own frame placed where the ground truth starts. Planar (`z = 0`).
#[must_use]
pub fn align_start(track: &[Sample], start: &Sample) -> Vec<Sample> {
    let Some(origin) = track.first() else { return Vec::new() };
    track.iter().map(|p| compose(start, relative(origin, p), p.t_s)).collect()
}
