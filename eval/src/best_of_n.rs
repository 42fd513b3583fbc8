//! Best-of-N selection: of N candidate plans for one query, keep the one with the fewest
//! colliding checks; ties go to the smallest maximum penetration, then to the lowest
//! smoothness value. N = 1 is the plain planner.

use crate::success::PlanCheck;

/// Index of the candidate best-of-N keeps (the first of equals).
///
/// ```
/// use ambient_eval::{select_best, PlanCheck};
/// let c = |n, pen| PlanCheck { colliding_checks: n, max_penetration: pen,
///     start_error: 0.0, goal_error: 0.0, success: n == 0 };
/// assert_eq!(select_best(&[c(3, 0.1), c(1, 0.2), c(1, 0.05)], &[1.0, 2.0, 9.0]), 2);
/// ```
pub fn select_best(checks: &[PlanCheck], smoothness: &[f64]) -> usize {
    assert!(!checks.is_empty(), "best-of-N needs a candidate");
    assert_eq!(checks.len(), smoothness.len());
    let key = |i: usize| {
        (
            checks[i].colliding_checks,
            checks[i].max_penetration,
            smoothness[i],
        )
    };
    (1..checks.len()).fold(0, |best, i| {
        let (a, b) = (key(i), key(best));
        let better = a.0 < b.0
            || (a.0 == b.0 && a.1.total_cmp(&b.1).is_lt())
            || (a.0 == b.0 && a.1 == b.1 && a.2.total_cmp(&b.2).is_lt());
        if better {
            i
        } else {
            best
        }
    })
}

/// Every candidate's check and smoothness, and each query's pick.
#[derive(Debug, Clone, PartialEq)]
pub struct BestOfN {
    /// One per candidate, query-major.
    pub checks: Vec<PlanCheck>,
    /// One per candidate, query-major.
    pub smoothness: Vec<f64>,
    /// Per query, the index of its pick within its `n` candidates.
    pub selected: Vec<usize>,
}

impl BestOfN {
    /// The picked candidates' (check, smoothness), one per query.
    pub fn picked(&self) -> Vec<(PlanCheck, f64)> {
        let n = self.checks.len() / self.selected.len().max(1);
        self.selected
            .iter()
            .enumerate()
            .map(|(q, &k)| (self.checks[q * n + k], self.smoothness[q * n + k]))
            .collect()
    }
}

/// Best-of-`n` over query-major candidates (`n` consecutive plans per query):
/// `check(i, plan)` scores candidate `i` (on rayon's threads, collected in order, so the
/// result does not depend on the thread count), `smoothness(plan)` gives its
/// smoothness, and [`select_best`] picks within each query's group.
///
/// ```
/// use ambient_eval::best_of_n::best_of_groups;
/// use ambient_eval::PlanCheck;
/// // Two queries, two candidates each: a plan "collides" when its first value is negative.
/// let plans = vec![vec![-1.0f32, 0.0], vec![1.0, 5.0], vec![2.0, 2.0], vec![3.0, 3.5]];
/// let check = |_: usize, p: &[f32]| PlanCheck { colliding_checks: (p[0] < 0.0) as usize,
///     max_penetration: 0.0, start_error: 0.0, goal_error: 0.0, success: p[0] >= 0.0 };
/// let r = best_of_groups(&plans, 2, check, |p| (p[1] - p[0]).abs() as f64);
/// assert_eq!(r.selected, vec![1, 0]);
/// assert_eq!(r.picked()[1].1, 0.0);
/// ```
pub fn best_of_groups<P: AsRef<[f32]> + Sync>(
    plans: &[P],
    n: usize,
    check: impl Fn(usize, &[f32]) -> PlanCheck + Sync,
    mut smoothness: impl FnMut(&[f32]) -> f64,
) -> BestOfN {
    use rayon::prelude::*;
    assert!(
        n >= 1 && plans.len().is_multiple_of(n),
        "{} candidates in groups of {n}",
        plans.len()
    );
    let checks: Vec<PlanCheck> = plans
        .par_iter()
        .enumerate()
        .map(|(i, p)| check(i, p.as_ref()))
        .collect();
    let smoothness: Vec<f64> = plans.iter().map(|p| smoothness(p.as_ref())).collect();
    let selected = (0..plans.len() / n)
        .map(|q| select_best(&checks[q * n..(q + 1) * n], &smoothness[q * n..(q + 1) * n]))
        .collect();
    BestOfN {
        checks,
        smoothness,
        selected,
    }
}
