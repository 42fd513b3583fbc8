//! The "smoothness vs success" Pareto plot: one line per training method through its
//! hyper-parameter sweep, with confidence whiskers, as SVG and PNG.

use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::interval::Interval;

/// One evaluated planner on the plot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParetoPoint {
    /// The hyper-parameter value, e.g. `α=0.019`.
    pub label: String,
    /// Success rate in [0, 1] and its 95 % interval.
    pub success: f64,
    pub success_ci: Interval,
    /// Mean smoothness over successful plans and its standard error.
    pub smoothness: f64,
    pub smoothness_se: f64,
}

/// One method's sweep, in the order its line is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParetoSeries {
    pub name: String,
    pub points: Vec<ParetoPoint>,
}

/// Plot failures, naming the file.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot draw the plot: {message}")]
pub struct PlotError {
    pub path: String,
    pub message: String,
}

/// Indices of the points no other point dominates (higher or equal success and lower or
/// equal smoothness, one strictly), sorted by success.
///
/// ```
/// use ambient_eval::pareto_front;
/// // (success, smoothness): the middle point is dominated by the last.
/// assert_eq!(pareto_front(&[(0.5, 10.0), (0.6, 30.0), (0.9, 20.0)]), vec![0, 2]);
/// ```
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let dominated = |i: usize| {
        points.iter().any(|q| {
            let p = points[i];
            q.0 >= p.0 && q.1 <= p.1 && (q.0 > p.0 || q.1 < p.1)
        })
    };
    let mut front: Vec<usize> = (0..points.len()).filter(|&i| !dominated(i)).collect();
    front.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0));
    front
}

const SIZE: (u32, u32) = (800, 560);

/// Draws `series` (x: success rate %, y: smoothness; colours in order: blue, red, green,
/// purple, …) with dashed horizontal lines for the `references` (e.g. the datasets' own
/// smoothness) into `svg` and `png`. Each file is written beside its final name and
/// renamed into place.
pub fn plot_pareto(
    series: &[ParetoSeries],
    references: &[(String, f64)],
    title: &str,
    svg: &Path,
    png: &Path,
) -> Result<(), PlotError> {
    let err = |path: &Path| {
        let path = path.display().to_string();
        move |message: String| PlotError {
            path: path.clone(),
            message,
        }
    };
    ambient_datasets::plot::register_fonts();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
        draw(&root, series, references, title).map_err(err(svg))?;
    }
    ambient_datasets::atomic::write_atomic(svg, text.as_bytes())
        .map_err(|e| err(svg)(e.to_string()))?;

    // The PNG encoder writes the file itself: it goes to a temporary that is renamed
    // into place, or removed if drawing or the rename fails.
    let tmp = temp_name(png);
    let drawn = {
        let root = BitMapBackend::new(&tmp, SIZE).into_drawing_area();
        draw(&root, series, references, title).map_err(err(png))
    };
    let placed =
        drawn.and_then(|()| std::fs::rename(&tmp, png).map_err(|e| err(png)(e.to_string())));
    if placed.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    placed
}

/// A hidden name beside `path` keeping its extension (the PNG encoder picks the format
/// from it).
fn temp_name(path: &Path) -> std::path::PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{stem}.tmp-{}.{ext}", std::process::id()))
}

fn palette(i: usize) -> RGBColor {
    const COLORS: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(140, 86, 75),
    ];
    COLORS[i % COLORS.len()]
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    series: &[ParetoSeries],
    references: &[(String, f64)],
    title: &str,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let points = series.iter().flat_map(|s| &s.points);
    let y_values = points
        .clone()
        .flat_map(|p| {
            [
                p.smoothness + p.smoothness_se,
                p.smoothness - p.smoothness_se,
            ]
        })
        .chain(references.iter().map(|r| r.1))
        .filter(|v| v.is_finite());
    let (mut y_lo, mut y_hi) = y_values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !y_lo.is_finite() {
        (y_lo, y_hi) = (0.0, 1.0);
    }
    let pad = 0.08 * (y_hi - y_lo).max(1e-9);
    let x_lo = points
        .clone()
        .map(|p| 100.0 * p.success_ci.lower)
        .fold(100.0, f64::min);
    let x_lo = (x_lo - 5.0).clamp(0.0, 95.0).floor();
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x_lo..100.5, (y_lo - pad).max(0.0)..y_hi + pad)
        .map_err(e)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .x_desc("success rate (%)")
        .y_desc("smoothness: mean squared acceleration (m²/s⁴)")
        .y_label_formatter(&|v| format!("{v:.0}"))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    for (name, y) in references {
        let grey = RGBColor(120, 120, 120);
        let style = ShapeStyle::from(&grey).stroke_width(1);
        let dash = DashedLineSeries::new([(x_lo, *y), (100.5, *y)], 6, 4, style);
        chart.draw_series(dash).map_err(e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!("{name} data"),
                (x_lo + 0.5, *y),
                ("sans-serif", 12).into_font().color(&grey),
            )))
            .map_err(e)?;
    }
    for (i, s) in series.iter().enumerate() {
        let color = palette(i);
        let xy: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|p| p.smoothness.is_finite())
            .map(|p| (100.0 * p.success, p.smoothness))
            .collect();
        chart
            .draw_series(LineSeries::new(xy.clone(), color.stroke_width(2)))
            .map_err(e)?
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
        chart
            .draw_series(xy.iter().map(|&p| Circle::new(p, 5, color.filled())))
            .map_err(e)?;
        for p in s.points.iter().filter(|p| p.smoothness.is_finite()) {
            let (x, y) = (100.0 * p.success, p.smoothness);
            let (lo, hi) = (100.0 * p.success_ci.lower, 100.0 * p.success_ci.upper);
            let whiskers = [
                vec![(lo, y), (hi, y)],
                vec![(x, y - p.smoothness_se), (x, y + p.smoothness_se)],
            ];
            chart
                .draw_series(whiskers.into_iter().map(|w| PathElement::new(w, color)))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    p.label.clone(),
                    (x, y),
                    ("sans-serif", 11).into_font().color(&color),
                )))
                .map_err(e)?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}
