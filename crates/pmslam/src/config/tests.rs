use super::*;

/// The error of `text` as a configuration read from `c.toml`.
fn error(text: &str) -> String {
    match Config::from_toml_str(text, "c.toml") {
        Ok(_) => "accepted".into(),
        Err(e) => e.to_string(),
    }
}

/// `text` must be refused with exactly `expected`.
fn refused(text: &str, expected: &str) {
    assert_eq!(error(text), expected, "for:\n{text}");
}

#[test]
fn the_default_file_is_config_default() {
    // configs/default.toml lists every default; it can never drift from the code.
    let parsed = Config::from_toml_str(DEFAULT_TOML, "configs/default.toml").unwrap();
    assert_eq!(parsed, Config::default());
    assert_eq!(Config::from_toml_str("", "empty.toml").unwrap(), Config::default());
    let c = Config::default();
    assert_eq!(c.reconf.order, ["surf", "surf_bounded", "saliency"].map(String::from));
    let ladder = c.ladder().unwrap();
    assert_eq!(ladder.iter().map(|r| r.kind).collect::<Vec<_>>(), {
        use FeatureKind::{Saliency, Surf};
        vec![Surf, Surf, Saliency]
    });
    // The bounded SURF is [surf] with its strongest points only.
    let mut bounded = c.features.clone();
    bounded.surf.hessian.max_points = Some(300);
    assert_eq!(ladder[1].features, bounded);
    assert_eq!(ladder[0].features, c.features);
    // The CPU kernels a program chooses apply to every rung, named ones too (on a CPU with
    // vector kernels the default rung would otherwise keep the detected ones).
    let mut portable = c.clone();
    portable.features.kernels =
        crate::features::surf::Kernels::from_choice(crate::features::surf::KernelChoice::Portable);
    for rung in portable.ladder().unwrap() {
        assert_eq!(rung.features.kernels, portable.features.kernels, "{}", rung.name);
    }
    assert_eq!(c.fis.definition().inputs, EngineDef::paper().inputs);
    assert_eq!(
        c.metrics,
        MetricsConfig {
            time: TimeSource::Measured,
            time_unit: TimeUnit::Seconds,
            error: ErrorSource::GroundTruth,
        }
    );
    assert!(c.camera.is_none());
}

/// The keys serde accepts in the section at `path` of a configuration: read off the
/// "unknown field" error of a probe key (serde lists the expected fields).
fn accepted_keys(path: &str) -> Vec<String> {
    let mut text = String::new();
    text.push_str(&format!("[{path}]\n__probe__ = 0\n"));
    let e = error(&text);
    let list = e.split("expected ").nth(1).unwrap_or("");
    // The names are quoted: `a`, `b` or `c`.
    list.split('`').skip(1).step_by(2).map(str::to_string).collect()
}

/// The lines of each section of `configs/default.toml` (`[name]` headers; `# [camera]` too,
/// since that section is shown commented out).
fn sections_of_the_default_file() -> Vec<(String, Vec<String>)> {
    let mut out: Vec<(String, Vec<String>)> = Vec::new();
    for line in DEFAULT_TOML.lines() {
        let header = line.trim_start_matches("# ").trim();
        if header.starts_with('[') && header.ends_with(']') && !header.contains(' ') {
            out.push((header.trim_matches(['[', ']']).to_string(), Vec::new()));
        } else if let Some((_, lines)) = out.last_mut() {
            lines.push(line.trim().to_string());
        }
    }
    out
}

#[test]
fn the_default_file_lists_every_key_of_every_section() {
    let sections = sections_of_the_default_file();
    let paths = [
        "camera",
        "measurement",
        "surf",
        "surf.tracker",
        "saliency",
        "saliency.tracker",
        "ekf",
        "reconf",
        "metrics",
    ];
    for path in paths {
        let keys = accepted_keys(path);
        assert!(keys.len() >= 2, "[{path}]: could not read the accepted keys: {keys:?}");
        let lines = &sections
            .iter()
            .find(|(name, _)| name == path)
            .unwrap_or_else(|| panic!("[{path}] missing"))
            .1;
        for key in keys.iter().filter(|k| *k != "tracker") {
            // A key is shown set, or commented out where it only applies to another choice
            // (e.g. `stretch_percent` with equalisation = "off").
            let shown = lines.iter().any(|l| {
                l.starts_with(&format!("{key} =")) || l.starts_with(&format!("# {key} ="))
            });
            assert!(shown, "configs/default.toml: [{path}] does not show `{key}`");
        }
    }
}

#[test]
fn syntax_errors_name_the_line() {
    refused(
        "[surf]\noctaves = \n",
        "c.toml:2:11: invalid toml: string values must be quoted, expected literal string",
    );
}

#[test]
fn unknown_sections_and_keys_name_the_line_and_key() {
    refused(
        "[cammera]\nheight_m = 2\n",
        "c.toml:1:2: cammera: unknown field `cammera`, expected one of `camera`, `measurement`, `surf`, `saliency`, `ekf`, `fis`, `reconf`, `metrics`, `rung`",
    );
    refused(
        "\n[surf]\noctave = 4\n",
        "c.toml:3:1: surf.octave: unknown field `octave`, expected one of `octaves`, `initial_step`, `threshold`, `max_points`, `max_offset`, `scale_interpolation`, `refine_scale`, `refine_position`, `orientation`, `soft_binning`, `upright`, `exact_sampling`, `tracker`",
    );
    refused(
        "[surf.tracker]\nspeed = 0\n",
        "c.toml:2:1: surf.tracker.speed: unknown field `speed`, expected one of `check_laplacian`, `max_distance`, `ratio`, `mutual`, `confirm_after`, `max_missed`, `max_motion_px`",
    );
}

#[test]
fn wrong_types_name_the_line_and_key() {
    refused(
        "[surf]\nupright = 1\n",
        "c.toml:2:11: surf.upright: invalid type: integer `1`, expected a boolean",
    );
    refused(
        "[surf]\ntracker = 3\n",
        "c.toml:2:11: surf.tracker: invalid type: integer `3`, expected struct SurfTrackerSection",
    );
    refused(
        "[metrics]\ntime_source = \"cpu\"\n",
        "c.toml:2:15: metrics.time_source: unknown variant `cpu`, expected `measured` or `modelled`",
    );
    refused(
        "[surf]\norientation = \"up\"\n",
        "c.toml:2:15: surf.orientation: unknown variant `up`, expected `gradient_sum` or `sliding_window`",
    );
    refused(
        "[surf.tracker]\nratio = true\n",
        "c.toml:2:9: surf.tracker.ratio: expected a number, or false to turn it off, found true",
    );
    refused(
        "[reconf]\norder = [\"surf\", \"orb\"]\n",
        "c.toml:2:18: reconf.order[1]: unknown configuration `orb`: expected `surf`, `saliency`, `surf_bounded` (a [rung.NAME] table defines another)",
    );
    refused(
        "[saliency]\npreset = \"mars\"\n",
        "c.toml:2:10: saliency.preset: unknown variant `mars`, expected `planetary` or `photographs`",
    );
}

#[test]
fn out_of_range_values_are_refused_by_their_owner_at_their_key() {
    refused("[surf]\noctaves = 9\n", "c.toml:2:1: surf.octaves: must be in 1..=8, found 9");
    refused(
        "[surf.tracker]\nratio = 1.5\n",
        "c.toml:2:1: surf.tracker.ratio: must be in (0, 1], found 1.5",
    );
    refused(
        "[surf.tracker]\nconfirm_after = 0\n",
        "c.toml:2:1: surf.tracker.confirm_after: must be >= 1, found 0",
    );
    refused(
        "[saliency]\nthreshold_fraction = 1.5\n",
        "c.toml:2:1: saliency.threshold_fraction: a relative threshold must be in (0, 1), found 1.5",
    );
    refused(
        "[saliency]\nmin_peak = 0.1\n",
        "c.toml:2:1: saliency.min_peak: only used with threshold = \"peak\"",
    );
    refused(
        "[saliency]\nstretch_percent = [1, 99]\n",
        "c.toml:2:1: saliency.stretch_percent: only used with equalisation = \"stretch\"",
    );
    assert!(
        error("[saliency]\nequalisation = \"stretch\"\nstretch_percent = [99, 1]\n").starts_with(
            "c.toml:2:1: saliency.equalisation: percentiles must satisfy 0 <= low < high <= 100"
        )
    );
    refused(
        "[saliency]\nthreshold = \"otsu\"\nthreshold_fraction = 0.3\n",
        "c.toml:3:1: saliency.threshold_fraction: only used with threshold = \"relative\" or threshold = \"peak\"",
    );
    refused(
        "[saliency]\ndisjoint = false\n",
        "c.toml:2:1: saliency.disjoint: only used with threshold = \"stable\"",
    );
    refused(
        "[saliency.tracker]\ngate_px = 0\n",
        "c.toml:2:1: saliency.tracker.gate_px: must be finite and > 0, found 0",
    );
    refused(
        "[measurement]\npixel_sigma_px = 0\n",
        "c.toml:2:1: measurement.pixel_sigma_px: must be in [0.001, 1000] px, found 0",
    );
    refused(
        "[measurement]\nground_sigma_m = -1\n",
        "c.toml:2:1: measurement.ground_sigma_m: must be in [0, 100] m, found -1",
    );
    refused("[ekf]\ngate_nis = 0\n", "c.toml:2:1: ekf.gate_nis: must be in (0, 1e6], found 0");
    refused(
        "[ekf]\nprune_unseen_frames = 0\n",
        "c.toml:2:1: ekf.prune_unseen_frames: must be > 0, found 0",
    );
    refused(
        "[ekf]\nrot_var_per_m2 = -1\n",
        "c.toml:2:1: ekf.rot_var_per_m2: must be in [0, 1000], found -1",
    );
    // Regression: physically absurd noise values were accepted and failed later.
    refused(
        "[ekf]\ntrans_var_per_m2 = 1e308\n",
        "c.toml:2:1: ekf.trans_var_per_m2: must be in [0, 1000], found 1e308",
    );
    refused(
        "[measurement]\npixel_sigma_px = 1e-200\n",
        "c.toml:2:1: measurement.pixel_sigma_px: must be in [0.001, 1000] px, found 1e-200",
    );
    refused(
        "[ekf]\ngate = false\ngate_nis = 3\n",
        "c.toml:3:1: ekf.gate_nis: only used with gate = true",
    );
    refused(
        "[reconf]\norder = []\n",
        "c.toml:2:1: reconf.order: the list of feature configurations is empty",
    );
    refused(
        "[reconf]\norder = [\"surf\", \"surf\"]\n",
        "c.toml:2:18: reconf.order[1]: `surf` appears twice",
    );
    refused(
        "[reconf]\nthreshold = 1.5\n",
        "c.toml:2:1: reconf.threshold: must be in [0, 1], found 1.5",
    );
    refused(
        "[reconf]\nrecover_above = 0.2\n",
        "c.toml:2:1: reconf.recover_above: must be above reconf.threshold 0.5 (hysteresis) and at most 1, found 0.2",
    );
    refused(
        "[camera]\nheight_m = -2.0\npitch_deg = 30.0\nhfov_deg = 30.0\nvfov_deg = 30.0\nwidth_px = 512\nheight_px = 512\nmount_x_m = 0.0\nmount_y_m = 0.0\n",
        "c.toml:2:1: camera.height_m: must be finite and > 0, found -2",
    );
}

#[test]
fn fis_errors_name_the_key_path_inside_the_section() {
    let text = DEFAULT_TOML.replacen(
        "{ name = \"low\", falling = [0.05, 0.25] }",
        "{ name = \"low\", falling = [0.25, 0.05] }",
        1,
    );
    let e = Config::from_toml_str(&text, "c.toml").unwrap_err().to_string();
    assert!(
        e.starts_with("c.toml:") && e.ends_with("fis.input[time].terms[low].falling: needs start < end, found start 0.25 >= end 0.05"),
        "{e}"
    );
    // Placed at the term's key, 1-based.
    let line = text.lines().position(|l| l.contains("falling = [0.25, 0.05]")).unwrap() + 1;
    assert!(e.starts_with(&format!("c.toml:{line}:")), "{e}");
}

#[test]
fn fis_that_can_leave_the_confidence_undefined_is_refused_at_load() {
    let r2 = "    \"if time is high or error is high then performance is bad\",   # R2\n";
    assert!(DEFAULT_TOML.contains(r2));
    let one_rule = DEFAULT_TOML.replacen(r2, "", 1);
    // With `no_rule = "error"`, the uncovered inputs are found at load, not at frame 6.
    let e = Config::from_toml_str(&one_rule, "c.toml").unwrap_err().to_string();
    assert!(e.starts_with("c.toml:") && e.contains("fis"), "{e}");
    assert!(e.contains("no rule") || e.contains("cover"), "{e}");
    // With `no_rule = "nan"`, the engine loads, but a NaN confidence is never below the
    // threshold: the reconfigurator refuses it.
    let nan = one_rule.replacen("no_rule = \"error\"", "no_rule = \"nan\"", 1);
    let e = Config::from_toml_str(&nan, "c.toml").unwrap_err().to_string();
    assert!(e.starts_with("c.toml:") && e.contains(": fis: the engine can give a NaN"), "{e}");
    // A value for "no rule fired" is accepted.
    let value = one_rule.replacen("no_rule = \"error\"", "no_rule = \"default\"\ndefault = 0.0", 1);
    Config::from_toml_str(&value, "c.toml").unwrap();
}

#[test]
fn layers_override_key_by_key_and_errors_name_the_layer() {
    let c = Config::from_layers(&[
        ("[ekf]\nprune_unseen_frames = 10\n[surf]\nmax_points = 150\n", "base.toml"),
        ("[surf]\nthreshold = 0.001\n", "over.toml"),
    ])
    .unwrap();
    assert_eq!(c.ekf.prune.max_unseen_frames, Some(10));
    assert_eq!(c.features.surf.hessian.max_points, Some(150));
    assert_eq!(c.features.surf.hessian.threshold, 0.001);
    let e = Config::from_layers(&[
        ("[surf]\nmax_points = 150\n", "base.toml"),
        ("\n[surf]\noctaves = 0\n", "over.toml"),
    ])
    .unwrap_err()
    .to_string();
    assert_eq!(e, "over.toml:3:1: surf.octaves: must be in 1..=8, found 0");
    let e = Config::from_layers(&[("[surf]\noctave = 1\n", "base.toml"), ("", "over.toml")])
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("base.toml:2:1: surf.octave: unknown field `octave`"), "{e}");
    // `false` turns an optional cap off again.
    let off = Config::from_layers(&[
        ("[surf]\nmax_points = 150\n", "a.toml"),
        ("[surf]\nmax_points = false\n", "b.toml"),
    ])
    .unwrap();
    assert_eq!(off.features.surf.hessian.max_points, None);
}

#[test]
fn feature_keys_reach_their_parameters() {
    let c = Config::from_toml_str(
        "[surf]\norientation = \"sliding_window\"\nrefine_scale = false\nscale_interpolation = \"linear\"\n\
         [surf.tracker]\nratio = false\nmax_distance = 0.3\nconfirm_after = 2\nmax_motion_px = 40\n\
         [saliency]\npreset = \"photographs\"\nthreshold = \"peak\"\nthreshold_fraction = 0.5\nmin_peak = 0.1\nmax_blobs = 50\ncentroid = \"uniform\"\n\
         [saliency.tracker]\nk = 6\ngate_px = 45\npoint = \"centre\"\n",
        "c.toml",
    )
    .unwrap();
    let f = &c.features;
    use crate::features::saliency::{CentroidWeight, SaliencyParams, Threshold};
    use crate::features::surf::{OrientationMethod, ScaleInterpolation};
    use crate::features::track::TrackPoint;
    assert_eq!(f.surf.descriptor.orientation, OrientationMethod::SlidingWindow);
    assert!(!f.surf.hessian.refine_scale && f.surf.hessian.refine_position);
    assert_eq!(f.surf.hessian.scale_interpolation, ScaleInterpolation::Linear);
    assert_eq!(f.surf_tracker.matcher.ratio, None);
    assert_eq!(f.surf_tracker.matcher.max_distance, Some(0.3));
    assert_eq!(f.surf_tracker.confirm_after, 2);
    assert_eq!(f.surf_tracker.max_motion_px, Some(40.0));
    assert_eq!(f.saliency.equalisation, SaliencyParams::default().equalisation);
    assert_eq!(f.saliency.blobs.threshold, Threshold::Peak { fraction: 0.5, min_peak: 0.1 });
    assert_eq!(f.saliency.blobs.max_blobs, Some(50));
    assert_eq!(f.saliency.blobs.centroid, CentroidWeight::Uniform);
    assert_eq!(f.saliency_tracker.k, 6);
    assert_eq!(f.saliency_tracker.gate_px, 45.0);
    assert_eq!(f.saliency_tracker.point, TrackPoint::Centre);
    let stable = Config::from_toml_str(
        "[saliency]\nthreshold = \"stable\"\nmax_variation = 0.5\n",
        "c.toml",
    )
    .unwrap();
    assert_eq!(
        stable.features.saliency.blobs.threshold,
        Threshold::Stable { delta: 0.02, max_variation: 0.5, min_diversity: 0.0, disjoint: true }
    );
}

#[test]
fn a_long_line_gives_a_short_message() {
    // A 10 MB one-line configuration with a syntax error.
    let text = format!("[surf]\nthreshold = 0.1 {}\n", "x".repeat(10_000_000));
    let e = error(&text);
    assert!(
        e.len() < 300 && e.starts_with("c.toml:2:"),
        "{} bytes: {}",
        e.len(),
        &e[..e.len().min(300)]
    );
}

#[test]
fn the_default_file_shows_the_paper_camera() {
    // [camera] is shown commented out (the dataset owns the camera): uncommented, it is the
    // paper's camera key for key.
    let (_, lines) =
        sections_of_the_default_file().into_iter().find(|(name, _)| name == "camera").unwrap();
    // The paper's keys come first; the calibration keys after "A real camera ..." are the
    // other way to give the same camera.
    let block: String = lines
        .iter()
        .take_while(|l| !l.contains("A real camera"))
        .filter_map(|l| l.strip_prefix("# "))
        .filter(|l| l.split_once(" = ").is_some_and(|(k, _)| !k.contains(' ')))
        .map(|l| format!("{}\n", l.split(" #").next().unwrap_or(l)))
        .collect();
    let c = Config::from_toml_str(&format!("[camera]\n{block}"), "camera.toml").unwrap();
    assert_eq!(c.camera.unwrap().camera, Camera::paper());
}

#[test]
fn a_camera_is_given_by_its_fields_of_view_or_by_pinhole_intrinsics() {
    use crate::depth::Intrinsics;
    let base = "[camera]\nheight_m = 1.3\npitch_deg = 25.0\nwidth_px = 512\nheight_px = 384\nmount_x_m = 0.0\nmount_y_m = 0.0\n";
    let pinhole = format!(
        "{base}fx_px = 387.6\nfy_px = 387.6\ncx_px = 253.8\ncy_px = 185.1\nroll_deg = 2.0\n"
    );
    let c = Config::from_toml_str(&pinhole, "c.toml").unwrap().camera.unwrap().camera;
    assert_eq!(
        c.params().intrinsics,
        Intrinsics::Pinhole { fx_px: 387.6, fy_px: 387.6, cx_px: 253.8, cy_px: 185.1 }
    );
    assert_eq!(c.params().roll_deg, 2.0);
    // The principal point defaults to the image centre.
    let centred =
        Config::from_toml_str(&format!("{base}fx_px = 387.6\nfy_px = 387.6\n"), "c.toml").unwrap();
    assert_eq!(centred.camera.unwrap().camera.principal_point_px(), [255.5, 191.5]);
    let both = format!("{base}fx_px = 387.6\nfy_px = 387.6\nhfov_deg = 60.0\nvfov_deg = 40.0\n");
    let e = error(&both);
    assert!(
        e.starts_with("c.toml:1:1: camera: give either hfov_deg and vfov_deg, or fx_px and fy_px"),
        "{e}"
    );
    refused(
        &format!("{base}fx_px = 0\nfy_px = 387.6\n"),
        "c.toml:8:1: camera.fx_px: must be in (0, 1e8], found 0",
    );
}

#[test]
fn rungs_are_their_kind_s_section_with_some_keys_changed() {
    let text = "[surf]\nthreshold = 0.002\n[rung.surf_fast]\nkind = \"surf\"\nsurf = { octaves = 2, tracker = { max_missed = 1 } }\n[rung.blobs_few]\nkind = \"saliency\"\n[rung.blobs_few.saliency]\nmax_blobs = 20\n[reconf]\norder = [\"surf\", \"surf_fast\", \"blobs_few\"]\n";
    let c = Config::from_toml_str(text, "c.toml").unwrap();
    let ladder = c.ladder().unwrap();
    assert_eq!(
        ladder.iter().map(|r| (r.name.as_str(), r.kind)).collect::<Vec<_>>(),
        [
            ("surf", FeatureKind::Surf),
            ("surf_fast", FeatureKind::Surf),
            ("blobs_few", FeatureKind::Saliency)
        ]
    );
    // Over the run's [surf], not SURF's defaults.
    let mut fast = c.features.clone();
    fast.surf.hessian.octaves = 2;
    fast.surf_tracker.max_missed = 1;
    assert_eq!(ladder[1].features, fast);
    assert_eq!(fast.surf.hessian.threshold, 0.002);
    let mut few = c.features.clone();
    few.saliency.blobs.max_blobs = Some(20);
    assert_eq!(ladder[2].features, few);
    // A later layer retunes a rung key by key; the built-in bounded SURF too.
    let over = "[rung.surf_bounded.surf]\nmax_points = 50\n";
    let c = Config::from_layers(&[(text, "a.toml"), (over, "b.toml")]).unwrap();
    let bounded = c.rungs.iter().find(|r| r.name == "surf_bounded").unwrap();
    assert_eq!(bounded.features.surf.hessian.max_points, Some(50));
    assert_eq!(bounded.features.surf.hessian.threshold, 0.002);
}

#[test]
fn bad_rungs_name_the_rung_and_the_key() {
    refused(
        "[rung.x]\nkind = \"surf\"\nsurf = { octaves = 0 }\n",
        "c.toml:3:10: rung.x.surf.octaves: must be in 1..=8, found 0",
    );
    refused(
        "[rung.x]\nkind = \"surf\"\nsaliency = { max_blobs = 3 }\n",
        "c.toml:3:1: rung.x.saliency: a `surf` rung is tuned by rung.x.surf only",
    );
    refused(
        "[rung.x]\nsurf = { octaves = 3 }\n",
        "c.toml:1:7: rung.x.kind: missing: \"surf\" or \"saliency\"",
    );
    refused(
        "[rung.surf]\nkind = \"surf\"\n",
        "c.toml:1:7: rung.surf: is a built-in configuration: tune it in its own section",
    );
    refused(
        "[rung.Fast]\nkind = \"surf\"\n",
        "c.toml:1:7: rung.Fast: a rung's name is lower-case letters, digits and `_`",
    );
    refused(
        "[rung.x]\nkind = \"orb\"\n",
        "c.toml:2:8: rung.x.kind: unknown variant `orb`, expected `surf` or `saliency`",
    );
    refused(
        "[reconf]\ndirection = \"sideways\"\n",
        "c.toml:2:13: reconf.direction: unknown variant `sideways`, expected `down` or `by_cause`",
    );
}
