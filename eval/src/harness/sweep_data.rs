//! A sweep's datasets: the maze and arm generation configs its `[data]` asks for, and
//! generating (or resuming) them.

use std::path::Path;

use ambient_datasets::arm::{generate_arm_datasets, ArmDatasetsConfig};
use ambient_datasets::generate::{generate_maze_datasets, DqPlanner, MazeDatasetsConfig, Runtime};
use ambient_planners::arm_plan::ArmPlannerKind;
use ambient_scenes::arm::ArmScene;
use ambient_scenes::Maze;

use super::error::{HarnessError, Result};
use super::sweep_config::{SweepData, SweepEnvironment};

/// The maze generation config a sweep's `[data]` asks for.
pub fn maze_data_config(data: &SweepData) -> Result<MazeDatasetsConfig> {
    let mut cfg = MazeDatasetsConfig::default();
    cfg.dp.count = data.dp;
    cfg.dq.count = data.dq;
    cfg.common.seed = data.seed;
    if let Some(h) = data.horizon {
        cfg.common.horizon = h;
    }
    if let Some(p) = &data.dq_planner {
        cfg.dq.planner = DqPlanner::parse(p).ok_or_else(|| {
            HarnessError::Invalid(format!(
                "data.dq_planner = {p:?}: expected ompl-rrt, native-rrt, ompl-rrt-connect or native-rrt-connect"
            ))
        })?;
    }
    Ok(cfg)
}

/// The arm generation config a sweep's `[data]` asks for.
pub fn arm_data_config(data: &SweepData) -> Result<ArmDatasetsConfig> {
    let mut cfg = ArmDatasetsConfig::default();
    cfg.dp.count = data.dp;
    cfg.dq.count = data.dq;
    cfg.common.seed = data.seed;
    if let Some(h) = data.horizon {
        cfg.common.horizon = h;
    }
    if let Some(p) = &data.dq_planner {
        cfg.dq.plan.planner = ArmPlannerKind::parse(p).ok_or_else(|| {
            HarnessError::Invalid(format!(
                "data.dq_planner = {p:?}: expected native-rrt-connect or ompl-rrt-connect"
            ))
        })?;
    }
    Ok(cfg)
}

/// Generates (or resumes) the sweep's D_p and D_q into `out/dp` and `out/dq`.
pub fn generate_data(data: &SweepData, out: &Path, rt: &Runtime) -> Result<()> {
    let report = match data.environment {
        SweepEnvironment::Maze => {
            let cfg = maze_data_config(data)?;
            let maze = match &data.scene {
                Some(p) => Maze::load(p).map_err(ambient_datasets::DatasetError::from)?,
                None => Maze::default_maze(),
            };
            generate_maze_datasets(out, &maze, &cfg, rt)?
        }
        SweepEnvironment::Shelf => {
            let cfg = arm_data_config(data)?;
            let scene = match &data.scene {
                Some(p) => ArmScene::load(p).map_err(ambient_datasets::DatasetError::from)?,
                None => ArmScene::default_shelf(),
            };
            generate_arm_datasets(out, &scene, &cfg, rt)?
        }
    };
    tracing::info!(
        "datasets in {}: D_p in {:.0} s, D_q in {:.0} s",
        out.display(),
        report.dp_seconds,
        report.dq_seconds
    );
    Ok(())
}
