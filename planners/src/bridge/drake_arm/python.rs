//! [`DrakeArm`]: Drake's plant of one arm scene in this process's embedded interpreter.

use ambient_scenes::arm::robot::{PANDA_END_EFFECTOR, PANDA_SRDF, PANDA_URDF};
use ambient_scenes::arm::{srdf, ArmScene};
use pyo3::prelude::*;

use super::{DrakeIkConfig, DrakeIkResult, DrakeKtoConfig, DrakeKtoResult, IkSolver};
use crate::bridge::interpreter::{ensure_initialized, load_module};
use crate::bridge::BridgeError;

const SOURCE: &str = include_str!("../../../../python/ambient_bridge/arm_drake.py");

/// Drake's model of one arm scene.
pub struct DrakeArm {
    arm: Py<PyAny>,
    links: Vec<String>,
}

impl DrakeArm {
    /// Builds Drake's plant for `scene` (which must use the embedded Panda).
    pub fn new(scene: &ArmScene) -> Result<Self, BridgeError> {
        ensure_initialized()?;
        let disabled = srdf::disabled_collisions(PANDA_SRDF, "<embedded panda.srdf>".as_ref())
            .map_err(|e| BridgeError::Python(e.to_string()))?;
        let spec = scene.spec();
        let base = (
            spec.robot.base.position.to_vec(),
            spec.robot.base.quat_xyzw.to_vec(),
        );
        let obstacles: Vec<(String, String, Vec<f64>, Vec<f64>)> = spec
            .obstacles
            .iter()
            .map(|o| {
                (
                    o.name.clone(),
                    serde_json::to_string(&o.shape).expect("shapes serialise"),
                    o.pose.position.to_vec(),
                    o.pose.quat_xyzw.to_vec(),
                )
            })
            .collect();
        let arm = Python::with_gil(|py| -> Result<Py<PyAny>, BridgeError> {
            let module = load_module(py, SOURCE, "ambient_arm_drake")?;
            let json = py.import("json")?;
            let obs: Vec<(String, PyObject, Vec<f64>, Vec<f64>)> = obstacles
                .into_iter()
                .map(|(n, shape, p, q)| -> PyResult<_> {
                    Ok((n, json.call_method1("loads", (shape,))?.unbind(), p, q))
                })
                .collect::<PyResult<_>>()?;
            let obj = module.getattr("DrakeArm")?.call1((
                PANDA_URDF,
                disabled,
                base,
                obs,
                PANDA_END_EFFECTOR,
            ))?;
            Ok(obj.unbind())
        })?;
        let links = scene
            .robot()
            .links()
            .iter()
            .map(|l| l.name.clone())
            .collect();
        Ok(Self { arm, links })
    }

    /// Drake's world pose of every link (in [`ambient_scenes::arm::Robot::links`]
    /// order) at `q`, as row-major 4 × 4 matrices.
    pub fn link_poses(&self, q: &[f64]) -> Result<Vec<[[f64; 4]; 4]>, BridgeError> {
        let m: Vec<Vec<Vec<f64>>> = Python::with_gil(|py| {
            self.arm
                .call_method1(py, "link_poses", (q.to_vec(), self.links.clone()))
                .and_then(|r| r.extract(py))
        })?;
        Ok(m.iter()
            .map(|rows| std::array::from_fn(|i| std::array::from_fn(|j| rows[i][j])))
            .collect())
    }

    /// Drake's minimum signed distance (m) over all unfiltered geometry pairs closer
    /// than `max_distance`, and how many pairs it reported.
    pub fn signed_distance(
        &self,
        q: &[f64],
        max_distance: f64,
    ) -> Result<(f64, usize), BridgeError> {
        Ok(Python::with_gil(|py| {
            self.arm
                .call_method1(py, "signed_distance", (q.to_vec(), max_distance))
                .and_then(|r| r.extract(py))
        })?)
    }

    /// Drake IK for the end-effector position `target` (m) with clearance (m).
    pub fn solve_ik(
        &self,
        target: [f64; 3],
        clearance: f64,
        seed: u64,
        config: &DrakeIkConfig,
    ) -> Result<DrakeIkResult, BridgeError> {
        let solver = match config.solver {
            IkSolver::Snopt => "snopt",
            IkSolver::Ipopt => "ipopt",
        };
        let (q, restarts, seconds): (Option<Vec<f64>>, usize, f64) = Python::with_gil(|py| {
            self.arm
                .call_method1(
                    py,
                    "solve_ik",
                    (
                        target.to_vec(),
                        clearance,
                        seed,
                        config.restarts,
                        config.position_tolerance,
                        solver,
                        config.time_limit_s,
                    ),
                )
                .and_then(|r| r.extract(py))
        })?;
        Ok(DrakeIkResult {
            q,
            restarts,
            seconds,
        })
    }
}

impl DrakeArm {
    /// Solves the paper's D_p problem with Drake's KTO from the initial control points
    /// `initial` (their count is the spline's), `order`, the distance `margin` (m) at
    /// `samples` evenly spaced values of s, and the exact energy matrix `energy`
    /// (`n × n`, [`crate::trajopt::bspline::BsplineBasis::energy_matrix`]) as the cost,
    /// so that both optimisers solve the same problem.
    #[allow(clippy::too_many_arguments)]
    pub fn solve_kto(
        &self,
        initial: &[Vec<f64>],
        order: usize,
        margin: f64,
        samples: usize,
        energy: &[Vec<f64>],
        config: &DrakeKtoConfig,
    ) -> Result<DrakeKtoResult, BridgeError> {
        let solver = match config.solver {
            IkSolver::Snopt => "snopt",
            IkSolver::Ipopt => "ipopt",
        };
        let (success, status, control_points, cpu_s): (bool, String, Vec<Vec<f64>>, f64) =
            Python::with_gil(|py| {
                self.arm
                    .call_method1(
                        py,
                        "solve_kto",
                        (
                            initial.to_vec(),
                            order,
                            margin,
                            samples,
                            energy.to_vec(),
                            solver,
                            config.time_limit_s,
                            config.influence_distance,
                        ),
                    )
                    .and_then(|r| r.extract(py))
            })?;
        Ok(DrakeKtoResult {
            success,
            status,
            control_points,
            cpu_s,
        })
    }
}
