//! `ambient bench trajopt`: the flags of `ambient_lab::bench::trajopt`.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use ambient_lab::bench::trajopt::{self, TrajOptBenchConfig};
use ambient_planners::bridge::drake_arm::{DrakeKtoConfig, IkSolver};
use ambient_planners::bridge::pool::WorkerCommand;

#[derive(Args)]
pub struct TrajOptBenchArgs {
    /// Arm scene; omitted, the shipped default shelf scene.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Queries drawn by the query sampler.
    #[arg(long, default_value_t = 20)]
    n: usize,
    #[arg(long, default_value_t = 3)]
    seed: u64,
    /// Drake's solver.
    #[arg(long, default_value = "ipopt", value_parser = ["ipopt", "snopt"])]
    drake_solver: String,
    /// Drake's time limit per query (s).
    #[arg(long, default_value_t = 30.0)]
    time_limit: f64,
    /// Drake worker processes (each solve is timed in its own process).
    #[arg(long, default_value_t = 1)]
    drake_workers: usize,
    /// Write every row as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(a: TrajOptBenchArgs) -> Result<()> {
    let scene = super::load_arm_scene(a.scene.as_deref())?;
    let config = TrajOptBenchConfig {
        queries: a.n,
        seed: a.seed,
        drake: DrakeKtoConfig {
            solver: IkSolver::parse(&a.drake_solver).expect("clap checks the value"),
            time_limit_s: a.time_limit,
            ..DrakeKtoConfig::default()
        },
        drake_workers: a.drake_workers,
    };
    let rows = trajopt::run(
        &scene,
        &config,
        WorkerCommand::current_exe(&["bridge-worker"])?,
    )?;
    println!("{}", trajopt::summarise(&rows).line(&a.drake_solver));
    if let Some(out) = &a.out {
        ambient_lab::write_json(out, &rows)?;
    }
    Ok(())
}
