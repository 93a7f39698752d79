//! Seeded fractal value noise: a sum of octaves, each a rotated periodic lattice of `Pcg64`
//! values smoothed with a quintic fade. Evaluation is pure (no state), so filling a grid in
//! parallel gives the same numbers in any order.

use rand::Rng as _;
use rand_pcg::Pcg64;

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
        let mut sum = 0.0f32;
        for o in &self.octaves {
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
