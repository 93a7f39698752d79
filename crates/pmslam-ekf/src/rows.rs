//! The O(n·m²) part of a frame's update, row by row, in parallel: the factors `W_u` of the
//! frame's accepted measurements and the mean update `x += Σ_u M_u G_u ν_u`.
//!
//! For every row i the recurrence over the accepted measurements u (in order) is
//!
//! ```text
//! M_u[i, :] = P₀[i, :] H_uᵀ + Σ_{q<u} W_q[i, :] C_qu,      C_qu = σ (H_u W_q)ᵀ   (2×2)
//! W_u[i, :] = w_scale · M_u[i, :] L_u⁻ᵀ,                 x[i] += M_u[i, :] G_u ν_u
//! ```
//!
//! where everything but the rows of `M` and `W` (the Jacobians H_u, the Cholesky factors L_u of
//! the innovation covariances, the gains and the coefficients C) was fixed by the sequential
//! pass over the measurements (which needs only the pose rows and the measured landmarks' rows).
//! So the rows are independent: they are processed in chunks of [`ROW_CHUNK`] rows on rayon's
//! pool, and within a chunk the measurements go in blocks of [`BLOCK`], the earlier blocks'
//! contribution `W_{<u₀} C_{<u₀, block}` as one matrix multiply and the block itself by the
//! recurrence. The chunks and blocks depend only on n and m, so the bits do not depend on the
//! number of threads.

use nalgebra::{DMatrixView, DMatrixViewMut};
use rayon::prelude::*;

/// Rows per parallel chunk: its factors (`ROW_CHUNK` × 2m) stay in L2 for m up to a few hundred.
const ROW_CHUNK: usize = 128;
/// Measurements per block: the earlier blocks enter through one multiply of rank 2·u₀.
const BLOCK: usize = 32;
/// Smaller states run on the calling thread (the pieces are the same, so are the bits).
const PARALLEL_MIN_N: usize = 2 * ROW_CHUNK;

thread_local! {
    static LOCAL: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// What the row pass needs of one accepted measurement.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Accepted {
    /// The state indices of the 5 non-zero columns of H (pose, then landmark).
    pub columns: [usize; 5],
    /// H restricted to those columns.
    pub h: [[f64; 5]; 2],
    /// `1 / L₀₀`, `L₁₀`, `1 / L₁₁` of `S = L Lᵀ`.
    pub inv_l00: f64,
    pub l10: f64,
    pub inv_l11: f64,
    /// `G ν = s S⁻¹ ν`, the mean update is `M G ν`.
    pub g_nu: [f64; 2],
}

/// The coefficients of the recurrence: `c[(2u + r) * ldc + 2q + t] = C_qu[t, r]` for q < u.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Coefficients<'a> {
    pub c: &'a [f64],
    pub ldc: usize,
}

/// Computes the factors of all rows into `w_rows` (`w_rows[i * 2m + 2u + t] = W_u[i, t]`, m =
/// `accepted.len()`) and adds the mean update to `mean` (length n). `p0` is the covariance
/// buffer (leading dimension `ld`, exactly symmetric, so row i of P₀ is read down column i).
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    p0: &[f64],
    ld: usize,
    accepted: &[Accepted],
    coefficients: Coefficients<'_>,
    w_scale: f64,
    mean: &mut [f64],
    w_rows: &mut [f64],
) {
    let n = mean.len();
    let r = 2 * accepted.len();
    if n == 0 || r == 0 || w_rows.len() != n * r {
        return;
    }
    let work = |(chunk, (w_chunk, x)): (usize, (&mut [f64], &mut [f64]))| {
        // A work buffer per thread, kept across frames (a fresh one would be page-faulted in).
        LOCAL.with_borrow_mut(|local| {
            solve_chunk(
                p0,
                ld,
                accepted,
                coefficients,
                w_scale,
                chunk * ROW_CHUNK,
                x,
                w_chunk,
                local,
            );
        });
    };
    if n < PARALLEL_MIN_N {
        w_rows.chunks_mut(ROW_CHUNK * r).zip(mean.chunks_mut(ROW_CHUNK)).enumerate().for_each(work);
    } else {
        w_rows
            .par_chunks_mut(ROW_CHUNK * r)
            .zip(mean.par_chunks_mut(ROW_CHUNK))
            .enumerate()
            .for_each(work);
    }
}

/// Rows `i0 .. i0 + x.len()`; `local` is a work buffer (every entry read is written first).
#[allow(clippy::too_many_arguments)]
fn solve_chunk(
    p0: &[f64],
    ld: usize,
    accepted: &[Accepted],
    Coefficients { c, ldc }: Coefficients<'_>,
    w_scale: f64,
    i0: usize,
    x: &mut [f64],
    w_chunk: &mut [f64],
    local: &mut Vec<f64>,
) {
    let rows = x.len();
    let used = accepted.len();
    let r = 2 * used;
    local.resize(rows * r, 0.0);
    // Column-major rows × r: column 2u + t is W_u[:, t] for the chunk's rows.
    let local = &mut local[..rows * r];
    let mut u0 = 0;
    while u0 < used {
        let u1 = (u0 + BLOCK).min(used);
        // M_u ← P₀ H_uᵀ from the 5 relevant columns of P₀.
        for (u, acc) in accepted.iter().enumerate().take(u1).skip(u0) {
            let [c0, c1, c2, c3, c4] = acc.columns.map(|k| &p0[k * ld + i0..k * ld + i0 + rows]);
            let [h0, h1] = acc.h;
            let (m0, m1) = local[2 * u * rows..(2 * u + 2) * rows].split_at_mut(rows);
            // Zipped slices of equal length: no bounds checks, vectorisable.
            let p = c0.iter().zip(c1).zip(c2).zip(c3).zip(c4);
            for ((o0, o1), p) in m0.iter_mut().zip(m1.iter_mut()).zip(p) {
                let ((((&p0i, &p1i), &p2i), &p3i), &p4i) = p;
                *o0 = h0[0] * p0i + h0[1] * p1i + h0[2] * p2i + h0[3] * p3i + h0[4] * p4i;
                *o1 = h1[0] * p0i + h1[1] * p1i + h1[2] * p2i + h1[3] * p3i + h1[4] * p4i;
            }
        }
        // The earlier blocks: M_block += W_{<u₀} C_{<u₀, block}.
        if u0 > 0 {
            let (done, current) = local.split_at_mut(2 * u0 * rows);
            let width = 2 * (u1 - u0);
            let a = DMatrixView::from_slice(done, rows, 2 * u0);
            let b = DMatrixView::from_slice_with_strides(&c[2 * u0 * ldc..], 2 * u0, width, 1, ldc);
            let mut y = DMatrixViewMut::from_slice(&mut current[..width * rows], rows, width);
            crate::lowrank::gemm_accumulate(&mut y, 1.0, &a, &b);
        }
        // The block itself, in order: M_u += Σ_{u₀≤q<u} W_q C_qu, then W_u and the mean.
        for (u, acc) in accepted.iter().enumerate().take(u1).skip(u0) {
            let (before, this) = local.split_at_mut(2 * u * rows);
            let (m0, m1) = this[..2 * rows].split_at_mut(rows);
            for q in u0..u {
                let (wq0, wq1) = before[2 * q * rows..(2 * q + 2) * rows].split_at(rows);
                let (e00, e01) = (c[2 * u * ldc + 2 * q], c[2 * u * ldc + 2 * q + 1]);
                let (e10, e11) = (c[(2 * u + 1) * ldc + 2 * q], c[(2 * u + 1) * ldc + 2 * q + 1]);
                for (((o0, o1), &x0), &x1) in m0.iter_mut().zip(m1.iter_mut()).zip(wq0).zip(wq1) {
                    *o0 += x0 * e00 + x1 * e01;
                    *o1 += x0 * e10 + x1 * e11;
                }
            }
            let [g0, g1] = acc.g_nu;
            let (inv_l00, l10, inv_l11) = (acc.inv_l00, acc.l10, acc.inv_l11);
            for ((xi, o0), o1) in x.iter_mut().zip(m0.iter_mut()).zip(m1.iter_mut()) {
                let (mi0, mi1) = (*o0, *o1);
                *xi += mi0 * g0 + mi1 * g1;
                let first = mi0 * inv_l00;
                *o0 = w_scale * first;
                *o1 = w_scale * ((mi1 - first * l10) * inv_l11);
            }
        }
        u0 = u1;
    }
    // Transpose into the row-major output.
    for (i, out) in w_chunk.chunks_exact_mut(r).enumerate() {
        for (k, o) in out.iter_mut().enumerate() {
            *o = local[k * rows + i];
        }
    }
}
