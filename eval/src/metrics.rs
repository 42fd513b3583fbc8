//! The figures of one evaluation: success rate with its interval, and smoothness over
//! the successful plans and over all of them.

use serde::{Deserialize, Serialize};

use crate::interval::{clopper_pearson, mean_se, Interval, MeanSe};
use crate::success::PlanCheck;

/// Confidence level of every reported interval.
pub const CONFIDENCE: f64 = 0.95;

/// Aggregate figures over a set of evaluated plans (one per query).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Plans evaluated.
    pub count: usize,
    pub successes: usize,
    pub success_rate: f64,
    /// 95 % Clopper–Pearson interval of the success rate.
    pub success_ci: Interval,
    /// Smoothness (mean squared acceleration, T = 1 s) over successful plans, as the
    /// paper reports it; `None` when none succeeded.
    pub smoothness: Option<MeanSe>,
    /// Smoothness over all plans.
    pub smoothness_all: Option<MeanSe>,
    /// Share of plans with no colliding check (whatever their end errors).
    pub collision_free_rate: f64,
    /// Mean distance (m) of the last waypoint from the goal.
    pub goal_error: Option<MeanSe>,
    /// Mean distance (m) of the first waypoint from the start.
    pub start_error: Option<MeanSe>,
}

/// Summarises `checks` with their plans' `smoothness` values (same order).
///
/// ```
/// use ambient_eval::{summarize, PlanCheck};
/// let c = |ok| PlanCheck { colliding_checks: if ok { 0 } else { 2 }, max_penetration: 0.0,
///     start_error: 0.0, goal_error: 0.0, success: ok };
/// let m = summarize(&[c(true), c(false)], &[1.0, 5.0]);
/// assert_eq!(m.success_rate, 0.5);
/// assert_eq!(m.smoothness.unwrap().mean, 1.0);
/// assert_eq!(m.smoothness_all.unwrap().mean, 3.0);
/// ```
pub fn summarize(checks: &[PlanCheck], smoothness: &[f64]) -> Metrics {
    assert_eq!(checks.len(), smoothness.len());
    assert!(!checks.is_empty(), "nothing to summarise");
    let successes = checks.iter().filter(|c| c.success).count();
    let ok: Vec<f64> = checks
        .iter()
        .zip(smoothness)
        .filter(|(c, _)| c.success)
        .map(|(_, s)| *s)
        .collect();
    let n = checks.len();
    let field = |f: fn(&PlanCheck) -> f64| mean_se(&checks.iter().map(f).collect::<Vec<_>>());
    Metrics {
        count: n,
        successes,
        success_rate: successes as f64 / n as f64,
        success_ci: clopper_pearson(successes as u64, n as u64, CONFIDENCE),
        smoothness: mean_se(&ok),
        smoothness_all: mean_se(smoothness),
        collision_free_rate: checks.iter().filter(|c| c.colliding_checks == 0).count() as f64
            / n as f64,
        goal_error: field(|c| c.goal_error),
        start_error: field(|c| c.start_error),
    }
}
