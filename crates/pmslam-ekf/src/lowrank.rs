//! The one O(n²) kernel of the update: `P ← P + D Mᵀ` for an n×r pair (D, M) whose product is
//! symmetric, applied to the upper block triangle and mirrored so that `P` stays exactly
//! symmetric.

use nalgebra::{DMatrix, DMatrixView};

/// Width of the column blocks handed to the matrix multiply. Each block updates rows
/// `0..block_end` only, so about half of `P` (plus half of each diagonal block) is computed;
/// 256 keeps the wasted lower part of diagonal blocks near 10 % at n = 2000 while each call
/// stays large enough for `matrixmultiply`'s packing to pay off.
const GEMM_BLOCK: usize = 256;
/// Side of the tiles of the mirror pass: a 32×32 source tile (8 KiB) and its destination stay in
/// L1 while one is transposed into the other.
const MIRROR_TILE: usize = 32;

/// `cov[..n, ..n] += d · mᵀ`, where `d · mᵀ` is symmetric by construction (`d = m T` with `T`
/// symmetric). Only the upper block triangle is computed; the strict lower triangle is then
/// overwritten with the transpose of the upper one, so the result is exactly symmetric.
/// `cov` is the capacity buffer (its leading dimension may exceed `n`).
pub(crate) fn add_symmetric_low_rank(cov: &mut DMatrix<f64>, n: usize, d: DMatrixView<'_, f64>, m: DMatrixView<'_, f64>) {
    if n == 0 || d.ncols() == 0 {
        return;
    }
    // rᵀ×n copy of m, so every block's right factor is a plain column range (r·n values: an
    // n×2 temporary per measurement, never n×n).
    let m_t = m.transpose();
    let mut col = 0;
    while col < n {
        let width = GEMM_BLOCK.min(n - col);
        let rows = col + width;
        let mut target = cov.view_mut((0, col), (rows, width));
        target.gemm(1.0, &d.rows(0, rows), &m_t.columns(col, width), 1.0);
        col += width;
    }
    mirror_upper_to_lower(cov, n);
}

/// Copies the strict upper triangle of `cov[..n, ..n]` onto the strict lower one, tile by tile.
pub(crate) fn mirror_upper_to_lower(cov: &mut DMatrix<f64>, n: usize) {
    let ld = cov.nrows();
    let data = cov.as_mut_slice();
    let mut col_tile = 0;
    while col_tile < n {
        let col_end = (col_tile + MIRROR_TILE).min(n);
        let mut row_tile = col_tile;
        while row_tile < n {
            let row_end = (row_tile + MIRROR_TILE).min(n);
            for j in col_tile..col_end {
                for i in row_tile.max(j + 1)..row_end {
                    // Lower (i, j) ← upper (j, i).
                    data[i + j * ld] = data[j + i * ld];
                }
            }
            row_tile = row_end;
        }
        col_tile = col_end;
    }
}
