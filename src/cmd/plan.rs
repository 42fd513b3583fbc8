//! `ambient plan`: sample plans from a checkpoint for one query.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;

use ambient_nmp::trainer::Trainer;

#[derive(Args)]
pub struct PlanArgs {
    /// Checkpoint folder (holding checkpoint.json).
    #[arg(long)]
    checkpoint: PathBuf,
    /// Start, comma-separated (m or rad).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    start: Vec<f32>,
    /// Goal, comma-separated.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    goal: Vec<f32>,
    /// Plans to sample.
    #[arg(long, default_value_t = 16)]
    n: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output safetensors with `plans [1, n, H, dof]`.
    #[arg(long, default_value = "plans.safetensors")]
    out: PathBuf,
    #[arg(long, default_value = "cpu")]
    device: String,
}

pub fn run(a: PlanArgs) -> Result<()> {
    let t = Trainer::load_for_sampling(&a.checkpoint, super::train::device(&a.device)?)?;
    for (name, v) in [("--start", &a.start), ("--goal", &a.goal)] {
        if v.len() != t.dof {
            bail!(
                "{name} has {} values; the checkpoint plans for dof {}",
                v.len(),
                t.dof
            );
        }
    }
    let plans = t.sample(&a.start, &a.goal, a.n, a.seed);
    super::ensure_parent(&a.out)?;
    tch::Tensor::write_safetensors(&[("plans", plans)], &a.out)
        .with_context(|| format!("{}: cannot write", a.out.display()))?;
    println!(
        "{}: {} plans of {} waypoints",
        a.out.display(),
        a.n,
        t.horizon
    );
    Ok(())
}
