//! The rover's motion and observation models and their Jacobians.
//!
//! Frames (REP-103): world x east, y north; rover x forward, y left; heading is counter-clockwise
//! from world x. A [`Pose2`] (from `pmslam-depth`, the geometry every pmslam crate shares) is
//! the transform `world_from_rover`.

use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector2};
pub use pmslam_depth::{Pose2, wrap_angle};

/// An odometry increment, expressed in the rover frame at the start of the step: the commanded
/// path of the paper's §3.1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Odometry {
    /// Motion along the previous rover x (forward), metres.
    pub forward_m: f64,
    /// Motion along the previous rover y (left), metres.
    pub left_m: f64,
    /// Change of heading, radians, counter-clockwise.
    pub turn_rad: f64,
}

impl Odometry {
    /// An increment from its three numbers.
    pub const fn new(forward_m: f64, left_m: f64, turn_rad: f64) -> Self {
        Self { forward_m, left_m, turn_rad }
    }

    /// The increment that takes the rover from `from` to `to` (`from.between(to)`).
    pub fn between(from: &Pose2, to: &Pose2) -> Self {
        let d = from.between(to);
        Self { forward_m: d.x_m, left_m: d.y_m, turn_rad: d.heading_rad }
    }

    /// The increment as a pose in the start's rover frame.
    pub const fn as_pose(&self) -> Pose2 {
        Pose2::new(self.forward_m, self.left_m, self.turn_rad)
    }
}

/// The motion model: the pose after `odometry`, `world_from_rover ∘ rover_from_next`.
pub fn motion(world_from_rover: Pose2, odometry: Odometry) -> Pose2 {
    world_from_rover.compose(&odometry.as_pose())
}

/// Jacobians of [`motion`]: with respect to the pose (`F_x`) and to the odometry (`F_u`), both
/// with rows and columns ordered (x, y, heading) and (forward, left, turn).
pub fn motion_jacobians(
    world_from_rover: Pose2,
    odometry: Odometry,
) -> (Matrix3<f64>, Matrix3<f64>) {
    let (s, c) = world_from_rover.heading_rad.sin_cos();
    let (dx, dy) = (odometry.forward_m, odometry.left_m);
    #[rustfmt::skip]
    let f_pose = Matrix3::new(
        1.0, 0.0, -s * dx - c * dy,
        0.0, 1.0,  c * dx - s * dy,
        0.0, 0.0, 1.0,
    );
    #[rustfmt::skip]
    let f_odometry = Matrix3::new(
        c, -s, 0.0,
        s,  c, 0.0,
        0.0, 0.0, 1.0,
    );
    (f_pose, f_odometry)
}

/// The observation model: a world landmark seen from the rover, `rover_from_world * p`.
pub fn observe(world_from_rover: Pose2, p_landmark_in_world: Vector2<f64>) -> Vector2<f64> {
    Vector2::from(world_from_rover.rover_from_world([p_landmark_in_world.x, p_landmark_in_world.y]))
}

/// Jacobians of [`observe`]: with respect to the pose (`H_x`, 2x3) and to the landmark
/// (`H_l`, 2x2).
pub fn observe_jacobians(
    world_from_rover: Pose2,
    p_landmark_in_world: Vector2<f64>,
) -> (Matrix2x3<f64>, Matrix2<f64>) {
    let (s, c) = world_from_rover.heading_rad.sin_cos();
    let p_in_rover = observe(world_from_rover, p_landmark_in_world);
    #[rustfmt::skip]
    let h_pose = Matrix2x3::new(
        -c, -s,  p_in_rover.y,
         s, -c, -p_in_rover.x,
    );
    #[rustfmt::skip]
    let h_landmark = Matrix2::new(
         c, s,
        -s, c,
    );
    (h_pose, h_landmark)
}

/// The inverse observation model used to augment the map: `world_from_rover * p_in_rover`.
pub fn landmark_in_world(
    world_from_rover: Pose2,
    p_landmark_in_rover: Vector2<f64>,
) -> Vector2<f64> {
    Vector2::from(world_from_rover.world_from_rover([p_landmark_in_rover.x, p_landmark_in_rover.y]))
}

/// Jacobians of [`landmark_in_world`]: with respect to the pose (`G_x`, 2x3) and to the
/// measured point (`G_z`, 2x2).
pub fn landmark_in_world_jacobians(
    world_from_rover: Pose2,
    p_landmark_in_rover: Vector2<f64>,
) -> (Matrix2x3<f64>, Matrix2<f64>) {
    let (s, c) = world_from_rover.heading_rad.sin_cos();
    let (u, v) = (p_landmark_in_rover.x, p_landmark_in_rover.y);
    #[rustfmt::skip]
    let g_pose = Matrix2x3::new(
        1.0, 0.0, -s * u - c * v,
        0.0, 1.0,  c * u - s * v,
    );
    #[rustfmt::skip]
    let g_point = Matrix2::new(
        c, -s,
        s,  c,
    );
    (g_pose, g_point)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central-difference step: the truncation error is O(h²) ≈ 1e-12 and the rounding error
    /// O(ε/h) ≈ 2e-10 for these O(1) functions, so 1e-6 agreement is a safe bound.
    const FD_STEP: f64 = 1e-6;
    const FD_TOLERANCE: f64 = 1e-6;

    fn pose_from(v: [f64; 3]) -> Pose2 {
        Pose2::new(v[0], v[1], v[2])
    }

    fn pose_diff(a: Pose2, b: Pose2) -> [f64; 3] {
        [a.x_m - b.x_m, a.y_m - b.y_m, wrap_angle(a.heading_rad - b.heading_rad)]
    }

    fn cases() -> Vec<([f64; 3], [f64; 3], [f64; 2])> {
        vec![
            ([0.0, 0.0, 0.0], [0.4, 0.0, 0.04], [3.0, 1.0]),
            ([1.5, -2.0, 2.9], [0.3, -0.1, -0.2], [-1.0, 4.0]),
            ([-7.0, 3.0, -1.2], [1.0, 0.5, 3.0], [0.5, -0.5]),
        ]
    }

    /// Checks an analytic Jacobian (`analytic(r, k)`, entry r, k) against central differences
    /// at `x`: `diff(x + h e_k, x − h e_k)` is the function's change between the two points
    /// (angles wrapped), divided by 2h.
    fn assert_matches_central_differences<const N: usize, const M: usize>(
        label: &str,
        x: [f64; N],
        diff: impl Fn([f64; N], [f64; N]) -> [f64; M],
        analytic: impl Fn(usize, usize) -> f64,
    ) {
        for k in 0..N {
            let (mut plus, mut minus) = (x, x);
            plus[k] += FD_STEP;
            minus[k] -= FD_STEP;
            for (r, dr) in diff(plus, minus).iter().enumerate() {
                assert!(
                    (dr / (2.0 * FD_STEP) - analytic(r, k)).abs() < FD_TOLERANCE,
                    "{label}[{r},{k}]"
                );
            }
        }
    }

    fn odometry_from(v: [f64; 3]) -> Odometry {
        Odometry::new(v[0], v[1], v[2])
    }

    #[test]
    fn motion_jacobians_match_finite_differences() {
        for (pose, odo, _) in cases() {
            let (f_pose, f_odo) = motion_jacobians(pose_from(pose), odometry_from(odo));
            let o = odometry_from(odo);
            assert_matches_central_differences(
                "F_x",
                pose,
                |plus, minus| pose_diff(motion(pose_from(plus), o), motion(pose_from(minus), o)),
                |r, k| f_pose[(r, k)],
            );
            let p = pose_from(pose);
            assert_matches_central_differences(
                "F_u",
                odo,
                |plus, minus| {
                    pose_diff(motion(p, odometry_from(plus)), motion(p, odometry_from(minus)))
                },
                |r, k| f_odo[(r, k)],
            );
        }
    }

    /// Checks both Jacobians of a point model `f(pose, point)` (`observe`,
    /// `landmark_in_world`) at `pose`, `point` against central differences: `d_pose` (2x3,
    /// named `names[0]`) and `d_point` (2x2, named `names[1]`).
    fn assert_point_model_jacobians(
        names: [&str; 2],
        f: fn(Pose2, Vector2<f64>) -> Vector2<f64>,
        (pose, point): ([f64; 3], Vector2<f64>),
        (d_pose, d_point): (Matrix2x3<f64>, Matrix2<f64>),
    ) {
        let diff = |a: Vector2<f64>, b: Vector2<f64>| -> [f64; 2] { (a - b).into() };
        assert_matches_central_differences(
            names[0],
            pose,
            |plus, minus| diff(f(pose_from(plus), point), f(pose_from(minus), point)),
            |r, k| d_pose[(r, k)],
        );
        let p = pose_from(pose);
        assert_matches_central_differences(
            names[1],
            point.into(),
            |plus, minus| diff(f(p, plus.into()), f(p, minus.into())),
            |r, k| d_point[(r, k)],
        );
    }

    #[test]
    fn observation_jacobians_match_finite_differences() {
        for (pose, _, l) in cases() {
            let l = Vector2::from(l);
            let jacobians = observe_jacobians(pose_from(pose), l);
            assert_point_model_jacobians(["H_x", "H_l"], observe, (pose, l), jacobians);
        }
    }

    #[test]
    fn inverse_observation_jacobians_match_finite_differences_and_invert_observe() {
        for (pose, _, z) in cases() {
            let z = Vector2::new(z[0], z[1]);
            let p = pose_from(pose);
            // Round trip in O(1) numbers: a few ulps.
            assert!((observe(p, landmark_in_world(p, z)) - z).norm() < 1e-12);
            let jacobians = landmark_in_world_jacobians(p, z);
            assert_point_model_jacobians(["G_x", "G_z"], landmark_in_world, (pose, z), jacobians);
        }
    }
}
