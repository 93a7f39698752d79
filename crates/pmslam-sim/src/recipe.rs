//! The scene recipe: a seeded TOML description of a terrain, its sun, the camera and the path.
//!
//! Every section rejects unknown keys and every value is range-checked by
//! [`Recipe::validate`]; an error names the key path (`boulders.max_radius_m`) and the bad value.
//! See `fixtures/circle/recipe.toml` for a commented example.

use std::path::Path;

use pmslam_dataset::toml_file::Document;
use pmslam_depth::Camera;
use serde::{Deserialize, Serialize};

use crate::Error;

/// A whole scene recipe, as read from TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recipe {
    /// A short name for the scene; it names the cache folder.
    pub name: String,
    /// The one seed every random choice derives from (each component takes its own `Pcg64`
    /// stream of this seed, so adding boulders does not move the craters).
    pub seed: u64,
    /// The fractal ground and its albedo.
    pub terrain: TerrainSection,
    /// Craters: count, size-frequency law, bowl-and-rim profile.
    pub craters: CraterSection,
    /// Boulders: count, size distribution, burial, irregularity.
    pub boulders: BoulderSection,
    /// The sun's direction.
    pub sun: SunSection,
    /// The camera (the `[camera]` keys of a run configuration), validated on reading; it
    /// becomes the rendered dataset's camera.
    pub camera: Camera,
    /// The rover's path and its wheel slip.
    pub path: PathSection,
    /// Exposure and sensor noise.
    #[serde(default)]
    pub render: RenderSection,
}

/// `[terrain]`: a square height field centred on the world origin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerrainSection {
    /// Side of the square terrain, metres (x east, y north, centred on the origin).
    pub size_m: f64,
    /// Grid spacing of the height field, metres.
    pub cell_m: f64,
    /// RMS height of the fractal ground, metres: the inverse of PANGU's "levelness"
    /// (0 gives a level plane before craters and boulders).
    pub roughness_m: f64,
    /// Hurst exponent in (0, 1]: how fast relief shrinks with scale (1 smooth, 0.3 rugged).
    pub hurst: f64,
    /// Wavelength of the largest fractal octave, metres.
    pub largest_scale_m: f64,
    /// Mean (normal) albedo of the regolith, in (0, 1].
    pub albedo: f64,
    /// Relative albedo variation (patches and speckle), in [0, 1).
    pub albedo_variation: f64,
}

/// `[craters]`: bowl-shaped craters with raised rims, radii from a truncated power law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CraterSection {
    /// Number of craters whose centres fall on the terrain.
    pub count: usize,
    /// Smallest crater radius, metres.
    pub min_radius_m: f64,
    /// Largest crater radius, metres.
    pub max_radius_m: f64,
    /// Cumulative size-frequency slope `b`: N(> r) ∝ r^-b (about 2 for small lunar craters).
    pub slope: f64,
    /// Depth of a fresh crater as a fraction of its diameter (about 0.2 on the Moon).
    pub depth_ratio: f64,
    /// Rim height of a fresh crater as a fraction of its diameter (about 0.04).
    pub rim_ratio: f64,
}

/// `[boulders]`: irregular, partly buried rocks, radii from a truncated power law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoulderSection {
    /// Number of boulders (placed without overlap, away from the commanded path).
    pub count: usize,
    /// Smallest boulder radius (half the width of its ellipsoid), metres.
    pub min_radius_m: f64,
    /// Largest boulder radius, metres.
    pub max_radius_m: f64,
    /// Cumulative size-frequency slope: N(> r) ∝ r^-slope.
    pub slope: f64,
    /// Height of the whole (unburied) rock as a fraction of its width, in (0, 2].
    pub height_ratio: f64,
    /// Smallest buried fraction of the rock's height, in [0, 1).
    pub burial_min: f64,
    /// Largest buried fraction of the rock's height, in [burial_min, 1).
    pub burial_max: f64,
    /// Irregularity of the outline and facets, in [0, 1) (0: a smooth ellipsoid).
    pub irregularity: f64,
    /// Albedo of rock relative to regolith.
    pub albedo_factor: f64,
    /// No boulder closer than this to the commanded path (the rover drives around rocks), metres.
    pub path_clearance_m: f64,
}

/// `[sun]`: the direction the light comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SunSection {
    /// Compass azimuth of the sun, degrees clockwise from north (90 = east).
    pub azimuth_deg: f64,
    /// Elevation of the sun above the horizon, degrees, in (0, 90].
    pub elevation_deg: f64,
}

/// The shape of a commanded path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PathKind {
    /// A full circle, counter-clockwise, starting at its southernmost point heading east.
    Circle,
    /// A straight line starting at the centre, heading `heading_deg`.
    Line,
    /// A lemniscate of Gerono through the centre, lobes `radius_m` wide, first lobe eastward.
    FigureEight,
}

/// `[path]`: the commanded path and the wheel slip that bends the true one away from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSection {
    /// `"circle"`, `"line"` or `"figure_eight"`.
    pub kind: PathKind,
    /// Number of frames (the paper: 145).
    pub frames: usize,
    /// Time between frames, seconds.
    pub period_s: f64,
    /// Circle radius, or the half-width of each figure-of-eight lobe, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_m: Option<f64>,
    /// Length of a line, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_m: Option<f64>,
    /// Heading of a line, degrees counter-clockwise from east.
    #[serde(default)]
    pub heading_deg: f64,
    /// East coordinate of the path's centre (circle, figure of eight) or start (line), metres.
    #[serde(default)]
    pub centre_x_m: f64,
    /// North coordinate of the path's centre or start, metres.
    #[serde(default)]
    pub centre_y_m: f64,
    /// Mean longitudinal wheel slip: the true step is `(1 - slip)` times the commanded one.
    pub slip_mean: f64,
    /// Standard deviation of the per-step slip.
    pub slip_sigma: f64,
    /// Standard deviation of the per-step heading error, degrees.
    pub heading_sigma_deg: f64,
    /// Standard deviation of the per-step sideways drift as a fraction of the step.
    #[serde(default)]
    pub lateral_sigma: f64,
}

/// `[render]`: exposure and sensor noise (all optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSection {
    /// Grey level (0..1, before gamma) of level, mean-albedo ground in full sun.
    pub brightness: f64,
    /// Fraction of the direct light that still reaches shadows (scattered from lit terrain).
    pub ambient: f64,
    /// Lunar-Lambert weight `L`: 0 is Lambert, 1 is pure Lommel-Seeliger.
    pub lunar_lambert: f64,
    /// Display gamma applied before quantising to 8 bits.
    pub gamma: f64,
    /// Standard deviation of additive Gaussian sensor noise, in 8-bit grey levels (0: none).
    pub noise_sigma: f64,
}

impl Default for RenderSection {
    fn default() -> Self {
        Self { brightness: 0.42, ambient: 0.04, lunar_lambert: 0.7, gamma: 1.6, noise_sigma: 0.0 }
    }
}

/// Image sizes the renderer accepts (a frame buffer of at most 4096x4096).
pub const MAX_IMAGE_SIDE_PX: u32 = 4096;
/// Largest height-field grid side the generator accepts (samples), about 1 GB of maps.
pub const MAX_GRID_SIDE: usize = 16_384;
/// Largest number of frames in a path.
pub const MAX_FRAMES: usize = 1_000_000;
/// Boulders may cover at most this fraction of the terrain (by their largest footprint).
pub const MAX_BOULDER_COVER: f64 = 0.3;

impl Recipe {
    /// Parses and validates a recipe from TOML text.
    ///
    /// `origin` names the source in errors (a file name or `"<string>"`): every error is
    /// located, `origin:line:column: key.path: message`.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, Error> {
        let doc = Document::parse(text, origin)?;
        let recipe: Recipe = doc.deserialize()?;
        recipe.validate().map_err(|e| match e {
            Error::Invalid { key, message } => Error::Toml(doc.error_at(&key, &message)),
            other => other,
        })?;
        Ok(recipe)
    }

    /// Reads, parses and validates a recipe file.
    pub fn from_path(path: &Path) -> Result<Self, Error> {
        let text = pmslam_dataset::read_text(path)?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The recipe as canonical TOML (no comments, fixed key order): what the cache key hashes.
    pub fn to_canonical_toml(&self) -> Result<String, Error> {
        toml::to_string(self)
            .map_err(|e| Error::Serialize { what: "recipe".into(), message: e.to_string() })
    }

    /// Checks every range, then that boulders fit and the path (commanded and true) keeps the
    /// camera's view on the terrain.
    pub fn validate(&self) -> Result<(), Error> {
        let t = &self.terrain;
        positive("terrain.size_m", t.size_m)?;
        positive("terrain.cell_m", t.cell_m)?;
        let side = t.size_m / t.cell_m;
        if !(2.0..=MAX_GRID_SIDE as f64).contains(&side) {
            return invalid(
                "terrain.cell_m",
                format!(
                    "gives a {side:.0}-sample grid side for terrain.size_m = {}; \
                     the grid side must lie in [2, {MAX_GRID_SIDE}]",
                    t.size_m
                ),
            );
        }
        non_negative("terrain.roughness_m", t.roughness_m)?;
        in_range("terrain.hurst", t.hurst, 0.0, 1.0, false, true)?;
        positive("terrain.largest_scale_m", t.largest_scale_m)?;
        in_range("terrain.albedo", t.albedo, 0.0, 1.0, false, true)?;
        in_range("terrain.albedo_variation", t.albedo_variation, 0.0, 1.0, true, false)?;

        let c = &self.craters;
        power_law_sizes("craters", c.min_radius_m, c.max_radius_m, c.slope)?;
        in_range("craters.depth_ratio", c.depth_ratio, 0.0, 1.0, true, true)?;
        in_range("craters.rim_ratio", c.rim_ratio, 0.0, 0.5, true, true)?;
        at_most("craters.count", c.count, 1_000_000)?;

        let b = &self.boulders;
        at_most("boulders.count", b.count, 1_000_000)?;
        power_law_sizes("boulders", b.min_radius_m, b.max_radius_m, b.slope)?;
        in_range("boulders.height_ratio", b.height_ratio, 0.0, 2.0, false, true)?;
        in_range("boulders.burial_min", b.burial_min, 0.0, 1.0, true, false)?;
        in_range("boulders.burial_max", b.burial_max, 0.0, 1.0, true, false)?;
        ordered("boulders.burial_min", b.burial_min, "boulders.burial_max", b.burial_max)?;
        in_range("boulders.irregularity", b.irregularity, 0.0, 1.0, true, false)?;
        positive("boulders.albedo_factor", b.albedo_factor)?;
        non_negative("boulders.path_clearance_m", b.path_clearance_m)?;
        // "More boulders than fit": by their expected footprint (mean r² of the power law),
        // boulders may cover at most MAX_BOULDER_COVER of the terrain; rejection sampling of
        // non-overlapping rocks gets slow and then fails well before packing limits.
        let cover = b.count as f64
            * std::f64::consts::PI
            * mean_square_radius(b.min_radius_m, b.max_radius_m, b.slope)
            / (t.size_m * t.size_m);
        if cover > MAX_BOULDER_COVER {
            return invalid(
                "boulders.count",
                format!(
                    "{} boulders of radius {} to {} m would cover {:.0}% of a {} m terrain; \
                     at most {:.0}% fit",
                    b.count,
                    b.min_radius_m,
                    b.max_radius_m,
                    100.0 * cover,
                    t.size_m,
                    100.0 * MAX_BOULDER_COVER
                ),
            );
        }

        let s = &self.sun;
        finite("sun.azimuth_deg", s.azimuth_deg)?;
        if !(s.elevation_deg > 0.0 && s.elevation_deg <= 90.0) {
            return invalid(
                "sun.elevation_deg",
                format!(
                    "the sun must be above the horizon: expected (0, 90], found {}",
                    s.elevation_deg
                ),
            );
        }

        validate_camera(&self.camera)?;

        let r = &self.render;
        in_range("render.brightness", r.brightness, 0.0, 1.0, false, true)?;
        in_range("render.ambient", r.ambient, 0.0, 1.0, true, true)?;
        in_range("render.lunar_lambert", r.lunar_lambert, 0.0, 1.0, true, true)?;
        in_range("render.gamma", r.gamma, 0.2, 5.0, true, true)?;
        non_negative("render.noise_sigma", r.noise_sigma)?;

        let p = &self.path;
        if p.frames == 0 || p.frames > MAX_FRAMES {
            return invalid(
                "path.frames",
                format!("expected 1..={MAX_FRAMES}, found {}", p.frames),
            );
        }
        positive("path.period_s", p.period_s)?;
        finite("path.heading_deg", p.heading_deg)?;
        finite("path.centre_x_m", p.centre_x_m)?;
        finite("path.centre_y_m", p.centre_y_m)?;
        in_range("path.slip_mean", p.slip_mean, -0.5, 0.9, true, true)?;
        non_negative("path.slip_sigma", p.slip_sigma)?;
        non_negative("path.heading_sigma_deg", p.heading_sigma_deg)?;
        non_negative("path.lateral_sigma", p.lateral_sigma)?;
        match p.kind {
            PathKind::Circle | PathKind::FigureEight => {
                positive(
                    "path.radius_m",
                    p.radius_m.ok_or_else(|| missing_for("path.radius_m", p.kind))?,
                )?;
            }
            PathKind::Line => {
                positive(
                    "path.length_m",
                    p.length_m.ok_or_else(|| missing_for("path.length_m", p.kind))?,
                )?;
            }
        }
        let paths = crate::path::Paths::from_recipe(self)?;
        paths.check_on_terrain(self)?;
        Ok(())
    }
}

/// The renderer's checks of a camera (the camera crate validated its ranges already): a
/// frame size it renders. A camera that sees the horizon is fine: rays that never meet the
/// terrain (above the horizon, or past the terrain's edge) show the sky, black.
pub fn validate_camera(camera: &Camera) -> Result<(), Error> {
    let cam = camera.params();
    for (key, v) in [("camera.width_px", cam.width_px), ("camera.height_px", cam.height_px)] {
        if !(2..=MAX_IMAGE_SIDE_PX).contains(&v) {
            return invalid(key, format!("expected 2..={MAX_IMAGE_SIDE_PX}, found {v}"));
        }
    }
    Ok(())
}

/// E[r²] of the truncated power law with cumulative N(> r) ∝ r^-b on [lo, hi].
fn mean_square_radius(lo: f64, hi: f64, b: f64) -> f64 {
    let z = lo.powf(-b) - hi.powf(-b);
    if z <= 0.0 {
        return lo * lo;
    }
    let integral = if (b - 2.0).abs() < 1e-9 {
        (hi / lo).ln()
    } else {
        (hi.powf(2.0 - b) - lo.powf(2.0 - b)) / (2.0 - b)
    };
    b * integral / z
}

/// The checks of a power-law size distribution (`craters`, `boulders`): positive radii in
/// order and a positive slope, under `section`'s keys.
fn power_law_sizes(
    section: &str,
    min_radius_m: f64,
    max_radius_m: f64,
    slope: f64,
) -> Result<(), Error> {
    let (min_key, max_key) = (format!("{section}.min_radius_m"), format!("{section}.max_radius_m"));
    positive(&min_key, min_radius_m)?;
    positive(&max_key, max_radius_m)?;
    ordered(&min_key, min_radius_m, &max_key, max_radius_m)?;
    positive(&format!("{section}.slope"), slope)
}

fn missing_for(key: &str, kind: PathKind) -> Error {
    Error::Invalid { key: key.into(), message: format!("required for path.kind = {kind:?}") }
}

pub(crate) fn invalid<T>(key: &str, message: String) -> Result<T, Error> {
    Err(Error::Invalid { key: key.into(), message })
}

fn finite(key: &str, v: f64) -> Result<(), Error> {
    if v.is_finite() { Ok(()) } else { invalid(key, format!("must be finite, found {v}")) }
}

fn positive(key: &str, v: f64) -> Result<(), Error> {
    if v.is_finite() && v > 0.0 { Ok(()) } else { invalid(key, format!("must be > 0, found {v}")) }
}

fn non_negative(key: &str, v: f64) -> Result<(), Error> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        invalid(key, format!("must be >= 0, found {v}"))
    }
}

fn at_most(key: &str, v: usize, max: usize) -> Result<(), Error> {
    if v <= max { Ok(()) } else { invalid(key, format!("must be <= {max}, found {v}")) }
}

fn ordered(lo_key: &str, lo: f64, hi_key: &str, hi: f64) -> Result<(), Error> {
    if lo <= hi {
        Ok(())
    } else {
        invalid(hi_key, format!("must be >= {lo_key} = {lo}, found {hi}"))
    }
}

fn in_range(
    key: &str,
    v: f64,
    lo: f64,
    hi: f64,
    lo_closed: bool,
    hi_closed: bool,
) -> Result<(), Error> {
    let above = if lo_closed { v >= lo } else { v > lo };
    let below = if hi_closed { v <= hi } else { v < hi };
    if v.is_finite() && above && below {
        Ok(())
    } else {
        let (l, r) = (if lo_closed { '[' } else { '(' }, if hi_closed { ']' } else { ')' });
        invalid(key, format!("expected {l}{lo}, {hi}{r}, found {v}"))
    }
}

/// A tiny, fast recipe (6 m of terrain at 4 cm, a 64x64 camera 1 m up, three frames on a line)
/// for examples and tests.
pub const EXAMPLE_TINY: &str = r#"
name = "tiny"
seed = 7

[terrain]
size_m = 6.0
cell_m = 0.04
roughness_m = 0.02
hurst = 0.8
largest_scale_m = 3.0
albedo = 0.12
albedo_variation = 0.2

[craters]
count = 4
min_radius_m = 0.2
max_radius_m = 0.8
slope = 2.0
depth_ratio = 0.2
rim_ratio = 0.04

[boulders]
count = 12
min_radius_m = 0.05
max_radius_m = 0.2
slope = 2.5
height_ratio = 0.7
burial_min = 0.2
burial_max = 0.5
irregularity = 0.3
albedo_factor = 1.3
path_clearance_m = 0.2

[sun]
azimuth_deg = 120.0
elevation_deg = 25.0

[camera]
height_m = 1.0
pitch_deg = 45.0
hfov_deg = 30.0
vfov_deg = 30.0
width_px = 64
height_px = 64
mount_x_m = 0.0
mount_y_m = 0.0

[path]
kind = "line"
frames = 3
period_s = 0.5
length_m = 0.5
centre_x_m = -1.5
slip_mean = 0.03
slip_sigma = 0.02
heading_sigma_deg = 0.2
"#;
