//! The one O(n²) kernel of the update: `P ← P + σ W Wᵀ` for an n×r factor W (r = 2 per
//! accepted measurement), σ = ±1, over the whole active block, keeping `P` exactly symmetric.
//!
//! Exact symmetry comes from two facts. (1) Element (i, j) is `P_ij + σ Σ_k W_ik W_jk` and
//! element (j, i) is `P_ji + σ Σ_k W_jk W_ik`: the products are equal (multiplication commutes,
//! also inside a fused multiply-add), so any kernel that accumulates over k in the same order for
//! every element gives bit-identical results for the two when `P_ij = P_ji`; that is how the
//! diagonal tiles and the small-rank loop are computed. (2) Off-diagonal tiles are computed once,
//! above the diagonal, and copied transposed below it while they are still in cache. Tests assert
//! exact symmetry, including at the benchmark's size.
//!
//! Cost: the update is bound by memory traffic (P is read and written once) and by r·n² flops;
//! computing only the upper tiles halves the flops, and the transposed copy comes from L2.

use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut};

/// Side of the square tiles handed to the matrix multiply: a 256×256 f64 tile (512 KiB) stays
/// in the 2 MiB L2 between its update and its transposed copy, and is large enough for
/// `matrixmultiply`'s packing to pay off.
const TILE: usize = 256;
/// Ranks up to this use the streaming loop (nalgebra's gemm only switches to `matrixmultiply`
/// above 5 columns, and its fallback is slower than one fused pass).
const STREAMING_MAX_RANK: usize = 4;

/// `cov[..n, ..n] += sign · w wᵀ` with `w` the n×r column-major factor. `cov` is the
/// capacity buffer (its leading dimension may exceed `n`); `w_t` is a reusable buffer.
pub(crate) fn add_symmetric_rank_k(
    cov: &mut DMatrix<f64>,
    n: usize,
    w: &[f64],
    r: usize,
    sign: f64,
    w_t: &mut Vec<f64>,
) {
    if n == 0 || r == 0 || w.len() != n * r {
        return;
    }
    let w = DMatrixView::from_slice(w, n, r);
    if r <= STREAMING_MAX_RANK {
        streaming(cov, n, &w, sign);
        return;
    }
    // r×n copy of w so the right factor is a plain matrix (an n×2-per-measurement buffer,
    // never n×n).
    w_t.resize(r * n, 0.0);
    let mut w_t = DMatrixViewMut::from_slice(w_t, r, n);
    w.transpose_to(&mut w_t);
    let mut jb = 0;
    while jb < n {
        let wj = TILE.min(n - jb);
        let mut ib = 0;
        while ib <= jb {
            let wi = TILE.min(n - ib);
            cov.view_mut((ib, jb), (wi, wj)).gemm(sign, &w.rows(ib, wi), &w_t.columns(jb, wj), 1.0);
            if ib != jb {
                copy_transposed(cov, (ib, jb), (wi, wj));
            }
            ib += wi;
        }
        jb += wj;
    }
}

/// One pass over all n² entries for a small rank: column j gets `σ Σ_k w[:, k] w[j, k]`, summed
/// over k in the same order for every entry.
fn streaming(cov: &mut DMatrix<f64>, n: usize, w: &DMatrixView<'_, f64>, sign: f64) {
    let ld = cov.nrows();
    let r = w.ncols();
    let columns: Vec<&[f64]> = (0..r).map(|k| w.column(k).data.into_slice()).collect();
    let data = cov.as_mut_slice();
    for j in 0..n {
        let column = &mut data[j * ld..j * ld + n];
        match r {
            1 => {
                let a = sign * columns[0][j];
                for (c, &w0) in column.iter_mut().zip(columns[0]) {
                    *c += w0 * a;
                }
            }
            2 => {
                let (w0, w1) = (columns[0], columns[1]);
                let (a0, a1) = (w0[j], w1[j]);
                for ((c, &x0), &x1) in column.iter_mut().zip(w0).zip(w1) {
                    // Same expression for (i, j) and (j, i): products commute, sum in k order.
                    *c += sign * (x0 * a0 + x1 * a1);
                }
            }
            _ => {
                for (i, c) in column.iter_mut().enumerate() {
                    let mut sum = 0.0;
                    for wk in &columns {
                        sum += wk[i] * wk[j];
                    }
                    *c += sign * sum;
                }
            }
        }
    }
}

/// Writes the transpose of the block at `(row, col)` of size `(rows, cols)` (above the
/// diagonal) to the mirrored block at `(col, row)`: each destination column is one contiguous
/// run of `cols` values, read across `cols` source columns whose cache lines are reused by the
/// next 7 destination columns (the source tile is in L2, its `cols` active lines in L1).
fn copy_transposed(
    cov: &mut DMatrix<f64>,
    (row, col): (usize, usize),
    (rows, cols): (usize, usize),
) {
    let ld = cov.nrows();
    let data = cov.as_mut_slice();
    for x in 0..rows {
        let dst_start = col + (row + x) * ld;
        for y in 0..cols {
            data[dst_start + y] = data[(row + x) + (col + y) * ld];
        }
    }
}
