//! A serial robot read from URDF (kinematics, joint limits, collision spheres) and SRDF
//! (the link pairs whose self-collision is disabled).
//!
//! The model is the one fast planners use (VAMP, cuRobo): each link's collision geometry
//! is a set of spheres fixed in the link frame, and self-collision is checked only for
//! the link pairs the SRDF leaves enabled.

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

use crate::error::SceneError;

/// Most links, actuated joints and spheres a robot may have (checked when a [`Robot`]
/// is read), so that the batched checker's work fits in fixed stack buffers.
pub const MAX_LINKS: usize = 32;
pub const MAX_DOF: usize = 16;
pub const MAX_SPHERES: usize = 256;

/// The embedded Franka Panda (VAMP's `resources/panda`, Apache-2.0, see
/// `scenes/assets/panda/`): kinematics and the 59-sphere collision model.
pub const PANDA_URDF: &str = include_str!("../../assets/panda/panda_spherized.urdf");
/// The Panda's SRDF: disabled self-collision pairs and named states.
pub const PANDA_SRDF: &str = include_str!("../../assets/panda/panda.srdf");
/// The Panda's end-effector point for IK targets: between the fingertips, 10.5 cm from
/// the hand flange (`panda_grasptarget`).
pub const PANDA_END_EFFECTOR: &str = "panda_grasptarget";
/// The SRDF's `ready` configuration (rad), used as the home configuration.
pub const PANDA_HOME: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// How a joint moves its child link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointMotion {
    /// Rigidly attached.
    Fixed,
    /// Rotation (rad) about `axis` (unit, in the joint frame) by configuration entry `index`.
    Revolute { index: usize, axis: Vector3<f64> },
    /// Translation (m) along `axis` (unit, in the joint frame) by configuration entry `index`.
    Prismatic { index: usize, axis: Vector3<f64> },
}

/// A link and the joint that attaches it to its parent.
#[derive(Debug, Clone)]
pub struct Link {
    /// The URDF link name.
    pub name: String,
    /// Index of the parent link (always smaller than this link's), `None` for the root.
    pub parent: Option<usize>,
    /// The URDF name of the joint to the parent (empty for the root).
    pub joint: String,
    /// Pose of the joint frame in the parent link frame (URDF `<origin>`).
    pub origin: Isometry3<f64>,
    /// How the joint moves.
    pub motion: JointMotion,
}

/// One collision sphere, fixed in its link's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Index of the link it is fixed to.
    pub link: usize,
    /// Centre in the link frame (m).
    pub center: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
}

/// What a URDF `<visual>` draws: a primitive, or a mesh file named as the URDF names it.
#[derive(Debug, Clone, PartialEq)]
pub enum VisualGeometry {
    /// Full side lengths (m) along the visual frame's x, y, z.
    Box { size: [f64; 3] },
    /// A cylinder along the visual frame's z (m).
    Cylinder { radius: f64, length: f64 },
    /// A capsule along z: `length` between the cap centres (m).
    Capsule { radius: f64, length: f64 },
    /// A ball (m).
    Sphere { radius: f64 },
    /// A mesh file, `filename` exactly as in the URDF (for example
    /// `meshes/visual/link1.obj`), scaled per axis.
    Mesh { filename: String, scale: [f64; 3] },
}

/// One URDF `<visual>`: a geometry fixed in its link's frame, for viewers only (the
/// collision model is the spheres).
#[derive(Debug, Clone, PartialEq)]
pub struct Visual {
    /// Index of the link it is fixed to.
    pub link: usize,
    /// Pose of the geometry in the link frame (URDF `<visual><origin>`).
    pub origin: Isometry3<f64>,
    pub geometry: VisualGeometry,
    /// RGBA in [0, 1] when the visual's material gives a colour.
    pub rgba: Option<[f64; 4]>,
}

/// A serial robot: links in topological order, actuated joints, spheres, self pairs.
///
/// ```
/// use ambient_scenes::arm::Robot;
/// let panda = Robot::panda();
/// assert_eq!(panda.dof(), 7);
/// assert_eq!(panda.spheres().len(), 59);
/// assert_eq!(panda.self_collision_pairs().len(), 21);
/// ```
#[derive(Debug, Clone)]
pub struct Robot {
    name: String,
    links: Vec<Link>,
    joint_names: Vec<String>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    velocity: Vec<f64>,
    spheres: Vec<Sphere>,
    self_pairs: Vec<(usize, usize)>,
    end_effector: usize,
    visuals: Vec<Visual>,
}

impl Robot {
    /// The embedded Panda with its end effector at `panda_grasptarget`.
    ///
    /// The embedded files are parsed once per process (parsing the URDF's XML costs about
    /// a millisecond, and every arm scene and MotionBenchMaker problem file starts from
    /// this robot); later calls clone the parsed robot.
    pub fn panda() -> Self {
        static PANDA: std::sync::OnceLock<Robot> = std::sync::OnceLock::new();
        PANDA
            .get_or_init(|| {
                Self::from_urdf_srdf(
                    PANDA_URDF,
                    Path::new("<embedded panda_spherized.urdf>"),
                    PANDA_SRDF,
                    Path::new("<embedded panda.srdf>"),
                    PANDA_END_EFFECTOR,
                )
                .expect("the embedded Panda model is valid")
            })
            .clone()
    }

    /// Reads a robot from URDF and SRDF text; the paths name the sources in errors.
    ///
    /// Every `<collision>` must be a sphere (a spherized model such as
    /// `panda_spherized.urdf`); joints must be fixed, revolute or prismatic, with finite
    /// limits. Actuated joints are numbered in URDF document order.
    pub fn from_urdf_srdf(
        urdf: &str,
        urdf_path: &Path,
        srdf: &str,
        srdf_path: &Path,
        end_effector: &str,
    ) -> Result<Self, SceneError> {
        let model = urdf_rs::read_from_string(urdf).map_err(|e| SceneError::Parse {
            path: urdf_path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_urdf_model(&model, urdf_path, srdf, srdf_path, end_effector)
    }

    /// Builds a robot from an already parsed URDF model and SRDF text; the paths name the
    /// sources in errors.
    ///
    /// The same checks as [`Robot::from_urdf_srdf`], without parsing the URDF's XML: for
    /// callers that pair one URDF with many SRDFs.
    ///
    /// ```
    /// use ambient_scenes::arm::robot::{Robot, PANDA_END_EFFECTOR, PANDA_SRDF, PANDA_URDF};
    /// use std::path::Path;
    /// let model = urdf_rs::read_from_string(PANDA_URDF).unwrap();
    /// let panda = Robot::from_urdf_model(
    ///     &model, Path::new("panda.urdf"), PANDA_SRDF, Path::new("panda.srdf"), PANDA_END_EFFECTOR,
    /// ).unwrap();
    /// assert_eq!(panda.dof(), 7);
    /// ```
    pub fn from_urdf_model(
        model: &urdf_rs::Robot,
        urdf_path: &Path,
        srdf: &str,
        srdf_path: &Path,
        end_effector: &str,
    ) -> Result<Self, SceneError> {
        let bad = |field: String, value: String, reason: &str| SceneError::Invalid {
            path: urdf_path.to_path_buf(),
            field,
            value,
            reason: reason.to_string(),
        };
        if model.links.is_empty() {
            return Err(bad("robot.link".into(), "[]".into(), "no links"));
        }
        let link_index: HashMap<&str, usize> = model
            .links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.as_str(), i))
            .collect();
        if link_index.len() != model.links.len() {
            return Err(bad(
                "robot.link.name".into(),
                "".into(),
                "duplicate link names",
            ));
        }
        // Parent joint of each URDF link.
        let mut parent_joint: Vec<Option<usize>> = vec![None; model.links.len()];
        for (j, joint) in model.joints.iter().enumerate() {
            let field = |f: &str| format!("joint[{}].{f}", joint.name);
            let child = *link_index
                .get(joint.child.link.as_str())
                .ok_or_else(|| bad(field("child"), joint.child.link.clone(), "no such link"))?;
            if !link_index.contains_key(joint.parent.link.as_str()) {
                return Err(bad(
                    field("parent"),
                    joint.parent.link.clone(),
                    "no such link",
                ));
            }
            if parent_joint[child].replace(j).is_some() {
                return Err(bad(
                    field("child"),
                    joint.child.link.clone(),
                    "link has two parents",
                ));
            }
        }
        let roots: Vec<usize> = (0..model.links.len())
            .filter(|&i| parent_joint[i].is_none())
            .collect();
        if roots.len() != 1 {
            let names: Vec<&str> = roots
                .iter()
                .map(|&i| model.links[i].name.as_str())
                .collect();
            return Err(bad(
                "robot.link".into(),
                format!("{names:?}"),
                "expected exactly one root link (a tree)",
            ));
        }
        // Actuated joints numbered in document order.
        let mut joint_names = Vec::new();
        let mut lower = Vec::new();
        let mut upper = Vec::new();
        let mut velocity = Vec::new();
        let mut dof_of_joint: Vec<Option<usize>> = vec![None; model.joints.len()];
        for (j, joint) in model.joints.iter().enumerate() {
            use urdf_rs::JointType as T;
            let field = |f: &str| format!("joint[{}].{f}", joint.name);
            match joint.joint_type {
                T::Fixed => {}
                T::Revolute | T::Prismatic => {
                    let (lo, hi) = (joint.limit.lower, joint.limit.upper);
                    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                        return Err(bad(
                            field("limit"),
                            format!("[{lo}, {hi}]"),
                            "needs finite lower < upper",
                        ));
                    }
                    dof_of_joint[j] = Some(joint_names.len());
                    joint_names.push(joint.name.clone());
                    lower.push(lo);
                    upper.push(hi);
                    velocity.push(joint.limit.velocity);
                }
                ref other => {
                    return Err(bad(
                        field("type"),
                        format!("{other:?}"),
                        "only fixed, revolute and prismatic joints are supported",
                    ))
                }
            }
        }
        // Topological order: breadth-first from the root.
        let mut order = vec![roots[0]];
        let mut k = 0;
        while k < order.len() {
            let parent_name = model.links[order[k]].name.as_str();
            for joint in &model.joints {
                if joint.parent.link == parent_name {
                    order.push(link_index[joint.child.link.as_str()]);
                }
            }
            k += 1;
        }
        if order.len() != model.links.len() {
            return Err(bad(
                "robot.joint".into(),
                "".into(),
                "the joints form a cycle",
            ));
        }
        let mut position = vec![0usize; model.links.len()];
        for (new, &old) in order.iter().enumerate() {
            position[old] = new;
        }
        let mut links = Vec::with_capacity(order.len());
        let mut spheres = Vec::new();
        let mut visuals = Vec::new();
        for (new, &old) in order.iter().enumerate() {
            let urdf_link = &model.links[old];
            let (parent, joint_name, origin, motion) = match parent_joint[old] {
                None => (
                    None,
                    String::new(),
                    Isometry3::identity(),
                    JointMotion::Fixed,
                ),
                Some(j) => {
                    let joint = &model.joints[j];
                    let field = |f: &str| format!("joint[{}].{f}", joint.name);
                    let origin =
                        pose(&joint.origin.xyz.0, &joint.origin.rpy.0).ok_or_else(|| {
                            bad(field("origin"), format!("{:?}", joint.origin), "not finite")
                        })?;
                    let motion = match dof_of_joint[j] {
                        None => JointMotion::Fixed,
                        Some(index) => {
                            let a = Vector3::from(joint.axis.xyz.0);
                            let norm = a.norm();
                            if !(norm.is_finite() && norm > 1e-9) {
                                return Err(bad(
                                    field("axis"),
                                    format!("{:?}", joint.axis.xyz.0),
                                    "needs a non-zero finite axis",
                                ));
                            }
                            let axis = a / norm;
                            if matches!(joint.joint_type, urdf_rs::JointType::Prismatic) {
                                JointMotion::Prismatic { index, axis }
                            } else {
                                JointMotion::Revolute { index, axis }
                            }
                        }
                    };
                    (
                        Some(position[link_index[joint.parent.link.as_str()]]),
                        joint.name.clone(),
                        origin,
                        motion,
                    )
                }
            };
            for (c, col) in urdf_link.collision.iter().enumerate() {
                let field = format!("link[{}].collision[{c}]", urdf_link.name);
                match col.geometry {
                    urdf_rs::Geometry::Sphere { radius } if radius.is_finite() && radius > 0.0 => {
                        let center = Vector3::from(col.origin.xyz.0);
                        if !center.iter().all(|v| v.is_finite()) {
                            return Err(bad(field, format!("{center:?}"), "centre not finite"));
                        }
                        spheres.push(Sphere { link: new, center, radius });
                    }
                    ref g => {
                        return Err(bad(
                            field,
                            format!("{g:?}"),
                            "collision geometry must be spheres of positive radius (use a spherized URDF)",
                        ))
                    }
                }
            }
            for (v, vis) in urdf_link.visual.iter().enumerate() {
                let field = format!("link[{}].visual[{v}]", urdf_link.name);
                let origin = pose(&vis.origin.xyz.0, &vis.origin.rpy.0)
                    .ok_or_else(|| bad(field.clone(), format!("{:?}", vis.origin), "not finite"))?;
                let geometry = match &vis.geometry {
                    urdf_rs::Geometry::Box { size } => VisualGeometry::Box { size: size.0 },
                    urdf_rs::Geometry::Cylinder { radius, length } => VisualGeometry::Cylinder {
                        radius: *radius,
                        length: *length,
                    },
                    urdf_rs::Geometry::Capsule { radius, length } => VisualGeometry::Capsule {
                        radius: *radius,
                        length: *length,
                    },
                    urdf_rs::Geometry::Sphere { radius } => {
                        VisualGeometry::Sphere { radius: *radius }
                    }
                    urdf_rs::Geometry::Mesh { filename, scale } => VisualGeometry::Mesh {
                        filename: filename.clone(),
                        scale: scale.map(|s| s.0).unwrap_or([1.0; 3]),
                    },
                };
                let rgba = vis
                    .material
                    .as_ref()
                    .and_then(|m| m.color.as_ref())
                    .map(|c| c.rgba.0);
                visuals.push(Visual {
                    link: new,
                    origin,
                    geometry,
                    rgba,
                });
            }
            links.push(Link {
                name: urdf_link.name.clone(),
                parent,
                joint: joint_name,
                origin,
                motion,
            });
        }
        for (what, n, max) in [
            ("links", links.len(), MAX_LINKS),
            ("actuated joints", joint_names.len(), MAX_DOF),
            ("collision spheres", spheres.len(), MAX_SPHERES),
        ] {
            if n > max {
                return Err(bad(
                    "robot".into(),
                    format!("{n} {what}"),
                    &format!("at most {max} are supported"),
                ));
            }
        }
        let end_effector = links
            .iter()
            .position(|l| l.name == end_effector)
            .ok_or_else(|| bad("end_effector".into(), end_effector.into(), "no such link"))?;
        let disabled = super::srdf::disabled_collisions(srdf, srdf_path)?;
        let find = |name: &str, field: String| {
            links
                .iter()
                .position(|l| l.name == name)
                .ok_or_else(|| SceneError::Invalid {
                    path: srdf_path.to_path_buf(),
                    field,
                    value: name.to_string(),
                    reason: "no such link in the URDF".into(),
                })
        };
        let mut off = std::collections::HashSet::new();
        for (k, (a, b)) in disabled.iter().enumerate() {
            let ia = find(a, format!("disable_collisions[{k}].link1"))?;
            let ib = find(b, format!("disable_collisions[{k}].link2"))?;
            off.insert((ia.min(ib), ia.max(ib)));
        }
        let with_spheres: Vec<usize> = (0..links.len())
            .filter(|&l| spheres.iter().any(|s| s.link == l))
            .collect();
        let mut self_pairs = Vec::new();
        for (i, &a) in with_spheres.iter().enumerate() {
            for &b in &with_spheres[i + 1..] {
                if !off.contains(&(a, b)) {
                    self_pairs.push((a, b));
                }
            }
        }
        Ok(Self {
            name: model.name.clone(),
            links,
            joint_names,
            lower,
            upper,
            velocity,
            spheres,
            self_pairs,
            end_effector,
            visuals,
        })
    }

    /// The URDF robot name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Number of actuated joints (the configuration's length).
    pub fn dof(&self) -> usize {
        self.joint_names.len()
    }
    /// Links in topological order (a parent before its children).
    pub fn links(&self) -> &[Link] {
        &self.links
    }
    /// Index of the link named `name`.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }
    /// Actuated joint names, in configuration order.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }
    /// Lower joint limits (rad or m).
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }
    /// Upper joint limits (rad or m).
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }
    /// Joint velocity limits (rad/s or m/s).
    pub fn velocity_limits(&self) -> &[f64] {
        &self.velocity
    }
    /// All collision spheres, grouped by link in link order.
    /// The URDF's `<visual>` geometries, in link order (for viewers).
    ///
    /// ```
    /// use ambient_scenes::arm::{Robot, VisualGeometry};
    /// let panda = Robot::panda();
    /// assert!(panda.visuals().iter().any(|v| matches!(
    ///     &v.geometry,
    ///     VisualGeometry::Mesh { filename, .. } if filename == "meshes/visual/link1.obj"
    /// )));
    /// ```
    pub fn visuals(&self) -> &[Visual] {
        &self.visuals
    }

    pub fn spheres(&self) -> &[Sphere] {
        &self.spheres
    }
    /// Link pairs `(a, b)`, `a < b`, whose spheres are checked against each other.
    pub fn self_collision_pairs(&self) -> &[(usize, usize)] {
        &self.self_pairs
    }
    /// Index of the end-effector link.
    pub fn end_effector(&self) -> usize {
        self.end_effector
    }

    /// For each actuated joint `j`, a configuration-independent bound `R_j` such that
    /// no point of any collision sphere moves faster than `Σ_j R_j |q̇_j|` (m per unit
    /// of joint motion): for a revolute joint, the longest distance from its frame
    /// origin (on its axis) to a point of a sphere it moves, summing the joint offsets
    /// along the chain (triangle inequality); 1 for a prismatic joint. Used to space
    /// dense collision checks so that no sphere moves more than a given distance
    /// between two of them.
    ///
    /// ```
    /// use ambient_scenes::arm::Robot;
    /// let r = Robot::panda().sphere_speed_bounds();
    /// assert_eq!(r.len(), 7);
    /// // The first joint carries the whole arm: about a metre and more.
    /// assert!(r[0] > 1.0 && r[0] < 2.0 && r[6] < r[0]);
    /// ```
    pub fn sphere_speed_bounds(&self) -> Vec<f64> {
        let mut bound = vec![0.0f64; self.dof()];
        for reach in self.sphere_reach_bounds() {
            for (b, r) in bound.iter_mut().zip(reach) {
                *b = b.max(r);
            }
        }
        bound
    }

    /// Per sphere, per actuated joint `j`: the bound of [`Robot::sphere_speed_bounds`]
    /// for that sphere alone (0 for joints that do not move it), so sphere `i` moves at
    /// most `Σ_j R_ij |q̇_j|`.
    ///
    /// ```
    /// use ambient_scenes::arm::Robot;
    /// let robot = Robot::panda();
    /// let reach = robot.sphere_reach_bounds();
    /// assert_eq!(reach.len(), robot.spheres().len());
    /// // The hand's spheres move with every joint; the base link's with none.
    /// assert!(reach.iter().any(|r| r.iter().all(|&x| x > 0.0)));
    /// ```
    pub fn sphere_reach_bounds(&self) -> Vec<Vec<f64>> {
        self.spheres
            .iter()
            .map(|s| {
                let mut bound = vec![0.0f64; self.dof()];
                // Distance bound from the current link's joint frame origin.
                let mut reach = s.center.norm() + s.radius;
                let mut l = Some(s.link);
                while let Some(k) = l {
                    let link = &self.links[k];
                    match link.motion {
                        JointMotion::Revolute { index, .. } => {
                            bound[index] = bound[index].max(reach)
                        }
                        JointMotion::Prismatic { index, .. } => {
                            bound[index] = 1.0f64.max(bound[index])
                        }
                        JointMotion::Fixed => {}
                    }
                    reach += link.origin.translation.vector.norm();
                    l = link.parent;
                }
                bound
            })
            .collect()
    }

    /// Whether `q` lies inside the joint limits (inclusive).
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.len() == self.dof()
            && q.iter()
                .zip(self.lower.iter().zip(&self.upper))
                .all(|(v, (lo, hi))| *v >= *lo && *v <= *hi)
    }

    /// Checks that `q` is a configuration of this robot: the right length, finite, and
    /// inside the joint limits. `what` names the argument in the error.
    pub fn check_configuration(&self, q: &[f64], what: &str) -> Result<(), ConfigurationError> {
        if q.len() != self.dof() {
            return Err(ConfigurationError {
                what: what.into(),
                reason: format!(
                    "has {} values, the robot has {} joints",
                    q.len(),
                    self.dof()
                ),
            });
        }
        for (i, v) in q.iter().enumerate() {
            let name = &self.joint_names[i];
            if !v.is_finite() {
                return Err(ConfigurationError {
                    what: format!("{what}[{i}] ({name})"),
                    reason: format!("= {v} is not finite"),
                });
            }
            if *v < self.lower[i] || *v > self.upper[i] {
                return Err(ConfigurationError {
                    what: format!("{what}[{i}] ({name})"),
                    reason: format!(
                        "= {v} is outside the joint limits [{}, {}]",
                        self.lower[i], self.upper[i]
                    ),
                });
            }
        }
        Ok(())
    }
}

/// A configuration that is not one of the robot's.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what} {reason}")]
pub struct ConfigurationError {
    /// The argument at fault, with the joint where one is.
    pub what: String,
    /// The rule it breaks, with the value.
    pub reason: String,
}

/// The URDF pose `xyz`, `rpy` (fixed-axis roll, pitch, yaw: R = Rz(y) Ry(p) Rx(r)).
fn pose(xyz: &[f64; 3], rpy: &[f64; 3]) -> Option<Isometry3<f64>> {
    if !xyz.iter().chain(rpy).all(|v| v.is_finite()) {
        return None;
    }
    Some(Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    ))
}

/// The rigid motion of a joint at joint value `value`.
pub(crate) fn joint_motion(motion: &JointMotion, q: &[f64]) -> Isometry3<f64> {
    match *motion {
        JointMotion::Fixed => Isometry3::identity(),
        JointMotion::Revolute { index, axis } => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Unit::new_unchecked(axis), q[index]),
        ),
        JointMotion::Prismatic { index, axis } => Isometry3::from_parts(
            Translation3::from(axis * q[index]),
            UnitQuaternion::identity(),
        ),
    }
}
