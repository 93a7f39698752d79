//! A stand-in for PANGU: procedural planetary scenes, rover paths with wheel slip,
//! deterministic rendering through the `pmslam-depth` camera, and dataset folders.
//!
//! Start from a [`Recipe`] (a seeded TOML scene description, see `fixtures/circle/recipe.toml`),
//! build a [`Scene`] from it (terrain, commanded and true paths, renderer), then render frames
//! or write a whole dataset folder ([`dataset::write_dataset`]; the format is documented in
//! `docs/dataset-format.md`). [`dataset::ensure_rendered`] renders a recipe once into a cache
//! keyed by the recipe's hash and the [`RENDERER_VERSION`].
//!
//! ```
//! use pmslam_sim::{Recipe, Scene};
//!
//! // A tiny scene: 6 m of terrain at 4 cm, a 64x64 camera, a 3-frame line.
//! let recipe = Recipe::from_toml_str(pmslam_sim::recipe::EXAMPLE_TINY, "example")?;
//! let scene = Scene::build(recipe)?;
//! assert_eq!(scene.frame_count(), 3);
//! let frame = scene.render_frame(0)?;
//! assert_eq!(frame.dimensions(), (64, 64));
//! // The same recipe renders the same bytes.
//! assert_eq!(frame, scene.render_frame(0)?);
//! # Ok::<(), pmslam_sim::Error>(())
//! ```
//!
//! Conventions: world x east, y north, z up; rover x forward, y left, z up; pixels are
//! OpenCV's (u column, v row, (0, 0) the centre of the top-left pixel), as in `pmslam-depth`.
//! Randomness is `rand_pcg::Pcg64`, seeded from the recipe's `seed` with one stream per
//! component (ground, albedo, craters, boulders, slip, sensor noise per frame and row), so the
//! same recipe gives the same bytes on the same machine whatever the thread count.
#![deny(missing_docs)]

use std::path::PathBuf;

use image::GrayImage;
use pmslam_depth::{Camera, DepthError};

pub mod dataset;
mod noise;
pub mod path;
pub mod recipe;
pub mod render;
pub mod terrain;

pub use path::{Paths, Pose2};
pub use recipe::Recipe;
pub use render::{Renderer, RoverPose};
pub use terrain::{Boulder, Crater, Terrain};

/// Bumped whenever the renderer's output for a recipe changes; part of the cache key.
pub const RENDERER_VERSION: u32 = 2;

/// Everything that can go wrong in `pmslam-sim`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Text that is not valid TOML (or could not be serialised).
    #[error("{origin}: {message}")]
    Parse {
        /// Where the text came from.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// A recipe key with a bad or missing value.
    #[error("{key}: {message}")]
    Invalid {
        /// The key path, e.g. `boulders.max_radius_m`.
        key: String,
        /// What is wrong, with the value found.
        message: String,
    },
    /// The camera crate rejected the `[camera]` section.
    #[error("{0}")]
    Camera(#[from] DepthError),
    /// A frame index past the end of the path.
    #[error("frame {index}: the path has {count} frames")]
    FrameIndex {
        /// The index asked for.
        index: usize,
        /// The number of frames.
        count: usize,
    },
    /// A PNG could not be encoded or decoded.
    #[error("{}: {message}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// The codec's message.
        message: String,
    },
}

/// A built scene: the recipe, its paths, its terrain and a renderer for its camera.
#[derive(Debug, Clone)]
pub struct Scene {
    recipe: Recipe,
    paths: Paths,
    terrain: Terrain,
    renderer: Renderer,
}

impl Scene {
    /// Validates the recipe and builds everything (the terrain takes most of the time: about
    /// a second of one core for the 26 m, 1.5 cm circle terrain).
    pub fn build(recipe: Recipe) -> Result<Self, Error> {
        Self::build_inner(recipe, None)
    }

    pub(crate) fn build_inner(
        recipe: Recipe,
        leave_out_boulder: Option<usize>,
    ) -> Result<Self, Error> {
        recipe.validate()?;
        let paths = Paths::from_recipe(&recipe)?;
        let terrain = Terrain::generate_inner(&recipe, &paths.commanded, leave_out_boulder)?;
        let camera = Camera::new(recipe.camera)?;
        let renderer = Renderer::new(
            camera,
            &terrain,
            recipe.render.clone(),
            recipe.terrain.albedo,
            recipe.seed,
        )?;
        Ok(Self { recipe, paths, terrain, renderer })
    }

    /// The recipe the scene was built from.
    pub fn recipe(&self) -> &Recipe {
        &self.recipe
    }

    /// Commanded and true paths with timestamps.
    pub fn paths(&self) -> &Paths {
        &self.paths
    }

    /// The terrain (heights, boulders, craters).
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    /// The renderer (and through it the camera).
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// Number of frames on the path.
    pub fn frame_count(&self) -> usize {
        self.paths.truth.len()
    }

    /// The true 3-D rover pose of frame `index`: the true planar pose standing on the terrain.
    pub fn true_pose(&self, index: usize) -> Result<RoverPose, Error> {
        let pose = *self
            .paths
            .truth
            .get(index)
            .ok_or(Error::FrameIndex { index, count: self.frame_count() })?;
        Ok(RoverPose { pose, z_m: self.terrain.rover_ground_z(pose.x_m, pose.y_m) })
    }

    /// Renders frame `index` from its true pose (its columns in parallel).
    pub fn render_frame(&self, index: usize) -> Result<GrayImage, Error> {
        let rover = self.true_pose(index)?;
        Ok(self.renderer.render(&self.terrain, &rover, index as u64))
    }

    /// [`Scene::render_frame`] on the calling thread only; the same bytes.
    pub fn render_frame_serial(&self, index: usize) -> Result<GrayImage, Error> {
        let rover = self.true_pose(index)?;
        Ok(self.renderer.render_serial(&self.terrain, &rover, index as u64))
    }
}
