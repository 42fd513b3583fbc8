//! `ambient bench fuzz`: the flags of `ambient_lab::fuzz`; fails when a reader panicked
//! or rejected an input unclearly.

use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

use ambient_lab::fuzz::{run as fuzz, FuzzConfig};

#[derive(Args)]
pub struct FuzzBenchArgs {
    /// Mutated inputs per target.
    #[arg(long, default_value_t = 1000)]
    inputs: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Comma-separated targets (default: all that have seeds).
    #[arg(long, value_delimiter = ',')]
    targets: Vec<String>,
    /// A complete dataset folder: seeds for the manifest and shard targets.
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// A checkpoint folder: seeds for the checkpoint JSON and weights targets.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Write the figures as JSON here (reproducers go beside it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Targets fuzzed at once, one thread each. Each target's figures are the same for
    /// any value (each has its own seeded stream); wall time falls with more cores.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
}

pub fn run(a: FuzzBenchArgs) -> Result<()> {
    let config = FuzzConfig {
        inputs: a.inputs,
        seed: a.seed,
        targets: a.targets,
        dataset: a.dataset,
        checkpoint: a.checkpoint,
        // The first panics' and unclear errors' inputs go beside the JSON.
        reproducers: a.out.as_ref().map(|o| o.with_extension("reproducers")),
        jobs: a.jobs,
    };
    let report = fuzz(&config, &|r| println!("{}", r.line()))?;
    if let Some(out) = &a.out {
        ambient_lab::write_json(out, &report)?;
    }
    let (panics, unclear) = report.failures();
    if panics + unclear > 0 {
        bail!("{panics} panics and {unclear} unclear rejections (reproducers beside --out)");
    }
    Ok(())
}
