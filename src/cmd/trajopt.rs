//! `ambient trajopt`: the paper's arm D_p pipeline (RRTConnect, shortcutting, trajectory
//! optimisation, dense certification) on every query of a query file.

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::path::PathBuf;

use ambient_planners::bridge::drake_arm::{DrakeKtoConfig, IkSolver};
use ambient_planners::bridge::pool::WorkerCommand;
use ambient_planners::trajopt::pipeline::{
    solve_queries_drake, solve_query, DpConfig, DpRecord, DpResults, DpSummary, DrakeWorkers,
    TrajOptSolver,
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
    /// Optimiser: native (SCP on clarabel) or drake (KinematicTrajectoryOptimization in
    /// worker processes, on the same problem and initial curve).
    #[arg(long, default_value = "native", value_parser = ["native", "drake"])]
    solver: String,
    /// Drake's solver (with --solver drake).
    #[arg(long, default_value = "ipopt", value_parser = ["ipopt", "snopt"])]
    drake_solver: String,
    /// Drake's time limit per query (s).
    #[arg(long, default_value_t = 30.0)]
    time_limit: f64,
    /// Seed of the initial plans: query k plans with seed + k.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads, and Drake worker processes (0: all cores). The results do not depend
    /// on it.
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
    if !(a.time_limit.is_finite() && a.time_limit > 0.0) {
        anyhow::bail!("--time-limit {}: must be > 0 (s)", a.time_limit);
    }
    let config = DpConfig::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.workers)
        .build()?;
    let bar = ProgressBar::new(file.queries.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("trajopt {bar:30} {pos}/{len} {eta}").expect("template"),
    );
    let (solver, drake) = match a.solver.as_str() {
        "drake" => (
            TrajOptSolver::Drake,
            Some(DrakeKtoConfig {
                solver: IkSolver::parse(&a.drake_solver).expect("clap checks the value"),
                time_limit_s: a.time_limit,
                ..DrakeKtoConfig::default()
            }),
        ),
        _ => (TrajOptSolver::Native, None),
    };
    let records = pool.install(|| -> Result<Vec<DpRecord>> {
        if let Some(drake) = &drake {
            let pairs: Vec<(Vec<f64>, Vec<f64>)> = file
                .queries
                .iter()
                .map(|q| (q.start.clone(), q.goal.clone()))
                .collect();
            return Ok(solve_queries_drake(
                &scene,
                &pairs,
                &config,
                drake,
                a.seed,
                &DrakeWorkers {
                    command: WorkerCommand::current_exe(&["bridge-worker"])?,
                    count: rayon::current_num_threads(),
                },
                &|| bar.inc(1),
            )?);
        }
        Ok(file
            .queries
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
            .collect())
    })?;
    bar.finish_and_clear();
    let results = DpResults {
        solver,
        drake,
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
        "{}: {} ({}) {} of {} solved {:?}; median {:.3} CPU-s per optimisation, {:.1} CPU-s in all",
        path.display(),
        a.solver,
        if a.solver == "drake" {
            a.drake_solver.as_str()
        } else {
            "scp"
        },
        s.solved,
        s.queries,
        s.statuses,
        s.median_cpu_s,
        s.total_cpu_s
    );
    Ok(())
}
