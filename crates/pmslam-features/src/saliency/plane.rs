//! Single-channel `f32` planes and the three operations the saliency model is built from:
//! Burt-Adelson REDUCE (5-tap binomial blur + decimation), bilinear resampling between pyramid
//! levels, and a quadrature Gabor energy filter.
//!
//! Level convention: the pixel `i` of pyramid level `l` is centred on full-resolution pixel
//! `2^l i` (REDUCE samples the even positions of the blurred level below), so resampling
//! level `s` onto level `c < s` reads level `s` at `i / 2^(s - c)`.
//!
//! Every operation writes each output row from the input alone, so splitting rows between
//! threads cannot change a value: parallel and sequential runs are bit-identical.

use rayon::prelude::*;

/// Planes with fewer pixels than this are processed on the calling thread even when
/// parallelism is on (rayon's task overhead is larger than the work).
const PAR_MIN_PIXELS: usize = 128 * 128;

/// Burt-Adelson 5-tap generating kernel `[1, 4, 6, 4, 1] / 16` (a = 3/8).
const REDUCE_KERNEL: [f32; 5] = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];

/// A row-major single-channel image.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Plane {
    pub w: usize,
    pub h: usize,
    pub data: Vec<f32>,
}

impl Plane {
    /// A `w` × `h` plane with `f(x, y)` at each pixel (tests build inputs this way).
    #[cfg(test)]
    pub(crate) fn from_fn(w: usize, h: usize, f: impl Fn(usize, usize) -> f32) -> Plane {
        let mut p = Plane::default();
        p.reset(w, h);
        for y in 0..h {
            for x in 0..w {
                p.data[y * w + x] = f(x, y);
            }
        }
        p
    }

    /// Resizes to `w x h` and fills with zeros, keeping the allocation.
    pub fn reset(&mut self, w: usize, h: usize) {
        self.w = w;
        self.h = h;
        self.data.clear();
        self.data.resize(w * h, 0.0);
    }

    /// Resizes to `w x h` keeping the allocation and whatever values are there, for an
    /// operation that writes every pixel (no zero fill).
    pub fn resize(&mut self, w: usize, h: usize) {
        self.w = w;
        self.h = h;
        self.data.resize(w * h, 0.0);
    }

    pub fn max(&self) -> f32 {
        self.data.iter().copied().fold(0.0f32, f32::max)
    }
}

/// The largest value of `p` (0 for an empty or negative plane, as [`Plane::max`]), in
/// chunks on rayon's pool when `parallel` (a maximum does not depend on the order).
pub(crate) fn max(parallel: bool, p: &Plane) -> f32 {
    if parallel && p.data.len() >= PAR_MIN_PIXELS {
        p.data
            .par_chunks(p.data.len().div_ceil(4))
            .map(|c| c.iter().copied().fold(0.0f32, f32::max))
            .reduce(|| 0.0, f32::max)
    } else {
        p.max()
    }
}

/// Runs `f(y, row)` on every `w`-long row of `data`, on rayon's pool when `parallel`.
pub(crate) fn for_rows<F>(parallel: bool, data: &mut [f32], w: usize, f: F)
where
    F: Fn(usize, &mut [f32]) + Sync + Send,
{
    if w == 0 {
        return;
    }
    if parallel && data.len() >= PAR_MIN_PIXELS {
        data.par_chunks_mut(w).enumerate().for_each(|(y, row)| f(y, row));
    } else {
        data.chunks_mut(w).enumerate().for_each(|(y, row)| f(y, row));
    }
}

#[inline]
fn clamp_index(i: isize, n: usize) -> usize {
    i.clamp(0, n as isize - 1) as usize
}

/// One pyramid step: `dst = decimate(blur(src))`, `dst` of size `ceil(w/2) x ceil(h/2)`,
/// borders replicated. `tmp` is scratch (horizontal pass at the decimated columns).
pub(crate) fn reduce(parallel: bool, src: &Plane, dst: &mut Plane, tmp: &mut Plane) {
    let (w, h) = (src.w, src.h);
    let (dw, dh) = (w.div_ceil(2), h.div_ceil(2));
    dst.resize(dw, dh);
    if dw == 0 || dh == 0 {
        return;
    }
    tmp.resize(dw, h);
    for_rows(parallel, &mut tmp.data, dw, |y, out| {
        let row = &src.data[y * w..(y + 1) * w];
        for (i, o) in out.iter_mut().enumerate() {
            let c = 2 * i as isize;
            let mut acc = 0.0f32;
            for (t, k) in REDUCE_KERNEL.iter().enumerate() {
                acc += k * row[clamp_index(c + t as isize - 2, w)];
            }
            *o = acc;
        }
    });
    let tmp = &*tmp;
    for_rows(parallel, &mut dst.data, dw, |j, out| {
        let c = 2 * j as isize;
        // The first tap assigns (the sum 0 + k v is k v: the same values as accumulating
        // onto zeros, without zeroing the plane first).
        for (t, k) in REDUCE_KERNEL.iter().enumerate() {
            let y = clamp_index(c + t as isize - 2, h);
            let row = &tmp.data[y * dw..(y + 1) * dw];
            if t == 0 {
                for (o, v) in out.iter_mut().zip(row) {
                    *o = k * v;
                }
            } else {
                for (o, v) in out.iter_mut().zip(row) {
                    *o += k * v;
                }
            }
        }
    });
}

/// The undecimated equivalent of a REDUCE step on a grid `dilation` times finer than the
/// level being reduced ("à trous"): the 5-tap kernel with its taps `dilation` samples apart,
/// same size out as in, borders replicated.
pub(crate) fn atrous(
    parallel: bool,
    src: &Plane,
    dst: &mut Plane,
    tmp: &mut Plane,
    dilation: usize,
) {
    let (w, h) = (src.w, src.h);
    dst.resize(w, h);
    tmp.resize(w, h);
    if w == 0 || h == 0 {
        return;
    }
    let d = dilation as isize;
    for_rows(parallel, &mut tmp.data, w, |y, out| {
        let row = &src.data[y * w..(y + 1) * w];
        for (x, o) in out.iter_mut().enumerate() {
            let mut acc = 0.0f32;
            for (t, k) in REDUCE_KERNEL.iter().enumerate() {
                acc += k * row[clamp_index(x as isize + (t as isize - 2) * d, w)];
            }
            *o = acc;
        }
    });
    let tmp = &*tmp;
    for_rows(parallel, &mut dst.data, w, |y, out| {
        for (t, k) in REDUCE_KERNEL.iter().enumerate() {
            let yy = clamp_index(y as isize + (t as isize - 2) * d, h);
            let row = &tmp.data[yy * w..(yy + 1) * w];
            if t == 0 {
                for (o, v) in out.iter_mut().zip(row) {
                    *o = k * v;
                }
            } else {
                for (o, v) in out.iter_mut().zip(row) {
                    *o += k * v;
                }
            }
        }
    });
}

/// Sample positions of a bilinear resampling along one axis: output index `i` reads the
/// source at `i / factor`, clamped to the source.
#[derive(Debug, Clone, Default)]
pub(crate) struct Axis {
    i0: Vec<u32>,
    i1: Vec<u32>,
    frac: Vec<f32>,
}

impl Axis {
    pub fn set(&mut self, n_out: usize, n_src: usize, factor: f32) {
        self.i0.clear();
        self.i1.clear();
        self.frac.clear();
        let last = n_src.saturating_sub(1) as f32;
        for i in 0..n_out {
            let pos = (i as f32 / factor).min(last);
            let i0 = pos.floor();
            self.i0.push(i0 as u32);
            self.i1.push(((i0 as usize + 1).min(n_src.saturating_sub(1))) as u32);
            self.frac.push(pos - i0);
        }
    }
}

/// Bilinear resampling of `src` (a coarser level) onto a `w x h` plane `factor` times finer.
pub(crate) fn upsample(
    parallel: bool,
    src: &Plane,
    factor: f32,
    dst: &mut Plane,
    ax: &mut Axis,
    ay: &mut Axis,
) {
    let (w, h) = (dst.w, dst.h);
    ax.set(w, src.w, factor);
    ay.set(h, src.h, factor);
    let (ax, ay) = (&*ax, &*ay);
    for_rows(parallel, &mut dst.data, w, |y, out| {
        let (y0, y1, fy) = (ay.i0[y] as usize, ay.i1[y] as usize, ay.frac[y]);
        let r0 = &src.data[y0 * src.w..(y0 + 1) * src.w];
        let r1 = &src.data[y1 * src.w..(y1 + 1) * src.w];
        for (x, o) in out.iter_mut().enumerate() {
            let (x0, x1, fx) = (ax.i0[x] as usize, ax.i1[x] as usize, ax.frac[x]);
            let top = r0[x0] + (r0[x1] - r0[x0]) * fx;
            let bottom = r1[x0] + (r1[x1] - r1[x0]) * fx;
            *o = top + (bottom - top) * fy;
        }
    });
}

/// `dst = |centre - upsample(surround)|`: Itti's across-scale difference `⊖` (the surround
/// is interpolated to the centre's resolution, then subtracted point by point).
pub(crate) fn centre_surround(
    centre: &Plane,
    surround: &Plane,
    factor: f32,
    dst: &mut Plane,
    ax: &mut Axis,
    ay: &mut Axis,
) {
    dst.resize(centre.w, centre.h);
    upsample(false, surround, factor, dst, ax, ay);
    for (d, c) in dst.data.iter_mut().zip(&centre.data) {
        *d = (c - *d).abs();
    }
}

/// A quadrature (complex) Gabor filter with an isotropic Gaussian envelope. Such a kernel
/// factors exactly into a complex row filter times a complex column filter
/// (`g(x) g(y) e^{i (kx x + ky y)} = [g(x) e^{i kx x}] [g(y) e^{i ky y}]`), so it costs two
/// 1-D passes instead of one 2-D convolution.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Gabor {
    radius: usize,
    /// Row taps `g(t) cos(kx t)`, `g(t) sin(kx t)`.
    row: (Vec<f32>, Vec<f32>),
    /// Column taps `g(t) cos(ky t)`, `g(t) sin(ky t)`.
    col: (Vec<f32>, Vec<f32>),
    /// Gaussian taps, for the DC correction.
    gauss: Vec<f32>,
    /// The kernel's response to a constant 1: `(Σ row) (Σ col)`, complex.
    dc: (f32, f32),
}

impl Gabor {
    /// `theta_rad`: direction of the wave vector from +x towards +y (0 responds to vertical
    /// edges and bars, pi/2 to horizontal ones).
    pub fn new(theta_rad: f64, wavelength_px: f64, sigma_px: f64, radius: usize) -> Self {
        let k = std::f64::consts::TAU / wavelength_px;
        let (kx, ky) = (k * theta_rad.cos(), k * theta_rad.sin());
        let g: Vec<f64> = (0..=2 * radius)
            .map(|i| {
                let t = i as f64 - radius as f64;
                (-t * t / (2.0 * sigma_px * sigma_px)).exp()
            })
            .collect();
        let sum: f64 = g.iter().sum();
        let g: Vec<f64> = g.iter().map(|v| v / sum).collect();
        let taps = |kk: f64| -> (Vec<f32>, Vec<f32>) {
            g.iter()
                .enumerate()
                .map(|(i, gv)| {
                    let t = i as f64 - radius as f64;
                    ((gv * (kk * t).cos()) as f32, (gv * (kk * t).sin()) as f32)
                })
                .unzip()
        };
        let row = taps(kx);
        let col = taps(ky);
        let (rr, ri) = (row.0.iter().sum::<f32>(), row.1.iter().sum::<f32>());
        let (cr, ci) = (col.0.iter().sum::<f32>(), col.1.iter().sum::<f32>());
        let dc = (rr * cr - ri * ci, rr * ci + ri * cr);
        Self { radius, row, col, gauss: g.iter().map(|&v| v as f32).collect(), dc }
    }

    /// `dst = |Gabor * src - dc * (Gaussian * src)|`: the energy of the zero-mean complex
    /// response (a constant region gives 0 up to rounding). `s` holds scratch planes.
    /// `dilation` spreads the taps that many samples apart (the filter of a coarser level
    /// applied on a finer grid).
    pub fn energy(&self, src: &Plane, dst: &mut Plane, s: &mut GaborScratch, dilation: usize) {
        let (w, h, r, d) = (src.w, src.h, self.radius, dilation.max(1));
        dst.reset(w, h);
        if w == 0 || h == 0 {
            return;
        }
        s.re.reset(w, h);
        s.im.reset(w, h);
        s.blur.reset(w, h);
        s.padded.clear();
        s.padded.resize(w + 2 * r * d, 0.0);
        // Row pass: complex response and Gaussian blur along x.
        for y in 0..h {
            let row = &src.data[y * w..(y + 1) * w];
            for (i, p) in s.padded.iter_mut().enumerate() {
                *p = row[clamp_index(i as isize - (r * d) as isize, w)];
            }
            let (re, im, bl) = (
                &mut s.re.data[y * w..(y + 1) * w],
                &mut s.im.data[y * w..(y + 1) * w],
                &mut s.blur.data[y * w..(y + 1) * w],
            );
            for t in 0..=2 * r {
                let (a, b, g) = (self.row.0[t], self.row.1[t], self.gauss[t]);
                let win = &s.padded[t * d..t * d + w];
                for x in 0..w {
                    re[x] += a * win[x];
                    im[x] += b * win[x];
                    bl[x] += g * win[x];
                }
            }
        }
        // Column pass: complex taps times the complex row response.
        s.acc_re.clear();
        s.acc_re.resize(w, 0.0);
        s.acc_im.clear();
        s.acc_im.resize(w, 0.0);
        s.acc_bl.clear();
        s.acc_bl.resize(w, 0.0);
        let (dr, di) = self.dc;
        for y in 0..h {
            s.acc_re.fill(0.0);
            s.acc_im.fill(0.0);
            s.acc_bl.fill(0.0);
            for t in 0..=2 * r {
                let yy = clamp_index(y as isize + (t as isize - r as isize) * d as isize, h);
                let (a, b, g) = (self.col.0[t], self.col.1[t], self.gauss[t]);
                let re = &s.re.data[yy * w..(yy + 1) * w];
                let im = &s.im.data[yy * w..(yy + 1) * w];
                let bl = &s.blur.data[yy * w..(yy + 1) * w];
                for x in 0..w {
                    s.acc_re[x] += a * re[x] - b * im[x];
                    s.acc_im[x] += a * im[x] + b * re[x];
                    s.acc_bl[x] += g * bl[x];
                }
            }
            let out = &mut dst.data[y * w..(y + 1) * w];
            for (x, o) in out.iter_mut().enumerate() {
                let re = s.acc_re[x] - dr * s.acc_bl[x];
                let im = s.acc_im[x] - di * s.acc_bl[x];
                *o = (re * re + im * im).sqrt();
            }
        }
    }
}

/// Scratch of [`Gabor::energy`].
#[derive(Debug, Clone, Default)]
pub(crate) struct GaborScratch {
    re: Plane,
    im: Plane,
    blur: Plane,
    padded: Vec<f32>,
    acc_re: Vec<f32>,
    acc_im: Vec<f32>,
    acc_bl: Vec<f32>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(w: usize, h: usize, f: impl Fn(usize, usize) -> f32) -> Plane {
        Plane::from_fn(w, h, f)
    }

    #[test]
    fn reduce_keeps_a_constant_and_a_linear_ramp_at_even_samples() {
        // The kernel sums to 1 and is symmetric: a constant stays exact, and a ramp away from
        // the clamped border is sampled at 2i (the level convention of the module page).
        let (mut d, mut t) = (Plane::default(), Plane::default());
        reduce(false, &plane(9, 7, |_, _| 0.25), &mut d, &mut t);
        assert_eq!((d.w, d.h), (5, 4));
        assert!(d.data.iter().all(|&v| (v - 0.25).abs() < 1e-7));
        reduce(false, &plane(16, 16, |x, _| x as f32), &mut d, &mut t);
        for i in 1..7 {
            assert!(
                (d.data[3 * 8 + i] - 2.0 * i as f32).abs() < 1e-5,
                "{i}: {}",
                d.data[3 * 8 + i]
            );
        }
    }

    #[test]
    fn parallel_reduce_is_bit_identical() {
        let src = plane(300, 260, |x, y| ((x * 31 + y * 17) % 97) as f32 / 97.0);
        let (mut a, mut b, mut t) = (Plane::default(), Plane::default(), Plane::default());
        reduce(false, &src, &mut a, &mut t);
        reduce(true, &src, &mut b, &mut t);
        assert_eq!(a, b);
    }

    #[test]
    fn upsampling_a_ramp_is_exact_inside() {
        // A level-s ramp v(i) = i read at i/4 on a 4x finer grid is i/4 exactly (bilinear).
        let src = plane(8, 8, |x, _| x as f32);
        let mut dst = Plane::default();
        dst.reset(29, 29);
        let (mut ax, mut ay) = (Axis::default(), Axis::default());
        upsample(false, &src, 4.0, &mut dst, &mut ax, &mut ay);
        for x in 0..29 {
            assert!((dst.data[5 * 29 + x] - x as f32 / 4.0).abs() < 1e-6);
        }
    }

    #[test]
    fn gabor_energy_is_zero_on_a_constant_and_prefers_its_orientation() {
        let g0 = Gabor::new(0.0, 4.0, 1.5, 4);
        let g90 = Gabor::new(std::f64::consts::FRAC_PI_2, 4.0, 1.5, 4);
        let mut s = GaborScratch::default();
        let mut out = Plane::default();
        g0.energy(&plane(20, 20, |_, _| 0.7), &mut out, &mut s, 1);
        // Rounding of f32 sums of ~20 terms of size ~0.1: well below 1e-5.
        assert!(out.max() < 1e-5, "{}", out.max());
        // Vertical bars of period 4 px (varying along x): theta 0 responds, 90 degrees not.
        let bars = plane(32, 32, |x, _| if (x / 2) % 2 == 0 { 1.0 } else { 0.0 });
        g0.energy(&bars, &mut out, &mut s, 1);
        let e0 = out.data[16 * 32 + 16];
        g90.energy(&bars, &mut out, &mut s, 1);
        let e90 = out.data[16 * 32 + 16];
        assert!(e0 > 0.3 && e90 < 0.01 * e0, "e0 {e0} e90 {e90}");
    }
}
