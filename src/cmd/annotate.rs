//! `ambient annotate`: the t_min classifier, its curve, and σ_tmin for a D_q dataset
//! (`ambient_eval::harness::annotate_dq` does the work).

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

use ambient_eval::harness::{annotate_dq, SIGMA_FILE};
use ambient_nmp::classifier::ClassifierConfig;
use ambient_nmp::trainer::TrainConfig;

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
    let dev = super::device(&a.device)?;
    let cfg = ClassifierConfig {
        steps: a.steps,
        tau: a.tau,
        seed: a.seed,
        ..ClassifierConfig::default()
    };
    // `annotate_dq` checks the settings (`ClassifierConfig::check`) before it reads or
    // writes anything.
    let bar = ProgressBar::new(cfg.steps as u64);
    bar.set_style(ProgressStyle::with_template(
        "classifier {bar:40} {pos}/{len} [{elapsed_precise}] {msg}",
    )?);
    let out = a.out.clone().unwrap_or_else(|| a.dq.join("annotation"));
    let summary = annotate_dq(
        &a.dp,
        &a.dq,
        &out,
        &cfg,
        // The training default's schedule, which the σ must share.
        TrainConfig::default().diffusion_steps,
        dev,
        &|s, l| {
            bar.set_position(s as u64);
            bar.set_message(format!("BCE {l:.4}"));
        },
    );
    bar.finish_and_clear();
    let summary = summary?;
    println!(
        "{}: sigma_tmin = {:.4} (t_min = {}, threshold {:.2}); per-sample sigma in {}",
        out.display(),
        summary.sigma_tmin,
        summary.t_min,
        summary.threshold,
        out.join(SIGMA_FILE).display()
    );
    Ok(())
}
