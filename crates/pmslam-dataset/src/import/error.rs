//! [`ImportError`]: what can be wrong with a dataset to import.

use std::path::{Path, PathBuf};

use crate::{DatasetError, TomlError};

/// An import that cannot be done. Each message names the source file (and the line, for a
/// text file) and says what the importer expected there, or names what the options must give.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImportError {
    /// A source file or folder is missing, or not as the dataset publishes it.
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Source {
        /// The file or folder.
        path: PathBuf,
        /// 1-based line of a text file, when the problem is on one.
        line: Option<usize>,
        /// What is wrong and what was expected.
        message: String,
    },
    /// Something the conversion needs that the dataset does not publish and the options do
    /// not give (a camera height, a wheel radius), or an option that cannot be honoured.
    #[error("{0}")]
    Options(String),
    /// A camera file (`camera.toml`, `--camera`) that is not TOML, has an unknown key or a bad
    /// value: `file:line:column: camera.key: message`.
    #[error(transparent)]
    Camera(#[from] TomlError),
    /// Reading a source file, or writing or checking the dataset folder.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
}

impl ImportError {
    /// An error about the file `path` as a whole.
    pub(crate) fn file(path: &Path, message: impl Into<String>) -> Self {
        ImportError::Source { path: path.to_path_buf(), line: None, message: message.into() }
    }

    /// An error about line `line` of the file `path`.
    pub(crate) fn line(path: &Path, line: usize, message: impl Into<String>) -> Self {
        ImportError::Source { path: path.to_path_buf(), line: Some(line), message: message.into() }
    }
}

impl From<crate::FileError> for ImportError {
    fn from(e: crate::FileError) -> Self {
        ImportError::Dataset(DatasetError::Io(e))
    }
}
