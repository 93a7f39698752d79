//! Wider-vector (AVX2) builds of the SURF hot loops, chosen at run time.
//!
//! Every kernel here performs the same IEEE operations, in the same order per value, as the
//! portable code it replaces (lanes only run independent values side by side; no fused
//! multiply-add, no reordered sums), so the results are bit-identical; the unit tests of
//! each caller compare the two paths. One exception: the suppression ([`hmax_row`],
//! [`row_maxima_hmax`]) compares a centre with the maximum of its neighbours instead of with
//! each, which selects the same maxima for finite values, and the layers are finite (see
//! [`hmax_row`]). The portable code stays the default on CPUs without
//! AVX2 and when the environment variable `PMSLAM_SURF_PORTABLE` is set (to check the two
//! paths against each other, e.g. with the fingerprint test); `PMSLAM_SURF_NO_AVX512` keeps
//! the AVX2 kernels but not the AVX-512F ones, the path of a CPU with AVX2 only.
// The intrinsics need `unsafe` (target features, raw-pointer reads); each use states why
// it is sound.
#![allow(unsafe_code)]

/// `true` when the AVX2 kernels may run (detected once; `PMSLAM_SURF_PORTABLE` disables them).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn avx2() -> bool {
    use std::sync::OnceLock;
    static USE: OnceLock<bool> = OnceLock::new();
    *USE.get_or_init(|| {
        std::env::var_os("PMSLAM_SURF_PORTABLE").is_none() && is_x86_feature_detected!("avx2")
    })
}

/// No AVX2 kernels off x86-64.
#[cfg(not(target_arch = "x86_64"))]
#[inline]
pub(crate) fn avx2() -> bool {
    false
}

/// The descriptor's 21x21 cells padded to whole vectors of eight.
#[cfg(target_arch = "x86_64")]
const FLAT_CELLS: usize = 448;

/// Per flat cell `n` (see `exact_cells_avx2`): `a - 10` and `b - 10` for its column
/// `a = n % 21` and row `b = n / 21`, as `f32` (exact), the padding repeating the last cell.
#[cfg(target_arch = "x86_64")]
#[allow(clippy::type_complexity)]
static CELL_OFFSETS: std::sync::LazyLock<([f32; FLAT_CELLS], [f32; FLAT_CELLS])> =
    std::sync::LazyLock::new(|| {
        let n = |k: usize| k.min(21 * 21 - 1);
        (
            std::array::from_fn(|k| (n(k) % 21) as f32 - 10.0),
            std::array::from_fn(|k| (n(k) / 21) as f32 - 10.0),
        )
    });

/// Inputs of [`exact_cells`]: the integral table and the point's lattice.
#[derive(Debug)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) struct CellLattice<'a> {
    /// The table, row-major.
    pub data: &'a [u32],
    /// Image width (the table is one larger each way).
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// The keypoint's column.
    pub x: f32,
    /// The keypoint's row.
    pub y: f32,
    /// Its scale (the cell spacing and side).
    pub s: f32,
    /// Sine of the orientation.
    pub sin: f32,
    /// Cosine of the orientation.
    pub cos: f32,
    /// Half the cell side.
    pub half: f32,
}

/// The descriptor's 21x21 exact cells (as `descriptor::exact_cells`) with AVX2 (the table
/// pairs read by scalar 8-byte loads); `false` (and `cell` untouched) when AVX2 is
/// unavailable or the table is too large for 32-bit indices.
#[cfg(target_arch = "x86_64")]
pub(crate) fn exact_cells(lat: &CellLattice<'_>, cell: &mut [[f32; 21]; 21]) -> bool {
    // Indices (and k + stride + 1) must fit i32, positions 2^23 (the rounding trick).
    let fits = lat.data.len() < i32::MAX as usize
        && lat.width < 1 << 23
        && lat.height < 1 << 23
        && lat.width >= 1
        && lat.height >= 1
        && lat.data.len() == (lat.width + 1) * (lat.height + 1);
    if !(fits && avx2()) {
        return false;
    }
    // SAFETY: AVX2 was detected at run time (`avx2()`).
    unsafe { exact_cells_avx2(lat, cell) };
    true
}

/// Off x86-64: never (the portable code runs).
#[cfg(not(target_arch = "x86_64"))]
pub(crate) fn exact_cells(_: &CellLattice<'_>, _: &mut [[f32; 21]; 21]) -> bool {
    false
}

/// `descriptor::corner_at` on the eight table indices of `k`: `(T[k], the bilinear
/// increment)` per lane, with fractions `fu`, `fv`. The table pairs `[k, k + 1]` are read by
/// scalar 8-byte loads from `top` (the table) and `bottom` (the table from entry `stride`):
/// on this Zen 4 they beat `vpgatherdq` (describe 4.34 -> 3.88 ms per frame of 1000 points;
/// AVX-512's eight-element gathers were slower still). Shared by the descriptor cells and
/// the orientation's gradient sum.
///
/// # Safety
/// AVX2 must be available, and for every lane `k + stride + 1` must be an entry of the table
/// behind `top` (so both 8-byte reads, at `top + 4 k` and `bottom + 4 k`, are inside it).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn corners8(
    top: *const i64,
    bottom: *const i64,
    k: std::arch::x86_64::__m256i,
    fu: std::arch::x86_64::__m256,
    fv: std::arch::x86_64::__m256,
) -> (std::arch::x86_64::__m256i, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    // Lanes 0, 1, 4, 5 load into `t0` / `b0`, 2, 3, 6, 7 into `t1` / `b1` (pairs [entry k,
    // k + 1]), so the even and odd entries of (t0, t1) per 128-bit half are lanes 0..8 in
    // order.
    let mut idx = [0i32; 8];
    // SAFETY: `idx` holds eight i32 (unaligned store).
    unsafe { _mm256_storeu_si256(idx.as_mut_ptr().cast(), k) };
    // SAFETY: inside the table, by the caller's guarantee.
    let pair = |base: *const i64, k: i32| unsafe { base.byte_add(4 * k as usize).read_unaligned() };
    let four = |base: *const i64, [p, q, r, s]: [usize; 4]| {
        _mm256_set_epi64x(
            pair(base, idx[s]),
            pair(base, idx[r]),
            pair(base, idx[q]),
            pair(base, idx[p]),
        )
    };
    let (t0, t1) = (four(top, [0, 1, 4, 5]), four(top, [2, 3, 6, 7]));
    let (b0, b1) = (four(bottom, [0, 1, 4, 5]), four(bottom, [2, 3, 6, 7]));
    let even = |x: __m256i, y: __m256i| {
        _mm256_castps_si256(_mm256_shuffle_ps::<0b10_00_10_00>(
            _mm256_castsi256_ps(x),
            _mm256_castsi256_ps(y),
        ))
    };
    let odd = |x: __m256i, y: __m256i| {
        _mm256_castps_si256(_mm256_shuffle_ps::<0b11_01_11_01>(
            _mm256_castsi256_ps(x),
            _mm256_castsi256_ps(y),
        ))
    };
    let (a, b, c, e) = (even(t0, t1), odd(t0, t1), even(b0, b1), odd(b0, b1));
    let ba = _mm256_sub_epi32(b, a);
    let db = _mm256_cvtepi32_ps(ba);
    let dc = _mm256_cvtepi32_ps(_mm256_sub_epi32(c, a));
    let de = _mm256_cvtepi32_ps(_mm256_sub_epi32(_mm256_sub_epi32(e, c), ba));
    let f = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(fu, db), _mm256_mul_ps(fv, dc)),
        _mm256_mul_ps(_mm256_mul_ps(fu, fv), de),
    );
    (a, f)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn exact_cells_avx2(lat: &CellLattice<'_>, cell: &mut [[f32; 21]; 21]) {
    use std::arch::x86_64::*;
    let stride = lat.width + 1;
    let d = lat.data;
    // Base pointers of the top and bottom pairs of a table cell (safe slicing:
    // `stride + 1 < len`); each pair is read as one 8-byte load.
    let top = d.as_ptr().cast::<i64>();
    let bottom = d[stride..].as_ptr().cast::<i64>();
    let zero = _mm256_setzero_ps();
    let magic = _mm256_set1_ps(8_388_608.0);
    let magic_bits = _mm256_set1_epi32(0x4B00_0000);
    let half_px = _mm256_set1_ps(0.5);
    let half = _mm256_set1_ps(lat.half);
    let nfx = _mm256_set1_ps(lat.width as f32);
    let nfy = _mm256_set1_ps(lat.height as f32);
    let lastx = _mm256_set1_epi32((lat.width - 1) as i32);
    let lasty = _mm256_set1_epi32((lat.height - 1) as i32);
    let stride_v = _mm256_set1_epi32(stride as i32);
    // `descriptor::axis_batch` lane by lane: (index k, fraction u - k).
    let axis = |e: __m256, nf: __m256, last: __m256i| -> (__m256i, __m256) {
        let u = _mm256_add_ps(e, half_px);
        let u = _mm256_blendv_ps(zero, u, _mm256_cmp_ps::<_CMP_GT_OQ>(u, zero));
        let u = _mm256_blendv_ps(nf, u, _mm256_cmp_ps::<_CMP_LT_OQ>(u, nf));
        let t = _mm256_add_ps(u, magic);
        let k = _mm256_sub_epi32(_mm256_castps_si256(t), magic_bits);
        // The comparison mask is -1 where the rounding went up: one less there.
        let up = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GT_OQ>(_mm256_sub_ps(t, magic), u));
        let k = _mm256_min_epi32(_mm256_add_epi32(k, up), last);
        (k, _mm256_sub_ps(u, _mm256_cvtepi32_ps(k)))
    };
    // `descriptor::corner_at` on eight table indices.
    let corner = |k: __m256i, fu: __m256, fv: __m256| {
        // SAFETY: every index is `ky * stride + kx` with `0 <= kx <= width - 1` and
        // `0 <= ky <= height - 1` (clamped by `axis`), so `k + stride + 1 <= (height + 1) *
        // stride - 1 < data.len()`; `top` and `bottom` are the table at entries 0 and
        // `stride`; AVX2 is enabled in this function.
        unsafe { corners8(top, bottom, k, fu, fv) }
    };
    let (sin, cos) = (_mm256_set1_ps(lat.sin), _mm256_set1_ps(lat.cos));
    let (kx, ky, side) = (_mm256_set1_ps(lat.x), _mm256_set1_ps(lat.y), _mm256_set1_ps(lat.s));
    // The 441 cells as one run of 56 vectors of eight (cell n = row n / 21, column n % 21; the
    // last seven lanes repeat cell 440): every lane computes `descriptor::exact_cells`'s
    // expressions for its cell.
    let mut out = [0.0f32; FLAT_CELLS];
    let (cols, rows) = &*CELL_OFFSETS;
    for ((dst, ca), cb) in
        out.chunks_exact_mut(8).zip(cols.chunks_exact(8)).zip(rows.chunks_exact(8))
    {
        // SAFETY: each chunk holds eight f32 (unaligned loads).
        let (ca, cb) = unsafe { (_mm256_loadu_ps(ca.as_ptr()), _mm256_loadu_ps(cb.as_ptr())) };
        // off[a], off[b] = (index - 10) s; px = x + cos off[a], py = y + sin off[a].
        let (oa, ob) = (_mm256_mul_ps(ca, side), _mm256_mul_ps(cb, side));
        let px = _mm256_add_ps(kx, _mm256_mul_ps(cos, oa));
        let py = _mm256_add_ps(ky, _mm256_mul_ps(sin, oa));
        let (sv, cv) = (_mm256_mul_ps(sin, ob), _mm256_mul_ps(cos, ob));
        let cx = _mm256_sub_ps(px, sv);
        let cy = _mm256_add_ps(py, cv);
        let (x0, u0) = axis(_mm256_sub_ps(cx, half), nfx, lastx);
        let (x1, u1) = axis(_mm256_add_ps(cx, half), nfx, lastx);
        let (y0, v0) = axis(_mm256_sub_ps(cy, half), nfy, lasty);
        let (y1, v1) = axis(_mm256_add_ps(cy, half), nfy, lasty);
        let (y0, y1) = (_mm256_mullo_epi32(y0, stride_v), _mm256_mullo_epi32(y1, stride_v));
        let (b11, f11) = corner(_mm256_add_epi32(y1, x1), u1, v1);
        let (b01, f01) = corner(_mm256_add_epi32(y1, x0), u0, v1);
        let (b10, f10) = corner(_mm256_add_epi32(y0, x1), u1, v0);
        let (b00, f00) = corner(_mm256_add_epi32(y0, x0), u0, v0);
        let base = _mm256_add_epi32(_mm256_sub_epi32(_mm256_sub_epi32(b11, b01), b10), b00);
        let frac =
            _mm256_add_ps(_mm256_sub_ps(_mm256_sub_ps(_mm256_add_ps(zero, f11), f01), f10), f00);
        let value = _mm256_add_ps(_mm256_cvtepi32_ps(base), frac);
        // SAFETY: `dst` holds eight f32 (unaligned store).
        unsafe { _mm256_storeu_ps(dst.as_mut_ptr(), value) };
    }
    cell.as_flattened_mut().copy_from_slice(&out[..21 * 21]);
}

/// `hessian::det_at` (the real-valued box-filter determinant) at four points with AVX2:
/// lane `k` is `(x[k], y[k], side[k])`. `None` when AVX2 is unavailable or the table is too
/// large for 32-bit gather indices (the portable code then runs).
#[cfg(target_arch = "x86_64")]
pub(crate) fn det_lanes(
    data: &[u32],
    width: usize,
    height: usize,
    x: [f64; 4],
    y: [f64; 4],
    side: [f64; 4],
) -> Option<[f64; 4]> {
    let fits = data.len() < i32::MAX as usize
        && width >= 1
        && height >= 1
        && data.len() == (width + 1) * (height + 1);
    if !(fits && avx2()) {
        return None;
    }
    // SAFETY: AVX2 was detected at run time (`avx2()`).
    Some(unsafe { det_lanes_avx2(data, width, height, x, y, side) })
}

/// Off x86-64: never.
#[cfg(not(target_arch = "x86_64"))]
pub(crate) fn det_lanes(
    _: &[u32],
    _: usize,
    _: usize,
    _: [f64; 4],
    _: [f64; 4],
    _: [f64; 4],
) -> Option<[f64; 4]> {
    None
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn det_lanes_avx2(
    data: &[u32],
    width: usize,
    height: usize,
    x: [f64; 4],
    y: [f64; 4],
    side: [f64; 4],
) -> [f64; 4] {
    use std::arch::x86_64::*;
    let stride = width + 1;
    let top = data.as_ptr().cast::<i64>();
    let bottom = data[stride..].as_ptr().cast::<i64>();
    let set = _mm256_set1_pd;
    let one = set(1.0);
    let loadu = |v: &[f64; 4]| {
        // SAFETY: `v` holds four f64 (unaligned load).
        unsafe { _mm256_loadu_pd(v.as_ptr()) }
    };
    let (x, y, side) = (loadu(&x), loadu(&y), loadu(&side));
    // `hessian::filter_offsets`.
    let l = _mm256_div_pd(side, set(3.0));
    let (half, mid, long) =
        (_mm256_div_pd(side, set(2.0)), _mm256_div_pd(l, set(2.0)), _mm256_sub_pd(l, set(0.5)));
    let neg = |v: __m256d| _mm256_xor_pd(v, set(-0.0));
    let offsets = [
        neg(half),
        neg(mid),
        neg(long),
        _mm256_sub_pd(set(-0.5), l),
        set(-0.5),
        set(0.5),
        _mm256_add_pd(set(0.5), l),
        long,
        mid,
        half,
    ];
    let stride_v = _mm256_set1_epi64x(stride as i64);
    // Built in place, as in `det_lanes8_avx512`.
    let xs: [_; 10] = std::array::from_fn(|k| axis_pd(_mm256_add_pd(x, offsets[k]), width));
    let ys: [_; 10] = std::array::from_fn(|k| {
        let (j, f) = axis_pd(_mm256_add_pd(y, offsets[k]), height);
        // Row nodes as table offsets (index * stride, exact in 64 bits).
        (_mm256_mul_epu32(j, stride_v), f)
    });
    let ptrs = [top, bottom];
    let at = |x: (__m256i, __m256d), y: (__m256i, __m256d)| at_node_pd(ptrs, x, y);
    // `IntegralImage::box_at_nodes` between nodes (x0, y0) and (x1, y1).
    let b = |x0: usize, y0: usize, x1: usize, y1: usize| -> __m256d {
        let (a, bb, c, d) =
            (at(xs[x1], ys[y1]), at(xs[x0], ys[y1]), at(xs[x1], ys[y0]), at(xs[x0], ys[y0]));
        let base = _mm_add_epi32(_mm_sub_epi32(_mm_sub_epi32(a.0, bb.0), c.0), d.0);
        _mm256_add_pd(
            from_u32_pd(base),
            _mm256_sub_pd(_mm256_sub_pd(a.1, bb.1), _mm256_sub_pd(c.1, d.1)),
        )
    };
    // `hessian::det_from_nodes`.
    let three = set(3.0);
    let dxx = _mm256_sub_pd(b(0, 2, 9, 7), _mm256_mul_pd(three, b(1, 2, 8, 7)));
    let dyy = _mm256_sub_pd(b(2, 0, 7, 9), _mm256_mul_pd(three, b(2, 1, 7, 8)));
    let dxy = _mm256_add_pd(
        _mm256_sub_pd(_mm256_sub_pd(b(3, 3, 4, 4), b(5, 3, 6, 4)), b(3, 5, 4, 6)),
        b(5, 5, 6, 6),
    );
    let norm = _mm256_div_pd(one, _mm256_mul_pd(_mm256_mul_pd(set(255.0), side), side));
    let w = set(f64::from(super::HESSIAN_DXY_WEIGHT));
    let wxy = _mm256_mul_pd(_mm256_mul_pd(w, dxy), norm);
    let det = _mm256_sub_pd(
        _mm256_mul_pd(_mm256_mul_pd(dxx, norm), _mm256_mul_pd(dyy, norm)),
        _mm256_mul_pd(wxy, wxy),
    );
    let mut out = [0.0f64; 4];
    // SAFETY: `out` holds four f64 (unaligned store).
    unsafe { _mm256_storeu_pd(out.as_mut_ptr(), det) };
    out
}

/// `IntegralImage::axis_batch` lane by lane: (node index as i64, fraction).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn axis_pd(
    e: std::arch::x86_64::__m256d,
    n: usize,
) -> (std::arch::x86_64::__m256i, std::arch::x86_64::__m256d) {
    use std::arch::x86_64::*;
    const MAGIC: f64 = 4_503_599_627_370_496.0;
    let set = _mm256_set1_pd;
    let (zero, magic) = (_mm256_setzero_pd(), set(MAGIC));
    let (nf, last) = (set(n as f64), set(n.saturating_sub(1) as f64));
    let u = _mm256_add_pd(e, set(0.5));
    let u = _mm256_blendv_pd(zero, u, _mm256_cmp_pd::<_CMP_GT_OQ>(u, zero));
    let u = _mm256_blendv_pd(nf, u, _mm256_cmp_pd::<_CMP_LT_OQ>(u, nf));
    let r = _mm256_sub_pd(_mm256_add_pd(u, magic), magic);
    // One less where that rounded up.
    let r = _mm256_sub_pd(r, _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(r, u), set(1.0)));
    let fl = _mm256_blendv_pd(last, r, _mm256_cmp_pd::<_CMP_LT_OQ>(r, last));
    let bits = _mm256_castpd_si256(_mm256_add_pd(fl, magic));
    let i = _mm256_sub_epi64(bits, _mm256_set1_epi64x(0x4330_0000_0000_0000));
    (i, _mm256_sub_pd(u, fl))
}

/// u32 -> f64 lane by lane, exactly (`f64::from(u32)`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn from_u32_pd(v: std::arch::x86_64::__m128i) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    let biased = _mm256_cvtepi32_pd(_mm_xor_si128(v, _mm_set1_epi32(i32::MIN)));
    _mm256_add_pd(biased, _mm256_set1_pd(2_147_483_648.0))
}

/// `IntegralImage::at_node` on four lanes: `ptrs` are the table from its entries 0 and
/// stride (read in pairs of entries); `x` = (column node, fraction), `y` = (row node * stride, fraction),
/// both from [`axis_pd`] (clamped to the image).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn at_node_pd(
    ptrs: [*const i64; 2],
    (i, fu): (std::arch::x86_64::__m256i, std::arch::x86_64::__m256d),
    (j, fv): (std::arch::x86_64::__m256i, std::arch::x86_64::__m256d),
) -> (std::arch::x86_64::__m128i, std::arch::x86_64::__m256d) {
    use std::arch::x86_64::*;
    let k = _mm256_add_epi64(j, i);
    // SAFETY: the only caller (`det_lanes_avx2`) passes `ptrs` = the table and the table
    // from entry `stride` on, and node indices clamped to `0..=width - 1` and
    // `0..=height - 1` (`axis_pd`), so `k + stride + 1 <= (height + 1) * stride - 1 <
    // data.len()`: every 8-byte element (entries k, k + 1 of either) lies inside the table.
    // Gathers here, not the scalar loads of `at_node_pd8`: with four lanes the scalar loads
    // and their inserts were slower on Zen 4 (`PMSLAM_SURF_NO_AVX512=1`, one thread: 8.8-9.0
    // against 9.2-9.6 ms a frame).
    let (top, bottom) = unsafe {
        (_mm256_i64gather_epi64::<4>(ptrs[0], k), _mm256_i64gather_epi64::<4>(ptrs[1], k))
    };
    // [k, k + 1] pairs -> the four k entries, then the four k + 1 entries.
    let split = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
    let (top, bottom) =
        (_mm256_permutevar8x32_epi32(top, split), _mm256_permutevar8x32_epi32(bottom, split));
    let (a, b) = (_mm256_castsi256_si128(top), _mm256_extracti128_si256::<1>(top));
    let (c, e) = (_mm256_castsi256_si128(bottom), _mm256_extracti128_si256::<1>(bottom));
    let ba = _mm_sub_epi32(b, a);
    let db = from_u32_pd(ba);
    let dc = from_u32_pd(_mm_sub_epi32(c, a));
    let de = _mm256_cvtepi32_pd(_mm_sub_epi32(_mm_sub_epi32(e, c), ba));
    let f = _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(fu, db), _mm256_mul_pd(fv, dc)),
        _mm256_mul_pd(_mm256_mul_pd(fu, fv), de),
    );
    (a, f)
}

/// `descriptor::descriptor_sums_body` (the soft-binned descriptor sums) with AVX2: per row
/// of samples the wavelet responses of eight samples at a time, interleaved into
/// `(dx, |dx|, dy, |dy|)` per sample by shuffles, each sample's four broadcast against its
/// dense weights; the same products and sums in the same order. `false` without AVX2.
pub(crate) fn descriptor_sums(
    cell: &[[f32; 21]; 21],
    dense: &[[f32; 16]; 20],
    bins: &[[(usize, f32); 2]; 20],
    sums: &mut [[f32; 4]; 16],
) -> bool {
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        // SAFETY: AVX2 was detected at run time (`avx2()`).
        unsafe { descriptor_sums_avx2(cell, dense, bins, sums) };
        return true;
    }
    let _ = (cell, dense, bins, sums);
    false
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn descriptor_sums_avx2(
    cell: &[[f32; 21]; 21],
    dense: &[[f32; 16]; 20],
    bins: &[[(usize, f32); 2]; 20],
    sums: &mut [[f32; 4]; 16],
) {
    use std::arch::x86_64::*;
    let load = |s: &[f32]| {
        let s = &s[..8];
        // SAFETY: `s` holds eight f32 (unaligned load).
        unsafe { _mm256_loadu_ps(s.as_ptr()) }
    };
    let sign = _mm256_set1_ps(-0.0);
    for v in 0..20 {
        let (top, bottom) = (&cell[v], &cell[v + 1]);
        let (mut acc0, mut acc1) = (_mm256_setzero_ps(), _mm256_setzero_ps());
        // Samples 0..8, 8..16 and 12..20 (of the last, 16..20 are used).
        for (g, first) in [(0, 0), (8, 0), (12, 4)] {
            let (c00, c01, c10, c11) =
                (load(&top[g..]), load(&top[g + 1..]), load(&bottom[g..]), load(&bottom[g + 1..]));
            let rx = _mm256_sub_ps(_mm256_sub_ps(_mm256_add_ps(c01, c11), c00), c10);
            let ry = _mm256_sub_ps(_mm256_sub_ps(_mm256_add_ps(c10, c11), c00), c01);
            let (ax, ay) = (_mm256_andnot_ps(sign, rx), _mm256_andnot_ps(sign, ry));
            let (t0, t1) = (_mm256_unpacklo_ps(rx, ax), _mm256_unpackhi_ps(rx, ax));
            let (t2, t3) = (_mm256_unpacklo_ps(ry, ay), _mm256_unpackhi_ps(ry, ay));
            // Sample k's (dx, |dx|, dy, |dy|) in the low (k < 4) or high half of q[k % 4].
            let q = [
                _mm256_shuffle_ps::<0b01_00_01_00>(t0, t2),
                _mm256_shuffle_ps::<0b11_10_11_10>(t0, t2),
                _mm256_shuffle_ps::<0b01_00_01_00>(t1, t3),
                _mm256_shuffle_ps::<0b11_10_11_10>(t1, t3),
            ];
            for k in first..8 {
                let r = if k < 4 {
                    _mm256_permute2f128_ps::<0x00>(q[k], q[k])
                } else {
                    _mm256_permute2f128_ps::<0x11>(q[k - 4], q[k - 4])
                };
                let w = &dense[g + k];
                acc0 = _mm256_add_ps(acc0, _mm256_mul_ps(load(&w[..8]), r));
                acc1 = _mm256_add_ps(acc1, _mm256_mul_ps(load(&w[8..]), r));
            }
        }
        for &(bv, wv) in &bins[v] {
            let k = (bv & 3) * 4;
            let dst = sums[k..k + 4].as_flattened_mut();
            let wv = _mm256_set1_ps(wv);
            let (s0, s1) = (load(&dst[..8]), load(&dst[8..]));
            let (s0, s1) = (
                _mm256_add_ps(s0, _mm256_mul_ps(wv, acc0)),
                _mm256_add_ps(s1, _mm256_mul_ps(wv, acc1)),
            );
            // SAFETY: `dst` holds sixteen f32 (two unaligned stores of eight).
            unsafe {
                _mm256_storeu_ps(dst.as_mut_ptr(), s0);
                _mm256_storeu_ps(dst[8..].as_mut_ptr(), s1);
            }
        }
    }
}

/// Eight entries `(at + k) q`, k = 0..8, of `r` (q = 1 or 2) as one vector.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn load_q(r: &[f32], at: usize, q: usize) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    if q == 1 {
        let s = &r[at..at + 8];
        // SAFETY: `s` holds eight f32 (unaligned load).
        unsafe { _mm256_loadu_ps(s.as_ptr()) }
    } else {
        let s = &r[2 * at..2 * at + 16];
        // SAFETY: `s` holds sixteen f32 (two unaligned loads).
        let (a, b) = unsafe { (_mm256_loadu_ps(s.as_ptr()), _mm256_loadu_ps(s[8..].as_ptr())) };
        deinterleave(a, b).0
    }
}

/// The even and the odd entries of the sixteen in `a` then `b`, each eight in order: per
/// 128-bit half by one shuffle, then the halves put in order.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn deinterleave(
    a: std::arch::x86_64::__m256,
    b: std::arch::x86_64::__m256,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let order =
        |v: __m256| _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(v)));
    (
        order(_mm256_shuffle_ps::<0b10_00_10_00>(a, b)),
        order(_mm256_shuffle_ps::<0b11_01_11_01>(a, b)),
    )
}

/// One row of horizontal 3-maxima of a layer seen on its octave's grid: `out[i] =
/// max(row[(i - 1) q], row[i q], row[(i + 1) q])` for `i` in `lo..=hi` (`lo >= 1`, `hi <
/// out.len()`; other entries untouched), with AVX2 for `q` = 1 or 2.
///
/// For finite values only (the maximum then decides "greater than every neighbour" as the
/// 26 comparisons do; the vector and `f32::max` may differ in the sign of a zero maximum,
/// which no comparison sees). The layers are finite: each box response is an `i32` times
/// `1 / (255 L^2)`, at most 2^31 / (255 * 81) ≈ 1.04e5 in magnitude, so a determinant stays
/// below 2.2e10, and the border is 0.
pub(crate) fn hmax_row(row: &[f32], q: usize, lo: usize, hi: usize, out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if avx2() && (q == 1 || q == 2) && lo >= 1 && hi < out.len() {
        // SAFETY: AVX2 was detected at run time (`avx2()`).
        unsafe { hmax_row_avx2(row, q, lo, hi, out) };
        return;
    }
    hmax_tail(row, q, lo..=hi, out);
}

/// [`hmax_row`] one entry at a time over `range`.
fn hmax_tail(row: &[f32], q: usize, range: std::ops::RangeInclusive<usize>, out: &mut [f32]) {
    for i in range {
        out[i] = row[(i - 1) * q].max(row[i * q]).max(row[(i + 1) * q]);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn hmax_row_avx2(row: &[f32], q: usize, lo: usize, hi: usize, out: &mut [f32]) {
    use std::arch::x86_64::*;
    // Vectors of eight while entry (i + 8) q (the last of the `i + 1` load) is in the row.
    let mut i = lo;
    while i + 7 <= hi && (i + 9) * q <= row.len() {
        let m = _mm256_max_ps(
            _mm256_max_ps(load_q(row, i - 1, q), load_q(row, i, q)),
            load_q(row, i + 1, q),
        );
        // SAFETY: `i + 7 <= hi < out.len()` (unaligned store of eight).
        unsafe { _mm256_storeu_ps(out[i..i + 8].as_mut_ptr(), m) };
        i += 8;
    }
    hmax_tail(row, q, i..=hi, out);
}

/// The suppression scan of one row from horizontal 3-maxima ([`hmax_row`]): appends to
/// `out`, in increasing order, every `i` in `lo..=hi` (`lo >= 1`) whose centre `v = own[i q]`
/// exceeds `threshold`, its row neighbours `own[(i - 1) q]`, `own[(i + 1) q]` and `hmax[k][i]`
/// for every `k` (the other eight rows of the 3x3x3 neighbourhood). The same maxima as the
/// 26-neighbour test (`hessian::Neighbourhood::is_maximum`) for finite values (the layers
/// are; see [`hmax_row`]). With AVX2 for `q` = 1 or 2.
pub(crate) fn row_maxima_hmax(
    own: &[f32],
    q: usize,
    hmax: &[&[f32]; 8],
    (lo, hi): (usize, usize),
    threshold: f32,
    out: &mut Vec<usize>,
) {
    #[cfg(target_arch = "x86_64")]
    if avx2() && (q == 1 || q == 2) && lo >= 1 && hmax.iter().all(|h| hi < h.len()) {
        // SAFETY: AVX2 was detected at run time (`avx2()`).
        unsafe { row_maxima_hmax_avx2(own, q, hmax, lo, hi, threshold, out) };
        return;
    }
    maxima_tail(own, q, hmax, lo..=hi, threshold, out);
}

/// [`row_maxima_hmax`] one centre at a time over `range`.
fn maxima_tail(
    own: &[f32],
    q: usize,
    hmax: &[&[f32]; 8],
    range: std::ops::RangeInclusive<usize>,
    threshold: f32,
    out: &mut Vec<usize>,
) {
    for i in range {
        let v = own[i * q];
        if v > threshold
            && v > own[(i - 1) * q]
            && v > own[(i + 1) * q]
            && hmax.iter().all(|h| v > h[i])
        {
            out.push(i);
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn row_maxima_hmax_avx2(
    own: &[f32],
    q: usize,
    hmax: &[&[f32]; 8],
    lo: usize,
    hi: usize,
    threshold: f32,
    out: &mut Vec<usize>,
) {
    use std::arch::x86_64::*;
    let thr = _mm256_set1_ps(threshold);
    let mut i = lo;
    while i + 7 <= hi && (i + 9) * q <= own.len() {
        let v = load_q(own, i, q);
        // SAFETY: `i + 7 <= hi < h.len()` for every row (checked by `row_maxima_hmax`).
        let h = |k: usize| unsafe { _mm256_loadu_ps(hmax[k][i..i + 8].as_ptr()) };
        let m = _mm256_max_ps(
            _mm256_max_ps(_mm256_max_ps(h(0), h(1)), _mm256_max_ps(h(2), h(3))),
            _mm256_max_ps(_mm256_max_ps(h(4), h(5)), _mm256_max_ps(h(6), h(7))),
        );
        let m = _mm256_max_ps(m, _mm256_max_ps(load_q(own, i - 1, q), load_q(own, i + 1, q)));
        let keep =
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(v, thr), _mm256_cmp_ps::<_CMP_GT_OQ>(v, m));
        let mut bits = _mm256_movemask_ps(keep) as u32;
        while bits != 0 {
            out.push(i + bits.trailing_zeros() as usize);
            bits &= bits - 1;
        }
        i += 8;
    }
    maxima_tail(own, q, hmax, i..=hi, threshold, out);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maxima_from_horizontal_maxima_equal_the_scalar_scan() {
        // Finite coarse values (many ties), every ratio of the own layer and of the others.
        let mut next = crate::surf::xorshift(0x2545_f491_4f6c_dd1du64);
        for ratio in [[1, 1, 1], [2, 2, 1], [2, 1, 1], [1, 2, 2], [2, 2, 2]] {
            for _ in 0..50 {
                let len = 200;
                // Both zeros among the values (layers hold -0.0 from 0 times a negative).
                let data: Vec<Vec<f32>> = (0..9)
                    .map(|_| {
                        (0..len)
                            .map(|_| match next() % 8 {
                                6 => -0.0,
                                k => k as f32 * 0.1,
                            })
                            .collect()
                    })
                    .collect();
                let rows: [[&[f32]; 3]; 3] =
                    std::array::from_fn(|l| std::array::from_fn(|r| &data[3 * l + r][..]));
                let (lo, hi, thr) = (1, 60 + (next() % 30) as usize, 0.05);
                let want: Vec<usize> = (lo..=hi)
                    .filter(|&i| {
                        let v = rows[1][1][i * ratio[1]];
                        v > thr
                            && (0..27).all(|k| {
                                let (l, r, d) = (k / 9, k / 3 % 3, k % 3);
                                (l, r, d) == (1, 1, 1) || rows[l][r][(i + d - 1) * ratio[l]] < v
                            })
                    })
                    .collect();
                let mut hmax = vec![vec![f32::NAN; hi + 1]; 9];
                for (k, h) in hmax.iter_mut().enumerate() {
                    hmax_row(rows[k / 3][k % 3], ratio[k / 3], lo, hi, h);
                }
                for (k, h) in hmax.iter().enumerate() {
                    let (l, r) = (k / 3, k % 3);
                    for i in lo..=hi {
                        let q = ratio[l];
                        let m = rows[l][r][(i - 1) * q]
                            .max(rows[l][r][i * q])
                            .max(rows[l][r][(i + 1) * q]);
                        // Equal values (a zero maximum's sign may differ; no test sees it).
                        assert!(h[i] == m, "{} vs {m}", h[i]);
                    }
                }
                let around: [&[f32]; 8] =
                    std::array::from_fn(|k| &hmax[if k < 4 { k } else { k + 1 }][..]);
                let mut got = Vec::new();
                row_maxima_hmax(rows[1][1], ratio[1], &around, (lo, hi), thr, &mut got);
                assert_eq!(got, want, "{ratio:?}");
            }
        }
    }
}

/// The orientation's gradient sum (`descriptor::SurfDescriptor::orientation_with`,
/// `GradientSum`) with AVX2, the nodes' table pairs read by scalar 8-byte loads: 17 x 17
/// nodes at columns `cols` and rows `rows` (`(index, fraction)`, clamped to the image), each row's nodes less
/// its first one, weighted by `mask[row][col]` and summed in lattice order into `(sx, sy)`.
/// `None` without AVX2 or for a table too large for 32-bit indices.
#[cfg(target_arch = "x86_64")]
pub(crate) fn gradient_sum(
    data: &[u32],
    width: usize,
    height: usize,
    cols: &[(usize, f32); 17],
    rows: &[(usize, f32); 17],
    mask: &[[[f64; 2]; 17]; 17],
) -> Option<(f64, f64)> {
    let fits = data.len() < i32::MAX as usize
        && width >= 1
        && height >= 1
        && data.len() == (width + 1) * (height + 1)
        && cols.iter().all(|&(i, _)| i < width)
        && rows.iter().all(|&(j, _)| j < height);
    if !(fits && avx2()) {
        return None;
    }
    // SAFETY: AVX2 was detected at run time (`avx2()`).
    Some(unsafe { gradient_sum_avx2(data, width, cols, rows, mask) })
}

/// Off x86-64: never.
#[cfg(not(target_arch = "x86_64"))]
pub(crate) fn gradient_sum(
    _: &[u32],
    _: usize,
    _: usize,
    _: &[(usize, f32); 17],
    _: &[(usize, f32); 17],
    _: &[[[f64; 2]; 17]; 17],
) -> Option<(f64, f64)> {
    None
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn gradient_sum_avx2(
    data: &[u32],
    width: usize,
    cols: &[(usize, f32); 17],
    rows: &[(usize, f32); 17],
    mask: &[[[f64; 2]; 17]; 17],
) -> (f64, f64) {
    use std::arch::x86_64::*;
    let stride = width + 1;
    let top = data.as_ptr().cast::<i64>();
    let bottom = data[stride..].as_ptr().cast::<i64>();
    // Nodes 0..16 in two vectors of eight; node 16 in scalar code (same expressions).
    let ci: [i32; 16] = std::array::from_fn(|k| cols[k].0 as i32);
    let cf: [f32; 16] = std::array::from_fn(|k| cols[k].1);
    let load_i = |k: usize| {
        // SAFETY: eight i32 (unaligned load).
        unsafe { _mm256_loadu_si256(ci[8 * k..8 * k + 8].as_ptr().cast()) }
    };
    let load_f = |k: usize| {
        // SAFETY: eight f32 (unaligned load).
        unsafe { _mm256_loadu_ps(cf[8 * k..8 * k + 8].as_ptr()) }
    };
    let (ci, cf) = ([load_i(0), load_i(1)], [load_f(0), load_f(1)]);
    let two31 = _mm256_set1_pd(2_147_483_648.0);
    let sign = _mm_set1_epi32(i32::MIN);
    let (mut sx, mut sy) = (0.0f64, 0.0f64);
    for (&(iv, fv), mask) in rows.iter().zip(mask) {
        let row = (iv * stride) as i32;
        let fv_v = _mm256_set1_ps(fv);
        let mut v = [0.0f64; 17];
        // The last node, as `Corner::from_cell`.
        let (iu, fu) = cols[16];
        let last = super::descriptor::corner_at(data, stride, iv * stride + iu, fu, fv);
        let mut base0 = 0u32;
        for h in 0..2 {
            let k = _mm256_add_epi32(ci[h], _mm256_set1_epi32(row));
            // SAFETY: `k = iv * stride + iu` with `iu < width`, `iv < height` (checked by
            // `gradient_sum`), so `k + stride + 1 < (height + 1) * stride = data.len()`; `top`
            // and `bottom` are the table at entries 0 and `stride`; AVX2 is enabled here.
            let (a, frac) = unsafe { corners8(top, bottom, k, cf[h], fv_v) };
            if h == 0 {
                base0 = _mm256_extract_epi32::<0>(a) as u32;
            }
            // f64::from(base - base0) + f64::from(frac), four lanes at a time.
            let d = _mm256_sub_epi32(a, _mm256_set1_epi32(base0 as i32));
            let from_u32 =
                |x: __m128i| _mm256_add_pd(_mm256_cvtepi32_pd(_mm_xor_si128(x, sign)), two31);
            let lo_v = _mm256_add_pd(
                from_u32(_mm256_castsi256_si128(d)),
                _mm256_cvtps_pd(_mm256_castps256_ps128(frac)),
            );
            let hi_v = _mm256_add_pd(
                from_u32(_mm256_extracti128_si256::<1>(d)),
                _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(frac)),
            );
            let dst = &mut v[8 * h..8 * h + 8];
            // SAFETY: `dst` holds eight f64 (two unaligned stores of four).
            unsafe {
                _mm256_storeu_pd(dst.as_mut_ptr(), lo_v);
                _mm256_storeu_pd(dst[4..].as_mut_ptr(), hi_v);
            }
        }
        v[16] = f64::from(last.0.wrapping_sub(base0)) + f64::from(last.1);
        for (m, &x) in mask.iter().zip(&v) {
            sx += m[0] * x;
            sy += m[1] * x;
        }
    }
    (sx, sy)
}

/// The phase split of one integral-table row (`hessian::split_row`) for `step` = 2, 4 or 8,
/// on whole blocks: phase `p`'s entries `q` (source entry `q step + p`) go to
/// `out[p * phase + q]` for `q` in blocks of eight while the source has them. Returns how many
/// `q` were done (0 without AVX2 or for another step); the caller does the rest.
#[cfg(target_arch = "x86_64")]
pub(crate) fn split_blocks(out: &mut [u32], src: &[u32], phase: usize, step: usize) -> usize {
    let blocks = (src.len() / step).min(phase) / 8;
    if !(avx2() && matches!(step, 2 | 4 | 8)) || out.len() < step * phase || blocks == 0 {
        return 0;
    }
    // SAFETY: AVX2 was detected at run time (`avx2()`).
    unsafe { split_blocks_avx2(out, src, phase, step, blocks) };
    8 * blocks
}

/// Off x86-64: never.
#[cfg(not(target_arch = "x86_64"))]
pub(crate) fn split_blocks(_: &mut [u32], _: &[u32], _: usize, _: usize) -> usize {
    0
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn split_blocks_avx2(out: &mut [u32], src: &[u32], phase: usize, step: usize, blocks: usize) {
    use std::arch::x86_64::*;
    // (even entries, odd entries) of the sixteen in `a`, `b`, each in order.
    let split = |a: __m256i, b: __m256i| -> (__m256i, __m256i) {
        let (e, o) = deinterleave(_mm256_castsi256_ps(a), _mm256_castsi256_ps(b));
        (_mm256_castps_si256(e), _mm256_castps_si256(o))
    };
    for b in 0..blocks {
        let block = &src[8 * step * b..8 * step * (b + 1)];
        // SAFETY: `block` holds 8 * step entries (unaligned loads of eight).
        let v = |k: usize| unsafe { _mm256_loadu_si256(block[8 * k..8 * k + 8].as_ptr().cast()) };
        let mut store = |p: usize, x: __m256i| {
            let dst = &mut out[p * phase + 8 * b..p * phase + 8 * b + 8];
            // SAFETY: `dst` holds eight entries (unaligned store).
            unsafe { _mm256_storeu_si256(dst.as_mut_ptr().cast(), x) };
        };
        match step {
            2 => {
                let (e, o) = split(v(0), v(1));
                store(0, e);
                store(1, o);
            }
            4 => {
                // Phases (0, 2) and (1, 3) interleaved, then each pair apart.
                let (e0, o0) = split(v(0), v(1));
                let (e1, o1) = split(v(2), v(3));
                let (p0, p2) = split(e0, e1);
                let (p1, p3) = split(o0, o1);
                for (p, x) in [(0, p0), (1, p1), (2, p2), (3, p3)] {
                    store(p, x);
                }
            }
            _ => {
                // Three halvings: by the phase's lowest bit, then the next two.
                let l1: [(__m256i, __m256i); 4] =
                    std::array::from_fn(|k| split(v(2 * k), v(2 * k + 1)));
                let (e, o) = (l1.map(|x| x.0), l1.map(|x| x.1));
                // Residues mod 4: 0 (from e, even), 2 (e, odd), 1 (o, even), 3 (o, odd).
                let (r0a, r2a) = split(e[0], e[1]);
                let (r0b, r2b) = split(e[2], e[3]);
                let (r1a, r3a) = split(o[0], o[1]);
                let (r1b, r3b) = split(o[2], o[3]);
                for (r, (x, y)) in
                    [(0, (r0a, r0b)), (2, (r2a, r2b)), (1, (r1a, r1b)), (3, (r3a, r3b))]
                {
                    let (lo, hi) = split(x, y);
                    store(r, lo);
                    store(r + 4, hi);
                }
            }
        }
    }
}

/// `true` when the AVX-512F kernels may run (detected once, as [`avx2`];
/// `PMSLAM_SURF_NO_AVX512` disables them).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn avx512() -> bool {
    use std::sync::OnceLock;
    static USE: OnceLock<bool> = OnceLock::new();
    *USE.get_or_init(|| {
        avx2()
            && std::env::var_os("PMSLAM_SURF_NO_AVX512").is_none()
            && is_x86_feature_detected!("avx512f")
    })
}

/// [`det_lanes`] on eight points with AVX-512F; `None` without it (or for a table too large
/// for its index arithmetic).
#[cfg(target_arch = "x86_64")]
pub(crate) fn det_lanes8(
    data: &[u32],
    width: usize,
    height: usize,
    x: [f64; 8],
    y: [f64; 8],
    side: [f64; 8],
) -> Option<[f64; 8]> {
    let fits = data.len() < i32::MAX as usize
        && width >= 1
        && height >= 1
        && data.len() == (width + 1) * (height + 1);
    if !(fits && avx512()) {
        return None;
    }
    // SAFETY: AVX-512F was detected at run time (`avx512()`).
    Some(unsafe { det_lanes8_avx512(data, width, height, x, y, side) })
}

/// Off x86-64: never.
#[cfg(not(target_arch = "x86_64"))]
pub(crate) fn det_lanes8(
    _: &[u32],
    _: usize,
    _: usize,
    _: [f64; 8],
    _: [f64; 8],
    _: [f64; 8],
) -> Option<[f64; 8]> {
    None
}

/// `IntegralImage::axis_batch` on eight lanes: (node index as i64, fraction).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
fn axis_pd8(
    e: std::arch::x86_64::__m512d,
    n: usize,
) -> (std::arch::x86_64::__m512i, std::arch::x86_64::__m512d) {
    use std::arch::x86_64::*;
    const MAGIC: f64 = 4_503_599_627_370_496.0;
    let set = _mm512_set1_pd;
    let (zero, magic) = (_mm512_setzero_pd(), set(MAGIC));
    let (nf, last) = (set(n as f64), set(n.saturating_sub(1) as f64));
    let u = _mm512_add_pd(e, set(0.5));
    let u = _mm512_mask_blend_pd(_mm512_cmp_pd_mask::<_CMP_GT_OQ>(u, zero), zero, u);
    let u = _mm512_mask_blend_pd(_mm512_cmp_pd_mask::<_CMP_LT_OQ>(u, nf), nf, u);
    let r = _mm512_sub_pd(_mm512_add_pd(u, magic), magic);
    // One less where that rounded up (r - 1 there, r - 0 = r elsewhere).
    let up = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(r, u);
    let r = _mm512_sub_pd(r, _mm512_mask_blend_pd(up, zero, set(1.0)));
    let fl = _mm512_mask_blend_pd(_mm512_cmp_pd_mask::<_CMP_LT_OQ>(r, last), last, r);
    let bits = _mm512_castpd_si512(_mm512_add_pd(fl, magic));
    let i = _mm512_sub_epi64(bits, _mm512_set1_epi64(0x4330_0000_0000_0000));
    (i, _mm512_sub_pd(u, fl))
}

/// `IntegralImage::at_node` on eight lanes (as [`at_node_pd`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
fn at_node_pd8(
    ptrs: [*const i64; 2],
    (i, fu): (std::arch::x86_64::__m512i, std::arch::x86_64::__m512d),
    (j, fv): (std::arch::x86_64::__m512i, std::arch::x86_64::__m512d),
) -> (std::arch::x86_64::__m256i, std::arch::x86_64::__m512d) {
    use std::arch::x86_64::*;
    let k = _mm512_add_epi64(j, i);
    // Scalar loads of the table pairs, as in `exact_cells_avx2` (faster than the gathers on
    // Zen 4).
    let mut idx = [0i64; 8];
    // SAFETY: `idx` holds eight i64 (unaligned store).
    unsafe { _mm512_storeu_si512(idx.as_mut_ptr().cast(), k) };
    // SAFETY: the only caller (`det_lanes8_avx512`) passes `ptrs` = the table and the table
    // from entry `stride` on, and node indices clamped to `0..=width - 1` and
    // `0..=height - 1` (`axis_pd8`), so `k + stride + 1 <= (height + 1) * stride - 1 <
    // data.len()`: every 8-byte read (entries k, k + 1 of either) lies inside the table.
    let pair = |base: *const i64, k: i64| unsafe { base.byte_add(4 * k as usize).read_unaligned() };
    let eight = |base: *const i64| {
        _mm512_set_epi64(
            pair(base, idx[7]),
            pair(base, idx[6]),
            pair(base, idx[5]),
            pair(base, idx[4]),
            pair(base, idx[3]),
            pair(base, idx[2]),
            pair(base, idx[1]),
            pair(base, idx[0]),
        )
    };
    let (top, bottom) = (eight(ptrs[0]), eight(ptrs[1]));
    // [k, k + 1] pairs: the low and high halves of each 64-bit lane.
    let (a, b) = (_mm512_cvtepi64_epi32(top), _mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(top)));
    let (c, e) =
        (_mm512_cvtepi64_epi32(bottom), _mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(bottom)));
    let ba = _mm256_sub_epi32(b, a);
    let db = _mm512_cvtepu32_pd(ba);
    let dc = _mm512_cvtepu32_pd(_mm256_sub_epi32(c, a));
    let de = _mm512_cvtepi32_pd(_mm256_sub_epi32(_mm256_sub_epi32(e, c), ba));
    let f = _mm512_add_pd(
        _mm512_add_pd(_mm512_mul_pd(fu, db), _mm512_mul_pd(fv, dc)),
        _mm512_mul_pd(_mm512_mul_pd(fu, fv), de),
    );
    (a, f)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn det_lanes8_avx512(
    data: &[u32],
    width: usize,
    height: usize,
    x: [f64; 8],
    y: [f64; 8],
    side: [f64; 8],
) -> [f64; 8] {
    use std::arch::x86_64::*;
    let stride = width + 1;
    let top = data.as_ptr().cast::<i64>();
    let bottom = data[stride..].as_ptr().cast::<i64>();
    let set = _mm512_set1_pd;
    let one = set(1.0);
    let loadu = |v: &[f64; 8]| {
        // SAFETY: `v` holds eight f64 (unaligned load).
        unsafe { _mm512_loadu_pd(v.as_ptr()) }
    };
    let (x, y, side) = (loadu(&x), loadu(&y), loadu(&side));
    // `hessian::filter_offsets`.
    let l = _mm512_div_pd(side, set(3.0));
    let (half, mid, long) =
        (_mm512_div_pd(side, set(2.0)), _mm512_div_pd(l, set(2.0)), _mm512_sub_pd(l, set(0.5)));
    let sign = _mm512_set1_epi64(i64::MIN);
    let neg = |v: __m512d| _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(v), sign));
    let offsets = [
        neg(half),
        neg(mid),
        neg(long),
        _mm512_sub_pd(set(-0.5), l),
        set(-0.5),
        set(0.5),
        _mm512_add_pd(set(0.5), l),
        long,
        mid,
        half,
    ];
    let stride_v = _mm512_set1_epi64(stride as i64);
    // Built in place (a zeroed array overwritten cost a 2.5 KB memset per call).
    let xs: [_; 10] = std::array::from_fn(|k| axis_pd8(_mm512_add_pd(x, offsets[k]), width));
    let ys: [_; 10] = std::array::from_fn(|k| {
        let (j, f) = axis_pd8(_mm512_add_pd(y, offsets[k]), height);
        // Row nodes as table offsets (index * stride, exact in 64 bits).
        (_mm512_mul_epu32(j, stride_v), f)
    });
    let ptrs = [top, bottom];
    let at = |x: (__m512i, __m512d), y: (__m512i, __m512d)| at_node_pd8(ptrs, x, y);
    // `IntegralImage::box_at_nodes` between nodes (x0, y0) and (x1, y1).
    let b = |x0: usize, y0: usize, x1: usize, y1: usize| -> __m512d {
        let (a, bb, c, d) =
            (at(xs[x1], ys[y1]), at(xs[x0], ys[y1]), at(xs[x1], ys[y0]), at(xs[x0], ys[y0]));
        let base = _mm256_add_epi32(_mm256_sub_epi32(_mm256_sub_epi32(a.0, bb.0), c.0), d.0);
        _mm512_add_pd(
            _mm512_cvtepu32_pd(base),
            _mm512_sub_pd(_mm512_sub_pd(a.1, bb.1), _mm512_sub_pd(c.1, d.1)),
        )
    };
    // `hessian::det_from_nodes`.
    let three = set(3.0);
    let dxx = _mm512_sub_pd(b(0, 2, 9, 7), _mm512_mul_pd(three, b(1, 2, 8, 7)));
    let dyy = _mm512_sub_pd(b(2, 0, 7, 9), _mm512_mul_pd(three, b(2, 1, 7, 8)));
    let dxy = _mm512_add_pd(
        _mm512_sub_pd(_mm512_sub_pd(b(3, 3, 4, 4), b(5, 3, 6, 4)), b(3, 5, 4, 6)),
        b(5, 5, 6, 6),
    );
    let norm = _mm512_div_pd(one, _mm512_mul_pd(_mm512_mul_pd(set(255.0), side), side));
    let w = set(f64::from(super::HESSIAN_DXY_WEIGHT));
    let wxy = _mm512_mul_pd(_mm512_mul_pd(w, dxy), norm);
    let det = _mm512_sub_pd(
        _mm512_mul_pd(_mm512_mul_pd(dxx, norm), _mm512_mul_pd(dyy, norm)),
        _mm512_mul_pd(wxy, wxy),
    );
    let mut out = [0.0f64; 8];
    // SAFETY: `out` holds eight f64 (unaligned store).
    unsafe { _mm512_storeu_pd(out.as_mut_ptr(), det) };
    out
}
