//! Property tests over random valid cameras: pixel -> ground -> pixel returns the pixel below
//! the horizon, ground -> pixel -> ground returns the point, and the Jacobian stays consistent.

#![allow(
    clippy::unwrap_used,
    reason = "test code: a failed unwrap is a failed test (clippy.toml only covers #[test] fns)"
)]

use pmslam_depth::{Camera, CameraParams, DepthError, Intrinsics};
use proptest::prelude::*;
use std::ops::RangeInclusive;

/// The round-trip tolerance, px. Rounding alone is ~1e-10 px (angles carry ~1e-16 rad,
/// times f <= 2e5 px for the narrowest field of view drawn here).
const ROUND_TRIP_TOL_PX: f64 = 1e-6;

/// Any valid camera, from a 1x1 pinhole to a 4096x4096 fisheye-wide one, mounted anywhere;
/// a third of them with the paper's geometry (no roll or yaw, centred principal point), the
/// others rolled, yawed, and given by pinhole intrinsics with an off-centre principal point.
fn any_camera() -> impl Strategy<Value = CameraParams> {
    (
        (0.05..20.0f64, -90.0..=90.0f64, 1.0..170.0f64, 1.0..170.0f64),
        (1..4096u32, 1..4096u32, -5.0..5.0f64, -5.0..5.0f64),
        (0..3u8, -30.0..30.0f64, -60.0..60.0f64, -0.3..0.3f64, -0.3..0.3f64),
    )
        .prop_map(
            |(
                (height_m, pitch_deg, hfov_deg, vfov_deg),
                (width_px, height_px, mount_x_m, mount_y_m),
                (kind, roll_deg, yaw_deg, off_u, off_v),
            )| {
                let fov = Intrinsics::Fov { hfov_deg, vfov_deg };
                let (w, h) = (f64::from(width_px), f64::from(height_px));
                let pinhole = Intrinsics::Pinhole {
                    fx_px: (w / 2.0) / (hfov_deg.to_radians() / 2.0).tan(),
                    fy_px: (h / 2.0) / (vfov_deg.to_radians() / 2.0).tan(),
                    cx_px: (w - 1.0) / 2.0 + off_u * w,
                    cy_px: (h - 1.0) / 2.0 + off_v * h,
                };
                let (roll_deg, yaw_deg, intrinsics) = match kind {
                    0 => (0.0, 0.0, fov),
                    1 => (roll_deg, yaw_deg, fov),
                    _ => (roll_deg, yaw_deg, pinhole),
                };
                CameraParams {
                    height_m,
                    pitch_deg,
                    roll_deg,
                    yaw_deg,
                    intrinsics,
                    width_px,
                    height_px,
                    mount_x_m,
                    mount_y_m,
                }
            },
        )
}

/// A camera that certainly sees the ground in its lower rows: pitched down at least half its
/// vertical field of view (plus its roll) less 5°.
fn ground_seeing_camera() -> impl Strategy<Value = CameraParams> {
    any_camera().prop_map(|mut params| {
        let half_v = Camera::new(params).unwrap().vertical_half_angles_rad()[0].to_degrees();
        params.pitch_deg =
            params.pitch_deg.abs().max(half_v + params.roll_deg.abs() - 5.0).min(90.0);
        params
    })
}

/// A camera from `cameras` and a pixel of it, `(params, u, v)`, at fractions of the image drawn
/// from [0, 1] across and from `rows` down: pixel centres span [0, U - 1] x [0, V - 1].
fn camera_and_pixel(
    cameras: impl Strategy<Value = CameraParams>,
    rows: RangeInclusive<f64>,
) -> impl Strategy<Value = (CameraParams, f64, f64)> {
    (cameras, 0.0..=1.0f64, rows).prop_map(|(params, fu, fv)| {
        let u = fu * f64::from(params.width_px - 1);
        let v = fv * f64::from(params.height_px - 1);
        (params, u, v)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn pixel_to_ground_to_pixel_returns_the_pixel(
        (params, u, v) in camera_and_pixel(any_camera(), 0.0..=1.0),
    ) {
        let camera = Camera::new(params).unwrap();
        let level = params.roll_deg == 0.0;
        let descent = camera.ray_in_rover(u, v).unwrap().direction_in_rover.z;
        match camera.pixel_to_ground(u, v) {
            Ok(ground) => {
                prop_assert!(!level || v > camera.horizon_v() - 1e-6, "ground above the horizon row");
                prop_assert!(descent < 1e-12, "ground for a rising ray");
                let [pu, pv] = camera.ground_to_pixel(&ground).unwrap();
                // Relative to the focal length: pixels of a very narrow lens carry more rounding.
                let tol = ROUND_TRIP_TOL_PX * camera.focal_px()[0].max(camera.focal_px()[1]).max(1e4) / 1e4;
                prop_assert!((pu - u).abs() <= tol, "u {u} -> {pu} via {ground}");
                prop_assert!((pv - v).abs() <= tol, "v {v} -> {pv} via {ground}");
            }
            Err(DepthError::AboveHorizon { .. }) => {
                prop_assert!(!level || v <= camera.horizon_v() + 1e-6, "sky below the horizon row");
                // Its ray does not descend, or so little (its unit direction's z above -1e-9,
                // a point beyond H · 1e9) that the point is not representable.
                prop_assert!(descent > -1e-9, "sky for a descending ray: {descent}");
            }
            Err(other) => prop_assert!(false, "unexpected {other}"),
        }
    }

    #[test]
    fn ground_to_pixel_to_ground_returns_the_point(
        (params, u, v) in camera_and_pixel(ground_seeing_camera(), 0.5..=1.0),
    ) {
        let camera = Camera::new(params).unwrap();
        prop_assume!(camera.pixel_to_ground(u, v).is_ok());
        let ground = camera.pixel_to_ground(u, v).unwrap();
        let [pu, pv] = camera.ground_to_pixel(&ground).unwrap();
        let again = camera.pixel_to_ground(pu, pv).unwrap();
        // Relative to the range from the camera's foot: ~1e-13 from rounding, 1e-9 stated.
        let range = (ground - camera.mount_in_rover()).norm().max(params.height_m);
        prop_assert!((again - ground).norm() <= 1e-9 * range, "{ground} -> {again}");
    }

    #[test]
    fn jacobians_are_inverse_and_covariance_is_symmetric_psd(
        (params, u, v) in camera_and_pixel(ground_seeing_camera(), 0.5..=1.0),
        sigma_u in 0.0..5.0f64,
        sigma_v in 0.0..5.0f64,
    ) {
        let camera = Camera::new(params).unwrap();
        prop_assume!(camera.pixel_to_ground(u, v).is_ok());
        let pixel_cov = nalgebra::Matrix2::new(sigma_u * sigma_u, 0.0, 0.0, sigma_v * sigma_v);
        let measurement = camera.measure(u, v, &pixel_cov).unwrap();
        let pixel_jacobian = camera.pixel_jacobian(&measurement.point_in_rover).unwrap();
        let product = pixel_jacobian * measurement.jacobian;
        // Entries of J and its inverse can be 1e±6 apart for grazing rays; 1e-7 on the identity.
        prop_assert!((product - nalgebra::Matrix2::identity()).amax() < 1e-7, "{product}");
        let cov = measurement.covariance;
        prop_assert_eq!(cov, cov.transpose());
        prop_assert!(cov[(0, 0)] >= 0.0 && cov[(1, 1)] >= 0.0);
        // PSD up to rounding of the 2x2 products.
        prop_assert!(cov[(0, 1)].powi(2) <= cov[(0, 0)] * cov[(1, 1)] * (1.0 + 1e-9) + 1e-300);
    }
}
