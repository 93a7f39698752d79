//! One 512x512 frame of the paper's circle (`fixtures/circle/recipe.toml`), rendered from
//! frame 36's true pose (the scene is built once, outside that measurement), and the scene
//! build itself (terrain, shadows, pyramid, shading table).
//!
//! `CARGO_TARGET_DIR=/work/target-sim cargo bench -p pmslam-sim --bench render`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pmslam_sim::{Recipe, Scene};

fn render(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/circle/recipe.toml");
    let Ok(recipe) = Recipe::from_path(path.as_ref()) else { return };
    let Ok(scene) = Scene::build(recipe) else { return };
    let mut group = c.benchmark_group("render");
    group.sample_size(20);
    group.bench_function("circle_frame_512", |b| {
        b.iter(|| black_box(scene.render_frame(black_box(36))))
    });
    group.sample_size(10);
    let Ok(recipe) = Recipe::from_path(path.as_ref()) else { return };
    group.bench_function("circle_scene_build", |b| {
        b.iter(|| black_box(Scene::build(black_box(recipe.clone()))))
    });
    group.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
