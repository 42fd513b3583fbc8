//! The native trajectory optimiser: sequential convex programming in the style of
//! TrajOpt (Schulman et al. 2014) on the paper's arm D_p problem,
//!
//! ```text
//! min ∫₀¹ ‖q̇(s)‖² ds   s.t.  q(0) = q₀, q(1) = q₁, SDF(q(s_m)) ≥ margin at M samples,
//!                             lower ≤ q ≤ upper,
//! ```
//!
//! with `q(s)` a clamped uniform B-spline (Drake's `KinematicTrajectoryOptimization`
//! representation; joint limits hold on the whole curve by the convex hull property).
//! Each iteration linearises every sphere pair's signed distance at the samples (sphere
//! distance gradients through the point Jacobians), solves a QP with clarabel — the
//! exact quadratic energy, ℓ1 penalties on the linearised violations, an ∞-norm trust
//! region — and accepts the step when the true merit falls by at least a fixed
//! fraction of the predicted fall; the penalty grows while the solution still violates.
//! A solution is then certified by a dense check (see [`certify`]).

use ambient_scenes::arm::{ArmChecker, BatchChecker};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use serde::{Deserialize, Serialize};

use super::bspline::{Bspline, BsplineBasis};

/// Optimiser parameters; defaults as the paper's problem (200 constraint samples) with
/// Drake's representation from `shared/notes/bridges.md` (order 4, 12 control points).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajOptConfig {
    /// B-spline order (4: cubic).
    pub order: usize,
    /// Control points, the two fixed end points included. More points bend more
    /// sharply around obstacles; the QP grows as `7 × (n − 2)` variables.
    pub control_points: usize,
    /// Evenly spaced values of `s` at which the distance constraint is imposed.
    pub constraint_samples: usize,
    /// Distance aimed for at the samples (m): the paper's constraint is SDF ≥ 0; a few
    /// millimetres keep the curve between samples clear for the dense check.
    pub margin: f64,
    /// Sphere pairs closer than `margin + active_distance` (m) at the linearisation
    /// point enter the QP; larger is more robust to big steps and slower (the QP's
    /// rows, and clarabel's factorisation, grow with it: 3 cm costs 3.6× the time of
    /// 1 cm on shelf queries for the same optima, docs/BENCHMARKS.md). A pair that a
    /// step brings closer is caught by the exact merit test, which shrinks the step.
    pub active_distance: f64,
    /// First penalty weight μ on constraint violations (rad² per metre), and its growth
    /// per round while the solution still violates. Starting high (100) saves the
    /// rounds a low weight spends trading violation for energy.
    pub initial_penalty: f64,
    pub penalty_growth: f64,
    pub penalty_rounds: usize,
    /// Convex steps per penalty round.
    pub max_iterations: usize,
    /// Trust region (rad, ∞-norm on control-point moves): start, bounds, and the
    /// factors on a rejected (shrink) and an accepted (expand) step.
    pub initial_trust: f64,
    pub min_trust: f64,
    pub max_trust: f64,
    pub trust_shrink: f64,
    pub trust_expand: f64,
    /// Accept a step when the true merit falls by at least this fraction of the QP's
    /// predicted fall.
    pub improve_ratio: f64,
    /// Stop a round when the predicted fall is below this (merit units, rad²).
    pub tolerance: f64,
    /// Largest violation (m) of `margin` at the samples counted as satisfied.
    pub constraint_tolerance: f64,
    /// clarabel's gap and feasibility tolerances for each QP: a step only needs to be
    /// accurate enough for the merit test, and the default 1e-8 costs more iterations.
    pub qp_tolerance: f64,
    /// Dense certification: no point of any sphere moves more than this (m) between
    /// two checked configurations.
    pub check_spacing: f64,
}

impl Default for TrajOptConfig {
    fn default() -> Self {
        Self {
            order: 4,
            control_points: 12,
            constraint_samples: 200,
            margin: 0.005,
            active_distance: 0.01,
            initial_penalty: 100.0,
            penalty_growth: 10.0,
            penalty_rounds: 4,
            max_iterations: 40,
            initial_trust: 0.3,
            min_trust: 1e-4,
            max_trust: 1.0,
            trust_shrink: 0.5,
            trust_expand: 1.5,
            improve_ratio: 0.1,
            tolerance: 1e-5,
            constraint_tolerance: 1e-4,
            qp_tolerance: 1e-6,
            check_spacing: 0.005,
        }
    }
}

/// Why a configuration cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajOptError {
    #[error("trajopt config: {field} = {value}: {reason}")]
    Config {
        field: &'static str,
        value: String,
        reason: &'static str,
    },
    #[error("the initial path has {0} states; it needs at least its start and goal")]
    TooShort(usize),
    #[error("{what} has {len} joint values, the robot {dof}")]
    Length {
        what: &'static str,
        len: usize,
        dof: usize,
    },
}

impl TrajOptConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), TrajOptError> {
        let bad = |field, value: String, reason| {
            Err(TrajOptError::Config {
                field,
                value,
                reason,
            })
        };
        if self.order < 2 {
            return bad("order", self.order.to_string(), "must be at least 2");
        }
        if self.control_points < self.order.max(3) {
            return bad(
                "control_points",
                self.control_points.to_string(),
                "must be at least the order and 3",
            );
        }
        if self.constraint_samples < 2 {
            return bad(
                "constraint_samples",
                self.constraint_samples.to_string(),
                "must be at least 2",
            );
        }
        for (field, v) in [
            ("margin", self.margin),
            ("active_distance", self.active_distance),
            ("constraint_tolerance", self.constraint_tolerance),
            ("tolerance", self.tolerance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v.to_string(), "must be finite and non-negative");
            }
        }
        for (field, v) in [
            ("initial_penalty", self.initial_penalty),
            ("qp_tolerance", self.qp_tolerance),
            ("initial_trust", self.initial_trust),
            ("min_trust", self.min_trust),
            ("max_trust", self.max_trust),
            ("check_spacing", self.check_spacing),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v.to_string(), "must be finite and positive");
            }
        }
        if !(self.penalty_growth > 1.0 && self.penalty_growth.is_finite()) {
            return bad(
                "penalty_growth",
                self.penalty_growth.to_string(),
                "must be above 1",
            );
        }
        if !(self.trust_shrink > 0.0 && self.trust_shrink < 1.0) {
            return bad(
                "trust_shrink",
                self.trust_shrink.to_string(),
                "must lie in (0, 1)",
            );
        }
        if !(self.trust_expand >= 1.0 && self.trust_expand.is_finite()) {
            return bad(
                "trust_expand",
                self.trust_expand.to_string(),
                "must be at least 1",
            );
        }
        if !(self.improve_ratio > 0.0 && self.improve_ratio < 1.0) {
            return bad(
                "improve_ratio",
                self.improve_ratio.to_string(),
                "must lie in (0, 1)",
            );
        }
        Ok(())
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrajOptStatus {
    /// Constraints met at the samples and the dense check passed.
    Solved,
    /// The samples still violate the margin after every penalty round.
    Infeasible,
    /// The samples are clear but the dense check found a collision between them.
    Uncertified,
    /// The QP solver failed on every trust region tried.
    QpFailed,
}

/// A solve's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajOptResult {
    pub status: TrajOptStatus,
    /// The final trajectory (the last iterate when not solved).
    pub spline: Bspline,
    /// `∫₀¹ ‖q̇‖² ds` of `spline` (rad²).
    pub objective: f64,
    /// Smallest signed distance at the constraint samples (m).
    pub min_sample_distance: f64,
    /// Accepted convex steps, QP solves, and configurations densely checked.
    pub iterations: usize,
    pub qp_solves: usize,
    pub dense_checks: usize,
    /// CPU time of the solve and certification (s, one thread), and the part of it
    /// spent inside clarabel.
    pub cpu_s: f64,
    pub qp_cpu_s: f64,
}

/// One linearised distance constraint: `d + Σ coeffs · Δ ≥ margin`, coefficients over
/// the interior control points' coordinates (sparse).
struct Row {
    /// The constraint sample it belongs to.
    sample: usize,
    distance: f64,
    coeffs: Vec<(usize, f64)>,
}

struct Problem<'a> {
    checker: &'a ArmChecker,
    config: &'a TrajOptConfig,
    basis: BsplineBasis,
    energy: Vec<Vec<f64>>,
    /// Per constraint sample: first non-zero basis index and the basis values.
    samples: Vec<(usize, Vec<f64>)>,
    dof: usize,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Problem<'_> {
    fn n(&self) -> usize {
        self.basis.len()
    }

    /// Number of QP variables for the control-point moves.
    fn nv(&self) -> usize {
        (self.n() - 2) * self.dof
    }

    fn config_at(&self, c: &[Vec<f64>], sample: usize) -> Vec<f64> {
        let (first, w) = &self.samples[sample];
        let mut q = vec![0.0; self.dof];
        for (i, wi) in w.iter().enumerate() {
            for (o, v) in q.iter_mut().zip(&c[first + i]) {
                *o += wi * v;
            }
        }
        q
    }

    fn energy_of(&self, c: &[Vec<f64>]) -> f64 {
        let mut e = 0.0;
        for (a, row) in self.energy.iter().enumerate() {
            for (b, v) in row.iter().enumerate() {
                if *v != 0.0 {
                    e += v * (0..self.dof).map(|d| c[a][d] * c[b][d]).sum::<f64>();
                }
            }
        }
        e
    }

    /// Sum over the samples of each one's worst violation of the margin (m), and the
    /// smallest distance seen (∞ when nothing is within the margin).
    fn violation(&self, c: &[Vec<f64>]) -> (f64, f64) {
        let robot = self.checker.robot();
        let (mut total, mut min_d) = (0.0, f64::INFINITY);
        for m in 0..self.samples.len() {
            let q = self.config_at(c, m);
            let poses = robot.link_poses(self.checker.base(), &q);
            let centers = robot.sphere_centers_from(&poses);
            let worst = self
                .checker
                .contacts_within(&poses, &centers, self.config.margin)
                .iter()
                .map(|c| c.distance)
                .fold(f64::INFINITY, f64::min);
            if worst < self.config.margin {
                total += self.config.margin - worst;
                min_d = min_d.min(worst);
            }
        }
        (total, min_d)
    }

    fn merit(&self, c: &[Vec<f64>], mu: f64) -> f64 {
        self.energy_of(c) + mu * self.violation(c).0
    }

    /// [`Problem::merit`] at the point `rows` were linearised at, without new distance
    /// queries: every pair within the margin is among the rows (their reach is
    /// larger), and one row per body pair keeps each sample's closest distance.
    fn merit_from_rows(&self, c: &[Vec<f64>], rows: &[Row], mu: f64) -> f64 {
        let mut worst = vec![f64::INFINITY; self.samples.len()];
        for row in rows {
            worst[row.sample] = worst[row.sample].min(row.distance);
        }
        let total: f64 = worst
            .iter()
            .filter(|&&w| w < self.config.margin)
            .map(|w| self.config.margin - w)
            .fold(0.0, |acc, v| acc + v);
        self.energy_of(c) + mu * total
    }

    /// The distance rows of every sphere pair within `margin + active_distance`.
    fn linearise(&self, c: &[Vec<f64>]) -> Vec<Row> {
        let robot = self.checker.robot();
        let reach = self.config.margin + self.config.active_distance;
        let mut rows = Vec::new();
        for (m, (first, w)) in self.samples.iter().enumerate() {
            let q = self.config_at(c, m);
            let poses = robot.link_poses(self.checker.base(), &q);
            let centers = robot.sphere_centers_from(&poses);
            for contact in closest_per_pair(self.checker, &poses, &centers, reach) {
                let g = self.checker.contact_gradient(&poses, &centers, &contact);
                let mut coeffs = Vec::new();
                for (i, wi) in w.iter().enumerate() {
                    let cp = first + i;
                    // The end points are fixed.
                    if cp == 0 || cp == self.n() - 1 || *wi == 0.0 {
                        continue;
                    }
                    for (d, gd) in g.iter().enumerate() {
                        if *gd != 0.0 {
                            coeffs.push(((cp - 1) * self.dof + d, wi * gd));
                        }
                    }
                }
                rows.push(Row {
                    sample: m,
                    distance: contact.distance,
                    coeffs,
                });
            }
        }
        rows
    }

    /// The QP's step for trust radius `rho` and penalty `mu`, with its model merit;
    /// `None` when clarabel fails.
    fn step(&self, c: &[Vec<f64>], rows: &[Row], rho: f64, mu: f64) -> Option<(Vec<f64>, f64)> {
        // One slack per constrained sample: the penalty is μ Σ_m max_j (violation of
        // row j of sample m), an exact penalty with far fewer QP variables than one
        // slack per row.
        let mut slot = vec![usize::MAX; self.samples.len()];
        let mut nt = 0;
        for row in rows {
            if slot[row.sample] == usize::MAX {
                slot[row.sample] = nt;
                nt += 1;
            }
        }
        let (n, dof, nv) = (self.n(), self.dof, self.nv());
        let nz = nv + nt;
        // P: 2 Q ⊗ I on the interior control points, upper triangle.
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        let mut lin = vec![0.0; nz];
        for a in 1..n - 1 {
            for b in 1..n - 1 {
                let v = self.energy[a][b];
                if v != 0.0 && a <= b {
                    for d in 0..dof {
                        pi.push((a - 1) * dof + d);
                        pj.push((b - 1) * dof + d);
                        pv.push(2.0 * v);
                    }
                }
            }
            for d in 0..dof {
                lin[(a - 1) * dof + d] =
                    2.0 * (0..n).map(|b| self.energy[a][b] * c[b][d]).sum::<f64>();
            }
        }
        lin[nv..].iter_mut().for_each(|v| *v = mu);
        let p = CscMatrix::new_from_triplets(nz, nz, pi, pj, pv);
        // A z ≤ b rows: distance rows, t ≥ 0, and the box (trust region ∩ limits).
        let (mut ai, mut aj, mut av, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut r = 0;
        for row in rows {
            for &(col, v) in &row.coeffs {
                ai.push(r);
                aj.push(col);
                av.push(-v);
            }
            ai.push(r);
            aj.push(nv + slot[row.sample]);
            av.push(-1.0);
            b.push(row.distance - self.config.margin);
            r += 1;
        }
        for k in 0..nt {
            ai.push(r);
            aj.push(nv + k);
            av.push(-1.0);
            b.push(0.0);
            r += 1;
        }
        for (a, point) in c.iter().enumerate().take(n - 1).skip(1) {
            for (d, &x) in point.iter().enumerate() {
                let col = (a - 1) * dof + d;
                ai.push(r);
                aj.push(col);
                av.push(1.0);
                b.push(rho.min(self.upper[d] - x).max(0.0));
                r += 1;
                ai.push(r);
                aj.push(col);
                av.push(-1.0);
                b.push(rho.min(x - self.lower[d]).max(0.0));
                r += 1;
            }
        }
        let a = CscMatrix::new_from_triplets(r, nz, ai, aj, av);
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(self.config.qp_tolerance)
            .tol_gap_rel(self.config.qp_tolerance)
            .tol_feas(self.config.qp_tolerance)
            .build()
            .expect("valid clarabel settings");
        let cones = [NonnegativeConeT(r)];
        let mut solver = DefaultSolver::new(&p, &lin, &a, &b, &cones, settings).ok()?;
        solver.solve();
        if !matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            return None;
        }
        let z = &solver.solution.x;
        let delta = z[..nv].to_vec();
        // Model merit: exact energy at c + Δ plus the linearised penalties.
        let moved = self.moved(c, &delta);
        let mut worst = vec![0.0f64; nt];
        for row in rows {
            let lin_d = row.distance
                + row
                    .coeffs
                    .iter()
                    .map(|&(col, v)| v * delta[col])
                    .sum::<f64>();
            let w = &mut worst[slot[row.sample]];
            *w = w.max(self.config.margin - lin_d);
        }
        let model = self.energy_of(&moved) + mu * worst.iter().sum::<f64>();
        Some((delta, model))
    }

    fn moved(&self, c: &[Vec<f64>], delta: &[f64]) -> Vec<Vec<f64>> {
        let mut out = c.to_vec();
        for a in 1..self.n() - 1 {
            for d in 0..self.dof {
                out[a][d] =
                    (c[a][d] + delta[(a - 1) * self.dof + d]).clamp(self.lower[d], self.upper[d]);
            }
        }
        out
    }
}

/// The sphere pairs closer than `threshold`, reduced to the closest per link and
/// obstacle (or per pair of links): TrajOpt's one constraint per pair of bodies, which
/// keeps the QP small while every body pair's worst sphere is still held.
fn closest_per_pair(
    checker: &ArmChecker,
    poses: &[nalgebra::Isometry3<f64>],
    centers: &[nalgebra::Vector3<f64>],
    threshold: f64,
) -> Vec<ambient_scenes::arm::checker::Contact> {
    let spheres = checker.robot().spheres();
    let mut best: Vec<((usize, usize), ambient_scenes::arm::checker::Contact)> = Vec::new();
    for c in checker.contacts_within(poses, centers, threshold) {
        let link = spheres[c.sphere].link;
        let other = match (c.obstacle, c.other) {
            (Some(o), _) => o,
            (None, Some(s)) => usize::MAX - spheres[s].link,
            (None, None) => continue,
        };
        match best.iter_mut().find(|(k, _)| *k == (link, other)) {
            Some((_, b)) if c.distance < b.distance => *b = c,
            Some(_) => {}
            None => best.push(((link, other), c)),
        }
    }
    best.into_iter().map(|(_, c)| c).collect()
}

/// Optimises a trajectory from `start` to `goal` (rad) among `checker`'s obstacles,
/// warm-started from the piecewise-linear `initial` path (for example a shortcut
/// RRTConnect path; at least its two end points, which must be `start` and `goal`).
///
/// ```
/// use ambient_planners::trajopt::native::{optimize, TrajOptConfig, TrajOptStatus};
/// use ambient_scenes::arm::{ArmChecker, Robot, PANDA_HOME};
/// let checker = ArmChecker::new(Robot::panda(), nalgebra::Isometry3::identity(), vec![]);
/// let mut goal = PANDA_HOME.to_vec();
/// goal[0] += 1.0;
/// let path = vec![PANDA_HOME.to_vec(), goal.clone()];
/// let r = optimize(&checker, &path, &TrajOptConfig::default())?;
/// assert_eq!(r.status, TrajOptStatus::Solved);
/// assert!((r.objective - 1.0).abs() < 1e-6); // the straight line at constant speed
/// # Ok::<(), ambient_planners::trajopt::native::TrajOptError>(())
/// ```
pub fn optimize(
    checker: &ArmChecker,
    initial: &[Vec<f64>],
    config: &TrajOptConfig,
) -> Result<TrajOptResult, TrajOptError> {
    config.validate()?;
    let t0 = cpu_time();
    let robot = checker.robot();
    let dof = robot.dof();
    if initial.len() < 2 {
        return Err(TrajOptError::TooShort(initial.len()));
    }
    for q in initial {
        if q.len() != dof {
            return Err(TrajOptError::Length {
                what: "an initial path state",
                len: q.len(),
                dof,
            });
        }
    }
    let basis = BsplineBasis::new(config.order, config.control_points);
    let samples = (0..config.constraint_samples)
        .map(|m| basis.evaluate(m as f64 / (config.constraint_samples - 1) as f64))
        .collect();
    let prob = Problem {
        checker,
        config,
        energy: basis.energy_matrix(),
        samples,
        dof,
        lower: robot.lower().to_vec(),
        upper: robot.upper().to_vec(),
        basis: basis.clone(),
    };
    let mut c = initial_control_points(&basis, initial, &prob.lower, &prob.upper);
    let (mut iterations, mut qp_solves, mut qp_cpu_s) = (0, 0, 0.0);
    let mut mu = config.initial_penalty;
    let mut rho = config.initial_trust;
    let mut qp_failed = false;
    for _round in 0..config.penalty_rounds {
        for _ in 0..config.max_iterations {
            let rows = prob.linearise(&c);
            let current = prob.merit_from_rows(&c, &rows, mu);
            let mut converged = false;
            loop {
                qp_solves += 1;
                let tq = cpu_time();
                let stepped = prob.step(&c, &rows, rho, mu);
                qp_cpu_s += cpu_time() - tq;
                let Some((delta, model)) = stepped else {
                    rho *= config.trust_shrink;
                    if rho < config.min_trust {
                        qp_failed = true;
                        converged = true;
                        break;
                    }
                    continue;
                };
                let predicted = current - model;
                if predicted < config.tolerance {
                    converged = true;
                    break;
                }
                let next = prob.moved(&c, &delta);
                let actual = current - prob.merit(&next, mu);
                if actual >= config.improve_ratio * predicted {
                    c = next;
                    iterations += 1;
                    rho = (rho * config.trust_expand).min(config.max_trust);
                    break;
                }
                rho *= config.trust_shrink;
                if rho < config.min_trust {
                    converged = true;
                    break;
                }
            }
            if converged {
                break;
            }
        }
        let (_, min_d) = prob.violation(&c);
        if min_d >= config.margin - config.constraint_tolerance || qp_failed {
            break;
        }
        mu *= config.penalty_growth;
        rho = rho.max(config.initial_trust);
    }
    let spline = Bspline {
        basis,
        control_points: c,
    };
    let min_sample_distance = min_sample_distance(checker, &spline, config.constraint_samples);
    let feasible = min_sample_distance >= config.margin - config.constraint_tolerance;
    let (certified, dense_checks) = if feasible {
        certify(checker, &spline, config.check_spacing)
    } else {
        (false, 0)
    };
    let status = if certified {
        TrajOptStatus::Solved
    } else if feasible {
        TrajOptStatus::Uncertified
    } else if qp_failed {
        TrajOptStatus::QpFailed
    } else {
        TrajOptStatus::Infeasible
    };
    Ok(TrajOptResult {
        status,
        objective: spline.energy(),
        spline,
        min_sample_distance,
        iterations,
        qp_solves,
        dense_checks,
        cpu_s: cpu_time() - t0,
        qp_cpu_s,
    })
}

/// Control points from a piecewise-linear path: the path at each Greville abscissa
/// (by arc length), clamped into the joint limits; the ends exactly. The initial guess
/// of [`optimize`], and of the Drake reference so that both start from the same curve.
pub fn initial_control_points(
    basis: &BsplineBasis,
    path: &[Vec<f64>],
    lower: &[f64],
    upper: &[f64],
) -> Vec<Vec<f64>> {
    let cum = crate::space::cumulative_lengths(path);
    let total = cum[cum.len() - 1];
    let at = |s: f64| -> Vec<f64> {
        if total <= 0.0 {
            return path[0].clone();
        }
        let (k, t) = crate::space::segment_at(&cum, s * total);
        path[k]
            .iter()
            .zip(&path[k + 1])
            .map(|(a, b)| a + t * (b - a))
            .collect()
    };
    let g = basis.greville();
    let n = g.len();
    g.iter()
        .enumerate()
        .map(|(i, &s)| {
            if i == 0 {
                path[0].clone()
            } else if i == n - 1 {
                path[path.len() - 1].clone()
            } else {
                at(s)
                    .iter()
                    .enumerate()
                    .map(|(d, v)| v.clamp(lower[d], upper[d]))
                    .collect()
            }
        })
        .collect()
}

/// The smallest signed distance (m, the f64 reference checker) of `spline` at
/// `samples` evenly spaced values of `s`, the constraint samples.
pub fn min_sample_distance(checker: &ArmChecker, spline: &Bspline, samples: usize) -> f64 {
    (0..samples)
        .map(|m| checker.signed_distance(&spline.value(m as f64 / (samples - 1) as f64)))
        .fold(f64::INFINITY, f64::min)
}

/// Dense certification of `spline`: with `V = Σ_j R_j max_i |ḋ_ij|` (the robot's
/// [`ambient_scenes::arm::Robot::sphere_speed_bounds`] times the derivative's control
/// points, a bound on how fast any sphere point moves per unit `s` by the convex hull
/// property), the configurations at `s = k / K`, `K = ⌈V / spacing⌉`, are at most
/// `spacing` metres of sphere motion apart; all must be free (signed distance ≥ 0, the
/// batched checker, f32 rounding about 1e-5 m). Returns whether they are and how many
/// were checked.
pub fn certify(checker: &ArmChecker, spline: &Bspline, spacing: f64) -> (bool, usize) {
    let r = checker.robot().sphere_speed_bounds();
    let d = spline.derivative_control_points();
    let v: f64 = r
        .iter()
        .enumerate()
        .map(|(j, rj)| rj * d.iter().map(|row| row[j].abs()).fold(0.0, f64::max))
        .sum();
    let k = ((v / spacing).ceil() as usize).max(1);
    let batch = BatchChecker::new(checker);
    let configs: Vec<Vec<f64>> = (0..=k).map(|i| spline.value(i as f64 / k as f64)).collect();
    let robot = checker.robot();
    let ok = configs.iter().all(|q| robot.within_limits(q))
        && batch.is_free_many(&configs).iter().all(|f| *f);
    (ok, configs.len())
}

/// This thread's CPU time (s).
fn cpu_time() -> f64 {
    // SAFETY: clock_gettime writes the timespec it is given.
    unsafe {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts);
        ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
    }
}
