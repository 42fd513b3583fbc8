//! The dataset manifest (`manifest.json`): what was generated, how, and where it is.

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::atomic::write_atomic;
use crate::error::DatasetError;

/// Identifies dataset manifests.
pub const DATASET_FORMAT: &str = "ambient-dataset";
/// Version of the dataset format described in `docs/FORMATS.md`.
pub const DATASET_FORMAT_VERSION: u32 = 1;
/// File name of the manifest inside a dataset folder.
pub const MANIFEST_FILE: &str = "manifest.json";
/// File name of the scene copy inside a dataset folder.
pub const SCENE_FILE: &str = "scene.json";

/// What kind of scene file a dataset's `scene.json` is.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneKind {
    /// A maze (`ambient_scenes::Maze`); manifests without a `kind` are mazes.
    #[default]
    Maze,
    /// An arm scene (`ambient_scenes::arm::ArmScene`).
    Arm,
}

impl SceneKind {
    fn is_maze(&self) -> bool {
        *self == SceneKind::Maze
    }
}

/// The scene a dataset was generated on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneRef {
    /// Path of the scene copy, relative to the dataset folder.
    pub file: String,
    /// Omitted for mazes, so maze manifests read and write as before.
    #[serde(default, skip_serializing_if = "SceneKind::is_maze")]
    pub kind: SceneKind,
    pub name: String,
    /// `sha256:<hex>` content hash of the scene.
    pub hash: String,
}

/// The planner or optimiser that produced the plans, with every parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeneratorInfo {
    /// `rrt`, `rrt_connect` or `gcs`.
    pub name: String,
    /// `ompl`, `native` or `drake`.
    pub backend: String,
    /// Every parameter of the generator, sampler and time parameterisation.
    pub params: serde_json::Value,
}

/// One attempt that produced no sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Failure {
    /// Sample slot (query index) the attempt was for.
    pub slot: u64,
    /// Attempt number; attempt `a + 1` draws a fresh query for the slot.
    pub attempt: u64,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    pub reason: String,
}

/// One finished shard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardEntry {
    pub file: String,
    /// Samples in the shard.
    pub count: usize,
    /// `sha256:<hex>` of the shard file.
    pub sha256: String,
    /// Attempts for this shard's slots that failed.
    pub failures: Vec<Failure>,
}

/// Requested, produced and failed counts.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Counts {
    /// Samples asked for.
    pub requested: usize,
    /// Samples produced.
    pub succeeded: usize,
    /// Attempts that failed (a slot may fail and then succeed on a fresh query).
    pub failed_attempts: usize,
    /// Slots left empty after every attempt failed.
    pub failed_slots: usize,
}

/// `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub format: String,
    pub format_version: u32,
    /// Dataset name, e.g. `dp` or `dq`.
    pub name: String,
    pub scene: SceneRef,
    pub generator: GeneratorInfo,
    /// The user seed every query and planner seed is derived from.
    pub seed: u64,
    /// Waypoints per plan.
    pub horizon: usize,
    /// Coordinates per waypoint.
    pub dof: usize,
    /// Slots per shard.
    pub shard_size: usize,
    /// Attempts per slot before it is left empty.
    pub max_attempts: usize,
    /// Names of the start/goal target classes, indexed by the shards' `start_class`
    /// and `goal_class`; empty (and omitted) when the samples carry none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub target_classes: Vec<String>,
    pub counts: Counts,
    /// Shards written so far, in order.
    pub shards: Vec<ShardEntry>,
    /// Number of shards when complete.
    pub total_shards: usize,
    pub complete: bool,
    /// When generation started (RFC 3339, UTC).
    pub created: String,
    /// `ambient <version>` that wrote the dataset.
    pub tool_version: String,
}

impl Manifest {
    /// Reads and checks the manifest at `path`.
    pub fn load(path: &Path) -> Result<Self, DatasetError> {
        let text = std::fs::read_to_string(path).map_err(DatasetError::io(path))?;
        let m: Manifest =
            ambient_scenes::io::parse_json(&text).map_err(|message| DatasetError::Manifest {
                path: path.to_path_buf(),
                message,
            })?;
        let bad = |message: String| DatasetError::Manifest {
            path: path.to_path_buf(),
            message,
        };
        if m.format != DATASET_FORMAT {
            return Err(bad(format!(
                "field `format` = {:?}, expected {DATASET_FORMAT:?}",
                m.format
            )));
        }
        if m.format_version != DATASET_FORMAT_VERSION {
            return Err(bad(format!(
                "field `format_version` = {}, this build reads {DATASET_FORMAT_VERSION}",
                m.format_version
            )));
        }
        if m.horizon < 2 || m.dof == 0 {
            return Err(bad(format!(
                "fields `horizon` = {}, `dof` = {}: need horizon >= 2 and dof >= 1",
                m.horizon, m.dof
            )));
        }
        Ok(m)
    }

    /// Writes the manifest atomically.
    pub fn save(&self, path: &Path) -> Result<(), DatasetError> {
        let text = serde_json::to_string_pretty(self).expect("manifest serialises") + "\n";
        write_atomic(path, text.as_bytes()).map_err(DatasetError::io(path))
    }

    /// Total samples in the listed shards.
    pub fn sample_count(&self) -> usize {
        self.shards.iter().map(|s| s.count).sum()
    }
}
