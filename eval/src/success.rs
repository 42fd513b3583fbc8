//! Success of one predicted plan: collision-free up to a penetration threshold, and
//! starting and ending where the query asks.

use ambient_scenes::arm::{ArmChecker, BatchChecker};

use ambient_scenes::Maze;
use serde::{Deserialize, Serialize};

/// When a plan counts as a success; defaults are the paper's maze values, [`SuccessCriteria::arm`]
/// the arm's. Tolerances are in the plan's units: m for the maze, rad for the arm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuccessCriteria {
    /// Largest allowed penetration (m) into the unpadded walls (or outside the bounds):
    /// 0 for the maze, 0.02 for the arm.
    pub penetration_threshold: f64,
    /// Largest allowed distance (m; rad for the arm) of the first waypoint from the
    /// query's start.
    pub start_tolerance: f64,
    /// Largest allowed distance (m; rad for the arm) of the last waypoint from the goal
    /// (the goal ball).
    pub goal_tolerance: f64,
}

impl SuccessCriteria {
    /// These criteria with a user's overrides: `penetration` replaces the threshold (m),
    /// `tolerance` both endpoint tolerances (m or rad). `names` name the two in the
    /// error (`["--penetration", "--goal-tolerance"]` for the CLI).
    ///
    /// ```
    /// use ambient_eval::SuccessCriteria;
    /// let c = SuccessCriteria::arm().with_overrides(Some(0.01), None, ["p", "t"]).unwrap();
    /// assert_eq!((c.penetration_threshold, c.goal_tolerance), (0.01, 0.2));
    /// let e = SuccessCriteria::arm().with_overrides(None, Some(-1.0), ["p", "t"]).unwrap_err();
    /// assert_eq!(e, "t -1: must be a finite distance ≥ 0");
    /// ```
    pub fn with_overrides(
        mut self,
        penetration: Option<f64>,
        tolerance: Option<f64>,
        names: [&str; 2],
    ) -> Result<Self, String> {
        if let Some(t) = tolerance {
            if !(t.is_finite() && t >= 0.0) {
                return Err(format!("{} {t}: must be a finite distance ≥ 0", names[1]));
            }
            self.start_tolerance = t;
            self.goal_tolerance = t;
        }
        if let Some(p) = penetration {
            if !(p.is_finite() && p >= 0.0) {
                return Err(format!("{} {p}: must be a finite depth ≥ 0 (m)", names[0]));
            }
            self.penetration_threshold = p;
        }
        Ok(self)
    }

    /// The paper's arm criteria: 2 cm of penetration allowed, both ends within 0.2 rad.
    pub fn arm() -> Self {
        Self {
            penetration_threshold: 0.02,
            start_tolerance: 0.2,
            goal_tolerance: 0.2,
        }
    }
}

impl Default for SuccessCriteria {
    fn default() -> Self {
        Self {
            penetration_threshold: 0.0,
            start_tolerance: 0.15,
            goal_tolerance: 0.15,
        }
    }
}

/// What checking one plan found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanCheck {
    /// Waypoints plus segments whose penetration exceeds the threshold (of 2H − 1).
    pub colliding_checks: usize,
    /// The largest penetration (m) of any point of the plan (waypoints and segments).
    pub max_penetration: f64,
    /// Distance (m) of the first waypoint from the start.
    pub start_error: f64,
    /// Distance (m) of the last waypoint from the goal.
    pub goal_error: f64,
    /// Collision-free and both ends within tolerance.
    pub success: bool,
}

/// A lower bound of a candidate's [`PlanCheck`] in best-of-N's order, from a test cheaper
/// than the full check: the candidate has at least `colliding_checks` colliding checks
/// and a maximum penetration (m) of at least `max_penetration`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckBound {
    pub colliding_checks: usize,
    pub max_penetration: f64,
}

impl CheckBound {
    /// The bound that knows nothing: every check counts at least 0 collisions and a
    /// maximum penetration of at least 0 m (a check's `max_penetration` is never below 0).
    pub const NONE: Self = Self {
        colliding_checks: 0,
        max_penetration: 0.0,
    };

    /// Whether `check` satisfies this bound.
    pub fn holds_for(&self, check: &PlanCheck) -> bool {
        check.colliding_checks >= self.colliding_checks
            && check.max_penetration >= self.max_penetration
    }
}

/// Checks a row-major `[H, 2]` maze plan for the query (`start`, `goal`).
///
/// Every waypoint and every straight segment between consecutive waypoints is tested
/// exactly ([`Maze::segment_max_violation`]); nothing is sampled.
///
/// ```
/// use ambient_eval::{check_maze_plan, SuccessCriteria};
/// use ambient_scenes::Maze;
/// let maze = Maze::default_maze();
/// let plan = [0.5, 0.5, 0.5, 0.6]; // a short move inside the first cell
/// let c = check_maze_plan(&maze, &plan, [0.5, 0.5], [0.5, 0.6], &SuccessCriteria::default());
/// assert!(c.success && c.colliding_checks == 0);
/// ```
pub fn check_maze_plan<T: Copy + Into<f64>>(
    maze: &Maze,
    plan: &[T],
    start: [f64; 2],
    goal: [f64; 2],
    criteria: &SuccessCriteria,
) -> PlanCheck {
    assert!(
        plan.len() >= 2 && plan.len().is_multiple_of(2),
        "a maze plan is [H, 2]"
    );
    let point = |k: usize| [plan[2 * k].into(), plan[2 * k + 1].into()];
    let h = plan.len() / 2;
    let threshold = criteria.penetration_threshold;
    let mut colliding = 0;
    let mut max_pen: f64 = 0.0;
    for k in 0..h {
        let v = maze.violation(point(k));
        colliding += (v > threshold) as usize;
        max_pen = max_pen.max(v);
        if k + 1 < h {
            let v = maze.segment_max_violation(point(k), point(k + 1));
            colliding += (v > threshold) as usize;
            max_pen = max_pen.max(v);
        }
    }
    let dist = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
    let start_error = dist(point(0), start);
    let goal_error = dist(point(h - 1), goal);
    PlanCheck {
        colliding_checks: colliding,
        max_penetration: max_pen,
        start_error,
        goal_error,
        success: colliding == 0
            && start_error <= criteria.start_tolerance
            && goal_error <= criteria.goal_tolerance,
    }
}

/// Panics unless `len` values are an `[H, dof]` arm plan with H ≥ 2 (a caller's bug,
/// not user input: plans come from the planner's own tensors).
fn assert_arm_plan_shape(len: usize, dof: usize) {
    assert!(
        dof > 0 && len >= 2 * dof && len.is_multiple_of(dof),
        "an arm plan is [H, dof] with H ≥ 2"
    );
}

/// Interior configurations per segment that [`bound_arm_plan`] tests when the
/// environment bounds a plan ([`crate::environment::ArmEnvironment`]). Each costs one
/// signed distance per segment (the bound costs `H + (H − 1)·m` distances against the
/// certified check's hundreds per segment of a long jump); more samples tighten the bound
/// for plans that collide between their waypoints, so fewer candidates are certified.
/// 3 certified the fewest candidates in the least time on the arm sweep's checkpoints
/// (docs/notebook/benchmark-history.md, "Best-of-100 latency of the arm planner, before
/// the 16-waypoint students").
pub const ARM_BOUND_SEGMENT_SAMPLES: usize = 3;

/// How far (m) below the threshold the deepest penetration an interior sample could
/// have must stay for [`bound_arm_plan`] to skip it: rounding in the rate bound is far
/// smaller, so a skipped sample is one the signed distance would not have found deep.
const BOUND_SKIP_SLACK: f64 = 1e-9;

/// A lower bound of [`check_arm_plan`]'s figures from a few configurations per segment
/// instead of the certified walk along it: each waypoint deeper than the threshold is one
/// colliding check, and a segment is one when either end or any of its
/// `segment_samples` evenly spaced interior configurations is deeper than the threshold
/// (the walk visits both ends exactly and cannot step over a configuration that deep);
/// the maximum penetration is at least the deepest waypoint's. Best-of-N planning
/// ([`crate::best_of_n::pick_best`]) uses it to certify only the candidates that can
/// still win.
///
/// ```
/// use ambient_eval::{bound_arm_plan, check_arm_plan, SuccessCriteria};
/// use ambient_scenes::arm::{ArmScene, PANDA_HOME};
/// let scene = ArmScene::default_shelf();
/// let mut goal = PANDA_HOME.to_vec();
/// goal[0] += 0.1;
/// let plan: Vec<f64> = PANDA_HOME.iter().chain(&goal).copied().collect();
/// let crit = SuccessCriteria::arm();
/// let b = bound_arm_plan(scene.checker(), &plan, PANDA_HOME.len(), &crit, 1);
/// assert!(b.holds_for(&check_arm_plan(scene.checker(), &plan, &PANDA_HOME, &goal, &crit)));
/// ```
pub fn bound_arm_plan<T: Copy + Into<f64>>(
    checker: &ArmChecker,
    plan: &[T],
    dof: usize,
    criteria: &SuccessCriteria,
    segment_samples: usize,
) -> CheckBound {
    assert_arm_plan_shape(plan.len(), dof);
    let threshold = criteria.penetration_threshold;
    let depth = |q: &[f64]| {
        let d = checker.signed_distance(q);
        if d.is_nan() {
            f64::INFINITY
        } else {
            -d
        }
    };
    // No sphere point moves faster than Σ_j R_j |Δq_j| per unit of a segment's
    // parameter, so the signed distance changes by at most twice that (two spheres of a
    // self-collision pair may approach each other): an interior sample whose distance
    // that rate already keeps above −threshold from both ends cannot be deep, and is
    // skipped without changing the bound.
    let speed = checker.robot().sphere_speed_bounds();
    let (mut colliding, mut max_pen) = (0usize, 0.0f64);
    let (mut previous, mut previous_pen) = (Vec::new(), f64::INFINITY);
    let mut between = vec![0.0; dof];
    for waypoint in plan.chunks_exact(dof) {
        let q: Vec<f64> = waypoint.iter().map(|&v| v.into()).collect();
        let pen = depth(&q);
        let deep = pen > threshold;
        colliding += deep as usize;
        max_pen = max_pen.max(pen);
        if !previous.is_empty() {
            let rate: f64 = 2.0
                * speed
                    .iter()
                    .zip(previous.iter().zip(&q))
                    .map(|(r, (a, b)): (&f64, (&f64, &f64))| r * (b - a).abs())
                    .sum::<f64>();
            // Interior samples only matter when neither end already marks the segment.
            let segment_deep = deep
                || previous_pen > threshold
                || (1..=segment_samples).any(|j| {
                    let t = j as f64 / (segment_samples + 1) as f64;
                    let deepest_possible = (previous_pen + rate * t).min(pen + rate * (1.0 - t));
                    if deepest_possible <= threshold - BOUND_SKIP_SLACK {
                        return false;
                    }
                    for ((x, a), b) in between.iter_mut().zip(&previous).zip(&q) {
                        *x = a + t * (b - a);
                    }
                    depth(&between) > threshold
                });
            colliding += segment_deep as usize;
        }
        (previous, previous_pen) = (q, pen);
    }
    CheckBound {
        colliding_checks: colliding,
        max_penetration: max_pen,
    }
}

/// Margin (m) [`bound_arm_plan_batched`] keeps from the batched kernel's f32 depths: 60×
/// the largest difference from the f64 signed distance measured over 4,000 random
/// configurations among all four primitive kinds (1.7e-7 m, `scenes/tests/arm.rs`), so
/// a depth that clears the threshold by this much is deeper in f64 too.
pub const ARM_BATCHED_DEPTH_SLACK: f64 = 1e-5;

/// [`bound_arm_plan`] on the batched f32 kernel ([`BatchChecker::penetration_many`]):
/// the same configurations (every waypoint, `segment_samples` evenly spaced ones inside
/// each segment whose ends are not already too deep), eight at a time in SIMD lanes
/// instead of one f64 signed distance each. Still a true lower bound of
/// [`check_arm_plan`]: a configuration counts as too deep only when its f32 depth clears
/// the threshold by [`ARM_BATCHED_DEPTH_SLACK`], and the maximum penetration is the
/// deepest waypoint's f32 depth less that slack. So it is never above `bound_arm_plan`'s
/// figures, and equal to them unless a depth lies within the slack of the threshold.
/// `checker` must be the one `batch` was built from (its robot's sphere speeds decide
/// which interior samples cannot be deep and are skipped). A plan with a non-finite
/// value takes the f64 path.
///
/// ```
/// use ambient_eval::{bound_arm_plan_batched, check_arm_plan, SuccessCriteria};
/// use ambient_scenes::arm::{ArmScene, BatchChecker, PANDA_HOME};
/// let scene = ArmScene::default_shelf();
/// let batch = BatchChecker::new(scene.checker());
/// let mut goal = PANDA_HOME.to_vec();
/// goal[0] += 0.1;
/// let plan: Vec<f64> = PANDA_HOME.iter().chain(&goal).copied().collect();
/// let crit = SuccessCriteria::arm();
/// let b = bound_arm_plan_batched(scene.checker(), &batch, &plan, 7, &crit, 3);
/// assert!(b.holds_for(&check_arm_plan(scene.checker(), &plan, &PANDA_HOME, &goal, &crit)));
/// ```
pub fn bound_arm_plan_batched<T: Copy + Into<f64>>(
    checker: &ArmChecker,
    batch: &BatchChecker,
    plan: &[T],
    dof: usize,
    criteria: &SuccessCriteria,
    segment_samples: usize,
) -> CheckBound {
    assert_arm_plan_shape(plan.len(), dof);
    let rows: Vec<Vec<f64>> = plan
        .chunks_exact(dof)
        .map(|w| w.iter().map(|&v| v.into()).collect())
        .collect();
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return bound_arm_plan(checker, plan, dof, criteria, segment_samples);
    }
    let threshold = criteria.penetration_threshold;
    let deep = |depth: f32| depth as f64 > threshold + ARM_BATCHED_DEPTH_SLACK;
    let depths = batch.penetration_many(&rows);
    let mut colliding = depths.iter().filter(|&&d| deep(d)).count();
    let max_pen = depths
        .iter()
        .fold(0.0f64, |m, &d| m.max(d as f64 - ARM_BATCHED_DEPTH_SLACK));
    // As in `bound_arm_plan`: the signed distance changes by at most `rate` per unit of
    // a segment's parameter, so an interior sample the ends' depths (rounded up) keep
    // shallow cannot be deep. The kernel's depths are 0 at any clearance, so this skips
    // only on short segments.
    let speed = checker.robot().sphere_speed_bounds();
    let (mut interior, mut owner) = (Vec::new(), Vec::new());
    for k in 1..rows.len() {
        if deep(depths[k - 1]) || deep(depths[k]) {
            colliding += 1;
            continue;
        }
        let (a, b) = (&rows[k - 1], &rows[k]);
        let rate: f64 = 2.0
            * speed
                .iter()
                .zip(a.iter().zip(b))
                .map(|(r, (x, y))| r * (y - x).abs())
                .sum::<f64>();
        let (da, db) = (
            depths[k - 1] as f64 + ARM_BATCHED_DEPTH_SLACK,
            depths[k] as f64 + ARM_BATCHED_DEPTH_SLACK,
        );
        for j in 1..=segment_samples {
            let t = j as f64 / (segment_samples + 1) as f64;
            if (da + rate * t).min(db + rate * (1.0 - t)) <= threshold - BOUND_SKIP_SLACK {
                continue;
            }
            interior.push(
                a.iter()
                    .zip(b)
                    .map(|(x, y)| x + t * (y - x))
                    .collect::<Vec<f64>>(),
            );
            owner.push(k);
        }
    }
    let mut counted = vec![false; rows.len()];
    for (d, &k) in batch.penetration_many(&interior).into_iter().zip(&owner) {
        if deep(d) && !counted[k] {
            counted[k] = true;
            colliding += 1;
        }
    }
    CheckBound {
        colliding_checks: colliding,
        max_penetration: max_pen,
    }
}

/// Spacing (m) below which [`check_arm_plan`] stops resolving a penetration close to the
/// threshold: a segment whose deepest point lies within this much of the threshold may
/// be counted as too deep (never the reverse).
pub const ARM_PENETRATION_RESOLUTION: f64 = 1e-4;

/// Checks a row-major `[H, dof]` arm plan (rad) for the query (`start`, `goal`) as the
/// paper does: the plan, piecewise linear in joint space between its waypoints, may
/// penetrate obstacles and enabled self-collision pairs by at most
/// `criteria.penetration_threshold` (m) anywhere, and its first and last waypoints
/// must lie within the start and goal tolerances (rad, Euclidean in joint space).
///
/// Waypoints are checked exactly ([`ArmChecker::signed_distance`]); every segment is
/// certified densely by conservative advancement
/// ([`ArmChecker::segment_penetration`], resolution [`ARM_PENETRATION_RESOLUTION`]),
/// not sampled. `max_penetration` is the deepest penetration at the configurations
/// visited. Joint limits are not part of the paper's criterion and are not checked.
///
/// ```
/// use ambient_eval::{check_arm_plan, SuccessCriteria};
/// use ambient_scenes::arm::{ArmScene, PANDA_HOME};
/// let scene = ArmScene::default_shelf();
/// let mut goal = PANDA_HOME.to_vec();
/// goal[0] += 0.1;
/// let plan: Vec<f64> = PANDA_HOME.iter().chain(&goal).copied().collect();
/// let c = check_arm_plan(scene.checker(), &plan, &PANDA_HOME, &goal, &SuccessCriteria::arm());
/// assert!(c.success && c.colliding_checks == 0);
/// ```
pub fn check_arm_plan<T: Copy + Into<f64>>(
    checker: &ArmChecker,
    plan: &[T],
    start: &[f64],
    goal: &[f64],
    criteria: &SuccessCriteria,
) -> PlanCheck {
    let dof = start.len();
    assert!(
        dof > 0 && goal.len() == dof && plan.len() >= 2 * dof && plan.len().is_multiple_of(dof),
        "an arm plan is [H, dof] with H ≥ 2"
    );
    let h = plan.len() / dof;
    let q = |k: usize| -> Vec<f64> {
        plan[k * dof..(k + 1) * dof]
            .iter()
            .map(|&v| v.into())
            .collect()
    };
    let threshold = criteria.penetration_threshold;
    let (mut colliding, mut max_pen) = (0usize, 0.0f64);
    let mut here = q(0);
    for k in 0..h {
        let d = checker.signed_distance(&here);
        let pen = if d.is_nan() { f64::INFINITY } else { -d };
        colliding += (pen > threshold) as usize;
        max_pen = max_pen.max(pen);
        if k + 1 < h {
            let next = q(k + 1);
            match checker.segment_penetration(&here, &next, threshold, ARM_PENETRATION_RESOLUTION) {
                Ok(deepest) => max_pen = max_pen.max(deepest),
                Err(too_deep) => {
                    colliding += 1;
                    max_pen = max_pen.max(too_deep.penetration);
                }
            }
            here = next;
        }
    }
    let dist = |p: &[f64], g: &[f64]| -> f64 {
        p.iter()
            .zip(g)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let start_error = dist(&q(0), start);
    let goal_error = dist(&q(h - 1), goal);
    PlanCheck {
        colliding_checks: colliding,
        max_penetration: max_pen,
        start_error,
        goal_error,
        success: colliding == 0
            && start_error <= criteria.start_tolerance
            && goal_error <= criteria.goal_tolerance,
    }
}
