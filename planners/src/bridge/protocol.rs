//! The line-delimited JSON protocol between a [`super::pool::WorkerPool`] and its
//! worker processes: one [`WorkerInit`], then [`WorkerRequest`]s answered in order.

use ambient_scenes::arm::ArmSceneSpec;
use ambient_scenes::maze::MazeSpec;
use serde::{Deserialize, Serialize};

use super::drake_arm::{DrakeIkConfig, DrakeKtoConfig};
use super::gcs::GcsConfig;
use super::ompl::OmplConfig;

/// The first line a worker reads: which backend to set up, on which scene.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "backend", rename_all = "snake_case")]
pub enum WorkerInit {
    /// OMPL on the maze, validity checked with the padding grown by
    /// `config.resolution / 2` so that discrete motion checks are exact.
    Ompl {
        scene: Box<MazeSpec>,
        config: OmplConfig,
    },
    /// Drake GCS through the maze's free boxes.
    Gcs {
        scene: Box<MazeSpec>,
        config: GcsConfig,
    },
    /// Drake IK on an arm scene: each request's `goal` is the end-effector target
    /// (m, world frame), `start` is empty, `seed` seeds the random initial guesses; the
    /// answer's `path` is `[q]`, Drake's solution (verify it with our checker), or empty
    /// when Drake found none; `solve_time_s` counts either way.
    DrakeIk {
        scene: Box<ArmSceneSpec>,
        config: DrakeIkConfig,
        /// Clearance (m) of the minimum-distance constraint.
        clearance: f64,
    },
    /// Drake KinematicTrajectoryOptimization on an arm scene: each request's `initial`
    /// holds the initial control points (their count and `trajopt.order` define the
    /// B-spline); the answer's `path` is Drake's final control points, `checks` is 1
    /// when Drake reports success and 0 when not (certify either with our checker),
    /// `solve_time_s` its CPU time.
    DrakeKto {
        scene: Box<ArmSceneSpec>,
        config: DrakeKtoConfig,
        trajopt: Box<crate::trajopt::native::TrajOptConfig>,
    },
}

/// One query.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorkerRequest {
    pub id: u64,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    /// OMPL seed for this query (ignored by GCS, which is deterministic).
    pub seed: u32,
    /// Waypoints GCS samples (ignored by OMPL, which returns its raw path).
    pub horizon: usize,
    /// Drake KTO: the initial control points.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub initial: Vec<Vec<f64>>,
}

impl WorkerRequest {
    /// A Drake IK request ([`WorkerInit::DrakeIk`]): the end-effector `target` (m)
    /// travels in `goal`.
    pub fn ik_target(id: u64, target: [f64; 3], seed: u32) -> Self {
        Self {
            id,
            start: Vec::new(),
            goal: target.to_vec(),
            seed,
            horizon: 0,
            initial: Vec::new(),
        }
    }

    /// A Drake KTO request ([`WorkerInit::DrakeKto`]) from initial control points.
    pub fn kto(id: u64, initial: Vec<Vec<f64>>) -> Self {
        Self {
            id,
            start: Vec::new(),
            goal: Vec::new(),
            seed: 0,
            horizon: 0,
            initial,
        }
    }
}

/// A worker's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum WorkerResponse {
    Ready {
        backend: String,
    },
    Solved {
        id: u64,
        /// OMPL: the raw path. GCS: `horizon` waypoints at `times`.
        path: Vec<Vec<f64>>,
        times: Vec<f64>,
        /// GCS: dense samples for re-checking; empty for OMPL.
        dense: Vec<Vec<f64>>,
        solve_time_s: f64,
        checks: u64,
    },
    Failed {
        id: u64,
        reason: String,
    },
    Fatal {
        reason: String,
    },
}
