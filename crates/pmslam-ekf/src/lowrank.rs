//! The one O(n²) kernel of the update: `P ← P + σ W Wᵀ` for an n×r factor W (r = 2 per
//! accepted measurement), σ = ±1, over the whole active block, keeping `P` exactly symmetric,
//! spread over rayon's pool.
//!
//! Exact symmetry: for a large rank one triangle (with the diagonal blocks) is computed by
//! recursive blocking ([`lower_blocks`]: off-diagonal blocks as matrix multiplies of 512 ×
//! [`TILE`], diagonal leaves of at most [`TILE`]), and each off-diagonal tile is copied
//! transposed onto the other triangle right after its multiply, while it is in cache. For a small
//! rank every entry is computed by the streaming loop, and element (i, j) is
//! `P_ij + σ Σ_k W_ik W_jk` while
//! (j, i) is `P_ji + σ Σ_k W_jk W_ik`: the products are equal (multiplication commutes) and are
//! summed in the same k order, so the two are bit-identical when `P_ij = P_ji`. Tests assert
//! exact symmetry, including at the benchmark's size.
//!
//! Determinism: the work is cut into pieces (blocks, column slabs and chunks) whose bounds
//! depend on `n` and `r` only, and every piece is computed by the same sequential code
//! whichever thread runs it, so the result is bit-identical for any number of threads.
//!
//! Cost: r·n² flops (only the lower triangle is multiplied) plus one read and write of P for
//! the multiply and one write for the mirrored copy.
//!
//! Layout: W is row-major (`w[i * r + k]`), so the rows of a tile's factors are one
//! contiguous run of memory, which matrixmultiply's packing reads in order
//! (`docs/benchmarks.md` compares it with a column-major W).

use nalgebra::storage::{Storage, StorageMut};
use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut, Dyn, Matrix};
use rayon::prelude::*;

/// Columns per slab of the multiply and of the mirror copy: the unit of parallel work. A slab's
/// right factor (r × 256) is packed once for the whole slab.
const TILE: usize = 256;
/// Rows per tile of an off-diagonal block of the recursion (a tile is about this × [`TILE`]).
const OFF_DIAGONAL_ROWS: usize = 512;
/// Smaller states run on the calling thread (the pieces are the same, so are the bits).
const PARALLEL_MIN_N: usize = 256;
/// matrixmultiply's block of the inner dimension for f64 (`D_KC`, its default).
const GEMM_KC: usize = 256;
/// A row tile of the off-diagonal blocks takes the rest of the rows when fewer than this would
/// be left after it (a tile of 5 rows or fewer would leave matrixmultiply).
const TILE_SLACK: usize = 8;

/// `cov[..n, ..n] += sign · w wᵀ` with `w` the n×r factor given row by row (`w[i * r + k]` is
/// entry (i, k)). `cov` is the capacity buffer (its leading dimension may exceed `n`).
pub(crate) fn add_symmetric_rank_k(
    cov: &mut DMatrix<f64>,
    n: usize,
    w: &[f64],
    r: usize,
    sign: f64,
) {
    /// Ranks up to this use the streaming loop (nalgebra's gemm only switches to
    /// `matrixmultiply` above 5 columns, and its fallback is slower than one fused pass).
    const STREAMING_MAX_RANK: usize = 4;
    if n == 0 || r == 0 || w.len() != n * r {
        return;
    }
    let ld = cov.nrows();
    let data = &mut cov.as_mut_slice()[..ld * n];
    let w = Factor { w, n, r };
    if r <= STREAMING_MAX_RANK {
        streaming(data, ld, w, sign);
        return;
    }
    lower_blocks(data, ld, (0, n), w, sign, n >= PARALLEL_MIN_N);
}

/// The factor W: n × r, row-major.
#[derive(Clone, Copy)]
struct Factor<'a> {
    w: &'a [f64],
    n: usize,
    r: usize,
}

/// `P[c0..c1, c0..c1] += σ W[c0..c1, :] W[c0..c1, :]ᵀ`, both triangles, recursively: split
/// the columns at h, do the two diagonal blocks (in parallel), then the off-diagonal block on
/// its upper side `P[c0..h, h..c1]`, in parallel slabs of about [`TILE`] of its (more
/// numerous) columns, each as multiplies of at most [`OFF_DIAGONAL_ROWS`] rows, each tile
/// copied transposed onto `P[h..c1, c0..h]` while it is in cache. Leaves (at most [`TILE`]
/// wide) are one multiply of the whole block and mirror their upper triangle from the lower
/// one. `columns` holds the columns `c0..c1` of the covariance buffer (leading dimension `ld`).
/// The splits depend on the sizes only, and an entry's bits do not depend on the block it is
/// computed in (see [`gemm_accumulate`]), so the bits do not depend on the number of threads.
fn lower_blocks(
    columns: &mut [f64],
    ld: usize,
    (c0, c1): (usize, usize),
    w: Factor<'_>,
    sign: f64,
    parallel: bool,
) {
    let size = c1 - c0;
    if size <= TILE {
        multiply(columns, ld, (c0, c0), (size, size), w, sign);
        for j in 1..size {
            for i in 0..j {
                columns[j * ld + c0 + i] = columns[i * ld + c0 + j];
            }
        }
        return;
    }
    // h − c0 ≈ (1 − 1/√2)·size: the off-diagonal block and the left diagonal block together
    // balance the right one. Rounded to the kernel's 8 rows.
    let h = c0 + ((size as f64 * (1.0 - std::f64::consts::FRAC_1_SQRT_2)) as usize).max(8) / 8 * 8;
    let (left, right) = columns.split_at_mut((h - c0) * ld);
    if parallel {
        rayon::join(
            || lower_blocks(left, ld, (c0, h), w, sign, parallel),
            || lower_blocks(right, ld, (h, c1), w, sign, parallel),
        );
    } else {
        lower_blocks(left, ld, (c0, h), w, sign, parallel);
        lower_blocks(right, ld, (h, c1), w, sign, parallel);
    }
    // The off-diagonal block is computed on its upper side, P[c0..h, h..c1] (rows c0..h of
    // the right columns), in slabs of about TILE right columns: the right block is the wider
    // one, so there are more and smaller units of parallel work than slabs of left columns
    // would give (better balanced on two threads). Slab widths absorb a remainder of fewer
    // than TILE_SLACK columns. The mirror targets: rows h..c1 of the left columns, cut like
    // the right columns, slab s holding one segment per left column.
    let mut bounds = vec![h];
    while let Some(&last) = bounds.last().filter(|&&b| b < c1) {
        bounds.push(if c1 - last < TILE + TILE_SLACK { c1 } else { last + TILE });
    }
    let mut slabs: Vec<Slab<'_>> = Vec::with_capacity(bounds.len());
    let mut rest = right;
    for pair in bounds.windows(2) {
        let (slab, tail) = rest.split_at_mut((pair[1] - pair[0]) * ld);
        slabs.push((pair[0], slab, Vec::with_capacity(h - c0)));
        rest = tail;
    }
    for column in left.chunks_mut(ld) {
        let mut segment = &mut column[h..c1];
        for (pair, (_, _, target)) in bounds.windows(2).zip(slabs.iter_mut()) {
            let (this, tail) = segment.split_at_mut(pair[1] - pair[0]);
            target.push(this);
            segment = tail;
        }
    }
    let slab = |(col, slab_columns, lower): &mut Slab<'_>| {
        let (col, width) = (*col, slab_columns.len() / ld);
        let mut row = c0;
        while row < h {
            let rows =
                if h - row < OFF_DIAGONAL_ROWS + TILE_SLACK { h - row } else { OFF_DIAGONAL_ROWS };
            multiply(slab_columns, ld, (row, col), (rows, width), w, sign);
            transpose_into(
                slab_columns,
                ld,
                (row, rows),
                width,
                &mut lower[row - c0..row - c0 + rows],
            );
            row += rows;
        }
    };
    if parallel {
        slabs.par_iter_mut().for_each(slab);
    } else {
        slabs.iter_mut().for_each(slab);
    }
}

/// A slab of an off-diagonal block: its first column, its columns of the buffer, and the
/// segments of the transposed tile's target, one per column of the other side.
type Slab<'a> = (usize, &'a mut [f64], Vec<&'a mut [f64]>);

/// `dst[a][b] = src[b·ld + row + a]` for a < rows, b < width: the tile at rows `row..` of the
/// columns in `src`, transposed into `rows` destination segments, 8×8 blocks at a time
/// (contiguous reads and writes).
fn transpose_into(
    src: &[f64],
    ld: usize,
    (row, rows): (usize, usize),
    width: usize,
    dst: &mut [&mut [f64]],
) {
    for a0 in (0..rows).step_by(8) {
        for b0 in (0..width).step_by(8) {
            if a0 + 8 <= rows && b0 + 8 <= width {
                let mut tile = [[0.0f64; 8]; 8];
                for (b, t) in tile.iter_mut().enumerate() {
                    let start = (b0 + b) * ld + row + a0;
                    t.copy_from_slice(&src[start..start + 8]);
                }
                for (a, d) in dst[a0..a0 + 8].iter_mut().enumerate() {
                    for (x, t) in d[b0..b0 + 8].iter_mut().zip(&tile) {
                        *x = t[a];
                    }
                }
            } else {
                for (a, d) in dst.iter_mut().enumerate().take((a0 + 8).min(rows)).skip(a0) {
                    for (b, x) in d.iter_mut().enumerate().take((b0 + 8).min(width)).skip(b0) {
                        *x = src[b * ld + row + a];
                    }
                }
            }
        }
    }
}

/// `P[row.., col..][..rows, ..cols] += σ W[row.., :] W[col.., :]ᵀ`, where `columns` starts at
/// column `col` of the buffer.
fn multiply(
    columns: &mut [f64],
    ld: usize,
    (row, col): (usize, usize),
    (rows, cols): (usize, usize),
    Factor { w, r, .. }: Factor<'_>,
    sign: f64,
) {
    let mut y = DMatrixViewMut::from_slice_with_strides_mut(&mut columns[row..], rows, cols, 1, ld);
    // W[row.., :] (rows × r) and W[col.., :]ᵀ (r × cols), both views into row-major W.
    let a = DMatrixView::from_slice_with_strides(&w[row * r..], rows, r, r, 1);
    let b = DMatrixView::from_slice(&w[col * r..(col + cols) * r], r, cols);
    gemm_accumulate(&mut y, sign, &a, &b);
}

/// `y += alpha · a · b`, through matrixmultiply (nalgebra's gemm) when every dimension exceeds
/// 5 (or the inner one does: the others are then padded with zeros), else by a plain loop. nalgebra 0.35's own small-size fallback must not see a factor whose
/// columns are strided (row-major views): it walks the column's whole underlying slice, not its
/// rows, and reads and writes out of bounds.
///
/// The plain loop does matrixmultiply's arithmetic for each entry (its FMA kernels, the ones
/// chosen on x86-64 with AVX-512 or FMA): per block of [`GEMM_KC`] inner indices the products
/// are summed by fused multiply-adds in index order from zero, and the block's sum `ab` enters
/// as `y ← alpha·ab + y` in one fused multiply-add. So an entry's bits do not depend on the
/// size of the block it is computed in (which depends on the state size: the update's results
/// are the same whether pruned landmarks are dropped before or after it).
pub(crate) fn gemm_accumulate<SY, SA, SB>(
    y: &mut Matrix<f64, Dyn, Dyn, SY>,
    alpha: f64,
    a: &Matrix<f64, Dyn, Dyn, SA>,
    b: &Matrix<f64, Dyn, Dyn, SB>,
) where
    SY: StorageMut<f64, Dyn, Dyn>,
    SA: Storage<f64, Dyn, Dyn>,
    SB: Storage<f64, Dyn, Dyn>,
{
    const NALGEBRA_SMALL_DIM: usize = 5;
    let (rows, cols) = y.shape();
    let inner = a.ncols();
    if rows > NALGEBRA_SMALL_DIM && cols > NALGEBRA_SMALL_DIM && inner > NALGEBRA_SMALL_DIM {
        y.gemm(alpha, a, b, 1.0);
        return;
    }
    if inner > NALGEBRA_SMALL_DIM && rows > 0 && cols > 0 {
        // Few rows or columns (e.g. the row pass's last block of one or two measurements):
        // padded with zero rows and columns to matrixmultiply's sizes, which computes every
        // entry on its own, so the real ones get its arithmetic (and its speed).
        let (padded_rows, padded_cols) =
            (rows.max(NALGEBRA_SMALL_DIM + 1), cols.max(NALGEBRA_SMALL_DIM + 1));
        let mut yp = DMatrix::<f64>::zeros(padded_rows, padded_cols);
        yp.view_mut((0, 0), (rows, cols)).copy_from(y);
        let mut ap = DMatrix::<f64>::zeros(padded_rows, inner);
        ap.view_mut((0, 0), (rows, inner)).copy_from(a);
        let mut bp = DMatrix::<f64>::zeros(inner, padded_cols);
        bp.view_mut((0, 0), (inner, cols)).copy_from(b);
        yp.gemm(alpha, &ap, &bp, 1.0);
        y.copy_from(&yp.view((0, 0), (rows, cols)));
        return;
    }
    for j in 0..cols {
        for i in 0..rows {
            let mut c = y[(i, j)];
            for k0 in (0..inner).step_by(GEMM_KC) {
                let mut ab = 0.0f64;
                for p in k0..(k0 + GEMM_KC).min(inner) {
                    ab = a[(i, p)].mul_add(b[(p, j)], ab);
                }
                c = alpha.mul_add(ab, c);
            }
            y[(i, j)] = c;
        }
    }
}

/// One pass over all n² entries for a small rank: column j gets `σ Σ_k w[:, k] w[j, k]`, summed
/// over k in the same order for every entry; columns in parallel chunks.
fn streaming(data: &mut [f64], ld: usize, Factor { w, n, r }: Factor<'_>, sign: f64) {
    /// Columns per parallel chunk.
    const STREAMING_COLUMNS: usize = 64;
    let chunk = |(c, columns): (usize, &mut [f64])| {
        for (dj, column) in columns.chunks_mut(ld).enumerate() {
            let j = c * STREAMING_COLUMNS + dj;
            let column = &mut column[..n];
            match r {
                1 => {
                    let a0 = w[j];
                    for (c, &x0) in column.iter_mut().zip(w) {
                        *c += sign * (x0 * a0);
                    }
                }
                2 => {
                    let (a0, a1) = (w[2 * j], w[2 * j + 1]);
                    for (c, wi) in column.iter_mut().zip(w.chunks_exact(2)) {
                        // Same expression for (i, j) and (j, i): products commute, sum in k order.
                        *c += sign * (wi[0] * a0 + wi[1] * a1);
                    }
                }
                _ => {
                    let wj = &w[j * r..(j + 1) * r];
                    for (c, wi) in column.iter_mut().zip(w.chunks_exact(r)) {
                        let mut sum = wi[0] * wj[0];
                        for k in 1..r {
                            sum += wi[k] * wj[k];
                        }
                        *c += sign * sum;
                    }
                }
            }
        }
    };
    if n < PARALLEL_MIN_N {
        data.chunks_mut(ld * STREAMING_COLUMNS).enumerate().for_each(chunk);
    } else {
        data.par_chunks_mut(ld * STREAMING_COLUMNS).enumerate().for_each(chunk);
    }
}
