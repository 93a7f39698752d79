//! Rendering a recipe into a dataset folder (the format of `pmslam-dataset`, documented in
//! `docs/dataset-format.md`), the render cache, and contact sheets.

use std::fs;
use std::path::{Path, PathBuf};

use image::GrayImage;
use pmslam_dataset::manifest::MANIFEST_FILE;
use pmslam_dataset::{BoulderRecord, DatasetWriter, FileError, Source, TumPose};
use rayon::prelude::*;

use crate::recipe::Recipe;
use crate::{Error, RENDERER_VERSION, Scene};

/// Crater truth, CSV (written beside the dataset's files; not part of the format).
pub const CRATERS_FILE: &str = "craters.csv";
/// The recipe a synthetic dataset was rendered from (canonical TOML).
pub const RECIPE_FILE: &str = "recipe.toml";
/// Header line of the crater CSV.
pub const CRATERS_HEADER: &str = "id,x_m,y_m,radius_m,depth_m,rim_m";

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
    move |source| Error::Io(FileError { path: path.to_path_buf(), source })
}

/// Renders every frame of `scene` and writes a complete dataset folder at `dir` (created;
/// existing files are overwritten) through [`DatasetWriter`]. `progress` is called once per
/// written frame (from any thread). The manifest is written last, so a folder with a manifest
/// is complete.
pub fn write_dataset(scene: &Scene, dir: &Path, progress: &(dyn Fn() + Sync)) -> Result<(), Error> {
    let recipe = scene.recipe();
    let mut writer = DatasetWriter::create(dir, &recipe.name, recipe.camera)?;
    // Frames side by side, each rendered and written by one thread: no synchronisation per
    // frame, so a busy machine's descheduled thread does not stall the others.
    (0..scene.frame_count()).into_par_iter().try_for_each(|i| {
        let frame = scene.render_frame_serial(i)?;
        writer.write_frame(i, &frame)?;
        progress();
        Ok::<(), Error>(())
    })?;

    let paths = scene.paths();
    let mut odometry = Vec::with_capacity(scene.frame_count());
    let mut truth = Vec::with_capacity(scene.frame_count());
    for (i, (cmd, t)) in paths.commanded.iter().zip(&paths.timestamps_s).enumerate() {
        // The command is planar (z = 0); the truth stands on the terrain.
        odometry.push(TumPose::planar(*t, *cmd, 0.0));
        let rover = scene.true_pose(i)?;
        truth.push(TumPose::planar(*t, rover.pose, rover.z_m));
    }
    writer.write_odometry(&odometry)?;
    writer.write_ground_truth(&truth)?;

    let boulders: Vec<BoulderRecord> = scene
        .terrain()
        .boulders()
        .iter()
        .map(|b| BoulderRecord {
            x_m: b.x_m,
            y_m: b.y_m,
            ground_z_m: b.ground_z_m,
            top_z_m: b.top_z_m,
            radius_m: b.radius_m,
        })
        .collect();
    writer.write_boulders(&boulders)?;
    let mut craters = format!("{CRATERS_HEADER}\n");
    for (i, c) in scene.terrain().craters().iter().enumerate() {
        craters.push_str(&format!(
            "{i},{:.6},{:.6},{:.6},{:.6},{:.6}\n",
            c.x_m, c.y_m, c.radius_m, c.depth_m, c.rim_m
        ));
    }
    writer.write_text(CRATERS_FILE, &craters)?;
    writer.write_text(RECIPE_FILE, &recipe.to_canonical_toml()?)?;
    writer.finish(Some(Source {
        generator: format!("pmslam-sim {}", env!("CARGO_PKG_VERSION")),
        recipe_hash: Some(format!("{:016x}", cache_key(recipe)?)),
        renderer_version: Some(RENDERER_VERSION),
        ..Source::default()
    }))?;
    Ok(())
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
            return Err(Error::Io(FileError { path: dir, source: e }));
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
