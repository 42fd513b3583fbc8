//! Loading a dataset folder for training and analysis.

use std::path::{Path, PathBuf};

use ambient_scenes::arm::ArmScene;
use ambient_scenes::Maze;

use crate::error::DatasetError;
use crate::manifest::{Manifest, SceneKind, MANIFEST_FILE};
use crate::shard::ShardData;

/// One sample, borrowed from its dataset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<'a> {
    /// Position in the dataset.
    pub index: usize,
    /// Query slot it answers (shared between paired D_p and D_q).
    pub query_index: i64,
    /// `[dof]`
    pub start: &'a [f32],
    /// `[dof]`
    pub goal: &'a [f32],
    /// `[H, dof]` row-major, equally spaced in time.
    pub plan: &'a [f32],
    /// Plan duration (s).
    pub duration: f32,
    /// Target class indices (into the manifest's `target_classes`) of the start and
    /// goal, for datasets that record them (the arm's).
    pub classes: Option<[i64; 2]>,
}

/// The scene of a dataset: a maze or an arm scene.
#[derive(Debug, Clone)]
pub enum DatasetScene {
    Maze(Box<Maze>),
    Arm(Box<ArmScene>),
}

impl DatasetScene {
    /// Reads the scene file at `path` as `kind`.
    pub fn load(kind: SceneKind, path: &Path) -> Result<Self, DatasetError> {
        Ok(match kind {
            SceneKind::Maze => DatasetScene::Maze(Box::new(Maze::load(path)?)),
            SceneKind::Arm => DatasetScene::Arm(Box::new(ArmScene::load(path)?)),
        })
    }

    /// Reads the scene file at `path`, of either kind: an arm scene when its `format` is
    /// `ambient-scene/arm`, else a maze (whose reader names any problem).
    pub fn load_file(path: &Path) -> Result<Self, ambient_scenes::SceneError> {
        let text = ambient_scenes::io::read_text(path)?;
        let arm = serde_json::from_str::<serde_json::Value>(&text)
            .is_ok_and(|v| v["format"] == ambient_scenes::arm::scene::ARM_SCENE_FORMAT);
        Ok(if arm {
            DatasetScene::Arm(Box::new(ArmScene::from_json(&text, path)?))
        } else {
            DatasetScene::Maze(Box::new(Maze::from_json(&text, path)?))
        })
    }

    /// Coordinates per waypoint: 2 for the maze, the robot's dof for the arm.
    pub fn dof(&self) -> usize {
        match self {
            DatasetScene::Maze(_) => 2,
            DatasetScene::Arm(a) => a.robot().dof(),
        }
    }

    /// `sha256:<hex>` content hash.
    pub fn content_hash(&self) -> &str {
        match self {
            DatasetScene::Maze(m) => m.content_hash(),
            DatasetScene::Arm(a) => a.content_hash(),
        }
    }

    /// The scene's name, as its file records it.
    pub fn name(&self) -> &str {
        match self {
            DatasetScene::Maze(m) => m.name(),
            DatasetScene::Arm(a) => a.name(),
        }
    }
}

/// Per-coordinate bounds (for min–max normalisation).
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    pub lower: Vec<f32>,
    pub upper: Vec<f32>,
}

impl Bounds {
    /// The smallest bounds containing both.
    pub fn union(&self, other: &Bounds) -> Bounds {
        Bounds {
            lower: self
                .lower
                .iter()
                .zip(&other.lower)
                .map(|(a, b)| a.min(*b))
                .collect(),
            upper: self
                .upper
                .iter()
                .zip(&other.upper)
                .map(|(a, b)| a.max(*b))
                .collect(),
        }
    }
}

/// A complete dataset, every shard checked and held in memory.
#[derive(Debug, Clone)]
pub struct Dataset {
    dir: PathBuf,
    manifest: Manifest,
    scene: DatasetScene,
    data: ShardData,
}

impl Dataset {
    /// Opens `dir`: reads the manifest, checks the scene copy against the manifest's
    /// hash and every shard against its checksum, dtype and shape.
    pub fn open(dir: &Path) -> Result<Self, DatasetError> {
        let manifest = Manifest::load(&dir.join(MANIFEST_FILE))?;
        if !manifest.complete {
            return Err(DatasetError::Incomplete {
                path: dir.to_path_buf(),
                done: manifest.shards.len(),
                total: manifest.total_shards,
            });
        }
        let scene_path = dir.join(&manifest.scene.file);
        let scene = DatasetScene::load(manifest.scene.kind, &scene_path)?;
        if scene.content_hash() != manifest.scene.hash {
            return Err(DatasetError::SceneMismatch {
                path: dir.join(MANIFEST_FILE),
                expected: manifest.scene.hash.clone(),
                found_file: scene_path.display().to_string(),
                found: scene.content_hash().to_string(),
            });
        }
        let (h, dof) = (manifest.horizon, manifest.dof);
        let mut data = ShardData::new(h, dof);
        for entry in &manifest.shards {
            let path = dir.join(&entry.file);
            let (shard, hash) = ShardData::read(&path, h, dof)?;
            if hash != entry.sha256 {
                return Err(DatasetError::Shard {
                    path,
                    message: format!(
                        "checksum {hash} differs from the manifest's {}",
                        entry.sha256
                    ),
                });
            }
            if shard.len() != entry.count {
                return Err(DatasetError::Shard {
                    path,
                    message: format!(
                        "holds {} samples, the manifest says {}",
                        shard.len(),
                        entry.count
                    ),
                });
            }
            let classes_expected = !manifest.target_classes.is_empty() && entry.count > 0;
            if shard.has_classes() != classes_expected {
                return Err(DatasetError::Shard {
                    path,
                    message: format!(
                        "{} target-class tensors, but the manifest lists {} target classes",
                        if shard.has_classes() { "has" } else { "lacks" },
                        manifest.target_classes.len()
                    ),
                });
            }
            let n_classes = manifest.target_classes.len() as i64;
            if let Some(c) = shard
                .start_class
                .iter()
                .chain(&shard.goal_class)
                .find(|c| !(0..n_classes).contains(*c))
            {
                return Err(DatasetError::Shard {
                    path,
                    message: format!(
                        "target class index {c} is outside the manifest's {n_classes} classes"
                    ),
                });
            }
            data.start.extend(shard.start);
            data.goal.extend(shard.goal);
            data.plan.extend(shard.plan);
            data.duration.extend(shard.duration);
            data.query_index.extend(shard.query_index);
            data.start_class.extend(shard.start_class);
            data.goal_class.extend(shard.goal_class);
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            manifest,
            scene,
            data,
        })
    }

    /// The folder it was read from.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The scene the plans were generated on.
    pub fn scene(&self) -> &DatasetScene {
        &self.scene
    }

    /// The maze the plans were generated on, or an error naming the dataset when it is
    /// not a maze dataset.
    pub fn maze(&self) -> Result<&Maze, DatasetError> {
        match &self.scene {
            DatasetScene::Maze(m) => Ok(m),
            DatasetScene::Arm(_) => Err(self.wrong_kind("a maze")),
        }
    }

    /// The arm scene the plans were generated on, or an error naming the dataset when
    /// it is not an arm dataset.
    pub fn arm_scene(&self) -> Result<&ArmScene, DatasetError> {
        match &self.scene {
            DatasetScene::Arm(a) => Ok(a),
            DatasetScene::Maze(_) => Err(self.wrong_kind("an arm scene")),
        }
    }

    fn wrong_kind(&self, wanted: &str) -> DatasetError {
        DatasetError::Invalid {
            context: self.dir.join(MANIFEST_FILE).display().to_string(),
            message: format!(
                "field `scene.kind` = {:?}: this command needs {wanted} dataset",
                self.manifest.scene.kind
            ),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Waypoints per plan.
    pub fn horizon(&self) -> usize {
        self.manifest.horizon
    }

    /// Coordinates per waypoint.
    pub fn dof(&self) -> usize {
        self.manifest.dof
    }

    /// Sample `i`, or `None` past the end.
    pub fn get(&self, i: usize) -> Option<Sample<'_>> {
        if i >= self.len() {
            return None;
        }
        let (h, d) = (self.horizon(), self.dof());
        Some(Sample {
            index: i,
            query_index: self.data.query_index[i],
            start: &self.data.start[i * d..(i + 1) * d],
            goal: &self.data.goal[i * d..(i + 1) * d],
            plan: &self.data.plan[i * h * d..(i + 1) * h * d],
            duration: self.data.duration[i],
            classes: self
                .data
                .has_classes()
                .then(|| [self.data.start_class[i], self.data.goal_class[i]]),
        })
    }

    /// All samples in order.
    pub fn iter(&self) -> impl Iterator<Item = Sample<'_>> + '_ {
        (0..self.len()).map(|i| self.get(i).expect("in range"))
    }

    /// All plans as one `[N, H, dof]` row-major slice.
    pub fn plans(&self) -> &[f32] {
        &self.data.plan
    }

    /// All plan durations (s) as one `[N]` slice.
    pub fn durations(&self) -> &[f32] {
        &self.data.duration
    }

    /// Per-coordinate min and max over every waypoint of every plan.
    pub fn bounds(&self) -> Bounds {
        let d = self.dof();
        let mut lower = vec![f32::INFINITY; d];
        let mut upper = vec![f32::NEG_INFINITY; d];
        for w in self.data.plan.chunks_exact(d) {
            for k in 0..d {
                lower[k] = lower[k].min(w[k]);
                upper[k] = upper[k].max(w[k]);
            }
        }
        Bounds { lower, upper }
    }

    /// Errors unless `other` was generated on the same scene with the same shapes, as
    /// training on D_p ∪ D_q requires.
    pub fn check_compatible(&self, other: &Dataset) -> Result<(), DatasetError> {
        if self.manifest.scene.hash != other.manifest.scene.hash {
            return Err(DatasetError::SceneMismatch {
                path: other.dir.join(MANIFEST_FILE),
                expected: self.manifest.scene.hash.clone(),
                found_file: other.dir.display().to_string(),
                found: other.manifest.scene.hash.clone(),
            });
        }
        if (self.horizon(), self.dof()) != (other.horizon(), other.dof()) {
            return Err(DatasetError::Invalid {
                context: other.dir.display().to_string(),
                message: format!(
                    "plans are [{}, {}], {} has [{}, {}]",
                    other.horizon(),
                    other.dof(),
                    self.dir.display(),
                    self.horizon(),
                    self.dof()
                ),
            });
        }
        Ok(())
    }
}
