//! Profiling aid for the large-map regime of the SURF-only replay (issue #7): builds a map of
//! `LANDMARKS` landmarks (default 2000) and runs `FRAMES` (default 10) frames of `PER_FRAME`
//! (default 300) known measurements, printing the wall time of each frame. Meant for
//! `perf stat` / `perf record` (run it with `FRAMES=0` to measure the setup alone).
//!
//! `CARGO_TARGET_DIR=/work/target-ekf cargo run --release -p pmslam-ekf --example large_frame`

use nalgebra::Vector2;
use pmslam_ekf::model::observe;
use pmslam_ekf::{Ekf, EkfConfig, Measurement, Odometry, Pose2};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::time::Instant;

const R: [[f64; 2]; 2] = [[0.004, 0.0005], [0.0005, 0.002]];

fn var(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn main() -> Result<(), pmslam_ekf::EkfError> {
    let (landmarks, frames, per_frame) =
        (var("LANDMARKS", 2000), var("FRAMES", 10), var("PER_FRAME", 300));
    let mut rng = Pcg64::seed_from_u64(landmarks as u64);
    let config = EkfConfig { gate_nis: None, ..EkfConfig::default() };
    let mut ekf = Ekf::new(
        config,
        Pose2::new(0.0, 0.0, 0.0),
        [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-5]],
    )?;
    for id in 0..landmarks as u64 {
        if id % 10 == 0 {
            ekf.predict(Odometry::new(0.3, 0.0, 0.02))?;
        }
        let m = Measurement {
            id,
            p_landmark_in_rover: [rng.random_range(2.0..8.0), rng.random_range(-2.0..2.0)],
            covariance: R,
        };
        ekf.augment(&m)?;
    }
    let pose = ekf.world_from_rover();
    let step = (landmarks / per_frame.max(1)).max(1);
    let frame: Vec<Measurement> = (0..per_frame.min(landmarks))
        .filter_map(|k| {
            let id = (k * step) as u64;
            let l = ekf.p_landmark_in_world(id)?;
            let z = observe(pose, Vector2::new(l[0], l[1]));
            Some(Measurement { id, p_landmark_in_rover: [z.x + 0.01, z.y - 0.01], covariance: R })
        })
        .collect();
    let mut times = Vec::with_capacity(frames);
    for _ in 0..frames {
        let start = Instant::now();
        let report = ekf.update_frame(&frame)?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
        assert_eq!(report.accepted, frame.len());
    }
    times.sort_by(f64::total_cmp);
    if let (Some(min), Some(median)) = (times.first(), times.get(times.len() / 2)) {
        println!(
            "n = {}, m = {}: {frames} frames, min {min:.1} ms, median {median:.1} ms",
            ekf.state_dim(),
            frame.len()
        );
    }
    Ok(())
}
