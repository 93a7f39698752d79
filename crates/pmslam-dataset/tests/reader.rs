//! The reader against folders written by the writer, then damaged one way each: every error
//! names the file, and the line, key or frame.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test code: a failed unwrap is a failed test"
)]

use std::fs;
use std::path::PathBuf;

use image::GrayImage;
use pmslam_dataset::manifest::{GROUND_TRUTH_FILE, MANIFEST_FILE, ODOMETRY_FILE};
use pmslam_dataset::{BoulderRecord, Dataset, DatasetError, DatasetWriter, Source, TumPose};
use pmslam_depth::{Camera, CameraParams, Pose2};

/// A fresh three-frame 64x64 dataset in its own folder, removed on drop.
struct Fixture {
    dir: PathBuf,
}

fn camera() -> Camera {
    Camera::new(CameraParams { width_px: 64, height_px: 64, ..CameraParams::PAPER }).unwrap()
}

impl Fixture {
    fn new(name: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("pmslam-dataset-test-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let mut w = DatasetWriter::create(&dir, "tiny", camera()).unwrap();
        let mut odometry = Vec::new();
        let mut truth = Vec::new();
        for i in 0..3 {
            let frame = GrayImage::from_fn(64, 64, |x, y| {
                image::Luma([((x * 3 + y * 5 + i * 7) % 256) as u8])
            });
            w.write_frame(i as usize, &frame).unwrap();
            let t = 0.5 * f64::from(i);
            odometry.push(TumPose::planar(
                t,
                Pose2::new(-1.5 + 0.25 * f64::from(i), 0.0, 0.0),
                0.0,
            ));
            truth.push(TumPose::planar(
                t,
                Pose2::new(-1.5 + 0.24 * f64::from(i), 0.01, 0.002),
                0.1,
            ));
        }
        w.write_odometry(&odometry).unwrap();
        w.write_ground_truth(&truth).unwrap();
        let boulder =
            BoulderRecord { x_m: 1.0, y_m: 2.0, ground_z_m: 0.0, top_z_m: 0.2, radius_m: 0.1 };
        w.write_boulders(&[boulder; 12]).unwrap();
        w.finish(Some(Source {
            generator: "test".into(),
            recipe_hash: None,
            renderer_version: None,
            ..Source::default()
        }))
        .unwrap();
        Self { dir }
    }

    fn frame(&self, i: usize) -> PathBuf {
        self.dir.join("frames").join(format!("{i:06}.png"))
    }

    /// Rewrites a text file through `edit`.
    fn edit(&self, file: &str, edit: impl FnOnce(String) -> String) {
        let path = self.dir.join(file);
        let text = fs::read_to_string(&path).unwrap();
        fs::write(&path, edit(text)).unwrap();
    }

    fn open_err(&self) -> String {
        Dataset::open(&self.dir).err().map(|e| e.to_string()).unwrap_or_else(|| "opened".into())
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.dir);
    }
}

#[test]
fn opens_what_the_writer_wrote_and_loads_frames_lazily() {
    let f = Fixture::new("ok");
    let d = Dataset::open(&f.dir).unwrap();
    assert_eq!(d.len(), 3);
    assert_eq!(d.ground_truth().map(<[_]>::len), Some(3));
    assert_eq!(d.boulders().map(<[_]>::len), Some(12));
    assert_eq!(*d.camera(), camera());
    let frame = d.frame(2).unwrap();
    assert_eq!(frame.image.dimensions(), (64, 64));
    // Pixel (3, 1) of frame 2: (3·3 + 1·5 + 2·7) mod 256.
    assert_eq!(frame.image.get_pixel(3, 1).0[0], 28);
    // Timestamps i * 0.5 s, written with 6 decimals.
    assert_eq!(frame.timestamp_s, 1.0);
    assert_eq!(frame.odometry.to_planar().x_m, -1.0);
    assert!((frame.ground_truth.unwrap().heading_rad() - 0.002).abs() < 1e-9);
    assert!(matches!(d.frame(3), Err(DatasetError::FrameIndex { index: 3, count: 3 })));
}

#[test]
fn reports_a_missing_frame() {
    let f = Fixture::new("missing");
    fs::remove_file(f.frame(1)).unwrap();
    let e = f.open_err();
    assert!(
        e.starts_with("frame 1 (") && e.contains("000001.png") && e.ends_with("missing"),
        "{e}"
    );
}

#[test]
fn reports_a_wrong_image_size() {
    let f = Fixture::new("size");
    GrayImage::new(32, 64).save(f.frame(2)).unwrap();
    let e = f.open_err();
    assert!(e.contains("000002.png") && e.contains("expected 64x64, found 32x64"), "{e}");
}

#[test]
fn a_colour_frame_is_read_as_its_luma() {
    let f = Fixture::new("colour");
    let rgb =
        image::RgbImage::from_fn(64, 64, |x, y| image::Rgb([(4 * x) as u8, (4 * y) as u8, 200]));
    rgb.save(f.frame(0)).unwrap();
    let frame = Dataset::open(&f.dir).unwrap().frame(0).unwrap();
    // Rec. 709 weights on the stored values, rounded: (2126 R + 7152 G + 722 B) / 10000.
    let luma = |x: u32, y: u32| ((2126 * 4 * x + 7152 * 4 * y + 722 * 200 + 5000) / 10000) as u8;
    assert!(frame.image.enumerate_pixels().all(|(x, y, p)| p.0[0] == luma(x, y)));
}

#[test]
fn reports_a_truncated_png_when_the_frame_is_loaded() {
    let f = Fixture::new("truncated");
    let bytes = fs::read(f.frame(1)).unwrap();
    // Keep the header (so open() passes) but cut the image data.
    fs::write(f.frame(1), &bytes[..bytes.len() / 2]).unwrap();
    let d = Dataset::open(&f.dir).unwrap();
    assert!(d.frame(0).is_ok());
    let e = d.frame(1).unwrap_err().to_string();
    assert!(
        e.starts_with("frame 1 (")
            && e.contains("000001.png")
            && e.contains("not a readable frame"),
        "{e}"
    );
}

#[test]
fn reports_a_corrupt_png_header() {
    let f = Fixture::new("corrupt");
    fs::write(f.frame(0), b"this is not a png").unwrap();
    let e = f.open_err();
    assert!(e.contains("000000.png") && e.contains("not a readable frame"), "{e}");
}

#[test]
fn reports_a_non_monotonic_timestamp_with_its_line() {
    let f = Fixture::new("monotonic");
    // Line 1 is the comment; rows are lines 2..=4. Make row 3 (line 4) go back in time.
    f.edit(ODOMETRY_FILE, |t| t.replace("\n1 ", "\n0.25 "));
    let e = f.open_err();
    assert!(e.contains("odometry.tum:4: timestamp 0.25 does not increase (previous 0.5)"), "{e}");
}

#[test]
fn reports_an_odometry_row_count_mismatch() {
    let f = Fixture::new("rows");
    f.edit(ODOMETRY_FILE, |t| {
        let mut lines: Vec<&str> = t.lines().collect();
        lines.pop();
        lines.join("\n") + "\n"
    });
    let e = f.open_err();
    assert!(e.contains("odometry.tum: 2 rows, but the manifest has 3 frames"), "{e}");
}

#[test]
fn reports_a_bad_ground_truth_row_with_its_line() {
    let f = Fixture::new("badrow");
    f.edit(GROUND_TRUTH_FILE, |t| t.replacen("\n0.5 ", "\n0.5 x ", 1));
    let e = f.open_err();
    assert!(e.contains("groundtruth.tum:3: expected 8 fields, found 9"), "{e}");
}

#[test]
fn manifest_errors_name_dataset_toml_the_line_and_the_key() {
    let f = Fixture::new("manifest");
    f.edit(MANIFEST_FILE, |t| t.replace("frame_count =", "frame_cuont ="));
    let e = f.open_err();
    assert!(
        e.contains("dataset.toml:") && e.contains("frame_cuont: unknown field `frame_cuont`"),
        "{e}"
    );

    let f = Fixture::new("camera");
    f.edit(MANIFEST_FILE, |t| t.replace("pitch_deg = 30.0", "pitch_deg = 95.0"));
    let e = f.open_err();
    let line = fs::read_to_string(f.dir.join(MANIFEST_FILE))
        .unwrap()
        .lines()
        .position(|l| l.starts_with("pitch_deg"))
        .unwrap()
        + 1;
    assert!(
        e.contains(&format!(
            "dataset.toml:{line}:1: camera.pitch_deg: must be in [-90, 90], found 95"
        )),
        "{e}"
    );
}

#[test]
fn a_huge_frame_count_is_an_error_not_an_allocation() {
    // Regression: memory was reserved for `frame_count` rows before they were counted, so
    // 1e9 aborted the process and i64::MAX panicked ("capacity overflow").
    for count in ["1000000000", "9223372036854775807"] {
        let f = Fixture::new(&format!("huge-{count}"));
        f.edit(MANIFEST_FILE, |t| t.replace("frame_count = 3", &format!("frame_count = {count}")));
        let e = f.open_err();
        assert!(
            e.contains(&format!("odometry.tum: 3 rows, but the manifest has {count} frames")),
            "{e}"
        );
    }
}

#[test]
fn ground_truth_at_other_times_than_the_frames_is_refused() {
    // Regression: a ground truth whose timestamps disagreed with the odometry's by more than
    // half a frame was accepted, and frames were compared with poses of other times.
    let f = Fixture::new("gt-times");
    f.edit(GROUND_TRUTH_FILE, |t| t.replacen("\n0.5 ", "\n0.8 ", 1));
    let e = f.open_err();
    assert!(
        e.contains("groundtruth.tum:3: timestamp 0.8 is not frame 1's (0.5 in the odometry)"),
        "{e}"
    );
}

#[test]
fn a_frame_of_fewer_than_8_bits_is_refused() {
    // Regression: 1-bit PNG frames were read silently (decoded as 8-bit 0/255).
    let f = Fixture::new("1-bit");
    let file = std::fs::File::create(f.frame(1)).unwrap();
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), 64, 64);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::One);
    encoder.write_header().unwrap().write_image_data(&[0b1010_1010; 64 * 8]).unwrap();
    let e = f.open_err();
    assert!(e.contains("000001.png") && e.contains("unsupported pixels: 1-bit greyscale"), "{e}");
}

/// Peak signal-to-noise ratio of `b` against `a`, dB (infinite when equal).
fn psnr(a: &GrayImage, b: &GrayImage) -> f64 {
    let mse = a
        .pixels()
        .zip(b.pixels())
        .map(|(p, q)| (f64::from(p.0[0]) - f64::from(q.0[0])).powi(2))
        .sum::<f64>()
        / f64::from(a.width() * a.height());
    10.0 * (255.0 * 255.0 / mse).log10()
}

#[test]
fn jpeg_pgm_and_16_bit_frames_decode_to_their_grey_originals() {
    // A textured frame (a rendered-like mix of gradients and edges), written as an 8-bit PNG,
    // then as PGM, as a 16-bit PNG, as an RGB PNG with equal channels, and as JPEG: the first
    // three must decode to the same bytes, the JPEG within its loss.
    let original = GrayImage::from_fn(96, 64, |x, y| {
        let v = 128.0
            + 60.0 * ((x as f64) * 0.21).sin() * ((y as f64) * 0.17).cos()
            + if (x / 12 + y / 12) % 2 == 0 { 30.0 } else { -30.0 };
        image::Luma([v.clamp(0.0, 255.0) as u8])
    });
    let dir = std::env::temp_dir().join(format!("pmslam-formats-{}", std::process::id()));
    fs::create_dir_all(&dir).unwrap();
    let png = dir.join("a.png");
    original.save(&png).unwrap();
    let pgm = dir.join("a.pgm");
    original.save_with_format(&pgm, image::ImageFormat::Pnm).unwrap();
    let wide: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
        image::ImageBuffer::from_fn(96, 64, |x, y| {
            image::Luma([u16::from(original.get_pixel(x, y).0[0]) * 257])
        });
    let png16 = dir.join("a16.png");
    wide.save(&png16).unwrap();
    let rgb = image::RgbImage::from_fn(96, 64, |x, y| {
        let v = original.get_pixel(x, y).0[0];
        image::Rgb([v, v, v])
    });
    let png_rgb = dir.join("rgb.png");
    rgb.save(&png_rgb).unwrap();
    let jpg = dir.join("a.jpg");
    let mut out = std::io::BufWriter::new(fs::File::create(&jpg).unwrap());
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90)
        .encode_image(&original)
        .unwrap();
    drop(out);
    let read = |p: &PathBuf| pmslam_dataset::decode_frame(&fs::read(p).unwrap()).unwrap();
    assert_eq!(read(&png), original);
    assert_eq!(read(&pgm), original);
    assert_eq!(read(&png16), original);
    assert_eq!(read(&png_rgb), original);
    let from_jpeg = read(&jpg);
    let db = psnr(&original, &from_jpeg);
    println!("JPEG (quality 90) PSNR against the PNG original: {db:.1} dB");
    // Quality 90 on this texture: ~38 dB; 30 dB is JPEG's usual "good" floor.
    assert!(db > 30.0, "{db} dB");
    // Not an image at all, or a format the reader does not take.
    assert!(pmslam_dataset::decode_frame(b"P5 garbage").is_err());
    let gif = dir.join("a.gif");
    fs::write(&gif, b"GIF89a\x01\x00\x01\x00\x00\x00\x00;").unwrap();
    let e = pmslam_dataset::decode_frame(&fs::read(&gif).unwrap()).unwrap_err();
    assert!(e.contains("expected PNG, JPEG or PGM/PPM"), "{e}");
    let _ = fs::remove_dir_all(&dir);
}
