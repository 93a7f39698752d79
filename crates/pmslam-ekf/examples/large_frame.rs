//! Profiling aid for the large-map regime of the SURF-only replay (issue #7): builds a map of
//! `LANDMARKS` landmarks (default 2000) and runs `FRAMES` (default 10) frames of `PER_FRAME`
//! (default 300) known measurements, printing the wall time of each frame. Meant for
//! `perf stat` / `perf record` (run it with `FRAMES=0` to measure the setup alone).
//!
//! `CARGO_TARGET_DIR=/work/target-ekf cargo run --release -p pmslam-ekf --example large_frame`

#[path = "../benches/common/mod.rs"]
mod common;

use std::time::Instant;

fn var(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn main() -> Result<(), pmslam_ekf::EkfError> {
    let (landmarks, frames, per_frame) =
        (var("LANDMARKS", 2000), var("FRAMES", 10), var("PER_FRAME", 300));
    let (mut ekf, frame) = common::map_and_frame(landmarks, per_frame)?;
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
