//! The importers' shared parts against closed forms: calendar times, the geodetic to local
//! conversion, resampling, a position-only track's heading, the made odometry, and the camera
//! angles of a published extrinsic rotation.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::f64::consts::{FRAC_PI_2, PI};

use pmslam_dataset::import::camera::{
    CameraKeys, angles_from_rotation, mat_mul, rotation_from_quaternion,
};
use pmslam_dataset::import::geo::Ellipsoid;
use pmslam_dataset::import::time::{
    days_from_civil, parse_iso8601, parse_katwijk, seconds_from_nanoseconds,
};
use pmslam_dataset::import::track::{
    Sample, SlipModel, align_start, headings_from_track, interpolate, made_odometry, wrap_angle,
};
use pmslam_depth::nalgebra::{Quaternion, UnitQuaternion};
use pmslam_depth::{Camera, CameraParams};

#[test]
fn calendar_times_are_unix_seconds() {
    // Expected values from Python's calendar.timegm (UTC), an independent implementation.
    assert_eq!(days_from_civil(1970, 1, 1), 0);
    assert_eq!(days_from_civil(2000, 3, 1), 11017);
    assert_eq!(days_from_civil(1600, 2, 29), -135_081);
    assert_eq!(parse_iso8601("2009-08-03T14:25:01").unwrap(), 1_249_309_501.0);
    assert_eq!(parse_iso8601("2009-08-03T14:25:01.25").unwrap(), 1_249_309_501.25);
    assert_eq!(parse_iso8601("2000-02-29T00:00:00Z").unwrap(), 951_782_400.0);
    assert_eq!(parse_iso8601("1969-12-31T23:59:59").unwrap(), -1.0);
    // Katwijk's milliseconds, as katwijk_tools reads them (its %f: '149' is 0.149 s).
    assert_eq!(parse_katwijk("2015_11_26_12_53_35_149").unwrap(), 1_448_542_415.149);
    assert_eq!(
        seconds_from_nanoseconds(1_540_000_000_123_456_789),
        1_540_000_000.0 + 0.123_456_789
    );
    for (bad, says) in [
        ("2009-08-03 14:25:01", "is not YYYY-MM-DDTHH:MM:SS"),
        ("2009-13-03T14:25:01", "month 13 is not in 1..=12"),
        ("2009-11-31T14:25:01", "day 31 is not in month 11 of 2009"),
        ("2009-08-03T24:00:00", "is not a time of day"),
        ("2009-08-03T14:25:01.1234567890", "1 to 9 digits"),
        ("09-08-03T14:25:01", "the year `09` is not 4 digits"),
    ] {
        let e = parse_iso8601(bad).unwrap_err();
        assert!(e.contains(says), "{bad}: {e}");
    }
    let e = parse_katwijk("2015_11_26_12_53_35").unwrap_err();
    assert!(e.contains("is not YYYY_MM_DD_HH_MM_SS_mmm"), "{e}");
}

#[test]
fn the_local_frame_agrees_with_closed_forms() {
    let wgs = Ellipsoid::WGS84;
    let r = [52.2, 4.4, 10.0];
    // The reference itself, and a point straight above it: exact up to rounding (1e-9 m
    // against ECEF coordinates of 6e6 m, whose ulp is 1e-9 m).
    assert!(wgs.enu(r, r).iter().all(|v| v.abs() < 1e-8));
    let up = wgs.enu(r, [52.2, 4.4, 35.0]);
    assert!(up[0].abs() < 1e-8 && up[1].abs() < 1e-8 && (up[2] - 25.0).abs() < 1e-8, "{up:?}");
    // On a sphere of radius R: a step dφ north is (0, R sin dφ, R (cos dφ − 1)); a step dλ
    // east at latitude φ is (R cos φ sin dλ, R sin φ cos φ (1 − cos dλ), R cos² φ (cos dλ − 1)).
    let sphere = Ellipsoid { a_m: 6_371_000.0, flattening: 0.0 };
    let big = 6_371_000.0;
    let (phi, d) = (40f64.to_radians(), 0.01f64.to_radians());
    let north = sphere.enu([40.0, 0.0, 0.0], [40.01, 0.0, 0.0]);
    let expected = [0.0, big * d.sin(), big * (d.cos() - 1.0)];
    assert!(north.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-6), "{north:?}");
    let east = sphere.enu([40.0, 0.0, 0.0], [40.0, 0.01, 0.0]);
    let expected = [
        big * phi.cos() * d.sin(),
        big * phi.sin() * phi.cos() * (1.0 - d.cos()),
        big * phi.cos().powi(2) * (d.cos() - 1.0),
    ];
    assert!(east.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-6), "{east:?}");
    // WGS-84, small steps: the meridian radius M = a(1 − e²)/(1 − e² sin²φ)^{3/2} and the prime
    // vertical N = a/(1 − e² sin²φ)^{1/2} give north = M dφ and east = N cos φ dλ to second
    // order (a 6 m step: the neglected terms are below 1e-5 m).
    let (a, e2) = (wgs.a_m, wgs.e2());
    let phi = 52.2f64.to_radians();
    let w = 1.0 - e2 * phi.sin().powi(2);
    let (m, n) = (a * (1.0 - e2) / w.powf(1.5), a / w.sqrt());
    let step = 1e-6f64; // radians
    let north = wgs.enu([52.2, 4.4, 0.0], [52.2 + step.to_degrees(), 4.4, 0.0]);
    assert!((north[1] - m * step).abs() < 1e-4 && north[0].abs() < 1e-6, "{north:?}");
    let east = wgs.enu([52.2, 4.4, 0.0], [52.2, 4.4 + step.to_degrees(), 0.0]);
    assert!((east[0] - n * phi.cos() * step).abs() < 1e-4, "{east:?}");
}

fn sample(t_s: f64, x_m: f64, y_m: f64, heading_rad: f64) -> Sample {
    Sample { t_s, x_m, y_m, z_m: 0.0, heading_rad }
}

#[test]
fn resampling_is_linear_and_turns_the_short_way() {
    let track =
        [sample(0.0, 0.0, 0.0, 3.0), sample(2.0, 4.0, -2.0, -3.0), sample(3.0, 5.0, 0.0, 0.0)];
    let s = interpolate(&track, 0.5).unwrap();
    assert_eq!((s.x_m, s.y_m), (1.0, -0.5));
    // From 3 to −3 rad the short way crosses ±π: a quarter of the 2π − 6 rad turn.
    let expected = wrap_angle(3.0 + 0.25 * (2.0 * PI - 6.0));
    assert!((s.heading_rad - expected).abs() < 1e-15, "{}", s.heading_rad);
    assert_eq!(interpolate(&track, 2.0).unwrap().x_m, 4.0);
    assert_eq!(interpolate(&track, 3.0).unwrap().x_m, 5.0);
    assert!(interpolate(&track, -0.1).is_none() && interpolate(&track, 3.1).is_none());
    assert!(interpolate(&[], 0.0).is_none());
    assert_eq!(wrap_angle(PI), PI);
    assert_eq!(wrap_angle(-PI), PI);
    assert!((wrap_angle(7.0) - (7.0 - 2.0 * PI)).abs() < 1e-15);
}

#[test]
fn a_track_heading_is_its_tangent() {
    // A circle sampled uniformly: the chord between points symmetric about i is parallel to
    // the tangent at i (exactly, up to rounding).
    let radius = 5.0;
    let n = 200;
    let points: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = 2.0 * PI * f64::from(i) / f64::from(n);
            [radius * a.cos(), radius * a.sin()]
        })
        .collect();
    let (headings, still) = headings_from_track(&points, 1.0);
    assert_eq!(still, 0);
    for i in 8..n - 8 {
        let a = 2.0 * PI * f64::from(i) / f64::from(n);
        let tangent = wrap_angle(a + FRAC_PI_2);
        assert!(wrap_angle(headings[i as usize] - tangent).abs() < 1e-12, "point {i}");
    }
    // A straight drive east with a stop (GPS jitter of ±2 cm while standing): the heading
    // holds east through the stop instead of following the jitter.
    let mut points: Vec<[f64; 2]> = (0..20).map(|i| [0.25 * f64::from(i), 0.0]).collect();
    points
        .extend((0..30).map(|i| [4.75 + 0.02 * f64::from(i % 3) - 0.02, 0.02 * f64::from(i % 2)]));
    points.extend((1..20).map(|i| [4.75 + 0.25 * f64::from(i), 0.0]));
    let (headings, still) = headings_from_track(&points, 1.0);
    assert_eq!(still, 0);
    assert!(headings.iter().all(|h| h.abs() < 0.02), "{headings:?}");
    // A track that never moves a metre: no heading anywhere, 0 reported.
    let (headings, still) = headings_from_track(&[[0.0, 0.0], [0.1, 0.0], [0.2, 0.1]], 1.0);
    assert_eq!((headings, still), (vec![0.0; 3], 3));
}

#[test]
fn a_made_odometry_is_the_truth_bent_by_its_seeded_slip() {
    let truth: Vec<Sample> = (0..400)
        .map(|i| {
            let a = 0.01 * f64::from(i);
            sample(0.5 * f64::from(i), 5.0 * a.sin(), 5.0 - 5.0 * a.cos(), a)
        })
        .collect();
    // No noise: the truth itself (composing the relative steps again: 1e-12 m).
    let exact = SlipModel { seed: 3, slip_mean: 0.0, slip_sigma: 0.0, heading_sigma_deg: 0.0 };
    let odo = made_odometry(&truth, &exact);
    for (o, t) in odo.iter().zip(&truth) {
        assert!((o.x_m - t.x_m).abs() < 1e-12 && (o.y_m - t.y_m).abs() < 1e-12);
        assert!(wrap_angle(o.heading_rad - t.heading_rad).abs() < 1e-12);
        assert_eq!(o.t_s, t.t_s);
    }
    // A constant slip of 20 %: each step 1/0.8 times the truth's, the turns unchanged, so
    // the arc length is 1.25 times the truth's (chords of a circle: exactly).
    let slip = SlipModel { seed: 3, slip_mean: 0.2, slip_sigma: 0.0, heading_sigma_deg: 0.0 };
    let odo = made_odometry(&truth, &slip);
    let length = |p: &[Sample]| {
        p.windows(2).map(|w| (w[1].x_m - w[0].x_m).hypot(w[1].y_m - w[0].y_m)).sum::<f64>()
    };
    assert!((length(&odo) / length(&truth) - 1.25).abs() < 1e-12);
    // Seeded: the same seed gives the same bits, another seed another odometry; the drawn
    // slip has the asked mean (10,000 steps: 3 sigma of the mean is 0.001).
    let noisy = SlipModel::DEFAULT;
    assert_eq!(made_odometry(&truth, &noisy), made_odometry(&truth, &noisy));
    assert_ne!(
        made_odometry(&truth, &noisy),
        made_odometry(&truth, &SlipModel { seed: 2, ..noisy })
    );
    let line: Vec<Sample> =
        (0..10_001).map(|i| sample(f64::from(i), 0.01 * f64::from(i), 0.0, 0.0)).collect();
    let no_turn = SlipModel { heading_sigma_deg: 0.0, ..noisy };
    let odo = made_odometry(&line, &no_turn);
    let mean_ratio = odo.last().unwrap().x_m / line.last().unwrap().x_m;
    // E[1 / (1 − s)] for s ~ N(0.04, 0.03): 1/0.96 · (1 + 0.03²/0.96² + …) ≈ 1.04268.
    assert!((mean_ratio - 1.04268).abs() < 0.0015, "{mean_ratio}");
    // Placed at another start, a track keeps its shape.
    let start = sample(0.0, 10.0, -3.0, 1.0);
    let placed = align_start(&truth, &start);
    assert!((placed[0].x_m - 10.0).abs() < 1e-12 && (placed[0].heading_rad - 1.0).abs() < 1e-12);
    let d = |p: &[Sample], i: usize| (p[i].x_m - p[0].x_m).hypot(p[i].y_m - p[0].y_m);
    assert!((d(&placed, 250) - d(&truth, 250)).abs() < 1e-12);
}

#[test]
fn extrinsic_rotations_give_the_camera_angles_back() {
    // For cameras built by pmslam-depth (its own rotation), the angles come back (1e-9 deg:
    // a few ulps of the trigonometry).
    for (yaw, pitch, roll) in [
        (0.0, 30.0, 0.0),
        (0.0, 17.9, 0.0),
        (12.5, 28.3, -3.0),
        (-170.0, -20.0, 175.0),
        (90.0, 89.0, 45.0),
        (-45.0, 0.0, -90.0),
    ] {
        let camera = Camera::new(CameraParams {
            yaw_deg: yaw,
            pitch_deg: pitch,
            roll_deg: roll,
            ..CameraParams::PAPER
        })
        .unwrap();
        let m = camera.rover_from_camera().rotation.to_rotation_matrix();
        let r = m.matrix();
        let rows = [0, 1, 2].map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]);
        let (y, p, ro) = angles_from_rotation(rows);
        assert!(
            (y - yaw).abs() < 1e-9 && (p - pitch).abs() < 1e-9 && (ro - roll).abs() < 1e-9,
            "{yaw} {pitch} {roll}: {y} {p} {ro}"
        );
    }
    // The quaternion's matrix is nalgebra's.
    let q = [0.572, 0.572, -0.416, -0.416];
    let ours = rotation_from_quaternion(q);
    let theirs = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]))
        .to_rotation_matrix();
    for i in 0..3 {
        for j in 0..3 {
            assert!((ours[i][j] - theirs[(i, j)]).abs() < 1e-12);
        }
    }
    // Katwijk's LocCam: the published quaternion turned by the IMU's π yaw looks 17.9° down,
    // straight ahead, level.
    let yaw_pi = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]];
    let (y, p, r) = angles_from_rotation(mat_mul(yaw_pi, ours));
    assert!(y.abs() < 0.01 && (p - 17.945).abs() < 0.01 && r.abs() < 0.01, "{y} {p} {r}");
}

#[test]
fn camera_keys_overlay_key_by_key_and_intrinsics_as_a_whole() {
    let base = CameraKeys {
        height_m: Some(1.0),
        pitch_deg: Some(20.0),
        ..CameraKeys::pinhole(400.0, 400.0, 250.0, 190.0)
    };
    let over = CameraKeys {
        pitch_deg: Some(15.0),
        hfov_deg: Some(60.0),
        vfov_deg: Some(45.0),
        ..CameraKeys::default()
    };
    let merged = base.overlaid(&over);
    assert_eq!((merged.height_m, merged.pitch_deg), (Some(1.0), Some(15.0)));
    assert_eq!((merged.hfov_deg, merged.fx_px, merged.cx_px), (Some(60.0), None, None));
    assert_eq!(base.overlaid(&CameraKeys::default()), base);
    assert_eq!(over.set_keys(), vec!["pitch_deg", "hfov_deg", "vfov_deg"]);
}
