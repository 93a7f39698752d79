//! The pmslam dataset format: a folder holding a manifest (`dataset.toml`, with the camera),
//! the frames (`frames/000000.png` …), the commanded odometry and, optionally, the ground
//! truth (TUM trajectories) and boulder truth (CSV). `docs/dataset-format.md` documents it.
//!
//! - [`Dataset::open`] reads and checks a folder; [`Dataset::frame`] decodes one frame at a
//!   time. Every error names the file, and the line, key or frame.
//! - [`DatasetWriter`] writes one (the simulator writes through it; so will converters of real
//!   rover datasets).
//! - [`import`]: converters of real rover datasets (Devon Island, Katwijk, MADMAX, a plain
//!   folder) into the format (`pmslam import`).
//! - [`tum`]: the TUM trajectory reader and writer; [`toml_file`]: TOML reading with errors
//!   located at `file:line:column: key.path`, which the configuration and the recipes use too.
//!
//! ```no_run
//! let dataset = pmslam_dataset::Dataset::open("my-traverse")?;
//! println!("{} frames from a {:?} camera", dataset.len(), dataset.camera().image_size_px());
//! for frame in dataset.frames() {
//!     let frame = frame?;
//!     println!("frame {} at {} s, heading {:.3} rad", frame.index, frame.timestamp_s, frame.odometry.heading_rad());
//! }
//! # Ok::<(), pmslam_dataset::DatasetError>(())
//! ```
#![deny(missing_docs)]

mod error;
pub mod frames;
pub mod import;
pub mod manifest;
mod reader;
pub mod toml_file;
pub mod truth;
pub mod tum;
mod writer;

pub use error::{DatasetError, FileError, read_text};
pub use frames::{decode_frame, save_png};
pub use manifest::{Manifest, Source};
pub use reader::{Dataset, Frame};
pub use toml_file::TomlError;
pub use truth::BoulderRecord;
pub use tum::TumPose;
pub use writer::DatasetWriter;
