//! OMPL's RRT and RRTConnect through the embedded interpreter, validity checks calling
//! back into Rust.

use pyo3::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use super::{load_module, BridgeError};
use crate::problem::PlanError;
use crate::python_env::ensure_initialized;

const SOURCE: &str = include_str!("../../../python/ambient_bridge/ompl_bridge.py");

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

/// Copies an OMPL state's first `dim` coordinates.
fn read_state(state: &Bound<'_, PyAny>, dim: usize) -> PyResult<[f64; 16]> {
    let mut q = [0.0f64; 16];
    for (i, qi) in q.iter_mut().enumerate().take(dim) {
        *qi = state.get_item(i)?.extract()?;
    }
    Ok(q)
}

#[pyclass(frozen)]
struct RustValidity {
    f: ValidityFn,
    dim: usize,
    calls: Arc<AtomicU64>,
}

#[pymethods]
impl RustValidity {
    fn __call__(&self, state: &Bound<'_, PyAny>) -> PyResult<bool> {
        let q = read_state(state, self.dim)?;
        self.calls.fetch_add(1, Ordering::Relaxed);
        Ok((self.f)(&q[..self.dim]))
    }
}

#[pyclass(frozen)]
struct RustMotion {
    f: MotionFn,
    dim: usize,
    calls: Arc<AtomicU64>,
}

#[pymethods]
impl RustMotion {
    fn __call__(&self, a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<bool> {
        let (a, b) = (read_state(a, self.dim)?, read_state(b, self.dim)?);
        self.calls.fetch_add(1, Ordering::Relaxed);
        Ok((self.f)(&a[..self.dim], &b[..self.dim]))
    }
}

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

/// An OMPL `SimpleSetup` living in this process's interpreter.
///
/// ```no_run
/// use ambient_planners::bridge::ompl::{OmplConfig, OmplPlanner, OmplPlannerKind};
/// use std::sync::Arc;
/// use ambient_planners::bridge::ompl::MotionCheck;
/// let cfg = OmplConfig { planner: OmplPlannerKind::Rrt, range: 0.3, goal_bias: 0.05,
///                        motion_check: MotionCheck::Discrete, resolution: 0.01,
///                        time_limit_s: 10.0 };
/// let free = Arc::new(|q: &[f64]| q[0] < 2.0 || q[1] > 3.0);
/// let ompl = OmplPlanner::new(&[0.0, 0.0], &[5.0, 5.0], free, None, &cfg)?;
/// let sol = ompl.solve(&[0.5, 0.5], &[4.5, 4.5], 7)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct OmplPlanner {
    problem: Py<PyAny>,
    validity: ValidityFn,
    calls: Arc<AtomicU64>,
    time_limit_s: f64,
}

impl OmplPlanner {
    /// Sets up the space `lower..upper` with validity function `f` and, for
    /// [`MotionCheck::Exact`], the motion check `motion` (required then).
    pub fn new(
        lower: &[f64],
        upper: &[f64],
        f: ValidityFn,
        motion: Option<MotionFn>,
        config: &OmplConfig,
    ) -> Result<Self, BridgeError> {
        if (config.motion_check == MotionCheck::Exact) != motion.is_some() {
            return Err(BridgeError::Python(
                "an exact motion check needs a motion function, a discrete one none".into(),
            ));
        }
        if lower.len() > 16 || lower.len() != upper.len() {
            return Err(BridgeError::Python(format!(
                "bounds of dimension {} / {} (at most 16, equal)",
                lower.len(),
                upper.len()
            )));
        }
        ensure_initialized()?;
        let calls = Arc::new(AtomicU64::new(0));
        let problem = Python::with_gil(|py| -> Result<Py<PyAny>, BridgeError> {
            let module = load_module(py, SOURCE, "ambient_ompl_bridge")?;
            let checker = Py::new(
                py,
                RustValidity {
                    f: f.clone(),
                    dim: lower.len(),
                    calls: calls.clone(),
                },
            )?;
            let motion = motion
                .map(|f| {
                    Py::new(
                        py,
                        RustMotion {
                            f,
                            dim: lower.len(),
                            calls: calls.clone(),
                        },
                    )
                })
                .transpose()?;
            let obj = module.getattr("OmplProblem")?.call1((
                lower.to_vec(),
                upper.to_vec(),
                checker,
                motion,
                config.resolution,
                config.planner.name(),
                config.range,
                config.goal_bias,
            ))?;
            Ok(obj.unbind())
        })?;
        Ok(Self {
            problem,
            validity: f,
            calls,
            time_limit_s: config.time_limit_s,
        })
    }

    /// Plans from `start` to `goal`; `seed` (0 is taken as 1, since OMPL reads 0 as
    /// "random") seeds OMPL's generator for this query alone.
    pub fn solve(&self, start: &[f64], goal: &[f64], seed: u32) -> Result<OmplSolution, PlanError> {
        // OMPL's RRT would sample an invalid goal until its time limit: refuse early,
        // as the native planners do.
        if !(self.validity)(start) {
            return Err(PlanError::InvalidStart(start.to_vec()));
        }
        if !(self.validity)(goal) {
            return Err(PlanError::InvalidGoal(goal.to_vec()));
        }
        let before = self.calls.load(Ordering::Relaxed);
        let seed = seed.max(1);
        let out = Python::with_gil(|py| {
            self.problem
                .call_method1(
                    py,
                    "solve",
                    (start.to_vec(), goal.to_vec(), seed, self.time_limit_s),
                )
                .and_then(|r| r.extract::<(bool, String, Vec<Vec<f64>>, f64)>(py))
        })
        .map_err(|e| PlanError::Backend(BridgeError::from(e).to_string()))?;
        let (solved, status, path, solve_time_s) = out;
        let checks = self.calls.load(Ordering::Relaxed) - before;
        if !solved {
            return Err(PlanError::Backend(format!(
                "OMPL: {status} after {solve_time_s:.3} s"
            )));
        }
        Ok(OmplSolution {
            path,
            solve_time_s,
            checks,
        })
    }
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
