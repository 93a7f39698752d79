//! Renders a recipe into the dataset cache and reports the time: `cargo run --release
//! --example write_dataset -- RECIPE_OR_DIR CACHE_ROOT [--force]` (what `cargo xtask render`
//! does, without the progress bar).
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(recipe), Some(cache)) = (args.first(), args.get(1)) else {
        return Err("usage: write_dataset RECIPE_OR_DIR CACHE_ROOT [--force]".into());
    };
    let force = args.iter().any(|a| a == "--force");
    let start = Instant::now();
    let dir = pmslam_sim::dataset::ensure_rendered_with_progress(
        recipe.as_ref(),
        cache.as_ref(),
        force,
        &|_, _| {},
    )?;
    println!("{} in {:.2} s", dir.display(), start.elapsed().as_secs_f64());
    Ok(())
}
