//! Native inverse kinematics for an end-effector position with clearance:
//! find q with FK_pos(q) = p, signed distance ≥ the clearance, inside the joint limits.
//!
//! Each seeded random restart first reaches the position by Levenberg–Marquardt on the
//! position error alone (no distance queries), then adds one row per sphere (or
//! self-collision sphere pair) closer than the clearance target, built from the
//! sphere's signed-distance gradient and its point Jacobian, and iterates until every
//! sphere is clear; steps are clamped to the joint limits. Every returned solution is verified
//! by the f64 checker: position error ≤ `position_tolerance`, clearance ≥ the asked
//! clearance, inside the limits.

use nalgebra::{DMatrix, DVector, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::checker::ArmChecker;

/// IK parameters. Worst-case runtime grows with `restarts × (position_iterations +
/// iterations)`; an easy target returns after one restart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IkConfig {
    /// Random initial configurations tried before giving up.
    pub restarts: usize,
    /// Levenberg–Marquardt iterations on the position alone, per restart (cheap).
    pub position_iterations: usize,
    /// Levenberg–Marquardt iterations with clearance rows, per restart.
    pub iterations: usize,
    /// A restart whose clearance phase has not lowered its cost by 1 % in this many
    /// iterations is abandoned (0: never). Cuts the time spent on unreachable targets.
    pub stall_iterations: usize,
    /// A restart whose position-only solution penetrates an obstacle or itself deeper
    /// than this (m) is abandoned before the clearance phase, which seldom pushes a
    /// deeply penetrating arm out while holding the position (∞: never).
    pub max_penetration: f64,
    /// Accepted end-effector position error (m).
    pub position_tolerance: f64,
    /// Extra clearance (m) aimed for while iterating, so that verification passes.
    pub clearance_margin: f64,
    /// Weight of a clearance row relative to a position row.
    pub clearance_weight: f64,
    /// Initial LM damping λ (rad⁻²·m²).
    pub damping: f64,
    /// Largest joint step per iteration (rad, ∞-norm).
    pub max_step: f64,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self {
            restarts: 60,
            position_iterations: 30,
            iterations: 40,
            stall_iterations: 8,
            max_penetration: 0.05,
            position_tolerance: 1e-3,
            clearance_margin: 0.001,
            clearance_weight: 1.0,
            damping: 1e-3,
            max_step: 0.4,
        }
    }
}

/// A verified IK solution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IkSolution {
    /// Joint configuration (rad).
    pub q: Vec<f64>,
    /// ‖FK_pos(q) − p‖ (m).
    pub position_error: f64,
    /// Signed distance at q (m).
    pub clearance: f64,
    /// Restarts used (1 = the first initial configuration succeeded).
    pub restarts: usize,
}

/// Solves for the end-effector position `target` (world, m) with signed distance ≥
/// `clearance` (m); `None` when no restart succeeds.
///
/// ```
/// use ambient_scenes::arm::{ik::{solve, IkConfig}, ArmChecker, Robot};
/// use rand::SeedableRng;
/// let checker = ArmChecker::new(Robot::panda(), nalgebra::Isometry3::identity(), vec![]);
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
/// let target = nalgebra::Vector3::new(0.5, 0.0, 0.4);
/// let sol = solve(&checker, &target, 0.01, &IkConfig::default(), &mut rng).unwrap();
/// assert!(sol.position_error <= 1e-3 && sol.clearance >= 0.01);
/// ```
pub fn solve<R: Rng>(
    checker: &ArmChecker,
    target: &Vector3<f64>,
    clearance: f64,
    config: &IkConfig,
    rng: &mut R,
) -> Option<IkSolution> {
    let robot = checker.robot();
    for restart in 0..config.restarts {
        let q0: Vec<f64> = robot
            .lower()
            .iter()
            .zip(robot.upper())
            .map(|(lo, hi)| rng.gen_range(*lo..=*hi))
            .collect();
        if let Some(q) = attempt(checker, target, clearance, config, q0) {
            if let Some(sol) = verify(checker, target, clearance, config, q, restart + 1) {
                return Some(sol);
            }
        }
    }
    None
}

/// Independent check of a candidate: limits, position error, clearance.
pub fn verify(
    checker: &ArmChecker,
    target: &Vector3<f64>,
    clearance: f64,
    config: &IkConfig,
    q: Vec<f64>,
    restarts: usize,
) -> Option<IkSolution> {
    let robot = checker.robot();
    if !robot.within_limits(&q) {
        return None;
    }
    let err = (robot.end_effector_position(checker.base(), &q) - target).norm();
    let d = checker.signed_distance(&q);
    (err <= config.position_tolerance && d >= clearance).then_some(IkSolution {
        q,
        position_error: err,
        clearance: d,
        restarts,
    })
}

/// Residuals and Jacobian rows at q: position (3 rows), then one row per sphere pair
/// closer than `goal_clearance`. Returns whether none was.
fn residuals(
    checker: &ArmChecker,
    target: &Vector3<f64>,
    goal_clearance: f64,
    weight: f64,
    q: &[f64],
) -> (DVector<f64>, DMatrix<f64>, bool) {
    let robot = checker.robot();
    let n = robot.dof();
    let poses = robot.link_poses(checker.base(), q);
    let ee = robot.end_effector();
    let p = poses[ee].translation.vector;
    let mut r: Vec<f64> = (target - p).iter().copied().collect();
    let jp = robot.point_jacobian(&poses, ee, &p);
    let mut rows: Vec<Vec<f64>> = (0..3)
        .map(|i| jp.row(i).iter().copied().collect())
        .collect();
    let mut clear = true;
    {
        let goal = goal_clearance;
        let centers = robot.sphere_centers_from(&poses);
        for c in checker.contacts_within(&poses, &centers, goal) {
            clear = false;
            let row = checker.contact_gradient(&poses, &centers, &c);
            r.push(weight * (goal - c.distance));
            rows.push(row.iter().map(|v| weight * v).collect());
        }
    }
    let m = rows.len();
    let jac = DMatrix::from_fn(m, n, |i, j| rows[i][j]);
    (DVector::from_vec(r), jac, clear)
}

/// Levenberg–Marquardt from `q` on the position and the clearance rows; returns the
/// final q and whether it converged.
fn descend(
    checker: &ArmChecker,
    target: &Vector3<f64>,
    goal_clearance: f64,
    config: &IkConfig,
    mut q: Vec<f64>,
    iterations: usize,
) -> (Vec<f64>, bool) {
    let robot = checker.robot();
    let n = robot.dof();
    let w = config.clearance_weight;
    let mut lambda = config.damping;
    let (mut r, mut jac, mut clear) = residuals(checker, target, goal_clearance, w, &q);
    let mut cost = r.norm_squared();
    let converged = |r: &DVector<f64>, clear: bool| {
        clear && r.rows(0, 3).norm() <= 0.5 * config.position_tolerance
    };
    let (mut best, mut since_best) = (cost, 0usize);
    for _ in 0..iterations {
        if converged(&r, clear) {
            return (q, true);
        }
        if cost < 0.99 * best {
            (best, since_best) = (cost, 0);
        } else {
            since_best += 1;
            if config.stall_iterations > 0 && since_best > config.stall_iterations {
                break;
            }
        }
        let jt = jac.transpose();
        let a = &jt * &jac + DMatrix::identity(n, n) * lambda;
        let b = &jt * &r;
        let Some(chol) = a.cholesky() else {
            lambda *= 10.0;
            continue;
        };
        let mut dq = chol.solve(&b);
        let big = dq.amax();
        if big > config.max_step {
            dq *= config.max_step / big;
        }
        let trial: Vec<f64> = (0..n)
            .map(|i| (q[i] + dq[i]).clamp(robot.lower()[i], robot.upper()[i]))
            .collect();
        let (r2, j2, c2) = residuals(checker, target, goal_clearance, w, &trial);
        let cost2 = r2.norm_squared();
        if cost2 < cost {
            q = trial;
            (r, jac, clear, cost) = (r2, j2, c2, cost2);
            lambda = (lambda * 0.3).max(1e-9);
        } else {
            lambda *= 4.0;
            if lambda > 1e4 {
                break;
            }
        }
    }
    let ok = converged(&r, clear);
    (q, ok)
}

/// Damped least squares on the position alone, in task space: dq = Jᵀ (J Jᵀ + λ I)⁻¹ e,
/// a 3 × 3 solve per step. Returns the final q and whether it reached half the
/// position tolerance.
fn reach(
    checker: &ArmChecker,
    target: &Vector3<f64>,
    config: &IkConfig,
    mut q: Vec<f64>,
) -> (Vec<f64>, bool) {
    let robot = checker.robot();
    let ee = robot.end_effector();
    let mut lambda = config.damping;
    let error = |q: &[f64]| {
        let poses = robot.link_poses(checker.base(), q);
        let p = poses[ee].translation.vector;
        (target - p, poses)
    };
    let (mut e, mut poses) = error(&q);
    for _ in 0..config.position_iterations {
        if e.norm() <= 0.5 * config.position_tolerance {
            return (q, true);
        }
        let p = poses[ee].translation.vector;
        let j = robot.point_jacobian(&poses, ee, &p);
        let a = &j * j.transpose() + nalgebra::Matrix3::identity() * lambda;
        let Some(inv) = a.try_inverse() else {
            lambda *= 10.0;
            continue;
        };
        let mut dq = j.transpose() * (inv * e);
        let big = dq.amax();
        if big > config.max_step {
            dq *= config.max_step / big;
        }
        let trial: Vec<f64> = (0..q.len())
            .map(|i| (q[i] + dq[i]).clamp(robot.lower()[i], robot.upper()[i]))
            .collect();
        let (e2, poses2) = error(&trial);
        if e2.norm() < e.norm() {
            (q, e, poses) = (trial, e2, poses2);
            lambda = (lambda * 0.3).max(1e-9);
        } else {
            lambda *= 4.0;
            if lambda > 1e4 {
                break;
            }
        }
    }
    let ok = e.norm() <= 0.5 * config.position_tolerance;
    (q, ok)
}

/// One restart: reach the position first (cheap: no distance queries), then push the
/// spheres out to the clearance while holding the position.
fn attempt(
    checker: &ArmChecker,
    target: &Vector3<f64>,
    clearance: f64,
    config: &IkConfig,
    q0: Vec<f64>,
) -> Option<Vec<f64>> {
    let (q, reached) = reach(checker, target, config, q0);
    if !reached {
        return None;
    }
    if config.max_penetration.is_finite() && checker.signed_distance(&q) < -config.max_penetration {
        return None;
    }
    let goal = clearance + config.clearance_margin;
    let (q, ok) = descend(checker, target, goal, config, q, config.iterations);
    ok.then_some(q)
}
