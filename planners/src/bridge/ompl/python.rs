//! [`OmplPlanner`]: an OMPL `SimpleSetup` in this process's embedded interpreter.

use pyo3::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use super::{MotionCheck, MotionFn, OmplConfig, OmplSolution, ValidityFn};
use crate::bridge::interpreter::{ensure_initialized, load_module};
use crate::bridge::BridgeError;
use crate::problem::PlanError;

const SOURCE: &str = include_str!("../../../../python/ambient_bridge/ompl_bridge.py");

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
