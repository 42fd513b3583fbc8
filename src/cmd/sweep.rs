//! `ambient sweep`: train and evaluate a grid of recipes on one pair of datasets and
//! write the table, the Pareto plot and `results.json` (`ambient_eval::harness::sweep`
//! does the work, for the maze and the arm alike).

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use ambient_eval::harness::{sweep, SweepConfig, SweepContext};

#[derive(Args)]
pub struct SweepArgs {
    /// TOML sweep file (see configs/maze_sweep.toml).
    #[arg(long)]
    config: PathBuf,
    /// Replace the config's output folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the training steps of every run.
    #[arg(long)]
    steps: Option<usize>,
    /// Use the datasets in this folder (holding `dp/` and `dq/`) instead of generating
    /// the config's `[data]`.
    #[arg(long)]
    data: Option<PathBuf>,
    /// Replace the number of evaluation queries.
    #[arg(long)]
    queries: Option<usize>,
    /// Replace `snapshot_every` (a snapshot every N training steps; 0: none).
    #[arg(long)]
    snapshot_every: Option<usize>,
    /// Replace the number of validation queries each snapshot is scored on
    /// (`eval.select_snapshot.queries`; the config must select snapshots).
    #[arg(long)]
    select_queries: Option<usize>,
    /// Only these runs (comma-separated names such as `filter,cotrain-alpha-0.019,
    /// ambient-sigma-0.074`); the reports then cover just them.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    #[arg(long, default_value = "cpu")]
    device: String,
    /// Worker processes / threads for generating the datasets (default: all cores).
    #[arg(long)]
    workers: Option<usize>,
}

pub fn run(a: SweepArgs) -> Result<()> {
    let mut cfg: SweepConfig = super::read_config(&a.config)?;
    if let Some(o) = a.out {
        cfg.out = o;
    }
    if let Some(s) = a.steps {
        cfg.train.steps = s;
    }
    if let Some(q) = a.queries {
        cfg.eval.queries = q;
    }
    if let Some(n) = a.snapshot_every {
        cfg.snapshot_every = n;
    }
    if let Some(q) = a.select_queries {
        match cfg.eval.select_snapshot.as_mut() {
            Some(sel) => sel.queries = q,
            None => anyhow::bail!(
                "--select-queries {q}: {} selects no snapshots (it has no eval.select_snapshot)",
                a.config.display()
            ),
        }
    }
    if let Some(d) = &a.data {
        cfg.data.dir = Some(d.clone());
    }
    let mut command = format!("ambient sweep --config {}", a.config.display());
    if let Some(d) = &a.data {
        command.push_str(&format!(" --data {}", d.display()));
    }
    if !a.only.is_empty() {
        command.push_str(&format!(" --only {}", a.only.join(",")));
    }
    let ctx = SweepContext {
        device: super::device(&a.device)?,
        runtime: Some(super::runtime(a.workers)?),
        command,
        reports: true,
    };
    let results = sweep(&cfg, &a.only, &ctx)?;
    println!(
        "sweep: {} runs in {:.0} s; table {}, plot {}",
        results.runs.len(),
        results.wall_time_s,
        cfg.eval.report(&cfg.out, "results", "md").display(),
        cfg.eval.report(&cfg.out, "pareto", "svg").display()
    );
    Ok(())
}
