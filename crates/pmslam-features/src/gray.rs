//! Getting 8-bit grayscale frames out of files and decoded images.
//!
//! Every detector in this crate works on [`GrayImage`] (8-bit luma). Other pixel formats are
//! either converted ([`to_gray`], [`load_gray`]) or refused ([`to_gray_strict`]):
//!
//! - 8-bit gray is used as is; a gray+alpha image drops its alpha channel.
//! - 16-bit (and float) gray is reduced to 8 bits by the `image` crate's conversion, which
//!   rescales the full range (`v16 / 257`, rounded); detectors lose the low byte.
//! - RGB(A) is converted to luma with the `image` crate's Rec. 709 weights
//!   (`0.2126 R + 0.7152 G + 0.0722 B`); alpha is ignored.

use std::path::Path;

use image::{DynamicImage, GrayImage};

use crate::FeatureError;

/// Converts any decoded image to 8-bit grayscale (see the module page for the rules).
#[must_use]
pub fn to_gray(image: &DynamicImage) -> GrayImage {
    match image {
        DynamicImage::ImageLuma8(gray) => gray.clone(),
        other => other.to_luma8(),
    }
}

/// Accepts only 8-bit grayscale and refuses everything else with
/// [`FeatureError::UnsupportedFormat`].
///
/// # Errors
/// When the image is not `Luma8`; `what` names it in the message.
pub fn to_gray_strict(image: &DynamicImage, what: &str) -> Result<GrayImage, FeatureError> {
    match image {
        DynamicImage::ImageLuma8(gray) => Ok(gray.clone()),
        other => Err(FeatureError::UnsupportedFormat {
            what: what.to_owned(),
            format: format!("{:?}", other.color()),
        }),
    }
}

/// Reads an image file (PNG) and converts it with [`to_gray`].
///
/// # Errors
/// When the file cannot be opened or decoded.
pub fn load_gray(path: &Path) -> Result<GrayImage, FeatureError> {
    let decoded = image::open(path)
        .map_err(|source| FeatureError::Image { path: path.to_path_buf(), source })?;
    Ok(to_gray(&decoded))
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{ImageBuffer, Luma, Rgb};

    #[test]
    fn sixteen_bit_gray_is_rescaled_to_eight_bits() {
        // 65535 -> 255 and 257 * 100 -> 100: the conversion is v / 257 (exact here).
        let img: ImageBuffer<Luma<u16>, Vec<u16>> =
            ImageBuffer::from_raw(2, 1, vec![65535, 25700]).unwrap();
        let gray = to_gray(&DynamicImage::ImageLuma16(img));
        assert_eq!(gray.as_raw(), &vec![255u8, 100]);
    }

    #[test]
    fn rgb_is_converted_to_luma_and_refused_by_the_strict_loader() {
        let img: ImageBuffer<Rgb<u8>, Vec<u8>> =
            ImageBuffer::from_raw(2, 1, vec![255, 255, 255, 0, 255, 0]).unwrap();
        let dynamic = DynamicImage::ImageRgb8(img);
        let gray = to_gray(&dynamic);
        // White stays white; pure green is 0.7152 * 255 = 182.4 (Rec. 709), +-1 for rounding.
        assert_eq!(gray.get_pixel(0, 0)[0], 255);
        assert!((i32::from(gray.get_pixel(1, 0)[0]) - 182).abs() <= 1);
        let err = to_gray_strict(&dynamic, "test.png").unwrap_err();
        assert_eq!(
            err.to_string(),
            "image test.png: unsupported pixel format Rgb8 (expected 8-bit grayscale)"
        );
    }

    #[test]
    fn a_missing_file_names_the_path() {
        let err = load_gray(Path::new("/nonexistent/frame.png")).unwrap_err();
        assert!(err.to_string().starts_with("image /nonexistent/frame.png:"), "{err}");
    }
}
