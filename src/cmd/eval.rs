//! `ambient eval`: success, smoothness and best-of-N of a trained planner on held-out
//! queries, or of a dataset's own plans (`ambient_eval::harness` does the work).

use anyhow::{bail, Result};
use clap::Args;
use std::path::{Path, PathBuf};

use ambient_datasets::arm::ArmDatasetsConfig;
use ambient_eval::environment::{ArmEnvironment, Environment};
use ambient_eval::harness::{
    evaluate_checkpoint, evaluate_classical, evaluate_dataset, one_line, write_report,
    ClassicalPlanner, EvalConfig,
};
use ambient_eval::SuccessCriteria;
use ambient_nmp::diffusion::Sampler;
use ambient_nmp::policy::ChunkSpec;

#[derive(Args)]
pub struct EvalArgs {
    /// Checkpoint folder (holding checkpoint.json).
    #[arg(long, conflicts_with_all = ["dataset", "planner"], required_unless_present_any = ["dataset", "planner"])]
    checkpoint: Option<PathBuf>,
    /// Score a classical arm planner on the same held-out queries instead:
    /// native-rrt-connect, ompl-rrt-connect, shortcut, trajopt-native or trajopt-drake
    /// (with the dataset generator's settings, or those of `--planner-config`).
    #[arg(long, conflicts_with = "dataset")]
    planner: Option<String>,
    /// TOML `ArmDatasetsConfig` whose planner, pipeline and Drake settings `--planner`
    /// uses (default: `ambient generate shelf`'s).
    #[arg(long, requires = "planner")]
    planner_config: Option<PathBuf>,
    /// Worker processes for OMPL and Drake planners.
    #[arg(long, default_value_t = 1)]
    workers: usize,
    /// Evaluate a dataset's own plans against their queries instead.
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Scene file (maze or arm) the checkpoint must have been trained on (default: the
    /// paper's maze for a 2-D planner, the built-in shelf for a 7-DoF one).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Held-out queries.
    #[arg(long, default_value_t = 1000)]
    queries: usize,
    /// Plans sampled per query; the best is kept (1: the plain planner).
    #[arg(long, default_value_t = 1)]
    best_of: usize,
    /// Fully check only the candidates that can still win best-of-N, after a cheap lower
    /// bound of every candidate: the same pick, in a fraction of the checking (on the
    /// arm's best of 100, 2–3 candidates certified instead of 100), but the candidates'
    /// own figures (`candidate_metrics`) are not reported.
    #[arg(long, conflicts_with_all = ["dataset", "planner"])]
    pick_only: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Take the queries from this dataset's (start, goal) pairs instead (e.g. the training
    /// set, to separate fitting from generalisation); the first `--queries` are used.
    #[arg(long, conflicts_with = "dataset")]
    queries_from: Option<PathBuf>,
    /// Goal (and start) tolerance (m for the maze, rad for the arm; default: the
    /// paper's, 0.15 m and 0.2 rad).
    #[arg(long)]
    goal_tolerance: Option<f64>,
    /// Largest allowed penetration, m (default: the paper's, 0 for the maze and 0.02
    /// for the arm).
    #[arg(long)]
    penetration: Option<f64>,
    /// Pin sampled plans' endpoints to the query (inpainting); default: the checkpoint's
    /// `inpaint_endpoints`.
    #[arg(long)]
    inpaint_endpoints: Option<bool>,
    /// Reverse process used to sample: `ddim:K` or `dpm2m:K` (K network calls) or `ddpm`
    /// (all T ancestral steps), then optional `,grid=leading|trailing|linspace|karras`,
    /// `,final=P` (P extra calls at t = 0), and for DDIM `,eta=E,eta_tail=N` (a
    /// stochastic tail); e.g. `ddim:10,grid=karras`. Default: the checkpoint's `sampler`.
    #[arg(long, value_parser = super::parse_sampler)]
    diffusion_sampler: Option<Sampler>,
    /// Execute a chunk policy's positions through a first-order low-pass filter of this
    /// time constant, s (0: as sampled, as the paper's filter is off); default: the
    /// checkpoint's `low_pass_time_constant`.
    #[arg(long, value_name = "SECONDS", conflicts_with = "dataset")]
    low_pass_tau: Option<f64>,
    /// Project each sampled full plan onto the cubic B-spline with K control points and
    /// the same ends, least squares (0: plans as sampled); default: the checkpoint's
    /// `spline_projection`.
    #[arg(long, value_name = "K", conflicts_with = "dataset")]
    spline_control_points: Option<usize>,
    /// With --dataset: measure smoothness on the plans resampled at the default chunk
    /// policy's control period, in real time, as a closed-loop evaluation reports it.
    #[arg(long, requires = "dataset")]
    rollout: bool,
    /// Output folder for eval.json (and plans.safetensors).
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long, default_value = "cpu")]
    device: String,
}

/// The environment's criteria with the flags applied.
fn criteria(env: &dyn Environment, a: &EvalArgs) -> Result<SuccessCriteria> {
    env.default_criteria()
        .with_overrides(
            a.penetration,
            a.goal_tolerance,
            ["--penetration", "--goal-tolerance"],
        )
        .map_err(anyhow::Error::msg)
}

pub fn run(a: EvalArgs) -> Result<()> {
    let report = if let Some(name) = &a.planner {
        let Some(planner) = ClassicalPlanner::parse(name) else {
            let names: Vec<&str> = ClassicalPlanner::ALL.iter().map(|p| p.name()).collect();
            bail!("--planner {name:?}: expected one of {}", names.join(", "));
        };
        let scene = super::load_arm_scene(a.scene.as_deref())?;
        let env = ArmEnvironment::new(scene);
        let data: ArmDatasetsConfig = match &a.planner_config {
            Some(p) => super::read_config(p)?,
            None => ArmDatasetsConfig::default(),
        };
        let criteria = criteria(&env, &a)?;
        let config = EvalConfig {
            queries_from: a.queries_from.clone(),
            ..EvalConfig::held_out(&env, a.queries, a.best_of, a.seed, criteria)
        };
        let out = a
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("eval-{}", planner.name())));
        let rt = super::runtime(Some(a.workers))?;
        evaluate_classical(&env, planner, &data, &config, Some(&rt), &out)?
    } else if let Some(dir) = &a.dataset {
        let out = a.out.clone().unwrap_or_else(|| dir.join("eval"));
        let ds = ambient_datasets::Dataset::open(dir)?;
        let env = ambient_eval::environment::environment_of(ds.scene());
        let criteria = criteria(env.as_ref(), &a)?;
        let report = evaluate_dataset(dir, Some(&criteria), a.rollout.then(ChunkSpec::default))?;
        write_report(&report, &out)?;
        report
    } else {
        let ckpt = a.checkpoint.as_ref().expect("clap requires one of them");
        let out = a.out.clone().unwrap_or_else(|| {
            ckpt.parent()
                .unwrap_or(Path::new("."))
                .join(format!("eval-best-of-{}", a.best_of))
        });
        let env = super::environment(a.scene.as_deref(), ckpt)?;
        let criteria = criteria(env.as_ref(), &a)?;
        let config = EvalConfig {
            queries_from: a.queries_from.clone(),
            inpaint_endpoints: a.inpaint_endpoints,
            diffusion_sampler: a.diffusion_sampler,
            low_pass_time_constant: a.low_pass_tau,
            spline_control_points: a.spline_control_points,
            check_all_candidates: !a.pick_only,
            ..EvalConfig::held_out(env.as_ref(), a.queries, a.best_of, a.seed, criteria)
        };
        evaluate_checkpoint(ckpt, env.as_ref(), &config, super::device(&a.device)?, &out)?
    };
    match &report.planning_time {
        Some(t) => println!(
            "{}; planning time median {:.1} ms, {} of {} queries unplanned",
            one_line(&report),
            1e3 * t.median_s,
            t.failures,
            report.metrics.count
        ),
        None => println!("{}", one_line(&report)),
    }
    Ok(())
}
