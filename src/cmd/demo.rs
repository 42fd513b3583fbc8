//! `ambient demo`: the main job on small embedded defaults — generate a small maze
//! dataset pair, train data filtering, one co-training and one Ambient planner,
//! evaluate them and write the report and plots (minutes on 2 cores).

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

use ambient_datasets::plot::plot_datasets;
use ambient_datasets::Dataset;

use ambient_eval::harness::{sweep, Grid, SweepConfig, SweepContext};

/// The paper's sweep file, whose training settings the demo shares.
const SWEEP_CONFIG: &str = include_str!("../../configs/maze_sweep.toml");

#[derive(Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "runs/demo")]
    out: PathBuf,
    /// D_p samples (GCS).
    #[arg(long, default_value_t = 20)]
    dp: usize,
    /// D_q samples (OMPL RRT).
    #[arg(long, default_value_t = 500)]
    dq: usize,
    /// Training steps per planner.
    #[arg(long, default_value_t = 1000)]
    steps: usize,
    /// Held-out evaluation queries per planner.
    #[arg(long, default_value_t = 200)]
    queries: usize,
    #[arg(long, default_value = "cpu")]
    device: String,
}

/// The demo's sweep: the paper's settings at demo scale, three runs.
pub fn demo_config(a: &DemoArgs) -> Result<SweepConfig> {
    let mut cfg: SweepConfig =
        toml::from_str(SWEEP_CONFIG).context("configs/maze_sweep.toml (embedded)")?;
    cfg.out = a.out.clone();
    cfg.data.dp = a.dp;
    cfg.data.dq = a.dq;
    cfg.train.steps = a.steps;
    cfg.eval.queries = a.queries;
    cfg.grid = Grid {
        filter: true,
        cotrain_alpha: vec![0.019],
        ambient_sigma_tmin: vec![0.074],
        ablation_sigma_tmin: Vec::new(),
    };
    Ok(cfg)
}

pub fn run(a: DemoArgs) -> Result<()> {
    let cfg = demo_config(&a)?;
    let command = format!(
        "ambient demo --out {} --dp {} --dq {} --steps {} --queries {}",
        a.out.display(),
        a.dp,
        a.dq,
        a.steps,
        a.queries
    );
    let ctx = SweepContext {
        device: super::train::device(&a.device)?,
        runtime: Some(super::generate::runtime(None)?),
        command,
    };
    let results = sweep(&cfg, &[], &ctx)?;
    let data = a.out.join("data");
    let dp = Dataset::open(&data.join("dp"))?;
    let dq = Dataset::open(&data.join("dq"))?;
    let svg = a.out.join("datasets.svg");
    plot_datasets(dp.maze()?, &[&dp, &dq], 20, &svg)?;
    println!(
        "\ndemo finished in {:.0} s ({} planners).\n  report: {}\n  plots:  {}, {}, {}\n  per-planner plans: {}/runs/<name>/eval/plans.svg",
        results.wall_time_s,
        results.runs.len(),
        a.out.join("results.md").display(),
        a.out.join("pareto.svg").display(),
        a.out.join("pareto.png").display(),
        svg.display(),
        a.out.display()
    );
    Ok(())
}
