//! `cargo xtask suite [FIXTURE...] [--out DIR]`: every fixture in several variants, and a
//! scoreboard.
//!
//! For each fixture (default: every folder of `fixtures/` with a `recipe.toml`) the variants
//! are the default ladder (`ladder`: the defaults and the fixture's `config.toml`), the
//! paper's policy (`paper`: `configs/paper.toml` between them) and each rung of the ladder on
//! its own (`surf`, `surf_bounded`, `saliency`, ... by name), all with the fixture's
//! configuration otherwise. It writes, under `target/suite/` (or `--out`):
//! - `FIXTURE/VARIANT/`: each run's outputs (`pmslam run`'s files);
//! - `scoreboard.md` and `scoreboard.json`: per fixture and variant, the ATE, the ATE as a
//!   share of the distance travelled, the final error, total, mean and 95th-percentile α, and
//!   the steps taken; per fixture, the ladder's verdicts against the fixed rungs;
//! - `FIXTURE-cost.svg`: each variant's ATE against its total α.
//!
//! The variants that run the replay's configurations (`paper`, `surf`, `saliency`) are
//! compared with the fixture's `expected/` outputs (`cargo xtask bless`); any difference
//! makes the suite fail, after the scoreboard is written.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use pmslam::config::Config;
use pmslam::pipeline::Pipeline;
use pmslam::replay::PAPER_CONFIG;
use pmslam::run::{RunOptions, RunReport, run_dataset};
use pmslam::scene::Scene;

use crate::plot::{self, Chart, Series};

/// The ladder's ATE may be at most this times the best fixed rung's.
const ATE_RATIO: f64 = 1.1;
/// Its total α at most this share of the first rung's alone, unless that rung is fast.
const ALPHA_SHARE: f64 = 0.5;
/// Every variant's ATE at most this share of the distance.
const ATE_PER_DISTANCE: f64 = 0.01;

/// One variant's figures.
struct Score {
    variant: String,
    report: RunReport,
    distance_m: f64,
    mean_alpha_s: f64,
    p95_alpha_s: f64,
}

impl Score {
    fn ate(&self) -> f64 {
        self.report.ate_aligned.map_or(f64::NAN, |a| a.rmse_m)
    }
}

/// One fixture's variants and what the ladder's run shows against them.
struct Board {
    fixture: String,
    scores: Vec<Score>,
    verdicts: Vec<(String, bool)>,
    /// How the runs that the replay stores differ from the fixture's expected outputs.
    regression: Option<String>,
}

fn parse(args: &[String]) -> Result<(Vec<PathBuf>, PathBuf)> {
    let root = crate::repo_root();
    let (mut fixtures, mut out) = (Vec::new(), root.join("target/suite"));
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(it.next().context("--out needs a folder")?),
            s if s.starts_with("--") => bail!("suite: unknown option `{s}`"),
            s => fixtures.push(crate::resolve(s)),
        }
    }
    if fixtures.is_empty() {
        fixtures = all_fixtures()?;
    }
    Ok((fixtures, out))
}

/// Every folder of `fixtures/` with a `recipe.toml`, in name order.
pub fn all_fixtures() -> Result<Vec<PathBuf>> {
    let dir = crate::repo_root().join("fixtures");
    let mut fixtures = Vec::new();
    let entries = std::fs::read_dir(&dir).with_context(|| format!("reading {}", dir.display()))?;
    for entry in entries {
        let path = entry.with_context(|| format!("reading {}", dir.display()))?.path();
        if path.join("recipe.toml").is_file() {
            fixtures.push(path);
        }
    }
    fixtures.sort();
    Ok(fixtures)
}

/// `cargo xtask suite`.
pub fn run(args: &[String]) -> Result<()> {
    let (fixtures, out) = parse(args)?;
    let root = crate::repo_root();
    let cache =
        std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
    let started = std::time::Instant::now();
    let mut boards = Vec::new();
    for fixture in &fixtures {
        boards.push(fixture_board(fixture, &cache, &root.join(PAPER_CONFIG), &out)?);
    }
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let md = out.join("scoreboard.md");
    std::fs::write(&md, markdown(&boards)).with_context(|| format!("writing {}", md.display()))?;
    let json = out.join("scoreboard.json");
    std::fs::write(&json, to_json(&boards))
        .with_context(|| format!("writing {}", json.display()))?;
    for b in &boards {
        cost_chart(b, &out.join(format!("{}-cost.svg", b.fixture)))?;
    }
    print!("{}", markdown(&boards));
    println!(
        "{} fixtures in {:.0} s; scoreboard in {}",
        boards.len(),
        started.elapsed().as_secs_f64(),
        md.display()
    );
    let regressed: Vec<&str> = boards.iter().filter_map(|b| b.regression.as_deref()).collect();
    if !regressed.is_empty() {
        bail!("regression:\n{}", regressed.join("\n"));
    }
    Ok(())
}

fn fixture_board(fixture: &Path, cache: &Path, paper: &Path, out: &Path) -> Result<Board> {
    let name = fixture.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let quiet = |_: usize, _: usize| {};
    let ladder = Scene::open(fixture, &[], cache, &quiet)?;
    // The paper's policy under the fixture's own layers, as the replay reads it.
    let layers: Vec<&Path> =
        std::iter::once(paper).chain(ladder.config_files.iter().map(PathBuf::as_path)).collect();
    let paper_config = Config::from_files(&layers)?;
    let mut variants: Vec<(String, Config)> =
        vec![("ladder".into(), ladder.config.clone()), ("paper".into(), paper_config)];
    for rung in &ladder.config.reconf.order {
        let mut c = ladder.config.clone();
        c.reconf.order = vec![rung.clone()];
        variants.push((rung.clone(), c));
    }
    let mut scores = Vec::new();
    for (variant, mut config) in variants {
        config.features.kernels = crate::kernels_from_env();
        let dir = out.join(&name).join(&variant);
        let mut pipeline = Pipeline::from_config(&config, &ladder.dataset)?;
        let (mut alphas, mut distance_m, mut last) = (Vec::new(), 0.0, None);
        let options = RunOptions { force: true, ..RunOptions::new(&dir) };
        let report = run_dataset(&mut pipeline, &ladder.dataset, &options, |r, _| {
            alphas.push(r.decision.time);
            if let (Some(a), Some(b)) = (last, r.truth) {
                distance_m += pmslam::depth::Pose2::distance_to(&a, &b);
            }
            last = r.truth;
        })
        .with_context(|| format!("{name}, {variant}"))?;
        alphas.sort_by(f64::total_cmp);
        let p95 = alphas.get((alphas.len() * 95).div_ceil(100).saturating_sub(1)).copied();
        let mean = alphas.iter().sum::<f64>() / alphas.len().max(1) as f64;
        println!(
            "{name:<10} {variant:<14} ATE {:.4} m",
            report.ate_aligned.map_or(f64::NAN, |a| a.rmse_m)
        );
        scores.push(Score {
            variant,
            report,
            distance_m,
            mean_alpha_s: mean,
            p95_alpha_s: p95.unwrap_or(0.0),
        });
    }
    let verdicts = verdicts(&ladder.config, &scores);
    // The variants the replay stores run the same configurations: compare them.
    let stored =
        [("reconfigurable", "paper"), ("surf_only", "surf"), ("saliency_only", "saliency")];
    let runs: Vec<(&str, PathBuf)> = stored
        .iter()
        .filter(|(_, v)| scores.iter().any(|s| s.variant == *v))
        .map(|(e, v)| (*e, out.join(&name).join(v)))
        .collect();
    let regression = crate::replay::check_runs(fixture, &runs).err().map(|e| format!("{e:#}"));
    Ok(Board { fixture: name, scores, verdicts, regression })
}

/// Whether a mean time `alpha` is "fast" for the engine: the confidence with the error at
/// the bottom of its range is what it is with the time there too.
fn is_fast(config: &Config, alpha: f64) -> bool {
    let engine = &config.fis;
    let inputs = &engine.definition().inputs;
    let mut state = engine.state();
    let mut at = |t: f64| engine.evaluate(&mut state, &[t, inputs[1].min]).map(|o| o[0]).ok();
    match (at(alpha), at(inputs[0].min)) {
        (Some(a), Some(b)) => a >= b,
        _ => false,
    }
}

fn verdicts(config: &Config, scores: &[Score]) -> Vec<(String, bool)> {
    let find = |v: &str| scores.iter().find(|s| s.variant == v);
    let rungs = &config.reconf.order;
    let fixed: Vec<&Score> = rungs.iter().filter_map(|r| find(r)).collect();
    let (Some(ladder), Some(first)) = (find("ladder"), rungs.first().and_then(|r| find(r))) else {
        return Vec::new();
    };
    let best = fixed.iter().map(|s| s.ate()).fold(f64::INFINITY, f64::min);
    let fast = is_fast(config, first.mean_alpha_s);
    let share = ladder.report.total_time_s / first.report.total_time_s;
    vec![
        (
            format!(
                "ladder ATE {:.4} m <= {ATE_RATIO} x the best fixed rung's {best:.4} m",
                ladder.ate()
            ),
            ladder.ate() <= ATE_RATIO * best,
        ),
        (
            if fast {
                format!(
                    "`{}` alone is already fast (mean α {:.4} s)",
                    first.variant, first.mean_alpha_s
                )
            } else {
                format!(
                    "ladder total α {:.0} % of `{}` alone's (at most {:.0} %)",
                    100.0 * share,
                    first.variant,
                    100.0 * ALPHA_SHARE
                )
            },
            fast || share <= ALPHA_SHARE,
        ),
        (
            format!("every variant's ATE <= {:.0} % of the distance", 100.0 * ATE_PER_DISTANCE),
            scores.iter().all(|s| s.ate() <= ATE_PER_DISTANCE * s.distance_m),
        ),
    ]
}

fn markdown(boards: &[Board]) -> String {
    let mut s = String::from("# Scoreboard\n\n");
    for b in boards {
        let _ = writeln!(s, "## {}\n", b.fixture);
        s.push_str(
            "| variant | steps | ATE | % of distance | final error | total α | mean α | p95 α |\n",
        );
        s.push_str("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
        for sc in &b.scores {
            let r = &sc.report;
            let _ = writeln!(
                s,
                "| {} | {} | {:.4} m | {:.2} % | {} | {:.2} s | {:.4} s | {:.4} s |",
                sc.variant,
                r.switches,
                sc.ate(),
                100.0 * sc.ate() / sc.distance_m,
                r.final_error_m.map_or_else(|| "-".into(), |e| format!("{e:.3} m")),
                r.total_time_s,
                sc.mean_alpha_s,
                sc.p95_alpha_s
            );
        }
        s.push('\n');
        for (what, ok) in &b.verdicts {
            let _ = writeln!(s, "- {}: {what}", if *ok { "met" } else { "**not met**" });
        }
        s.push('\n');
    }
    s
}

fn num(v: f64) -> String {
    if v.is_finite() { format!("{v}") } else { "null".into() }
}

fn to_json(boards: &[Board]) -> String {
    let fixtures: Vec<String> = boards
        .iter()
        .map(|b| {
            let variants: Vec<String> = b
                .scores
                .iter()
                .map(|sc| {
                    let r = &sc.report;
                    format!(
                        "{{ \"variant\": {:?}, \"steps\": {}, \"ate_m\": {}, \"distance_m\": {}, \"final_error_m\": {}, \"total_alpha_s\": {}, \"mean_alpha_s\": {}, \"p95_alpha_s\": {}, \"configurations\": {:?} }}",
                        sc.variant,
                        r.switches,
                        num(sc.ate()),
                        num(sc.distance_m),
                        num(r.final_error_m.unwrap_or(f64::NAN)),
                        num(r.total_time_s),
                        num(sc.mean_alpha_s),
                        num(sc.p95_alpha_s),
                        r.configurations
                    )
                })
                .collect();
            let verdicts: Vec<String> = b
                .verdicts
                .iter()
                .map(|(w, ok)| format!("{{ \"claim\": {w:?}, \"met\": {ok} }}"))
                .collect();
            format!(
                "  {{ \"fixture\": {:?}, \"variants\": [\n    {}\n  ], \"verdicts\": [\n    {}\n  ] }}",
                b.fixture,
                variants.join(",\n    "),
                verdicts.join(",\n    ")
            )
        })
        .collect();
    format!("{{ \"fixtures\": [\n{}\n] }}\n", fixtures.join(",\n"))
}

fn cost_chart(board: &Board, path: &Path) -> Result<()> {
    let series = board
        .scores
        .iter()
        .map(|s| Series::points(s.variant.clone(), vec![(s.report.total_time_s, s.ate())]))
        .collect();
    let title = format!("{}: error against cost", board.fixture);
    plot::scatter(
        path,
        &Chart {
            title: &title,
            x_label: "total α over the run (s)",
            y_label: "ATE (m)",
            series,
            hlines: Vec::new(),
            vlines: Vec::new(),
            equal_aspect: false,
        },
    )
}
