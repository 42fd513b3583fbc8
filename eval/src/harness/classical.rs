//! Sampled and optimised planners on the same held-out queries and metrics as the
//! neural planner, plus their planning time, so one report compares them side by side.
//!
//! Each query is planned alone (as a planner is called), its answer timed at the URDF's
//! velocity limits and resampled to the planner horizon exactly as the datasets are, and
//! checked by the environment's plan check. A query the planner fails counts as a
//! failure; its plan is absent (`planned = 0` in `plans.safetensors`).

use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

use ambient_datasets::arm::{ArmDatasetsConfig, ArmDrakeDpSolver, ArmNativeDpSolver, ArmRawSolver};
use ambient_datasets::generate::Runtime;
use ambient_datasets::slots::{SlotJob, SlotQuery, SlotSolver};
use ambient_planners::arm_plan::{ArmPlanConfig, ArmPlannerKind};
use ambient_planners::shortcut::SimplifyConfig;
use ambient_scenes::arm::ArmScene;
use ambient_scenes::seed::derive_seed;

use super::error::{bail, Context, HarnessError, Result};
use super::evaluate::{
    eval_queries, write_plans, write_report, EvalConfig, EvalReport, PlanningTime, SceneRef,
};
use crate::environment::{ArmEnvironment, Environment, ShownPlan};
use crate::{mean_se, summarize, PlanCheck, Smoothness};

/// Seed stream of the classical planners' random seeds (distinct from the sampler's).
const CLASSICAL_SEED_STREAM: u64 = 0x0063_6c61_7373; // "class"

/// A classical arm planner, as `ambient eval --planner` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClassicalPlanner {
    /// Raw native RRTConnect paths (D_q's planner).
    NativeRrtConnect,
    /// Raw OMPL RRTConnect paths, our validity checker.
    OmplRrtConnect,
    /// Native RRTConnect, then vertex reduction and random shortcuts.
    Shortcut,
    /// The D_p pipeline: shortcut RRTConnect, then native trajectory optimisation.
    TrajoptNative,
    /// The same, with Drake's KinematicTrajectoryOptimization in worker processes.
    TrajoptDrake,
}

impl ClassicalPlanner {
    /// Every planner, in report order.
    pub const ALL: [ClassicalPlanner; 5] = [
        ClassicalPlanner::NativeRrtConnect,
        ClassicalPlanner::OmplRrtConnect,
        ClassicalPlanner::Shortcut,
        ClassicalPlanner::TrajoptNative,
        ClassicalPlanner::TrajoptDrake,
    ];

    /// The name `--planner` takes.
    pub fn name(self) -> &'static str {
        match self {
            ClassicalPlanner::NativeRrtConnect => "native-rrt-connect",
            ClassicalPlanner::OmplRrtConnect => "ompl-rrt-connect",
            ClassicalPlanner::Shortcut => "shortcut",
            ClassicalPlanner::TrajoptNative => "trajopt-native",
            ClassicalPlanner::TrajoptDrake => "trajopt-drake",
        }
    }

    /// The planner named `name`.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// Plans every query of `config` with `planner` on the arm scene of `env`, and writes
/// `eval.json` (with the planning time) and `plans.safetensors` into `out`. The
/// datasets' settings (`data`: planner, pipeline, Drake, horizon) are the ones used, so
/// a planner is scored exactly as its dataset was made. `runtime` is needed for OMPL and
/// Drake (worker processes).
pub fn evaluate_classical(
    env: &ArmEnvironment,
    planner: ClassicalPlanner,
    data: &ArmDatasetsConfig,
    config: &EvalConfig,
    runtime: Option<&Runtime>,
    out: &Path,
) -> Result<EvalReport> {
    if config.queries == 0 {
        bail!("--queries must be at least 1");
    }
    if config.best_of != 1 {
        bail!(
            "--best-of {}: a classical planner answers each query once",
            config.best_of
        );
    }
    let started = Instant::now();
    let scene: &ArmScene = env.scene();
    let horizon = data.common.horizon;
    let raw = |plan: ArmPlanConfig| ArmRawSolver {
        scene,
        plan,
        horizon,
    };
    let needs_runtime = || -> Result<&Runtime> {
        runtime.ok_or_else(|| {
            HarnessError::Invalid(format!(
                "--planner {}: needs worker processes, but no runtime was given",
                planner.name()
            ))
        })
    };
    let solver: Box<dyn SlotSolver + '_> = match planner {
        ClassicalPlanner::NativeRrtConnect => Box::new(raw(ArmPlanConfig {
            planner: ArmPlannerKind::NativeRrtConnect,
            ..data.dq.plan.clone()
        })),
        ClassicalPlanner::OmplRrtConnect => Box::new(raw(ArmPlanConfig {
            planner: ArmPlannerKind::OmplRrtConnect,
            ..data.dq.plan.clone()
        })),
        ClassicalPlanner::Shortcut => Box::new(raw(ArmPlanConfig {
            planner: ArmPlannerKind::NativeRrtConnect,
            simplify: Some(SimplifyConfig::default()),
            ..data.dq.plan.clone()
        })),
        ClassicalPlanner::TrajoptNative => Box::new(ArmNativeDpSolver {
            scene,
            pipeline: data.dp.pipeline.clone(),
            horizon,
        }),
        ClassicalPlanner::TrajoptDrake => Box::new(ArmDrakeDpSolver::new(
            scene,
            &data.dp,
            horizon,
            needs_runtime()?,
        )),
    };
    if planner == ClassicalPlanner::OmplRrtConnect {
        needs_runtime()?;
    }
    let queries = eval_queries(env, config)?;
    let dof = env.dof();
    let smooth = Smoothness::new(horizon);
    let bar = super::progress_bar(
        queries.len(),
        &format!(
            "{} {{bar:40}} {{pos}}/{{len}} queries [{{elapsed_precise}} < {{eta}}]",
            planner.name()
        ),
    );
    let (mut checks, mut values, mut times, mut plans, mut planned) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut failures = 0usize;
    for (i, q) in queries.iter().enumerate() {
        let job = SlotJob {
            slot: i as u64,
            attempt: 0,
            query: SlotQuery {
                start: q.start.clone(),
                goal: q.goal.clone(),
                classes: None,
            },
            seed: derive_seed(config.seed, &[CLASSICAL_SEED_STREAM, i as u64]),
        };
        let t0 = Instant::now();
        let answer = solver
            .solve(std::slice::from_ref(&job), &|| {})?
            .pop()
            .unwrap_or_else(|| Err("no answer".into()));
        times.push(t0.elapsed().as_secs_f64());
        match answer {
            Ok(plan) => {
                let w: Vec<f32> = plan.waypoints().iter().map(|&v| v as f32).collect();
                checks.push(env.check_plan(&w, q, &config.criteria));
                values.push(smooth.of_plan(&w, dof));
                plans.extend(w);
                planned.push(1u8);
            }
            Err(e) => {
                tracing::debug!("query {i}: {e}");
                failures += 1;
                checks.push(PlanCheck {
                    colliding_checks: 2 * horizon - 1,
                    max_penetration: f64::INFINITY,
                    start_error: 0.0,
                    goal_error: 0.0,
                    success: false,
                });
                values.push(0.0);
                plans.extend(std::iter::repeat_n(0.0f32, horizon * dof));
                planned.push(0u8);
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let mut metrics = summarize(&checks, &values);
    // Smoothness over every returned plan (an unplanned query has none).
    let returned: Vec<f64> = values
        .iter()
        .zip(&planned)
        .filter(|(_, &p)| p == 1)
        .map(|(v, _)| *v)
        .collect();
    metrics.smoothness_all = mean_se(&returned);
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let median_s = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    };
    let report = EvalReport {
        format: "ambient-eval".into(),
        format_version: 1,
        subject: "planner".into(),
        path: planner.name().into(),
        scene: SceneRef::of(env),
        config: config.clone(),
        rollout: None,
        candidate_metrics: Some(metrics.clone()),
        metrics,
        checkpoint_step: None,
        planning_time: Some(PlanningTime {
            median_s,
            mean: mean_se(&times),
            failures,
        }),
        wall_time_s: started.elapsed().as_secs_f64(),
    };
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let per_query: Vec<Vec<f32>> = plans
        .chunks_exact(horizon * dof)
        .map(<[f32]>::to_vec)
        .collect();
    let extra = vec![
        ("planned", tch::Tensor::from_slice(&planned)),
        ("planning_time_s", tch::Tensor::from_slice(&times)),
    ];
    let selected = vec![0i64; queries.len()];
    write_plans(
        out, &queries, dof, 1, &per_query, &selected, &checks, &values, extra,
    )?;
    let shown: Vec<ShownPlan> = (0..queries.len().min(16))
        .filter(|&i| planned[i] == 1)
        .map(|i| ShownPlan {
            plan: &plans[i * horizon * dof..(i + 1) * horizon * dof],
            dt: None,
            query: &queries[i],
            success: checks[i].success,
        })
        .collect();
    env.plot_plans(
        &shown,
        &format!("{} — first queries (grey: failed)", planner.name()),
        &out.join("plans.svg"),
    )?;
    // eval.json last: its presence marks a complete evaluation folder.
    write_report(&report, out)?;
    Ok(report)
}
