//! Best-of-N selection: of N candidate plans for one query, keep the one with the fewest
//! colliding checks; ties go to the smallest maximum penetration, then to the lowest
//! smoothness value, then to the earlier candidate. N = 1 is the plain planner.
//!
//! Two ways to get there: [`best_of_groups`] checks every candidate (what an evaluation
//! needs, since it reports all of them), and [`pick_best`] checks only as many as it takes
//! to prove which one wins (what a planner needs), from a cheap lower bound of each
//! candidate's check ([`CheckBound`]).

use std::cmp::Ordering;

pub use crate::success::CheckBound;
use crate::success::PlanCheck;

/// Best-of-N's order: fewer colliding checks, then less maximum penetration, then a lower
/// smoothness value, then the earlier index (floats in their total order, so NaN ranks
/// last and the order is total).
fn rank(a: (usize, f64, f64, usize), b: (usize, f64, f64, usize)) -> Ordering {
    a.0.cmp(&b.0)
        .then(a.1.total_cmp(&b.1))
        .then(a.2.total_cmp(&b.2))
        .then(a.3.cmp(&b.3))
}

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
            i,
        )
    };
    (1..checks.len()).fold(0, |best, i| {
        if rank(key(i), key(best)).is_lt() {
            i
        } else {
            best
        }
    })
}

/// The candidate [`pick_best`] keeps, how much checking it took, and what it knew of
/// every candidate (the evidence that the pick wins: every candidate not fully checked
/// has a bound that ranks after the pick).
#[derive(Debug, Clone, PartialEq)]
pub struct Pick {
    /// Index of the kept candidate: the one [`select_best`] keeps over all full checks.
    pub index: usize,
    /// Its full check.
    pub check: PlanCheck,
    /// Its smoothness value.
    pub smoothness: f64,
    /// How many candidates were fully checked (1 to N).
    pub checked: usize,
    /// Every candidate's lower bound, in candidate order.
    pub bounds: Vec<CheckBound>,
    /// Every candidate's full check where one was made (`checked` of them), else `None`.
    pub checks: Vec<Option<PlanCheck>>,
    /// Every candidate's smoothness value.
    pub smoothness_of: Vec<f64>,
}

/// Best-of-N for one query, checking as few candidates as it can: every candidate gets
/// the cheap `bound` and its `smoothness`; then candidates are fully `check`ed in the
/// order of their bounds, `batch` at a time on rayon's threads, until the best full check
/// so far ranks before the next bound. Every unchecked candidate then ranks after the
/// kept one, so the pick is exactly [`select_best`]'s over all full checks — provided
/// `bound` is a true lower bound ([`CheckBound::holds_for`]; checked in debug builds).
/// The pick does not depend on `batch` or the thread count; only `checked` does.
///
/// Costs: N bounds and N smoothness values, plus `checked` full checks — 1 when the
/// smoothest candidate with a clean bound is clean, up to N when bounds are loose.
///
/// ```
/// use ambient_eval::best_of_n::{pick_best, CheckBound};
/// use ambient_eval::PlanCheck;
/// // A plan "collides" once per negative value; the bound sees only the first value.
/// let check = |p: &[f32]| {
///     let n = p.iter().filter(|&&v| v < 0.0).count();
///     PlanCheck { colliding_checks: n, max_penetration: 0.0, start_error: 0.0,
///         goal_error: 0.0, success: n == 0 }
/// };
/// let bound = |p: &[f32]| CheckBound { colliding_checks: (p[0] < 0.0) as usize,
///     max_penetration: 0.0 };
/// let plans = vec![vec![-1.0f32, -1.0], vec![1.0, -1.0], vec![2.0, 2.0], vec![3.0, 3.5]];
/// let pick = pick_best(&plans, bound, check, |p| (p[1] - p[0]).abs() as f64, 1);
/// assert_eq!((pick.index, pick.check.colliding_checks), (2, 0));
/// assert!(pick.checked < plans.len()); // plan 0's bound already ranks it after plan 2
/// ```
pub fn pick_best<P: AsRef<[f32]> + Sync>(
    plans: &[P],
    bound: impl Fn(&[f32]) -> CheckBound + Sync,
    check: impl Fn(&[f32]) -> PlanCheck + Sync,
    mut smoothness: impl FnMut(&[f32]) -> f64,
    batch: usize,
) -> Pick {
    use rayon::prelude::*;
    assert!(!plans.is_empty(), "best-of-N needs a candidate");
    let batch = batch.max(1);
    let bounds: Vec<CheckBound> = plans.par_iter().map(|p| bound(p.as_ref())).collect();
    let smooth: Vec<f64> = plans.iter().map(|p| smoothness(p.as_ref())).collect();
    let lower = |i: usize| {
        (
            bounds[i].colliding_checks,
            bounds[i].max_penetration,
            smooth[i],
            i,
        )
    };
    let mut order: Vec<usize> = (0..plans.len()).collect();
    order.sort_by(|&a, &b| rank(lower(a), lower(b)));
    let mut best: Option<(usize, PlanCheck)> = None;
    let mut full: Vec<Option<PlanCheck>> = vec![None; plans.len()];
    let exact = |i: usize, c: &PlanCheck| (c.colliding_checks, c.max_penetration, smooth[i], i);
    let (mut next, mut checked) = (0, 0);
    while next < order.len() {
        // Candidates from `next` on whose bound does not already rank after the best.
        let open = order[next..(next + batch).min(order.len())]
            .iter()
            .take_while(|&&i| match &best {
                Some((b, c)) => rank(lower(i), exact(*b, c)).is_lt(),
                None => true,
            })
            .count();
        if open == 0 {
            break;
        }
        let round = &order[next..next + open];
        let checks: Vec<PlanCheck> = round
            .par_iter()
            .map(|&i| check(plans[i].as_ref()))
            .collect();
        for (&i, c) in round.iter().zip(checks) {
            full[i] = Some(c);
            debug_assert!(
                bounds[i].holds_for(&c),
                "candidate {i}: bound {:?} exceeds its check {c:?}",
                bounds[i]
            );
            if best
                .as_ref()
                .is_none_or(|(b, bc)| rank(exact(i, &c), exact(*b, bc)).is_lt())
            {
                best = Some((i, c));
            }
        }
        next += open;
        checked += open;
    }
    let (index, check) = best.expect("at least one candidate is checked");
    Pick {
        index,
        check,
        smoothness: smooth[index],
        checked,
        bounds,
        checks: full,
        smoothness_of: smooth,
    }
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
