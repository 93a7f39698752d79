//! The integral image (summed-area table) that makes every SURF box filter cost four lookups.

use image::GrayImage;

/// Summed-area table of an 8-bit image: `at(x, y)` = sum of the pixels in columns `0..x`
/// and rows `0..y` (a `(width + 1) x (height + 1)` table with a zero first row and column).
///
/// Sums are kept as `u32` with wrapping arithmetic: a box sum computed by wrapping
/// subtraction is exact whenever the true sum fits in `u32`, i.e. for every box of fewer than
/// 2^32 / 255 ≈ 16.8 million pixels, whatever the image size. The table is reused across frames
/// ([`IntegralImage::compute`] keeps its allocation).
#[derive(Debug, Clone, Default)]
pub struct IntegralImage {
    width: usize,
    height: usize,
    data: Vec<u32>,
}

impl IntegralImage {
    /// An empty table (0x0); fill it with [`IntegralImage::compute`].
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The table of `image`.
    #[must_use]
    pub fn from_gray(image: &GrayImage) -> Self {
        let mut table = Self::new();
        table.compute(image);
        table
    }

    /// Recomputes the table for `image`, reusing the allocation.
    pub fn compute(&mut self, image: &GrayImage) {
        let (w, h) = (image.width() as usize, image.height() as usize);
        self.width = w;
        self.height = h;
        let stride = w + 1;
        self.data.clear();
        self.data.resize(stride * (h + 1), 0);
        let pixels = image.as_raw();
        for y in 0..h {
            let (above, rest) = self.data.split_at_mut((y + 1) * stride);
            let above = &above[y * stride..];
            let row = &mut rest[..stride];
            let src = &pixels[y * w..(y + 1) * w];
            let mut run = 0u32;
            for x in 0..w {
                run = run.wrapping_add(u32::from(src[x]));
                row[x + 1] = above[x + 1].wrapping_add(run);
            }
        }
    }

    /// Image width in pixels.
    #[must_use]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height in pixels.
    #[must_use]
    pub fn height(&self) -> usize {
        self.height
    }

    /// Row stride of [`IntegralImage::data`] (`width + 1`).
    #[must_use]
    pub(crate) fn stride(&self) -> usize {
        self.width + 1
    }

    /// The raw table, row-major with stride `width + 1`.
    #[must_use]
    pub(crate) fn data(&self) -> &[u32] {
        &self.data
    }

    /// Sum of the pixels in columns `x0..x1` and rows `y0..y1` (half-open); the box is clipped
    /// to the image, so parts outside count as zero and an empty box sums to 0.
    #[must_use]
    pub fn box_sum(&self, x0: isize, y0: isize, x1: isize, y1: isize) -> u32 {
        let cx = |v: isize| v.clamp(0, self.width as isize) as usize;
        let cy = |v: isize| v.clamp(0, self.height as isize) as usize;
        let (x0, x1, y0, y1) = (cx(x0), cx(x1), cy(y0), cy(y1));
        if x1 <= x0 || y1 <= y0 {
            return 0;
        }
        let s = self.stride();
        let d = &self.data;
        d[y1 * s + x1]
            .wrapping_sub(d[y0 * s + x1])
            .wrapping_sub(d[y1 * s + x0])
            .wrapping_add(d[y0 * s + x0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        // Against the direct sum (exact integers: no tolerance).
        #[test]
        fn box_sum_equals_the_direct_sum(
            w in 1u32..20, h in 1u32..20, seed in any::<u64>(),
            x0 in -3isize..25, y0 in -3isize..25, dx in 0isize..25, dy in 0isize..25,
        ) {
            let mut state = seed | 1;
            let img = GrayImage::from_fn(w, h, |_, _| {
                state ^= state << 13; state ^= state >> 7; state ^= state << 17;
                image::Luma([(state & 0xff) as u8])
            });
            let table = IntegralImage::from_gray(&img);
            let (x1, y1) = (x0 + dx, y0 + dy);
            let mut direct = 0u32;
            for y in y0.max(0)..y1.min(h as isize) {
                for x in x0.max(0)..x1.min(w as isize) {
                    direct += u32::from(img.get_pixel(x as u32, y as u32)[0]);
                }
            }
            prop_assert_eq!(table.box_sum(x0, y0, x1, y1), direct);
        }
    }

    #[test]
    fn box_sums_stay_exact_past_u32_overflow_of_the_table() {
        // 4200 x 4200 white pixels: the table's last entry (4.5e9) wraps, boxes stay exact.
        let img = GrayImage::from_pixel(4200, 4200, image::Luma([255]));
        let table = IntegralImage::from_gray(&img);
        assert_eq!(table.box_sum(4100, 4100, 4200, 4200), 255 * 100 * 100);
        assert_eq!(table.box_sum(0, 0, 4200, 16), 255 * 4200 * 16);
    }
}
