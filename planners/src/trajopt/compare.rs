//! Native trajectory optimisation against Drake's KinematicTrajectoryOptimization on
//! the same queries, the same initial curves and the same problem (B-spline, energy
//! matrix, samples, margin), every result certified by our own checks.

use ambient_scenes::arm::ArmScene;
use serde::{Deserialize, Serialize};

use super::bspline::{Bspline, BsplineBasis};
pub use super::drake_judge::{judge_drake, DrakeJudgement, DRAKE_END_TOLERANCE};
use super::native::{initial_control_points, optimize, TrajOptStatus};
use super::pipeline::{DpConfig, DrakeWorkers};
use crate::arm_plan::plan_arm;
use crate::bridge::drake_arm::DrakeKtoConfig;
use crate::bridge::protocol::WorkerRequest;
use crate::bridge::BridgeError;

/// One query solved both ways.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    /// Both optimisers' outcome by our checks: `solved` (samples keep the margin and
    /// the dense certification passes; for Drake, also its own success flag),
    /// `not_converged` (Drake: certified but not successful by its own account),
    /// `infeasible`, `uncertified`, `qp_failed`, `solver_failed` (Drake's worker
    /// failed), or `plan_failed` (no initial path).
    pub native_status: String,
    pub drake_status: String,
    /// Drake's own `SolutionResult`.
    pub drake_result: String,
    /// `∫₀¹ ‖q̇‖² ds` (rad²).
    pub native_objective: Option<f64>,
    pub drake_objective: Option<f64>,
    /// CPU seconds of each optimisation.
    pub native_cpu_s: f64,
    pub drake_cpu_s: f64,
}

/// Runs both optimisers on `queries` (start, goal pairs in `scene`); Drake in
/// `workers`' processes so that a solver abort fails one query, not the run
/// (each solve is timed in its own process, so its CPU seconds do not depend on the
/// count while the cores are not oversubscribed). `progress(done)` after each native
/// optimisation (the Drake answers come back together at the end).
pub fn compare_on_queries(
    scene: &ArmScene,
    queries: &[(Vec<f64>, Vec<f64>)],
    config: &DpConfig,
    drake: &DrakeKtoConfig,
    seed: u64,
    workers: &DrakeWorkers,
    mut progress: impl FnMut(usize),
) -> Result<Vec<CompareRow>, BridgeError> {
    let t = &config.trajopt;
    t.validate()
        .map_err(|e| BridgeError::Python(e.to_string()))?;
    let basis = BsplineBasis::new(t.order, t.control_points);
    let checker = scene.checker();
    let robot = checker.robot();
    // Initial curves first (native, fast), then Drake on all of them in its worker.
    let mut rows = Vec::with_capacity(queries.len());
    let mut guesses = Vec::with_capacity(queries.len());
    for (k, (start, goal)) in queries.iter().enumerate() {
        let planned = plan_arm(checker, start, goal, &config.plan, seed + k as u64)
            .ok()
            .and_then(|o| o.path.ok());
        let Some(path) = planned else {
            rows.push(CompareRow {
                native_status: "plan_failed".into(),
                drake_status: "plan_failed".into(),
                drake_result: String::new(),
                native_objective: None,
                drake_objective: None,
                native_cpu_s: 0.0,
                drake_cpu_s: 0.0,
            });
            guesses.push(None);
            progress(k + 1);
            continue;
        };
        let states: Vec<Vec<f64>> = path.states.iter().map(|q| q.to_vec()).collect();
        let r = optimize(checker, &states, t).map_err(|e| BridgeError::Python(e.to_string()))?;
        rows.push(CompareRow {
            native_status: status_name(r.status).into(),
            drake_status: String::new(),
            drake_result: String::new(),
            native_objective: Some(r.objective),
            drake_objective: None,
            native_cpu_s: r.cpu_s,
            drake_cpu_s: 0.0,
        });
        guesses.push(Some(initial_control_points(
            &basis,
            &states,
            robot.lower(),
            robot.upper(),
        )));
        progress(k + 1);
    }
    let pool = workers.kto_pool(scene, drake, t);
    let jobs: Vec<(usize, WorkerRequest)> = guesses
        .iter()
        .enumerate()
        .filter_map(|(k, g)| g.clone().map(|g| (k, WorkerRequest::kto(k as u64, g))))
        .collect();
    let requests: Vec<WorkerRequest> = jobs.iter().map(|(_, r)| r.clone()).collect();
    let answers = pool.run(&requests, &|| {})?;
    for ((k, _), answer) in jobs.iter().zip(answers) {
        let row = &mut rows[*k];
        let (start, goal) = &queries[*k];
        let judged = judge_drake(scene.checker(), &basis, t, (start, goal), answer);
        row.drake_status = judged.status.into();
        row.drake_result = judged.result;
        row.drake_objective = judged.spline.as_ref().map(Bspline::energy);
        row.drake_cpu_s = judged.cpu_s;
    }
    Ok(rows)
}

fn status_name(s: TrajOptStatus) -> &'static str {
    match s {
        TrajOptStatus::Solved => "solved",
        TrajOptStatus::Infeasible => "infeasible",
        TrajOptStatus::Uncertified => "uncertified",
        TrajOptStatus::QpFailed => "qp_failed",
    }
}
