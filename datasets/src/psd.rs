//! Spectral analysis of a dataset's plans: the average power spectral density along time
//! and its power-law slope (the paper's "spectral power law" of robot actions).
//!
//! Each coordinate is min–max normalised to [−1, 1] over the dataset, each plan's
//! coordinate series gets a periodogram |DFT|² / H, the periodograms are averaged over
//! plans and coordinates, the DC term is dropped, and log₁₀ P is fitted against log₁₀ f
//! by least squares. The paper reports a slope of −1.82 for its GCS data.

use plotters::prelude::*;
use rustfft::{num_complex::Complex, FftPlanner};
use serde::Serialize;
use std::path::Path;

use crate::error::DatasetError;
use crate::loader::Bounds;

/// An average power spectrum and its fitted power law P ≈ 10^intercept · f^slope.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Psd {
    /// Frequencies in cycles per plan (1 … H/2; DC dropped).
    pub frequency: Vec<f64>,
    /// Mean periodogram at each frequency (normalised units² per bin).
    pub power: Vec<f64>,
    pub slope: f64,
    pub intercept: f64,
    /// Plans averaged.
    pub plans: usize,
}

/// The average PSD of row-major `plans [N, H, dof]`, normalised by `bounds`.
///
/// ```
/// use ambient_datasets::psd::average_psd;
/// use ambient_datasets::Bounds;
/// // A pure tone at 4 cycles per plan puts all power at f = 4.
/// let h = 64;
/// let plan: Vec<f32> = (0..h).map(|k| (std::f32::consts::TAU * 4.0 * k as f32 / h as f32).sin()).collect();
/// let psd = average_psd(&plan, 1, h, 1, &Bounds { lower: vec![-1.0], upper: vec![1.0] });
/// let peak = psd.power.iter().cloned().fold(0.0, f64::max);
/// assert_eq!(psd.power[3], peak); // frequency[3] = 4
/// ```
pub fn average_psd(plans: &[f32], n: usize, horizon: usize, dof: usize, bounds: &Bounds) -> Psd {
    assert_eq!(plans.len(), n * horizon * dof, "plans are not [N, H, dof]");
    assert!(horizon >= 4 && n > 0, "need plans of at least 4 waypoints");
    let fft = FftPlanner::<f64>::new().plan_fft_forward(horizon);
    let bins = horizon / 2;
    let mut power = vec![0.0; bins];
    let mut buf = vec![Complex::new(0.0, 0.0); horizon];
    for p in 0..n {
        for d in 0..dof {
            let (lo, hi) = (bounds.lower[d] as f64, bounds.upper[d] as f64);
            let range = (hi - lo).max(1e-12);
            for (k, b) in buf.iter_mut().enumerate() {
                let v = plans[(p * horizon + k) * dof + d] as f64;
                *b = Complex::new(2.0 * (v - lo) / range - 1.0, 0.0);
            }
            fft.process(&mut buf);
            for (k, acc) in power.iter_mut().enumerate() {
                *acc += buf[k + 1].norm_sqr() / horizon as f64;
            }
        }
    }
    for v in &mut power {
        *v /= (n * dof) as f64;
    }
    let frequency: Vec<f64> = (1..=bins).map(|k| k as f64).collect();
    let (slope, intercept) = fit_log_log(&frequency, &power);
    Psd {
        frequency,
        power,
        slope,
        intercept,
        plans: n,
    }
}

/// Least-squares line through (log₁₀ x, log₁₀ y), skipping non-positive y.
fn fit_log_log(x: &[f64], y: &[f64]) -> (f64, f64) {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(_, v)| **v > 0.0)
        .map(|(a, b)| (a.log10(), b.log10()))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let slope = sxy / sxx;
    (slope, my - slope * mx)
}

/// Draws each named spectrum on log–log axes with its fitted line into an SVG at `out`.
pub fn plot_psd(spectra: &[(String, &Psd)], out: &Path) -> Result<(), DatasetError> {
    crate::plot::register_fonts();
    let err = |m: String| DatasetError::Invalid {
        context: out.display().to_string(),
        message: format!("cannot draw the plot: {m}"),
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 460)).into_drawing_area();
        draw(&root, spectra).map_err(err)?;
    }
    crate::atomic::write_atomic(out, svg.as_bytes()).map_err(DatasetError::io(out))
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    spectra: &[(String, &Psd)],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let all = spectra.iter().flat_map(|(_, p)| p.power.iter().copied());
    let (lo, hi) = all
        .filter(|v| *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let fmax = spectra
        .iter()
        .flat_map(|(_, p)| p.frequency.last().copied())
        .fold(2.0, f64::max);
    let (lo, hi) = if lo.is_finite() {
        (lo / 2.0, hi * 2.0)
    } else {
        (1e-6, 1.0)
    };
    let mut chart = ChartBuilder::on(root)
        .caption(
            "average power spectral density of the plans",
            ("sans-serif", 18),
        )
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((1.0..fmax).log_scale(), (lo..hi).log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("frequency (cycles per plan)")
        .y_desc("power (normalised)")
        .draw()
        .map_err(e)?;
    for (i, (name, p)) in spectra.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let pts: Vec<(f64, f64)> = p
            .frequency
            .iter()
            .zip(&p.power)
            .filter(|(_, v)| **v > 0.0)
            .map(|(f, v)| (*f, *v))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(e)?
            .label(format!("{name}: slope {:.2}", p.slope))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
        let fit = |f: f64| 10f64.powf(p.intercept) * f.powf(p.slope);
        chart
            .draw_series(DashedLineSeries::new(
                [(1.0, fit(1.0)), (fmax, fit(fmax))],
                5,
                4,
                color.stroke_width(1),
            ))
            .map_err(e)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}
