//! Property tests over random valid cameras: pixel -> ground -> pixel returns the pixel below
//! the horizon, ground -> pixel -> ground returns the point, and the Jacobian stays consistent.

#![allow(
    clippy::unwrap_used,
    reason = "test code: a failed unwrap is a failed test (clippy.toml only covers #[test] fns)"
)]

use pmslam_depth::{Camera, CameraParams, DepthError};
use proptest::prelude::*;

/// The round-trip tolerance, px. Rounding alone is ~1e-10 px (angles carry ~1e-16 rad,
/// times f <= 2e5 px for the narrowest field of view drawn here).
const ROUND_TRIP_TOL_PX: f64 = 1e-6;

/// Any valid camera, from a 1x1 pinhole to a 4096x4096 fisheye-wide one, mounted anywhere.
fn any_camera() -> impl Strategy<Value = CameraParams> {
    (
        0.05..20.0f64,
        -90.0..=90.0f64,
        1.0..170.0f64,
        1.0..170.0f64,
        1..4096u32,
        1..4096u32,
        -5.0..5.0f64,
        -5.0..5.0f64,
    )
        .prop_map(
            |(
                height_m,
                pitch_deg,
                hfov_deg,
                vfov_deg,
                width_px,
                height_px,
                mount_x_m,
                mount_y_m,
            )| {
                CameraParams {
                    height_m,
                    pitch_deg,
                    hfov_deg,
                    vfov_deg,
                    width_px,
                    height_px,
                    mount_x_m,
                    mount_y_m,
                }
            },
        )
}

/// A camera that certainly sees the ground in its lower rows: pitched down at least half its
/// vertical field of view less 5°.
fn ground_seeing_camera() -> impl Strategy<Value = CameraParams> {
    any_camera().prop_map(|mut params| {
        params.pitch_deg = params.pitch_deg.abs().max(params.vfov_deg / 2.0 - 5.0).min(90.0);
        params
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn pixel_to_ground_to_pixel_returns_the_pixel(
        params in any_camera(),
        fu in 0.0..=1.0f64,
        fv in 0.0..=1.0f64,
    ) {
        let camera = Camera::new(params).unwrap();
        // Pixel centres span [0, U - 1] x [0, V - 1].
        let u = fu * f64::from(params.width_px - 1);
        let v = fv * f64::from(params.height_px - 1);
        match camera.pixel_to_ground(u, v) {
            Ok(ground) => {
                prop_assert!(v > camera.horizon_v() - 1e-6, "ground above the horizon row");
                let [pu, pv] = camera.ground_to_pixel(&ground).unwrap();
                prop_assert!((pu - u).abs() <= ROUND_TRIP_TOL_PX, "u {u} -> {pu} via {ground}");
                prop_assert!((pv - v).abs() <= ROUND_TRIP_TOL_PX, "v {v} -> {pv} via {ground}");
            }
            Err(DepthError::AboveHorizon { .. }) => {
                prop_assert!(v <= camera.horizon_v() + 1e-6, "sky below the horizon row");
                // Its ray does not descend.
                prop_assert!(camera.ray_in_rover(u, v).unwrap().direction_in_rover.z >= -1e-12);
            }
            Err(other) => prop_assert!(false, "unexpected {other}"),
        }
    }

    #[test]
    fn ground_to_pixel_to_ground_returns_the_point(
        params in ground_seeing_camera(),
        fu in 0.0..=1.0f64,
        fv in 0.5..=1.0f64,
    ) {
        let camera = Camera::new(params).unwrap();
        let (u, v) = (fu * f64::from(params.width_px - 1), fv * f64::from(params.height_px - 1));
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
        params in ground_seeing_camera(),
        fu in 0.0..=1.0f64,
        fv in 0.5..=1.0f64,
        sigma_u in 0.0..5.0f64,
        sigma_v in 0.0..5.0f64,
    ) {
        let camera = Camera::new(params).unwrap();
        let (u, v) = (fu * f64::from(params.width_px - 1), fv * f64::from(params.height_px - 1));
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
