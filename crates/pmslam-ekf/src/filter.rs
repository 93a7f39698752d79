//! The EKF-SLAM filter.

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
/// Degrees of freedom of one measurement (and of its NIS).
pub const MEASUREMENT_DOF: usize = 2;
/// Relative asymmetry tolerated in an input covariance (rounding of `J Σ Jᵀ` products is a few
/// ulps); within it the input is symmetrised, beyond it rejected.
const INPUT_SYMMETRY_TOLERANCE: f64 = 1e-9;
/// Relative negative eigenvalue tolerated in an input state covariance (PSD up to rounding).
const INPUT_PSD_TOLERANCE: f64 = 1e-12;
/// Largest accepted |coordinate| of a measured point (m): 1000 km, far beyond any camera, far
/// below where squares overflow.
pub const MAX_POINT_M: f64 = 1e6;
/// Largest accepted |entry| of a measurement covariance (m²): a 1000 km standard deviation.
pub const MAX_COVARIANCE_M2: f64 = 1e12;
/// Smallest capacity (in state entries) of the covariance buffer.
const MIN_CAPACITY: usize = 32;
/// Leading dimensions that are multiples of this are padded: a power-of-two column stride maps
/// every column start onto the same cache sets and makes the tiled passes thrash.
const CACHE_ALIAS_STRIDE: usize = 64;
const CAPACITY_PAD: usize = 8;
/// Frames with `n · m` (state size × known measurements) up to this run the one-pass update
/// ([`Ekf::update_sequential_small`]): its n × 2m factor (≤ 1 MiB) stays in cache, and the
/// separate pass over the local rows would cost as much as it saves.
const SMALL_FRAME: usize = 65_536;
/// States from this size augment on rayon's pool.
const PARALLEL_AUGMENT_MIN_N: usize = 256;
/// Measurements per block of the sequential pass (see `advance_later_rows`).
const SEQUENTIAL_BLOCK: usize = 32;

/// One measured landmark: its point in the rover frame and the point's covariance, as delivered
/// by Direct Depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// The tracker's stable id of the landmark.
    pub id: u64,
    /// The measured point in the rover frame (x forward, y left), metres.
    pub p_landmark_in_rover: [f64; 2],
    /// The point's covariance in the rover frame (m²), symmetric positive definite. An
    /// asymmetry up to 1e-9 of the trace (rounding in `J Σ Jᵀ`) is averaged away; more is an
    /// error.
    pub covariance: [[f64; 2]; 2],
}

/// What happened to one measurement of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeasurementStatus {
    /// Passed the gate and updated the state.
    Accepted,
    /// Failed the gate (its NIS is reported); the state ignored it.
    Rejected,
    /// Its landmark is not in the map ([`Ekf::step`] then augments it).
    Unknown,
}

/// One measurement's outcome, in the order the frame listed them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasurementOutcome {
    /// The landmark's id.
    pub id: u64,
    /// Accepted, rejected or unknown.
    pub status: MeasurementStatus,
    /// The normalised innovation squared `νᵀ S⁻¹ ν` (2 dof), for accepted and rejected ones.
    /// Innovations are sequential (each against the state updated by the accepted ones before
    /// it), so for a consistent filter they are independent χ²(2).
    pub nis: Option<f64>,
}

/// Position uncertainty taken from the 2x2 position block of the covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionStd {
    /// `sqrt(σ²_x + σ²_y)`, the root of the block's trace (metres): the RMS position error the
    /// filter expects. The default "error" signal for the fuzzy system.
    pub sqrt_trace_m: f64,
    /// `sqrt(λ_max)`, the one-sigma length of the error ellipse's major axis (metres):
    /// the worst direction, between `sqrt_trace_m / √2` and `sqrt_trace_m`.
    pub major_axis_m: f64,
}

/// Everything one frame did, and the signals a fuzzy system may use as its error input.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameReport {
    /// The frame's index (1 for the first `update_frame`/`step`).
    pub frame: u64,
    /// One outcome per input measurement, in input order.
    pub outcomes: Vec<MeasurementOutcome>,
    /// Measurements that updated the state.
    pub accepted: usize,
    /// Measurements the Mahalanobis gate rejected.
    pub rejected: usize,
    /// Measurements of landmarks not in the map.
    pub unknown: usize,
    /// Landmarks added to the map ([`Ekf::step`] only).
    pub augmented: usize,
    /// Ids removed by the prune policy ([`Ekf::step`] only).
    pub pruned: Vec<u64>,
    /// Sum of the NIS of the accepted and rejected measurements.
    pub nis_sum: f64,
    /// Number of terms in `nis_sum` (accepted + rejected).
    pub nis_count: usize,
    /// Position uncertainty after the frame.
    pub position_std: PositionStd,
}

impl FrameReport {
    /// Mean NIS of the frame; ≈ 2 (the dof) for a consistent filter. `None` without measurements
    /// of known landmarks.
    pub fn nis_mean(&self) -> Option<f64> {
        (self.nis_count > 0).then(|| self.nis_sum / self.nis_count as f64)
    }

    /// Mean NIS divided by its dof: ≈ 1 for a consistent filter, > 1 when the filter is
    /// over-confident (the "error" signal independent of units).
    pub fn nis_normalised(&self) -> Option<f64> {
        self.nis_mean().map(|m| m / MEASUREMENT_DOF as f64)
    }
}

/// A measurement that passed input validation: `r` exactly symmetric and positive definite.
#[derive(Debug, Clone, Copy)]
struct CheckedMeasurement {
    id: u64,
    z: Vector2<f64>,
    r: Matrix2<f64>,
}

fn check_measurement(m: &Measurement) -> Result<CheckedMeasurement, EkfError> {
    let id = m.id;
    const POINT_FIELDS: [&str; 2] = ["p_landmark_in_rover[0]", "p_landmark_in_rover[1]"];
    const COV_FIELDS: [[&str; 2]; 2] =
        [["covariance[0][0]", "covariance[0][1]"], ["covariance[1][0]", "covariance[1][1]"]];
    for (field, &value) in POINT_FIELDS.iter().zip(&m.p_landmark_in_rover) {
        if !value.is_finite() {
            return Err(EkfError::NonFiniteMeasurement { id, field, value });
        }
        if value.abs() > MAX_POINT_M {
            return Err(EkfError::MeasurementOutOfRange { id, field, value, limit: MAX_POINT_M });
        }
    }
    for (names, row) in COV_FIELDS.iter().zip(&m.covariance) {
        for (field, &value) in names.iter().zip(row) {
            if !value.is_finite() {
                return Err(EkfError::NonFiniteMeasurement { id, field, value });
            }
            if value.abs() > MAX_COVARIANCE_M2 {
                return Err(EkfError::MeasurementOutOfRange {
                    id,
                    field,
                    value,
                    limit: MAX_COVARIANCE_M2,
                });
            }
        }
    }
    let [[a, b], [c, d]] = m.covariance;
    let scale = a.abs() + d.abs();
    if (b - c).abs() > INPUT_SYMMETRY_TOLERANCE * scale {
        return Err(EkfError::MeasurementCovarianceNotPositiveDefinite {
            id,
            reason: format!("covariance[0][1] = {b} differs from covariance[1][0] = {c}"),
        });
    }
    let off = 0.5 * (b + c);
    let det = a * d - off * off;
    if !(a > 0.0 && det > 0.0) {
        return Err(EkfError::MeasurementCovarianceNotPositiveDefinite {
            id,
            reason: format!("covariance[0][0] = {a}, determinant = {det}"),
        });
    }
    Ok(CheckedMeasurement {
        id,
        z: Vector2::new(m.p_landmark_in_rover[0], m.p_landmark_in_rover[1]),
        r: Matrix2::new(a, off, off, d),
    })
}

fn check_odometry(odometry: Odometry) -> Result<(), EkfError> {
    for (field, value) in [
        ("forward_m", odometry.forward_m),
        ("left_m", odometry.left_m),
        ("turn_rad", odometry.turn_rad),
    ] {
        if !value.is_finite() {
            return Err(EkfError::NonFiniteOdometry { field, value });
        }
    }
    Ok(())
}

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

    /// Adds a landmark from its first measurement: `l = world_from_rover * z`, with
    /// `P_lx = G_x P_x·` (the pose rows, so every cross-covariance) and
    /// `P_ll = G_x P_xx G_xᵀ + G_z R G_zᵀ`. O(n) amortised.
    pub fn augment(&mut self, measurement: &Measurement) -> Result<(), EkfError> {
        let checked = check_measurement(measurement)?;
        if self.slot_of.contains_key(&checked.id) {
            return Err(EkfError::DuplicateLandmark { id: checked.id });
        }
        self.augment_checked(&[checked])
    }

    /// The new landmark's mean and covariance block, or an error if they are not finite.
    fn augment_prepare(
        &self,
        m: &CheckedMeasurement,
    ) -> Result<(Vector2<f64>, Matrix2<f64>), EkfError> {
        let pose = self.world_from_rover();
        let (g_pose, g_point) = model::landmark_in_world_jacobians(pose, m.z);
        let p_world = model::landmark_in_world(pose, m.z);
        let p_ll = g_pose * self.pose_covariance() * g_pose.transpose()
            + g_point * m.r * g_point.transpose();
        // The cross terms G_x P_xj are bounded by sqrt(P_ll,ii · P_jj) (Cauchy-Schwarz), so a
        // finite P_ll keeps them finite too.
        if p_world.iter().chain(p_ll.iter()).all(|v| v.is_finite()) {
            Ok((p_world, p_ll))
        } else {
            Err(EkfError::NonFiniteAugment { id: m.id })
        }
    }

    /// Augments the landmarks of `ms` (distinct ids not in the map), in order: the same values
    /// as augmenting them one by one, but the covariance's new rows are written column by
    /// column (one contiguous run per column) instead of one strided row per landmark. Nothing
    /// changes if one of them fails [`Ekf::augment_prepare`].
    fn augment_checked(&mut self, ms: &[CheckedMeasurement]) -> Result<(), EkfError> {
        let pose = self.world_from_rover();
        let mut new = Vec::with_capacity(ms.len());
        for m in ms {
            let (p_world, p_ll) = self.augment_prepare(m)?;
            let (g_pose, _) = model::landmark_in_world_jacobians(pose, m.z);
            new.push((p_world, p_ll, g_pose));
        }
        let n0 = self.mean.len();
        let n1 = n0 + LANDMARK_DIM * ms.len();
        self.reserve(n1);
        let ld = self.cov.nrows();
        let data = self.cov.as_mut_slice();
        // P_lj = G_x P_xj for the old columns j (the new rows, one run per column) and their
        // mirror P_jl (the new columns' old rows), both from the pose rows of the old columns,
        // by the same expression, so the two are equal bit for bit. Columns in parallel for
        // large states (each entry is computed by the same code whichever thread runs it).
        let pose_rows: Vec<nalgebra::Vector3<f64>> = (0..n0)
            .map(|j| nalgebra::Vector3::new(data[j * ld], data[j * ld + 1], data[j * ld + 2]))
            .collect();
        let (old_columns, new_columns) = data.split_at_mut(n0 * ld);
        let new_rows = |(column, p): (&mut [f64], &nalgebra::Vector3<f64>)| {
            for (k, (_, _, g_pose)) in new.iter().enumerate() {
                let row = g_pose * p;
                column[n0 + LANDMARK_DIM * k] = row[0];
                column[n0 + LANDMARK_DIM * k + 1] = row[1];
            }
        };
        let mirror = |(t, column): (usize, &mut [f64])| {
            let g_pose = &new[t / LANDMARK_DIM].2;
            for (x, p) in column[..n0].iter_mut().zip(&pose_rows) {
                *x = (g_pose * p)[t % LANDMARK_DIM];
            }
        };
        let new_columns = &mut new_columns[..(n1 - n0) * ld];
        if n0 >= PARALLEL_AUGMENT_MIN_N {
            rayon::join(
                || old_columns.par_chunks_mut(ld).zip(&pose_rows).for_each(new_rows),
                || new_columns.par_chunks_mut(ld).enumerate().for_each(mirror),
            );
        } else {
            old_columns.chunks_mut(ld).zip(&pose_rows).for_each(new_rows);
            new_columns.chunks_mut(ld).enumerate().for_each(mirror);
        }
        // Between new landmarks (each against the earlier ones, through the pose rows of their
        // columns, as one-by-one augments do), and each one's own block.
        for (k, (_, p_ll, g_pose)) in new.iter().enumerate() {
            let a = n0 + LANDMARK_DIM * k;
            for j in n0..a {
                let pose_rows =
                    nalgebra::Vector3::new(data[j * ld], data[j * ld + 1], data[j * ld + 2]);
                let row = g_pose * pose_rows;
                for r in 0..LANDMARK_DIM {
                    data[j * ld + a + r] = row[r];
                    data[(a + r) * ld + j] = row[r];
                }
            }
            let off = 0.5 * (p_ll[(0, 1)] + p_ll[(1, 0)]);
            data[a * ld + a] = p_ll[(0, 0)];
            data[(a + 1) * ld + a + 1] = p_ll[(1, 1)];
            data[(a + 1) * ld + a] = off;
            data[a * ld + a + 1] = off;
        }
        for (m, (p_world, _, _)) in ms.iter().zip(&new) {
            self.mean.push(p_world.x);
            self.mean.push(p_world.y);
            self.slot_of.insert(m.id, self.ids.len());
            self.ids.push(m.id);
            self.last_seen.push(self.frame);
        }
        Ok(())
    }

    /// Grows the covariance buffer so that it holds `dim` entries (copying the active block).
    fn reserve(&mut self, dim: usize) {
        let capacity = self.cov.nrows();
        if dim <= capacity {
            return;
        }
        let mut new_capacity = dim.max(capacity + capacity / 2).max(MIN_CAPACITY);
        if new_capacity.is_multiple_of(CACHE_ALIAS_STRIDE) {
            new_capacity += CAPACITY_PAD;
        }
        let n = self.mean.len();
        let mut grown = DMatrix::zeros(new_capacity, new_capacity);
        grown.view_mut((0, 0), (n, n)).copy_from(&self.cov.view((0, 0), (n, n)));
        self.cov = grown;
    }

    /// Applies the prune policy at the current frame and returns the removed ids (in state
    /// order). A no-op when the policy is off.
    pub fn prune(&mut self) -> Vec<u64> {
        let policy = self.config.prune;
        let mut remove = vec![false; self.ids.len()];
        if let Some(max_unseen) = policy.max_unseen_frames {
            for (flag, &seen) in remove.iter_mut().zip(&self.last_seen) {
                *flag = self.frame.saturating_sub(seen) >= max_unseen;
            }
        }
        if let Some(max_landmarks) = policy.max_landmarks {
            let mut kept: Vec<usize> = (0..self.ids.len()).filter(|&s| !remove[s]).collect();
            if kept.len() > max_landmarks {
                // Least recently seen first; ties by slot, i.e. the oldest in the map.
                kept.sort_by_key(|&s| (self.last_seen[s], s));
                for &s in &kept[..kept.len() - max_landmarks] {
                    remove[s] = true;
                }
            }
        }
        if !remove.iter().any(|&r| r) {
            return Vec::new();
        }
        self.compact_entries(&keep_entries(&remove));
        self.compact_slots(&remove)
    }

    /// The prune policy's `max_unseen_frames` part for the frame being stepped, before its
    /// update: a flag per landmark slot, never set for a landmark measured in the frame
    /// (`checked`; those are seen now). `None` when it removes nothing, or when the policy has
    /// a `max_landmarks` part (that one is applied after the augment, by [`Ekf::prune`]).
    fn unseen_before_update(&self, checked: &[CheckedMeasurement]) -> Option<Vec<bool>> {
        let policy = self.config.prune;
        let max_unseen = policy.max_unseen_frames?;
        if policy.max_landmarks.is_some() {
            return None;
        }
        let frame = self.frame + 1;
        let mut remove: Vec<bool> =
            self.last_seen.iter().map(|&seen| frame.saturating_sub(seen) >= max_unseen).collect();
        for m in checked {
            if let Some(&slot) = self.slot_of.get(&m.id) {
                remove[slot] = false;
            }
        }
        remove.iter().any(|&r| r).then_some(remove)
    }

    /// Drops the landmark slots flagged in `remove` from the ids, `last_seen` and the id map
    /// (the mean and covariance are compacted by [`Ekf::compact_entries`]); returns the removed
    /// ids in state order.
    fn compact_slots(&mut self, remove: &[bool]) -> Vec<u64> {
        let removed: Vec<u64> =
            self.ids.iter().zip(remove).filter(|&(_, &r)| r).map(|(&id, _)| id).collect();
        let mut slot = 0;
        self.ids.retain(|_| {
            slot += 1;
            !remove[slot - 1]
        });
        let mut slot = 0;
        self.last_seen.retain(|_| {
            slot += 1;
            !remove[slot - 1]
        });
        self.slot_of = self.ids.iter().enumerate().map(|(s, &id)| (id, s)).collect();
        removed
    }

    /// Keeps the state entries `keep_entries` (increasing) of the mean and the covariance, in
    /// place.
    fn compact_entries(&mut self, keep_entries: &[usize]) {
        // In-place forward compaction, column by column, each column as runs of consecutive
        // kept rows: every source (old index) is at or after its destination in column-major
        // order, and later sources lie after earlier destinations, so `copy_within` (a memmove)
        // never overwrites a source still to be read.
        let runs = runs_of(keep_entries);
        let ld = self.cov.nrows();
        let data = self.cov.as_mut_slice();
        for (new_j, &old_j) in keep_entries.iter().enumerate() {
            for &(old_i, new_i, len) in &runs {
                let (src, dst) = (old_j * ld + old_i, new_j * ld + new_i);
                if src != dst {
                    data.copy_within(src..src + len, dst);
                }
            }
        }
        for (new_i, &old_i) in keep_entries.iter().enumerate() {
            self.mean[new_i] = self.mean[old_i];
        }
        self.mean.truncate(keep_entries.len());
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

    /// [`Ekf::update_sequential`] for small frames (`n · m` up to [`SMALL_FRAME`]): the
    /// recurrence for M and W over all n rows at once, measurement by measurement (W, n × 2m,
    /// stays in cache), and the rank-2m update at the end. No separate pass over the local
    /// rows, no threads.
    fn update_sequential_small(
        &mut self,
        known: &[(usize, CheckedMeasurement)],
        gain_scale: f64,
    ) -> Result<Vec<(f64, bool)>, EkfError> {
        let n = self.mean.len();
        let ld = self.cov.nrows();
        // Eq. above: σ W Wᵀ with W scaled by sqrt|s² − 2s|.
        let joseph_coefficient = gain_scale * gain_scale - 2.0 * gain_scale;
        let sign = joseph_coefficient.signum();
        let w_scale = joseph_coefficient.abs().sqrt();
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.w.resize(LANDMARK_DIM * known.len() * n, 0.0);
        scratch.m.resize(LANDMARK_DIM * n, 0.0);
        let (w_cols, m) = (&mut scratch.w, &mut scratch.m);
        let mut mean = self.mean.clone();
        let mut results = Vec::with_capacity(known.len());
        let mut used = 0usize;
        let p0 = self.cov.as_slice();
        for (slot, measurement) in known {
            let a = POSE_DIM + LANDMARK_DIM * slot;
            let pose = Pose2::new(mean[0], mean[1], mean[2]);
            let landmark = Vector2::new(mean[a], mean[a + 1]);
            let z_hat = model::observe(pose, landmark);
            let (h_pose, h_l) = model::observe_jacobians(pose, landmark);
            let columns = [0, 1, 2, a, a + 1];
            let h = [
                [h_pose[(0, 0)], h_pose[(0, 1)], h_pose[(0, 2)], h_l[(0, 0)], h_l[(0, 1)]],
                [h_pose[(1, 0)], h_pose[(1, 1)], h_pose[(1, 2)], h_l[(1, 0)], h_l[(1, 1)]],
            ];
            let (m0, m1) = m.split_at_mut(n);
            // M = P₀ Hᵀ from the 5 relevant columns of P₀.
            {
                let [c0, c1, c2, c3, c4] = columns.map(|k| &p0[k * ld..k * ld + n]);
                let [h0, h1] = h;
                // Zipped slices of equal length: no bounds checks, vectorisable.
                let rows = c0.iter().zip(c1).zip(c2).zip(c3).zip(c4);
                for ((o0, o1), p) in m0.iter_mut().zip(m1.iter_mut()).zip(rows) {
                    let ((((&p0i, &p1i), &p2i), &p3i), &p4i) = p;
                    *o0 = h0[0] * p0i + h0[1] * p1i + h0[2] * p2i + h0[3] * p3i + h0[4] * p4i;
                    *o1 = h1[0] * p0i + h1[1] * p1i + h1[2] * p2i + h1[3] * p3i + h1[4] * p4i;
                }
            }
            // This frame's earlier updates: M += σ Σ_q W_q (H W_q)ᵀ.
            for q in 0..used {
                let (wq0, wq1) = w_cols[2 * q * n..(2 * q + 2) * n].split_at(n);
                // e[r][t] = (H W_q)[r, t]
                let e = [0, 1].map(|r| {
                    [wq0, wq1]
                        .map(|wt| (0..5).map(|k| h[r][k] * wt[columns[k]]).sum::<f64>() * sign)
                });
                let [[e00, e01], [e10, e11]] = e;
                for (((o0, o1), &x0), &x1) in m0.iter_mut().zip(m1.iter_mut()).zip(wq0).zip(wq1) {
                    *o0 += x0 * e00 + x1 * e01;
                    *o1 += x0 * e10 + x1 * e11;
                }
            }
            let mut s = measurement.r;
            for (r, hr) in h.iter().enumerate() {
                for (t, mt) in [&*m0, &*m1].iter().enumerate() {
                    s[(r, t)] += (0..5).map(|k| hr[k] * mt[columns[k]]).sum::<f64>();
                }
            }
            let Gated { nis, accepted, g_nu, l00, l10, l11 } =
                gate(&s, measurement, z_hat, self.config.gate_nis, gain_scale)?;
            results.push((nis, accepted));
            if !accepted {
                continue;
            }
            let (w0, w1) = w_cols[2 * used * n..(2 * used + 2) * n].split_at_mut(n);
            let (inv_l00, inv_l11) = (1.0 / l00, 1.0 / l11);
            for ((((x, o0), o1), &mi0), &mi1) in
                mean.iter_mut().zip(w0.iter_mut()).zip(w1.iter_mut()).zip(&*m0).zip(&*m1)
            {
                *x += mi0 * g_nu.x + mi1 * g_nu.y;
                let first = mi0 * inv_l00;
                *o0 = w_scale * first;
                *o1 = w_scale * ((mi1 - first * l10) * inv_l11);
            }
            mean[2] = wrap_angle(mean[2]);
            used += 1;
        }
        if used > 0 && sign != 0.0 {
            let r = LANDMARK_DIM * used;
            // The rank-r kernel takes W row by row.
            scratch.w_rows.resize(r * n, 0.0);
            for (i, row) in scratch.w_rows[..r * n].chunks_exact_mut(r).enumerate() {
                for (k, o) in row.iter_mut().enumerate() {
                    *o = scratch.w[k * n + i];
                }
            }
            lowrank::add_symmetric_rank_k(&mut self.cov, n, &scratch.w_rows[..r * n], r, sign);
        }
        self.scratch = scratch;
        self.mean = mean;
        Ok(results)
    }

    /// The sequential update of known measurements `(slot, measurement)`, with the covariance
    /// update deferred to one pass at the end. Returns `(nis, accepted)` per measurement.
    ///
    /// The algebra (the Joseph form as `P + σ W Wᵀ`, and the deferred per-frame application)
    /// is derived in the crate docs, section "The covariance update". Two passes: the
    /// sequential one over the measurements needs only the rows of W at the pose and at the
    /// landmarks still to be measured (gating, NIS, gains, and the coefficients `H_u W_q`); the
    /// row pass ([`rows::solve`]) then computes every row of W and of the mean update, in
    /// parallel, and [`lowrank::add_symmetric_rank_k`] applies `σ W Wᵀ`.
    ///
    /// With `remove` (landmark slots not among `known`), the large-frame path drops those
    /// landmarks' entries from the mean and the covariance after the sequential pass (the last
    /// step that can fail) and before the row pass, which then runs on the smaller state; the
    /// small-frame path ignores it. The caller tells the two apart by the state size.
    fn update_sequential(
        &mut self,
        known: &[(usize, CheckedMeasurement)],
        gain_scale: f64,
        remove: Option<&[bool]>,
    ) -> Result<Vec<(f64, bool)>, EkfError> {
        let n = self.mean.len();
        if n * known.len() <= SMALL_FRAME {
            return self.update_sequential_small(known, gain_scale);
        }
        let ld = self.cov.nrows();
        // Eq. above: σ W Wᵀ with W scaled by sqrt|s² − 2s|.
        let joseph_coefficient = gain_scale * gain_scale - 2.0 * gain_scale;
        let sign = joseph_coefficient.signum();
        let w_scale = joseph_coefficient.abs().sqrt();
        let mut scratch = std::mem::take(&mut self.scratch);
        // The sequential pass works on the "local" rows: 0..3 the pose, 3 + 2k + t landmark k
        // of `known`. `wr` holds their rows of W (row-major, stride `ldc`), `c` the coefficients
        // (column-major, leading dimension `ldc`: column 2u + r, entry 2q + t is C_qu[t, r]).
        let ldc = LANDMARK_DIM * known.len();
        let local_rows = POSE_DIM + ldc;
        scratch.wr.resize(local_rows * ldc, 0.0);
        scratch.c.resize(ldc * ldc, 0.0);
        let spare = scratch.spare.take();
        let (wr, c, y) = (&mut scratch.wr, &mut scratch.c, &mut scratch.y);
        let state_rows: Vec<usize> = (0..local_rows)
            .map(|local| match local.checked_sub(POSE_DIM) {
                None => local,
                Some(l) => POSE_DIM + LANDMARK_DIM * known[l / 2].0 + l % 2,
            })
            .collect();
        let state_row = |local: usize| state_rows[local];
        let (mean, gate_nis) = (&self.mean, self.config.gate_nis);
        let p0 = self.cov.as_slice();
        let mut sequential = || -> Result<Sequential, EkfError> {
            let mut xr: Vec<f64> = state_rows.iter().map(|&row| mean[row]).collect();
            let mut accepted: Vec<rows::Accepted> = Vec::with_capacity(known.len());
            let mut results = Vec::with_capacity(known.len());
            // Blocks of measurements: within a block the local rows of its measurements are kept up
            // to date step by step; the rows of later measurements get the block's columns at its
            // end, with one multiply (`advance_later_rows`).
            let mut k0 = 0;
            while k0 < known.len() {
                let k1 = (k0 + SEQUENTIAL_BLOCK).min(known.len());
                let u_start = accepted.len();
                let block_rows_end = POSE_DIM + LANDMARK_DIM * k1;
                for (k, (slot, measurement)) in known.iter().enumerate().take(k1).skip(k0) {
                    let a = POSE_DIM + LANDMARK_DIM * slot;
                    let used = accepted.len();
                    let la = POSE_DIM + LANDMARK_DIM * k;
                    let pose = Pose2::new(xr[0], xr[1], xr[2]);
                    let landmark = Vector2::new(xr[la], xr[la + 1]);
                    let z_hat = model::observe(pose, landmark);
                    let (h_pose, h_l) = model::observe_jacobians(pose, landmark);
                    let columns = [0, 1, 2, a, a + 1];
                    let locals = [0, 1, 2, la, la + 1];
                    let h = [
                        [h_pose[(0, 0)], h_pose[(0, 1)], h_pose[(0, 2)], h_l[(0, 0)], h_l[(0, 1)]],
                        [h_pose[(1, 0)], h_pose[(1, 1)], h_pose[(1, 2)], h_l[(1, 0)], h_l[(1, 1)]],
                    ];
                    // This measurement's coefficients C_qu = σ (H W_q)ᵀ into columns 2·used, 2·used + 1
                    // (kept only if it is accepted).
                    let (c0, c1) = c[2 * used * ldc..(2 * used + 2) * ldc].split_at_mut(ldc);
                    for (qt, (e0, e1)) in
                        c0[..2 * used].iter_mut().zip(&mut c1[..2 * used]).enumerate()
                    {
                        let v = gather5(&locals, |l| wr[l * ldc + qt]);
                        let [e_0, e_1] = [dot5(&h[0], v) * sign, dot5(&h[1], v) * sign];
                        (*e0, *e1) = (e_0, e_1);
                    }
                    let (c0, c1) = (&c0[..2 * used], &c1[..2 * used]);
                    // M = P_j Hᵀ at a local row: P₀ Hᵀ plus this frame's earlier updates Σ_q W_q C_qu.
                    let m_at = |l: usize, w_row: &[f64]| -> [f64; 2] {
                        let row = state_row(l);
                        let v = gather5(&columns, |c| p0[c * ld + row]);
                        let g = [dot5(&h[0], v), dot5(&h[1], v)];
                        let (d0, d1) = dot2(w_row, c0, c1);
                        [g[0] + d0, g[1] + d1]
                    };
                    let m5 = gather5(&locals, |l| m_at(l, &wr[l * ldc..l * ldc + 2 * used]));
                    let mut s = measurement.r;
                    for (r, hr) in h.iter().enumerate() {
                        for t in 0..2 {
                            s[(r, t)] += dot5(hr, gather5(&m5, |m| m[t]));
                        }
                    }
                    let Gated { nis, accepted: is_accepted, g_nu, l00, l10, l11 } =
                        gate(&s, measurement, z_hat, gate_nis, gain_scale)?;
                    results.push((nis, is_accepted));
                    if !is_accepted {
                        continue;
                    }
                    let this = rows::Accepted {
                        columns,
                        h,
                        inv_l00: 1.0 / l00,
                        l10,
                        inv_l11: 1.0 / l11,
                        g_nu: [g_nu.x, g_nu.y],
                    };
                    // The rows still needed: the pose and the landmarks measured later in the frame.
                    let mut update_row = |l: usize, m: [f64; 2], wr: &mut [f64]| {
                        let first = m[0] * this.inv_l00;
                        wr[l * ldc + 2 * used] = w_scale * first;
                        wr[l * ldc + 2 * used + 1] =
                            w_scale * ((m[1] - first * l10) * this.inv_l11);
                        xr[l] += m[0] * this.g_nu[0] + m[1] * this.g_nu[1];
                    };
                    for (l, &m) in m5.iter().enumerate().take(POSE_DIM) {
                        update_row(l, m, wr);
                    }
                    for l in la + LANDMARK_DIM..block_rows_end {
                        let m = m_at(l, &wr[l * ldc..l * ldc + 2 * used]);
                        update_row(l, m, wr);
                    }
                    xr[2] = wrap_angle(xr[2]);
                    accepted.push(this);
                }
                let later = Later { from: block_rows_end, state_rows: &state_rows };
                advance_later_rows(
                    p0,
                    ld,
                    later,
                    &accepted,
                    u_start,
                    (wr, c, ldc),
                    w_scale,
                    &mut xr,
                    y,
                );
                k0 = k1;
            }
            Ok((accepted, results))
        };
        // The landmarks to drop: their block is copied out (memory-bound, in parallel) while the
        // sequential pass (serial) runs; it replaces the covariance only if the pass succeeds.
        let keep = remove.map(keep_entries);
        let (sequential, spare) = match &keep {
            Some(keep) => rayon::join(sequential, || Some(compact_into(p0, ld, keep, spare))),
            None => (sequential(), spare),
        };
        let (mut accepted, results) = match sequential {
            Ok(done) => done,
            Err(error) => {
                scratch.spare = spare;
                self.scratch = scratch;
                return Err(error);
            }
        };
        // Nothing below can fail: drop the landmarks to prune, and renumber the measured
        // landmarks' columns (never among them).
        let mut n = n;
        scratch.spare = spare;
        if let (Some(keep), Some(compacted)) = (keep, &mut scratch.spare) {
            let mut new_index = vec![usize::MAX; n];
            for (new_i, &old_i) in keep.iter().enumerate() {
                new_index[old_i] = new_i;
                self.mean[new_i] = self.mean[old_i];
            }
            self.mean.truncate(keep.len());
            std::mem::swap(&mut self.cov, compacted);
            n = keep.len();
            for acc in &mut accepted {
                acc.columns = acc.columns.map(|c| new_index[c]);
            }
        }
        let p0 = self.cov.as_slice();
        if !accepted.is_empty() {
            let r = LANDMARK_DIM * accepted.len();
            scratch.w_rows.resize(r * n, 0.0);
            let coefficients = rows::Coefficients { c: &scratch.c, ldc };
            rows::solve(
                p0,
                ld,
                &accepted,
                coefficients,
                w_scale,
                &mut self.mean,
                &mut scratch.w_rows[..r * n],
            );
            self.mean[2] = wrap_angle(self.mean[2]);
            if sign != 0.0 {
                lowrank::add_symmetric_rank_k(&mut self.cov, n, &scratch.w_rows[..r * n], r, sign);
            }
        }
        self.scratch = scratch;
        Ok(results)
    }
}

/// What the sequential pass yields: the accepted measurements (for the row pass) and one
/// `(nis, accepted)` per known measurement.
type Sequential = (Vec<rows::Accepted>, Vec<(f64, bool)>);

/// The local rows from which [`advance_later_rows`] works, and the state row of every local row.
#[derive(Clone, Copy)]
struct Later<'a> {
    from: usize,
    state_rows: &'a [usize],
}

/// At the end of a block of the sequential pass: the local rows of the later measurements
/// (`later.from..`) get W's columns of the block's accepted measurements (`u_start..`) and the
/// block's mean increments, by the recurrence of [`rows`]: `P₀ Hᵀ`, plus the earlier blocks as
/// one multiply, plus the block itself in order. `wr` (row-major, stride `ldc`) already holds
/// their columns before `u_start`; `c` holds the coefficients; `y` is a work buffer.
#[allow(clippy::too_many_arguments)]
fn advance_later_rows(
    p0: &[f64],
    ld: usize,
    later: Later<'_>,
    accepted: &[rows::Accepted],
    u_start: usize,
    (wr, c, ldc): (&mut [f64], &[f64], usize),
    w_scale: f64,
    xr: &mut [f64],
    y: &mut Vec<f64>,
) {
    let from = later.from;
    let count = xr.len().saturating_sub(from);
    let block = accepted.get(u_start..).unwrap_or_default();
    if count == 0 || block.is_empty() || ldc == 0 {
        return;
    }
    let width = LANDMARK_DIM * block.len();
    y.resize(count * width, 0.0);
    // Column-major count × width: column 2j + t is M_{u_start + j}[:, t].
    let y = &mut y[..count * width];
    for (j, acc) in block.iter().enumerate() {
        for (t, hr) in acc.h.iter().enumerate() {
            let column = &mut y[(2 * j + t) * count..(2 * j + t + 1) * count];
            for (o, &row) in column.iter_mut().zip(&later.state_rows[from..]) {
                *o = dot5(hr, gather5(&acc.columns, |c| p0[c * ld + row]));
            }
        }
    }
    if u_start > 0 {
        let done = 2 * u_start;
        let a = DMatrixView::from_slice_with_strides(&wr[from * ldc..], count, done, ldc, 1);
        let b = DMatrixView::from_slice_with_strides(&c[done * ldc..], done, width, 1, ldc);
        lowrank::gemm_accumulate(&mut DMatrixViewMut::from_slice(y, count, width), 1.0, &a, &b);
    }
    let rows = wr[from * ldc..].chunks_exact_mut(ldc).zip(&mut xr[from..]);
    for (i, (w_row, x)) in rows.enumerate() {
        for (j, acc) in block.iter().enumerate() {
            let u = u_start + j;
            let (mut m0, mut m1) = (y[2 * j * count + i], y[(2 * j + 1) * count + i]);
            for q in u_start..u {
                let (x0, x1) = (w_row[2 * q], w_row[2 * q + 1]);
                m0 += x0 * c[2 * u * ldc + 2 * q] + x1 * c[2 * u * ldc + 2 * q + 1];
                m1 += x0 * c[(2 * u + 1) * ldc + 2 * q] + x1 * c[(2 * u + 1) * ldc + 2 * q + 1];
            }
            *x += m0 * acc.g_nu[0] + m1 * acc.g_nu[1];
            let first = m0 * acc.inv_l00;
            w_row[2 * u] = w_scale * first;
            w_row[2 * u + 1] = w_scale * ((m1 - first * acc.l10) * acc.inv_l11);
        }
    }
}

/// `keep` (increasing entries) as runs of consecutive entries: (old index, new index, length).
fn runs_of(keep: &[usize]) -> Vec<(usize, usize, usize)> {
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    for (new_i, &old_i) in keep.iter().enumerate() {
        match runs.last_mut() {
            Some((old, new, len)) if *old + *len == old_i && *new + *len == new_i => *len += 1,
            _ => runs.push((old_i, new_i, 1)),
        }
    }
    runs
}

/// The block of the entries `keep` (increasing) of the covariance buffer `p0` (square, leading
/// dimension `ld`), copied into `into` (replaced by an `ld` × `ld` buffer unless it is one),
/// columns in parallel. The entries outside the block are left as they were.
fn compact_into(p0: &[f64], ld: usize, keep: &[usize], into: Option<DMatrix<f64>>) -> DMatrix<f64> {
    let mut into = into.filter(|m| m.shape() == (ld, ld)).unwrap_or_else(|| DMatrix::zeros(ld, ld));
    let runs = runs_of(keep);
    let data = &mut into.as_mut_slice()[..ld * keep.len()];
    data.par_chunks_mut(ld).zip(keep).for_each(|(column, &old_j)| {
        let source = &p0[old_j * ld..(old_j + 1) * ld];
        for &(old_i, new_i, len) in &runs {
            column[new_i..new_i + len].copy_from_slice(&source[old_i..old_i + len]);
        }
    });
    into
}

/// The state entries that remain when the landmark slots flagged in `remove` are dropped.
fn keep_entries(remove: &[bool]) -> Vec<usize> {
    (0..POSE_DIM)
        .chain((0..remove.len()).filter(|&s| !remove[s]).flat_map(|s| {
            let a = POSE_DIM + LANDMARK_DIM * s;
            a..a + LANDMARK_DIM
        }))
        .collect()
}

/// `[f(x₀), …, f(x₄)]`, spelled out (`<[T; 5]>::map` was not inlined in the hot loops).
#[inline(always)]
fn gather5<T: Copy, U>(x: &[T; 5], f: impl Fn(T) -> U) -> [U; 5] {
    [f(x[0]), f(x[1]), f(x[2]), f(x[3]), f(x[4])]
}

/// `h · v` for the 5 non-zero columns of a measurement Jacobian row.
#[inline]
fn dot5(h: &[f64; 5], v: [f64; 5]) -> f64 {
    h[0] * v[0] + h[1] * v[1] + h[2] * v[2] + h[3] * v[3] + h[4] * v[4]
}

/// `(w · c0, w · c1)` over equal lengths, with four partial sums per product in a fixed order.
fn dot2(w: &[f64], c0: &[f64], c1: &[f64]) -> (f64, f64) {
    let (mut a, mut b) = ([0.0f64; 4], [0.0f64; 4]);
    let lanes = w.chunks_exact(4).zip(c0.chunks_exact(4)).zip(c1.chunks_exact(4));
    for ((x, y0), y1) in lanes {
        for l in 0..4 {
            a[l] += x[l] * y0[l];
            b[l] += x[l] * y1[l];
        }
    }
    let tail = w.len() / 4 * 4;
    let (mut ta, mut tb) = (0.0, 0.0);
    for ((&x, &y0), &y1) in w[tail..].iter().zip(&c0[tail..]).zip(&c1[tail..]) {
        ta += x * y0;
        tb += x * y1;
    }
    (((a[0] + a[1]) + (a[2] + a[3])) + ta, ((b[0] + b[1]) + (b[2] + b[3])) + tb)
}

/// One measurement's innovation, gated: its NIS, the verdict, the mean's gain step
/// `s S⁻¹ ν` (s the gain scale) and the Cholesky factor `S = L Lᵀ` (`l00`, `l10`, `l11`) from
/// which `W = w_scale · M L⁻ᵀ` is solved row by row.
struct Gated {
    nis: f64,
    accepted: bool,
    g_nu: Vector2<f64>,
    l00: f64,
    l10: f64,
    l11: f64,
}

/// The innovation covariance `s` (symmetrised) checked, inverted and applied: what both
/// update paths do per measurement.
fn gate(
    s: &Matrix2<f64>,
    measurement: &CheckedMeasurement,
    z_hat: Vector2<f64>,
    gate_nis: Option<f64>,
    gain_scale: f64,
) -> Result<Gated, EkfError> {
    let off = 0.5 * (s[(0, 1)] + s[(1, 0)]);
    let det = s[(0, 0)] * s[(1, 1)] - off * off;
    if !(det > 0.0 && s[(0, 0)] > 0.0 && det.is_finite()) {
        return Err(EkfError::NumericalFailure { id: measurement.id, det });
    }
    let s_inv = Matrix2::new(s[(1, 1)], -off, -off, s[(0, 0)]) / det;
    let innovation = measurement.z - z_hat;
    let nis = (innovation.transpose() * s_inv * innovation)[(0, 0)];
    let accepted = gate_nis.is_none_or(|gate| nis <= gate);
    // x ← x + K ν with K = M G, G = s S⁻¹.
    let g_nu = s_inv * innovation * gain_scale;
    // S = L Lᵀ; W = w_scale · M L⁻ᵀ, i.e. each row w solves w Lᵀ = m.
    let l00 = s[(0, 0)].sqrt();
    let l10 = off / l00;
    let l11 = (det / s[(0, 0)]).sqrt();
    Ok(Gated { nis, accepted, g_nu, l00, l10, l11 })
}

fn status_of(accepted: bool) -> MeasurementStatus {
    if accepted { MeasurementStatus::Accepted } else { MeasurementStatus::Rejected }
}

fn check_frame(measurements: &[Measurement]) -> Result<Vec<CheckedMeasurement>, EkfError> {
    let mut seen = std::collections::HashSet::with_capacity(measurements.len());
    measurements
        .iter()
        .map(|m| {
            let checked = check_measurement(m)?;
            if !seen.insert(m.id) {
                return Err(EkfError::DuplicateMeasurement { id: m.id });
            }
            Ok(checked)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn position_std_reads_the_position_block() {
        // Position block [[4, 1], [1, 2]]: trace 6, eigenvalues 3 ± √2.
        let cov = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.5]);
        let ekf = Ekf::from_state(EkfConfig::default(), &[0.0; 3], &cov, &[]).unwrap();
        let s = ekf.position_std();
        // Closed forms, a few ulps apart at most.
        assert!((s.sqrt_trace_m - 6f64.sqrt()).abs() < 1e-14);
        assert!((s.major_axis_m - (3.0 + 2f64.sqrt()).sqrt()).abs() < 1e-14);
    }

    #[test]
    fn nis_mean_and_normalised() {
        let report = FrameReport {
            frame: 1,
            outcomes: Vec::new(),
            accepted: 3,
            rejected: 1,
            unknown: 0,
            augmented: 0,
            pruned: Vec::new(),
            nis_sum: 10.0,
            nis_count: 4,
            position_std: PositionStd { sqrt_trace_m: 0.0, major_axis_m: 0.0 },
        };
        assert_eq!(report.nis_mean(), Some(2.5));
        assert_eq!(report.nis_normalised(), Some(1.25));
        let empty = FrameReport { nis_sum: 0.0, nis_count: 0, ..report };
        assert_eq!(empty.nis_mean(), None);
    }

    #[test]
    fn batch_augment_equals_one_by_one_bit_for_bit() {
        let mut ekf = Ekf::new(
            EkfConfig::default(),
            Pose2::new(1.0, -2.0, 0.3),
            [[1e-2, 2e-3, 1e-3], [2e-3, 2e-2, -1e-3], [1e-3, -1e-3, 5e-3]],
        )
        .unwrap();
        let m = |id: u64| {
            let t = id as f64;
            check_measurement(&Measurement {
                id,
                p_landmark_in_rover: [3.0 + 0.37 * t, -1.0 + 0.21 * t],
                covariance: [[0.01, 0.002], [0.002, 0.02]],
            })
            .unwrap()
        };
        for id in 0..5 {
            ekf.augment_checked(&[m(id)]).unwrap();
            ekf.predict(Odometry::new(0.4, 0.05, 0.1)).unwrap();
        }
        let batch: Vec<CheckedMeasurement> = (5..17).map(m).collect();
        let mut one_by_one = ekf.clone();
        ekf.augment_checked(&batch).unwrap();
        for x in &batch {
            one_by_one.augment_checked(std::slice::from_ref(x)).unwrap();
        }
        assert_eq!(ekf.ids, one_by_one.ids);
        let bits = |e: &Ekf| -> Vec<u64> {
            e.mean.iter().chain(e.covariance().iter()).map(|v| v.to_bits()).collect()
        };
        assert_eq!(bits(&ekf), bits(&one_by_one));
    }

    #[test]
    fn capacity_avoids_power_of_two_strides() {
        let mut ekf =
            Ekf::new(EkfConfig::default(), Pose2::new(0.0, 0.0, 0.0), [[0.0; 3]; 3]).unwrap();
        for id in 0..600 {
            let m = Measurement {
                id,
                p_landmark_in_rover: [3.0, 0.0],
                covariance: [[0.01, 0.0], [0.0, 0.01]],
            };
            ekf.augment(&m).unwrap();
            assert!(!ekf.cov.nrows().is_multiple_of(CACHE_ALIAS_STRIDE));
        }
        assert!(ekf.cov.nrows() >= ekf.state_dim());
    }
}
