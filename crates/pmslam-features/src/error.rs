//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in `pmslam-features`.
///
/// Detection itself never fails: a frame that is empty, smaller than the first filter or
/// constant simply yields no features. Errors come from bad parameters and from files.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FeatureError {
    /// A tuning parameter is out of its range; `name` is the field path.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Field path, e.g. `hessian.octaves`.
        name: &'static str,
        /// The rejected value, formatted.
        value: String,
        /// What the range is.
        reason: &'static str,
    },
    /// An image could not be read or decoded.
    #[error("image {path}: {source}")]
    Image {
        /// The file.
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: image::ImageError,
    },
    /// An image has a pixel format that the strict loader refuses.
    #[error("image {what}: unsupported pixel format {format} (expected 8-bit grayscale)")]
    UnsupportedFormat {
        /// The file or a description of the image.
        what: String,
        /// The pixel format found, e.g. `Rgb8`.
        format: String,
    },
}

impl FeatureError {
    pub(crate) fn invalid(name: &'static str, value: impl ToString, reason: &'static str) -> Self {
        Self::InvalidParameter { name, value: value.to_string(), reason }
    }
}
