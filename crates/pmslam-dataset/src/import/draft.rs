//! The shared part of the importers: their options, what each one produces (a [`Draft`]: the
//! frames' files, the pose files, the camera, the provenance), and the writing of a draft as
//! a dataset folder.

use std::fs;
use std::path::{Path, PathBuf};

use pmslam_depth::Camera;

use super::error::ImportError;
use super::track::{Sample, SlipModel};
use crate::manifest::{
    FRAME_LIST_FILE, FRAMES_DIR, GROUND_TRUTH_FILE, MANIFEST_FILE, ODOMETRY_FILE,
};
use crate::{Dataset, DatasetWriter, Source, TumPose};

/// The datasets `pmslam import` converts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ImportKind {
    /// A plain folder: `images/` (frames in name order), `odometry.tum` (one row per frame),
    /// optional `groundtruth.tum`, and `camera.toml` with a `[camera]` section.
    Folder,
    /// The Devon Island rover navigation dataset (Furgale et al., IJRR 2012).
    Devon,
    /// ESA's Katwijk beach planetary rover dataset (Hewitt et al., IJRR 2018).
    Katwijk,
    /// MADMAX (Meyer et al., JFR 2021).
    Madmax,
}

impl ImportKind {
    /// Every kind, in the order of the documentation.
    pub const ALL: [Self; 4] = [Self::Folder, Self::Devon, Self::Katwijk, Self::Madmax];

    /// The name `pmslam import` takes: `folder`, `devon`, `katwijk`, `madmax`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Folder => "folder",
            Self::Devon => "devon",
            Self::Katwijk => "katwijk",
            Self::Madmax => "madmax",
        }
    }
}

impl std::fmt::Display for ImportKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ImportKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| {
            format!("unknown dataset kind `{s}`: expected folder, devon, katwijk or madmax")
        })
    }
}

/// How to import.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportOptions {
    /// A camera file (`[camera]`, any of its keys) over what the dataset publishes: the
    /// camera's height, pitch and mount where the dataset does not give them.
    pub camera: Option<PathBuf>,
    /// The dataset's name (default: the kind and the source folder's name).
    pub name: Option<String>,
    /// Decode the frames and write them as `frames/NNNNNN.png` (8-bit grey) instead of listing
    /// the source files in `frames.txt`.
    pub copy_frames: bool,
    /// Replace a dataset already in the output folder.
    pub force: bool,
    /// The slip and heading noise of a made odometry (Devon Island, MADMAX).
    pub slip: SlipModel,
    /// The arc over which a position-only track's heading is taken (Devon Island, Katwijk),
    /// metres each side.
    pub heading_baseline_m: f64,
    /// Katwijk: the HDPR's wheel radius, metres (the wheel odometry is in wheel angles).
    pub wheel_radius_m: Option<f64>,
}

/// The default half-arc of a track's heading: 1 m each side (about ten GPS sigmas of a
/// differential fix, a few rover lengths of a turn).
pub const HEADING_BASELINE_M: f64 = 1.0;

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            camera: None,
            name: None,
            copy_frames: false,
            force: false,
            slip: SlipModel::DEFAULT,
            heading_baseline_m: HEADING_BASELINE_M,
            wheel_radius_m: None,
        }
    }
}

/// A pose file of a draft: poses to write, or a TUM file's text to copy unchanged.
#[derive(Debug, Clone)]
pub(crate) enum Poses {
    /// Poses, written with the dataset precision.
    Made(Vec<TumPose>),
    /// The text of a TUM file (named by `origin`), copied as it is.
    Text { text: String, origin: PathBuf },
}

/// What an importer produces: everything a dataset folder holds.
#[derive(Debug, Clone)]
pub(crate) struct Draft {
    /// The frames' files, in order (absolute).
    pub frames: Vec<PathBuf>,
    /// One pose per frame.
    pub odometry: Poses,
    /// One pose per frame, when the dataset has a reference trajectory.
    pub ground_truth: Option<Poses>,
    /// The camera.
    pub camera: Camera,
    /// Provenance (the importer's name, the source folder and the generator are filled in by
    /// [`write`]).
    pub source: Source,
}

impl Draft {
    /// A draft of made pose tracks (one sample per frame of `frames`, in order).
    pub(crate) fn made<'a>(
        frames: impl IntoIterator<Item = &'a PathBuf>,
        odometry: &[Sample],
        truth: &[Sample],
        camera: Camera,
        source: Source,
    ) -> Result<Self, ImportError> {
        let tum = |t: &[Sample]| Poses::Made(t.iter().map(Sample::to_tum).collect());
        Ok(Self {
            frames: frames.into_iter().map(|p| absolute(p)).collect::<Result<Vec<_>, _>>()?,
            odometry: tum(odometry),
            ground_truth: Some(tum(truth)),
            camera,
            source,
        })
    }
}

/// Frames timed by their names, sorted by time; an error naming `folder` when there are none
/// (`expected` says what was looked for) or the second of two frames of the same time.
pub(crate) fn sorted_by_time(
    mut frames: Vec<(f64, PathBuf)>,
    folder: &Path,
    expected: &str,
) -> Result<Vec<(f64, PathBuf)>, ImportError> {
    frames.sort_by(|a, b| a.0.total_cmp(&b.0));
    if frames.is_empty() {
        return Err(ImportError::file(folder, format!("no frames: expected {expected}")));
    }
    if let Some(pair) = frames.windows(2).find(|p| p[1].0 <= p[0].0) {
        return Err(ImportError::file(
            &pair[1].1,
            format!("the same time as {}", pair[0].1.display()),
        ));
    }
    Ok(frames)
}

/// `path` made absolute (symbolic links resolved), naming it when it does not exist.
pub(crate) fn absolute(path: &Path) -> Result<PathBuf, ImportError> {
    fs::canonicalize(path).map_err(|e| ImportError::file(path, format!("cannot be read: {e}")))
}

/// The regular files of the folder `dir` (symbolic links followed, names starting with `.`
/// skipped), sorted by name.
pub(crate) fn files_in(dir: &Path, expected: &str) -> Result<Vec<PathBuf>, ImportError> {
    let entries = fs::read_dir(dir)
        .map_err(|e| ImportError::file(dir, format!("{e}: expected {expected}")))?;
    let mut files = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| ImportError::file(dir, e.to_string()))?;
        let path = entry.path();
        let hidden = entry.file_name().to_string_lossy().starts_with('.');
        if !hidden && path.is_file() {
            files.push(path);
        }
    }
    files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    Ok(files)
}

/// The file name of `path` as text (the importers parse names).
pub(crate) fn file_name(path: &Path) -> Result<&str, ImportError> {
    path.file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| ImportError::file(path, "the file name is not UTF-8"))
}

/// The size of the frame at `path`, from its header.
pub(crate) fn frame_size(path: &Path) -> Result<(u32, u32), ImportError> {
    image::ImageReader::open(path)
        .map_err(|e| ImportError::file(path, format!("cannot be read: {e}")))?
        .with_guessed_format()
        .map_err(|e| ImportError::file(path, format!("cannot be read: {e}")))?
        .into_dimensions()
        .map_err(|e| ImportError::file(path, format!("not a readable frame: {e}")))
}

/// The frames whose times all the `spans` (`(first, last, what)`, seconds) cover: the first
/// and one past the last index of `times` (sorted) inside every span, and a note for each
/// span that cut frames off.
pub(crate) fn covered(
    times: &[f64],
    spans: &[(f64, f64, &str)],
) -> Result<(std::ops::Range<usize>, Vec<String>), ImportError> {
    let (mut start, mut end) = (0, times.len());
    let mut notes = Vec::new();
    for &(first, last, what) in spans {
        let s = times.partition_point(|&t| t < first);
        let e = times.partition_point(|&t| t <= last);
        if s > 0 || e < times.len() {
            notes.push(format!(
                "{s} frames before and {} after the span of {what} ({first} to {last} s) left out",
                times.len() - e
            ));
        }
        start = start.max(s);
        end = end.min(e);
    }
    if start >= end {
        return Err(ImportError::Options(format!(
            "no frame lies within the time spans of {}: frames from {} to {} s",
            spans.iter().map(|s| s.2).collect::<Vec<_>>().join(" and "),
            times.first().copied().unwrap_or(f64::NAN),
            times.last().copied().unwrap_or(f64::NAN),
        )));
    }
    let range = start..end;
    Ok((range, notes))
}

/// Writes `draft` (imported by `kind` from `src`) as the dataset folder `out` and opens it
/// (every frame's header checked).
pub(crate) fn write(
    kind: ImportKind,
    draft: Draft,
    src: &Path,
    out: &Path,
    options: &ImportOptions,
) -> Result<Dataset, ImportError> {
    let src = absolute(src)?;
    if out.join(MANIFEST_FILE).exists() {
        if !options.force {
            return Err(ImportError::Options(format!(
                "{} already holds a dataset ({MANIFEST_FILE}): pass --force to replace it",
                out.display()
            )));
        }
        for file in [MANIFEST_FILE, FRAME_LIST_FILE, ODOMETRY_FILE, GROUND_TRUTH_FILE] {
            let path = out.join(file);
            if path.exists() {
                fs::remove_file(&path).map_err(crate::FileError::at(&path))?;
            }
        }
        let frames = out.join(FRAMES_DIR);
        if frames.is_dir() {
            fs::remove_dir_all(&frames).map_err(crate::FileError::at(&frames))?;
        }
    }
    if fs::canonicalize(out).is_ok_and(|o| o == src) {
        return Err(ImportError::Options(format!(
            "{}: the output folder is the source folder; give another --out",
            out.display()
        )));
    }
    let name = options.name.clone().unwrap_or_else(|| {
        let folder = src.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        format!("{kind}-{folder}")
    });
    let mut writer = DatasetWriter::create(out, &name, draft.camera)?;
    if options.copy_frames {
        let [w, h] = draft.camera.image_size_px();
        for (i, frame) in draft.frames.iter().enumerate() {
            writer.write_frame(i, &crate::frames::decode(i, frame, (w, h))?)?;
        }
    } else {
        writer.write_frame_list(&draft.frames)?;
    }
    match draft.odometry {
        Poses::Made(poses) => writer.write_odometry(&poses)?,
        Poses::Text { text, origin } => writer.write_odometry_text(&text, &origin)?,
    }
    match draft.ground_truth {
        Some(Poses::Made(poses)) => writer.write_ground_truth(&poses)?,
        Some(Poses::Text { text, origin }) => writer.write_ground_truth_text(&text, &origin)?,
        None => {}
    }
    let frames_note = if options.copy_frames {
        "decoded to 8-bit grey and copied to frames/"
    } else {
        "read in place, listed in frames.txt"
    };
    let source = Source {
        generator: format!("pmslam import {kind} (pmslam-dataset {})", env!("CARGO_PKG_VERSION")),
        importer: Some(kind.name().into()),
        source_dir: Some(src.display().to_string()),
        frames: draft.source.frames.map(|f| format!("{f}; {frames_note}")),
        ..draft.source
    };
    let dir = writer.finish(Some(source))?;
    Ok(Dataset::open(dir)?)
}

/// The files under `root` (down to `depth` folders, hidden ones skipped) whose name `keep`
/// accepts, with what it makes of the name, sorted by that.
pub(crate) fn find_files<K: Ord>(
    root: &Path,
    depth: usize,
    keep: &dyn Fn(&str) -> Option<K>,
) -> Result<Vec<(K, PathBuf)>, ImportError> {
    let mut found = Vec::new();
    let mut folders = vec![(root.to_path_buf(), 0)];
    while let Some((dir, level)) = folders.pop() {
        let entries = fs::read_dir(&dir).map_err(|e| ImportError::file(&dir, e.to_string()))?;
        for entry in entries {
            let entry = entry.map_err(|e| ImportError::file(&dir, e.to_string()))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            let path = entry.path();
            if path.is_dir() {
                if level < depth {
                    folders.push((path, level + 1));
                }
            } else if let Some(key) = keep(&name) {
                found.push((key, path));
            }
        }
    }
    found.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(found)
}

/// The first of `candidates` that exists, or an error naming them all.
pub(crate) fn first_existing(candidates: &[PathBuf], what: &str) -> Result<PathBuf, ImportError> {
    candidates.iter().find(|p| p.exists()).cloned().ok_or_else(|| {
        let names: Vec<String> = candidates.iter().map(|p| p.display().to_string()).collect();
        ImportError::file(
            candidates.first().map_or(Path::new(""), PathBuf::as_path),
            format!("missing: expected {what} (looked for {})", names.join(", ")),
        )
    })
}
