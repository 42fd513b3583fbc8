//! The arm scene file: robot and base pose, obstacle primitives, and named points of
//! interest (JSON, `docs/FORMATS.md`), with a content hash like the maze's.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

use super::checker::ArmChecker;
use super::robot::{Robot, PANDA_HOME};
use super::shape::{Obstacle, Pose, Shape};
use super::shelf_config::ShelfConfig;
use crate::error::SceneError;
use crate::maze::hex;

/// Identifies the arm scene format in every scene file.
pub const ARM_SCENE_FORMAT: &str = "ambient-scene/arm";
/// Version of the arm scene format described in `docs/FORMATS.md`.
pub const ARM_SCENE_FORMAT_VERSION: u32 = 1;

/// Which robot, and where its root link stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// The robot model; `"panda"` (the embedded spherized Franka Panda) is the one model
    /// this build ships.
    pub model: String,
    /// Pose of the root link (`panda_link0`) in the world.
    pub base: Pose,
}

/// A named obstacle primitive placed in the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    pub name: String,
    pub shape: Shape,
    /// Pose of the shape frame in the world.
    pub pose: Pose,
}

/// The four end-effector target classes of the paper's start/goal sampler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetClass {
    /// Inside a shelf cavity.
    ShelfCavity,
    /// Inside a bin.
    BinInterior,
    /// Just above an object.
    ObjectTop,
    /// Anywhere in the free workspace.
    FreeSpace,
}

impl TargetClass {
    /// All classes, in the order the sampler cycles through them.
    pub const ALL: [TargetClass; 4] = [
        TargetClass::ShelfCavity,
        TargetClass::BinInterior,
        TargetClass::ObjectTop,
        TargetClass::FreeSpace,
    ];

    /// The snake_case name used in files.
    pub fn name(&self) -> &'static str {
        match self {
            TargetClass::ShelfCavity => "shelf_cavity",
            TargetClass::BinInterior => "bin_interior",
            TargetClass::ObjectTop => "object_top",
            TargetClass::FreeSpace => "free_space",
        }
    }
}

/// A named box volume of end-effector targets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointOfInterest {
    pub name: String,
    pub class: TargetClass,
    /// Pose of the box centre in the world.
    pub pose: Pose,
    pub half_extents: [f64; 3],
}

impl PointOfInterest {
    /// Whether the world point `p` lies in the volume.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        let Ok(iso) = self.pose.isometry() else {
            return false;
        };
        let local = iso.inverse_transform_point(&Point3::from(*p));
        (0..3).all(|i| local[i].abs() <= self.half_extents[i])
    }

    /// The world point at local coordinates `u` ∈ [−1, 1]³ of the volume.
    pub fn point_at(&self, u: [f64; 3]) -> Vector3<f64> {
        let iso = self
            .pose
            .isometry()
            .expect("checked when the scene was built");
        let local = Point3::new(
            u[0] * self.half_extents[0],
            u[1] * self.half_extents[1],
            u[2] * self.half_extents[2],
        );
        (iso * local).coords
    }
}

/// Where a scene came from, when it was imported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSource {
    /// E.g. `"motionbenchmaker"`.
    pub kind: String,
    /// E.g. the scenario.
    pub name: String,
    pub index: usize,
    /// How cylinders were represented (`exact`, `capsule`, `vamp`).
    pub cylinders: String,
}

/// The serialised form of an arm scene: exactly what a scene file holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSceneSpec {
    pub format: String,
    pub version: u32,
    pub name: String,
    /// The shelf generator parameters, if the scene was generated.
    pub generator: Option<ShelfConfig>,
    /// The origin of an imported scene.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<SceneSource>,
    pub robot: RobotSpec,
    /// Clearance (m) that sampled starts and goals keep from every obstacle and from
    /// the robot itself.
    pub clearance: f64,
    pub obstacles: Vec<ObstacleSpec>,
    pub points_of_interest: Vec<PointOfInterest>,
}

/// A checked arm scene with its collision checker.
///
/// ```
/// use ambient_scenes::arm::{ArmScene, PANDA_HOME};
/// let scene = ArmScene::default_shelf();
/// assert!(scene.checker().is_free(&PANDA_HOME));
/// assert!(scene.content_hash().starts_with("sha256:"));
/// ```
#[derive(Debug, Clone)]
pub struct ArmScene {
    spec: ArmSceneSpec,
    checker: ArmChecker,
    hash: String,
}

impl ArmScene {
    /// Builds a scene from its serialised form, checking every field; `path` names the
    /// source in errors.
    pub fn from_spec(spec: ArmSceneSpec, path: &Path) -> Result<Self, SceneError> {
        let bad = |field: String, value: String, reason: String| SceneError::Invalid {
            path: path.to_path_buf(),
            field,
            value,
            reason,
        };
        if spec.format != ARM_SCENE_FORMAT {
            return Err(bad(
                "format".into(),
                format!("{:?}", spec.format),
                format!("expected {ARM_SCENE_FORMAT:?}"),
            ));
        }
        if spec.version != ARM_SCENE_FORMAT_VERSION {
            return Err(bad(
                "version".into(),
                spec.version.to_string(),
                format!("this build reads version {ARM_SCENE_FORMAT_VERSION}"),
            ));
        }
        let robot = match spec.robot.model.as_str() {
            "panda" => Robot::panda(),
            other => {
                return Err(bad(
                    "robot.model".into(),
                    format!("{other:?}"),
                    "this build ships the \"panda\" model only".into(),
                ))
            }
        };
        let base = spec
            .robot
            .base
            .isometry()
            .map_err(|e| bad("robot.base".into(), format!("{:?}", spec.robot.base), e))?;
        if !(spec.clearance.is_finite() && spec.clearance >= 0.0) {
            return Err(bad(
                "clearance".into(),
                spec.clearance.to_string(),
                "must be a finite distance >= 0 (m)".into(),
            ));
        }
        let mut obstacles = Vec::with_capacity(spec.obstacles.len());
        for (k, o) in spec.obstacles.iter().enumerate() {
            if let Err((field, value)) = o.shape.check() {
                return Err(bad(
                    format!("obstacles[{k}].shape.{field}"),
                    value.to_string(),
                    format!("obstacle {:?}: must be finite and > 0 (m)", o.name),
                ));
            }
            let pose = o
                .pose
                .isometry()
                .map_err(|e| bad(format!("obstacles[{k}].pose"), format!("{:?}", o.pose), e))?;
            obstacles.push(Obstacle {
                shape: o.shape,
                pose,
            });
        }
        for (k, p) in spec.points_of_interest.iter().enumerate() {
            if !p.half_extents.iter().all(|v| v.is_finite() && *v >= 0.0) {
                return Err(bad(
                    format!("points_of_interest[{k}].half_extents"),
                    format!("{:?}", p.half_extents),
                    "must be finite and >= 0 (m)".into(),
                ));
            }
            p.pose.isometry().map_err(|e| {
                bad(
                    format!("points_of_interest[{k}].pose"),
                    format!("{:?}", p.pose),
                    e,
                )
            })?;
        }
        let checker = ArmChecker::new(robot, base, obstacles);
        let hash = content_hash(&spec);
        Ok(Self {
            spec,
            checker,
            hash,
        })
    }

    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = crate::io::read_text(path)?;
        Self::from_json(&text, path)
    }

    /// Parses scene JSON; `path` names the source in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Self, SceneError> {
        let spec: ArmSceneSpec =
            crate::io::parse_json(text).map_err(|message| SceneError::Parse {
                path: path.to_path_buf(),
                message,
            })?;
        Self::from_spec(spec, path)
    }

    /// Pretty JSON of the scene.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&self.spec).expect("arm scene spec serialises")
    }

    /// Writes the scene atomically (temporary file, then rename).
    pub fn save(&self, path: &Path) -> Result<(), SceneError> {
        crate::io::write_text_atomic(path, &(self.to_json() + "\n"))
    }

    /// The serialised form.
    pub fn spec(&self) -> &ArmSceneSpec {
        &self.spec
    }
    /// Scene name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }
    /// `sha256:` + hex SHA-256 of the compact JSON of the spec.
    pub fn content_hash(&self) -> &str {
        &self.hash
    }
    /// The collision checker (robot, base, obstacles).
    pub fn checker(&self) -> &ArmChecker {
        &self.checker
    }
    /// The robot.
    pub fn robot(&self) -> &Robot {
        self.checker.robot()
    }
    /// Pose of the robot's root link.
    pub fn base(&self) -> &Isometry3<f64> {
        self.checker.base()
    }
    /// Start/goal clearance (m).
    pub fn clearance(&self) -> f64 {
        self.spec.clearance
    }
    /// Points of interest of one class.
    pub fn points_of_interest(&self, class: TargetClass) -> Vec<&PointOfInterest> {
        self.spec
            .points_of_interest
            .iter()
            .filter(|p| p.class == class)
            .collect()
    }
    /// The robot's home configuration (the SRDF's `ready` state).
    pub fn home(&self) -> Vec<f64> {
        PANDA_HOME.to_vec()
    }

    /// Checks a start or goal: the robot's length, finite, inside the joint limits, and
    /// at least [`ArmScene::clearance`] from everything. `what` names the argument.
    pub fn check_query_configuration(&self, q: &[f64], what: &str) -> Result<(), String> {
        self.check_query(q, what).map_err(|e| e.to_string())
    }
}

fn content_hash(spec: &ArmSceneSpec) -> String {
    let bytes = serde_json::to_vec(spec).expect("arm scene spec serialises");
    format!("sha256:{}", hex(&Sha256::digest(&bytes)))
}
