//! Drake's `GcsTrajectoryOptimization` through the embedded interpreter: smooth,
//! near-time-optimal trajectories through the maze's free-space boxes (the paper's D_p).

//!
//! The settings and results here need no Python; the planner itself ([`GcsPlanner`],
//! in `python.rs`) exists with the `python` feature.

use serde::{Deserialize, Serialize};

use crate::plan::Plan;

#[cfg(feature = "python")]
mod python;
#[cfg(feature = "python")]
pub use python::GcsPlanner;

/// GCS parameters; defaults are the paper's maze appendix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GcsConfig {
    /// Bézier order of each region's trajectory piece.
    pub order: usize,
    /// Path-derivative continuity between pieces (1 = C¹).
    pub continuity: usize,
    /// Per-axis velocity bound (m/s).
    pub v_max: [f64; 2],
    /// Paths tried when rounding the convex relaxation; more is slower and better.
    pub max_rounded_paths: usize,
    /// Weight of the duration cost.
    pub time_cost: f64,
    /// Weight of the path-length cost.
    pub path_length_cost: f64,
    /// Spacing of the dense samples returned for re-checking (m).
    pub dense_spacing: f64,
}

impl Default for GcsConfig {
    fn default() -> Self {
        Self {
            order: 3,
            continuity: 1,
            v_max: [1.0, 1.0],
            max_rounded_paths: 10,
            time_cost: 1.0,
            path_length_cost: 1.0,
            dense_spacing: 0.005,
        }
    }
}

/// One GCS trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct GcsSolution {
    /// `horizon` waypoints equally spaced in real time.
    pub plan: Plan,
    /// The same trajectory sampled at most `dense_spacing` apart.
    pub dense: Vec<[f64; 2]>,
    /// Solver time (s).
    pub solve_time_s: f64,
}
