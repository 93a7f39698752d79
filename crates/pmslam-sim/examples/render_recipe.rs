//! Renders a few frames of a recipe and times them: `cargo run --release --example
//! render_recipe -- RECIPE OUT.png [FRAME...]` writes a contact sheet of the frames.
use std::time::Instant;

use pmslam_sim::{Recipe, Scene};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(recipe), Some(out)) = (args.first(), args.get(1)) else {
        return Err("usage: render_recipe RECIPE OUT.png [FRAME...]".into());
    };
    let t = Instant::now();
    let scene = Scene::build(Recipe::from_path(recipe.as_ref())?)?;
    eprintln!("scene built in {:.2} s", t.elapsed().as_secs_f64());
    let indices: Vec<usize> = if args.len() > 2 {
        args[2..].iter().map(|s| s.parse()).collect::<Result<_, _>>()?
    } else {
        vec![0, 24, 48, 72, 96, 120]
    };
    let mut frames = Vec::new();
    for &i in &indices {
        let t = Instant::now();
        frames.push(scene.render_frame(i)?);
        eprintln!("frame {i}: {:.1} ms", 1e3 * t.elapsed().as_secs_f64());
    }
    frames[0].save(format!("{out}.frame0.png"))?;
    let sheet = pmslam_sim::dataset::contact_sheet(&frames, 3, 2, 4);
    sheet.save(out)?;
    Ok(())
}
