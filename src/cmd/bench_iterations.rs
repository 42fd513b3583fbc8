//! `ambient bench arm-iterations`: the flags of `ambient_lab::bench::arm_iterations`.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use ambient_lab::bench::arm_iterations::{run as replay, ArmIterationsConfig, Stream};

#[derive(Args)]
pub struct ArmIterationsBenchArgs {
    /// Whose queries: `dq` (raw RRTConnect plans) or `dp` (the optimiser's initial
    /// paths), each with that dataset's planner settings.
    #[arg(long, default_value = "dq", value_parser = ["dq", "dp"])]
    stream: String,
    /// Replay the first attempts of slots 0..N, the searches the dataset itself runs.
    #[arg(long, default_value_t = 10_000)]
    slots: u64,
    /// Replay only these slots (comma-separated), e.g. a manifest's failed attempts.
    #[arg(long, value_delimiter = ',')]
    only: Vec<u64>,
    /// The datasets' seed (`[data] seed` of a sweep file).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Iteration cap while measuring; omitted, none (only the clock ends a search).
    #[arg(long)]
    max_iterations: Option<usize>,
    /// Wall-clock limit per search (s).
    #[arg(long, default_value_t = 10.0)]
    time_limit: f64,
    /// Arm scene; omitted, the built-in shelf (what `environment = "shelf"` generates on).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Write the summary and every search as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(a: ArmIterationsBenchArgs) -> Result<()> {
    let scene = super::load_arm_scene(a.scene.as_deref())?;
    let config = ArmIterationsConfig {
        stream: if a.stream == "dp" {
            Stream::Dp
        } else {
            Stream::Dq
        },
        slots: if a.only.is_empty() {
            (0..a.slots).collect()
        } else {
            a.only
        },
        seed: a.seed,
        max_iterations: a.max_iterations,
        time_limit_s: a.time_limit,
    };
    let progress = indicatif::ProgressBar::new(config.slots.len() as u64);
    let report = replay(&scene, &config, &|| progress.inc(1))?;
    progress.finish_and_clear();
    print!("{}", report.summary());
    if let Some(path) = &a.out {
        ambient_lab::write_json(path, &report)?;
    }
    Ok(())
}
