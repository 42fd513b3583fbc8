//! [`PairConfig`]: what a paired D_p/D_q generation config is, for either environment.
//!
//! The maze's [`MazeDatasetsConfig`](crate::generate::MazeDatasetsConfig) and the arm's
//! [`ArmDatasetsConfig`](crate::arm::ArmDatasetsConfig) differ in their planners and
//! scenes; what a sweep or the Python API sets on them (sizes, seed, horizon, the D_q
//! planner by name) and how a pair is generated is this one trait, so the layers above
//! write it once.

use std::path::Path;

use ambient_planners::arm_plan::ArmPlannerKind;
use ambient_scenes::arm::ArmScene;
use ambient_scenes::Maze;
use serde::Serialize;

use crate::arm::{generate_arm_datasets, ArmDatasetsConfig};
use crate::generate::{
    generate_maze_datasets, DqPlanner, GenerationReport, MazeDatasetsConfig, Runtime,
};
use crate::DatasetError;

/// A paired D_p/D_q generation config of one environment.
///
/// ```
/// use ambient_datasets::generate::MazeDatasetsConfig;
/// use ambient_datasets::pair::PairConfig;
/// let mut cfg = MazeDatasetsConfig::default();
/// cfg.set_size(50, 5000, 3, Some(32));
/// cfg.set_dq_planner("native-rrt-connect").unwrap();
/// assert_eq!((cfg.dp.count, cfg.common.horizon), (50, 32));
/// assert!(cfg.set_dq_planner("prm").unwrap_err().contains("native-rrt"));
/// ```
pub trait PairConfig: Default + Serialize {
    /// Sets the D_p and D_q sample counts, the seed and, when given, the waypoints per
    /// plan (otherwise the environment's default horizon stays).
    fn set_size(&mut self, dp: usize, dq: usize, seed: u64, horizon: Option<usize>);
    /// Sets the D_q planner by its command-line name; the error lists the names there
    /// are (`expected …`).
    fn set_dq_planner(&mut self, name: &str) -> Result<(), String>;
    /// Generates (or resumes) `out/dp` and `out/dq` on the scene file `scene`, or on the
    /// environment's built-in scene (the paper's maze, the default shelf).
    fn generate(
        &self,
        out: &Path,
        scene: Option<&Path>,
        rt: &Runtime,
    ) -> Result<GenerationReport, DatasetError>;
}

impl PairConfig for MazeDatasetsConfig {
    fn set_size(&mut self, dp: usize, dq: usize, seed: u64, horizon: Option<usize>) {
        (self.dp.count, self.dq.count, self.common.seed) = (dp, dq, seed);
        if let Some(h) = horizon {
            self.common.horizon = h;
        }
    }
    fn set_dq_planner(&mut self, name: &str) -> Result<(), String> {
        self.dq.planner = DqPlanner::parse(name)
            .ok_or("expected ompl-rrt, native-rrt, ompl-rrt-connect or native-rrt-connect")?;
        Ok(())
    }
    fn generate(
        &self,
        out: &Path,
        scene: Option<&Path>,
        rt: &Runtime,
    ) -> Result<GenerationReport, DatasetError> {
        let maze = match scene {
            Some(p) => Maze::load(p)?,
            None => Maze::default_maze(),
        };
        generate_maze_datasets(out, &maze, self, rt)
    }
}

impl PairConfig for ArmDatasetsConfig {
    fn set_size(&mut self, dp: usize, dq: usize, seed: u64, horizon: Option<usize>) {
        (self.dp.count, self.dq.count, self.common.seed) = (dp, dq, seed);
        if let Some(h) = horizon {
            self.common.horizon = h;
        }
    }
    fn set_dq_planner(&mut self, name: &str) -> Result<(), String> {
        self.dq.plan.planner =
            ArmPlannerKind::parse(name).ok_or("expected native-rrt-connect or ompl-rrt-connect")?;
        Ok(())
    }
    fn generate(
        &self,
        out: &Path,
        scene: Option<&Path>,
        rt: &Runtime,
    ) -> Result<GenerationReport, DatasetError> {
        let scene = match scene {
            Some(p) => ArmScene::load(p)?,
            None => ArmScene::default_shelf(),
        };
        generate_arm_datasets(out, &scene, self, rt)
    }
}
