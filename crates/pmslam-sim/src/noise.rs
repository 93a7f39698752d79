//! Seeded fractal value noise: a sum of octaves, each a rotated periodic lattice of `Pcg64`
//! values smoothed with a quintic fade. Evaluation is pure (no state), so filling a grid in
//! parallel gives the same numbers in any order.

use rand::Rng as _;
use rand_pcg::Pcg64;
use rayon::prelude::*;

/// One octave: a periodic lattice of uniform values in [-1, 1].
#[derive(Debug, Clone)]
struct Octave {
    values: Vec<f32>,
    period: usize,
    inv_wavelength: f64,
    cos: f64,
    sin: f64,
    offset: f64,
    amplitude: f32,
}

/// A fractal (fBm) noise field over the plane.
#[derive(Debug, Clone)]
pub(crate) struct Fbm {
    octaves: Vec<Octave>,
}

/// Successive octaves turn by this angle (radians, irrational in turns) so lattice axes never
/// line up into a visible grid.
const OCTAVE_TURN_RAD: f64 = 2.399_963_229_728_653; // the golden angle

/// The largest lattice an octave may have (values), bounding memory for tiny cells.
const MAX_LATTICE_VALUES: usize = 64 * 1024 * 1024;

impl Fbm {
    /// Octaves from `largest_m` down to `smallest_m` (halving), amplitude ∝ wavelength^hurst,
    /// covering a square domain of side `extent_m` centred on the origin without repeating.
    pub(crate) fn new(
        rng: &mut Pcg64,
        largest_m: f64,
        smallest_m: f64,
        hurst: f64,
        extent_m: f64,
    ) -> Self {
        let mut octaves = Vec::new();
        let mut wavelength = largest_m;
        let mut k = 0usize;
        while wavelength >= smallest_m && k < 32 {
            // The lattice must be longer than the rotated domain's diagonal so it never wraps
            // inside it; +3 covers the interpolation stencil and the offset.
            // A power of two, so wrapping is a mask rather than a division.
            let period = ((extent_m * std::f64::consts::SQRT_2 / wavelength).ceil() as usize + 3)
                .max(4)
                .next_power_of_two();
            if period.saturating_mul(period) > MAX_LATTICE_VALUES {
                break;
            }
            let values = (0..period * period).map(|_| rng.random_range(-1.0f32..=1.0)).collect();
            let angle = OCTAVE_TURN_RAD * k as f64;
            octaves.push(Octave {
                values,
                period,
                inv_wavelength: 1.0 / wavelength,
                cos: angle.cos(),
                sin: angle.sin(),
                offset: 1.5,
                amplitude: wavelength.powf(hurst) as f32,
            });
            wavelength /= 2.0;
            k += 1;
        }
        Self { octaves }
    }

    /// RMS of the field estimated on a fixed 64x64 lattice of points spread over `extent_m`
    /// (deterministic), for normalising.
    pub(crate) fn estimate_rms(&self, extent_m: f64) -> f64 {
        const SIDE: usize = 64;
        let step = extent_m / SIDE as f64;
        let mut sum = 0.0;
        let mut sq = 0.0;
        for j in 0..SIDE {
            for i in 0..SIDE {
                // Offsets keep the probe points off the lattice nodes.
                let v = f64::from(self.at((i as f64 + 0.3) * step, (j as f64 + 0.6) * step));
                sum += v;
                sq += v * v;
            }
        }
        let n = (SIDE * SIDE) as f64;
        (sq / n - (sum / n).powi(2)).max(1e-24).sqrt()
    }

    /// The noise at a point (metres): unnormalised; callers rescale by a measured RMS.
    pub(crate) fn at(&self, x: f64, y: f64) -> f32 {
        eval(&self.octaves, x, y)
    }

    /// The noise on a square grid, row-major, sample (i, j) at (origin + i·cell, origin + j·cell).
    ///
    /// Octaves of `COARSE_OCTAVE_CELLS` cells or longer are evaluated every `COARSE_STRIDE`
    /// cells and upsampled with Catmull-Rom splines (C¹, so shading shows no creases; with 16
    /// or more samples per wavelength the spline is within a fraction of a percent of the
    /// octave); the rest are evaluated at every sample. Rows fill in parallel, each value
    /// computed the same way whatever the schedule.
    pub(crate) fn fill_grid(&self, n: usize, origin: f64, cell: f64) -> Vec<f32> {
        let split =
            self.octaves.partition_point(|o| 1.0 / o.inv_wavelength >= COARSE_OCTAVE_CELLS * cell);
        let (coarse, fine) = self.octaves.split_at(split);
        let coord = |i: usize| origin + i as f64 * cell;
        let mut out = vec![0.0f32; n * n];
        if coarse.is_empty() || n < 2 {
            out.par_chunks_mut(n.max(1)).enumerate().for_each(|(j, row)| {
                for (i, v) in row.iter_mut().enumerate() {
                    *v = eval(fine, coord(i), coord(j));
                }
            });
            return out;
        }
        // Coarse sample a sits at fine index (a - 1)·STRIDE: one sample before the grid and
        // two after, for the spline's four taps.
        let m = (n - 1) / COARSE_STRIDE + 4;
        let coarse_coord = |a: usize| origin + (a as f64 - 1.0) * COARSE_STRIDE as f64 * cell;
        let mut grid = vec![0.0f32; m * m];
        grid.par_chunks_mut(m).enumerate().for_each(|(b, row)| {
            for (a, v) in row.iter_mut().enumerate() {
                *v = eval(coarse, coarse_coord(a), coarse_coord(b));
            }
        });
        let weights: [[f32; 4]; COARSE_STRIDE] =
            std::array::from_fn(|r| catmull_rom(r as f32 / COARSE_STRIDE as f32));
        let mut along_x = vec![0.0f32; m * n];
        along_x.par_chunks_mut(n).enumerate().for_each(|(b, row)| {
            let src = &grid[b * m..(b + 1) * m];
            for (i, v) in row.iter_mut().enumerate() {
                let (a0, w) = (i / COARSE_STRIDE, &weights[i % COARSE_STRIDE]);
                *v = w[0] * src[a0] + w[1] * src[a0 + 1] + w[2] * src[a0 + 2] + w[3] * src[a0 + 3];
            }
        });
        out.par_chunks_mut(n).enumerate().for_each(|(j, row)| {
            let (b0, w) = (j / COARSE_STRIDE, &weights[j % COARSE_STRIDE]);
            let rows: [&[f32]; 4] =
                std::array::from_fn(|k| &along_x[(b0 + k) * n..(b0 + k + 1) * n]);
            let y = coord(j);
            for (i, v) in row.iter_mut().enumerate() {
                let smooth =
                    w[0] * rows[0][i] + w[1] * rows[1][i] + w[2] * rows[2][i] + w[3] * rows[3][i];
                *v = smooth + eval(fine, coord(i), y);
            }
        });
        out
    }
}

/// Octaves at least this many grid cells long are evaluated on a coarse grid.
const COARSE_OCTAVE_CELLS: f64 = 64.0;
/// Spacing of the coarse grid, cells.
const COARSE_STRIDE: usize = 4;

/// Catmull-Rom weights of the four taps around a point at fraction t between taps 1 and 2.
fn catmull_rom(t: f32) -> [f32; 4] {
    let (t2, t3) = (t * t, t * t * t);
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

/// The sum of some octaves at a point.
fn eval(octaves: &[Octave], x: f64, y: f64) -> f32 {
    let mut sum = 0.0f32;
    for o in octaves {
        let half = o.period as f64 * 0.5;
        let u = (o.cos * x - o.sin * y) * o.inv_wavelength + half + o.offset;
        let v = (o.sin * x + o.cos * y) * o.inv_wavelength + half + o.offset;
        let (iu, iv) = (fast_floor(u), fast_floor(v));
        let (fu, fv) = (fade((u - iu as f64) as f32), fade((v - iv as f64) as f32));
        let mask = o.period - 1;
        // Two's-complement wrap: `as usize & mask` is rem_euclid for a power-of-two period.
        let i0 = iu as usize & mask;
        let j0 = iv as usize & mask;
        let i1 = (i0 + 1) & mask;
        let j1 = (j0 + 1) & mask;
        let row0 = j0 * o.period;
        let row1 = j1 * o.period;
        let a = o.values[row0 + i0];
        let b = o.values[row0 + i1];
        let c = o.values[row1 + i0];
        let d = o.values[row1 + i1];
        let top = a + (b - a) * fu;
        let bottom = c + (d - c) * fu;
        sum += o.amplitude * (top + (bottom - top) * fv);
    }
    sum
}

/// `floor` without a libm call (baseline x86-64 has no rounding instruction).
#[inline]
pub(crate) fn fast_floor(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) > x { i - 1 } else { i }
}

/// Quintic fade `6t⁵ - 15t⁴ + 10t³`: zero first and second derivative at lattice nodes.
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_coarse_grid_path_matches_point_evaluation() {
        let mut rng = Pcg64::new(3, 4);
        let (cell, n) = (0.01, 401);
        let fbm = Fbm::new(&mut rng, 2.0, 2.0 * cell, 0.7, 4.0);
        let origin = -2.0;
        let grid = fbm.fill_grid(n, origin, cell);
        let rms = fbm.estimate_rms(4.0);
        let mut worst = 0.0f64;
        for j in (0..n).step_by(7) {
            for i in (0..n).step_by(5) {
                let exact = f64::from(fbm.at(origin + i as f64 * cell, origin + j as f64 * cell));
                worst = worst.max((f64::from(grid[j * n + i]) - exact).abs());
            }
        }
        // Catmull-Rom over 16+ samples per lattice cell of the coarse octaves: about 1e-4 of
        // the field's RMS on this seed; 1e-3 leaves room and still catches a wrong tap or
        // weight (those are errors of the order of the RMS).
        assert!(worst < 1e-3 * rms, "worst {worst} vs rms {rms}");
    }
}
