//! `ambient distill`: a one- or two-call student of a trained planner
//! (`ambient_eval::harness::distill_run` does the work).

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use ambient_eval::harness::{device, distill_run, environment_for, DistillRun};
use ambient_nmp::distill::{DistillConfig, StudentInit};
use ambient_nmp::trainer::Trainer;
use ambient_nmp::unet::UnetConfig;

#[derive(Args)]
pub struct DistillArgs {
    /// The teacher's checkpoint folder (for example models/shelf-ambient).
    #[arg(long)]
    teacher: PathBuf,
    /// The distillation's folder; the student is OUT/checkpoint.
    #[arg(long)]
    out: PathBuf,
    /// The student's network calls per plan (1 or 2).
    #[arg(long, default_value_t = DistillConfig::default().calls)]
    calls: usize,
    /// Optimiser steps (each costs CALLS forward and backward passes at --batch-size).
    #[arg(long, default_value_t = DistillConfig::default().steps)]
    steps: usize,
    #[arg(long, default_value_t = DistillConfig::default().batch_size)]
    batch_size: usize,
    /// Teacher plans drawn before training (each costs the teacher's calls once).
    #[arg(long, default_value_t = DistillConfig::default().pairs)]
    pairs: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = DistillConfig::default().lr)]
    lr: f64,
    /// Weight of the loss on the plans' second differences (their acceleration).
    #[arg(long, default_value_t = DistillConfig::default().acceleration_weight)]
    acceleration_weight: f64,
    /// Seeds the teacher's starting noise and the batches.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Seed of the query stream the conditions come from (keep it apart from the
    /// evaluation seeds).
    #[arg(long, default_value_t = 1000)]
    query_seed: u64,
    /// The student's U-Net channels per level (for example 16,32,64, a quarter of the
    /// wide arm network's arithmetic): a fresh network of the teacher's shape otherwise.
    /// Absent: the teacher's network, starting from its weights.
    #[arg(long, value_delimiter = ',')]
    student_down_dims: Option<Vec<i64>>,
    /// How a narrower student starts: `fresh` (random weights) or `teacher-channels`
    /// (every r-th channel of the teacher's weights, r its width over the student's).
    #[arg(long, default_value = "fresh", value_parser = clap::builder::PossibleValuesParser::new(StudentInit::NAMES))]
    student_init: String,
    /// Waypoints the student samples, fewer than the teacher's for speed (the network's
    /// cost is about proportional to them; for example 16 for the arm's 100). Needs a
    /// teacher with a spline projection; the student's plans are read out at the
    /// teacher's length through it. Absent: the teacher's horizon.
    #[arg(long)]
    student_horizon: Option<usize>,
    /// Scene file (default: the built-in scene for the teacher's dof).
    #[arg(long)]
    scene: Option<PathBuf>,
    #[arg(long, default_value_t = 500)]
    checkpoint_every: usize,
    /// Continue the distillation checkpointed in OUT/checkpoint.
    #[arg(long)]
    resume: bool,
    /// `cpu`, `cuda` or `cuda:N`.
    #[arg(long, default_value = "cpu")]
    device: String,
}

pub fn run(a: DistillArgs) -> Result<()> {
    let env = environment_for(a.scene.as_deref(), &a.teacher)?;
    let model = match &a.student_down_dims {
        None => None,
        Some(dims) => Some(UnetConfig {
            down_dims: dims.clone(),
            ..Trainer::read_meta(&a.teacher)?.config.model
        }),
    };
    let run = DistillRun {
        teacher: a.teacher,
        out: a.out,
        config: DistillConfig {
            calls: a.calls,
            steps: a.steps,
            batch_size: a.batch_size,
            pairs: a.pairs,
            lr: a.lr,
            seed: a.seed,
            acceleration_weight: a.acceleration_weight,
            model,
            student_init: a.student_init.parse().map_err(anyhow::Error::msg)?,
            student_horizon: a.student_horizon,
            ..DistillConfig::default()
        },
        query_seed: a.query_seed,
        checkpoint_every: a.checkpoint_every,
    };
    let ckpt = distill_run(&run, env.as_ref(), a.resume, device(&a.device)?)?;
    let meta = Trainer::read_meta(&ckpt)?;
    println!(
        "{}: {} steps, {} call(s) per plan, loss curve {}",
        ckpt.display(),
        meta.step,
        meta.config.sampler.calls(meta.config.diffusion_steps),
        run.out.join("loss.csv").display()
    );
    Ok(())
}
