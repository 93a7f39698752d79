//! SVG charts for the replay's figures (the paper's Figures 7-11), drawn with plotters' SVG
//! backend: no font files, deterministic output.

use std::path::Path;

use anyhow::{Result, anyhow};
use plotters::prelude::*;

/// One line of a chart.
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Points in data coordinates.
    pub points: Vec<(f64, f64)>,
    /// Dashed (for references such as a commanded path).
    pub dashed: bool,
}

impl Series {
    /// A series drawn as markers only (one point per variant of a scoreboard).
    pub fn points(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series { name: name.into(), points, dashed: false }
    }
}

/// A line chart; `hlines`/`vlines` are labelled reference lines (a threshold, a switch).
pub struct Chart<'a> {
    /// Title.
    pub title: &'a str,
    /// Horizontal axis label.
    pub x_label: &'a str,
    /// Vertical axis label.
    pub y_label: &'a str,
    /// The lines.
    pub series: Vec<Series>,
    /// Horizontal reference lines.
    pub hlines: Vec<(f64, String)>,
    /// Vertical reference lines.
    pub vlines: Vec<(f64, String)>,
    /// Same scale on both axes (trajectories).
    pub equal_aspect: bool,
}

const WIDTH: u32 = 900;
const HEIGHT: u32 = 560;
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(90, 90, 90),
];

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

fn bounds(chart: &Chart<'_>) -> (f64, f64, f64, f64) {
    let mut b = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for s in &chart.series {
        for &(x, y) in s.points.iter().filter(|(x, y)| x.is_finite() && y.is_finite()) {
            b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
        }
    }
    for (y, _) in &chart.hlines {
        b = (b.0, b.1, b.2.min(*y), b.3.max(*y));
    }
    for (x, _) in &chart.vlines {
        b = (b.0.min(*x), b.1.max(*x), b.2, b.3);
    }
    if !b.0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |lo: f64, hi: f64| {
        let span = if hi > lo { hi - lo } else { 1.0 };
        (lo - 0.04 * span, hi + 0.04 * span)
    };
    let (x0, x1) = pad(b.0, b.1);
    let (mut y0, mut y1) = pad(b.2, b.3);
    if chart.equal_aspect {
        // Widen the y range so one metre is as long on both axes.
        let plot_aspect = f64::from(HEIGHT - 120) / f64::from(WIDTH - 120);
        let want = (x1 - x0) * plot_aspect;
        if want > y1 - y0 {
            let c = 0.5 * (y0 + y1);
            (y0, y1) = (c - 0.5 * want, c + 0.5 * want);
        }
    }
    (x0, x1, y0, y1)
}

/// Draws `chart` to an SVG file, its series as lines.
pub fn line_chart(path: &Path, chart: &Chart<'_>) -> Result<()> {
    draw(path, chart, false)
}

/// Draws `chart` to an SVG file, its series as markers (a scatter plot).
pub fn scatter(path: &Path, chart: &Chart<'_>) -> Result<()> {
    draw(path, chart, true)
}

fn draw(path: &Path, chart: &Chart<'_>, markers: bool) -> Result<()> {
    let root = SVGBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (x0, x1, y0, y1) = bounds(chart);
    let mut c = ChartBuilder::on(&root)
        .caption(chart.title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc(chart.x_label)
        .y_desc(chart.y_label)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    for (y, label) in &chart.hlines {
        let style = ShapeStyle::from(&BLACK.mix(0.6)).stroke_width(1);
        c.draw_series(DashedLineSeries::new(vec![(x0, *y), (x1, *y)], 6, 4, style))
            .map_err(err)?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.mix(0.6)));
    }
    for (x, label) in &chart.vlines {
        let style = ShapeStyle::from(&RGBColor(200, 120, 0)).stroke_width(2);
        c.draw_series(DashedLineSeries::new(vec![(*x, y0), (*x, y1)], 8, 4, style))
            .map_err(err)?
            .label(label.clone())
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RGBColor(200, 120, 0)));
    }
    for (i, s) in chart.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let style = ShapeStyle::from(&color).stroke_width(2);
        let pts: Vec<(f64, f64)> =
            s.points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
        let anno = if markers {
            let filled = ShapeStyle::from(&color).filled();
            c.draw_series(pts.into_iter().map(|p| Circle::new(p, 5, filled))).map_err(err)?
        } else if s.dashed {
            c.draw_series(DashedLineSeries::new(pts, 5, 4, style)).map_err(err)?
        } else {
            c.draw_series(LineSeries::new(pts, style)).map_err(err)?
        };
        anno.label(s.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// A colour from a blue-to-yellow ramp for `t` in [0, 1].
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, (f64, f64, f64)); 4] = [
        (0.0, (68.0, 1.0, 84.0)),
        (0.35, (49.0, 104.0, 142.0)),
        (0.7, (53.0, 183.0, 121.0)),
        (1.0, (253.0, 231.0, 37.0)),
    ];
    let t = t.clamp(0.0, 1.0);
    let k = STOPS.iter().position(|s| s.0 >= t).unwrap_or(STOPS.len() - 1).max(1);
    let ((t0, a), (t1, b)) = (STOPS[k - 1], STOPS[k]);
    let u = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    let mix = |p: f64, q: f64| (p + (q - p) * u).round().clamp(0.0, 255.0) as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A heat map of `z[j * xs.len() + i]` at `(xs[i], ys[j])` (the FIS surface, Figure 7), with
/// the value range in the caption.
pub fn heatmap(
    path: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    xs: &[f64],
    ys: &[f64],
    z: &[f64],
) -> Result<()> {
    if xs.len() < 2 || ys.len() < 2 || z.len() != xs.len() * ys.len() {
        return Err(anyhow!("heatmap needs a grid of at least 2 x 2 values"));
    }
    let (lo, hi) = z
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
    let root = SVGBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let caption = format!("{title} (dark {lo:.3} → bright {hi:.3})");
    let (x0, x1) = (xs[0], xs[xs.len() - 1]);
    let (y0, y1) = (ys[0], ys[ys.len() - 1]);
    let mut c = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    c.configure_mesh().x_desc(x_label).y_desc(y_label).disable_mesh().draw().map_err(err)?;
    let span = if hi > lo { hi - lo } else { 1.0 };
    let half = |v: &[f64], i: usize| -> (f64, f64) {
        let l = if i == 0 { v[0] } else { 0.5 * (v[i - 1] + v[i]) };
        let r = if i + 1 == v.len() { v[i] } else { 0.5 * (v[i] + v[i + 1]) };
        (l, r)
    };
    let mut cells = Vec::with_capacity(z.len());
    for (j, _) in ys.iter().enumerate() {
        for (i, _) in xs.iter().enumerate() {
            let v = z[j * xs.len() + i];
            // Cells overlap by a hair so anti-aliasing leaves no seams between them.
            let (ox, oy) = (1e-3 * (x1 - x0), 1e-3 * (y1 - y0));
            let (xl, xr) = half(xs, i);
            let (yl, yr) = half(ys, j);
            let (xl, xr, yl, yr) = (xl - ox, xr + ox, yl - oy, yr + oy);
            let color = if v.is_finite() { ramp((v - lo) / span) } else { RGBColor(255, 255, 255) };
            cells.push(Rectangle::new([(xl, yl), (xr, yr)], color.filled()));
        }
    }
    c.draw_series(cells).map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
