//! `ambient demo`: the main job on small embedded defaults.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use ambient_datasets::plot::plot_datasets;
use ambient_datasets::Dataset;

use super::generate::{generate, MazeGenArgs};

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
}

pub fn run(a: DemoArgs) -> Result<()> {
    let data = a.out.join("data");
    generate(&MazeGenArgs {
        out: data.clone(),
        scene: None,
        config: None,
        dp: Some(a.dp),
        dq: Some(a.dq),
        dq_planner: None,
        seed: None,
        horizon: None,
        rrt_range: None,
        shard_size: Some(100),
        workers: None,
    })?;
    let dp = Dataset::open(&data.join("dp"))?;
    let dq = Dataset::open(&data.join("dq"))?;
    dp.check_compatible(&dq)?;
    let svg = a.out.join("maze.svg");
    plot_datasets(dp.scene(), &[&dp, &dq], 20, &svg)?;
    println!(
        "\n{}\n\n{}\n",
        super::dataset::describe(&dp),
        super::dataset::describe(&dq)
    );
    println!(
        "demo: datasets in {}, plot at {}",
        data.display(),
        svg.display()
    );
    Ok(())
}
