//! `ambient annotate`: the t_min classifier, its curve, and σ_tmin for a D_q dataset.

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

use ambient_datasets::atomic::write_atomic;
use ambient_datasets::Dataset;
use ambient_nmp::classifier::{annotate, Annotation, ClassifierConfig};
use ambient_nmp::diffusion::{Diffusion, Prediction};
use ambient_nmp::schedule::NoiseSchedule;
use ambient_nmp::train::{Normalizer, PlanTensors};

#[derive(Args)]
pub struct AnnotateArgs {
    /// High-quality dataset.
    #[arg(long)]
    dp: PathBuf,
    /// Suboptimal dataset to annotate.
    #[arg(long)]
    dq: PathBuf,
    /// Output folder (default: DQ/annotation).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Classifier training steps.
    #[arg(long, default_value_t = ClassifierConfig::default().steps)]
    steps: usize,
    /// Threshold margin: t_min is where E_q[c] reaches 0.5 - tau.
    #[arg(long, default_value_t = ClassifierConfig::default().tau)]
    tau: f64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, default_value = "cpu")]
    device: String,
}

pub fn run(a: AnnotateArgs) -> Result<()> {
    let dev = super::train::device(&a.device)?;
    let (dp, dq) = (Dataset::open(&a.dp)?, Dataset::open(&a.dq)?);
    dp.check_compatible(&dq)?;
    if !(0.0..0.5).contains(&a.tau) {
        anyhow::bail!("--tau {}: must lie in [0, 0.5)", a.tau);
    }
    let b = dp.bounds().union(&dq.bounds());
    let norm = Normalizer {
        lower: b.lower,
        upper: b.upper,
    };
    let tensors =
        |d: &Dataset| PlanTensors::new(d.plans(), d.len(), d.horizon(), d.dof(), &norm, dev).plans;
    let cfg = ClassifierConfig {
        steps: a.steps,
        tau: a.tau,
        seed: a.seed,
        ..ClassifierConfig::default()
    };
    let diffusion = Diffusion {
        schedule: NoiseSchedule::squaredcos_cap_v2(100),
        prediction: Prediction::Epsilon,
        clip_sample: false,
    };
    let bar = ProgressBar::new(cfg.steps as u64);
    bar.set_style(ProgressStyle::with_template(
        "classifier {bar:40} {pos}/{len} [{elapsed_precise}] {msg}",
    )?);
    let ann = annotate(&tensors(&dp), &tensors(&dq), &diffusion, &cfg, &|s, l| {
        bar.set_position(s as u64);
        bar.set_message(format!("BCE {l:.4}"));
    });
    bar.finish_and_clear();
    let out = a.out.clone().unwrap_or_else(|| a.dq.join("annotation"));
    std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create", out.display()))?;
    write_outputs(&out, &ann, &diffusion.schedule, &a)?;
    println!(
        "{}: sigma_tmin = {:.4} (t_min = {}, threshold {:.2}); per-sample sigma in {}",
        out.display(),
        ann.sigma_tmin,
        ann.t_min,
        ann.threshold,
        out.join("sigma.safetensors").display()
    );
    Ok(())
}

fn write_outputs(
    out: &Path,
    ann: &Annotation,
    schedule: &NoiseSchedule,
    a: &AnnotateArgs,
) -> Result<()> {
    let json = serde_json::json!({
        "dp": a.dp, "dq": a.dq, "seed": a.seed, "classifier_steps": a.steps,
        "tau": ann.tau, "threshold": ann.threshold, "t_min": ann.t_min, "sigma_tmin": ann.sigma_tmin,
        "final_bce": ann.final_loss,
    });
    let write = |name: &str, bytes: &[u8]| -> Result<()> {
        let path = out.join(name);
        write_atomic(&path, bytes).with_context(|| format!("{}: cannot write", path.display()))
    };
    write(
        "annotation.json",
        (serde_json::to_string_pretty(&json)? + "\n").as_bytes(),
    )?;
    let mut csv = String::from("t,sigma,mean_c_q,mean_c_p\n");
    for t in 0..ann.mean_q.len() {
        csv += &format!(
            "{t},{},{},{}\n",
            schedule.sigma(t),
            ann.mean_q[t],
            ann.mean_p[t]
        );
    }
    write("curve.csv", csv.as_bytes())?;
    let mut svg = String::new();
    plot_curve(&mut svg, ann).context("drawing curve.svg")?;
    write("curve.svg", svg.as_bytes())?;
    // The per-sample annotations, which training reads, come last: a folder holding them
    // is a finished annotation.
    let n = ann.sample_sigma_tmin.len() as i64;
    let tmin = tch::Tensor::from_slice(&ann.sample_sigma_tmin).to_kind(tch::Kind::Float);
    let tmax = tch::Tensor::zeros([n], (tch::Kind::Float, tch::Device::Cpu));
    let sigma = out.join("sigma.safetensors");
    ambient_nmp::tensor_file::write_atomic(&[("sigma_tmin", tmin), ("sigma_tmax", tmax)], &sigma)
        .map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", sigma.display()))
}

fn plot_curve(svg: &mut String, ann: &Annotation) -> Result<()> {
    ambient_datasets::plot::register_fonts();
    let root = SVGBackend::with_string(svg, (640, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let steps = ann.mean_q.len() as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption("classifier output on noisy plans", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(32)
        .y_label_area_size(40)
        .build_cartesian_2d(0.0..steps, 0.0..1.0)?;
    chart
        .configure_mesh()
        .x_desc("diffusion step t")
        .y_desc("mean c(A_t, t)")
        .draw()?;
    let line = |v: &[f64]| {
        v.iter()
            .enumerate()
            .map(|(t, &c)| (t as f64, c))
            .collect::<Vec<_>>()
    };
    chart
        .draw_series(LineSeries::new(line(&ann.mean_q), BLUE.stroke_width(2)))?
        .label("D_q")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLUE));
    chart
        .draw_series(LineSeries::new(line(&ann.mean_p), RED.stroke_width(2)))?
        .label("D_p")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RED));
    chart.draw_series(DashedLineSeries::new(
        [(0.0, ann.threshold), (steps, ann.threshold)],
        6,
        4,
        BLACK.stroke_width(1),
    ))?;
    chart.draw_series([Circle::new(
        (ann.t_min as f64, ann.threshold),
        5,
        BLACK.filled(),
    )])?;
    chart.configure_series_labels().border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}
