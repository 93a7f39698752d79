//! Wider-vector (AVX2) builds of the SURF hot loops, chosen at run time.
//!
//! Every kernel here performs the same IEEE operations, in the same order per value, as the
//! portable code it replaces (lanes only run independent values side by side; no fused
//! multiply-add, no reordered sums), so the results are bit-identical; the unit tests of
//! each caller compare the two paths. The portable code stays the default on CPUs without
//! AVX2 and when the environment variable `PMSLAM_SURF_PORTABLE` is set (to check the two
//! paths against each other, e.g. with the fingerprint test).
// The intrinsics need `unsafe` (target features, raw-pointer gathers); each use states why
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

/// Lanes of the descriptor's rows of cells: 21 cells padded to three vectors of 8.
pub(crate) const ROW_LANES: usize = 24;

/// Inputs of [`exact_cells`]: the integral table and the point's lattice.
#[derive(Debug)]
pub(crate) struct CellLattice<'a> {
    /// The table, row-major.
    pub data: &'a [u32],
    /// Image width and height (the table is one larger each way).
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// `kp.x + cos * off[a]` per column of cells (padded with copies of the last).
    pub px: &'a [f32; ROW_LANES],
    /// `kp.y + sin * off[a]` per column of cells (padded likewise).
    pub py: &'a [f32; ROW_LANES],
    /// Offsets of the rows of cells from the point.
    pub off: &'a [f32; 21],
    /// Sine and cosine of the orientation, half the cell side.
    pub sin: f32,
    /// Cosine of the orientation.
    pub cos: f32,
    /// Half the cell side.
    pub half: f32,
}

/// The descriptor's 21x21 exact cells (as `descriptor::exact_cells`) with AVX2 gathers;
/// `false` (and `cell` untouched) when AVX2 is unavailable or the table is too large for
/// 32-bit gather indices.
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

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn exact_cells_avx2(lat: &CellLattice<'_>, cell: &mut [[f32; 21]; 21]) {
    use std::arch::x86_64::*;
    let stride = lat.width + 1;
    let d = lat.data;
    // Base pointers of the four corners of a table cell (safe slicing: `stride + 1 < len`).
    let p00 = d.as_ptr().cast::<i32>();
    let p01 = d[1..].as_ptr().cast::<i32>();
    let p10 = d[stride..].as_ptr().cast::<i32>();
    let p11 = d[stride + 1..].as_ptr().cast::<i32>();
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
    let corner = |k: __m256i, fu: __m256, fv: __m256| -> (__m256i, __m256) {
        // SAFETY: every index is `ky * stride + kx` with `0 <= kx <= width - 1` and
        // `0 <= ky <= height - 1` (clamped by `axis`), so `k + stride + 1 <= (height + 1) *
        // stride - 1 < data.len()`: each gather (from `d`, `d + 1`, `d + stride`,
        // `d + stride + 1`) reads inside `d`; AVX2 is enabled in this function.
        let (a, b, c, e) = unsafe {
            (
                _mm256_i32gather_epi32::<4>(p00, k),
                _mm256_i32gather_epi32::<4>(p01, k),
                _mm256_i32gather_epi32::<4>(p10, k),
                _mm256_i32gather_epi32::<4>(p11, k),
            )
        };
        let ba = _mm256_sub_epi32(b, a);
        let db = _mm256_cvtepi32_ps(ba);
        let dc = _mm256_cvtepi32_ps(_mm256_sub_epi32(c, a));
        let de = _mm256_cvtepi32_ps(_mm256_sub_epi32(_mm256_sub_epi32(e, c), ba));
        let f = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(fu, db), _mm256_mul_ps(fv, dc)),
            _mm256_mul_ps(_mm256_mul_ps(fu, fv), de),
        );
        (a, f)
    };
    let load = |s: &[f32; ROW_LANES], v: usize| -> __m256 {
        let s = &s[8 * v..8 * v + 8];
        // SAFETY: `s` holds eight f32 (unaligned load).
        unsafe { _mm256_loadu_ps(s.as_ptr()) }
    };
    let px = [load(lat.px, 0), load(lat.px, 1), load(lat.px, 2)];
    let py = [load(lat.py, 0), load(lat.py, 1), load(lat.py, 2)];
    let (sin, cos) = (_mm256_set1_ps(lat.sin), _mm256_set1_ps(lat.cos));
    for (row, &ov) in cell.iter_mut().zip(lat.off) {
        let ov = _mm256_set1_ps(ov);
        let (sv, cv) = (_mm256_mul_ps(sin, ov), _mm256_mul_ps(cos, ov));
        let mut out = [0.0f32; ROW_LANES];
        for v in 0..3 {
            let cx = _mm256_sub_ps(px[v], sv);
            let cy = _mm256_add_ps(py[v], cv);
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
            let frac = _mm256_add_ps(
                _mm256_sub_ps(_mm256_sub_ps(_mm256_add_ps(zero, f11), f01), f10),
                f00,
            );
            let value = _mm256_add_ps(_mm256_cvtepi32_ps(base), frac);
            let dst = &mut out[8 * v..8 * v + 8];
            // SAFETY: `dst` holds eight f32 (unaligned store).
            unsafe { _mm256_storeu_ps(dst.as_mut_ptr(), value) };
        }
        row.copy_from_slice(&out[..21]);
    }
}
