//! A Drake KinematicTrajectoryOptimization answer judged by our own checks: its ends
//! snapped to the query within a tolerance, the margin at the samples, dense
//! certification, and Drake's own success flag — what both the D_p pipeline and the
//! native-vs-Drake comparison count as a solve.

use super::bspline::{Bspline, BsplineBasis};
use super::native::{certify, min_sample_distance};
use crate::bridge::pool::Solved;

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

/// Judges a worker's answer to a
/// [`WorkerRequest::kto`](crate::bridge::protocol::WorkerRequest::kto) for `start → goal`
/// on the basis `basis` with the optimiser settings `t` (the margin, samples and
/// dense-check spacing the native optimiser is held to).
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
