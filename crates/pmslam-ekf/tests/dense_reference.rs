//! The O(n²) predict / update / augment against a dense textbook EKF written independently here:
//! full n×n Jacobians, the Joseph form `(I − KH) P (I − KH)ᵀ + K R Kᵀ` with n×n matrices.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test helpers outside #[test] functions may unwrap"
)]

use nalgebra::{DMatrix, DVector, Matrix2};
use pmslam_ekf::{Ekf, EkfConfig, Measurement, Odometry, OdometryNoise};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64;
use std::f64::consts::PI;

/// Both sides compute the same numbers in a different order; for states of O(1) size and
/// condition numbers below ~1e3 the rounding differences stay near 1e-13, so 1e-9 relative leaves
/// a wide margin while still catching any algebraic slip (which shows up at O(1)).
const RELATIVE_TOLERANCE: f64 = 1e-9;

fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(2.0 * PI);
    if r > PI { r - 2.0 * PI } else { r }
}

struct Case {
    mean: Vec<f64>,
    cov: DMatrix<f64>,
    ids: Vec<u64>,
}

fn random_case(rng: &mut Pcg64, landmarks: usize) -> Case {
    let n = 3 + 2 * landmarks;
    let unit = Normal::new(0.0, 1.0).unwrap();
    let mut mean: Vec<f64> = (0..n).map(|_| 5.0 * unit.sample(rng)).collect();
    mean[2] = rng.random_range(-PI..PI);
    let a = DMatrix::from_fn(n, n, |_, _| unit.sample(rng));
    let cov = (&a * a.transpose()) * (0.05 / n as f64) + DMatrix::identity(n, n) * 0.01;
    Case { mean, cov, ids: (0..landmarks as u64).map(|k| 100 + 7 * k).collect() }
}

fn random_r(rng: &mut Pcg64) -> Matrix2<f64> {
    let a = Matrix2::from_fn(|_, _| rng.random_range(-0.2..0.2));
    a * a.transpose() + Matrix2::identity() * 0.01
}

/// h(x) and the full 2×n H for landmark slot `k`, written out from the geometry.
fn observe_dense(mean: &DVector<f64>, k: usize) -> (DVector<f64>, DMatrix<f64>) {
    let n = mean.len();
    let (x, y, th) = (mean[0], mean[1], mean[2]);
    let (lx, ly) = (mean[3 + 2 * k], mean[4 + 2 * k]);
    let (c, s) = (th.cos(), th.sin());
    let (dx, dy) = (lx - x, ly - y);
    let z = DVector::from_vec(vec![c * dx + s * dy, -s * dx + c * dy]);
    let mut h = DMatrix::zeros(2, n);
    h[(0, 0)] = -c;
    h[(0, 1)] = -s;
    h[(0, 2)] = -s * dx + c * dy;
    h[(1, 0)] = s;
    h[(1, 1)] = -c;
    h[(1, 2)] = -c * dx - s * dy;
    h[(0, 3 + 2 * k)] = c;
    h[(0, 4 + 2 * k)] = s;
    h[(1, 3 + 2 * k)] = -s;
    h[(1, 4 + 2 * k)] = c;
    (z, h)
}

fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0, |acc, v| acc.max(v.abs()))
}

fn assert_close(label: &str, ekf: &Ekf, mean: &DVector<f64>, cov: &DMatrix<f64>) {
    let got_cov = ekf.covariance().clone_owned();
    let cov_error = max_abs(&(&got_cov - cov)) / max_abs(cov);
    eprintln!("{label}: covariance agrees to {cov_error:.1e} relative");
    assert!(
        cov_error <= RELATIVE_TOLERANCE,
        "{label}: covariance differs by {cov_error:e} relative"
    );
    let scale = mean.iter().fold(1.0f64, |acc, v| acc.max(v.abs()));
    for (i, (g, e)) in ekf.mean().iter().zip(mean.iter()).enumerate() {
        let d = if i == 2 { wrap(g - e) } else { g - e };
        assert!(d.abs() <= RELATIVE_TOLERANCE * scale, "{label}: mean[{i}] {g} vs {e}");
    }
    // The fast path keeps exact symmetry.
    assert_eq!(got_cov, got_cov.transpose(), "{label}: not exactly symmetric");
}

fn no_gate() -> EkfConfig {
    EkfConfig { gate_nis: None, ..EkfConfig::default() }
}

/// Sequential dense Joseph updates with gain `scale · P Hᵀ S⁻¹` from the case's state: the
/// mean and covariance after `measurements`, in order.
fn dense_update(
    case: &Case,
    measurements: &[Measurement],
    scale: f64,
) -> (DVector<f64>, DMatrix<f64>) {
    let mut mean = DVector::from_vec(case.mean.clone());
    let mut cov = case.cov.clone();
    let n = mean.len();
    for m in measurements {
        let k = case.ids.iter().position(|&x| x == m.id).unwrap();
        let (z_hat, h) = observe_dense(&mean, k);
        let r = DMatrix::from_fn(2, 2, |i, j| m.covariance[i][j]);
        let s = &h * &cov * h.transpose() + &r;
        let s_inv = s.try_inverse().unwrap();
        let gain = &cov * h.transpose() * s_inv * scale;
        let z = DVector::from_vec(m.p_landmark_in_rover.to_vec());
        mean += &gain * (z - z_hat);
        mean[2] = wrap(mean[2]);
        let i_kh = DMatrix::identity(n, n) - &gain * &h;
        cov = &i_kh * &cov * i_kh.transpose() + &gain * r * gain.transpose();
    }
    (mean, cov)
}

fn measurements_for(rng: &mut Pcg64, case: &Case, slots: &[usize]) -> Vec<Measurement> {
    slots
        .iter()
        .map(|&k| {
            let r = random_r(rng);
            Measurement {
                id: case.ids[k],
                p_landmark_in_rover: [rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0)],
                covariance: [[r[(0, 0)], r[(0, 1)]], [r[(1, 0)], r[(1, 1)]]],
            }
        })
        .collect()
}

/// Measurements of `measured` of the case's landmarks, random ones in a random order (a
/// deterministic shuffle, so that the update order is not the state order).
fn shuffled_frame(rng: &mut Pcg64, case: &Case, measured: usize) -> Vec<Measurement> {
    let mut slots: Vec<usize> = (0..case.ids.len()).collect();
    for i in (1..slots.len()).rev() {
        slots.swap(i, rng.random_range(0..=i));
    }
    slots.truncate(measured);
    measurements_for(rng, case, &slots)
}

#[test]
fn frame_update_matches_dense_joseph_reference() {
    let mut rng = Pcg64::seed_from_u64(0xD15E);
    // Sizes on both sides of the 6-column threshold where the multiply switches to
    // matrixmultiply, one frame larger than a gemm block (256) in the state, and frames with
    // several row chunks (128 rows), column slabs (256) and measurement blocks (32), a partial
    // last one included, so that the parallel paths run, on both sides of the threshold between
    // the one-pass and the three-pass update.
    for (trial, (landmarks, measured, scale)) in [
        (1, 1, 1.0),
        (4, 2, 1.0),
        (8, 5, 1.0),
        (8, 5, 0.5),
        (12, 12, 1.0),
        (30, 9, 0.3),
        (140, 20, 1.0),
        (140, 20, 1.7),
        (200, 40, 1.0),
        (200, 37, 0.5),
        // n · m above the one-pass threshold (65 536): the three-pass update.
        (260, 130, 1.0),
        (260, 133, 0.6),
    ]
    .into_iter()
    .enumerate()
    {
        let case = random_case(&mut rng, landmarks);
        let ms = shuffled_frame(&mut rng, &case, measured);
        let mut ekf = Ekf::from_state(no_gate(), &case.mean, &case.cov, &case.ids).unwrap();
        let report = ekf.update_frame_with_gain_scale(&ms, scale).unwrap();
        assert_eq!(report.accepted, measured);

        let (mean, cov) = dense_update(&case, &ms, scale);
        assert_close(
            &format!("trial {trial} ({landmarks} landmarks, {measured} measured, gain x{scale})"),
            &ekf,
            &mean,
            &cov,
        );
    }
}

#[test]
fn single_update_matches_dense_joseph_reference() {
    let mut rng = Pcg64::seed_from_u64(0x51);
    let case = random_case(&mut rng, 6);
    let ms = measurements_for(&mut rng, &case, &[4]);
    let mut ekf = Ekf::from_state(no_gate(), &case.mean, &case.cov, &case.ids).unwrap();
    let outcome = ekf.update(&ms[0]).unwrap();
    let (mean, cov) = dense_update(&case, &ms, 1.0);
    assert_close("single update", &ekf, &mean, &cov);
    assert!(outcome.nis.unwrap() > 0.0);
}

#[test]
fn predict_matches_dense_reference() {
    let mut rng = Pcg64::seed_from_u64(0x9E);
    let noise = OdometryNoise::default();
    for landmarks in [0, 3, 40] {
        let case = random_case(&mut rng, landmarks);
        let n = case.mean.len();
        let odometry = Odometry::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.5..0.5),
        );
        let mut ekf =
            Ekf::from_state(EkfConfig::default(), &case.mean, &case.cov, &case.ids).unwrap();
        ekf.predict(odometry).unwrap();

        let th = case.mean[2];
        let (c, s) = (th.cos(), th.sin());
        let (dx, dy, dth) = (odometry.forward_m, odometry.left_m, odometry.turn_rad);
        let mut mean = DVector::from_vec(case.mean.clone());
        mean[0] += c * dx - s * dy;
        mean[1] += s * dx + c * dy;
        mean[2] = wrap(th + dth);
        let mut f = DMatrix::identity(n, n);
        f[(0, 2)] = -s * dx - c * dy;
        f[(1, 2)] = c * dx - s * dy;
        let mut g = DMatrix::zeros(n, 3);
        g[(0, 0)] = c;
        g[(0, 1)] = -s;
        g[(1, 0)] = s;
        g[(1, 1)] = c;
        g[(2, 2)] = 1.0;
        let d2 = dx * dx + dy * dy;
        let var_t = noise.trans_var_per_m2 * d2
            + noise.trans_var_per_rad2 * dth * dth
            + noise.trans_floor_m2;
        let var_r =
            noise.rot_var_per_rad2 * dth * dth + noise.rot_var_per_m2 * d2 + noise.rot_floor_rad2;
        let sigma_u = DMatrix::from_diagonal(&DVector::from_vec(vec![var_t, var_t, var_r]));
        let cov = &f * &case.cov * f.transpose() + &g * sigma_u * g.transpose();
        assert_close(&format!("predict with {landmarks} landmarks"), &ekf, &mean, &cov);
    }
}

#[test]
fn augment_matches_dense_reference() {
    let mut rng = Pcg64::seed_from_u64(0xA6);
    for landmarks in [0, 2, 25] {
        let case = random_case(&mut rng, landmarks);
        let n = case.mean.len();
        let r = random_r(&mut rng);
        let z = [rng.random_range(1.0..7.0), rng.random_range(-2.0..2.0)];
        let m = Measurement {
            id: 1,
            p_landmark_in_rover: z,
            covariance: [[r[(0, 0)], r[(0, 1)]], [r[(1, 0)], r[(1, 1)]]],
        };
        let mut ekf =
            Ekf::from_state(EkfConfig::default(), &case.mean, &case.cov, &case.ids).unwrap();
        ekf.augment(&m).unwrap();

        let (x, y, th) = (case.mean[0], case.mean[1], case.mean[2]);
        let (c, s) = (th.cos(), th.sin());
        let mut mean = DVector::from_vec(case.mean.clone());
        mean = mean.push(x + c * z[0] - s * z[1]).push(y + s * z[0] + c * z[1]);
        // Jacobian of the augmented state with respect to (old state, z).
        let mut j = DMatrix::zeros(n + 2, n + 2);
        j.view_mut((0, 0), (n, n)).fill_with_identity();
        j[(n, 0)] = 1.0;
        j[(n + 1, 1)] = 1.0;
        j[(n, 2)] = -s * z[0] - c * z[1];
        j[(n + 1, 2)] = c * z[0] - s * z[1];
        j[(n, n)] = c;
        j[(n, n + 1)] = -s;
        j[(n + 1, n)] = s;
        j[(n + 1, n + 1)] = c;
        let mut joint = DMatrix::zeros(n + 2, n + 2);
        joint.view_mut((0, 0), (n, n)).copy_from(&case.cov);
        joint.view_mut((n, n), (2, 2)).copy_from(&DMatrix::from_fn(2, 2, |i, k| r[(i, k)]));
        let cov = &j * joint * j.transpose();
        assert_close(&format!("augment with {landmarks} landmarks"), &ekf, &mean, &cov);
        assert_eq!(ekf.landmark_ids().last(), Some(&1));
    }
}

#[test]
fn gated_frame_matches_dense_reference_on_its_accepted_measurements() {
    // Rejected measurements leave the state alone, so a gated frame equals the dense sequential
    // update over the accepted ones, in order. Frames longer than a block of the sequential pass
    // (32), with rejections inside the blocks; the last one above the one-pass threshold.
    let mut rng = Pcg64::seed_from_u64(0x6A7E);
    for (landmarks, measured, gate) in
        [(200, 70, 400.0), (150, 100, 1500.0), (60, 45, 150.0), (200, 70, 40.0), (260, 140, 1500.0)]
    {
        let case = random_case(&mut rng, landmarks);
        let ms = shuffled_frame(&mut rng, &case, measured);
        let config = EkfConfig { gate_nis: Some(gate), ..EkfConfig::default() };
        let mut ekf = Ekf::from_state(config, &case.mean, &case.cov, &case.ids).unwrap();
        let report = ekf.update_frame(&ms).unwrap();
        let kept: Vec<Measurement> = ms
            .iter()
            .zip(&report.outcomes)
            .filter(|(_, o)| o.status == pmslam_ekf::MeasurementStatus::Accepted)
            .map(|(m, _)| *m)
            .collect();
        eprintln!("{landmarks} landmarks, gate {gate}: {} of {measured} accepted", kept.len());
        assert!(report.rejected > 0 && report.accepted > 0);
        let (mean, cov) = dense_update(&case, &kept, 1.0);
        assert_close(&format!("gated ({landmarks} landmarks, gate {gate})"), &ekf, &mean, &cov);
    }
}
