//! `ambient bench trajopt`: the native trajectory optimiser against Drake's
//! KinematicTrajectoryOptimization on the same shelf queries and initial curves.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use ambient_planners::bridge::drake_arm::{DrakeKtoConfig, IkSolver};
use ambient_planners::bridge::pool::WorkerCommand;
use ambient_planners::trajopt::compare::compare_on_queries;
use ambient_planners::trajopt::pipeline::{DpConfig, DrakeWorkers};
use ambient_scenes::arm::queries::{sample_queries, ArmQueryConfig};
use ambient_scenes::arm::ArmScene;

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

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

pub fn run(a: TrajOptBenchArgs) -> Result<()> {
    let scene = match &a.scene {
        Some(p) => ArmScene::load(p)?,
        None => ArmScene::default_shelf(),
    };
    let queries: Vec<(Vec<f64>, Vec<f64>)> =
        sample_queries(&scene, a.n, a.seed, &ArmQueryConfig::default())
            .into_iter()
            .map(|q| (q.start, q.goal))
            .collect();
    let drake = DrakeKtoConfig {
        solver: IkSolver::parse(&a.drake_solver).expect("clap checks the value"),
        time_limit_s: a.time_limit,
        ..DrakeKtoConfig::default()
    };
    let rows = compare_on_queries(
        &scene,
        &queries,
        &DpConfig::default(),
        &drake,
        a.seed,
        &DrakeWorkers {
            command: WorkerCommand::current_exe(&["bridge-worker"])?,
            count: a.drake_workers,
        },
        |_| {},
    )?;
    let solved = |s: &str| s == "solved";
    let native_ok = rows.iter().filter(|r| solved(&r.native_status)).count();
    let drake_ok = rows.iter().filter(|r| solved(&r.drake_status)).count();
    let both: Vec<_> = rows
        .iter()
        .filter(|r| solved(&r.native_status) && solved(&r.drake_status))
        .collect();
    let ratio = median(
        both.iter()
            .filter_map(|r| Some(r.native_objective? / r.drake_objective?))
            .collect(),
    );
    let native_cpu = median(
        rows.iter()
            .filter(|r| r.native_objective.is_some())
            .map(|r| r.native_cpu_s)
            .collect(),
    );
    let drake_cpu = median(
        rows.iter()
            .filter(|r| r.drake_objective.is_some())
            .map(|r| r.drake_cpu_s)
            .collect(),
    );
    println!(
        "{} queries: native solved {native_ok}, Drake ({}) solved {drake_ok}, both {}; \
         median objective native / Drake on co-solved {ratio:.3}; \
         median CPU-s native {native_cpu:.3}, Drake {drake_cpu:.3} ({:.1}x)",
        rows.len(),
        a.drake_solver,
        both.len(),
        drake_cpu / native_cpu
    );
    if let Some(out) = &a.out {
        super::ensure_parent(out)?;
        ambient_scenes::arm::files::write_json_atomic(out, &rows)?;
    }
    Ok(())
}
