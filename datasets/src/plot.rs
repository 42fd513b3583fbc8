//! SVG pictures of a maze with a sample of each dataset's plans, side by side — the
//! paper's "GCS vs RRT" figure.

use plotters::prelude::*;
use std::path::Path;

use ambient_scenes::Maze;

use crate::error::DatasetError;
use crate::loader::Dataset;

const PANEL: u32 = 520;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Registers the embedded DejaVu Sans as plotters' `sans-serif`, so text is measured and
/// rasterised the same way on every machine, without system fonts. Call before drawing;
/// repeating it is harmless.
pub fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // Fails only for bytes that are not a font, which `FONT` is not.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

fn plot_err(path: &Path) -> impl Fn(String) -> DatasetError + '_ {
    move |message| DatasetError::Invalid {
        context: path.display().to_string(),
        message: format!("cannot draw the plot: {message}"),
    }
}

/// One plan to draw: its waypoints (m), query, and whether it succeeded (drawn thin and
/// grey when it did not); `None` colours it by index.
#[derive(Debug, Clone)]
pub struct PanelPlan {
    pub points: Vec<(f64, f64)>,
    pub start: (f64, f64),
    pub goal: (f64, f64),
    pub success: Option<bool>,
}

/// One panel: a title and the plans drawn over the maze.
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub plans: Vec<PanelPlan>,
}

/// Draws `maze` once per dataset, with the first `n` plans of each, into an SVG at
/// `out`. Each panel is titled with the dataset's name and generator.
pub fn plot_datasets(
    maze: &Maze,
    datasets: &[&Dataset],
    n: usize,
    out: &Path,
) -> Result<(), DatasetError> {
    let panels: Vec<Panel> = datasets
        .iter()
        .map(|ds| {
            let m = ds.manifest();
            let d = ds.dof();
            Panel {
                title: format!(
                    "{} — {} ({}), {} of {}",
                    m.name,
                    m.generator.name,
                    m.generator.backend,
                    n.min(ds.len()),
                    ds.len()
                ),
                plans: ds
                    .iter()
                    .take(n)
                    .map(|s| PanelPlan {
                        points: s
                            .plan
                            .chunks_exact(d)
                            .map(|w| (w[0] as f64, w[1] as f64))
                            .collect(),
                        start: (s.start[0] as f64, s.start[1] as f64),
                        goal: (s.goal[0] as f64, s.goal[1] as f64),
                        success: None,
                    })
                    .collect(),
            }
        })
        .collect();
    plot_panels(maze, &panels, out)
}

/// Draws `maze` once per panel, side by side, with the panel's plans, into an SVG at
/// `out` (written atomically).
pub fn plot_panels(maze: &Maze, panels: &[Panel], out: &Path) -> Result<(), DatasetError> {
    register_fonts();
    let err = plot_err(out);
    let count = panels.len().max(1) as u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (PANEL * count, PANEL)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let areas = root.split_evenly((1, count as usize));
        for (area, panel) in areas.iter().zip(panels) {
            draw_panel(area, maze, panel).map_err(&err)?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    crate::atomic::write_atomic(out, svg.as_bytes()).map_err(DatasetError::io(out))
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    maze: &Maze,
    panel: &Panel,
) -> Result<(), String> {
    let b = maze.bounds();
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(28)
        .y_label_area_size(36)
        .build_cartesian_2d(b.lower[0]..b.upper[0], b.lower[1]..b.upper[1])
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()
        .map_err(|e| e.to_string())?;
    let rect = |w: &ambient_scenes::Aabb| {
        let (lo, hi) = (w.min(), w.max());
        [(lo[0], lo[1]), (hi[0], hi[1])]
    };
    let padded = RGBColor(225, 225, 225).filled();
    chart
        .draw_series(
            maze.padded_walls()
                .iter()
                .map(|w| Rectangle::new(rect(w), padded)),
        )
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(
            maze.walls()
                .iter()
                .map(|w| Rectangle::new(rect(w), BLACK.filled())),
        )
        .map_err(|e| e.to_string())?;
    for (i, p) in panel.plans.iter().enumerate() {
        let style = match p.success {
            Some(false) => RGBColor(150, 150, 150).stroke_width(1),
            _ => Palette99::pick(i).to_rgba().stroke_width(2),
        };
        chart
            .draw_series(LineSeries::new(p.points.clone(), style))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series([
                Circle::new(p.start, 4, GREEN.filled()),
                Circle::new(p.goal, 4, RED.filled()),
            ])
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Height (px) of one joint's row in [`plot_joint_datasets`].
const JOINT_ROW: u32 = 150;

/// Draws the first `n` plans of each dataset as joint-space trajectories: one column
/// per dataset, one row per joint, `q_j(t)` (rad) against time (s), with the joint's
/// limits from `lower`/`upper` as dashed lines; into an SVG at `out` (written
/// atomically). The arm counterpart of [`plot_datasets`].
pub fn plot_joint_datasets(
    datasets: &[&Dataset],
    lower: &[f64],
    upper: &[f64],
    n: usize,
    out: &Path,
) -> Result<(), DatasetError> {
    register_fonts();
    let err = plot_err(out);
    let dof = datasets.first().map_or(0, |d| d.dof());
    if lower.len() != dof || upper.len() != dof {
        return Err(err(format!(
            "{} lower and {} upper limits for {dof} joints",
            lower.len(),
            upper.len()
        )));
    }
    let cols = datasets.len().max(1);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (PANEL * cols as u32, JOINT_ROW * dof as u32 + 40))
                .into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (head, body) = root.split_vertically(40);
        let heads = head.split_evenly((1, cols));
        let cells = body.split_evenly((dof.max(1), cols));
        for (c, ds) in datasets.iter().enumerate() {
            let m = ds.manifest();
            let title = format!(
                "{} — {} ({}), {} of {}",
                m.name,
                m.generator.name,
                m.generator.backend,
                n.min(ds.len()),
                ds.len()
            );
            heads[c]
                .titled(&title, ("sans-serif", 16))
                .map_err(|e| err(e.to_string()))?;
            let t_max = ds
                .iter()
                .take(n)
                .map(|s| s.duration as f64)
                .fold(0.0, f64::max)
                .max(1e-3);
            for j in 0..dof {
                draw_joint_cell(
                    &cells[j * cols + c],
                    j,
                    (lower[j], upper[j]),
                    t_max,
                    &dataset_joint_lines(ds, j, n),
                )
                .map_err(&err)?;
            }
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    crate::atomic::write_atomic(out, svg.as_bytes()).map_err(DatasetError::io(out))
}

/// One curve of a joint-space plot: row-major `[L, dof]` positions (rad) at `times` (s).
#[derive(Debug, Clone)]
pub struct JointCurve {
    pub times: Vec<f64>,
    pub positions: Vec<f64>,
    /// Drawn in colour when true (or unknown), grey when false (a failed plan).
    pub success: Option<bool>,
}

/// Draws `curves` as one column of joint-space trajectories titled `title`: one row per
/// joint, `q_j(t)` (rad) against time (s), with the joint's limits from `lower`/`upper`
/// as dashed lines; into an SVG at `out` (written atomically). Used for evaluated plans.
pub fn plot_joint_curves(
    title: &str,
    curves: &[JointCurve],
    lower: &[f64],
    upper: &[f64],
    out: &Path,
) -> Result<(), DatasetError> {
    register_fonts();
    let err = plot_err(out);
    let dof = lower.len();
    if upper.len() != dof {
        return Err(err(format!("{dof} lower and {} upper limits", upper.len())));
    }
    if let Some(bad) = curves
        .iter()
        .find(|c| c.positions.len() != c.times.len() * dof)
    {
        return Err(err(format!(
            "a curve of {} positions at {} times is not [L, {dof}]",
            bad.positions.len(),
            bad.times.len()
        )));
    }
    let t_max = curves
        .iter()
        .flat_map(|c| c.times.last().copied())
        .fold(0.0, f64::max)
        .max(1e-3);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (PANEL, JOINT_ROW * dof as u32 + 40))
            .into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (head, body) = root.split_vertically(40);
        head.titled(title, ("sans-serif", 16))
            .map_err(|e| err(e.to_string()))?;
        let cells = body.split_evenly((dof.max(1), 1));
        for j in 0..dof {
            let lines: Vec<JointLine> = curves
                .iter()
                .map(|c| {
                    let points = c
                        .times
                        .iter()
                        .enumerate()
                        .map(|(k, &t)| (t, c.positions[k * dof + j]))
                        .collect();
                    (points, c.success)
                })
                .collect();
            draw_joint_cell(&cells[j], j, (lower[j], upper[j]), t_max, &lines).map_err(&err)?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    crate::atomic::write_atomic(out, svg.as_bytes()).map_err(DatasetError::io(out))
}

/// One joint's curve, `(t, q_j)` points, and whether its plan succeeded.
type JointLine = (Vec<(f64, f64)>, Option<bool>);

/// The first `n` plans of `ds` as joint `joint`'s curves over each plan's own duration.
fn dataset_joint_lines(ds: &Dataset, joint: usize, n: usize) -> Vec<JointLine> {
    let (h, d) = (ds.horizon(), ds.dof());
    ds.iter()
        .take(n)
        .map(|s| {
            let dt = s.duration as f64 / (h - 1) as f64;
            let points = (0..h)
                .map(|k| (k as f64 * dt, s.plan[k * d + joint] as f64))
                .collect();
            (points, None)
        })
        .collect()
}

fn draw_joint_cell<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    joint: usize,
    (lo, hi): (f64, f64),
    t_max: f64,
    lines: &[JointLine],
) -> Result<(), String> {
    let pad = 0.05 * (hi - lo);
    let mut chart = ChartBuilder::on(area)
        .margin(6)
        .x_label_area_size(22)
        .y_label_area_size(44)
        .build_cartesian_2d(0.0..t_max, (lo - pad)..(hi + pad))
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("t (s)")
        .y_desc(format!("q{} (rad)", joint + 1))
        .draw()
        .map_err(|e| e.to_string())?;
    let grey = RGBColor(170, 170, 170);
    for limit in [lo, hi] {
        chart
            .draw_series(DashedLineSeries::new(
                [(0.0, limit), (t_max, limit)],
                4,
                4,
                grey.stroke_width(1),
            ))
            .map_err(|e| e.to_string())?;
    }
    for (i, (points, success)) in lines.iter().enumerate() {
        let style = match success {
            Some(false) => grey.stroke_width(1),
            _ => Palette99::pick(i).to_rgba().stroke_width(1),
        };
        chart
            .draw_series(LineSeries::new(points.iter().copied(), style))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}
