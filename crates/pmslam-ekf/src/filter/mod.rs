//! The EKF-SLAM filter: the state, predict, update, and the whole-frame step.

mod map;
mod measurement;
mod sequential;
#[cfg(test)]
mod tests;

use measurement::{
    CheckedMeasurement, INPUT_PSD_TOLERANCE, INPUT_SYMMETRY_TOLERANCE, check_frame,
    check_measurement, check_odometry, status_of,
};
pub use measurement::{
    FrameReport, MAX_COVARIANCE_M2, MAX_POINT_M, MEASUREMENT_DOF, Measurement, MeasurementOutcome,
    MeasurementStatus, PositionStd,
};

use crate::EkfError;
use crate::config::EkfConfig;
use crate::lowrank;
use crate::model::{self, Odometry, Pose2, wrap_angle};
use crate::rows;
use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut, Matrix2, Matrix3, Vector2};
use rayon::prelude::*;
use std::collections::HashMap;

/// Number of pose entries at the head of the state: x, y, heading.
pub const POSE_DIM: usize = 3;
/// Number of state entries per landmark: x, y in the world.
pub const LANDMARK_DIM: usize = 2;

/// EKF-SLAM for a planar rover with 2-D ground landmarks.
///
/// The state is `[x, y, heading, l₁x, l₁y, l₂x, l₂y, …]` in the world frame; landmark `k` of
/// [`Ekf::landmark_ids`] occupies entries `3 + 2k` and `4 + 2k`. The covariance lives in a
/// buffer with spare capacity so that augmenting is O(n), and it is exactly symmetric after
/// every call.
///
/// Cost per call, with n the state size: [`Ekf::predict`] O(n); [`Ekf::augment`] O(n)
/// (amortised); [`Ekf::update_frame`] with m known measurements O(n·m²) for the small
/// algebra plus one read and write of the covariance with a rank-2m update (≈ 2·m·n² flops,
/// see the crate docs); [`Ekf::update`] one such pass with rank 2; [`Ekf::prune`] O(n²) when
/// it removes something. The O(n·m²) and O(m·n²) parts of the updates run on rayon's pool (the
/// global one, or the one the call is `install`ed in) for states of 256 entries and more; the
/// results are bit-identical for any number of threads.
#[derive(Clone)]
pub struct Ekf {
    config: EkfConfig,
    mean: Vec<f64>,
    /// Capacity × capacity; the active block is `mean.len()` square.
    cov: DMatrix<f64>,
    ids: Vec<u64>,
    slot_of: HashMap<u64, usize>,
    last_seen: Vec<u64>,
    frame: u64,
    rejected_total: u64,
    /// Reused across updates (sized on demand, never read before written): the local rows of
    /// W and the coefficients of the sequential pass, and the W factors of a frame (row-major
    /// n × 2m).
    scratch: Scratch,
}

impl std::fmt::Debug for Ekf {
    /// A summary: the full covariance of a large map would be megabytes of text.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ekf")
            .field("world_from_rover", &self.world_from_rover())
            .field("landmarks", &self.ids.len())
            .field("state_dim", &self.mean.len())
            .field("frame", &self.frame)
            .field("rejected_total", &self.rejected_total)
            .field("position_std", &self.position_std())
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

/// Per-update work buffers, kept so that frames do not allocate (and page-fault) afresh.
#[derive(Debug, Default)]
struct Scratch {
    w: Vec<f64>,
    m: Vec<f64>,
    y: Vec<f64>,
    wr: Vec<f64>,
    c: Vec<f64>,
    w_rows: Vec<f64>,
    /// A second covariance buffer: an update that drops landmarks copies the kept block into it
    /// and swaps it with the covariance.
    spare: Option<DMatrix<f64>>,
}

impl Clone for Scratch {
    /// Empty buffers: their contents are never read before written.
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl Ekf {
    /// A filter with an empty map, the rover at `world_from_rover` with the 3x3 pose
    /// covariance `pose_covariance` (rows/columns x, y, heading; symmetric PSD, zero allowed).
    pub fn new(
        config: EkfConfig,
        world_from_rover: Pose2,
        pose_covariance: [[f64; 3]; 3],
    ) -> Result<Self, EkfError> {
        let mean = [world_from_rover.x_m, world_from_rover.y_m, world_from_rover.heading_rad];
        let cov = DMatrix::from_fn(POSE_DIM, POSE_DIM, |i, j| pose_covariance[i][j]);
        Self::from_state(config, &mean, &cov, &[])
    }

    /// A filter from a full state: `mean` of length `3 + 2·landmark_ids.len()`, `covariance`
    /// square of the same size (finite, symmetric to 1e-9 relative, PSD to 1e-12 relative),
    /// distinct ids. All landmarks count as seen at frame 0. The PSD check is an O(n³)
    /// eigen-decomposition: meant for checkpoints and tests, not per frame.
    pub fn from_state(
        config: EkfConfig,
        mean: &[f64],
        covariance: &DMatrix<f64>,
        landmark_ids: &[u64],
    ) -> Result<Self, EkfError> {
        config.validate()?;
        let n = POSE_DIM + LANDMARK_DIM * landmark_ids.len();
        if mean.len() != n || covariance.shape() != (n, n) {
            return Err(EkfError::InvalidState(format!(
                "{} landmark ids need a mean of length {n} and an {n}x{n} covariance, found {} and {}x{}",
                landmark_ids.len(),
                mean.len(),
                covariance.nrows(),
                covariance.ncols()
            )));
        }
        if let Some(i) = mean.iter().position(|v| !v.is_finite()) {
            return Err(EkfError::InvalidState(format!("mean[{i}] is not finite: {}", mean[i])));
        }
        if let Some(k) = covariance.iter().position(|v| !v.is_finite()) {
            return Err(EkfError::InvalidState(format!(
                "covariance[{}][{}] is not finite",
                k % n,
                k / n
            )));
        }
        let scale =
            covariance.diagonal().iter().map(|v| v.abs()).sum::<f64>().max(f64::MIN_POSITIVE);
        for j in 0..n {
            for i in 0..j {
                if (covariance[(i, j)] - covariance[(j, i)]).abs()
                    > INPUT_SYMMETRY_TOLERANCE * scale
                {
                    return Err(EkfError::InvalidState(format!(
                        "covariance is not symmetric at [{i}][{j}]"
                    )));
                }
            }
        }
        let symmetric = (covariance + covariance.transpose()) * 0.5;
        let min_eigenvalue = symmetric.clone().symmetric_eigenvalues().min();
        if min_eigenvalue < -INPUT_PSD_TOLERANCE * scale {
            return Err(EkfError::InvalidState(format!(
                "covariance is not positive semi-definite: smallest eigenvalue {min_eigenvalue}"
            )));
        }
        let mut slot_of = HashMap::with_capacity(landmark_ids.len());
        for (slot, &id) in landmark_ids.iter().enumerate() {
            if slot_of.insert(id, slot).is_some() {
                return Err(EkfError::DuplicateLandmark { id });
            }
        }
        let mut mean = mean.to_vec();
        mean[2] = wrap_angle(mean[2]);
        Ok(Self {
            config,
            mean,
            cov: symmetric,
            ids: landmark_ids.to_vec(),
            slot_of,
            last_seen: vec![0; landmark_ids.len()],
            frame: 0,
            rejected_total: 0,
            scratch: Scratch::default(),
        })
    }

    /// The configuration the filter runs with.
    pub fn config(&self) -> &EkfConfig {
        &self.config
    }

    /// The estimated rover pose.
    pub fn world_from_rover(&self) -> Pose2 {
        Pose2::new(self.mean[0], self.mean[1], self.mean[2])
    }

    /// The pose block of the covariance (x, y, heading).
    pub fn pose_covariance(&self) -> Matrix3<f64> {
        self.cov.fixed_view::<3, 3>(0, 0).into_owned()
    }

    /// Number of state entries, `3 + 2·landmark_count()`.
    pub fn state_dim(&self) -> usize {
        self.mean.len()
    }

    /// Number of landmarks in the map.
    pub fn landmark_count(&self) -> usize {
        self.ids.len()
    }

    /// The landmark ids in state order.
    pub fn landmark_ids(&self) -> &[u64] {
        &self.ids
    }

    /// Whether `id` is in the map.
    pub fn contains(&self, id: u64) -> bool {
        self.slot_of.contains_key(&id)
    }

    /// The estimated world position of landmark `id`.
    pub fn p_landmark_in_world(&self, id: u64) -> Option<[f64; 2]> {
        let a = self.state_index(*self.slot_of.get(&id)?);
        Some([self.mean[a], self.mean[a + 1]])
    }

    /// The whole state mean.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// The whole state covariance (a view of the active block of the buffer).
    pub fn covariance(&self) -> DMatrixView<'_, f64> {
        let n = self.mean.len();
        self.cov.view((0, 0), (n, n))
    }

    /// Frames processed so far by [`Ekf::update_frame`] / [`Ekf::step`].
    pub fn frame_index(&self) -> u64 {
        self.frame
    }

    /// Measurements rejected by the gate since the filter was built.
    pub fn rejected_total(&self) -> u64 {
        self.rejected_total
    }

    /// Position uncertainty from the 2x2 position block of the covariance.
    pub fn position_std(&self) -> PositionStd {
        let (a, b, d) = (self.cov[(0, 0)], self.cov[(0, 1)], self.cov[(1, 1)]);
        let half_sum = 0.5 * (a + d);
        let radius = (0.25 * (a - d) * (a - d) + b * b).sqrt();
        PositionStd {
            sqrt_trace_m: (a + d).max(0.0).sqrt(),
            major_axis_m: (half_sum + radius).max(0.0).sqrt(),
        }
    }

    fn state_index(&self, slot: usize) -> usize {
        POSE_DIM + LANDMARK_DIM * slot
    }

    /// Predicts with an odometry increment (forward, left, turn in the previous rover frame),
    /// adding the process noise of [`crate::OdometryNoise`]. O(n).
    pub fn predict(&mut self, odometry: Odometry) -> Result<(), EkfError> {
        check_odometry(odometry)?;
        let pose = self.world_from_rover();
        let (f_pose, f_odometry) = model::motion_jacobians(pose, odometry);
        let q =
            f_odometry * self.config.odometry_noise.covariance(odometry) * f_odometry.transpose();
        let next = model::motion(pose, odometry);
        self.mean[0] = next.x_m;
        self.mean[1] = next.y_m;
        self.mean[2] = next.heading_rad;

        let n = self.mean.len();
        let p_pose = self.pose_covariance();
        let p_pose_next = f_pose * p_pose * f_pose.transpose() + q;
        for j in 0..POSE_DIM {
            for i in 0..POSE_DIM {
                // Average the two triangles: exact symmetry of the pose block.
                self.cov[(i, j)] = 0.5 * (p_pose_next[(i, j)] + p_pose_next[(j, i)]);
            }
        }
        // Cross blocks: P_xl ← F_x P_xl, and its mirror P_lx.
        for j in POSE_DIM..n {
            let column =
                nalgebra::Vector3::new(self.cov[(0, j)], self.cov[(1, j)], self.cov[(2, j)]);
            let rotated = f_pose * column;
            for i in 0..POSE_DIM {
                self.cov[(i, j)] = rotated[i];
                self.cov[(j, i)] = rotated[i];
            }
        }
        Ok(())
    }

    /// Updates with one measurement of a landmark in the map (an unknown id is an error).
    /// Does not advance the frame index.
    pub fn update(&mut self, measurement: &Measurement) -> Result<MeasurementOutcome, EkfError> {
        let checked = check_measurement(measurement)?;
        let slot =
            *self.slot_of.get(&checked.id).ok_or(EkfError::UnknownLandmark { id: checked.id })?;
        let results = self.update_sequential(&[(slot, checked)], 1.0, None)?;
        self.last_seen[slot] = self.frame;
        // One result per known measurement: exactly one here.
        let (nis, accepted) = results[0];
        self.rejected_total += u64::from(!accepted);
        Ok(MeasurementOutcome { id: checked.id, status: status_of(accepted), nis: Some(nis) })
    }

    /// Updates with all the measurements of one frame and advances the frame index.
    ///
    /// Measurements of landmarks not in the map are counted as unknown and skipped (see
    /// [`Ekf::step`] to augment them). Every measurement is validated first: a bad one (or two
    /// measurements of the same landmark) fails the whole call and leaves the filter unchanged.
    pub fn update_frame(&mut self, measurements: &[Measurement]) -> Result<FrameReport, EkfError> {
        self.update_frame_with_gain_scale(measurements, 1.0)
    }

    /// **Testing aid.** [`Ekf::update_frame`] with the Kalman gain scaled by `gain_scale`
    /// (`K = gain_scale · P Hᵀ S⁻¹`; 1 is the optimal gain). The covariance is still updated with
    /// the Joseph form for the gain actually used, so it stays the true covariance of the
    /// (sub-optimal) estimate: this exists to show that property, not for navigation.
    pub fn update_frame_with_gain_scale(
        &mut self,
        measurements: &[Measurement],
        gain_scale: f64,
    ) -> Result<FrameReport, EkfError> {
        self.update_frame_pruning(measurements, gain_scale, None).map(|(report, _)| report)
    }

    /// [`Ekf::update_frame_with_gain_scale`], and with `remove` (a flag per landmark slot, none
    /// of them measured in this frame) the flagged landmarks' entries are dropped from the mean
    /// and the covariance once the measurements have passed the checks and the gate, before the
    /// O(n²) passes (see [`Ekf::step`]). Returns whether they were dropped; the slots (ids,
    /// `last_seen`) are left to [`Ekf::compact_slots`] either way.
    fn update_frame_pruning(
        &mut self,
        measurements: &[Measurement],
        gain_scale: f64,
        remove: Option<&[bool]>,
    ) -> Result<(FrameReport, bool), EkfError> {
        if !gain_scale.is_finite() {
            return Err(EkfError::InvalidGainScale(gain_scale));
        }
        let checked = check_frame(measurements)?;
        let frame = self.frame + 1;
        let known: Vec<(usize, CheckedMeasurement)> = checked
            .iter()
            .filter_map(|m| self.slot_of.get(&m.id).map(|&slot| (slot, *m)))
            .collect();
        // One (nis, accepted) per known measurement, in the order of `known`.
        let n_before = self.mean.len();
        let results = self.update_sequential(&known, gain_scale, remove)?;
        let compacted = self.mean.len() != n_before;
        // Commit: nothing below can fail.
        self.frame = frame;
        let mut report = FrameReport {
            frame,
            outcomes: Vec::with_capacity(checked.len()),
            accepted: 0,
            rejected: 0,
            unknown: checked.len() - known.len(),
            augmented: 0,
            pruned: Vec::new(),
            nis_sum: 0.0,
            nis_count: 0,
            position_std: self.position_std(),
        };
        let mut known_results = known.iter().zip(&results);
        for m in &checked {
            let outcome = match self.slot_of.get(&m.id) {
                Some(_) => match known_results.next() {
                    Some((&(slot, _), &(nis, accepted))) => {
                        self.last_seen[slot] = frame;
                        report.nis_sum += nis;
                        report.nis_count += 1;
                        if accepted {
                            report.accepted += 1;
                        } else {
                            report.rejected += 1;
                        }
                        MeasurementOutcome { id: m.id, status: status_of(accepted), nis: Some(nis) }
                    }
                    None => continue,
                },
                None => {
                    MeasurementOutcome { id: m.id, status: MeasurementStatus::Unknown, nis: None }
                }
            };
            report.outcomes.push(outcome);
        }
        self.rejected_total += report.rejected as u64;
        Ok((report, compacted))
    }

    /// One whole frame: predict with `odometry`, update with the measurements of known
    /// landmarks, augment the unknown ones (in input order), then prune.
    ///
    /// Every input is validated before anything changes: bad odometry or a bad measurement
    /// leaves the filter unchanged. The errors possible after the predict,
    /// [`EkfError::NumericalFailure`] and [`EkfError::NonFiniteAugment`] (neither can happen
    /// with a sane state and measurements within [`MAX_POINT_M`] / [`MAX_COVARIANCE_M2`]), undo
    /// the predict, so the filter is unchanged then too.
    pub fn step(
        &mut self,
        odometry: Odometry,
        measurements: &[Measurement],
    ) -> Result<FrameReport, EkfError> {
        check_odometry(odometry)?;
        let checked = check_frame(measurements)?;
        // The predict changes only the pose entries of the mean and the pose rows/columns of
        // the covariance: keep them (O(n)) to undo it if the update fails.
        let n = self.mean.len();
        let saved_pose: Vec<f64> = self.mean[..POSE_DIM].to_vec();
        let saved_rows: Vec<f64> = (0..n)
            .flat_map(|j| (0..POSE_DIM).map(move |i| (i, j)))
            .map(|(i, j)| self.cov[(i, j)])
            .collect();
        self.predict(odometry)?;
        // New landmarks are checked against the predicted state before the update commits
        // anything (the update only shrinks the pose covariance, so a landmark that is finite
        // now stays finite after it).
        let new_ok = checked
            .iter()
            .filter(|m| !self.slot_of.contains_key(&m.id))
            .try_for_each(|m| self.augment_prepare(m).map(drop));
        // The landmarks this frame's prune will remove are not measured in it, so dropping them
        // before the update gives the same remaining posterior (the marginal of a Gaussian
        // does not depend on when its other entries are dropped) and saves their share of the
        // O(n²) passes. The update drops them only after every fallible step has passed.
        let unseen = self.unseen_before_update(&checked);
        let updated =
            new_ok.and_then(|()| self.update_frame_pruning(measurements, 1.0, unseen.as_deref()));
        let (mut report, compacted) = match updated {
            Ok(updated) => updated,
            Err(error) => {
                self.mean[..POSE_DIM].copy_from_slice(&saved_pose);
                for j in 0..n {
                    for i in 0..POSE_DIM {
                        let v = saved_rows[j * POSE_DIM + i];
                        self.cov[(i, j)] = v;
                        self.cov[(j, i)] = v;
                    }
                }
                return Err(error);
            }
        };
        let mut pruned = Vec::new();
        if let Some(remove) = unseen.filter(|_| compacted) {
            pruned = self.compact_slots(&remove);
        }
        let unknown: Vec<CheckedMeasurement> =
            checked.into_iter().filter(|m| !self.slot_of.contains_key(&m.id)).collect();
        // Checked above; within the input limits it cannot fail after the update.
        self.augment_checked(&unknown)?;
        report.augmented += unknown.len();
        pruned.extend(self.prune());
        report.pruned = pruned;
        report.position_std = self.position_std();
        Ok(report)
    }
}
