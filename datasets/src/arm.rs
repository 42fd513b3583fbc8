//! Paired arm datasets, as the paper's neural-motion-planning experiment: D_q = raw,
//! unsimplified RRTConnect paths; D_p = RRTConnect, randomized shortcutting and
//! trajectory optimisation (native SCP or Drake's KinematicTrajectoryOptimization),
//! certified densely. Queries come from the four IK target classes; D_p and D_q draw
//! from the same distribution on disjoint query streams. Every plan is timed at the
//! URDF's joint velocity limits and resampled to `horizon` waypoints equally spaced in
//! time. Sharding, seeding, retries and resumption are [`crate::slots`]'s.
//!
//! ```no_run
//! use ambient_datasets::arm::{generate_arm_datasets, ArmDatasetsConfig};
//! use ambient_datasets::generate::Runtime;
//! use ambient_planners::bridge::pool::WorkerCommand;
//! use ambient_scenes::arm::ArmScene;
//! let scene = ArmScene::default_shelf();
//! let mut cfg = ArmDatasetsConfig::default();
//! (cfg.dp.count, cfg.dq.count) = (20, 200);
//! let rt = Runtime {
//!     worker: WorkerCommand::current_exe(&["bridge-worker"])?,
//!     workers: 2,
//!     progress: false,
//! };
//! let report = generate_arm_datasets("data/shelf".as_ref(), &scene, &cfg, &rt)?;
//! assert_eq!(report.dp.dof, 7);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Duration;

use ambient_planners::arm_plan::{plan_arm, ArmPlanConfig, ArmPlannerKind};
use ambient_planners::bridge::drake_arm::DrakeKtoConfig;
use ambient_planners::bridge::pool::WorkerPool;
use ambient_planners::bridge::protocol::{WorkerInit, WorkerRequest};
use ambient_planners::plan::Plan;
use ambient_planners::time_param::time_parameterize;
use ambient_planners::trajopt::bspline::{Bspline, BsplineBasis};
use ambient_planners::trajopt::drake_judge::judge_drake;
use ambient_planners::trajopt::native::initial_control_points;
use ambient_planners::trajopt::pipeline::{solve_query, DpConfig as PipelineConfig};
use ambient_scenes::arm::queries::{sample_query, ArmQueryConfig};
use ambient_scenes::arm::{ArmScene, TargetClass};

use crate::error::DatasetError;
use crate::generate::{generate_pair, pool, GenerationReport, Runtime, Which};
use crate::manifest::{GeneratorInfo, SceneKind};
use crate::slots::{DatasetJob, QuerySource, SceneEntry, SlotJob, SlotQuery, SlotSolver, SlotSpec};

/// Stream tags of the D_p and D_q queries: different, so the two datasets answer
/// disjoint queries from one distribution.
pub const DP_QUERY_STREAM: u64 = 0x4450_5155;
pub const DQ_QUERY_STREAM: u64 = 0x4451_5155;

/// Settings shared by D_p and D_q.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmCommonConfig {
    /// Seed of the query streams and of every planner seed.
    pub seed: u64,
    /// Waypoints per plan, equally spaced in time (the paper's 100).
    pub horizon: usize,
    /// Query slots per shard; smaller shards resume at finer grain.
    pub shard_size: usize,
    /// Attempts per slot, each with a fresh query, before the slot is left empty.
    pub max_attempts: usize,
    /// The start/goal sampler (target classes, IK).
    pub queries: ArmQueryConfig,
}

impl Default for ArmCommonConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            horizon: 100,
            shard_size: 100,
            max_attempts: 3,
            queries: ArmQueryConfig::default(),
        }
    }
}

/// Which optimiser makes D_p.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArmDpSolver {
    /// [`ambient_planners::trajopt::native::optimize`], on rayon's pool.
    Native,
    /// Drake's KinematicTrajectoryOptimization in bridge worker processes, on the same
    /// problem and initial curve, judged by our own checks.
    Drake,
}

impl ArmDpSolver {
    /// Parses `native` or `drake`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "native" => Some(Self::Native),
            "drake" => Some(Self::Drake),
            _ => None,
        }
    }
}

/// D_p: shortcut RRTConnect paths optimised and certified.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmDpConfig {
    /// Samples requested.
    pub count: usize,
    pub solver: ArmDpSolver,
    /// The initial path (planner and shortcutting) and the optimisation problem.
    pub pipeline: PipelineConfig,
    /// Drake's solver settings (with `solver = drake`).
    pub drake: DrakeKtoConfig,
}

impl Default for ArmDpConfig {
    fn default() -> Self {
        Self {
            count: 200,
            solver: ArmDpSolver::Native,
            pipeline: PipelineConfig::default(),
            drake: DrakeKtoConfig::default(),
        }
    }
}

/// D_q: raw RRTConnect paths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmDqConfig {
    /// Samples requested.
    pub count: usize,
    /// The planner; `simplify` absent, as the paper's raw BiRRT data.
    pub plan: ArmPlanConfig,
}

impl Default for ArmDqConfig {
    fn default() -> Self {
        Self {
            count: 2000,
            plan: ArmPlanConfig::default(),
        }
    }
}

/// Everything `ambient generate shelf` needs; defaults generate in minutes on 2 cores
/// (the paper's 100,000 D_p and 1,000,000 D_q are flags).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmDatasetsConfig {
    pub common: ArmCommonConfig,
    pub dp: ArmDpConfig,
    pub dq: ArmDqConfig,
}

impl ArmDatasetsConfig {
    /// Checks ranges, naming the first bad field.
    pub fn validate(&self) -> Result<(), DatasetError> {
        use crate::error::invalid_field as bad;
        let c = &self.common;
        crate::slots::validate_slot_settings(c.horizon, c.shard_size, c.max_attempts)?;
        if c.queries.targets_per_end == 0 {
            return bad("common.queries.targets_per_end", "0".into(), "must be >= 1");
        }
        for (field, plan) in [
            ("dp.pipeline.plan", &self.dp.pipeline.plan),
            ("dq.plan", &self.dq.plan),
        ] {
            if !(plan.spacing.is_finite() && plan.spacing > 0.0) {
                return bad(
                    &format!("{field}.spacing"),
                    plan.spacing.to_string(),
                    "must be > 0 (rad)",
                );
            }
            if let Some(c) = plan.certify_clearance {
                if !(c.is_finite() && c > 0.0) {
                    return bad(
                        &format!("{field}.certify_clearance"),
                        c.to_string(),
                        "must be > 0 (m)",
                    );
                }
            }
            if plan.max_iterations == 0 {
                return bad(
                    &format!("{field}.max_iterations"),
                    "0".into(),
                    "must be >= 1 (iterations)",
                );
            }
            if !(plan.time_limit_s.is_finite() && plan.time_limit_s > 0.0) {
                return bad(
                    &format!("{field}.time_limit_s"),
                    plan.time_limit_s.to_string(),
                    "must be > 0 (s)",
                );
            }
        }
        if !(self.dp.drake.time_limit_s.is_finite() && self.dp.drake.time_limit_s > 0.0) {
            return bad(
                "dp.drake.time_limit_s",
                self.dp.drake.time_limit_s.to_string(),
                "must be > 0 (s)",
            );
        }
        self.dp
            .pipeline
            .trajopt
            .validate()
            .map_err(|e| DatasetError::Invalid {
                context: "config field `dp.pipeline.trajopt`".into(),
                message: e.to_string(),
            })
    }
}

/// The arm scene as a dataset scene: 7 joints, the four target classes.
pub fn arm_entry(scene: &ArmScene) -> SceneEntry {
    SceneEntry {
        kind: SceneKind::Arm,
        name: scene.name().into(),
        hash: scene.content_hash().into(),
        json: scene.to_json(),
        dof: 7,
        target_classes: TargetClass::ALL.iter().map(|c| c.name().into()).collect(),
    }
}

/// The index of `class` in [`TargetClass::ALL`] (the shards' class tensors).
pub fn class_index(class: TargetClass) -> i64 {
    TargetClass::ALL
        .iter()
        .position(|c| *c == class)
        .expect("ALL lists every class") as i64
}

/// The paper's start/goal sampler as a slot source; IK runs in parallel on rayon's
/// pool, each query from its own seeded stream.
pub struct ArmQueries<'a> {
    pub scene: &'a ArmScene,
    pub config: ArmQueryConfig,
}

impl QuerySource for ArmQueries<'_> {
    fn queries(&self, stream_seed: u64, slots: &[u64]) -> Vec<Option<SlotQuery>> {
        slots
            .par_iter()
            .map(|&slot| {
                sample_query(self.scene, stream_seed, slot, &self.config).map(|q| SlotQuery {
                    start: q.start,
                    goal: q.goal,
                    classes: Some([
                        class_index(q.start_end.class),
                        class_index(q.goal_end.class),
                    ]),
                })
            })
            .collect()
    }
}

/// Per-joint velocity limits of the robot (rad/s).
fn velocity_limits(scene: &ArmScene) -> [f64; 7] {
    let v = scene.robot().velocity_limits();
    std::array::from_fn(|i| v.get(i).copied().unwrap_or(1.0))
}

/// Times a B-spline path `q(s)`, `s ∈ [0, 1]`, at the velocity limits by uniform time
/// scaling `t = T s`, with `T = max_j max_i |d_ij| / v_j` over the derivative's control
/// points `d` (by the convex hull property no joint exceeds its limit anywhere), and
/// samples it at `horizon` equally spaced times. The ends are the query's exactly
/// (checked to 1e-9 rad).
pub fn time_spline(
    spline: &Bspline,
    v_max: &[f64; 7],
    start: &[f64],
    goal: &[f64],
    horizon: usize,
) -> Result<Plan, String> {
    let duration = spline
        .derivative_control_points()
        .iter()
        .flat_map(|d| d.iter().zip(v_max).map(|(x, v)| x.abs() / v))
        .fold(0.0, f64::max);
    if !(duration.is_finite() && duration > 0.0) {
        return Err(format!("trajectory duration {duration} s is not positive"));
    }
    let mut waypoints = Vec::with_capacity(horizon * 7);
    for k in 0..horizon {
        waypoints.extend(spline.value(k as f64 / (horizon - 1) as f64));
    }
    let n = waypoints.len();
    for (range, target) in [(0..7, start), (n - 7..n, goal)] {
        let got = &mut waypoints[range];
        let err = got
            .iter()
            .zip(target)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if err > 1e-9 {
            return Err(format!("trajectory end is {err:.2e} rad from the query"));
        }
        got.copy_from_slice(target);
    }
    let times = (0..horizon)
        .map(|k| duration * k as f64 / (horizon - 1) as f64)
        .collect();
    Ok(Plan::new(7, times, waypoints))
}

/// D_q: raw planner paths, timed segment by segment at the velocity limits and
/// resampled.
pub struct ArmRawSolver<'a> {
    pub scene: &'a ArmScene,
    pub plan: ArmPlanConfig,
    pub horizon: usize,
}

impl SlotSolver for ArmRawSolver<'_> {
    fn solve(
        &self,
        jobs: &[SlotJob],
        done: &(dyn Fn() + Sync),
    ) -> Result<Vec<Result<Plan, String>>, DatasetError> {
        let v = velocity_limits(self.scene);
        Ok(jobs
            .par_iter()
            .map(|job| {
                let r = plan_arm(
                    self.scene.checker(),
                    &job.query.start,
                    &job.query.goal,
                    &self.plan,
                    job.seed,
                )
                .map_err(|e| e.to_string())
                .and_then(|out| out.path.map_err(|e| e.to_string()))
                .and_then(|path| {
                    let ends_exact = path.states.first().map(|q| q.as_slice())
                        == Some(job.query.start.as_slice())
                        && path.states.last().map(|q| q.as_slice())
                            == Some(job.query.goal.as_slice());
                    if !ends_exact {
                        return Err("path does not join the query's start and goal".into());
                    }
                    Ok(time_parameterize(&path.states, &v).resample_uniform(self.horizon))
                });
                done();
                r
            })
            .collect())
    }
}

/// D_p by the native optimiser: the whole pipeline per query, in parallel.
pub struct ArmNativeDpSolver<'a> {
    pub scene: &'a ArmScene,
    pub pipeline: PipelineConfig,
    pub horizon: usize,
}

impl SlotSolver for ArmNativeDpSolver<'_> {
    fn solve(
        &self,
        jobs: &[SlotJob],
        done: &(dyn Fn() + Sync),
    ) -> Result<Vec<Result<Plan, String>>, DatasetError> {
        let v = velocity_limits(self.scene);
        let t = &self.pipeline.trajopt;
        let basis = BsplineBasis::new(t.order, t.control_points);
        Ok(jobs
            .par_iter()
            .map(|job| {
                let q = &job.query;
                let r = solve_query(
                    self.scene.checker(),
                    &q.start,
                    &q.goal,
                    &self.pipeline,
                    job.seed,
                );
                let out = if r.status == "solved" {
                    let spline = Bspline {
                        basis: basis.clone(),
                        control_points: r.control_points,
                    };
                    time_spline(&spline, &v, &q.start, &q.goal, self.horizon)
                } else if let Some(error) = &r.error {
                    // No initial path: the planner's own reason. At the iteration cap
                    // it names no time, so the manifest's failure records reproduce.
                    Err(format!("trajopt {}: {error}", r.status))
                } else {
                    Err(format!(
                        "trajopt {} (min sample distance {})",
                        r.status,
                        r.min_sample_distance
                            .map_or("-".into(), |d| format!("{d:.4} m"))
                    ))
                };
                done();
                out
            })
            .collect())
    }
}

/// D_p by Drake: initial curves natively (planner + shortcutting, in parallel), then
/// Drake's KTO in worker processes, each answer judged by our checks.
pub struct ArmDrakeDpSolver<'a> {
    pub scene: &'a ArmScene,
    pub pipeline: PipelineConfig,
    pub pool: WorkerPool,
    pub horizon: usize,
}

impl<'a> ArmDrakeDpSolver<'a> {
    /// The solver for `dp`'s pipeline and Drake settings, with its worker pool started
    /// from `rt` (workers start on first use; each job may take twice the solver's
    /// time limit plus a minute before it counts as lost).
    pub fn new(scene: &'a ArmScene, dp: &ArmDpConfig, horizon: usize, rt: &Runtime) -> Self {
        let init = WorkerInit::DrakeKto {
            scene: Box::new(scene.spec().clone()),
            config: dp.drake.clone(),
            trajopt: Box::new(dp.pipeline.trajopt.clone()),
        };
        let timeout = Duration::from_secs_f64(dp.drake.time_limit_s * 2.0 + 60.0);
        Self {
            scene,
            pipeline: dp.pipeline.clone(),
            pool: pool(rt, &init, timeout),
            horizon,
        }
    }
}

impl SlotSolver for ArmDrakeDpSolver<'_> {
    fn solve(
        &self,
        jobs: &[SlotJob],
        done: &(dyn Fn() + Sync),
    ) -> Result<Vec<Result<Plan, String>>, DatasetError> {
        let v = velocity_limits(self.scene);
        let t = &self.pipeline.trajopt;
        let basis = BsplineBasis::new(t.order, t.control_points);
        let robot = self.scene.robot();
        let guesses: Vec<Result<Vec<Vec<f64>>, String>> = jobs
            .par_iter()
            .map(|job| {
                let q = &job.query;
                let path = plan_arm(
                    self.scene.checker(),
                    &q.start,
                    &q.goal,
                    &self.pipeline.plan,
                    job.seed,
                )
                .map_err(|e| e.to_string())?
                .path
                .map_err(|e| format!("plan_failed: {e}"))?;
                let states: Vec<Vec<f64>> = path.states.iter().map(|s| s.to_vec()).collect();
                Ok(initial_control_points(
                    &basis,
                    &states,
                    robot.lower(),
                    robot.upper(),
                ))
            })
            .collect();
        let requests: Vec<WorkerRequest> = guesses
            .iter()
            .enumerate()
            .filter_map(|(k, g)| {
                g.as_ref()
                    .ok()
                    .map(|g| WorkerRequest::kto(k as u64, g.clone()))
            })
            .collect();
        for g in &guesses {
            if g.is_err() {
                done();
            }
        }
        // Answers come back in request order, which is job order.
        let mut answers = self.pool.run(&requests, done)?.into_iter();
        let out = guesses
            .into_iter()
            .zip(jobs)
            .map(|(guess, job)| {
                guess?;
                let answer = answers.next().expect("one answer per request");
                let q = &job.query;
                let judged =
                    judge_drake(self.scene.checker(), &basis, t, (&q.start, &q.goal), answer);
                match (judged.status, judged.spline) {
                    ("solved", Some(spline)) => {
                        time_spline(&spline, &v, &job.query.start, &job.query.goal, self.horizon)
                    }
                    (status, _) => Err(format!("drake {status} ({})", judged.result)),
                }
            })
            .collect();
        Ok(out)
    }
}

fn spec(
    name: &str,
    count: usize,
    generator: GeneratorInfo,
    c: &ArmCommonConfig,
    stream: u64,
) -> SlotSpec {
    SlotSpec {
        name: name.into(),
        count,
        generator,
        seed: c.seed,
        query_stream: stream,
        horizon: c.horizon,
        shard_size: c.shard_size,
        max_attempts: c.max_attempts,
    }
}

/// The arm's D_p (trajectory optimisation) or D_q (raw RRTConnect) dataset as a job:
/// what [`generate_arm_datasets`] runs, and what a distributed worker builds to
/// generate one shard of it.
pub fn arm_job<'a>(
    scene: &'a ArmScene,
    cfg: &ArmDatasetsConfig,
    rt: &Runtime,
    which: Which,
) -> Result<DatasetJob<'a>, DatasetError> {
    cfg.validate()?;
    let c = &cfg.common;
    let entry = arm_entry(scene);
    let source = Box::new(ArmQueries {
        scene,
        config: c.queries.clone(),
    });
    let common = serde_json::to_value(c).expect("serialisable");
    let velocity = scene.robot().velocity_limits().to_vec();
    if which == Which::Dp {
        let (dp_name, dp_backend) = match cfg.dp.solver {
            ArmDpSolver::Native => ("trajopt", "native"),
            ArmDpSolver::Drake => ("kinematic_trajectory_optimization", "drake"),
        };
        let mut dp_params = serde_json::json!({
            "dp": { "count": cfg.dp.count, "solver": cfg.dp.solver, "pipeline": cfg.dp.pipeline },
            "common": common,
            "velocity_limits": velocity,
            "time_parameterization": "uniform time scaling of the B-spline at the velocity limits",
        });
        if cfg.dp.solver == ArmDpSolver::Drake {
            dp_params["dp"]["drake"] = serde_json::to_value(&cfg.dp.drake).expect("serialisable");
        }
        let dp_spec = spec(
            "dp",
            cfg.dp.count,
            GeneratorInfo {
                name: dp_name.into(),
                backend: dp_backend.into(),
                params: dp_params,
            },
            c,
            DP_QUERY_STREAM,
        );
        let solver: Box<dyn SlotSolver + 'a> = match cfg.dp.solver {
            ArmDpSolver::Native => Box::new(ArmNativeDpSolver {
                scene,
                pipeline: cfg.dp.pipeline.clone(),
                horizon: c.horizon,
            }),
            ArmDpSolver::Drake => Box::new(ArmDrakeDpSolver::new(scene, &cfg.dp, c.horizon, rt)),
        };
        return Ok(DatasetJob {
            entry,
            spec: dp_spec,
            source,
            solver,
        });
    }
    let dq_spec = spec(
        "dq",
        cfg.dq.count,
        GeneratorInfo {
            name: "rrt_connect".into(),
            backend: match cfg.dq.plan.planner {
                ArmPlannerKind::NativeRrtConnect => "native",
                ArmPlannerKind::OmplRrtConnect => "ompl",
            }
            .into(),
            params: serde_json::json!({
                "dq": cfg.dq,
                "common": common,
                "velocity_limits": velocity,
                "time_parameterization": "each segment at the highest speed within the velocity limits",
            }),
        },
        c,
        DQ_QUERY_STREAM,
    );
    Ok(DatasetJob {
        entry,
        spec: dq_spec,
        source,
        solver: Box::new(ArmRawSolver {
            scene,
            plan: cfg.dq.plan.clone(),
            horizon: c.horizon,
        }),
    })
}

/// Generates (or resumes) `out/dp` and `out/dq` on `scene`.
pub fn generate_arm_datasets(
    out: &Path,
    scene: &ArmScene,
    cfg: &ArmDatasetsConfig,
    rt: &Runtime,
) -> Result<GenerationReport, DatasetError> {
    generate_pair(out, rt, |which| arm_job(scene, cfg, rt, which))
}
