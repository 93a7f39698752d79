//! The map: augmenting new landmarks, pruning, and compacting the state.

use super::*;

/// Smallest capacity (in state entries) of the covariance buffer.
const MIN_CAPACITY: usize = 32;
/// Leading dimensions that are multiples of this are padded: a power-of-two column stride maps
/// every column start onto the same cache sets and makes the tiled passes thrash.
pub(super) const CACHE_ALIAS_STRIDE: usize = 64;
const CAPACITY_PAD: usize = 8;
/// States from this size augment on rayon's pool.
const PARALLEL_AUGMENT_MIN_N: usize = 256;

impl Ekf {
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
    pub(super) fn augment_prepare(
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
    pub(super) fn augment_checked(&mut self, ms: &[CheckedMeasurement]) -> Result<(), EkfError> {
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
    pub(super) fn reserve(&mut self, dim: usize) {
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
    pub(super) fn unseen_before_update(&self, checked: &[CheckedMeasurement]) -> Option<Vec<bool>> {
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
    pub(super) fn compact_slots(&mut self, remove: &[bool]) -> Vec<u64> {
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
    pub(super) fn compact_entries(&mut self, keep_entries: &[usize]) {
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
}

/// `keep` (increasing entries) as runs of consecutive entries: (old index, new index, length).
pub(super) fn runs_of(keep: &[usize]) -> Vec<(usize, usize, usize)> {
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
pub(super) fn compact_into(
    p0: &[f64],
    ld: usize,
    keep: &[usize],
    into: Option<DMatrix<f64>>,
) -> DMatrix<f64> {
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
pub(super) fn keep_entries(remove: &[bool]) -> Vec<usize> {
    (0..POSE_DIM)
        .chain((0..remove.len()).filter(|&s| !remove[s]).flat_map(|s| {
            let a = POSE_DIM + LANDMARK_DIM * s;
            a..a + LANDMARK_DIM
        }))
        .collect()
}
