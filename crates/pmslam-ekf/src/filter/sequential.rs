//! The sequential update of a frame's measurements (the Joseph form, gated).

use super::map::{compact_into, keep_entries};
use super::*;

/// Frames with `n · m` (state size × known measurements) up to this run the one-pass update
/// ([`Ekf::update_sequential_small`]): its n × 2m factor (≤ 1 MiB) stays in cache, and the
/// separate pass over the local rows would cost as much as it saves.
const SMALL_FRAME: usize = 65_536;
/// Measurements per block of the sequential pass (see `advance_later_rows`).
const SEQUENTIAL_BLOCK: usize = 32;

impl Ekf {
    /// [`Ekf::update_sequential`] for small frames (`n · m` up to [`SMALL_FRAME`]): the
    /// recurrence for M and W over all n rows at once, measurement by measurement (W, n × 2m,
    /// stays in cache), and the rank-2m update at the end. No separate pass over the local
    /// rows, no threads.
    pub(super) fn update_sequential_small(
        &mut self,
        known: &[(usize, CheckedMeasurement)],
        gain_scale: f64,
    ) -> Result<Vec<(f64, bool)>, EkfError> {
        let n = self.mean.len();
        let ld = self.cov.nrows();
        let (sign, w_scale) = joseph_factor(gain_scale);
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
            let Linearised { z_hat, columns, h } = linearise(&mean, a, a);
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
    pub(super) fn update_sequential(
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
        let (sign, w_scale) = joseph_factor(gain_scale);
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
                    let Linearised { z_hat, columns, h } = linearise(&xr, la, a);
                    let locals = [0, 1, 2, la, la + 1];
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

/// The Joseph form as `P + σ W Wᵀ` for gain scale s (crate docs, "The covariance update"):
/// the sign σ of `s² − 2s` and the scale `sqrt|s² − 2s|` of W.
fn joseph_factor(gain_scale: f64) -> (f64, f64) {
    let joseph_coefficient = gain_scale * gain_scale - 2.0 * gain_scale;
    (joseph_coefficient.signum(), joseph_coefficient.abs().sqrt())
}

/// A measurement linearised at an estimate: the predicted point, the five state columns its
/// Jacobian touches (the pose and the landmark's two) and its two rows over those columns.
struct Linearised {
    z_hat: Vector2<f64>,
    columns: [usize; 5],
    h: [[f64; 5]; 2],
}

/// Linearises the observation of the landmark at entries `at`, `at + 1` of `x` (the pose at
/// its head) whose state columns start at `column`.
#[inline]
fn linearise(x: &[f64], at: usize, column: usize) -> Linearised {
    let pose = Pose2::new(x[0], x[1], x[2]);
    let landmark = Vector2::new(x[at], x[at + 1]);
    let z_hat = model::observe(pose, landmark);
    let (h_pose, h_l) = model::observe_jacobians(pose, landmark);
    let h = [
        [h_pose[(0, 0)], h_pose[(0, 1)], h_pose[(0, 2)], h_l[(0, 0)], h_l[(0, 1)]],
        [h_pose[(1, 0)], h_pose[(1, 1)], h_pose[(1, 2)], h_l[(1, 0)], h_l[(1, 1)]],
    ];
    Linearised { z_hat, columns: [0, 1, 2, column, column + 1], h }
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
