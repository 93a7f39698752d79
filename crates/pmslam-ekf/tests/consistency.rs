//! Filter consistency in simulation with known truth: the paper's circular traverse (radius
//! 10 m, 145 steps), ground landmarks around it, noisy odometry and measurements drawn from the
//! very noise models the filter assumes, 50 seeded Monte Carlo runs.
//!
//! Writes a plot-ready CSV to `$CARGO_TARGET_TMPDIR/pmslam-ekf-consistency.csv`: per step, run
//! 0's pose error with its ±3σ, and the Monte Carlo average NEES and NIS with their 95 % bounds.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

mod common;

use common::{nees, noisy_odometry, pose_error};
use nalgebra::{Matrix2, Vector2};
use pmslam_ekf::model::{motion, observe};
use pmslam_ekf::stats::mean_chi_square_bounds;
use pmslam_ekf::{Ekf, EkfConfig, Measurement, Odometry, OdometryNoise, Pose2};
use rand::{Rng, SeedableRng};
use rand_distr::{Normal, StandardNormal};
use rand_pcg::Pcg64;
use std::f64::consts::{PI, TAU};
use std::fmt::Write as _;

const RUNS: usize = 50;
const STEPS: usize = 145;
const RADIUS_M: f64 = 10.0;
const LANDMARK_COUNT: usize = 150;
const LANDMARK_RING_M: (f64, f64) = (7.0, 14.0);
/// Sensor footprint: the paper's camera sees the ground from 2 m to ~7.45 m ahead within its
/// 30° horizontal field of view; a wedge of that range and half-angle stands in for it.
const FOOTPRINT_RANGE_M: (f64, f64) = (2.0, 7.5);
const FOOTPRINT_HALF_ANGLE_RAD: f64 = 15.0 * PI / 180.0;
/// Direct-Depth-like noise: grows with range, more along the view direction than across it.
const SIGMA_FORWARD_M: (f64, f64) = (0.02, 0.01); // σ = a + b·range
const SIGMA_LATERAL_M: (f64, f64) = (0.01, 0.004);
/// The simulated odometry noise, which the filter is also given. Heading drift of 0.25°/m and
/// 2 % of the turn keeps the heading uncertainty (3σ at most ≈ 0.06 rad over the loop) in the
/// range where the EKF's linearisation holds; with 0.5°/m or more the EKF shows its well-known
/// over-confidence from heading linearisation (time-averaged NEES 3.5-3.7 instead of 3 on the
/// seeds tried; Bailey et al., ICRA 2006, "Consistency of the EKF-SLAM algorithm").
const SIM_ODOMETRY_NOISE: OdometryNoise = OdometryNoise {
    trans_var_per_m2: 0.05 * 0.05,
    trans_var_per_rad2: 1e-4,
    rot_var_per_rad2: 0.02 * 0.02,
    rot_var_per_m2: (0.25 * PI / 180.0) * (0.25 * PI / 180.0),
    trans_floor_m2: 1e-8,
    rot_floor_rad2: 1e-8,
};
/// Two-sided 95 % bounds, as the issue asks.
const CONFIDENCE: f64 = 0.95;
/// Required share of time steps with the average inside its bounds (the 90 %).
const REQUIRED_FRACTION: f64 = 0.9;
const MAP_SEED: u64 = 0x00C1_4C1E;
const RUN_SEED: u64 = 0x5EED_0000;
/// Base of the seed sweep (its seeds are `SWEEP_SEED + 1000·k`, the values explored while
/// choosing the noise levels).
const SWEEP_SEED: u64 = 1000;

fn measurement_covariance(p_in_rover: Vector2<f64>) -> Matrix2<f64> {
    let range = p_in_rover.norm();
    let sf = SIGMA_FORWARD_M.0 + SIGMA_FORWARD_M.1 * range;
    let sl = SIGMA_LATERAL_M.0 + SIGMA_LATERAL_M.1 * range;
    // Rotate the (along-ray, across-ray) ellipse into the rover frame.
    let (s, c) = p_in_rover.y.atan2(p_in_rover.x).sin_cos();
    let rot = Matrix2::new(c, -s, s, c);
    rot * Matrix2::new(sf * sf, 0.0, 0.0, sl * sl) * rot.transpose()
}

fn in_footprint(p: Vector2<f64>) -> bool {
    let range = p.norm();
    p.x > 0.0
        && range >= FOOTPRINT_RANGE_M.0
        && range <= FOOTPRINT_RANGE_M.1
        && p.y.atan2(p.x).abs() <= FOOTPRINT_HALF_ANGLE_RAD
}

fn gaussian2(rng: &mut Pcg64, cov: &Matrix2<f64>) -> Vector2<f64> {
    let l = cov.cholesky().unwrap().l();
    l * Vector2::new(rng.sample(StandardNormal), rng.sample(StandardNormal))
}

/// Per-step sums over the Monte Carlo runs, plus run 0's trace for the CSV.
struct Tally {
    nees_sum: Vec<f64>,
    nis_sum: Vec<f64>,
    nis_count: Vec<usize>,
    run0: Vec<([f64; 3], [f64; 3])>, // (error, sigma)
    measurements: usize,
    rejected: usize,
}

/// Runs the Monte Carlo simulation with run seeds `run_seed + run`. `filter_r_scale` multiplies
/// the measurement covariance handed to the filter (1 = the truth's; anything else is a
/// mis-tuned filter); `gate_nis` is the filter's gate.
///
/// The rover starts at a known pose (zero initial covariance, as in the paper): pose errors then
/// come from the process and measurement noise alone. (A random initial pose error persists
/// for the whole run, since global position and heading are unobservable in SLAM, so one
/// unlucky draw would shift a whole run's NEES.)
fn simulate(run_seed: u64, filter_r_scale: f64, gate_nis: Option<f64>) -> Tally {
    let mut map_rng = Pcg64::seed_from_u64(MAP_SEED);
    let landmarks: Vec<Vector2<f64>> = (0..LANDMARK_COUNT)
        .map(|_| {
            // Uniform in area over the ring.
            let r2 = map_rng.random_range(LANDMARK_RING_M.0.powi(2)..LANDMARK_RING_M.1.powi(2));
            let a = map_rng.random_range(0.0..TAU);
            Vector2::new(r2.sqrt() * a.cos(), r2.sqrt() * a.sin())
        })
        .collect();
    let config = EkfConfig { odometry_noise: SIM_ODOMETRY_NOISE, gate_nis, ..EkfConfig::default() };
    let noise: OdometryNoise = config.odometry_noise;
    let step_m = TAU * RADIUS_M / STEPS as f64;
    let command = Odometry::new(step_m, 0.0, TAU / STEPS as f64);
    let start = Pose2::new(RADIUS_M, 0.0, PI / 2.0);

    let mut tally = Tally {
        nees_sum: vec![0.0; STEPS],
        nis_sum: vec![0.0; STEPS],
        nis_count: vec![0; STEPS],
        run0: Vec::with_capacity(STEPS),
        measurements: 0,
        rejected: 0,
    };
    for run in 0..RUNS {
        let mut rng = Pcg64::seed_from_u64(run_seed + run as u64);
        let unit = Normal::new(0.0, 1.0).unwrap();
        let mut truth = start;
        let mut ekf = Ekf::new(config, start, [[0.0; 3]; 3]).unwrap();
        for step in 0..STEPS {
            // The truth follows the command plus noise from the filter's own model.
            truth = motion(truth, noisy_odometry(&mut rng, &unit, &noise, command));
            let mut measurements = Vec::new();
            for (id, &l) in landmarks.iter().enumerate() {
                let p_true = observe(truth, l);
                if !in_footprint(p_true) {
                    continue;
                }
                let r = measurement_covariance(p_true);
                let z = p_true + gaussian2(&mut rng, &r);
                let rf = r * filter_r_scale;
                measurements.push(Measurement {
                    id: id as u64,
                    p_landmark_in_rover: [z.x, z.y],
                    covariance: [[rf[(0, 0)], rf[(0, 1)]], [rf[(1, 0)], rf[(1, 1)]]],
                });
            }
            let report = ekf.step(command, &measurements).unwrap();
            tally.nis_sum[step] += report.nis_sum;
            tally.nis_count[step] += report.nis_count;
            tally.measurements += report.nis_count;
            tally.rejected += report.rejected;

            let error = pose_error(truth, ekf.world_from_rover());
            let p = ekf.pose_covariance();
            tally.nees_sum[step] += nees(&error, &p);
            if run == 0 {
                tally.run0.push((
                    [error.x, error.y, error.z],
                    [p[(0, 0)].sqrt(), p[(1, 1)].sqrt(), p[(2, 2)].sqrt()],
                ));
            }
        }
        // Sanity of the map itself: every landmark ends within 2.5 m of its truth (the largest
        // position 3σ seen is ~0.3 m; this only catches a map gone wrong).
        for &id in ekf.landmark_ids() {
            let l = ekf.p_landmark_in_world(id).unwrap();
            assert!(
                (Vector2::new(l[0], l[1]) - landmarks[id as usize]).norm() < 2.5,
                "landmark {id} run {run}"
            );
        }
    }
    tally
}

struct Fractions {
    nees_inside: f64,
    nis_inside: f64,
    csv: String,
}

fn evaluate(tally: &Tally) -> Fractions {
    let (nees_lo, nees_hi) = mean_chi_square_bounds(CONFIDENCE, 3.0, RUNS).unwrap();
    let mut csv = String::from(
        "step,err_x_m,err_y_m,err_heading_rad,sigma3_x_m,sigma3_y_m,sigma3_heading_rad,\
         nees_mean,nees_lo,nees_hi,nis_mean,nis_lo,nis_hi,nis_count\n",
    );
    let (mut nees_in, mut nis_in, mut nis_steps) = (0usize, 0usize, 0usize);
    for step in 0..STEPS {
        let nees = tally.nees_sum[step] / RUNS as f64;
        if (nees_lo..=nees_hi).contains(&nees) {
            nees_in += 1;
        }
        let count = tally.nis_count[step];
        let (mut nis, mut lo, mut hi) = (f64::NAN, f64::NAN, f64::NAN);
        if count > 0 {
            // The average of `count` independent χ²(2) values: bounds from χ²(2·count).
            (lo, hi) = mean_chi_square_bounds(CONFIDENCE, 2.0, count).unwrap();
            nis = tally.nis_sum[step] / count as f64;
            nis_steps += 1;
            if (lo..=hi).contains(&nis) {
                nis_in += 1;
            }
        }
        let (e, s) = tally.run0[step];
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{nees},{nees_lo},{nees_hi},{nis},{lo},{hi},{count}",
            step + 1,
            e[0],
            e[1],
            e[2],
            3.0 * s[0],
            3.0 * s[1],
            3.0 * s[2]
        )
        .unwrap();
    }
    Fractions {
        nees_inside: nees_in as f64 / STEPS as f64,
        nis_inside: nis_in as f64 / nis_steps as f64,
        csv,
    }
}

/// Time-and-run mean of the NEES (3 for a consistent filter).
fn grand_mean_nees(tally: &Tally) -> f64 {
    tally.nees_sum.iter().sum::<f64>() / (RUNS * STEPS) as f64
}

#[test]
fn average_nees_and_nis_stay_inside_their_95_percent_bounds() {
    // Gating off: on clean Gaussian data a 95 % gate throws away 5 % of good measurements, the
    // ones with the largest innovations, which makes the filter measurably over-confident
    // (see `the_95_percent_gate_rejects_about_5_percent_of_clean_measurements`).
    let tally = simulate(RUN_SEED, 1.0, None);
    let f = evaluate(&tally);
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("pmslam-ekf-consistency.csv");
    std::fs::write(&path, &f.csv).unwrap();
    eprintln!(
        "NEES inside [2.36, 3.72] at {:.1} % of steps, NIS inside its bounds at {:.1} %, {} measurements, \
         grand mean NEES {:.3}; CSV at {}",
        100.0 * f.nees_inside,
        100.0 * f.nis_inside,
        tally.measurements,
        grand_mean_nees(&tally),
        path.display()
    );
    assert!(
        f.nees_inside >= REQUIRED_FRACTION,
        "NEES inside bounds at only {:.3} of steps",
        f.nees_inside
    );
    assert!(
        f.nis_inside >= REQUIRED_FRACTION,
        "NIS inside bounds at only {:.3} of steps",
        f.nis_inside
    );
    // Enough measurements that the NIS check means something (≈ 3.5 per step and run).
    assert!(tally.measurements > RUNS * STEPS * 3, "{} measurements", tally.measurements);
}

#[test]
fn grand_mean_nees_over_ten_seeds_is_three() {
    // The per-step criterion above is strongly correlated in time (an unobservable error, once
    // made, persists for the rest of a run), so whether one seed passes it is partly luck. The
    // grand mean over 10 seeds × 50 runs × 145 steps is the robust statistic: 500 independent
    // runs, each run's time-mean NEES has a spread of ≈ 1.3 (measured over these seeds), so its
    // standard error is ≈ 0.06; [2.8, 3.2] is about ±3 standard errors around 3.
    let seeds = 10;
    let mut total = 0.0;
    let mut passing = 0;
    for k in 0..seeds {
        let tally = simulate(SWEEP_SEED + 1000 * k, 1.0, None);
        let f = evaluate(&tally);
        let mean = grand_mean_nees(&tally);
        eprintln!(
            "seed {k}: NEES inside {:.3}, NIS inside {:.3}, mean NEES {mean:.3}",
            f.nees_inside, f.nis_inside
        );
        total += mean;
        passing +=
            usize::from(f.nees_inside >= REQUIRED_FRACTION && f.nis_inside >= REQUIRED_FRACTION);
    }
    let grand = total / seeds as f64;
    eprintln!("grand mean NEES {grand:.3}; {passing}/{seeds} seeds meet both 90 % criteria");
    assert!((2.8..=3.2).contains(&grand), "grand mean NEES {grand}");
}

#[test]
fn the_95_percent_gate_rejects_about_5_percent_of_clean_measurements() {
    let tally = simulate(RUN_SEED, 1.0, Some(pmslam_ekf::GATE_CHI2_95_2DOF));
    let share = tally.rejected as f64 / tally.measurements as f64;
    let f = evaluate(&tally);
    eprintln!(
        "gate 5.991: {:.2} % rejected, NEES inside {:.3}, NIS inside {:.3}, mean NEES {:.3}",
        100.0 * share,
        f.nees_inside,
        f.nis_inside,
        grand_mean_nees(&tally)
    );
    // Exactly 5 % for a consistent filter that never gated; gating itself pushes the rate a
    // little higher (≈ 5.9 % measured, a missed correction inflates later innovations). The
    // binomial σ at ~26 000 measurements is 0.14 %, so [4.5 %, 7 %] separates "gating works as
    // designed" from a broken gate (0 % or ≫ 5 %) with a wide margin.
    assert!((0.045..=0.07).contains(&share), "rejected share {share}");
}

#[test]
fn the_check_catches_an_overconfident_filter() {
    // Same simulation, but the filter is told the measurements are twice as precise (variance
    // ×0.25) as they are: the consistency check must fail it, or it proves nothing.
    let tally = simulate(RUN_SEED, 0.25, None);
    let f = evaluate(&tally);
    eprintln!("overconfident: NEES inside {:.3}, NIS inside {:.3}", f.nees_inside, f.nis_inside);
    assert!(f.nis_inside < 0.5, "NIS check did not catch it: {}", f.nis_inside);
    assert!(f.nees_inside < 0.5, "NEES check did not catch it: {}", f.nees_inside);
}
