//! Times SURF detect / describe on one image: `cargo run --release --example time_surf --
//! IMAGE [ITERATIONS [rounded]]`; run under `perf stat -e task-clock` (or compare with `time`) to see
//! CPU time per frame on a loaded machine. Threads: `RAYON_NUM_THREADS`.

use std::path::PathBuf;
use std::time::Instant;

use pmslam_features::surf::{Surf, SurfParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: time_surf IMAGE [ITERATIONS [rounded]]";
    let path = PathBuf::from(args.next().ok_or(usage)?);
    let iterations: usize = args.next().map_or(Ok(50), |s| s.parse())?;
    if iterations == 0 {
        return Err(format!("ITERATIONS must be at least 1; {usage}").into());
    }
    let img = pmslam_features::gray::load_gray(&path)?;
    let mut params = SurfParams::default();
    params.hessian.max_points = Some(1000);
    params.descriptor.exact_sampling = args.next().as_deref() != Some("rounded");
    let mut surf = Surf::new(params)?;
    let mut detect_ms = Vec::new();
    let mut describe_ms = Vec::new();
    let mut n = 0;
    // Inside the pool (as the criterion bench): the parallel loops then start on a worker
    // instead of paying a cross-thread wake-up each.
    let pool = rayon::ThreadPoolBuilder::new().build()?;
    pool.install(|| {
        for _ in 0..iterations {
            let t0 = Instant::now();
            let mut kps = surf.detect(&img);
            let t1 = Instant::now();
            let desc = surf.describe(&mut kps);
            let t2 = Instant::now();
            n = desc.len();
            detect_ms.push((t1 - t0).as_secs_f64() * 1e3);
            describe_ms.push((t2 - t1).as_secs_f64() * 1e3);
        }
    });
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[0])
    };
    let (d, dmin) = median(&mut detect_ms);
    let (e, emin) = median(&mut describe_ms);
    println!(
        "{} points; detect {d:.2} ms (min {dmin:.2}), describe {e:.2} ms (min {emin:.2}), total median {:.2} ms, {} threads",
        n,
        d + e,
        pool.current_num_threads()
    );
    Ok(())
}
