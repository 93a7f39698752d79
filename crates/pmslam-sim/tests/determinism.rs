//! The same recipe renders the same bytes: on a rerun, and with 1 or 2 rayon threads.
// Test helpers outside #[test] functions: a panic is the failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use pmslam_sim::dataset::fnv1a64;
use pmslam_sim::{Recipe, Scene};

/// The tiny recipe at 128x128 with sensor noise on (noise must be deterministic too).
fn recipe() -> Recipe {
    let text = pmslam_sim::recipe::EXAMPLE_TINY
        .replace("width_px = 64", "width_px = 128")
        .replace("height_px = 64", "height_px = 128");
    let mut r = Recipe::from_toml_str(&text, "tiny-128").unwrap();
    r.render.noise_sigma = 2.0;
    r
}

/// Builds the scene and hashes every frame, inside a pool of `threads` threads.
fn frame_hashes(threads: usize) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let scene = Scene::build(recipe()).unwrap();
        (0..scene.frame_count()).map(|i| fnv1a64(scene.render_frame(i).unwrap().as_raw())).collect()
    })
}

#[test]
fn rerun_and_thread_count_give_identical_bytes() {
    let one = frame_hashes(1);
    let two = frame_hashes(2);
    let again = frame_hashes(2);
    assert_eq!(one, two, "1 vs 2 threads");
    assert_eq!(two, again, "rerun");
    // Frames differ from each other (the rover moves), so the hash is not of a constant.
    assert_ne!(one[0], one[1]);
}

#[test]
fn a_different_seed_gives_a_different_frame() {
    let mut r = recipe();
    let a = fnv1a64(Scene::build(r.clone()).unwrap().render_frame(0).unwrap().as_raw());
    r.seed += 1;
    let b = fnv1a64(Scene::build(r).unwrap().render_frame(0).unwrap().as_raw());
    assert_ne!(a, b);
}

#[test]
fn serial_and_parallel_rendering_give_identical_bytes() {
    let scene = Scene::build(recipe()).unwrap();
    for i in 0..scene.frame_count() {
        assert_eq!(
            scene.render_frame(i).unwrap(),
            scene.render_frame_serial(i).unwrap(),
            "frame {i}"
        );
    }
}
