//! `ambient train`: one diffusion planner from a TOML config (flags override it).

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use ambient_eval::harness::{train_run, DqEntry, RunConfig};
use ambient_nmp::trainer::Trainer;

#[derive(Args)]
pub struct TrainArgs {
    /// TOML run file: `out`, `checkpoint_every`, `[data]` and `[train]`.
    #[arg(long)]
    config: PathBuf,
    /// Replace the config's D_p datasets.
    #[arg(long)]
    dp: Vec<PathBuf>,
    /// Replace the config's D_q datasets (weight 1, the first config entry's sigmas).
    #[arg(long)]
    dq: Vec<PathBuf>,
    #[arg(long)]
    steps: Option<usize>,
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long)]
    seed: Option<u64>,
    /// Continue the run checkpointed in OUT/checkpoint.
    #[arg(long)]
    resume: bool,
    /// `cpu` or `cuda`.
    #[arg(long, default_value = "cpu")]
    device: String,
}

pub fn run(a: TrainArgs) -> Result<()> {
    let mut run: RunConfig = super::read_config(&a.config)?;
    if !a.dp.is_empty() {
        run.data.dp = a.dp.clone();
    }
    if !a.dq.is_empty() {
        // Flag datasets take the first config entry's weight and sigmas; per-sample
        // annotation files belong to one dataset and are not carried over.
        let (weight, sigma_tmin, sigma_tmax) = run
            .data
            .dq
            .first()
            .map_or((1.0, 1.0, 0.0), |e| (e.weight, e.sigma_tmin, e.sigma_tmax));
        run.data.dq =
            a.dq.iter()
                .map(|d| DqEntry {
                    dir: d.clone(),
                    weight,
                    sigma_tmin,
                    sigma_tmax,
                    annotations: None,
                })
                .collect();
    }
    if let Some(s) = a.steps {
        run.train.steps = s;
    }
    if let Some(s) = a.seed {
        run.train.seed = s;
    }
    if let Some(o) = &a.out {
        run.out = o.clone();
    }
    let ckpt = train_run(&run, a.resume, a.steps, super::device(&a.device)?)?;
    println!(
        "{}: {} steps, loss curve {}",
        ckpt.display(),
        Trainer::read_meta(&ckpt)?.step,
        run.out.join("loss.csv").display()
    );
    Ok(())
}
