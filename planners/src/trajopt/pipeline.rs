//! The paper's D_p pipeline for one arm query: RRTConnect, randomized shortcutting,
//! then trajectory optimisation warm-started from the shortcut path, with the result
//! certified densely; and the results file of `ambient trajopt`.

use ambient_scenes::arm::{ArmChecker, ArmScene};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::bspline::{Bspline, BsplineBasis};
use super::drake_judge::judge_drake;
use super::native::{initial_control_points, optimize, TrajOptConfig, TrajOptStatus};
use crate::arm_plan::{plan_arm, ArmPlanConfig};
use crate::bridge::drake_arm::DrakeKtoConfig;
use crate::bridge::pool::{PoolConfig, WorkerCommand, WorkerPool};
use crate::bridge::protocol::{WorkerInit, WorkerRequest};
use crate::bridge::BridgeError;
use crate::shortcut::SimplifyConfig;

/// Which optimiser solves the problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrajOptSolver {
    /// [`super::native::optimize`].
    Native,
    /// Drake's KinematicTrajectoryOptimization in bridge worker processes
    /// ([`solve_queries_drake`]).
    Drake,
}

/// Pipeline parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DpConfig {
    /// The initial guess: a planner and (on by default) its shortcutting.
    pub plan: ArmPlanConfig,
    pub trajopt: TrajOptConfig,
    /// Waypoints of the written path, equally spaced in `s` (the trajectory's
    /// normalised time).
    pub waypoints: usize,
}

impl Default for DpConfig {
    fn default() -> Self {
        Self {
            plan: ArmPlanConfig {
                simplify: Some(SimplifyConfig::default()),
                ..ArmPlanConfig::default()
            },
            trajopt: TrajOptConfig::default(),
            waypoints: 100,
        }
    }
}

/// What became of one query (a row of `results.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DpRecord {
    /// `solved`; `plan_failed` (no initial path); or the optimiser's
    /// `infeasible` / `uncertified` / `qp_failed`; for Drake also `not_converged`
    /// (certified, but not a success by Drake's account) and `solver_failed`.
    pub status: String,
    /// `∫₀¹ ‖q̇‖² ds` (rad²) of the trajectory; absent when no trajectory was made.
    pub objective: Option<f64>,
    /// CPU time of the optimisation and certification (s), and wall-clock time of the
    /// initial plan and its shortcutting (s, one thread).
    pub cpu_s: f64,
    pub plan_s: f64,
    /// Length (rad) of the shortcut path the optimiser started from.
    pub initial_length: f64,
    /// Smallest signed distance at the constraint samples (m).
    pub min_sample_distance: Option<f64>,
    pub iterations: usize,
    /// The trajectory at `waypoints` equally spaced values of `s` (empty unless a
    /// trajectory was made), and its B-spline control points.
    pub path: Vec<Vec<f64>>,
    pub control_points: Vec<Vec<f64>>,
    /// Why the planner made no initial path (`plan_failed` from the native pipeline): its
    /// error, e.g. "no solution after 10000000 iterations (the iteration cap)"; absent
    /// otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl DpRecord {
    /// A query that produced no trajectory.
    fn failed(status: &str, plan_s: f64) -> Self {
        Self {
            error: None,
            status: status.into(),
            objective: None,
            cpu_s: 0.0,
            plan_s,
            initial_length: 0.0,
            min_sample_distance: None,
            iterations: 0,
            path: Vec::new(),
            control_points: Vec::new(),
        }
    }
}

/// Runs the pipeline on `start → goal` with seed `seed` (the planner's).
///
/// ```
/// use ambient_planners::trajopt::pipeline::{solve_query, DpConfig};
/// use ambient_scenes::arm::{ArmScene, PANDA_HOME};
/// let scene = ArmScene::default_shelf();
/// let mut goal = PANDA_HOME.to_vec();
/// goal[0] -= 0.5;
/// let r = solve_query(scene.checker(), &PANDA_HOME, &goal, &DpConfig::default(), 1);
/// assert_eq!(r.status, "solved");
/// assert_eq!(r.path.len(), 100);
/// ```
pub fn solve_query(
    checker: &ArmChecker,
    start: &[f64],
    goal: &[f64],
    config: &DpConfig,
    seed: u64,
) -> DpRecord {
    let failed = DpRecord::failed;
    let plan_failed = |plan_s, error: String| DpRecord {
        error: Some(error),
        ..failed("plan_failed", plan_s)
    };
    let planned = match plan_arm(checker, start, goal, &config.plan, seed) {
        Ok(out) => out,
        Err(e) => return plan_failed(0.0, e.to_string()),
    };
    let plan_s = (planned.plan_us + planned.simplify_us) * 1e-6;
    let path = match planned.path {
        Ok(path) => path,
        Err(e) => return plan_failed(plan_s, e.to_string()),
    };
    let initial: Vec<Vec<f64>> = path.states.iter().map(|q| q.to_vec()).collect();
    let Ok(r) = optimize(checker, &initial, &config.trajopt) else {
        return failed("bad_config", plan_s);
    };
    let status = match r.status {
        TrajOptStatus::Solved => "solved",
        TrajOptStatus::Infeasible => "infeasible",
        TrajOptStatus::Uncertified => "uncertified",
        TrajOptStatus::QpFailed => "qp_failed",
    };
    let h = config.waypoints.max(2);
    DpRecord {
        status: status.into(),
        objective: Some(r.objective),
        cpu_s: r.cpu_s,
        plan_s,
        initial_length: path.length(),
        min_sample_distance: Some(r.min_sample_distance),
        iterations: r.iterations,
        path: (0..h)
            .map(|k| r.spline.value(k as f64 / (h - 1) as f64))
            .collect(),
        control_points: r.spline.control_points,
        error: None,
    }
}

/// Where Drake's optimisations run: the bridge worker command and how many processes.
#[derive(Debug, Clone)]
pub struct DrakeWorkers {
    pub command: WorkerCommand,
    /// Worker processes (at least 1); each times its own solves in CPU seconds.
    pub count: usize,
}

impl DrakeWorkers {
    /// A pool of Drake KTO workers for `scene` with `drake`'s solver and the problem of
    /// `trajopt`; a job may take twice Drake's time limit plus a minute before its
    /// worker is replaced.
    pub fn kto_pool(
        &self,
        scene: &ArmScene,
        drake: &DrakeKtoConfig,
        trajopt: &TrajOptConfig,
    ) -> WorkerPool {
        let init = WorkerInit::DrakeKto {
            scene: Box::new(scene.spec().clone()),
            config: drake.clone(),
            trajopt: Box::new(trajopt.clone()),
        };
        WorkerPool::new(
            self.command.clone(),
            &init,
            PoolConfig {
                workers: self.count.max(1),
                job_timeout: std::time::Duration::from_secs_f64(drake.time_limit_s * 2.0 + 60.0),
                ..PoolConfig::default()
            },
        )
    }
}

/// A query's initial curve for Drake, with the plan that made it.
struct InitialCurve {
    control_points: Vec<Vec<f64>>,
    /// Plan and shortcutting time (s).
    plan_s: f64,
    /// Length of the shortcut path (rad).
    length: f64,
}

/// The pipeline on every query with Drake's KinematicTrajectoryOptimization as the
/// optimiser: the initial paths natively (query `k` with seed `seed + k`, in parallel),
/// then Drake on the same problem and initial curve in `workers` worker processes (a
/// solver abort fails one query), each answer judged by our own checks
/// ([`judge_drake`]: `solved` needs the margin at the samples, the dense certification
/// and Drake's own success). `cpu_s` is Drake's solve time; `iterations` is 0.
pub fn solve_queries_drake(
    scene: &ArmScene,
    queries: &[(Vec<f64>, Vec<f64>)],
    config: &DpConfig,
    drake: &DrakeKtoConfig,
    seed: u64,
    workers: &DrakeWorkers,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<DpRecord>, BridgeError> {
    let t = &config.trajopt;
    t.validate()
        .map_err(|e| BridgeError::Python(e.to_string()))?;
    let basis = BsplineBasis::new(t.order, t.control_points);
    let checker = scene.checker();
    let robot = checker.robot();
    let initial: Vec<Option<InitialCurve>> = queries
        .par_iter()
        .enumerate()
        .map(|(k, (start, goal))| {
            let out = plan_arm(checker, start, goal, &config.plan, seed + k as u64).ok()?;
            let plan_s = (out.plan_us + out.simplify_us) * 1e-6;
            let path = out.path.ok()?;
            let states: Vec<Vec<f64>> = path.states.iter().map(|q| q.to_vec()).collect();
            Some(InitialCurve {
                control_points: initial_control_points(
                    &basis,
                    &states,
                    robot.lower(),
                    robot.upper(),
                ),
                plan_s,
                length: path.length(),
            })
        })
        .collect();
    let pool = workers.kto_pool(scene, drake, t);
    let requests: Vec<WorkerRequest> = initial
        .iter()
        .enumerate()
        .filter_map(|(k, g)| {
            g.as_ref()
                .map(|g| WorkerRequest::kto(k as u64, g.control_points.clone()))
        })
        .collect();
    initial
        .iter()
        .filter(|g| g.is_none())
        .for_each(|_| progress());
    // Answers come back in request order, which is query order.
    let mut answers = pool.run(&requests, progress)?.into_iter();
    let h = config.waypoints.max(2);
    Ok(initial
        .into_iter()
        .zip(queries)
        .map(|(g, (start, goal))| {
            let Some(InitialCurve {
                plan_s,
                length: initial_length,
                ..
            }) = g
            else {
                return DpRecord::failed("plan_failed", 0.0);
            };
            let answer = answers.next().expect("one answer per request");
            let judged = judge_drake(checker, &basis, t, (start, goal), answer);
            let path = judged.spline.as_ref().map_or(Vec::new(), |sp| {
                (0..h)
                    .map(|k| sp.value(k as f64 / (h - 1) as f64))
                    .collect()
            });
            DpRecord {
                status: judged.status.into(),
                objective: judged.spline.as_ref().map(Bspline::energy),
                cpu_s: judged.cpu_s,
                plan_s,
                initial_length,
                min_sample_distance: judged.min_sample_distance,
                iterations: 0,
                path,
                control_points: judged.spline.map_or(Vec::new(), |sp| sp.control_points),
                error: None,
            }
        })
        .collect())
}

/// `ambient trajopt`'s `results.json` (docs/FORMATS.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DpResults {
    pub solver: TrajOptSolver,
    /// Drake's settings, with `solver = drake`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drake: Option<DrakeKtoConfig>,
    pub scene: ambient_scenes::arm::files::SceneRef,
    pub seed: u64,
    pub config: DpConfig,
    pub summary: DpSummary,
    /// In query order.
    pub queries: Vec<DpRecord>,
}

/// Counts and times over a results file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DpSummary {
    pub queries: usize,
    pub solved: usize,
    /// Count per status.
    pub statuses: std::collections::BTreeMap<String, usize>,
    /// Median optimisation CPU time over all queries that reached the optimiser (s).
    pub median_cpu_s: f64,
    pub total_cpu_s: f64,
}

impl DpSummary {
    pub fn of(records: &[DpRecord]) -> Self {
        let mut statuses = std::collections::BTreeMap::new();
        for r in records {
            *statuses.entry(r.status.clone()).or_insert(0) += 1;
        }
        let mut cpu: Vec<f64> = records
            .iter()
            .filter(|r| r.objective.is_some())
            .map(|r| r.cpu_s)
            .collect();
        cpu.sort_by(f64::total_cmp);
        Self {
            queries: records.len(),
            solved: statuses.get("solved").copied().unwrap_or(0),
            statuses,
            median_cpu_s: cpu.get(cpu.len() / 2).copied().unwrap_or(0.0),
            total_cpu_s: records.iter().map(|r| r.cpu_s + r.plan_s).sum(),
        }
    }
}
