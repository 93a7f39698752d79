//! `pmslam import`: real rover datasets converted into the dataset format, each from its
//! published layout (`docs/dataset-format.md` has a section per importer: what is read, what
//! is made, what is assumed).
//!
//! - [`ImportKind::Folder`], a plain folder (`images/`, `odometry.tum`, optional
//!   `groundtruth.tum`, `camera.toml`);
//! - [`ImportKind::Devon`], the Devon Island rover navigation dataset;
//! - [`ImportKind::Katwijk`], ESA's Katwijk beach dataset;
//! - [`ImportKind::Madmax`], MADMAX.
//!
//! The frames are read where they are: the manifest's `frame_list` names them
//! (`frames.txt`), unless [`ImportOptions::copy_frames`] asks for PNG copies. The odometry is
//! one row per frame, at the frames' times (resampled, or made where a dataset has none); the
//! ground truth likewise. Where a detail of a layout is uncertain the reader checks it and
//! fails with a message naming the file (and line) and what it expected.
//!
//! ```no_run
//! use pmslam_dataset::import::{ImportKind, ImportOptions, import};
//!
//! let options = ImportOptions { camera: Some("devon-camera.toml".into()), ..ImportOptions::default() };
//! let dataset = import(ImportKind::Devon, "devon-island".as_ref(), "devon-s00".as_ref(), &options)?;
//! println!("{} frames", dataset.len());
//! # Ok::<(), pmslam_dataset::import::ImportError>(())
//! ```

pub mod camera;
pub mod devon;
mod draft;
mod error;
mod folder;
pub mod geo;
pub mod katwijk;
pub mod madmax;
mod text;
pub mod time;
pub mod track;

use std::path::Path;

pub use draft::{HEADING_BASELINE_M, ImportKind, ImportOptions};
pub use error::ImportError;

use crate::Dataset;

/// Converts the dataset of `kind` in the folder `src` into the dataset folder `out` and
/// opens it (every frame's header checked). The manifest's `[source]` says what was read,
/// made and assumed.
///
/// # Errors
/// [`ImportError`] naming the source file (and line) that is not as the dataset publishes
/// it, the option a conversion needs, or the dataset folder that cannot be written.
pub fn import(
    kind: ImportKind,
    src: &Path,
    out: &Path,
    options: &ImportOptions,
) -> Result<Dataset, ImportError> {
    let baseline = options.heading_baseline_m;
    if !(baseline.is_finite() && baseline > 0.0) {
        return Err(ImportError::Options(format!(
            "the heading baseline must be a positive number of metres, found {baseline}"
        )));
    }
    let draft = match kind {
        ImportKind::Folder => folder::read(src, options)?,
        ImportKind::Devon => devon::read(src, options)?,
        ImportKind::Katwijk => katwijk::read(src, options)?,
        ImportKind::Madmax => madmax::read(src, options)?,
    };
    draft::write(kind, draft, src, out, options)
}
