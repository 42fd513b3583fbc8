//! `ambient generate maze|shelf`: the paired D_p / D_q datasets of the maze (GCS / RRT)
//! and the arm (trajectory optimisation / raw RRTConnect).

use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;

use ambient_datasets::arm::{generate_arm_datasets, ArmDatasetsConfig, ArmDpSolver};
use ambient_datasets::generate::{
    generate_maze_datasets, DqPlanner, GenerationReport, MazeDatasetsConfig,
};
use ambient_planners::arm_plan::ArmPlannerKind;

#[derive(Subcommand)]
pub enum GenerateCommand {
    /// D_p = GCS trajectories (Drake), D_q = raw RRT paths, into OUT/dp and OUT/dq.
    Maze(MazeGenArgs),
    /// D_p = shortcut RRTConnect + trajectory optimisation, D_q = raw RRTConnect, on an
    /// arm scene, into OUT/dp and OUT/dq.
    Shelf(ShelfGenArgs),
}

#[derive(Args, Clone)]
pub struct ShelfGenArgs {
    /// Output folder; OUT/dp and OUT/dq are created (or resumed).
    #[arg(long)]
    pub out: PathBuf,
    /// Arm scene file (default: the built-in shelf scene).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// TOML file with a full `ArmDatasetsConfig`; flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// D_p samples (trajectory optimisation).
    #[arg(long)]
    pub dp: Option<usize>,
    /// D_q samples (raw RRTConnect).
    #[arg(long)]
    pub dq: Option<usize>,
    /// D_p optimiser: native or drake.
    #[arg(long)]
    pub dp_solver: Option<String>,
    /// D_q planner: native-rrt-connect or ompl-rrt-connect.
    #[arg(long)]
    pub dq_planner: Option<String>,
    /// Waypoints per plan.
    #[arg(long)]
    pub horizon: Option<usize>,
    /// Seed of queries and planners.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Query slots per shard.
    #[arg(long)]
    pub shard_size: Option<usize>,
    /// Threads, and worker processes for Drake (default: all cores).
    #[arg(long)]
    pub workers: Option<usize>,
}

/// The arm config from `--config` (or defaults) with flags applied.
pub fn resolve_shelf_config(a: &ShelfGenArgs) -> Result<ArmDatasetsConfig> {
    let mut cfg = match &a.config {
        Some(p) => super::read_config(p)?,
        None => ArmDatasetsConfig::default(),
    };
    if let Some(v) = a.dp {
        cfg.dp.count = v;
    }
    if let Some(v) = a.dq {
        cfg.dq.count = v;
    }
    if let Some(s) = &a.dp_solver {
        cfg.dp.solver = match ArmDpSolver::parse(s) {
            Some(v) => v,
            None => bail!("--dp-solver {s:?}: expected native or drake"),
        };
    }
    if let Some(p) = &a.dq_planner {
        cfg.dq.plan.planner = match ArmPlannerKind::parse(p) {
            Some(v) => v,
            None => bail!("--dq-planner {p:?}: expected native-rrt-connect or ompl-rrt-connect"),
        };
    }
    if let Some(v) = a.horizon {
        cfg.common.horizon = v;
    }
    if let Some(v) = a.seed {
        cfg.common.seed = v;
    }
    if let Some(v) = a.shard_size {
        cfg.common.shard_size = v;
    }
    Ok(cfg)
}

fn print_report(report: &GenerationReport, out: &std::path::Path) {
    for (m, secs, dir) in [
        (&report.dp, report.dp_seconds, out.join("dp")),
        (&report.dq, report.dq_seconds, out.join("dq")),
    ] {
        println!(
            "{}: {} {} ({}) samples {}/{} ({} failed attempts) in {:.1} s",
            dir.display(),
            m.name,
            m.generator.name,
            m.generator.backend,
            m.counts.succeeded,
            m.counts.requested,
            m.counts.failed_attempts,
            secs
        );
    }
}

pub fn generate_shelf(a: &ShelfGenArgs) -> Result<()> {
    let cfg = resolve_shelf_config(a)?;
    let scene = super::load_arm_scene(a.scene.as_deref())?;
    let rt = super::runtime(a.workers)?;
    let t0 = std::time::Instant::now();
    let report = generate_arm_datasets(&a.out, &scene, &cfg, &rt)?;
    print_report(&report, &a.out);
    println!("total {:.1} s", t0.elapsed().as_secs_f64());
    Ok(())
}

#[derive(Args, Clone)]
pub struct MazeGenArgs {
    /// Output folder; OUT/dp and OUT/dq are created (or resumed).
    #[arg(long)]
    pub out: PathBuf,
    /// Scene file (default: the built-in maze, generator seed 0).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// TOML file with a full `MazeDatasetsConfig`; flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// D_p samples (GCS).
    #[arg(long)]
    pub dp: Option<usize>,
    /// D_q samples (RRT).
    #[arg(long)]
    pub dq: Option<usize>,
    /// D_q planner: ompl-rrt, native-rrt, ompl-rrt-connect, native-rrt-connect.
    #[arg(long)]
    pub dq_planner: Option<String>,
    /// Seed of queries and planners.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Waypoints per plan.
    #[arg(long)]
    pub horizon: Option<usize>,
    /// RRT range (m).
    #[arg(long)]
    pub rrt_range: Option<f64>,
    /// Query slots per shard.
    #[arg(long)]
    pub shard_size: Option<usize>,
    /// Worker processes / threads (default: all cores).
    #[arg(long)]
    pub workers: Option<usize>,
}

/// The config from `--config` (or defaults) with flags applied.
pub fn resolve_config(a: &MazeGenArgs) -> Result<MazeDatasetsConfig> {
    let mut cfg = match &a.config {
        Some(p) => super::read_config(p)?,
        None => MazeDatasetsConfig::default(),
    };
    if let Some(v) = a.dp {
        cfg.dp.count = v;
    }
    if let Some(v) = a.dq {
        cfg.dq.count = v;
    }
    if let Some(p) = &a.dq_planner {
        cfg.dq.planner = match DqPlanner::parse(p) {
            Some(p) => p,
            None => bail!(
                "--dq-planner {p:?}: expected ompl-rrt, native-rrt, ompl-rrt-connect or native-rrt-connect"
            ),
        };
    }
    if let Some(v) = a.seed {
        cfg.common.seed = v;
    }
    if let Some(v) = a.horizon {
        cfg.common.horizon = v;
    }
    if let Some(v) = a.rrt_range {
        cfg.dq.range = v;
    }
    if let Some(v) = a.shard_size {
        cfg.common.shard_size = v;
    }
    Ok(cfg)
}

pub fn generate(a: &MazeGenArgs) -> Result<()> {
    let cfg = resolve_config(a)?;
    let maze = super::load_scene(a.scene.as_deref())?;
    let rt = super::runtime(a.workers)?;
    let t0 = std::time::Instant::now();
    let report = generate_maze_datasets(&a.out, &maze, &cfg, &rt)?;
    print_report(&report, &a.out);
    println!("total {:.1} s", t0.elapsed().as_secs_f64());
    Ok(())
}

pub fn run(c: GenerateCommand) -> Result<()> {
    match c {
        GenerateCommand::Maze(a) => generate(&a),
        GenerateCommand::Shelf(a) => generate_shelf(&a),
    }
}
