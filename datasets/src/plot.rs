//! SVG pictures of a maze with a sample of each dataset's plans, side by side — the
//! paper's "GCS vs RRT" figure.

use plotters::prelude::*;
use std::path::Path;

use ambient_scenes::Maze;

use crate::error::DatasetError;
use crate::loader::Dataset;

const PANEL: u32 = 520;

fn plot_err(path: &Path) -> impl Fn(String) -> DatasetError + '_ {
    move |message| DatasetError::Invalid {
        context: path.display().to_string(),
        message: format!("cannot draw the plot: {message}"),
    }
}

/// Draws `maze` once per dataset, with the first `n` plans of each, into an SVG at
/// `out`. Each panel is titled with the dataset's name and generator.
pub fn plot_datasets(
    maze: &Maze,
    datasets: &[&Dataset],
    n: usize,
    out: &Path,
) -> Result<(), DatasetError> {
    let err = plot_err(out);
    let panels = datasets.len().max(1) as u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (PANEL * panels, PANEL)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let areas = root.split_evenly((1, panels as usize));
        for (area, ds) in areas.iter().zip(datasets) {
            let m = ds.manifest();
            let title = format!(
                "{} — {} ({}), {} of {}",
                m.name,
                m.generator.name,
                m.generator.backend,
                n.min(ds.len()),
                ds.len()
            );
            draw_panel(area, maze, ds, n, &title).map_err(&err)?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    crate::atomic::write_atomic(out, svg.as_bytes()).map_err(DatasetError::io(out))
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    maze: &Maze,
    ds: &Dataset,
    n: usize,
    title: &str,
) -> Result<(), String> {
    let b = maze.bounds();
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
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
    let d = ds.dof();
    for s in ds.iter().take(n) {
        let color = Palette99::pick(s.index).to_rgba();
        let pts: Vec<(f64, f64)> = s
            .plan
            .chunks_exact(d)
            .map(|w| (w[0] as f64, w[1] as f64))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(|e| e.to_string())?;
        let (s0, g0) = (
            (s.start[0] as f64, s.start[1] as f64),
            (s.goal[0] as f64, s.goal[1] as f64),
        );
        chart
            .draw_series([
                Circle::new(s0, 4, GREEN.filled()),
                Circle::new(g0, 4, RED.filled()),
            ])
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}
