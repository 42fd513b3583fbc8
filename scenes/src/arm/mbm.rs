//! MotionBenchMaker problems for the Panda (the schema of
//! `shared/data/mbm/panda_mbm.json`, converted from VAMP's MoveIt problem files): read
//! them and turn each into an arm scene plus its start and goal.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

use super::scene::{
    ArmScene, ArmSceneSpec, ObstacleSpec, RobotSpec, SceneSource, ARM_SCENE_FORMAT,
    ARM_SCENE_FORMAT_VERSION,
};
use super::shape::{Pose, Shape};
use crate::error::SceneError;

/// How MotionBenchMaker cylinders become primitives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CylinderModel {
    /// True cylinders (the default).
    Exact,
    /// Capsules: the cylinder's axis segment swept by its radius (caps stick out one
    /// radius past each end face).
    Capsule,
    /// VAMP's conventions: capsules, except in the `box` scenario where cylinders are
    /// cuboids of half extents [r, r, length/2].
    Vamp,
}

impl CylinderModel {
    /// The name used on the command line and in scene files.
    pub fn name(&self) -> &'static str {
        match self {
            CylinderModel::Exact => "exact",
            CylinderModel::Capsule => "capsule",
            CylinderModel::Vamp => "vamp",
        }
    }

    /// Parses `exact`, `capsule` or `vamp`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "exact" => Some(CylinderModel::Exact),
            "capsule" => Some(CylinderModel::Capsule),
            "vamp" => Some(CylinderModel::Vamp),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
struct MbmBox {
    name: String,
    half_extents: [f64; 3],
    position: [f64; 3],
    orientation_quat_xyzw: [f64; 4],
}

#[derive(Debug, Clone, Deserialize)]
struct MbmCylinder {
    name: String,
    radius: f64,
    length: f64,
    position: [f64; 3],
    orientation_quat_xyzw: [f64; 4],
}

#[derive(Debug, Clone, Deserialize)]
struct MbmSphere {
    name: String,
    radius: f64,
    position: [f64; 3],
}

#[derive(Debug, Clone, Deserialize)]
struct MbmProblem {
    problem: String,
    index: usize,
    valid: bool,
    start: Vec<f64>,
    goals: Vec<Vec<f64>>,
    #[serde(default, rename = "box")]
    boxes: Vec<MbmBox>,
    #[serde(default, rename = "cylinder")]
    cylinders: Vec<MbmCylinder>,
    #[serde(default, rename = "sphere")]
    spheres: Vec<MbmSphere>,
}

#[derive(Debug, Clone, Deserialize)]
struct MbmFile {
    robot: String,
    joints: Vec<String>,
    problems: BTreeMap<String, Vec<MbmProblem>>,
}

/// One imported problem: its scene, start and goal.
#[derive(Debug, Clone)]
pub struct MbmInstance {
    pub scenario: String,
    pub index: usize,
    /// False when the start or goal is itself in collision (skip those).
    pub valid: bool,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    pub scene: ArmScene,
}

/// Reads every problem of a MotionBenchMaker problems file, scenarios in name order.
///
/// ```no_run
/// use ambient_scenes::arm::mbm::{load_problems, CylinderModel};
/// let problems = load_problems("panda_mbm.json.gz".as_ref(), CylinderModel::Vamp)?;
/// println!("{} problems", problems.len());
/// # Ok::<(), ambient_scenes::SceneError>(())
/// ```
pub fn load_problems(
    path: &Path,
    cylinders: CylinderModel,
) -> Result<Vec<MbmInstance>, SceneError> {
    let text = crate::io::read_text(path)?;
    parse_problems(&text, path, cylinders)
}

/// Parses problems JSON; `path` names the source in errors.
pub fn parse_problems(
    text: &str,
    path: &Path,
    cylinders: CylinderModel,
) -> Result<Vec<MbmInstance>, SceneError> {
    let file: MbmFile = crate::io::parse_json(text).map_err(|message| SceneError::Parse {
        path: path.to_path_buf(),
        message,
    })?;
    let bad = |field: String, value: String, reason: &str| SceneError::Invalid {
        path: path.to_path_buf(),
        field,
        value,
        reason: reason.to_string(),
    };
    if file.robot != "panda" {
        return Err(bad(
            "robot".into(),
            format!("{:?}", file.robot),
            "only \"panda\" problems are supported",
        ));
    }
    let robot = super::robot::Robot::panda();
    if file.joints != robot.joint_names() {
        return Err(bad(
            "joints".into(),
            format!("{:?}", file.joints),
            "must be panda_joint1..panda_joint7 in order",
        ));
    }
    let mut out = Vec::new();
    for (scenario, problems) in &file.problems {
        for (k, p) in problems.iter().enumerate() {
            let at = |f: &str| format!("problems.{scenario}[{k}].{f}");
            if p.problem != *scenario {
                return Err(bad(
                    at("problem"),
                    format!("{:?}", p.problem),
                    "differs from its scenario key",
                ));
            }
            for (name, q) in
                std::iter::once(("start", &p.start)).chain(p.goals.first().map(|g| ("goals[0]", g)))
            {
                if q.len() != 7 || !q.iter().all(|v| v.is_finite()) {
                    return Err(bad(
                        at(name),
                        format!("{q:?}"),
                        "needs 7 finite joint values (rad)",
                    ));
                }
            }
            let goal = p
                .goals
                .first()
                .ok_or_else(|| bad(at("goals"), "[]".into(), "needs one goal"))?;
            let mut obstacles = Vec::new();
            for b in &p.boxes {
                obstacles.push(ObstacleSpec {
                    name: b.name.clone(),
                    shape: Shape::Box {
                        half_extents: b.half_extents,
                    },
                    pose: Pose {
                        position: b.position,
                        quat_xyzw: normalized(b.orientation_quat_xyzw),
                    },
                });
            }
            for c in &p.cylinders {
                let shape = match (cylinders, scenario.as_str()) {
                    (CylinderModel::Exact, _) => Shape::Cylinder {
                        radius: c.radius,
                        length: c.length,
                    },
                    (CylinderModel::Vamp, "box") => Shape::Box {
                        half_extents: [c.radius, c.radius, 0.5 * c.length],
                    },
                    _ => Shape::Capsule {
                        radius: c.radius,
                        length: c.length,
                    },
                };
                obstacles.push(ObstacleSpec {
                    name: c.name.clone(),
                    shape,
                    pose: Pose {
                        position: c.position,
                        quat_xyzw: normalized(c.orientation_quat_xyzw),
                    },
                });
            }
            for s in &p.spheres {
                obstacles.push(ObstacleSpec {
                    name: s.name.clone(),
                    shape: Shape::Sphere { radius: s.radius },
                    pose: Pose {
                        position: s.position,
                        quat_xyzw: [0.0, 0.0, 0.0, 1.0],
                    },
                });
            }
            let spec = ArmSceneSpec {
                format: ARM_SCENE_FORMAT.into(),
                version: ARM_SCENE_FORMAT_VERSION,
                name: format!("mbm-{scenario}-{}", p.index),
                generator: None,
                source: Some(SceneSource {
                    kind: "motionbenchmaker".into(),
                    name: scenario.clone(),
                    index: p.index,
                    cylinders: cylinders.name().into(),
                }),
                robot: RobotSpec {
                    model: "panda".into(),
                    base: Pose::IDENTITY,
                },
                clearance: 0.0,
                obstacles,
                points_of_interest: Vec::new(),
            };
            let scene = ArmScene::from_spec(spec, path).map_err(|e| match e {
                SceneError::Invalid {
                    field,
                    value,
                    reason,
                    ..
                } => bad(at(&field), value, &reason),
                other => other,
            })?;
            out.push(MbmInstance {
                scenario: scenario.clone(),
                index: p.index,
                valid: p.valid,
                start: p.start.clone(),
                goal: goal.clone(),
                scene,
            });
        }
    }
    Ok(out)
}

/// The converter writes quaternions to ~16 digits; renormalise so the 1e-6 check of
/// [`Pose::isometry`] measures the file, not its rounding.
fn normalized(q: [f64; 4]) -> [f64; 4] {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if n.is_finite() && (n - 1.0).abs() < 1e-3 {
        q.map(|v| v / n)
    } else {
        q
    }
}
