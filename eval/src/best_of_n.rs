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
