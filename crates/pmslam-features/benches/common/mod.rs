//! Shared by the benches: the peers' timing image.

use std::path::PathBuf;

use image::GrayImage;

/// `../shared/peers/vision/images/gravel.png` (512 × 512), or a synthetic texture of the same
/// size when the peers' folder is absent.
pub fn gravel() -> GrayImage {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/peers/vision/images/gravel.png");
    match pmslam_features::gray::load_gray(&path) {
        Ok(img) => img,
        Err(e) => {
            eprintln!("{e}; using a synthetic 512x512 texture");
            GrayImage::from_fn(512, 512, |x, y| {
                let (x, y) = (x as f32, y as f32);
                image::Luma([(128.0
                    + 60.0 * (x * 0.31).sin() * (y * 0.23).cos()
                    + 40.0 * (x * 0.07 + y * 0.11).sin()) as u8])
            })
        }
    }
}
