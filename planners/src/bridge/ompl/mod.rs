//! OMPL's RRT and RRTConnect through the embedded interpreter, validity checks calling
//! back into Rust.
//!
//! The settings, results and the maze's checkers here need no Python; the planner
//! itself ([`OmplPlanner`], in `python.rs`) exists with the `python` feature.

use serde::{Deserialize, Serialize};
use std::sync::Arc;

#[cfg(feature = "python")]
mod python;
#[cfg(feature = "python")]
pub use python::OmplPlanner;

/// Which OMPL planner to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OmplPlannerKind {
    Rrt,
    RrtConnect,
}

impl OmplPlannerKind {
    pub fn name(self) -> &'static str {
        match self {
            Self::Rrt => "rrt",
            Self::RrtConnect => "rrt_connect",
        }
    }
}

/// How OMPL checks straight motions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionCheck {
    /// Our exact segment check, called from OMPL's motion validator.
    Exact,
    /// OMPL's `DiscreteMotionValidator` at `resolution`; the maze checker then grows
    /// the padding by `resolution / 2`, which keeps accepted motions collision-free.
    Discrete,
}

/// OMPL planner parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OmplConfig {
    pub planner: OmplPlannerKind,
    /// Longest tree edge (m or rad); 0 keeps OMPL's default.
    pub range: f64,
    /// RRT's goal-sampling probability.
    pub goal_bias: f64,
    /// How motions are checked.
    pub motion_check: MotionCheck,
    /// Spacing of validity checks along a motion (m or rad) for
    /// [`MotionCheck::Discrete`], converted to OMPL's fraction of the space's maximum
    /// extent. Halving it doubles checking time.
    pub resolution: f64,
    /// Wall-clock limit per query (s).
    pub time_limit_s: f64,
}

/// A Rust validity function OMPL can call: `f(state) -> bool`.
pub type ValidityFn = Arc<dyn Fn(&[f64]) -> bool + Send + Sync>;

/// A Rust motion check OMPL can call: `f(from, to) -> bool`.
pub type MotionFn = Arc<dyn Fn(&[f64], &[f64]) -> bool + Send + Sync>;

/// One OMPL solve.
#[derive(Debug, Clone, PartialEq)]
pub struct OmplSolution {
    /// The raw planner path, start first.
    pub path: Vec<Vec<f64>>,
    /// Time inside OMPL's `solve` (s), validity callbacks included.
    pub solve_time_s: f64,
    /// Calls into Rust (state and motion checks) during this solve.
    pub checks: u64,
}

/// The maze's state and motion checks for OMPL under `config.motion_check`: exact
/// segments at the maze's padding, or states with the padding grown by
/// `resolution / 2` for discrete checking (see [`crate::validity::MazeValidity`]).
pub fn maze_checkers(
    maze: &Arc<ambient_scenes::Maze>,
    config: &OmplConfig,
) -> (ValidityFn, Option<MotionFn>) {
    match config.motion_check {
        MotionCheck::Exact => {
            let (m1, m2) = (maze.clone(), maze.clone());
            (
                Arc::new(move |q: &[f64]| m1.is_free([q[0], q[1]])),
                Some(Arc::new(move |a: &[f64], b: &[f64]| {
                    m2.segment_is_free([a[0], a[1]], [b[0], b[1]])
                })),
            )
        }
        MotionCheck::Discrete => {
            let m = maze.clone();
            let margin = 0.5 * config.resolution;
            (
                Arc::new(move |q: &[f64]| m.is_free_with_margin([q[0], q[1]], margin)),
                None,
            )
        }
    }
}
