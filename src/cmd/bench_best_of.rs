//! `ambient bench best-of`: the flags of `ambient_lab::bench::best_of`.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use ambient_lab::bench::best_of::{run as best_of, BestOfConfig};

#[derive(Args)]
pub struct BestOfBenchArgs {
    /// Checkpoint of a full-plan planner; repeat it to time several (a teacher and its
    /// distilled students, say) on the same queries in one run, query by query.
    #[arg(long, required = true)]
    checkpoint: Vec<PathBuf>,
    /// Scene (default: the built-in scene for the first checkpoint's dof).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Held-out queries timed one after another (after one untimed warm-up query).
    #[arg(long, default_value_t = 20)]
    queries: usize,
    /// Plans per query; repeat it to time several N (for example 1, 10 and 100).
    #[arg(long, default_values_t = [100])]
    n: Vec<usize>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the figures as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(a: BestOfBenchArgs) -> Result<()> {
    let report = best_of(&BestOfConfig {
        checkpoints: a.checkpoint,
        scene: a.scene,
        queries: a.queries,
        n: a.n,
        seed: a.seed,
    })?;
    print!("{}", report.summary());
    if let Some(out) = &a.out {
        ambient_lab::write_json(out, &report)?;
    }
    Ok(())
}
