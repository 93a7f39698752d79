//! The procedural terrain: a fractal height field with craters and boulders stamped in, an
//! albedo map, a cast-shadow map for the recipe's sun, and max-height pyramids for fast ray
//! marching. Built once per scene; every step is deterministic (row-parallel fills whose cells
//! are independent, sequential stamping and sweeps, reductions in a fixed order).

use std::collections::HashMap;

use rand::Rng as _;
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::Error;
use crate::noise::Fbm;
use crate::path::Pose2;
use crate::recipe::Recipe;

/// `Pcg64` streams of the recipe seed, one per component (so changing one does not reshuffle
/// the others).
const STREAM_GROUND: u128 = 0x6772_6f75_6e64; // "ground"
const STREAM_ALBEDO: u128 = 0x616c_6265_646f; // "albedo"
const STREAM_CRATERS: u128 = 0x6372_6174; // "crat"
const STREAM_BOULDERS: u128 = 0x626f_756c; // "boul"
const STREAM_ROCK_TEXTURE: u128 = 0x726f_636b; // "rock"
/// The smallest fractal octave spans this many grid cells (finer would alias).
const SMALLEST_OCTAVE_CELLS: f64 = 2.0;
/// Crater ejecta fade to zero at this many radii from the centre.
const EJECTA_EXTENT_RADII: f64 = 3.0;
/// A boulder's outline may bulge to this multiple of its semi-axes (bounds the stamp).
const OUTLINE_BOUND: f64 = 1.45;
/// Block sides (cells) of the max-height pyramid levels, finest first.
pub(crate) const PYRAMID_BLOCKS: [usize; 4] = [2, 8, 32, 128];

/// A crater as stamped: centre, radius (at the rim crest), depth and rim height.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Crater {
    /// East, metres.
    pub x_m: f64,
    /// North, metres.
    pub y_m: f64,
    /// Rim-crest radius, metres.
    pub radius_m: f64,
    /// Floor depth below the rim crest, metres.
    pub depth_m: f64,
    /// Rim height above the surroundings, metres.
    pub rim_m: f64,
}

/// A boulder's ground truth as rendered.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Boulder {
    /// East coordinate of its centre, metres.
    pub x_m: f64,
    /// North coordinate of its centre, metres.
    pub y_m: f64,
    /// Height of the surrounding ground at its centre (world z), metres.
    pub ground_z_m: f64,
    /// Height of its top at its centre (world z), metres.
    pub top_z_m: f64,
    /// Radius of its exposed footprint (mean of the semi-axes where it meets the ground), metres.
    pub radius_m: f64,
}

/// Internal shape of a boulder: an ellipsoid cut by facet planes, with a wavy outline.
#[derive(Debug, Clone)]
struct BoulderShape {
    x: f64,
    y: f64,
    a: f64,
    b: f64,
    c: f64,
    yaw_cos: f64,
    yaw_sin: f64,
    centre_z: f64,
    ground_z: f64,
    /// Outline harmonics: (order, amplitude, phase).
    harmonics: [(f64, f64, f64); 3],
    /// Facet planes: (unit normal in world, offset from the ellipsoid centre).
    facets: Vec<([f64; 3], f64)>,
    albedo: f32,
    bound: f64,
}

impl BoulderShape {
    /// The rock's top surface height at a world point, if the point is inside its outline,
    /// with how level the ellipsoid is there (1 at the crown, 0 at the outline).
    fn top_at(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let (dx, dy) = (x - self.x, y - self.y);
        let lx = self.yaw_cos * dx + self.yaw_sin * dy;
        let ly = -self.yaw_sin * dx + self.yaw_cos * dy;
        let theta = ly.atan2(lx);
        let mut k = 1.0;
        for (order, amp, phase) in self.harmonics {
            k += amp * (order * theta + phase).cos();
        }
        let q2 = (lx / (self.a * k)).powi(2) + (ly / (self.b * k)).powi(2);
        if q2 >= 1.0 {
            return None;
        }
        let crown = (1.0 - q2).sqrt();
        let mut top = self.centre_z + self.c * crown;
        for (n, d) in &self.facets {
            // Plane n·(p - centre) = d, solved for z.
            let z = self.centre_z + (d - n[0] * dx - n[1] * dy) / n[2];
            top = top.min(z);
        }
        Some((top, crown))
    }
}

/// Fine relief and albedo across rock surfaces.
struct RockTexture {
    noise: Fbm,
    inv_rms: f64,
    relief: f64,
    albedo_variation: f64,
}

impl RockTexture {
    /// The recipe's rock texture on a grid of spacing `cell`.
    fn new(recipe: &Recipe, cell: f64) -> Self {
        /// Largest octave (metres) and Hurst exponent of the rock surface texture.
        const LARGEST_M: f64 = 0.25;
        const HURST: f64 = 0.6;
        /// Relief of the texture as a fraction of a rock's half-height, times irregularity.
        const RELIEF: f64 = 0.15;
        /// Albedo variation across a rock's surface, times irregularity.
        const ALBEDO_VARIATION: f64 = 0.5;
        let noise = fractal(recipe, STREAM_ROCK_TEXTURE, LARGEST_M, HURST, cell);
        let irregularity = recipe.boulders.irregularity;
        Self {
            inv_rms: 1.0 / noise.estimate_rms(recipe.terrain.size_m),
            noise,
            relief: RELIEF * irregularity,
            albedo_variation: ALBEDO_VARIATION * irregularity,
        }
    }
}

/// A square height field with its albedo and shadow maps.
#[derive(Debug, Clone)]
pub struct Terrain {
    /// Samples per side.
    n: usize,
    /// Grid spacing, metres.
    cell: f64,
    /// World x (and y) of sample 0.
    origin: f64,
    heights: Vec<f32>,
    albedo: Vec<f32>,
    /// Per sample: ∂h/∂x and ∂h/∂y (central differences), albedo, sun visibility (0..1).
    shading: Vec<[f32; 4]>,
    /// Max-height pyramids, one per entry of `PYRAMID_BLOCKS`: (blocks per side, maxima).
    pyramid: Vec<(usize, Vec<f32>)>,
    min_height: f32,
    max_height: f32,
    craters: Vec<Crater>,
    boulders: Vec<Boulder>,
    /// Unit vector towards the sun (world frame).
    sun: [f64; 3],
    /// RMS of the fractal ground alone, metres (equals `terrain.roughness_m`).
    roughness: f64,
}

impl Terrain {
    /// Generates the terrain of a validated recipe; `keep_clear` poses (the commanded path) are
    /// kept free of boulders within `boulders.path_clearance_m`.
    pub fn generate(recipe: &Recipe, keep_clear: &[Pose2]) -> Result<Self, Error> {
        Self::generate_inner(recipe, keep_clear, None)
    }

    /// As [`Terrain::generate`], optionally leaving one boulder out (tests compare frames with
    /// and without it to find its blob).
    pub(crate) fn generate_inner(
        recipe: &Recipe,
        keep_clear: &[Pose2],
        leave_out: Option<usize>,
    ) -> Result<Self, Error> {
        let t = &recipe.terrain;
        let n = (t.size_m / t.cell_m).round() as usize + 1;
        let cell = t.size_m / (n - 1) as f64;
        let origin = -t.size_m / 2.0;

        // Fractal ground, rescaled to exactly `roughness_m` RMS about a zero mean.
        let ground = fractal(recipe, STREAM_GROUND, t.largest_scale_m, t.hurst, cell);
        let mut heights = ground.fill_grid(n, origin, cell);
        let (mean, rms) = mean_rms(&heights, n);
        let scale = if rms > 0.0 { (t.roughness_m / rms) as f32 } else { 0.0 };
        let mean = mean as f32;
        heights.par_iter_mut().for_each(|h| *h = (*h - mean) * scale);

        let mut albedo = albedo_map(recipe, n, origin, cell);
        let craters = sample_craters(recipe);
        stamp_craters(&craters, &mut heights, &mut albedo, n, origin, cell);

        let mut terrain = Self {
            n,
            cell,
            origin,
            heights,
            albedo,
            shading: Vec::new(),
            pyramid: Vec::new(),
            min_height: 0.0,
            max_height: 0.0,
            craters,
            boulders: Vec::new(),
            sun: sun_vector(recipe),
            roughness: t.roughness_m,
        };
        let shapes = terrain.sample_boulders(recipe, keep_clear)?;
        let texture = RockTexture::new(recipe, cell);
        for (k, shape) in shapes.iter().enumerate() {
            let top = terrain.stamp_boulder(shape, &texture, leave_out != Some(k));
            terrain.boulders.push(Boulder {
                x_m: shape.x,
                y_m: shape.y,
                ground_z_m: shape.ground_z,
                top_z_m: top,
                radius_m: exposed_radius(shape),
            });
        }
        let lit = terrain.shadow_map();
        terrain.shading = terrain.shading_table(&lit);
        // The albedo lives on in the shading table.
        terrain.albedo = Vec::new();
        terrain.build_pyramid();
        Ok(terrain)
    }

    /// Samples per side of the grid.
    pub fn samples_per_side(&self) -> usize {
        self.n
    }

    /// Grid spacing, metres.
    pub fn cell_m(&self) -> f64 {
        self.cell
    }

    /// Half the terrain's side: it spans [-half, half] in x and y, metres.
    pub fn half_size_m(&self) -> f64 {
        -self.origin
    }

    /// RMS height of the fractal ground (before craters and boulders), metres.
    pub fn roughness_m(&self) -> f64 {
        self.roughness
    }

    /// The craters as stamped.
    pub fn craters(&self) -> &[Crater] {
        &self.craters
    }

    /// The boulders' ground truth.
    pub fn boulders(&self) -> &[Boulder] {
        &self.boulders
    }

    /// Unit vector towards the sun, world frame.
    pub fn sun_direction(&self) -> [f64; 3] {
        self.sun
    }

    /// Lowest and highest height samples, metres.
    pub fn height_range_m(&self) -> (f32, f32) {
        (self.min_height, self.max_height)
    }

    /// Height at a world point (bilinear; clamped to the edge outside the terrain), metres.
    pub fn height_at(&self, x_m: f64, y_m: f64) -> f64 {
        let gx = ((x_m - self.origin) / self.cell) as f32;
        let gy = ((y_m - self.origin) / self.cell) as f32;
        f64::from(self.height_grid(gx, gy))
    }

    /// The height of the ground the rover stands on at (x, y): the median of five samples over
    /// its footprint, so a pebble under one wheel does not lift the camera.
    pub fn rover_ground_z(&self, x_m: f64, y_m: f64) -> f64 {
        const FOOTPRINT_M: f64 = 0.25;
        let mut z = [
            self.height_at(x_m, y_m),
            self.height_at(x_m + FOOTPRINT_M, y_m),
            self.height_at(x_m - FOOTPRINT_M, y_m),
            self.height_at(x_m, y_m + FOOTPRINT_M),
            self.height_at(x_m, y_m - FOOTPRINT_M),
        ];
        z.sort_by(f64::total_cmp);
        z[2]
    }

    /// Bilinear height in grid coordinates (cells from sample 0), clamped to the grid.
    #[inline(always)]
    pub(crate) fn height_grid(&self, gx: f32, gy: f32) -> f32 {
        bilinear(&self.heights, self.n, gx, gy)
    }

    /// Bilinear shading inputs in grid coordinates: the height gradient (∂h/∂x, ∂h/∂y, per
    /// metre), the albedo and the sun's visibility (0..1), from one interleaved table (one
    /// cache line per corner instead of one per map).
    #[inline(always)]
    pub(crate) fn shading_grid(&self, gx: f32, gy: f32) -> [f32; 4] {
        let (i, j, fx, fy) = cell_of(self.n, gx, gy);
        let k = j * self.n + i;
        let n = self.n;
        let (a, b, c, d) =
            (self.shading[k], self.shading[k + 1], self.shading[k + n], self.shading[k + n + 1]);
        std::array::from_fn(|m| lerp2(a[m], b[m], c[m], d[m], fx, fy))
    }

    /// World x or y of grid coordinate 0, and the cell size: grid = (world - origin) / cell.
    pub(crate) fn grid_frame(&self) -> (f64, f64) {
        (self.origin, self.cell)
    }

    pub(crate) fn pyramid(&self) -> &[(usize, Vec<f32>)] {
        &self.pyramid
    }

    fn sample_boulders(
        &self,
        recipe: &Recipe,
        keep_clear: &[Pose2],
    ) -> Result<Vec<BoulderShape>, Error> {
        /// Placement attempts per boulder before giving up with `boulders.count`.
        const ATTEMPTS: usize = 200;
        let b = &recipe.boulders;
        let mut rng = seeded(recipe, STREAM_BOULDERS);
        let mut radii: Vec<f64> = (0..b.count)
            .map(|_| power_law(&mut rng, b.min_radius_m, b.max_radius_m, b.slope))
            .collect();
        // Largest first: they are the hardest to fit.
        radii.sort_by(|p, q| q.total_cmp(p));
        let half = self.half_size_m();
        let bucket = (2.0 * b.max_radius_m * OUTLINE_BOUND).max(self.cell);
        let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        let mut shapes: Vec<BoulderShape> = Vec::with_capacity(b.count);
        let clearance_sq = |x: f64, y: f64, r: f64| {
            let need = b.path_clearance_m + r;
            keep_clear.windows(2).any(|w| segment_distance_sq(x, y, &w[0], &w[1]) < need * need)
                || keep_clear
                    .iter()
                    .any(|p| (p.x_m - x).powi(2) + (p.y_m - y).powi(2) < need * need)
        };
        for (placed, &r) in radii.iter().enumerate() {
            let bound = r * OUTLINE_BOUND;
            let mut found = None;
            for _ in 0..ATTEMPTS {
                let x = rng.random_range(-half + bound..=half - bound);
                let y = rng.random_range(-half + bound..=half - bound);
                if clearance_sq(x, y, bound) {
                    continue;
                }
                let key = ((x / bucket).floor() as i64, (y / bucket).floor() as i64);
                let overlaps = (-1..=1).any(|di| {
                    (-1..=1).any(|dj| {
                        grid.get(&(key.0 + di, key.1 + dj)).is_some_and(|list| {
                            list.iter().any(|&o| {
                                let s = &shapes[o];
                                (s.x - x).powi(2) + (s.y - y).powi(2) < (s.bound + bound).powi(2)
                            })
                        })
                    })
                });
                if !overlaps {
                    found = Some((x, y, key));
                    break;
                }
            }
            let Some((x, y, key)) = found else {
                return Err(Error::Invalid {
                    key: "boulders.count".into(),
                    message: format!(
                        "only {placed} of {} boulders fit on the terrain (without overlapping each \
                         other or coming within boulders.path_clearance_m of the path)",
                        b.count
                    ),
                });
            };
            grid.entry(key).or_default().push(shapes.len());
            shapes.push(self.boulder_shape(recipe, &mut rng, x, y, r));
        }
        Ok(shapes)
    }

    fn boulder_shape(
        &self,
        recipe: &Recipe,
        rng: &mut Pcg64,
        x: f64,
        y: f64,
        r: f64,
    ) -> BoulderShape {
        let b = &recipe.boulders;
        let irr = b.irregularity;
        let a = r;
        let bb = r * (1.0 - 0.4 * irr * rng.random::<f64>());
        let c = r * b.height_ratio * (1.0 + 0.3 * irr * (rng.random::<f64>() - 0.5));
        let yaw = rng.random_range(0.0..std::f64::consts::TAU);
        let burial = rng.random_range(b.burial_min..=b.burial_max);
        let ground_z = self.height_at(x, y);
        // Burial is the buried fraction of the rock's full height 2c.
        let centre_z = ground_z + c * (1.0 - 2.0 * burial);
        let mut harmonics = [(0.0, 0.0, 0.0); 3];
        for (m, h) in harmonics.iter_mut().enumerate() {
            let order = (m + 2) as f64;
            *h = (
                order,
                0.2 * irr * rng.random::<f64>() / (m + 1) as f64,
                rng.random_range(0.0..std::f64::consts::TAU),
            );
        }
        let facet_count = if irr > 0.0 { 4 + rng.random_range(0..5usize) } else { 0 };
        let facets = (0..facet_count)
            .map(|_| {
                let tilt = rng.random_range(0.35f64..1.2);
                let az = rng.random_range(0.0..std::f64::consts::TAU);
                let n = [tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos()];
                // Support distance of the ellipsoid along n (axis-aligned approximation is
                // enough: the facets only need to cut a believable slice).
                let support =
                    ((a * n[0]).powi(2) + (bb * n[1]).powi(2) + (c * n[2]).powi(2)).sqrt();
                let frac = 1.0 - irr * rng.random_range(0.05..0.5);
                (n, support * frac)
            })
            .collect();
        let albedo_jitter = 1.0 + 0.15 * (rng.random::<f64>() - 0.5);
        BoulderShape {
            x,
            y,
            a,
            b: bb,
            c,
            yaw_cos: yaw.cos(),
            yaw_sin: yaw.sin(),
            centre_z,
            ground_z,
            harmonics,
            facets,
            albedo: (recipe.terrain.albedo * b.albedo_factor * albedo_jitter) as f32,
            bound: r * OUTLINE_BOUND,
        }
    }

    /// Stamps a boulder (if `apply`), returning its top height at its centre.
    fn stamp_boulder(&mut self, s: &BoulderShape, texture: &RockTexture, apply: bool) -> f64 {
        let lo_i = (((s.x - s.bound - self.origin) / self.cell).floor().max(0.0)) as usize;
        let hi_i = ((((s.x + s.bound - self.origin) / self.cell).ceil()) as usize).min(self.n - 1);
        let lo_j = (((s.y - s.bound - self.origin) / self.cell).floor().max(0.0)) as usize;
        let hi_j = ((((s.y + s.bound - self.origin) / self.cell).ceil()) as usize).min(self.n - 1);
        if apply {
            for j in lo_j..=hi_j {
                let y = self.origin + j as f64 * self.cell;
                for i in lo_i..=hi_i {
                    let x = self.origin + i as f64 * self.cell;
                    if let Some((top, crown)) = s.top_at(x, y) {
                        let k = j * self.n + i;
                        let grain = f64::from(texture.noise.at(x, y)) * texture.inv_rms;
                        // Relief fades towards the outline, where the height field's steep
                        // sides would smear it into vertical streaks.
                        let top = (top + texture.relief * s.c * crown * grain) as f32;
                        if top > self.heights[k] {
                            self.heights[k] = top;
                            self.albedo[k] =
                                s.albedo * (1.0 + texture.albedo_variation * grain).max(0.3) as f32;
                        }
                    }
                }
            }
        }
        s.top_at(s.x, s.y).map_or(s.ground_z, |(top, _)| top).max(s.ground_z)
    }

    /// Cast shadows: a sweep along the sun's azimuth. `S(p) = max(h(p), S(p + δ) - δ tan e)` is
    /// the height of the shadow volume over p (δ one step towards the sun); p is in shadow when
    /// the volume over its upstream neighbour, lowered by the sun's slope, is above h(p).
    fn shadow_map(&self) -> Vec<u8> {
        /// Width of the shadow edge (penumbra), in grid cells of height change along the sun ray.
        const PENUMBRA_CELLS: f32 = 0.7;
        let n = self.n;
        let [sx, sy, sz] = self.sun;
        let horiz = sx.hypot(sy);
        let mut lit = vec![255u8; n * n];
        if horiz < 1e-9 {
            return lit; // overhead sun: no cast shadows
        }
        // March along the dominant axis of the sun's azimuth, one cell per step.
        let x_major = sx.abs() >= sy.abs();
        let (major, minor) = if x_major { (sx, sy) } else { (sy, sx) };
        let step_dir: isize = if major > 0.0 { 1 } else { -1 };
        let slope_per_step = (minor / major.abs()) as f32; // minor-axis cells per major step
        let drop = (self.cell * (horiz / major.abs()) * sz / horiz) as f32; // metres per step
        let soft = PENUMBRA_CELLS * drop.max(1e-6);
        let idx = |major_i: usize, minor_i: usize| {
            if x_major { minor_i * n + major_i } else { major_i * n + minor_i }
        };
        // Lines are processed from the sun side; `prev` is the shadow volume of the line before.
        let order: Vec<usize> =
            if step_dir > 0 { (0..n).rev().collect() } else { (0..n).collect() };
        let mut prev: Vec<f32> = vec![f32::NEG_INFINITY; n];
        let mut cur: Vec<f32> = vec![0.0; n];
        for (line_no, &m) in order.iter().enumerate() {
            for k in 0..n {
                let h = self.heights[idx(m, k)];
                let upstream = if line_no == 0 {
                    f32::NEG_INFINITY
                } else {
                    let pos = k as f32 + slope_per_step;
                    if pos < 0.0 || pos > (n - 1) as f32 {
                        f32::NEG_INFINITY
                    } else {
                        let k0 = (pos as usize).min(n - 2); // pos >= 0: truncation is floor
                        let f = pos - k0 as f32;
                        let (a, b) = (prev[k0], prev[k0 + 1]);
                        if a == f32::NEG_INFINITY || b == f32::NEG_INFINITY {
                            a.max(b)
                        } else {
                            a + (b - a) * f
                        }
                    }
                } - drop;
                // Visibility ramps from 0 to 1 as the surface rises through the shadow volume.
                let v = ((h - upstream) / soft + 0.5).clamp(0.0, 1.0);
                // v in [0, 1]: truncating v·255 + 0.5 rounds (no libm call).
                lit[idx(m, k)] = (v * 255.0 + 0.5) as u8;
                cur[k] = h.max(upstream);
            }
            std::mem::swap(&mut prev, &mut cur);
        }
        lit
    }

    /// Interleaves gradient, albedo and visibility per sample. Central differences over one
    /// sample either side (one-sided at the edges): interpolating them bilinearly is the same
    /// as differencing the bilinear surface one cell either side.
    fn shading_table(&self, lit: &[u8]) -> Vec<[f32; 4]> {
        let n = self.n;
        let inv = (1.0 / self.cell) as f32;
        let mut table = vec![[0.0f32; 4]; n * n];
        table.par_chunks_mut(n).enumerate().for_each(|(j, row)| {
            let (jm, jp) = (j.saturating_sub(1), (j + 1).min(n - 1));
            for (i, entry) in row.iter_mut().enumerate() {
                let (im, ip) = (i.saturating_sub(1), (i + 1).min(n - 1));
                let h = |ii: usize, jj: usize| self.heights[jj * n + ii];
                let gx = (h(ip, j) - h(im, j)) * inv / (ip - im) as f32;
                let gy = (h(i, jp) - h(i, jm)) * inv / (jp - jm) as f32;
                let k = j * n + i;
                *entry = [gx, gy, self.albedo[k], f32::from(lit[k]) / 255.0];
            }
        });
        table
    }

    fn build_pyramid(&mut self) {
        let n = self.n;
        let cells = n - 1;
        self.min_height = self.heights.iter().copied().fold(f32::INFINITY, f32::min);
        self.max_height = self.heights.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        self.pyramid = PYRAMID_BLOCKS
            .iter()
            .map(|&block| {
                let blocks = cells.div_ceil(block);
                let mut max = vec![f32::NEG_INFINITY; blocks * blocks];
                max.par_chunks_mut(blocks).enumerate().for_each(|(bj, row)| {
                    for (bi, m) in row.iter_mut().enumerate() {
                        // A block covers cells [b*B, (b+1)*B): samples up to (b+1)*B inclusive.
                        let (i0, j0) = (bi * block, bj * block);
                        let (i1, j1) = ((i0 + block).min(n - 1), (j0 + block).min(n - 1));
                        let mut v = f32::NEG_INFINITY;
                        for j in j0..=j1 {
                            for &h in &self.heights[j * n + i0..=j * n + i1] {
                                v = v.max(h);
                            }
                        }
                        *m = v;
                    }
                });
                (blocks, max)
            })
            .collect();
    }
}

/// Unit vector towards the sun: compass azimuth (clockwise from north) and elevation.
fn sun_vector(recipe: &Recipe) -> [f64; 3] {
    let az = recipe.sun.azimuth_deg.to_radians();
    let el = recipe.sun.elevation_deg.to_radians();
    [el.cos() * az.sin(), el.cos() * az.cos(), el.sin()]
}

/// The recipe seed's generator for one component's `stream`.
fn seeded(recipe: &Recipe, stream: u128) -> Pcg64 {
    Pcg64::new(u128::from(recipe.seed), stream)
}

/// Fractal noise over the recipe's terrain from the seed's `stream`: octaves from `largest_m`
/// down to [`SMALLEST_OCTAVE_CELLS`] grid cells of spacing `cell`, Hurst exponent `hurst`.
fn fractal(recipe: &Recipe, stream: u128, largest_m: f64, hurst: f64, cell: f64) -> Fbm {
    let size_m = recipe.terrain.size_m;
    Fbm::new(&mut seeded(recipe, stream), largest_m, SMALLEST_OCTAVE_CELLS * cell, hurst, size_m)
}

/// The ground's albedo before craters and boulders: unit-RMS fractal noise around the mean,
/// scaled by `terrain.albedo_variation`, on the n × n grid.
fn albedo_map(recipe: &Recipe, n: usize, origin: f64, cell: f64) -> Vec<f32> {
    /// Wavelength of the largest octave, metres: regolith patches a few metres across.
    const LARGEST_M: f64 = 4.0;
    /// Hurst exponent: rougher than the ground, so fine speckle survives.
    const HURST: f64 = 0.25;
    /// Albedo never drops below this fraction of the mean (no black holes in the regolith).
    const FLOOR: f32 = 0.3;
    let t = &recipe.terrain;
    let mut albedo =
        fractal(recipe, STREAM_ALBEDO, LARGEST_M, HURST, cell).fill_grid(n, origin, cell);
    let (amean, arms) = mean_rms(&albedo, n);
    let (amean, arms) = (amean as f32, arms.max(1e-12) as f32);
    let base = t.albedo as f32;
    let var = t.albedo_variation as f32;
    albedo.par_iter_mut().for_each(|a| {
        *a = base * (1.0 + var * (*a - amean) / arms).max(FLOOR);
    });
    albedo
}

/// Mean and RMS (about the mean) of a grid, summed row by row in a fixed order.
fn mean_rms(v: &[f32], n: usize) -> (f64, f64) {
    let rows: Vec<(f64, f64)> = v
        .par_chunks(n)
        .map(|row| {
            row.iter()
                .fold((0.0, 0.0), |(s, q), &x| (s + f64::from(x), q + f64::from(x) * f64::from(x)))
        })
        .collect();
    let (s, q) = rows.iter().fold((0.0, 0.0), |(s, q), &(a, b)| (s + a, q + b));
    let count = v.len().max(1) as f64;
    let mean = s / count;
    (mean, (q / count - mean * mean).max(0.0).sqrt())
}

/// A draw from the truncated power law with cumulative N(> r) ∝ r^-slope on [lo, hi].
fn power_law(rng: &mut Pcg64, lo: f64, hi: f64, slope: f64) -> f64 {
    let u: f64 = rng.random();
    let (a, b) = (lo.powf(-slope), hi.powf(-slope));
    (a - u * (a - b)).powf(-1.0 / slope).clamp(lo, hi)
}

fn sample_craters(recipe: &Recipe) -> Vec<Crater> {
    let c = &recipe.craters;
    let half = recipe.terrain.size_m / 2.0;
    /// Freshness of a crater is uniform in this range: 1 is fresh (full depth and rim), lower
    /// values are degraded, shallower craters.
    const FRESHNESS_RANGE: (f64, f64) = (0.25, 1.0);
    let mut rng = seeded(recipe, STREAM_CRATERS);
    (0..c.count)
        .map(|_| {
            let radius_m = power_law(&mut rng, c.min_radius_m, c.max_radius_m, c.slope);
            let x_m = rng.random_range(-half..=half);
            let y_m = rng.random_range(-half..=half);
            let fresh = rng.random_range(FRESHNESS_RANGE.0..=FRESHNESS_RANGE.1);
            Crater {
                x_m,
                y_m,
                radius_m,
                depth_m: c.depth_ratio * 2.0 * radius_m * fresh,
                rim_m: c.rim_ratio * 2.0 * radius_m * fresh,
            }
        })
        .collect()
}

/// Bowl-and-rim profile relative to the surroundings at normalised distance q = ρ / R: a
/// parabolic bowl rising to the rim crest at q = 1, then ejecta falling off as q⁻³ to zero at
/// `EJECTA_EXTENT_RADII`.
fn crater_profile(q: f64, depth: f64, rim: f64) -> f64 {
    if q < 1.0 {
        rim - depth * (1.0 - q * q)
    } else {
        let end = EJECTA_EXTENT_RADII.powi(-3);
        (rim * (q.powi(-3) - end) / (1.0 - end)).max(0.0)
    }
}

/// Adds every crater to the rows it touches, in crater order (so each cell's sum is the same
/// however rows are scheduled); fresh craters also brighten their walls and ejecta.
fn stamp_craters(
    craters: &[Crater],
    heights: &mut [f32],
    albedo: &mut [f32],
    n: usize,
    origin: f64,
    cell: f64,
) {
    /// Fresh ejecta and walls are this much brighter than mature regolith (at freshness 1).
    const FRESH_ALBEDO_BOOST: f64 = 0.25;
    heights.par_chunks_mut(n).zip(albedo.par_chunks_mut(n)).enumerate().for_each(
        |(j, (hrow, arow))| {
            let y = origin + j as f64 * cell;
            for c in craters {
                let reach = c.radius_m * EJECTA_EXTENT_RADII;
                if (y - c.y_m).abs() >= reach {
                    continue;
                }
                let lo = (((c.x_m - reach - origin) / cell).floor().max(0.0)) as usize;
                let hi = ((((c.x_m + reach - origin) / cell).ceil()).max(0.0) as usize).min(n - 1);
                let fresh = if c.radius_m > 0.0 { c.rim_m / c.radius_m } else { 0.0 };
                for i in lo..=hi {
                    let x = origin + i as f64 * cell;
                    let q = (x - c.x_m).hypot(y - c.y_m) / c.radius_m;
                    if q >= EJECTA_EXTENT_RADII {
                        continue;
                    }
                    hrow[i] += crater_profile(q, c.depth_m, c.rim_m) as f32;
                    // Brightening fades with distance and scales with freshness (rim / radius).
                    let glow = FRESH_ALBEDO_BOOST
                        * (fresh / 0.08).min(1.0)
                        * (1.0 - q / EJECTA_EXTENT_RADII).powi(2);
                    arow[i] *= 1.0 + glow as f32;
                }
            }
        },
    );
}

/// Radius of the part of the rock above the ground: the ellipsoid's section at ground level.
fn exposed_radius(s: &BoulderShape) -> f64 {
    let mean_axis = 0.5 * (s.a + s.b);
    if s.centre_z >= s.ground_z || s.c <= 0.0 {
        mean_axis
    } else {
        let d = ((s.ground_z - s.centre_z) / s.c).min(1.0);
        mean_axis * (1.0 - d * d).sqrt()
    }
}

fn segment_distance_sq(x: f64, y: f64, a: &Pose2, b: &Pose2) -> f64 {
    let (dx, dy) = (b.x_m - a.x_m, b.y_m - a.y_m);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((x - a.x_m) * dx + (y - a.y_m) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (px, py) = (a.x_m + t * dx, a.y_m + t * dy);
    (x - px).powi(2) + (y - py).powi(2)
}

/// Cell (i, j) containing grid point (gx, gy), clamped so (i + 1, j + 1) exists, with the
/// fractions inside it.
#[inline(always)]
fn cell_of(n: usize, gx: f32, gy: f32) -> (usize, usize, f32, f32) {
    let max = (n - 1) as f32;
    let gx = gx.clamp(0.0, max);
    let gy = gy.clamp(0.0, max);
    let i = (gx as usize).min(n - 2);
    let j = (gy as usize).min(n - 2);
    (i, j, gx - i as f32, gy - j as f32)
}

#[inline(always)]
fn lerp2(a: f32, b: f32, c: f32, d: f32, fx: f32, fy: f32) -> f32 {
    let top = a + (b - a) * fx;
    let bottom = c + (d - c) * fx;
    top + (bottom - top) * fy
}

#[inline(always)]
fn bilinear(v: &[f32], n: usize, gx: f32, gy: f32) -> f32 {
    let (i, j, fx, fy) = cell_of(n, gx, gy);
    let k = j * n + i;
    lerp2(v[k], v[k + 1], v[k + n], v[k + n + 1], fx, fy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crater_profile_is_continuous_at_the_rim_and_ends_at_zero() {
        let (d, r) = (0.4, 0.08);
        // Both sides of q = 1 meet at the rim height (to rounding).
        assert!((crater_profile(1.0 - 1e-9, d, r) - r).abs() < 1e-9);
        assert!((crater_profile(1.0, d, r) - r).abs() < 1e-12);
        assert_eq!(crater_profile(EJECTA_EXTENT_RADII, d, r), 0.0);
        assert!((crater_profile(0.0, d, r) - (r - d)).abs() < 1e-12);
    }

    #[test]
    fn power_law_stays_in_range_and_favours_small() {
        let mut rng = Pcg64::new(1, 2);
        let draws: Vec<f64> = (0..10_000).map(|_| power_law(&mut rng, 0.1, 1.0, 2.0)).collect();
        assert!(draws.iter().all(|&r| (0.1..=1.0).contains(&r)));
        // P(r > 0.2) = (0.2^-2 - 1) / (0.1^-2 - 1) = 24/99 ≈ 0.242; 10 000 draws give a
        // standard error of 0.0043, so ±0.02 is over 4 sigma.
        let frac = draws.iter().filter(|&&r| r > 0.2).count() as f64 / draws.len() as f64;
        assert!((frac - 24.0 / 99.0).abs() < 0.02, "{frac}");
    }
}
