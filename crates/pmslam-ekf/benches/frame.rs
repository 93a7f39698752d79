//! One frame of 20 measurements on maps of 50, 200 and 1000 landmarks, against the memory
//! bandwidth of this machine.
//!
//! - `update_frame/{50,200,1000}`: `Ekf::update_frame` with 20 known measurements (the batched
//!   path: the covariance is touched about once per frame).
//! - `update_x20/1000`: the same 20 measurements as 20 `Ekf::update` calls (the covariance is
//!   touched once per measurement), for comparison.
//! - `update_frame_large/2000x300`: the SURF-only replay's regime (issue #7): 2000 landmarks
//!   (state 4003) and 300 known measurements in one frame, so the rank-600 update and the
//!   O(n·m²) sequential part dominate. Run it alone with
//!   `cargo bench -p pmslam-ekf --bench frame -- update_frame_large`; `RAYON_NUM_THREADS=1`
//!   gives the one-thread time.
//! - `copy_covariance/1000`: copying one 2003×2003 f64 buffer (32 MB) into another, the
//!   bandwidth yardstick: one "touch" (read + write) of the covariance.
//!
//! Run: `CARGO_TARGET_DIR=/work/target-ekf cargo bench -p pmslam-ekf --bench frame`. After the
//! runs it prints a summary: ms per frame, the fitted exponent of the cost against the state
//! size (least-squares log-log slope over the three sizes), and the 1000-landmark frame against
//! the bandwidth bound (20 × the copy time, i.e. touching the covariance once per measurement).
#![allow(missing_docs)]

mod common;

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, BenchmarkId, Criterion, Throughput, criterion_group};
use pmslam_ekf::{Ekf, Measurement};
use std::hint::black_box;
use std::time::Duration;

const MEASUREMENTS_PER_FRAME: usize = 20;
const MAP_SIZES: [usize; 3] = [50, 200, 1000];
/// Landmarks and measurements per frame of the large case (the SURF-only replay's regime).
const LARGE: (usize, usize) = (2000, 300);

/// A filter with `landmarks` landmarks, built the way a traverse builds it (augment after
/// predicts), and a frame of 20 measurements spread over the state.
fn setup(landmarks: usize) -> (Ekf, Vec<Measurement>) {
    setup_with(landmarks, MEASUREMENTS_PER_FRAME)
}

/// [`setup`] with `per_frame` measurements (at most one per landmark).
fn setup_with(landmarks: usize, per_frame: usize) -> (Ekf, Vec<Measurement>) {
    let (ekf, frame) =
        common::map_and_frame(landmarks, per_frame).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(frame.len(), per_frame, "one measurement per landmark at most");
    (ekf, frame)
}

/// A benchmark group of `samples` samples after 1 s of warm-up, measuring for `seconds`.
fn group<'a>(
    c: &'a mut Criterion,
    name: &str,
    samples: usize,
    seconds: u64,
) -> BenchmarkGroup<'a, WallTime> {
    let mut group = c.benchmark_group(name);
    group
        .sample_size(samples)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(seconds));
    group
}

/// Benchmarks `Ekf::update_frame` on a filter with `landmarks` landmarks and a frame of
/// `per_frame` known measurements, all of which it must accept. The covariance shrinks a little
/// with every repetition of the same frame, but the cost does not depend on the values: every
/// iteration does the full work (no gate).
fn bench_update_frame(
    group: &mut BenchmarkGroup<'_, WallTime>,
    id: BenchmarkId,
    (landmarks, per_frame): (usize, usize),
) {
    let (mut ekf, measurements) = setup_with(landmarks, per_frame);
    group.bench_with_input(id, &measurements, |b, ms| {
        b.iter(|| {
            let report = ekf.update_frame(black_box(ms)).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(report.accepted, per_frame);
            report.nis_sum
        })
    });
}

fn frame(c: &mut Criterion) {
    let mut update_frame = group(c, "update_frame", 20, 4);
    for &landmarks in &MAP_SIZES {
        let id = BenchmarkId::from_parameter(landmarks);
        bench_update_frame(&mut update_frame, id, (landmarks, MEASUREMENTS_PER_FRAME));
    }
    update_frame.finish();

    let mut update_x20 = group(c, "update_x20", 10, 6);
    let landmarks = 1000;
    let (mut ekf, measurements) = setup(landmarks);
    update_x20.bench_with_input(BenchmarkId::from_parameter(landmarks), &measurements, |b, ms| {
        b.iter(|| {
            let mut total = 0.0;
            for m in ms {
                total +=
                    ekf.update(black_box(m)).unwrap_or_else(|e| panic!("{e}")).nis.unwrap_or(0.0);
            }
            total
        })
    });
    update_x20.finish();

    let mut update_frame_large = group(c, "update_frame_large", 10, 10);
    let (landmarks, per_frame) = LARGE;
    let id = BenchmarkId::from_parameter(format!("{landmarks}x{per_frame}"));
    bench_update_frame(&mut update_frame_large, id, LARGE);
    update_frame_large.finish();

    let n = 3 + 2 * 1000;
    let source = vec![1.0f64; n * n];
    let mut destination = vec![0.0f64; n * n];
    let mut copy_covariance = group(c, "copy_covariance", 20, 3);
    copy_covariance.throughput(Throughput::Bytes((n * n * std::mem::size_of::<f64>()) as u64));
    copy_covariance.bench_function(BenchmarkId::from_parameter(1000), |b| {
        b.iter(|| {
            destination.copy_from_slice(black_box(&source));
            destination[n]
        })
    });
    copy_covariance.finish();
}

criterion_group!(benches, frame);

/// Median time (ns) of a finished benchmark, read from criterion's `estimates.json` (a plain
/// string search: the bench has no JSON dependency).
fn median_ns(criterion_dir: &std::path::Path, id: &str) -> Option<f64> {
    let text =
        std::fs::read_to_string(criterion_dir.join(id).join("new").join("estimates.json")).ok()?;
    let median = &text[text.find("\"median\"")?..];
    let value = &median[median.find("\"point_estimate\":")? + "\"point_estimate\":".len()..];
    value[..value.find([',', '}'])?].trim().parse().ok()
}

/// Prints the fitted cost exponent and the bandwidth comparison from the stored medians.
fn summary() {
    // criterion writes to <target dir>/criterion; the bench runs from <target dir>/release/deps.
    let Some(dir) = std::env::current_exe()
        .ok()
        .and_then(|exe| Some(exe.parent()?.parent()?.parent()?.join("criterion")))
    else {
        return;
    };
    summary_large(&dir);
    let points: Vec<(f64, f64)> = MAP_SIZES
        .iter()
        .filter_map(|&l| Some(((3 + 2 * l) as f64, median_ns(&dir, &format!("update_frame/{l}"))?)))
        .collect();
    if points.len() < 2 {
        return;
    }
    // Least-squares slope of ln(time) against ln(state size).
    let k = points.len() as f64;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), &(n, t)| (a + n.ln(), b + t.ln()));
    let (mx, my) = (sx / k, sy / k);
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), &(n, t)| {
        (a + (n.ln() - mx) * (t.ln() - my), b + (n.ln() - mx).powi(2))
    });
    println!("\n== summary ==");
    for &(n, t) in &points {
        println!("state size {n:>5}: {:.3} ms per frame of {MEASUREMENTS_PER_FRAME}", t * 1e-6);
    }
    println!("fitted exponent of cost vs state size (log-log slope): {:.2}", sxy / sxx);
    let largest = points.last().map(|p| p.1).unwrap_or(f64::NAN);
    if let Some(copy) = median_ns(&dir, "copy_covariance/1000") {
        let bytes = (2003.0f64 * 2003.0 * 8.0) * 2.0; // one read + one write of the covariance
        println!(
            "copy of the 32 MB covariance: {:.3} ms ({:.1} GB/s counting read + write)",
            copy * 1e-6,
            bytes / copy
        );
        println!(
            "bound for touching it once per measurement ({MEASUREMENTS_PER_FRAME} touches): {:.1} ms; \
             update_frame/1000 is {:.2}x that bound and {:.2}x one touch",
            MEASUREMENTS_PER_FRAME as f64 * copy * 1e-6,
            largest / (MEASUREMENTS_PER_FRAME as f64 * copy),
            largest / copy
        );
        if let Some(x20) = median_ns(&dir, "update_x20/1000") {
            println!(
                "20 single updates at 1000 landmarks: {:.1} ms ({:.2}x the once-per-measurement bound)",
                x20 * 1e-6,
                x20 / (MEASUREMENTS_PER_FRAME as f64 * copy)
            );
        }
    }
}

/// The large case's time and its flop rate (2·m·n² for the rank-2m update plus 4·n·m² for the
/// sequential part).
fn summary_large(dir: &std::path::Path) {
    let (landmarks, per_frame) = LARGE;
    let Some(t) = median_ns(dir, &format!("update_frame_large/{landmarks}x{per_frame}")) else {
        return;
    };
    let (n, m) = ((3 + 2 * landmarks) as f64, per_frame as f64);
    let flops = 2.0 * m * n * n + 4.0 * n * m * m;
    println!(
        "large frame ({landmarks} landmarks, {per_frame} measurements): {:.1} ms, {:.1} GFLOP/s \
         ({:.2} GFLOP)",
        t * 1e-6,
        flops / t,
        flops * 1e-9
    );
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    summary();
}
