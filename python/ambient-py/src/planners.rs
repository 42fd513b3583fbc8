//! The native classical planners on numpy: RRT, RRTConnect, shortcutting, the arm's
//! trajectory optimisation and time parameterisation. Paths come back as `(K, dof)`
//! arrays, start first and ending exactly at the goal.

use numpy::{PyArray1, PyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use ambient_planners::arm_plan::{plan_arm, ArmPlanConfig, ArmPlannerKind, ARM_MAX_ITERATIONS};
use ambient_planners::arm_validity::{ArmValidity, ARM_MOTION_SPACING};
use ambient_planners::prelude::*;
use ambient_planners::shortcut::{simplify, SimplifyConfig};
use ambient_planners::time_param::fastest_times;
use ambient_planners::trajopt::pipeline::{solve_query, DpConfig};

use crate::convert::{self, ambient_err, array, array1, to_py, value_err, vector, Floats};
use crate::scenes::SceneArg;

/// Start and goal checked against the scene (one validation path with the CLI).
fn query(
    scene: &SceneArg,
    start: &Bound<'_, PyAny>,
    goal: &Bound<'_, PyAny>,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let dof = scene.dof();
    let unit = if dof == 2 { "m" } else { "rad" };
    let s = vector(start, "start", dof, unit)?;
    let g = vector(goal, "goal", dof, unit)?;
    for (name, q) in [("start", &s), ("goal", &g)] {
        scene
            .env()
            .check_query(q, name)
            .map_err(|e| value_err(e.to_string()))?;
    }
    Ok((s, g))
}

fn termination(max_iterations: usize, time_limit: f64) -> PyResult<Termination> {
    if !(time_limit.is_finite() && time_limit > 0.0) {
        return Err(value_err(format!(
            "time_limit = {time_limit}: must be a positive number of seconds"
        )));
    }
    if max_iterations == 0 {
        return Err(value_err("max_iterations = 0: must be >= 1"));
    }
    Ok(Termination {
        max_iterations,
        time_limit_s: time_limit,
    })
}

fn path_array<'py, const D: usize>(
    py: Python<'py>,
    p: &Path<D>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    array(
        py,
        p.states.iter().flatten().copied().collect(),
        &[p.states.len(), D],
    )
}

fn arr<const D: usize>(v: &[f64]) -> [f64; D] {
    v.try_into().expect("checked against the scene's dof")
}

fn no_path(e: PlanError) -> PyErr {
    convert::AmbientError::new_err(format!("no path: {e}"))
}

/// A planner run on the scene's space, returning the flattened path.
type SolveFn<'a> = dyn Fn(&dyn Solve) -> Result<Vec<f64>, PlanError> + Sync + 'a;

/// Runs `planner` on the scene's space (the maze: padded walls, exact motion checks;
/// the arm: the batched sphere check every `ARM_MOTION_SPACING` rad).
fn solve(py: Python<'_>, scene: &SceneArg, planner: &SolveFn<'_>) -> PyResult<Vec<f64>> {
    match scene {
        SceneArg::Maze(maze, _) => py.allow_threads(|| {
            let b = maze.bounds();
            let checker = MazeValidity::new(maze);
            let si = SpaceInformation::new(BoxSpace::new(b.lower, b.upper), &checker, &checker);
            planner(&Space2(&si))
        }),
        SceneArg::Arm(arm, _) => py.allow_threads(|| {
            let v = ArmValidity::new(arm.checker(), ARM_MOTION_SPACING)
                .map_err(|e| PlanError::Backend(e.to_string()))?;
            let space = v
                .space::<7>()
                .map_err(|e| PlanError::Backend(e.to_string()))?;
            let si = SpaceInformation::new(space, &v, &v);
            planner(&Space7(&si))
        }),
    }
    .map_err(no_path)
}

/// A planner run on a space of either dimension, flattening the path.
trait Solve: Sync {
    fn rrt(
        &self,
        cfg: RrtConfig,
        s: &[f64],
        g: &[f64],
        t: &Termination,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<f64>, PlanError>;
    fn rrt_connect(
        &self,
        cfg: RrtConnectConfig,
        s: &[f64],
        g: &[f64],
        t: &Termination,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<f64>, PlanError>;
    fn simplify(
        &self,
        cfg: &SimplifyConfig,
        path: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<f64>, PlanError>;
}

struct Space2<'a, 'b>(&'a SpaceInformation<'b, 2>);
struct Space7<'a, 'b>(&'a SpaceInformation<'b, 7>);

macro_rules! impl_solve {
    ($t:ident, $d:literal) => {
        impl Solve for $t<'_, '_> {
            fn rrt(
                &self,
                cfg: RrtConfig,
                s: &[f64],
                g: &[f64],
                t: &Termination,
                rng: &mut ChaCha8Rng,
            ) -> Result<Vec<f64>, PlanError> {
                let p = Rrt::new(cfg).solve(self.0, arr::<$d>(s), arr::<$d>(g), t, rng)?;
                Ok(p.states.into_iter().flatten().collect())
            }
            fn rrt_connect(
                &self,
                cfg: RrtConnectConfig,
                s: &[f64],
                g: &[f64],
                t: &Termination,
                rng: &mut ChaCha8Rng,
            ) -> Result<Vec<f64>, PlanError> {
                let p = RrtConnect::new(cfg).solve(self.0, arr::<$d>(s), arr::<$d>(g), t, rng)?;
                Ok(p.states.into_iter().flatten().collect())
            }
            fn simplify(
                &self,
                cfg: &SimplifyConfig,
                path: &[f64],
                rng: &mut ChaCha8Rng,
            ) -> Result<Vec<f64>, PlanError> {
                let states: Vec<[f64; $d]> = path.chunks_exact($d).map(arr::<$d>).collect();
                let (short, _) = simplify(self.0, &Path { states }, cfg, rng);
                Ok(short.states.into_iter().flatten().collect())
            }
        }
    };
}
impl_solve!(Space2, 2);
impl_solve!(Space7, 7);

fn shaped<'py>(
    py: Python<'py>,
    flat: Vec<f64>,
    dof: usize,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let k = flat.len() / dof;
    array(py, flat, &[k, dof])
}

/// RRT (LaValle 1998) from `start` to `goal` in `scene` with seed `seed`; keyword
/// arguments are `RrtConfig` fields (`range`: longest edge, m or rad, 0 = 0.2 × the
/// space's extent; `goal_bias`). Raises `AmbientError` when no path is found within
/// `max_iterations` samples or `time_limit` seconds.
#[pyfunction]
#[pyo3(signature = (scene, start, goal, seed=0, max_iterations=1_000_000, time_limit=10.0, **config))]
#[allow(clippy::too_many_arguments)]
pub fn rrt<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    start: &Bound<'py, PyAny>,
    goal: &Bound<'py, PyAny>,
    seed: u64,
    max_iterations: usize,
    time_limit: f64,
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let scene = SceneArg::extract(scene)?;
    let (s, g) = query(&scene, start, goal)?;
    let cfg = convert::config(RrtConfig::default(), config, "RRT config")?;
    let t = termination(max_iterations, time_limit)?;
    let flat = solve(py, &scene, &|sp| {
        sp.rrt(cfg, &s, &g, &t, &mut ChaCha8Rng::seed_from_u64(seed))
    })?;
    shaped(py, flat, scene.dof())
}

/// RRTConnect (Kuffner & LaValle 2000); keyword arguments are `RrtConnectConfig`
/// fields (`range`, `direct_first`, `balance`, `dynamic_domain`, `sampler`: "uniform",
/// "halton" or "halton_shifted"). On an arm scene the defaults are VAMP's
/// (`RrtConnectConfig.arm`, uniform samples) and the planner is the one of `ambient
/// plan-classical`: the same seed gives the same path. `simplify=True` shortcuts it.
/// `max_iterations` caps the search; `None` is the scene's default: on an arm the cap
/// of `ambient generate` and `plan-classical` (`ARM_MAX_ITERATIONS`, 10⁷), on a maze
/// 10⁶.
#[pyfunction]
#[pyo3(signature = (scene, start, goal, seed=0, max_iterations=None, time_limit=10.0, simplify=false, **config))]
#[allow(clippy::too_many_arguments)]
pub fn rrt_connect<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    start: &Bound<'py, PyAny>,
    goal: &Bound<'py, PyAny>,
    seed: u64,
    max_iterations: Option<usize>,
    time_limit: f64,
    simplify: bool,
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let scene_arg = SceneArg::extract(scene)?;
    let (s, g) = query(&scene_arg, start, goal)?;
    let default_cap = match &scene_arg {
        SceneArg::Arm(..) => ARM_MAX_ITERATIONS,
        SceneArg::Maze(..) => Termination::default().max_iterations,
    };
    let t = termination(max_iterations.unwrap_or(default_cap), time_limit)?;
    match &scene_arg {
        SceneArg::Arm(arm, _) => {
            let cfg = ArmPlanConfig {
                planner: ArmPlannerKind::NativeRrtConnect,
                rrt_connect: convert::config(RrtConnectConfig::arm(), config, "RRTConnect config")?,
                simplify: simplify.then(SimplifyConfig::default),
                max_iterations: t.max_iterations,
                time_limit_s: t.time_limit_s,
                ..ArmPlanConfig::default()
            };
            let out = py
                .allow_threads(|| plan_arm(arm.checker(), &s, &g, &cfg, seed))
                .map_err(ambient_err)?;
            let path = out.path.map_err(no_path)?;
            path_array(py, &path)
        }
        SceneArg::Maze(..) => {
            let cfg = convert::config(RrtConnectConfig::default(), config, "RRTConnect config")?;
            let flat = solve(py, &scene_arg, &|sp| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let raw = sp.rrt_connect(cfg, &s, &g, &t, &mut rng)?;
                match simplify {
                    true => sp.simplify(&SimplifyConfig::default(), &raw, &mut rng),
                    false => Ok(raw),
                }
            })?;
            shaped(py, flat, 2)
        }
    }
}

/// Shortcuts a valid path `(K, dof)` (vertex reduction and random shortcuts, every
/// new motion checked); keyword arguments are `SimplifyConfig` fields
/// (`reduce_vertices`, `shortcut_attempts`, `max_failures_in_row`). The result is
/// never longer than the input.
#[pyfunction]
#[pyo3(signature = (scene, path, seed=0, **config))]
pub fn shortcut<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    path: &Bound<'py, PyAny>,
    seed: u64,
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let scene = SceneArg::extract(scene)?;
    let dof = scene.dof();
    let p: Floats = convert::plan(path, "path", dof)?;
    convert::finite(&p.data, "path")?;
    let cfg = convert::config(SimplifyConfig::default(), config, "simplify config")?;
    let flat = solve(py, &scene, &|sp| {
        sp.simplify(&cfg, &p.data, &mut ChaCha8Rng::seed_from_u64(seed))
    })?;
    shaped(py, flat, dof)
}

/// The arm's D_p pipeline for one query: RRTConnect, shortcutting, then the native
/// trajectory optimisation (minimum `∫‖q̇‖²` B-spline, certified collision-free).
/// Keyword arguments are `DpConfig` fields (`plan`, `trajopt` as dicts, `waypoints`).
/// Returns a dict with `status` (`solved`, `plan_failed`, `infeasible`,
/// `uncertified`, `qp_failed`), `path (waypoints, dof)` (rad, equally spaced in the
/// normalised time s ∈ [0, 1]; empty unless a trajectory was made), `objective`
/// (rad²), `control_points`, `min_sample_distance` (m), `iterations`, `cpu_s`, `plan_s`.
#[pyfunction]
#[pyo3(signature = (scene, start, goal, seed=0, **config))]
pub fn trajopt<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    start: &Bound<'py, PyAny>,
    goal: &Bound<'py, PyAny>,
    seed: u64,
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let scene_arg = SceneArg::extract(scene)?;
    let SceneArg::Arm(arm, _) = &scene_arg else {
        return Err(pyo3::exceptions::PyTypeError::new_err(
            "scene: trajectory optimisation runs on an ambient.ArmScene (the maze's D_p comes from Drake GCS)",
        ));
    };
    let (s, g) = query(&scene_arg, start, goal)?;
    let cfg = convert::config(DpConfig::default(), config, "trajopt config")?;
    cfg.trajopt
        .validate()
        .map_err(|e| value_err(e.to_string()))?;
    let record = py.allow_threads(|| solve_query(arm.checker(), &s, &g, &cfg, seed));
    let d = to_py(py, &record)?
        .into_bound(py)
        .downcast_into::<PyDict>()?;
    let dof = s.len();
    let n = record.path.len();
    d.set_item("path", array(py, record.path.concat(), &[n, dof])?)?;
    let k = record.control_points.len();
    d.set_item(
        "control_points",
        array(py, record.control_points.concat(), &[k, dof])?,
    )?;
    Ok(d)
}

/// The fastest times (s) of a piecewise-linear path `(K, dof)` under per-joint
/// velocity limits `v_max` (m/s or rad/s): each segment at the highest speed its
/// slowest joint allows; `times[0] = 0`.
#[pyfunction]
pub fn time_parameterize<'py>(
    py: Python<'py>,
    path: &Bound<'py, PyAny>,
    v_max: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let v = convert::floats(v_max, "v_max")?;
    if v.shape.len() != 1 || v.data.is_empty() {
        return Err(value_err(
            "v_max: expected a 1-D array, one limit per coordinate",
        ));
    }
    if let Some(x) = v.data.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        return Err(value_err(format!(
            "v_max: {x} is not a positive finite speed"
        )));
    }
    let dof = v.data.len();
    let p = convert::plan(path, "path", dof)?;
    convert::finite(&p.data, "path")?;
    let states: Vec<&[f64]> = p.data.chunks_exact(dof).collect();
    Ok(array1(py, fastest_times(&states, &v.data)))
}
