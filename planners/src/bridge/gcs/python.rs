//! [`GcsPlanner`]: a `GcsTrajectoryOptimization` in this process's embedded interpreter.

use ambient_scenes::Aabb;
use pyo3::prelude::*;

use super::{GcsConfig, GcsSolution};
use crate::bridge::interpreter::{ensure_initialized, load_module};
use crate::bridge::BridgeError;
use crate::plan::Plan;
use crate::problem::PlanError;

const SOURCE: &str = include_str!("../../../../python/ambient_bridge/gcs_bridge.py");

/// A GCS problem over fixed free-space regions, reused across queries.
pub struct GcsPlanner {
    planner: Py<PyAny>,
    config: GcsConfig,
}

impl GcsPlanner {
    /// Adds `regions` (e.g. [`ambient_scenes::Maze::free_boxes`]) once.
    pub fn new(regions: &[Aabb], config: &GcsConfig) -> Result<Self, BridgeError> {
        ensure_initialized()?;
        let lows: Vec<[f64; 2]> = regions.iter().map(|b| b.min()).collect();
        let highs: Vec<[f64; 2]> = regions.iter().map(|b| b.max()).collect();
        let planner = Python::with_gil(|py| -> Result<Py<PyAny>, BridgeError> {
            let module = load_module(py, SOURCE, "ambient_gcs_bridge")?;
            let obj = module.getattr("GcsPlanner")?.call1((
                lows,
                highs,
                config.order,
                config.continuity,
                config.v_max.to_vec(),
                config.max_rounded_paths,
                config.time_cost,
                config.path_length_cost,
            ))?;
            Ok(obj.unbind())
        })?;
        Ok(Self {
            planner,
            config: config.clone(),
        })
    }

    /// Solves one query and samples `horizon` waypoints equally spaced in time.
    pub fn solve(
        &self,
        start: [f64; 2],
        goal: [f64; 2],
        horizon: usize,
    ) -> Result<GcsSolution, PlanError> {
        type Out = (bool, String, Vec<Vec<f64>>, f64, Vec<Vec<f64>>, f64);
        let (ok, message, waypoints, duration, dense, solve_time_s): Out = Python::with_gil(|py| {
            self.planner
                .call_method1(
                    py,
                    "solve",
                    (
                        start.to_vec(),
                        goal.to_vec(),
                        horizon,
                        self.config.dense_spacing,
                    ),
                )
                .and_then(|r| r.extract(py))
        })
        .map_err(|e| PlanError::Backend(BridgeError::from(e).to_string()))?;
        if !ok {
            return Err(PlanError::Backend(message));
        }
        let times = (0..horizon)
            .map(|k| duration * k as f64 / (horizon - 1) as f64)
            .collect();
        let flat = waypoints.iter().flatten().copied().collect();
        let dense = dense.iter().map(|p| [p[0], p[1]]).collect();
        Ok(GcsSolution {
            plan: Plan::new(2, times, flat),
            dense,
            solve_time_s,
        })
    }
}
