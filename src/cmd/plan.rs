//! `ambient plan`: sample plans from a checkpoint for one query.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use ambient_nmp::policy::{pad_rollouts, Policy};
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
    /// A chunk policy's rollout stops within this distance of the goal, m.
    #[arg(long, default_value_t = 0.15)]
    goal_tolerance: f64,
    /// Output safetensors with `plans [1, n, H, dof]` (a chunk policy's rollouts are
    /// padded with their last position to the longest; `lengths [1, n]` gives each).
    #[arg(long, default_value = "plans.safetensors")]
    out: PathBuf,
    #[arg(long, default_value = "cpu")]
    device: String,
    /// The scene the start and goal are checked in (and the checkpoint was trained on);
    /// default: the built-in maze or shelf, by the checkpoint's dof.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Reverse process, as `ambient eval --diffusion-sampler` takes it (for example
    /// `ddim:10,grid=karras`); default: the checkpoint's `sampler`.
    #[arg(long, value_parser = super::parse_sampler)]
    diffusion_sampler: Option<ambient_nmp::sampler::Sampler>,
}

pub fn run(a: PlanArgs) -> Result<()> {
    // One validation path for queries: the checkpoint's scene decides what a valid
    // start or goal is (a NaN, a point outside the maze or inside a wall never reaches
    // the sampler, which would turn it into plausible-looking plans).
    let env = super::environment(a.scene.as_deref(), &a.checkpoint)?;
    ambient_eval::harness::checked_meta(&a.checkpoint, env.as_ref())?;
    for (name, v) in [("--start", &a.start), ("--goal", &a.goal)] {
        let q: Vec<f64> = v.iter().map(|x| *x as f64).collect();
        env.check_query(&q, name)?;
    }
    let mut t = Trainer::load_for_sampling(&a.checkpoint, super::device(&a.device)?)?;
    if let Some(sampler) = a.diffusion_sampler {
        t.config.sampler = sampler;
    }
    super::ensure_parent(&a.out)?;
    let d = t.dof as i64;
    let tensors = if let Policy::Chunk(spec) = t.config.policy {
        let paths = t.rollout(&a.start, &a.goal, a.n, a.seed, a.goal_tolerance)?;
        let (padded, lengths, longest) = pad_rollouts(&paths, t.dof);
        println!(
            "{}: {} closed-loop rollouts of up to {} positions at {} s",
            a.out.display(),
            a.n,
            longest,
            spec.dt
        );
        vec![
            (
                "plans",
                tch::Tensor::from_slice(&padded).reshape([1, a.n as i64, longest as i64, d]),
            ),
            (
                "lengths",
                tch::Tensor::from_slice(&lengths).reshape([1, a.n as i64]),
            ),
        ]
    } else {
        println!(
            "{}: {} plans of {} waypoints",
            a.out.display(),
            a.n,
            t.plan_horizon()
        );
        vec![("plans", t.sample(&a.start, &a.goal, a.n, a.seed)?)]
    };
    // Through a temporary sibling and a rename: a failed write leaves no partial file.
    ambient_nmp::tensor_file::write_atomic(&tensors, &a.out)
        .map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", a.out.display()))
}
