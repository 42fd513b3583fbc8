//! The evaluation's metrics on numpy plans: success (penetration threshold and
//! endpoint tolerances), smoothness (mean squared acceleration of a cubic spline),
//! best-of-N selection and the summary with its intervals — the functions `ambient
//! eval` uses.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use ambient_eval::best_of_n::best_of_groups;
use ambient_eval::environment::{EnvQuery, Environment};
use ambient_eval::{select_best, summarize, PlanCheck, Smoothness, SuccessCriteria};

use crate::convert::{self, array, to_py, value_err, vector};
use crate::scenes::SceneArg;

/// The scene's default criteria (the paper's) with the given overrides.
pub fn criteria(
    env: &dyn Environment,
    penetration: Option<f64>,
    goal_tolerance: Option<f64>,
) -> PyResult<SuccessCriteria> {
    env.default_criteria()
        .with_overrides(
            penetration,
            goal_tolerance,
            ["penetration =", "goal_tolerance ="],
        )
        .map_err(value_err)
}

fn check_dict<'py>(py: Python<'py>, c: &PlanCheck) -> PyResult<Bound<'py, PyDict>> {
    Ok(to_py(py, c)?.into_bound(py).downcast_into::<PyDict>()?)
}

/// Checks one plan `(H, dof)` for the query `start → goal` in `scene`: every waypoint
/// and every segment between them (the maze exactly, the arm certified), against the
/// paper's criteria (maze: no penetration, ends within 0.15 m; arm: 2 cm of
/// penetration, ends within 0.2 rad) or the overrides. Returns a dict:
/// `success`, `colliding_checks`, `max_penetration` (m), `start_error`, `goal_error`.
#[pyfunction]
#[pyo3(signature = (scene, plan, start, goal, penetration=None, goal_tolerance=None))]
pub fn check_plan<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    plan: &Bound<'py, PyAny>,
    start: &Bound<'py, PyAny>,
    goal: &Bound<'py, PyAny>,
    penetration: Option<f64>,
    goal_tolerance: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let scene = SceneArg::extract(scene)?;
    let env = scene.env();
    let dof = env.dof();
    let p = convert::plan(plan, "plan", dof)?;
    let query = EnvQuery {
        start: vector(start, "start", dof, env.unit())?,
        goal: vector(goal, "goal", dof, env.unit())?,
    };
    let crit = criteria(env, penetration, goal_tolerance)?;
    let plan32: Vec<f32> = p.data.iter().map(|&v| v as f32).collect();
    let c = py.allow_threads(|| env.check_plan(&plan32, &query, &crit));
    check_dict(py, &c)
}

/// Smoothness of a plan `(H, dof)` spread over a normalised duration of 1 s: the mean
/// squared acceleration of its not-a-knot cubic spline (the paper's smoothness; lower
/// is smoother).
#[pyfunction]
pub fn smoothness(plan: &Bound<'_, PyAny>) -> PyResult<f64> {
    let f = convert::floats(plan, "plan")?;
    let [h, dof] = f.shape[..] else {
        return Err(value_err(format!(
            "plan: {} dimensions but a plan is (H, dof)",
            f.shape.len()
        )));
    };
    if h < 2 || dof == 0 {
        return Err(value_err(format!(
            "plan: shape ({h}, {dof}) but a plan has H >= 2 waypoints of dof >= 1"
        )));
    }
    convert::finite(&f.data, "plan")?;
    Ok(Smoothness::new(h).of_plan(&f.data, dof))
}

/// Evaluates candidate plans `(Q, N, H, dof)` for queries `starts`, `goals` `(Q,
/// dof)`: checks every candidate, keeps the best of each query's N (fewest colliding
/// checks, then least penetration, then smoothest) and summarises. Returns a dict:
/// `selected (Q,)`, `success (Q,)`, `max_penetration (Q,)`, `smoothness (Q,)` of the
/// kept plans, `metrics` (success rate with its 95 % Clopper–Pearson interval,
/// smoothness mean ± s.e. over successes and over all, …) and `candidate_metrics`.
#[pyfunction]
#[pyo3(signature = (scene, plans, starts, goals, penetration=None, goal_tolerance=None))]
pub fn evaluate<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    plans: &Bound<'py, PyAny>,
    starts: &Bound<'py, PyAny>,
    goals: &Bound<'py, PyAny>,
    penetration: Option<f64>,
    goal_tolerance: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let scene = SceneArg::extract(scene)?;
    let env = scene.env();
    let dof = env.dof();
    let p = convert::floats(plans, "plans")?;
    let [q, n, h, d] = p.shape[..] else {
        return Err(value_err(format!(
            "plans: {} dimensions but candidates are (Q, N, H, {dof})",
            p.shape.len()
        )));
    };
    if d != dof || h < 2 || q == 0 || n == 0 {
        return Err(value_err(format!(
            "plans: shape ({q}, {n}, {h}, {d}) but candidates are (Q >= 1, N >= 1, H >= 2, {dof})"
        )));
    }
    let s = convert::floats(starts, "starts")?;
    let g = convert::floats(goals, "goals")?;
    for (name, a) in [("starts", &s), ("goals", &g)] {
        if a.shape != [q, dof] {
            return Err(value_err(format!(
                "{name}: shape {:?} but the plans hold {q} queries of dof {dof}: expected ({q}, {dof})",
                a.shape
            )));
        }
        convert::finite(&a.data, name)?;
    }
    let crit = criteria(env, penetration, goal_tolerance)?;
    let queries: Vec<EnvQuery> = (0..q)
        .map(|i| EnvQuery {
            start: s.row(i, dof).to_vec(),
            goal: g.row(i, dof).to_vec(),
        })
        .collect();
    let plan32: Vec<f32> = p.data.iter().map(|&v| v as f32).collect();
    let smooth = Smoothness::new(h);
    let scored = py.allow_threads(|| {
        let plans: Vec<&[f32]> = plan32.chunks_exact(h * dof).collect();
        best_of_groups(
            &plans,
            n,
            |k, plan| env.check_plan(plan, &queries[k / n], &crit),
            |plan| smooth.of_plan(plan, dof),
        )
    });
    let (checks, values) = (&scored.checks, &scored.smoothness);
    let selected: Vec<usize> = scored
        .selected
        .iter()
        .enumerate()
        .map(|(i, &k)| k + i * n)
        .collect();
    let (sc, sv): (Vec<PlanCheck>, Vec<f64>) =
        selected.iter().map(|&k| (checks[k], values[k])).unzip();
    let out = PyDict::new(py);
    let within: Vec<i64> = selected.iter().map(|&k| (k % n) as i64).collect();
    out.set_item("selected", array(py, within, &[q])?)?;
    out.set_item(
        "success",
        array(py, sc.iter().map(|c| c.success).collect(), &[q])?,
    )?;
    out.set_item(
        "max_penetration",
        array(py, sc.iter().map(|c| c.max_penetration).collect(), &[q])?,
    )?;
    out.set_item("smoothness", array(py, sv.clone(), &[q])?)?;
    out.set_item("metrics", to_py(py, &summarize(&sc, &sv))?)?;
    out.set_item("candidate_metrics", to_py(py, &summarize(checks, values))?)?;
    out.set_item("criteria", to_py(py, &crit)?)?;
    Ok(out)
}

/// Index of the plan best-of-N keeps from per-candidate checks (dicts as
/// `check_plan` returns) and smoothness values: fewest colliding checks, then least
/// penetration, then smoothest; the first of equals.
#[pyfunction]
pub fn best_of_n(checks: Vec<Bound<'_, PyDict>>, smoothness: Vec<f64>) -> PyResult<usize> {
    if checks.is_empty() || checks.len() != smoothness.len() {
        return Err(value_err(format!(
            "{} checks and {} smoothness values: need the same number, at least 1",
            checks.len(),
            smoothness.len()
        )));
    }
    let mut parsed = Vec::with_capacity(checks.len());
    for (i, c) in checks.iter().enumerate() {
        let get = |k: &str| -> PyResult<Bound<'_, PyAny>> {
            c.get_item(k)?.ok_or_else(|| {
                value_err(format!("checks[{i}]: no `{k}` (pass check_plan's dicts)"))
            })
        };
        parsed.push(PlanCheck {
            colliding_checks: get("colliding_checks")?.extract()?,
            max_penetration: get("max_penetration")?.extract()?,
            start_error: get("start_error")?.extract()?,
            goal_error: get("goal_error")?.extract()?,
            success: get("success")?.extract()?,
        });
    }
    Ok(select_best(&parsed, &smoothness))
}

/// The 95 % Clopper–Pearson interval `(low, high)` of a success rate of
/// `successes` in `n` trials, as every evaluation reports it.
#[pyfunction]
pub fn success_interval(successes: u64, n: u64) -> PyResult<(f64, f64)> {
    if n == 0 || successes > n {
        return Err(value_err(format!(
            "{successes} successes of {n}: need 0 <= successes <= n and n >= 1"
        )));
    }
    let i = ambient_eval::clopper_pearson(successes, n, ambient_eval::CONFIDENCE);
    Ok((i.lower, i.upper))
}
