//! `ambient trajopt`: the paper's arm D_p pipeline (RRTConnect, shortcutting, trajectory
//! optimisation, dense certification) on every query of a query file.

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::path::PathBuf;

use ambient_planners::trajopt::pipeline::{
    solve_query, DpConfig, DpResults, DpSummary, TrajOptSolver,
};
use ambient_scenes::arm::files::{write_json_atomic, QueryFile, SceneRef};
use ambient_scenes::arm::ArmScene;

#[derive(Args)]
pub struct TrajOptArgs {
    /// Arm scene file.
    #[arg(long)]
    scene: PathBuf,
    /// Query file (`ambient queries`) sampled in that scene.
    #[arg(long)]
    queries: PathBuf,
    /// Optimiser (the Drake reference is not bridged yet).
    #[arg(long, default_value = "native", value_parser = ["native"])]
    solver: String,
    /// Seed of the initial plans: query k plans with seed + k.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads (0: all cores). The results do not depend on it.
    #[arg(long, default_value_t = 0)]
    workers: usize,
    /// Output folder; the results go to OUT/results.json (docs/FORMATS.md).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: TrajOptArgs) -> Result<()> {
    let scene = ArmScene::load(&a.scene)?;
    let file = QueryFile::load(&a.queries, &scene)?;
    if file.scene.hash != scene.content_hash() {
        anyhow::bail!(
            "{}: sampled in scene {} ({}), not {} ({})",
            a.queries.display(),
            file.scene.name,
            file.scene.hash,
            scene.name(),
            scene.content_hash()
        );
    }
    let config = DpConfig::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.workers)
        .build()?;
    let bar = ProgressBar::new(file.queries.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("trajopt {bar:30} {pos}/{len} {eta}").expect("template"),
    );
    let records = pool.install(|| {
        file.queries
            .par_iter()
            .enumerate()
            .map(|(k, q)| {
                let r = solve_query(
                    scene.checker(),
                    &q.start,
                    &q.goal,
                    &config,
                    a.seed + k as u64,
                );
                bar.inc(1);
                r
            })
            .collect::<Vec<_>>()
    });
    bar.finish_and_clear();
    let results = DpResults {
        // clap admits only "native" today.
        solver: TrajOptSolver::Native,
        scene: SceneRef {
            name: scene.name().into(),
            hash: scene.content_hash().into(),
        },
        seed: a.seed,
        config,
        summary: DpSummary::of(&records),
        queries: records,
    };
    std::fs::create_dir_all(&a.out)?;
    let path = a.out.join("results.json");
    write_json_atomic(&path, &results)?;
    let s = &results.summary;
    println!(
        "{}: {} of {} solved {:?}; median {:.3} CPU-s per optimisation, {:.1} CPU-s in all",
        path.display(),
        s.solved,
        s.queries,
        s.statuses,
        s.median_cpu_s,
        s.total_cpu_s
    );
    Ok(())
}
