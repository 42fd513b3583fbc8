//! Native trajectory optimisation against Drake's KinematicTrajectoryOptimization on
//! the same queries, the same initial curves and the same problem (B-spline, energy
//! matrix, samples, margin), every result certified by our own checks.

use ambient_scenes::arm::ArmScene;
use serde::{Deserialize, Serialize};

use super::bspline::{Bspline, BsplineBasis};
use super::native::{
    certify, initial_control_points, min_sample_distance, optimize, TrajOptStatus,
};
use super::pipeline::{DpConfig, DrakeWorkers};
use crate::arm_plan::plan_arm;
use crate::bridge::drake_arm::DrakeKtoConfig;
use crate::bridge::pool::Solved;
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

/// A Drake KTO answer judged by our own checks.
#[derive(Debug, Clone, PartialEq)]
pub struct DrakeJudgement {
    /// `solved` (the samples keep the margin, the dense certification passes and
    /// Drake reports success), `not_converged` (certified, but not successful by
    /// Drake's account), `uncertified`, `infeasible` (the samples violate the margin,
    /// or the end points are more than [`DRAKE_END_TOLERANCE`] from the query), or
    /// `solver_failed` (no curve of the right size).
    pub status: &'static str,
    /// Drake's own outcome (`success` / `not success`), or why the worker failed.
    pub result: String,
    /// The returned curve, whatever its status; `None` when the worker failed.
    pub spline: Option<Bspline>,
    /// Smallest signed distance at the constraint samples (m), with the curve.
    pub min_sample_distance: Option<f64>,
    /// Drake's solve time (s).
    pub cpu_s: f64,
}

/// Largest distance (rad, per joint) between Drake's end control points and the query
/// accepted as its equality constraint holding; within it the ends are snapped to the
/// query exactly, as the native optimiser keeps them.
pub const DRAKE_END_TOLERANCE: f64 = 1e-6;

/// Judges a worker's answer to a [`WorkerRequest::kto`] for `start → goal` on the basis
/// `basis` with the optimiser settings `t` (the margin, samples and dense-check spacing
/// the native optimiser is held to).
pub fn judge_drake(
    checker: &ambient_scenes::arm::ArmChecker,
    basis: &BsplineBasis,
    t: &super::native::TrajOptConfig,
    (start, goal): (&[f64], &[f64]),
    answer: Result<Solved, impl std::fmt::Display>,
) -> DrakeJudgement {
    let end_error = |path: &[Vec<f64>]| -> f64 {
        let gap = |a: &[f64], b: &[f64]| {
            if a.len() != b.len() {
                return f64::INFINITY;
            }
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        match (path.first(), path.last()) {
            (Some(a), Some(b)) => gap(a, start).max(gap(b, goal)),
            _ => f64::INFINITY,
        }
    };
    match answer {
        Ok(Solved {
            mut path,
            solve_time_s,
            checks,
            ..
        }) if path.len() == basis.len() && end_error(&path) <= DRAKE_END_TOLERANCE => {
            let last = path.len() - 1;
            path[0] = start.to_vec();
            path[last] = goal.to_vec();
            let spline = Bspline {
                basis: basis.clone(),
                control_points: path,
            };
            let min_d = min_sample_distance(checker, &spline, t.constraint_samples);
            let feasible = min_d >= t.margin - t.constraint_tolerance;
            let certified = feasible && certify(checker, &spline, t.check_spacing).0;
            // The worker reports Drake's success flag in `checks` (1 = success). A
            // certified iterate Drake did not converge on is not counted as a solve.
            let success = checks == 1;
            DrakeJudgement {
                status: match (certified, feasible, success) {
                    (true, _, true) => "solved",
                    (true, _, false) => "not_converged",
                    (false, true, _) => "uncertified",
                    (false, false, _) => "infeasible",
                },
                result: if success { "success" } else { "not success" }.into(),
                spline: Some(spline),
                min_sample_distance: Some(min_d),
                cpu_s: solve_time_s,
            }
        }
        // The right size but the ends off: an iterate that violates the boundary
        // constraints (IPOPT stopped at its time limit, say).
        Ok(other) if other.path.len() == basis.len() => DrakeJudgement {
            status: "infeasible",
            result: format!("ends {:.1e} rad from the query", end_error(&other.path)),
            spline: Some(Bspline {
                basis: basis.clone(),
                control_points: other.path,
            }),
            min_sample_distance: None,
            cpu_s: other.solve_time_s,
        },
        Ok(other) => DrakeJudgement {
            status: "solver_failed",
            result: format!(
                "{} control points back, expected {}",
                other.path.len(),
                basis.len()
            ),
            spline: None,
            min_sample_distance: None,
            cpu_s: other.solve_time_s,
        },
        Err(e) => DrakeJudgement {
            status: "solver_failed",
            result: e.to_string(),
            spline: None,
            min_sample_distance: None,
            cpu_s: 0.0,
        },
    }
}

fn status_name(s: TrajOptStatus) -> &'static str {
    match s {
        TrajOptStatus::Solved => "solved",
        TrajOptStatus::Infeasible => "infeasible",
        TrajOptStatus::Uncertified => "uncertified",
        TrajOptStatus::QpFailed => "qp_failed",
    }
}
