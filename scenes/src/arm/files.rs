//! Arm-side files: configuration lists (`ambient collide`), query files (`ambient
//! queries`), MotionBenchMaker scene sets (`ambient scene mbm`), each read with errors
//! that name the file, the entry and the value, and written atomically.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use super::mbm::MbmInstance;
use super::queries::{ArmQuery, ArmQueryConfig};
use super::robot::Robot;
use crate::error::SceneError;

/// Writes `value` as pretty JSON to `path` through a temporary file and a rename, so a
/// reader never sees half a file.
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<(), SceneError> {
    let text = serde_json::to_string_pretty(value).expect("plain data serialises");
    crate::io::write_text_atomic(path, &(text + "\n"))
}

/// Reads a JSON array of configurations (radians) and checks each: the robot's
/// length, finite. Limits are not checked here (`ambient collide` reports them).
///
/// ```
/// use ambient_scenes::arm::{files::parse_configs, Robot};
/// let robot = Robot::panda();
/// let err = parse_configs("[[0, 0, 0]]", "c.json".as_ref(), &robot).unwrap_err();
/// assert!(err.to_string().contains("[0]"));
/// ```
pub fn parse_configs(text: &str, path: &Path, robot: &Robot) -> Result<Vec<Vec<f64>>, SceneError> {
    let configs: Vec<Vec<f64>> = serde_json::from_str(text).map_err(|e| SceneError::Parse {
        path: path.to_path_buf(),
        message: format!(
            "{e} (expected a JSON array of {}-element arrays)",
            robot.dof()
        ),
    })?;
    for (i, q) in configs.iter().enumerate() {
        if q.len() != robot.dof() {
            return Err(SceneError::Invalid {
                path: path.to_path_buf(),
                field: format!("[{i}]"),
                value: format!("{q:?}"),
                reason: format!(
                    "has {} values, the robot has {} joints",
                    q.len(),
                    robot.dof()
                ),
            });
        }
    }
    Ok(configs)
}

/// Reads a configuration list file (see [`parse_configs`]).
pub fn load_configs(path: &Path, robot: &Robot) -> Result<Vec<Vec<f64>>, SceneError> {
    let text = crate::io::read_text(path)?;
    parse_configs(&text, path, robot)
}

/// One entry of `problems.json` written by [`write_mbm_set`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProblemEntry {
    pub scenario: String,
    pub index: usize,
    /// Scene file, relative to the folder holding `problems.json`.
    pub scene: String,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    pub valid: bool,
}

/// `problems.json`: the imported problems in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProblemSet {
    pub problems: Vec<ProblemEntry>,
}

impl ProblemSet {
    /// Reads `problems.json`.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = crate::io::read_text(path)?;
        crate::io::parse_json(&text).map_err(|message| SceneError::Parse {
            path: path.to_path_buf(),
            message,
        })
    }
}

/// Writes `dir/<scenario>/<index>.json` for every instance and `dir/problems.json`
/// (last, so a complete `problems.json` means a complete set).
pub fn write_mbm_set(instances: &[MbmInstance], dir: &Path) -> Result<ProblemSet, SceneError> {
    let mkdir = |p: &Path| {
        std::fs::create_dir_all(p).map_err(|error| SceneError::Write {
            path: p.to_path_buf(),
            error,
        })
    };
    let mut problems = Vec::with_capacity(instances.len());
    for inst in instances {
        let sub = dir.join(&inst.scenario);
        mkdir(&sub)?;
        let rel = PathBuf::from(&inst.scenario).join(format!("{}.json", inst.index));
        inst.scene.save(&dir.join(&rel))?;
        problems.push(ProblemEntry {
            scenario: inst.scenario.clone(),
            index: inst.index,
            scene: rel.to_string_lossy().into_owned(),
            start: inst.start.clone(),
            goal: inst.goal.clone(),
            valid: inst.valid,
        });
    }
    let set = ProblemSet { problems };
    write_json_atomic(&dir.join("problems.json"), &set)?;
    Ok(set)
}

/// The scene a query file was sampled in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneRef {
    pub name: String,
    pub hash: String,
}

/// Counts over a query file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QuerySummary {
    pub requested: usize,
    pub sampled: usize,
    /// Fraction of queries whose straight joint-space segment is already free.
    pub straight_line_free_fraction: f64,
    /// Query ends per class, by class name.
    pub ends_per_class: std::collections::BTreeMap<String, usize>,
}

/// A query file (`ambient queries`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QueryFile {
    pub scene: SceneRef,
    pub seed: u64,
    pub config: ArmQueryConfig,
    pub summary: QuerySummary,
    pub queries: Vec<ArmQuery>,
}

impl QueryFile {
    /// Bundles sampled queries with their provenance and summary.
    pub fn new(
        scene: &super::ArmScene,
        seed: u64,
        config: ArmQueryConfig,
        requested: usize,
        queries: Vec<ArmQuery>,
    ) -> Self {
        let mut ends_per_class = std::collections::BTreeMap::new();
        for q in &queries {
            for end in [&q.start_end, &q.goal_end] {
                *ends_per_class
                    .entry(end.class.name().to_string())
                    .or_insert(0) += 1;
            }
        }
        let free = queries.iter().filter(|q| q.straight_line_free).count();
        QueryFile {
            scene: SceneRef {
                name: scene.name().into(),
                hash: scene.content_hash().into(),
            },
            seed,
            config,
            summary: QuerySummary {
                requested,
                sampled: queries.len(),
                straight_line_free_fraction: if queries.is_empty() {
                    0.0
                } else {
                    free as f64 / queries.len() as f64
                },
                ends_per_class,
            },
            queries,
        }
    }

    /// These queries in their scene as benchmark problems (`ambient bench mbm --scene
    /// --queries`): scenario = the scene's name, index = the query's place in the file,
    /// valid when both ends are collision-free. A procedural scene (`ambient scene shelf
    /// --seed N`) so becomes a scenario that no planner was tuned on.
    ///
    /// ```no_run
    /// use ambient_scenes::arm::files::QueryFile;
    /// use ambient_scenes::arm::ArmScene;
    /// let scene = ArmScene::load("shelf-seed11.json".as_ref())?;
    /// let problems = QueryFile::load("queries.json".as_ref(), &scene)?.problems(&scene);
    /// println!("{} problems in {}", problems.len(), scene.name());
    /// # Ok::<(), ambient_scenes::SceneError>(())
    /// ```
    pub fn problems(&self, scene: &super::ArmScene) -> Vec<MbmInstance> {
        self.queries
            .iter()
            .enumerate()
            .map(|(index, q)| MbmInstance {
                scenario: scene.name().to_string(),
                index,
                valid: scene.checker().is_free(&q.start) && scene.checker().is_free(&q.goal),
                start: q.start.clone(),
                goal: q.goal.clone(),
                scene: scene.clone(),
            })
            .collect()
    }

    /// Reads a query file and checks every start and goal against `scene`: the
    /// robot's length, finite, inside the joint limits, clear by the scene's clearance.
    pub fn load(path: &Path, scene: &super::ArmScene) -> Result<Self, SceneError> {
        let text = crate::io::read_text(path)?;
        let file: QueryFile =
            crate::io::parse_json(&text).map_err(|message| SceneError::Parse {
                path: path.to_path_buf(),
                message,
            })?;
        for (i, q) in file.queries.iter().enumerate() {
            for (name, v) in [("start", &q.start), ("goal", &q.goal)] {
                let what = format!("queries[{i}].{name}");
                scene
                    .check_query_configuration(v, &what)
                    .map_err(|reason| SceneError::Invalid {
                        path: path.to_path_buf(),
                        field: what.clone(),
                        value: format!("{v:?}"),
                        reason,
                    })?;
            }
        }
        Ok(file)
    }
}
