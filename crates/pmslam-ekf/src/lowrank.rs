//! The one O(n²) kernel of the update: `P ← P + σ W Wᵀ` for an n×r factor W (r = 2 per
//! accepted measurement), σ = ±1, over the whole active block.
//!
//! The result is exactly symmetric without a mirror pass: element (i, j) is
//! `P_ij + σ Σ_k W_ik W_jk` and element (j, i) is `P_ji + σ Σ_k W_jk W_ik`; the products are
//! equal (multiplication commutes, also inside a fused multiply-add), and the matrix multiply
//! accumulates over k in the same order for every element, so the two sums are bit-identical
//! when `P_ij = P_ji`. (Tests assert exact symmetry, including at the benchmark's size.)
//! Computing the lower triangle by arithmetic is cheaper than copying it: the update is bound by
//! memory traffic, and a mirror pass costs one more strided read and write of half the matrix.

use nalgebra::{DMatrix, DMatrixView};

/// `cov[..n, ..n] += sign · w wᵀ`. `cov` is the capacity buffer (its leading dimension may
/// exceed `n`); `w` is n×r. Uses `matrixmultiply` (SIMD, cache-blocked) through nalgebra's
/// `gemm` once r > 5, nalgebra's column-by-column axpy below that.
pub(crate) fn add_symmetric_rank_k(cov: &mut DMatrix<f64>, n: usize, w: DMatrixView<'_, f64>, sign: f64) {
    if n == 0 || w.ncols() == 0 {
        return;
    }
    // r×n copy of w so the right factor is a plain matrix (an n×2-per-measurement temporary,
    // never n×n).
    let w_t = w.transpose();
    cov.view_mut((0, 0), (n, n)).gemm(sign, &w, &w_t, 1.0);
}
