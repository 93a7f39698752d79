//! The camera of an imported dataset, put together key by key: what the dataset publishes (or
//! the importer derives from published extrinsics), then the `[camera]` keys of a camera file
//! over it, then checked as a [`Camera`].

use std::path::Path;

use pmslam_depth::{Camera, CameraParams, DepthError, Intrinsics};
use serde::Deserialize;

use super::error::ImportError;
use crate::toml_file::Document;

/// Some or all of the `[camera]` keys (see `pmslam_depth::CameraParams`): what a camera file
/// gives, or what an importer knows.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs, reason = "the [camera] keys, documented on pmslam_depth::CameraParams")]
pub struct CameraKeys {
    pub height_m: Option<f64>,
    pub pitch_deg: Option<f64>,
    pub roll_deg: Option<f64>,
    pub yaw_deg: Option<f64>,
    pub hfov_deg: Option<f64>,
    pub vfov_deg: Option<f64>,
    pub fx_px: Option<f64>,
    pub fy_px: Option<f64>,
    pub cx_px: Option<f64>,
    pub cy_px: Option<f64>,
    pub width_px: Option<u32>,
    pub height_px: Option<u32>,
    pub mount_x_m: Option<f64>,
    pub mount_y_m: Option<f64>,
}

/// A camera file: one `[camera]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    camera: CameraKeys,
}

impl CameraKeys {
    /// Pinhole intrinsics.
    #[must_use]
    pub fn pinhole(fx_px: f64, fy_px: f64, cx_px: f64, cy_px: f64) -> Self {
        Self {
            fx_px: Some(fx_px),
            fy_px: Some(fy_px),
            cx_px: Some(cx_px),
            cy_px: Some(cy_px),
            ..Self::default()
        }
    }

    /// Whether any intrinsics key is set.
    #[must_use]
    pub fn has_intrinsics(&self) -> bool {
        [self.hfov_deg, self.vfov_deg, self.fx_px, self.fy_px, self.cx_px, self.cy_px]
            .iter()
            .any(Option::is_some)
    }

    /// The names of the keys that are set, in the `[camera]` order.
    #[must_use]
    pub fn set_keys(&self) -> Vec<&'static str> {
        let f = [
            ("height_m", self.height_m.is_some()),
            ("pitch_deg", self.pitch_deg.is_some()),
            ("roll_deg", self.roll_deg.is_some()),
            ("yaw_deg", self.yaw_deg.is_some()),
            ("hfov_deg", self.hfov_deg.is_some()),
            ("vfov_deg", self.vfov_deg.is_some()),
            ("fx_px", self.fx_px.is_some()),
            ("fy_px", self.fy_px.is_some()),
            ("cx_px", self.cx_px.is_some()),
            ("cy_px", self.cy_px.is_some()),
            ("width_px", self.width_px.is_some()),
            ("height_px", self.height_px.is_some()),
            ("mount_x_m", self.mount_x_m.is_some()),
            ("mount_y_m", self.mount_y_m.is_some()),
        ];
        f.iter().filter(|(_, set)| *set).map(|(k, _)| *k).collect()
    }

    /// `self` with the keys `over` sets replacing its own; the intrinsics as a whole (the
    /// field-of-view keys and the pinhole keys cannot be mixed).
    #[must_use]
    pub fn overlaid(self, over: &Self) -> Self {
        let intrinsics = if over.has_intrinsics() { *over } else { self };
        let pick = <Option<f64>>::or;
        Self {
            height_m: pick(over.height_m, self.height_m),
            pitch_deg: pick(over.pitch_deg, self.pitch_deg),
            roll_deg: pick(over.roll_deg, self.roll_deg),
            yaw_deg: pick(over.yaw_deg, self.yaw_deg),
            hfov_deg: intrinsics.hfov_deg,
            vfov_deg: intrinsics.vfov_deg,
            fx_px: intrinsics.fx_px,
            fy_px: intrinsics.fy_px,
            cx_px: intrinsics.cx_px,
            cy_px: intrinsics.cy_px,
            width_px: over.width_px.or(self.width_px),
            height_px: over.height_px.or(self.height_px),
            mount_x_m: pick(over.mount_x_m, self.mount_x_m),
            mount_y_m: pick(over.mount_y_m, self.mount_y_m),
        }
    }
}

/// A camera file read: its keys, and the document to place errors in.
#[derive(Debug)]
pub struct CameraSource {
    /// The file.
    pub path: std::path::PathBuf,
    text: String,
    /// Its `[camera]` keys.
    pub keys: CameraKeys,
}

impl CameraSource {
    /// Reads a camera file: a TOML file with one `[camera]` table of (some of) the camera's
    /// keys.
    ///
    /// # Errors
    /// [`ImportError::Camera`] at the line and key of a syntax error, an unknown key or a
    /// mistyped value; [`ImportError::Dataset`] when it cannot be read.
    pub fn read(path: &Path) -> Result<Self, ImportError> {
        let text = crate::read_text(path)?;
        let doc = Document::parse(&text, &path.display().to_string())?;
        let file: CameraFile = doc.deserialize()?;
        Ok(Self { path: path.to_path_buf(), keys: file.camera, text })
    }

    /// An error about `camera.<key>` of this file, at its line.
    fn error_at(&self, key: &str, message: &str) -> ImportError {
        match Document::parse(&self.text, &self.path.display().to_string()) {
            Ok(doc) => doc.error_at(&format!("camera.{key}"), message).into(),
            Err(e) => e.into(),
        }
    }
}

/// What an importer knows of the camera, and how it knows it.
#[derive(Debug, Clone, Default)]
pub struct CameraDraft {
    /// The keys it knows (published values, or derived from published extrinsics).
    pub keys: CameraKeys,
    /// Where they come from, for the manifest's `[source] camera`.
    pub origin: String,
    /// Why the keys it cannot know are unknown (the message of a missing key).
    pub unknown_because: String,
}

/// The camera of an imported dataset: `draft`, with the keys of each of `files` (in order)
/// over it, for frames of `size` pixels. Roll, yaw and the mount default to 0; the height,
/// the pitch and the intrinsics must be known. Returns the camera and a line for the
/// manifest's provenance.
///
/// # Errors
/// [`ImportError::Options`] for a key nobody gives (with the draft's reason); a camera file's
/// `width_px`/`height_px` that disagree with the frames, or a value out of range, as
/// [`ImportError::Camera`] at that file's line (or [`ImportError::Options`] for a derived
/// value).
pub fn finish(
    draft: &CameraDraft,
    files: &[&CameraSource],
    size: (u32, u32),
) -> Result<(Camera, String), ImportError> {
    let mut keys = draft.keys;
    let mut origin = draft.origin.clone();
    for file in files {
        for (key, value) in [("width_px", file.keys.width_px), ("height_px", file.keys.height_px)] {
            let frames = if key == "width_px" { size.0 } else { size.1 };
            if let Some(v) = value.filter(|&v| v != frames) {
                let message =
                    format!("{v} differs from the frames' {} x {} pixels", size.0, size.1);
                return Err(file.error_at(key, &message));
            }
        }
        keys = keys.overlaid(&file.keys);
        let set = file.keys.set_keys();
        if !set.is_empty() {
            origin.push_str(&format!("; {} from {}", set.join(", "), file.path.display()));
        }
    }
    let missing = |key: &str| {
        ImportError::Options(format!(
            "camera: {key} is not known: {} Give it as [camera] {key} in a camera file (pmslam import --camera FILE; see docs/dataset-format.md)",
            draft.unknown_because
        ))
    };
    let intrinsics = match (keys.hfov_deg, keys.vfov_deg, keys.fx_px, keys.fy_px) {
        (Some(hfov_deg), Some(vfov_deg), None, None)
            if keys.cx_px.is_none() && keys.cy_px.is_none() =>
        {
            Intrinsics::Fov { hfov_deg, vfov_deg }
        }
        (None, None, Some(fx_px), Some(fy_px)) => Intrinsics::Pinhole {
            fx_px,
            fy_px,
            cx_px: keys.cx_px.unwrap_or(f64::from(size.0) / 2.0 - 0.5),
            cy_px: keys.cy_px.unwrap_or(f64::from(size.1) / 2.0 - 0.5),
        },
        (None, None, None, None) => {
            return Err(missing("fx_px, fy_px, cx_px, cy_px (or hfov_deg, vfov_deg)"));
        }
        _ => {
            return Err(ImportError::Options(
                "camera: give either hfov_deg and vfov_deg, or fx_px and fy_px (with optional cx_px and cy_px), not both".into(),
            ));
        }
    };
    let mut assumed = Vec::new();
    let mut or_zero = |v: Option<f64>, key: &'static str| {
        v.unwrap_or_else(|| {
            assumed.push(key);
            0.0
        })
    };
    let params = CameraParams {
        height_m: keys.height_m.ok_or_else(|| missing("height_m"))?,
        pitch_deg: keys.pitch_deg.ok_or_else(|| missing("pitch_deg"))?,
        roll_deg: or_zero(keys.roll_deg, "roll_deg"),
        yaw_deg: or_zero(keys.yaw_deg, "yaw_deg"),
        intrinsics,
        width_px: size.0,
        height_px: size.1,
        mount_x_m: or_zero(keys.mount_x_m, "mount_x_m"),
        mount_y_m: or_zero(keys.mount_y_m, "mount_y_m"),
    };
    if !assumed.is_empty() {
        origin.push_str(&format!("; {} not known, 0 assumed", assumed.join(", ")));
    }
    match Camera::new(params) {
        Ok(camera) => Ok((camera, origin)),
        Err(e) => Err(locate(&e, files)),
    }
}

/// A camera value out of range: at the line of the file that gave it, if one did.
fn locate(e: &DepthError, files: &[&CameraSource]) -> ImportError {
    if let DepthError::InvalidCameraParam { key, .. } = e {
        let short = key.strip_prefix("camera.").unwrap_or(key);
        if let Some(file) = files.iter().rev().find(|f| f.keys.set_keys().contains(&short)) {
            return file.error_at(short, &e.to_string());
        }
    }
    ImportError::Options(format!("camera (as the dataset gives it): {e}"))
}

/// The rotation matrix of a unit quaternion `[x, y, z, w]` (normalised first).
#[must_use]
pub fn rotation_from_quaternion(q: [f64; 4]) -> [[f64; 3]; 3] {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let [x, y, z, w] = q.map(|v| v / n);
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

/// The `[camera]` angles `(yaw_deg, pitch_deg, roll_deg)` of a camera whose OpenCV frame (x
/// right, y down, z along the optical axis) has the rotation `rover_from_camera` in the
/// rover frame (x forward, y left, z up): the inverse of `pmslam_depth`'s
/// `R_z(yaw) · R_y(pitch) · L · R_z(roll)`. A camera looking straight down or up has no
/// yaw of its own: yaw 0, the turn in the roll.
#[must_use]
pub fn angles_from_rotation(rover_from_camera: [[f64; 3]; 3]) -> (f64, f64, f64) {
    let r = rover_from_camera;
    // The optical axis (the camera's z) in the rover frame: (cos yaw cos pitch, sin yaw cos
    // pitch, −sin pitch).
    let axis = [r[0][2], r[1][2], r[2][2]];
    let pitch = (-axis[2]).clamp(-1.0, 1.0).asin();
    let yaw = if axis[0].hypot(axis[1]) < 1e-12 { 0.0 } else { axis[1].atan2(axis[0]) };
    // M = (R_z(yaw) R_y(pitch) L)ᵀ · R = R_z(roll): roll = atan2(M₁₀, M₀₀). The columns of
    // R_z(yaw) R_y(pitch) L are the level camera's x (right), y (down) and z axes.
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    let right = [sy, -cy, 0.0];
    let down = [-sp * cy, -sp * sy, -cp];
    let cam_x = [r[0][0], r[1][0], r[2][0]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let roll = dot(down, cam_x).atan2(dot(right, cam_x));
    (yaw.to_degrees(), pitch.to_degrees(), roll.to_degrees())
}

/// `a · b` for 3x3 matrices.
#[must_use]
pub fn mat_mul(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}
