//! The renderer: every pixel's ray, taken from the `pmslam-depth` camera and placed at the
//! rover's pose, is marched through the height field (with max-height pyramids to skip empty
//! space), then shaded with a lunar-Lambert law, the cast-shadow map and the albedo map.
//!
//! Pixels are independent (no reduction crosses pixels), so the output is bit-identical
//! whatever the number of rayon threads.

use image::GrayImage;
use pmslam_depth::Camera;
use rand_distr::{Distribution as _, Normal};
use rand_pcg::Pcg64;
use rayon::prelude::*;

use crate::Error;
use crate::path::Pose2;
use crate::recipe::RenderSection;
use crate::terrain::{PYRAMID_BLOCKS, Terrain};

/// Fine ray-marching step, in grid cells of horizontal travel.
const MARCH_STEP_CELLS: f32 = 0.5;
/// Secant refinements of a bracketed hit.
const SECANT_ITERATIONS: usize = 3;
/// How far past a block boundary the march resumes, metres of ray (beats f32 rounding at the
/// boundary while staying far below a cell).
const BOUNDARY_NUDGE_M: f32 = 1e-5;
/// Grey level of a ray that leaves the terrain without hitting it (the black lunar sky).
const SKY_LEVEL: u8 = 0;
/// `Pcg64` stream tag of sensor noise; each (frame, row) seeds its own generator so noise does
/// not depend on how rows are scheduled.
const STREAM_NOISE: u128 = 0x6e6f_6973_6500_0000_0000_0000_0000_0000; // "noise"

/// A rover pose in 3-D: the planar pose plus the height of the ground it stands on. The rover
/// is level (no roll or pitch), as Direct Depth assumes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoverPose {
    /// The planar pose.
    pub pose: Pose2,
    /// World z of the ground under the rover's reference point, metres.
    pub z_m: f64,
}

/// Renders frames of one terrain through one camera.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: Camera,
    /// Unit ray direction of every pixel in the rover frame, row-major.
    rays_in_rover: Vec<[f32; 3]>,
    camera_in_rover: [f64; 3],
    settings: RenderSection,
    /// Multiplies radiance so level mean-albedo ground in sun maps to `settings.brightness`.
    gain: f32,
    /// Direct radiance of level ground seen at the image centre: the scale of the ambient term.
    flat_direct: f32,
    sun: [f32; 3],
    seed: u64,
}

impl Renderer {
    /// Precomputes every pixel's ray (from `camera.ray_in_rover`) and the exposure.
    pub fn new(camera: Camera, terrain: &Terrain, settings: RenderSection, mean_albedo: f64, seed: u64) -> Result<Self, Error> {
        let [w, h] = camera.image_size_px();
        let mut rays_in_rover = Vec::with_capacity(w as usize * h as usize);
        for v in 0..h {
            for u in 0..w {
                let ray = camera.ray_in_rover(f64::from(u), f64::from(v)).map_err(Error::Camera)?;
                let d = ray.direction_in_rover.into_inner();
                rays_in_rover.push([d.x as f32, d.y as f32, d.z as f32]);
            }
        }
        let c = camera.camera_centre_in_rover();
        let sun = terrain.sun_direction();
        let sun = [sun[0] as f32, sun[1] as f32, sun[2] as f32];
        let lambda = settings.lunar_lambert as f32;
        // Level ground: cos(incidence) = sin(sun elevation), cos(emission) = sin(pitch).
        let mu0 = sun[2];
        let mu = (camera.pitch_rad() as f32).sin().max(0.05);
        let flat_direct = lunar_lambert(mu0, mu, lambda);
        let ambient = settings.ambient as f32;
        let gain = settings.brightness as f32 / (mean_albedo as f32 * flat_direct * (1.0 + ambient)).max(1e-6);
        Ok(Self {
            camera,
            rays_in_rover,
            camera_in_rover: [c.x, c.y, c.z],
            settings,
            gain,
            flat_direct,
            sun,
            seed,
        })
    }

    /// The camera frames are rendered through.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The camera centre and the unit direction of pixel (u, v)'s ray, world frame, for a rover
    /// at `rover`. `None` outside the image.
    pub fn world_ray(&self, rover: &RoverPose, u: u32, v: u32) -> Option<([f64; 3], [f64; 3])> {
        let [w, h] = self.camera.image_size_px();
        if u >= w || v >= h {
            return None;
        }
        let d = self.rays_in_rover[(v * w + u) as usize];
        let (s, c) = rover.pose.yaw_rad.sin_cos();
        let origin = self.camera_origin(rover);
        let (dx, dy, dz) = (f64::from(d[0]), f64::from(d[1]), f64::from(d[2]));
        Some((origin, [c * dx - s * dy, s * dx + c * dy, dz]))
    }

    fn camera_origin(&self, rover: &RoverPose) -> [f64; 3] {
        let [mx, my, mz] = self.camera_in_rover;
        let [x, y] = rover.pose.world_from_rover([mx, my]);
        [x, y, rover.z_m + mz]
    }

    /// The world point where pixel (u, v)'s ray first meets the terrain, if it does.
    pub fn cast(&self, terrain: &Terrain, rover: &RoverPose, u: u32, v: u32) -> Option<[f64; 3]> {
        let (o, d) = self.world_ray(rover, u, v)?;
        let (origin, cell) = terrain.grid_frame();
        let og = [((o[0] - origin) / cell) as f32, ((o[1] - origin) / cell) as f32, o[2] as f32];
        let dg = [(d[0] / cell) as f32, (d[1] / cell) as f32, d[2] as f32];
        let t = f64::from(trace(terrain, og, dg)?);
        Some([o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]])
    }

    /// Renders one 8-bit frame; `frame_index` keys the sensor noise.
    pub fn render(&self, terrain: &Terrain, rover: &RoverPose, frame_index: u64) -> GrayImage {
        let [w, h] = self.camera.image_size_px();
        let mut buf = vec![0u8; w as usize * h as usize];
        let o = self.camera_origin(rover);
        let (origin, cell) = terrain.grid_frame();
        let og = [((o[0] - origin) / cell) as f32, ((o[1] - origin) / cell) as f32, o[2] as f32];
        let (s, c) = rover.pose.yaw_rad.sin_cos();
        let (s, c) = (s as f32, c as f32);
        let inv_cell = (1.0 / cell) as f32;
        let inv_gamma = (1.0 / self.settings.gamma) as f32;
        let noise = Normal::new(0.0f32, self.settings.noise_sigma as f32).ok().filter(|_| self.settings.noise_sigma > 0.0);
        buf.par_chunks_mut(w as usize).enumerate().for_each(|(v, row)| {
            let mut rng = noise.map(|_| {
                Pcg64::new(
                    u128::from(self.seed) ^ STREAM_NOISE,
                    (u128::from(frame_index) << 32) | v as u128,
                )
            });
            for (u, px) in row.iter_mut().enumerate() {
                let d = self.rays_in_rover[v * w as usize + u];
                let dw = [c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]];
                let dg = [dw[0] * inv_cell, dw[1] * inv_cell, dw[2]];
                let mut level = match trace(terrain, og, dg) {
                    Some(t) => {
                        let radiance = self.shade(terrain, [og[0] + t * dg[0], og[1] + t * dg[1]], dw);
                        255.0 * (self.gain * radiance).clamp(0.0, 1.0).powf(inv_gamma)
                    }
                    None => f32::from(SKY_LEVEL),
                };
                if let (Some(rng), Some(dist)) = (rng.as_mut(), noise.as_ref()) {
                    level += dist.sample(rng);
                }
                *px = level.round().clamp(0.0, 255.0) as u8;
            }
        });
        GrayImage::from_raw(w, h, buf).unwrap_or_else(|| GrayImage::new(w, h))
    }

    /// Radiance at a hit (grid coordinates), seen along world direction `d`.
    fn shade(&self, terrain: &Terrain, g: [f32; 2], d: [f32; 3]) -> f32 {
        let cell = terrain.cell_m() as f32;
        // Normal from central differences over one cell either side.
        let hx = terrain.height_grid(g[0] + 1.0, g[1]) - terrain.height_grid(g[0] - 1.0, g[1]);
        let hy = terrain.height_grid(g[0], g[1] + 1.0) - terrain.height_grid(g[0], g[1] - 1.0);
        let n = normalise([-hx / (2.0 * cell), -hy / (2.0 * cell), 1.0]);
        let mu0 = dot(n, self.sun);
        let mu = (-dot(n, d)).max(1e-3);
        let (albedo, lit) = terrain.albedo_lit_grid(g[0], g[1]);
        let direct = if mu0 > 0.0 { lunar_lambert(mu0, mu, self.settings.lunar_lambert as f32) } else { 0.0 };
        albedo * (lit * direct + self.settings.ambient as f32 * self.flat_direct)
    }
}

/// McEwen's lunar-Lambert law: `(1 - L) μ₀ + L · 2μ₀ / (μ₀ + μ)` (Lambert mixed with
/// Lommel-Seeliger), μ₀ and μ the cosines of incidence and emission.
fn lunar_lambert(mu0: f32, mu: f32, lambda: f32) -> f32 {
    (1.0 - lambda) * mu0 + lambda * 2.0 * mu0 / (mu0 + mu).max(1e-6)
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalise(a: [f32; 3]) -> [f32; 3] {
    let n = dot(a, a).sqrt().max(1e-12);
    [a[0] / n, a[1] / n, a[2] / n]
}

/// Distance along the ray (metres) to the first hit with the height field, or `None`.
///
/// `o` and `d` are in grid coordinates: x and y in cells from sample 0 (d per metre of ray),
/// z in metres. The march walks the max-height pyramid: a block whose maximum lies below the
/// ray's lowest point inside it is skipped whole; at the finest level, half-cell steps bracket
/// the crossing and secant steps refine it.
pub(crate) fn trace(terrain: &Terrain, o: [f32; 3], d: [f32; 3]) -> Option<f32> {
    let cells = (terrain.samples_per_side() - 1) as f32;
    let (h_lo, h_hi) = terrain.height_range_m();
    let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
    for axis in 0..2 {
        if d[axis] == 0.0 {
            if o[axis] < 0.0 || o[axis] > cells {
                return None;
            }
        } else {
            let (a, b) = ((0.0 - o[axis]) / d[axis], (cells - o[axis]) / d[axis]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    if d[2] < 0.0 {
        t0 = t0.max((h_hi - o[2]) / d[2]);
        t1 = t1.min((h_lo - o[2]) / d[2]);
    } else if o[2] > h_hi {
        return None;
    } else if d[2] > 0.0 {
        t1 = t1.min((h_hi - o[2]) / d[2]);
    }
    if !(t0 <= t1) {
        return None;
    }
    let f = |t: f32| o[2] + t * d[2] - terrain.height_grid(o[0] + t * d[0], o[1] + t * d[1]);
    let horizontal = d[0].hypot(d[1]);
    let step = MARCH_STEP_CELLS / horizontal.max(d[2].abs() / terrain.cell_m() as f32).max(1e-6);
    let pyramid = terrain.pyramid();
    let top = pyramid.len() - 1;
    let mut level = top;
    let mut t = t0;
    if f(t) <= 0.0 {
        return Some(t);
    }
    while t <= t1 {
        let block = PYRAMID_BLOCKS[level] as f32;
        let (blocks, maxima) = (&pyramid[level].0, &pyramid[level].1);
        let px = o[0] + t * d[0];
        let py = o[1] + t * d[1];
        let last = (*blocks - 1) as f32;
        let bi = (px / block).floor().clamp(0.0, last);
        let bj = (py / block).floor().clamp(0.0, last);
        let exit_along = |axis: usize, b: f32| {
            if d[axis] > 0.0 {
                ((b + 1.0) * block - o[axis]) / d[axis]
            } else if d[axis] < 0.0 {
                (b * block - o[axis]) / d[axis]
            } else {
                f32::INFINITY
            }
        };
        let t_exit = exit_along(0, bi).min(exit_along(1, bj)).min(t1).max(t);
        let z_lowest = (o[2] + t * d[2]).min(o[2] + t_exit * d[2]);
        let max = maxima[bj as usize * *blocks + bi as usize];
        if z_lowest > max {
            t = t_exit + BOUNDARY_NUDGE_M;
            level = (level + 1).min(top);
            continue;
        }
        if level > 0 {
            level -= 1;
            continue;
        }
        // Finest block: bracket the crossing with small steps.
        let (mut ta, mut fa) = (t, f(t));
        if fa <= 0.0 {
            return Some(ta);
        }
        loop {
            let tb = (ta + step).min(t_exit);
            let fb = f(tb);
            if fb <= 0.0 {
                return Some(refine(&f, ta, fa, tb, fb));
            }
            if tb >= t_exit {
                break;
            }
            (ta, fa) = (tb, fb);
        }
        t = t_exit + BOUNDARY_NUDGE_M;
        level = (level + 1).min(top);
    }
    // Descending rays end on the lowest height: they cannot pass below it unseen.
    (d[2] < 0.0 && t1.is_finite() && o[2] + t1 * d[2] <= h_lo + 1e-4).then_some(t1)
}

/// Secant steps inside a bracket `f(ta) > 0 >= f(tb)`.
fn refine(f: &impl Fn(f32) -> f32, mut ta: f32, mut fa: f32, mut tb: f32, mut fb: f32) -> f32 {
    let mut tm = tb;
    for _ in 0..SECANT_ITERATIONS {
        let denom = fa - fb;
        if denom <= 0.0 {
            break;
        }
        tm = ta + (tb - ta) * fa / denom;
        let fm = f(tm);
        if fm > 0.0 {
            (ta, fa) = (tm, fm);
        } else {
            (tb, fb) = (tm, fm);
        }
    }
    tm
}
