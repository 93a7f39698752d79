//! Reading the text files of a source dataset: rows with their line numbers, fields, and
//! numbers whose errors name the file, the line and the field.

use std::path::{Path, PathBuf};

use super::error::ImportError;
use crate::toml_file::short;

/// A text file of the source dataset, read whole.
#[derive(Debug)]
pub(crate) struct SourceText {
    /// The file.
    pub path: PathBuf,
    text: String,
}

/// How the fields of a row are separated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Sep {
    /// Spaces or tabs (any run of them).
    Blanks,
    /// Commas (fields trimmed).
    Comma,
}

/// One data row: its 1-based line and its fields.
#[derive(Debug)]
pub(crate) struct Row<'a> {
    /// 1-based line number.
    pub line: usize,
    /// The fields, in order.
    pub fields: Vec<&'a str>,
}

impl SourceText {
    /// Reads `path`.
    pub(crate) fn read(path: &Path) -> Result<Self, ImportError> {
        let text = crate::read_text(path)?;
        Ok(Self { path: path.to_path_buf(), text })
    }

    /// The data rows: blank lines and lines starting with one of `comments` skipped, a
    /// byte-order mark ignored, each row split at `sep`.
    pub(crate) fn rows<'a>(
        &'a self,
        sep: Sep,
        comments: &'a [&'a str],
    ) -> impl Iterator<Item = Row<'a>> + 'a {
        let text = self.text.strip_prefix('\u{feff}').unwrap_or(&self.text);
        text.lines().enumerate().filter_map(move |(i, l)| {
            let l = l.trim();
            if l.is_empty() || comments.iter().any(|c| l.starts_with(c)) {
                return None;
            }
            let fields = match sep {
                Sep::Blanks => l.split_whitespace().collect(),
                Sep::Comma => l.split(',').map(str::trim).collect(),
            };
            Some(Row { line: i + 1, fields })
        })
    }

    /// An error on line `line`.
    pub(crate) fn error(&self, line: usize, message: impl Into<String>) -> ImportError {
        ImportError::line(&self.path, line, message)
    }

    /// Checks that `row` has at least `count` fields; `layout` says what they are.
    pub(crate) fn need(
        &self,
        row: &Row<'_>,
        count: usize,
        layout: &str,
    ) -> Result<(), ImportError> {
        if row.fields.len() < count {
            return Err(self.error(
                row.line,
                format!("expected {count} fields ({layout}), found {}", row.fields.len()),
            ));
        }
        Ok(())
    }

    /// Field `index` (0-based; named 1-based in errors) of `row` as a finite number; `name`
    /// says what it holds.
    pub(crate) fn number(
        &self,
        row: &Row<'_>,
        index: usize,
        name: &str,
    ) -> Result<f64, ImportError> {
        self.field(row, index, name, "a finite number", |f| {
            f.parse::<f64>().ok().filter(|v| v.is_finite())
        })
    }

    /// Field `index` of `row` as a non-negative integer; `name` says what it holds.
    pub(crate) fn integer(
        &self,
        row: &Row<'_>,
        index: usize,
        name: &str,
    ) -> Result<u64, ImportError> {
        self.field(row, index, name, "a whole number", |f| f.parse::<u64>().ok())
    }

    /// Field `index` of `row` read by `parse`, or an error saying it is not `what`.
    fn field<T>(
        &self,
        row: &Row<'_>,
        index: usize,
        name: &str,
        what: &str,
        parse: impl FnOnce(&str) -> Option<T>,
    ) -> Result<T, ImportError> {
        let field = row.fields.get(index).copied().unwrap_or("");
        parse(field).ok_or_else(|| {
            self.error(
                row.line,
                format!("field {} ({name}): `{}` is not {what}", index + 1, short(field)),
            )
        })
    }
}
