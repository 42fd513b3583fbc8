//! A sweep's datasets: the maze and arm generation configs its `[data]` asks for, and
//! generating (or resuming) them.

use std::path::Path;

use ambient_datasets::arm::ArmDatasetsConfig;
use ambient_datasets::generate::{GenerationReport, MazeDatasetsConfig, Runtime};
use ambient_datasets::pair::PairConfig;

use super::error::{HarnessError, Result};
use super::sweep_config::SweepData;
use ambient_datasets::BuiltInScene;

/// The generation config of environment `C` that a sweep's `[data]` asks for.
pub fn data_config<C: PairConfig>(data: &SweepData) -> Result<C> {
    let mut cfg = C::default();
    cfg.set_size(data.dp, data.dq, data.seed, data.horizon);
    if let Some(p) = &data.dq_planner {
        cfg.set_dq_planner(p)
            .map_err(|e| HarnessError::Invalid(format!("data.dq_planner = {p:?}: {e}")))?;
    }
    Ok(cfg)
}

/// The maze generation config a sweep's `[data]` asks for.
pub fn maze_data_config(data: &SweepData) -> Result<MazeDatasetsConfig> {
    data_config(data)
}

/// The arm generation config a sweep's `[data]` asks for.
pub fn arm_data_config(data: &SweepData) -> Result<ArmDatasetsConfig> {
    data_config(data)
}

/// Generates (or resumes) the sweep's D_p and D_q into `out/dp` and `out/dq`.
pub fn generate_data(data: &SweepData, out: &Path, rt: &Runtime) -> Result<()> {
    fn generate<C: PairConfig>(
        data: &SweepData,
        out: &Path,
        rt: &Runtime,
    ) -> Result<GenerationReport> {
        Ok(data_config::<C>(data)?.generate(out, data.scene.as_deref(), rt)?)
    }
    // The one place a sweep's environment picks its generation config.
    let report = match data.environment {
        BuiltInScene::Maze => generate::<MazeDatasetsConfig>(data, out, rt)?,
        BuiltInScene::Shelf => generate::<ArmDatasetsConfig>(data, out, rt)?,
    };
    tracing::info!(
        "datasets in {}: D_p in {:.0} s, D_q in {:.0} s",
        out.display(),
        report.dp_seconds,
        report.dq_seconds
    );
    Ok(())
}
