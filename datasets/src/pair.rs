//! [`PairConfig`]: what a paired D_p/D_q generation config is, for either environment.
//!
//! The maze's [`MazeDatasetsConfig`](crate::generate::MazeDatasetsConfig) and the arm's
//! [`ArmDatasetsConfig`](crate::arm::ArmDatasetsConfig) differ in their planners and
//! scenes; what a sweep or the Python API sets on them (sizes, seed, horizon, the D_q
//! planner by name) and how a pair is generated is this one trait, so the layers above
//! write it once.

use std::path::Path;

use serde::Serialize;

use crate::generate::{GenerationReport, Runtime};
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
