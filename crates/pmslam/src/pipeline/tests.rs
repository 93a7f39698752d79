use super::*;
use crate::features::{Detection, TrackId, TrackedFeature};

/// A stage that "detects" known ground landmarks by projecting them through the camera at
/// the true pose: the pipeline's geometry and filter, tested without images.
#[derive(Debug)]
struct Oracle {
    kind: FeatureKind,
    camera: Camera,
    landmarks: Vec<[f64; 2]>,
    truth: Vec<Pose2>,
    frame: usize,
    detections: Vec<Detection>,
}

impl FeatureStage for Oracle {
    fn kind(&self) -> FeatureKind {
        self.kind
    }
    fn step_predicted(&mut self, _: &GrayImage, _: &Prediction<'_>) -> Vec<TrackedFeature> {
        let pose = self.truth[self.frame.min(self.truth.len() - 1)];
        self.frame += 1;
        let mut out = Vec::new();
        for (k, l) in self.landmarks.iter().enumerate() {
            let p = nalgebra::Point2::from(pose.rover_from_world(*l));
            if let Some(px) = self.camera.ground_to_pixel(&p) {
                out.push(TrackedFeature { id: TrackId(k as u64), pixel: px, quality: 1.0, age: 2 });
            }
        }
        out
    }
    fn last_detections(&self) -> &[Detection] {
        &self.detections
    }
    fn reset(&mut self) {}
}

/// `text` over a two-rung ladder of the test stages' kinds.
fn config(text: &str) -> Config {
    let two = "[reconf]\norder = [\"surf\", \"saliency\"]\n";
    Config::from_layers(&[(two, "two.toml"), (text, "test.toml")]).unwrap()
}

#[test]
fn with_perfect_tracks_the_filter_follows_the_true_path_not_the_command() {
    // The oracle's points lie exactly on the flat ground: no relief error to model.
    let cfg = config(
        "[metrics]\ntime_source = \"modelled\"\nerror_source = \"ground_truth\"\n[measurement]\nground_sigma_m = 0.0\n",
    );
    let camera = Camera::paper();
    // A 10 m circle; the truth slips 2 % short of the command.
    let n = 60;
    let pose = |k: usize, slip: f64| {
        let a = k as f64 * 0.02 * slip;
        Pose2 { x_m: 10.0 * a.sin(), y_m: 10.0 - 10.0 * a.cos(), heading_rad: a }
    };
    let commanded: Vec<Pose2> = (0..n).map(|k| pose(k, 1.0)).collect();
    let truth: Vec<Pose2> = (0..n).map(|k| pose(k, 0.98)).collect();
    let landmarks: Vec<[f64; 2]> = (0..400)
        .map(|k| {
            let a = k as f64 * 0.618_033_988_75 * std::f64::consts::TAU;
            let r = 6.0 + 8.0 * ((k as f64 * 0.754_877_666) % 1.0);
            [r * a.cos(), 10.0 + r * a.sin()]
        })
        .collect();
    let mk = |kind| -> Box<dyn FeatureStage> {
        Box::new(Oracle {
            kind,
            camera,
            landmarks: landmarks.clone(),
            truth: truth.clone(),
            frame: 0,
            detections: Vec::new(),
        })
    };
    let mut p = Pipeline::new(
        &cfg,
        camera,
        vec![mk(FeatureKind::Surf), mk(FeatureKind::Saliency)],
        commanded[0],
        CostModel::default(),
    )
    .unwrap();
    let image = GrayImage::new(512, 512);
    let mut last = None;
    for k in 0..n {
        let input = FrameInput {
            index: k,
            timestamp_s: k as f64,
            period_s: 1.0,
            image: &image,
            commanded: commanded[k],
            truth: Some(truth[k]),
        };
        last = Some(p.step(&input).unwrap());
    }
    let last = last.unwrap();
    let odometry_error =
        (commanded[n - 1].x_m - truth[n - 1].x_m).hypot(commanded[n - 1].y_m - truth[n - 1].y_m);
    // Noise-free measurements of static landmarks pin the pose to the truth far better
    // than the drifting command: at least 10x (the command is ~0.2 m off by the end).
    assert!(odometry_error > 0.15, "{odometry_error}");
    assert!(
        last.true_error_m.unwrap() < odometry_error / 10.0,
        "{:?} vs {odometry_error}",
        last.true_error_m
    );
    assert!(last.landmarks > 20);
}

#[test]
fn stages_must_match_the_configured_order() {
    let cfg = config("");
    let camera = Camera::paper();
    let stage: Box<dyn FeatureStage> = Box::new(Oracle {
        kind: FeatureKind::Saliency,
        camera,
        landmarks: vec![],
        truth: vec![],
        frame: 0,
        detections: vec![],
    });
    let start = Pose2 { x_m: 0.0, y_m: 0.0, heading_rad: 0.0 };
    let e = Pipeline::new(&cfg, camera, vec![stage], start, CostModel::default()).unwrap_err();
    assert!(e.to_string().starts_with("reconf.order: stages [\"saliency\"] do not match"), "{e}");
}

/// A stage that tracks fixed pixels: `rows` below the horizon of `camera`, across the image.
#[derive(Debug)]
struct FixedPixels {
    kind: FeatureKind,
    pixels: Vec<[f64; 2]>,
}

impl FeatureStage for FixedPixels {
    fn kind(&self) -> FeatureKind {
        self.kind
    }
    fn step_predicted(&mut self, _: &GrayImage, _: &Prediction<'_>) -> Vec<TrackedFeature> {
        let track = |(k, p): (usize, &[f64; 2])| TrackedFeature {
            id: TrackId(k as u64),
            pixel: *p,
            quality: 1.0,
            age: 3,
        };
        self.pixels.iter().enumerate().map(track).collect()
    }
    fn last_detections(&self) -> &[Detection] {
        &[]
    }
    fn reset(&mut self) {}
}

#[test]
fn points_near_the_horizon_are_dropped_and_counted() {
    // Regression: with the horizon in view, a pixel a hair below it maps to a ground point
    // kilometres away, whose covariance the filter refused ("covariance[0][0] = 5.1e13 is
    // beyond the limit"), stopping the run. A level camera: rows just below the horizon row.
    let camera = Camera::new(crate::depth::CameraParams {
        pitch_deg: 0.0,
        ..crate::depth::CameraParams::PAPER
    })
    .unwrap();
    let h = camera.horizon_v();
    let mut pixels = Vec::new();
    for (k, dv) in [0.01, 0.1, 1.0, 200.0].into_iter().enumerate() {
        pixels.push([100.0 + 50.0 * k as f64, h + dv]); // 15 km, 1.5 km, 150 m, 4 m ahead
    }
    pixels.push([300.0, h - 5.0]); // the sky
    let cfg = config("[metrics]\ntime_source = \"modelled\"\nerror_source = \"covariance\"\n");
    let stages: Vec<Box<dyn FeatureStage>> = vec![
        Box::new(FixedPixels { kind: FeatureKind::Surf, pixels: pixels.clone() }),
        Box::new(FixedPixels { kind: FeatureKind::Saliency, pixels }),
    ];
    let mut p = Pipeline::new(&cfg, camera, stages, Pose2::IDENTITY, CostModel::default()).unwrap();
    let image = GrayImage::new(512, 512);
    for k in 0..3 {
        let pose = Pose2::new(0.1 * k as f64, 0.0, 0.0);
        let input = FrameInput {
            index: k,
            timestamp_s: k as f64,
            period_s: 1.0,
            image: &image,
            commanded: pose,
            truth: None,
        };
        let r = p.step(&input).unwrap();
        assert_eq!((r.too_far, r.off_ground, r.tracked), (3, 1, 5), "frame {k}");
        assert_eq!(
            r.ekf.accepted + r.ekf.augmented + r.ekf.rejected,
            1,
            "frame {k}: the 4 m point is measured"
        );
    }
}

#[test]
fn a_non_finite_alpha_stops_the_run_naming_the_frame() {
    // Regression: a NaN or infinite input or output of the FIS was logged and never below the
    // threshold, so the switch could never trigger and the summary still said "ok".
    let cfg = config("[metrics]\ntime_source = \"modelled\"\nerror_source = \"covariance\"\n");
    let mut cost = CostModel::default().as_array();
    cost[0] = f64::MAX; // per SURF pixel: the frame's modelled time overflows to infinity
    let stages: Vec<Box<dyn FeatureStage>> = vec![
        Box::new(FixedPixels { kind: FeatureKind::Surf, pixels: vec![] }),
        Box::new(FixedPixels { kind: FeatureKind::Saliency, pixels: vec![] }),
    ];
    let mut p =
        Pipeline::new(&cfg, Camera::paper(), stages, Pose2::IDENTITY, CostModel::from_array(cost))
            .unwrap();
    let image = GrayImage::new(512, 512);
    let input = FrameInput {
        index: 4,
        timestamp_s: 0.0,
        period_s: 1.0,
        image: &image,
        commanded: Pose2::IDENTITY,
        truth: None,
    };
    let e = p.step(&input).unwrap_err().to_string();
    assert_eq!(e, "frame 4: α (computation time) is inf: the reconfiguration cannot decide on it");
}

#[test]
fn alpha_in_frame_periods_is_the_time_over_the_frame_s_period() {
    let frame = |unit: &str, period_s: f64| {
        let text = format!(
            "[metrics]\ntime_source = \"modelled\"\ntime_unit = \"{unit}\"\nerror_source = \"covariance\"\n"
        );
        let stages: Vec<Box<dyn FeatureStage>> = vec![
            Box::new(FixedPixels { kind: FeatureKind::Surf, pixels: vec![] }),
            Box::new(FixedPixels { kind: FeatureKind::Saliency, pixels: vec![] }),
        ];
        let mut p = Pipeline::new(
            &config(&text),
            Camera::paper(),
            stages,
            Pose2::IDENTITY,
            CostModel::default(),
        )
        .unwrap();
        let image = GrayImage::new(64, 64);
        let input = FrameInput {
            index: 0,
            timestamp_s: 0.0,
            period_s,
            image: &image,
            commanded: Pose2::IDENTITY,
            truth: None,
        };
        p.step(&input).unwrap()
    };
    let seconds = frame("seconds", 0.25);
    assert!(seconds.modelled_time_s > 0.0);
    assert_eq!(seconds.decision.time, seconds.modelled_time_s);
    let budget = frame("frame_period", 0.25);
    assert_eq!(budget.modelled_time_s, seconds.modelled_time_s);
    assert_eq!(budget.decision.time, seconds.modelled_time_s / 0.25);
}

/// A dataset of one black frame from the paper's camera, without ground truth, in its own
/// temporary folder.
fn one_frame_dataset(name: &str) -> (std::path::PathBuf, Dataset) {
    use crate::dataset::{DatasetWriter, TumPose};
    let dir = std::env::temp_dir().join(format!("pmslam-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut w = DatasetWriter::create(&dir, name, Camera::paper()).unwrap();
    w.write_frame(0, &GrayImage::new(512, 512)).unwrap();
    w.write_odometry(&[TumPose::planar(0.0, Pose2::IDENTITY, 0.0)]).unwrap();
    w.finish(None).unwrap();
    let dataset = Dataset::open(&dir).unwrap();
    (dir, dataset)
}

#[test]
fn ground_truth_as_the_error_needs_a_dataset_with_ground_truth_at_build_time() {
    // Regression: a missing ground truth was found only at frame 0, and the message did not say
    // which error sources work without it.
    let (dir, dataset) = one_frame_dataset("no-truth");
    let e = Pipeline::from_config(&config(""), &dataset).unwrap_err().to_string();
    assert!(
        e.starts_with("metrics.error_source = \"ground_truth\" needs ground truth, and "),
        "{e}"
    );
    assert!(
        e.contains("dataset.toml names none")
            && e.contains("\"covariance\" and \"innovation\" work without it"),
        "{e}"
    );
    assert!(
        Pipeline::from_config(&config("[metrics]\nerror_source = \"covariance\"\n"), &dataset)
            .is_ok()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_config_camera_that_disagrees_with_the_dataset_is_refused_naming_both_files() {
    let (dir, dataset) = one_frame_dataset("camera");
    let camera = "[camera]\nheight_m = 2.0\npitch_deg = 25.0\nhfov_deg = 30.0\nvfov_deg = 30.0\nwidth_px = 512\nheight_px = 512\nmount_x_m = 0.0\nmount_y_m = 0.0\n[metrics]\nerror_source = \"covariance\"\n";
    let cfg = Config::from_toml_str(camera, "run.toml").unwrap();
    let e = Pipeline::from_config(&cfg, &dataset).unwrap_err().to_string();
    assert!(
        e.starts_with("run.toml sets camera.pitch_deg = 25, but the dataset's ")
            && e.contains("dataset.toml has 30"),
        "{e}"
    );
    let agreeing = Config::from_toml_str(&camera.replace("25.0", "30.0"), "run.toml").unwrap();
    assert!(Pipeline::from_config(&agreeing, &dataset).is_ok());
    let _ = std::fs::remove_dir_all(&dir);
}
