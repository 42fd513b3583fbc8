//! Native inverse kinematics for an end-effector position with clearance:
//! find q with FK_pos(q) = p, signed distance ≥ the clearance, inside the joint limits.
//!
//! Levenberg–Marquardt on stacked residuals — the position error, plus one row per
//! sphere (or self-collision sphere pair) closer than the clearance target, built from
//! the sphere's signed-distance gradient and its point Jacobian — with the step clamped
//! to the joint limits, and seeded random restarts. Every returned solution is verified
//! by the f64 checker: position error ≤ `position_tolerance`, clearance ≥ the asked
//! clearance, inside the limits.

use nalgebra::{DMatrix, DVector, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::checker::ArmChecker;

/// IK parameters. Runtime grows linearly with `restarts × iterations`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IkConfig {
    /// Random initial configurations tried before giving up.
    pub restarts: usize,
    /// Levenberg–Marquardt iterations per restart.
    pub iterations: usize,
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
            restarts: 30,
            iterations: 60,
            position_tolerance: 1e-3,
            clearance_margin: 0.004,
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
        if let Some(q) = descend(checker, target, clearance, config, q0) {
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

/// Residuals and Jacobian rows at q: position (3 rows), then active clearance rows.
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
    let mut rows: Vec<Vec<f64>> = (0..3).map(|i| jp.row(i).iter().copied().collect()).collect();
    let centers = robot.sphere_centers_from(&poses);
    let report = checker.clearance_from(&centers);
    let spheres = robot.spheres();
    let mut clear = true;
    for s in &report.spheres {
        if s.environment < goal_clearance {
            clear = false;
            let o = &checker.obstacles()[s.obstacle.expect("finite distance has an obstacle")];
            let (_, g) = o.signed_distance_and_gradient(&s.center);
            let j = robot.point_jacobian(&poses, s.link, &s.center);
            r.push(weight * (goal_clearance - s.environment));
            rows.push((g.transpose() * &j).iter().map(|v| weight * v).collect());
        }
        if s.self_collision < goal_clearance {
            let other = s.other_sphere.expect("finite distance has a partner");
            // Each pair appears twice (once per sphere); keep it once.
            if s.sphere < other {
                clear = false;
                let oc = centers[other];
                let u = (s.center - oc).normalize();
                let ja = robot.point_jacobian(&poses, s.link, &s.center);
                let jb = robot.point_jacobian(&poses, spheres[other].link, &oc);
                r.push(weight * (goal_clearance - s.self_collision));
                rows.push((u.transpose() * (ja - jb)).iter().map(|v| weight * v).collect());
            }
        }
    }
    let m = rows.len();
    let jac = DMatrix::from_fn(m, n, |i, j| rows[i][j]);
    (DVector::from_vec(r), jac, clear)
}

fn descend(
    checker: &ArmChecker,
    target: &Vector3<f64>,
    clearance: f64,
    config: &IkConfig,
    mut q: Vec<f64>,
) -> Option<Vec<f64>> {
    let robot = checker.robot();
    let n = robot.dof();
    let goal = clearance + config.clearance_margin;
    let w = config.clearance_weight;
    let mut lambda = config.damping;
    let (mut r, mut jac, mut clear) = residuals(checker, target, goal, w, &q);
    let mut cost = r.norm_squared();
    for _ in 0..config.iterations {
        let pos_err = r.rows(0, 3).norm();
        if clear && pos_err <= 0.5 * config.position_tolerance {
            return Some(q);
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
        let (r2, j2, c2) = residuals(checker, target, goal, w, &trial);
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
    let pos_err = r.rows(0, 3).norm();
    (clear && pos_err <= config.position_tolerance).then_some(q)
}
