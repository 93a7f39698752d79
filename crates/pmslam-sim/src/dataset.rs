//! The dataset folder format (documented in `docs/dataset-format.md`) and its writer, the
//! render cache, and contact sheets. The loader lives in the `pmslam` facade
//! (`pmslam::dataset`), which reads the [`Manifest`] defined here.

use std::fs;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use image::GrayImage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::recipe::{CameraSection, Recipe};
use crate::{Error, RENDERER_VERSION, Scene};

/// Name of the manifest inside a dataset folder.
pub const MANIFEST_FILE: &str = "dataset.toml";
/// The `format` value of a manifest.
pub const FORMAT_NAME: &str = "pmslam-dataset";
/// The format version this crate writes and the loader reads.
pub const FORMAT_VERSION: u32 = 1;
/// Digits of a frame's file name: `frames/000042.png`.
pub const FRAME_DIGITS: usize = 6;
/// Default file names inside a dataset folder.
pub const FRAMES_DIR: &str = "frames";
/// Commanded odometry, TUM.
pub const ODOMETRY_FILE: &str = "odometry.tum";
/// True rover poses, TUM.
pub const GROUND_TRUTH_FILE: &str = "groundtruth.tum";
/// Boulder truth, CSV.
pub const BOULDERS_FILE: &str = "boulders.csv";
/// Crater truth, CSV.
pub const CRATERS_FILE: &str = "craters.csv";
/// The recipe a synthetic dataset was rendered from (canonical TOML).
pub const RECIPE_FILE: &str = "recipe.toml";
/// Header line of the boulder CSV.
pub const BOULDERS_HEADER: &str = "id,x_m,y_m,ground_z_m,top_z_m,radius_m";
/// Header line of the crater CSV.
pub const CRATERS_HEADER: &str = "id,x_m,y_m,radius_m,depth_m,rim_m";

/// The manifest, `dataset.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always [`FORMAT_NAME`].
    pub format: String,
    /// [`FORMAT_VERSION`].
    pub version: u32,
    /// A short name.
    pub name: String,
    /// Number of frames; frames are `<frames_dir>/000000.png` … in order.
    pub frame_count: usize,
    /// Folder of the frames, relative to the dataset folder.
    pub frames_dir: String,
    /// Width of every frame, pixels.
    pub width_px: u32,
    /// Height of every frame, pixels.
    pub height_px: u32,
    /// Commanded odometry, TUM, one row per frame (its timestamps are the frames').
    pub odometry: String,
    /// True poses, TUM, one row per frame (optional: real data may have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_truth: Option<String>,
    /// Boulder truth, CSV (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boulders: Option<String>,
    /// The camera, same keys as `[camera]` in `configs/default.toml`.
    pub camera: CameraSection,
    /// Where the data came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<Source>,
}

/// `[source]` of a manifest: provenance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Source {
    /// What produced the folder, e.g. `pmslam-sim` or a converter's name.
    pub generator: String,
    /// The render-cache key (hex) of a synthetic dataset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recipe_hash: Option<String>,
    /// [`RENDERER_VERSION`] of a synthetic dataset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub renderer_version: Option<u32>,
}

impl Manifest {
    /// The path of frame `index` inside the dataset folder `root`.
    pub fn frame_path(&self, root: &Path, index: usize) -> PathBuf {
        root.join(&self.frames_dir).join(frame_file_name(index))
    }
}

/// `000042.png`.
pub fn frame_file_name(index: usize) -> String {
    format!("{index:0width$}.png", width = FRAME_DIGITS)
}

/// A TUM row: `timestamp tx ty tz qx qy qz qw` for a level pose with heading `yaw_rad`.
pub fn tum_row(timestamp_s: f64, position: [f64; 3], yaw_rad: f64) -> String {
    let (s, c) = (yaw_rad / 2.0).sin_cos();
    format!(
        "{timestamp_s:.6} {:.6} {:.6} {:.6} {:.9} {:.9} {:.9} {:.9}",
        position[0], position[1], position[2], 0.0, 0.0, s, c
    )
}

/// FNV-1a, 64 bit: a stable (not cryptographic) hash for cache keys.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The render-cache key of a recipe: its canonical TOML and the renderer version.
pub fn cache_key(recipe: &Recipe) -> Result<u64, Error> {
    let canonical = recipe.to_canonical_toml()?;
    Ok(fnv1a64(format!("{canonical}\nrenderer_version = {RENDERER_VERSION}\n").as_bytes()))
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}

fn write_text(path: &Path, text: &str) -> Result<(), Error> {
    let file = fs::File::create(path).map_err(io(path))?;
    let mut w = BufWriter::new(file);
    w.write_all(text.as_bytes()).map_err(io(path))?;
    w.flush().map_err(io(path))
}

/// Writes a PNG (8-bit grey).
pub fn save_png(image: &GrayImage, path: &Path) -> Result<(), Error> {
    image.save_with_format(path, image::ImageFormat::Png).map_err(|e| match e {
        image::ImageError::IoError(source) => Error::Io { path: path.to_path_buf(), source },
        other => Error::Image { path: path.to_path_buf(), message: other.to_string() },
    })
}

/// Renders every frame of `scene` and writes a complete dataset folder at `dir` (created;
/// existing files are overwritten). `progress` is called once per written frame (from any
/// thread). The manifest is written last, so a folder with a
/// manifest is complete.
pub fn write_dataset(scene: &Scene, dir: &Path, progress: &(dyn Fn() + Sync)) -> Result<(), Error> {
    let recipe = scene.recipe();
    let frames_dir = dir.join(FRAMES_DIR);
    fs::create_dir_all(&frames_dir).map_err(io(&frames_dir))?;
    // Frames side by side, each rendered and written by one thread: no synchronisation per
    // frame, so a busy machine's descheduled thread does not stall the others.
    (0..scene.frame_count()).into_par_iter().try_for_each(|i| {
        let frame = scene.render_frame_serial(i)?;
        save_png(&frame, &frames_dir.join(frame_file_name(i)))?;
        progress();
        Ok::<(), Error>(())
    })?;

    let paths = scene.paths();
    let mut odometry = String::from(
        "# commanded odometry (planned path, planar: z = 0): timestamp tx ty tz qx qy qz qw\n",
    );
    let mut truth =
        String::from("# true rover pose on the terrain: timestamp tx ty tz qx qy qz qw\n");
    for (i, (cmd, t)) in paths.commanded.iter().zip(&paths.timestamps_s).enumerate() {
        odometry.push_str(&tum_row(*t, [cmd.x_m, cmd.y_m, 0.0], cmd.yaw_rad));
        odometry.push('\n');
        let rover = scene.true_pose(i)?;
        truth.push_str(&tum_row(
            *t,
            [rover.pose.x_m, rover.pose.y_m, rover.z_m],
            rover.pose.yaw_rad,
        ));
        truth.push('\n');
    }
    write_text(&dir.join(ODOMETRY_FILE), &odometry)?;
    write_text(&dir.join(GROUND_TRUTH_FILE), &truth)?;

    let mut boulders = format!("{BOULDERS_HEADER}\n");
    for (i, b) in scene.terrain().boulders().iter().enumerate() {
        boulders.push_str(&format!(
            "{i},{:.6},{:.6},{:.6},{:.6},{:.6}\n",
            b.x_m, b.y_m, b.ground_z_m, b.top_z_m, b.radius_m
        ));
    }
    write_text(&dir.join(BOULDERS_FILE), &boulders)?;
    let mut craters = format!("{CRATERS_HEADER}\n");
    for (i, c) in scene.terrain().craters().iter().enumerate() {
        craters.push_str(&format!(
            "{i},{:.6},{:.6},{:.6},{:.6},{:.6}\n",
            c.x_m, c.y_m, c.radius_m, c.depth_m, c.rim_m
        ));
    }
    write_text(&dir.join(CRATERS_FILE), &craters)?;
    write_text(&dir.join(RECIPE_FILE), &recipe.to_canonical_toml()?)?;

    let manifest = Manifest {
        format: FORMAT_NAME.into(),
        version: FORMAT_VERSION,
        name: recipe.name.clone(),
        frame_count: scene.frame_count(),
        frames_dir: FRAMES_DIR.into(),
        width_px: recipe.camera.width_px,
        height_px: recipe.camera.height_px,
        odometry: ODOMETRY_FILE.into(),
        ground_truth: Some(GROUND_TRUTH_FILE.into()),
        boulders: Some(BOULDERS_FILE.into()),
        camera: recipe.camera,
        source: Some(Source {
            generator: format!("pmslam-sim {}", env!("CARGO_PKG_VERSION")),
            recipe_hash: Some(format!("{:016x}", cache_key(recipe)?)),
            renderer_version: Some(RENDERER_VERSION),
        }),
    };
    let text = toml::to_string(&manifest)
        .map_err(|e| Error::Parse { origin: MANIFEST_FILE.into(), message: e.to_string() })?;
    write_text(
        &dir.join(MANIFEST_FILE),
        &format!("# pmslam dataset: see docs/dataset-format.md\n{text}"),
    )
}

/// The cache folder a recipe renders into: `<cache_root>/pmslam-sim/<name>-<key>`.
pub fn cache_dir(recipe: &Recipe, cache_root: &Path) -> Result<PathBuf, Error> {
    let name: String = recipe
        .name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
        .collect();
    Ok(cache_root.join("pmslam-sim").join(format!("{name}-{:016x}", cache_key(recipe)?)))
}

/// Renders the recipe at `recipe_path` into the cache under `cache_root` unless a complete
/// rendering of the same recipe (and renderer version) is already there; returns the dataset
/// folder. `recipe_path` may be the recipe file or a folder holding `recipe.toml`.
pub fn ensure_rendered(recipe_path: &Path, cache_root: &Path) -> Result<PathBuf, Error> {
    ensure_rendered_with_progress(recipe_path, cache_root, false, &|_, _| {})
}

/// [`ensure_rendered`] with a progress callback `(frames done, total)` and `force` to render
/// again even if the cache holds the dataset.
pub fn ensure_rendered_with_progress(
    recipe_path: &Path,
    cache_root: &Path,
    force: bool,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<PathBuf, Error> {
    let file = if recipe_path.is_dir() {
        recipe_path.join(RECIPE_FILE)
    } else {
        recipe_path.to_path_buf()
    };
    let recipe = Recipe::from_path(&file)?;
    let dir = cache_dir(&recipe, cache_root)?;
    if !force && dir.join(MANIFEST_FILE).is_file() {
        return Ok(dir);
    }
    let parent = dir.parent().map(Path::to_path_buf).unwrap_or_else(|| cache_root.to_path_buf());
    fs::create_dir_all(&parent).map_err(io(&parent))?;
    // Render into a private folder and rename it into place, so a crash or a concurrent run
    // never leaves a half-written dataset where the cache looks.
    let tmp = parent.join(format!(
        ".tmp-{}-{}",
        std::process::id(),
        dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
    ));
    if tmp.exists() {
        fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
    }
    let scene = Scene::build(recipe)?;
    let total = scene.frame_count();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = || {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(n, total);
    };
    write_dataset(&scene, &tmp, &tick)?;
    if dir.exists() {
        fs::remove_dir_all(&dir).map_err(io(&dir))?;
    }
    if let Err(e) = fs::rename(&tmp, &dir) {
        // Another process may have finished the same recipe first: its copy is identical.
        if dir.join(MANIFEST_FILE).is_file() {
            let _ = fs::remove_dir_all(&tmp);
        } else {
            return Err(Error::Io { path: dir, source: e });
        }
    }
    Ok(dir)
}

/// Tiles frames, each shrunk by an integer `factor` (box filter), into a grid `columns` wide
/// with a `gap_px` black border.
pub fn contact_sheet(frames: &[GrayImage], columns: usize, factor: u32, gap_px: u32) -> GrayImage {
    let factor = factor.max(1);
    let columns = columns.max(1);
    let small: Vec<GrayImage> = frames.iter().map(|f| shrink(f, factor)).collect();
    let (cw, ch) = small.iter().fold((0, 0), |(w, h), s| (w.max(s.width()), h.max(s.height())));
    let rows = small.len().div_ceil(columns) as u32;
    let cols = columns.min(small.len().max(1)) as u32;
    let mut sheet = GrayImage::new(cols * (cw + gap_px) + gap_px, rows * (ch + gap_px) + gap_px);
    for (k, s) in small.iter().enumerate() {
        let (c, r) = ((k % columns) as u32, (k / columns) as u32);
        let (x0, y0) = (gap_px + c * (cw + gap_px), gap_px + r * (ch + gap_px));
        for (x, y, p) in s.enumerate_pixels() {
            sheet.put_pixel(x0 + x, y0 + y, *p);
        }
    }
    sheet
}

fn shrink(image: &GrayImage, factor: u32) -> GrayImage {
    let (w, h) = (image.width() / factor, image.height() / factor);
    let area = factor * factor;
    GrayImage::from_fn(w.max(1), h.max(1), |x, y| {
        let mut sum = 0u32;
        for dy in 0..factor {
            for dx in 0..factor {
                let (sx, sy) = (
                    (x * factor + dx).min(image.width().saturating_sub(1)),
                    (y * factor + dy).min(image.height().saturating_sub(1)),
                );
                sum += u32::from(image.get_pixel(sx, sy).0[0]);
            }
        }
        image::Luma([((sum + area / 2) / area) as u8])
    })
}
