//! Trajectories: TUM files, timestamp association, and the absolute trajectory error (ATE)
//! after a rigid (SE(3), Umeyama) alignment, as `evo_ape tum REF EST --align` computes it.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use crate::dataset::TumPose;

/// Errors reading or comparing trajectories; each names the file and line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A line is not `timestamp tx ty tz qx qy qz qw` with finite numbers.
    #[error("{path}:{line}: {message}")]
    Syntax {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Too few poses could be associated by timestamp to align the trajectories.
    #[error("only {found} poses associated between the trajectories (need at least {needed})")]
    TooFewMatches {
        /// Matches found.
        found: usize,
        /// Minimum needed.
        needed: usize,
    },
}

/// Parses TUM text (`timestamp tx ty tz qx qy qz qw` per line; `#` comments and blank lines
/// skipped). `path` names the source in errors.
pub fn parse_tum(text: &str, path: &str) -> Result<Vec<TumPose>, TrajectoryError> {
    let mut poses = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let syntax = |message: String| TrajectoryError::Syntax {
            path: path.to_string(),
            line: i + 1,
            message,
        };
        let mut v = [0.0f64; 8];
        let mut fields = line.split_whitespace();
        for (k, slot) in v.iter_mut().enumerate() {
            let f = fields.next().ok_or_else(|| syntax(format!("expected 8 fields, found {k}")))?;
            *slot =
                f.parse().map_err(|_| syntax(format!("field {}: `{f}` is not a number", k + 1)))?;
            if !slot.is_finite() {
                return Err(syntax(format!("field {}: `{f}` is not finite", k + 1)));
            }
        }
        if fields.next().is_some() {
            return Err(syntax("expected 8 fields, found more".into()));
        }
        poses.push(TumPose {
            timestamp_s: v[0],
            position_m: [v[1], v[2], v[3]],
            orientation_xyzw: [v[4], v[5], v[6], v[7]],
        });
    }
    Ok(poses)
}

/// Reads a TUM file.
pub fn read_tum(path: &Path) -> Result<Vec<TumPose>, TrajectoryError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|source| TrajectoryError::Io { path: name.clone(), source })?;
    parse_tum(&text, &name)
}

/// A level pose: position `(x, y, z)` and yaw about z.
pub fn planar_pose(timestamp_s: f64, position_m: [f64; 3], yaw_rad: f64) -> TumPose {
    let (s, c) = (0.5 * yaw_rad).sin_cos();
    TumPose { timestamp_s, position_m, orientation_xyzw: [0.0, 0.0, s, c] }
}

/// One TUM line (with a newline) for a level pose: position `(x, y, z)`, yaw about z.
pub fn tum_line(timestamp_s: f64, position_m: [f64; 3], yaw_rad: f64) -> String {
    let p = planar_pose(timestamp_s, position_m, yaw_rad);
    let [_, _, s, c] = p.orientation_xyzw;
    let mut line = String::with_capacity(96);
    let _ = writeln!(
        line,
        "{timestamp_s:.6} {:.9} {:.9} {:.9} 0 0 {s:.12} {c:.12}",
        position_m[0], position_m[1], position_m[2]
    );
    line
}

/// Pairs each pose of `est` with the pose of `reference` nearest in time, if within
/// `max_dt_s`; every reference pose is used at most once (evo's `associate_trajectories`,
/// default `t_max_diff` 0.01 s). Returns index pairs `(reference, est)`.
pub fn associate(reference: &[TumPose], est: &[TumPose], max_dt_s: f64) -> Vec<(usize, usize)> {
    let mut pairs = Vec::new();
    let mut used = vec![false; reference.len()];
    for (j, e) in est.iter().enumerate() {
        // reference timestamps are sorted in a TUM file written by time; search linearly
        // around the best candidate to stay correct if they are not.
        let best = reference
            .iter()
            .enumerate()
            .filter(|(i, _)| !used[*i])
            .map(|(i, r)| (i, (r.timestamp_s - e.timestamp_s).abs()))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, dt)) = best
            && dt <= max_dt_s
        {
            used[i] = true;
            pairs.push((i, j));
        }
    }
    pairs
}

/// A rigid transform `q ≈ rotation · p + translation` found by [`align_rigid`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    /// Rotation.
    pub rotation: Matrix3<f64>,
    /// Translation, metres.
    pub translation: Vector3<f64>,
}

/// The least-squares rigid transform taking `from` onto `to` (Umeyama 1991, no scale).
/// Needs at least 3 pairs; collinear or planar sets are handled (the reflection is removed).
pub fn align_rigid(from: &[Vector3<f64>], to: &[Vector3<f64>]) -> Option<Rigid> {
    let n = from.len();
    if n < 3 || to.len() != n {
        return None;
    }
    let inv_n = 1.0 / n as f64;
    let mu_p = from.iter().sum::<Vector3<f64>>() * inv_n;
    let mu_q = to.iter().sum::<Vector3<f64>>() * inv_n;
    let mut sigma = Matrix3::zeros();
    for (p, q) in from.iter().zip(to) {
        sigma += (q - mu_q) * (p - mu_p).transpose();
    }
    sigma *= inv_n;
    let svd = sigma.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut s = Matrix3::identity();
    if (u.determinant() * v_t.determinant()) < 0.0 {
        s[(2, 2)] = -1.0;
    }
    let rotation = u * s * v_t;
    let translation = mu_q - rotation * mu_p;
    Some(Rigid { rotation, translation })
}

/// Absolute trajectory error statistics (translation part), metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ate {
    /// Root mean square of the position errors.
    pub rmse_m: f64,
    /// Mean error.
    pub mean_m: f64,
    /// Largest error.
    pub max_m: f64,
    /// Error of the last associated pose.
    pub final_m: f64,
    /// Number of associated poses.
    pub count: usize,
}

/// The ATE of `est` against `reference`: associate by timestamp (within `max_dt_s`),
/// optionally align `est` rigidly onto `reference`, then compare positions — what
/// `evo_ape tum reference est [--align]` reports as rmse/mean/max.
pub fn ate(
    reference: &[TumPose],
    est: &[TumPose],
    align: bool,
    max_dt_s: f64,
) -> Result<Ate, TrajectoryError> {
    let pairs = associate(reference, est, max_dt_s);
    let needed = if align { 3 } else { 1 };
    if pairs.len() < needed {
        return Err(TrajectoryError::TooFewMatches { found: pairs.len(), needed });
    }
    let v = |p: &TumPose| Vector3::from(p.position_m);
    let q: Vec<Vector3<f64>> = pairs.iter().map(|&(i, _)| v(&reference[i])).collect();
    let mut p: Vec<Vector3<f64>> = pairs.iter().map(|&(_, j)| v(&est[j])).collect();
    if align {
        let t = align_rigid(&p, &q)
            .ok_or(TrajectoryError::TooFewMatches { found: pairs.len(), needed })?;
        for x in &mut p {
            *x = t.rotation * *x + t.translation;
        }
    }
    let errors: Vec<f64> = p.iter().zip(&q).map(|(a, b)| (a - b).norm()).collect();
    let n = errors.len() as f64;
    Ok(Ate {
        rmse_m: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
        mean_m: errors.iter().sum::<f64>() / n,
        max_m: errors.iter().copied().fold(0.0, f64::max),
        final_m: errors.last().copied().unwrap_or(0.0),
        count: errors.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(t: f64, x: f64, y: f64, z: f64) -> TumPose {
        TumPose { timestamp_s: t, position_m: [x, y, z], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] }
    }

    #[test]
    fn rigid_alignment_recovers_a_known_transform() {
        let gt: Vec<TumPose> = (0..40)
            .map(|i| {
                let a = f64::from(i) * 0.157;
                pose(f64::from(i), 10.0 * a.cos(), 10.0 * a.sin(), 0.3 * a.sin())
            })
            .collect();
        let (c, s) = (0.7f64.cos(), 0.7f64.sin());
        let est: Vec<TumPose> = gt
            .iter()
            .map(|p| {
                let [x, y, z] = p.position_m;
                pose(p.timestamp_s, c * x - s * y + 3.0, s * x + c * y - 2.0, z + 1.0)
            })
            .collect();
        let unaligned = ate(&gt, &est, false, 0.01).unwrap();
        assert!(unaligned.rmse_m > 1.0);
        let aligned = ate(&gt, &est, true, 0.01).unwrap();
        // Exact data: only rounding remains.
        assert!(aligned.rmse_m < 1e-12, "{aligned:?}");
        assert_eq!(aligned.count, 40);
    }

    #[test]
    fn association_respects_the_time_window() {
        let a = [pose(0.0, 0.0, 0.0, 0.0), pose(1.0, 1.0, 0.0, 0.0), pose(2.0, 2.0, 0.0, 0.0)];
        let b = [pose(0.005, 0.0, 0.0, 0.0), pose(1.5, 1.0, 0.0, 0.0), pose(2.0, 2.0, 0.0, 0.0)];
        assert_eq!(associate(&a, &b, 0.01), vec![(0, 0), (2, 2)]);
    }

    #[test]
    fn tum_round_trip_and_errors_name_the_line() {
        let text = format!(
            "# header\n{}{}",
            tum_line(0.5, [1.0, 2.0, 0.0], 0.3),
            tum_line(1.5, [3.0, 4.0, 0.0], -2.0)
        );
        let p = parse_tum(&text, "x.tum").unwrap();
        assert_eq!(p.len(), 2);
        assert!((p[0].yaw_rad() - 0.3).abs() < 1e-11 && (p[1].yaw_rad() + 2.0).abs() < 1e-11);
        let e = parse_tum("0 1 2 3 0 0 0 1\n1 2 3 nan 0 0 0 1\n", "t.tum").unwrap_err();
        assert_eq!(e.to_string(), "t.tum:2: field 4: `nan` is not finite");
        let e = parse_tum("0 1 2\n", "t.tum").unwrap_err();
        assert_eq!(e.to_string(), "t.tum:1: expected 8 fields, found 3");
    }
}
