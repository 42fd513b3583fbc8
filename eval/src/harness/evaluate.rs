//! Evaluations: success, smoothness and best-of-N of a trained planner on held-out
//! queries of an [`Environment`], or of a dataset's own plans; written as `eval.json`
//! (figures and parameters), `plans.safetensors` (every candidate) and `plans.svg`.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

use ambient_datasets::atomic::write_atomic;
use ambient_datasets::{BuiltInScene, Dataset};
use ambient_nmp::diffusion::Sampler;
use ambient_nmp::policy::{pad_rollouts, resample, ChunkSpec, Policy};
use ambient_nmp::trainer::{CheckpointMeta, Trainer};
use ambient_scenes::seed::derive_seed;

use super::error::{bail, Context, HarnessError, Result};
use crate::best_of_n::{best_of_groups, pick_best};
use crate::environment::{environment_of, EnvQuery, Environment, QuerySampling, ShownPlan};
use crate::MeanSe;
use crate::{summarize, Metrics, PlanCheck, Smoothness, SuccessCriteria, TimedSmoothness};

/// Seed streams of evaluation, distinct from the dataset generators' query streams, so
/// held-out queries never reuse a training query's random stream.
const EVAL_QUERY_STREAM: u64 = 0x0065_7661_6c51; // "evalQ"
const EVAL_SAMPLE_STREAM: u64 = 0x0065_7661_6c53; // "evalS"

/// At most this many plans are denoised in one batch (memory, not results: every
/// chunk has its own seed, and the split does not depend on it).
const PLANS_PER_BATCH: usize = 2048;

/// Selected plans drawn in `plans.svg`.
const PLOTTED_QUERIES: usize = 16;

/// Planning time over the queries of a classical planner over the queries (s, wall clock, one query at a
/// time).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlanningTime {
    pub median_s: f64,
    pub mean: Option<MeanSe>,
    /// Queries the planner returned no plan for.
    pub failures: usize,
}

/// What `eval.json` records.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvalReport {
    pub format: String,
    pub format_version: u32,
    /// `checkpoint`, `dataset` or `planner` (a classical planner).
    pub subject: String,
    pub path: PathBuf,
    pub scene: SceneRef,
    pub config: EvalConfig,
    /// For a closed-loop chunk policy (or data evaluated as its training trajectories):
    /// its timing. Plans are then trajectories at `dt` and smoothness is in real time
    /// (units²/s⁴ over each trajectory's own duration); `None`: full plans at normalised
    /// duration 1 s.
    #[serde(default)]
    pub rollout: Option<ChunkSpec>,
    /// Figures over the selected plan of each query (best-of-N; N = 1: every plan).
    pub metrics: Metrics,
    /// Figures over every candidate plan (the N = 1 estimate from the same samples);
    /// absent when only the candidates that could win were checked
    /// (`config.check_all_candidates = false`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub candidate_metrics: Option<Metrics>,
    /// Training step of the checkpoint, if any.
    pub checkpoint_step: Option<usize>,
    /// For a classical planner (`subject = "planner"`): its planning time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planning_time: Option<PlanningTime>,
    pub wall_time_s: f64,
}

/// The scene an evaluation ran on.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SceneRef {
    pub name: String,
    pub hash: String,
    /// `arm` for an arm scene; absent for the maze (files from before the arm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
}

impl SceneRef {
    pub(crate) fn of(env: &dyn Environment) -> Self {
        Self {
            name: env.name().into(),
            hash: env.content_hash().into(),
            kind: (env.kind() != "maze").then(|| env.kind().to_string()),
        }
    }
}

/// Parameters of an evaluation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvalConfig {
    pub queries: usize,
    pub best_of: usize,
    pub seed: u64,
    pub query_seed: u64,
    /// The held-out query sampler's parameters.
    pub sampler: QuerySampling,
    /// The dataset the queries came from, when not sampled held-out.
    pub queries_from: Option<PathBuf>,
    /// Overrides the checkpoint's endpoint inpainting when set.
    pub inpaint_endpoints: Option<bool>,
    /// Overrides the checkpoint's diffusion sampler when set.
    #[serde(default)]
    pub diffusion_sampler: Option<Sampler>,
    /// Overrides a chunk policy's `low_pass_time_constant` (s) when set.
    #[serde(default)]
    pub low_pass_time_constant: Option<f64>,
    /// Overrides a full-plan checkpoint's `spline_projection` when set: `K` control
    /// points of the cubic B-spline each sampled plan is projected onto, 0 for none.
    #[serde(default)]
    pub spline_control_points: Option<usize>,
    pub criteria: SuccessCriteria,
    /// Fully check every candidate of best-of-N (`true`, the default: every candidate's
    /// figures are reported), or only those that can still win (`false`: the same pick,
    /// from the environment's cheap lower bounds first, [`pick_best`]; on the arm's
    /// best of 100, 2–3 candidates certified instead of 100).
    #[serde(default = "yes")]
    pub check_all_candidates: bool,
}

fn yes() -> bool {
    true
}

impl EvalConfig {
    /// `queries` held-out queries from `env`'s sampler on the evaluation stream of
    /// `seed`, `best_of` candidates each, the checkpoint's own sampling settings.
    pub fn held_out(
        env: &dyn Environment,
        queries: usize,
        best_of: usize,
        seed: u64,
        criteria: SuccessCriteria,
    ) -> Self {
        Self {
            queries,
            best_of,
            seed,
            query_seed: derive_seed(seed, &[EVAL_QUERY_STREAM]),
            sampler: env.query_sampling(),
            queries_from: None,
            inpaint_endpoints: None,
            diffusion_sampler: None,
            low_pass_time_constant: None,
            spline_control_points: None,
            criteria,
            check_all_candidates: true,
        }
    }
}

/// `name: success 97.3 % [96.1, 98.2] (n = 1000), smoothness 31.0 ± 0.4 (successful)`.
pub fn one_line(r: &EvalReport) -> String {
    let m = &r.metrics;
    let smooth = m.smoothness.map_or("n/a".into(), |s| {
        format!("{:.1} ± {:.1}", s.mean, s.standard_error)
    });
    format!(
        "{}: success {:.1} % [{:.1}, {:.1}] (n = {}, best of {}), smoothness {} over successful plans",
        r.path.display(),
        100.0 * m.success_rate,
        100.0 * m.success_ci.lower,
        100.0 * m.success_ci.upper,
        m.count,
        r.config.best_of,
        smooth
    )
}

/// The checkpoint's metadata, with a clear error when it is missing or was trained for
/// another scene or dof.
pub fn checked_meta(ckpt: &Path, env: &dyn Environment) -> Result<CheckpointMeta> {
    if !Trainer::locate(ckpt).join("checkpoint.json").exists() {
        bail!(
            "{}: no checkpoint here (checkpoint.json is missing; `ambient train` writes OUT/checkpoint)",
            ckpt.display()
        );
    }
    let meta = Trainer::read_meta(ckpt)?;
    if meta.dof != env.dof() {
        bail!(
            "{}: the checkpoint plans for dof {} but the {} scene {} has dof {}",
            ckpt.display(),
            meta.dof,
            env.kind(),
            env.name(),
            env.dof()
        );
    }
    let datasets = meta.provenance["datasets"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    for d in &datasets {
        let hash = d["scene_hash"].as_str().unwrap_or("");
        if hash != env.content_hash() {
            bail!(
                "{}: trained on scene {hash} (dataset {}), but the evaluation scene {} is {}",
                ckpt.display(),
                d["dir"],
                env.name(),
                env.content_hash()
            );
        }
    }
    Ok(meta)
}

/// The built-in scene the planner in `ckpt` runs in when no scene is named
/// ([`BuiltInScene::for_dof`] of its checkpoint); a folder without a checkpoint gives
/// the maze (evaluating it then names the missing file).
///
/// ```
/// use ambient_datasets::BuiltInScene;
/// use ambient_eval::harness::evaluate::built_in_scene_for;
/// let none = std::path::Path::new("no/such/checkpoint");
/// assert_eq!(built_in_scene_for(none).unwrap(), BuiltInScene::Maze);
/// ```
pub fn built_in_scene_for(ckpt: &Path) -> Result<BuiltInScene> {
    if !Trainer::locate(ckpt).join("checkpoint.json").exists() {
        return Ok(BuiltInScene::Maze);
    }
    Ok(BuiltInScene::for_dof(Trainer::read_meta(ckpt)?.dof))
}

/// The environment of the scene file `scene`, or else the built-in scene of the
/// checkpoint in `ckpt` ([`built_in_scene_for`]).
pub fn environment_for(scene: Option<&Path>, ckpt: &Path) -> Result<Box<dyn Environment>> {
    match scene {
        Some(path) => Ok(crate::environment::load_environment(path)
            .map_err(|e| HarnessError::Invalid(e.to_string()))?),
        None => Ok(crate::environment::environment_from(
            built_in_scene_for(ckpt)?.scene(),
        )),
    }
}

/// Samples `config.best_of` plans for each of `config.queries` held-out queries of
/// `env`, checks them, keeps the best of each query's candidates, and writes
/// `eval.json`, `plans.safetensors` and `plans.svg` into `out`.
pub fn evaluate_checkpoint(
    ckpt: &Path,
    env: &dyn Environment,
    config: &EvalConfig,
    device: tch::Device,
    out: &Path,
) -> Result<EvalReport> {
    if config.queries == 0 || config.best_of == 0 {
        bail!("--queries and --best-of must be at least 1");
    }
    let started = Instant::now();
    let meta = checked_meta(ckpt, env)?;
    let mut planner = Trainer::load_for_sampling(ckpt, device)?;
    if let Some(pin) = config.inpaint_endpoints {
        planner.config.inpaint_endpoints = pin;
    }
    if let Some(sampler) = config.diffusion_sampler {
        sampler.check().map_err(HarnessError::Invalid)?;
        planner.config.sampler = sampler;
    }
    if let Some(tau) = config.low_pass_time_constant {
        let Policy::Chunk(spec) = &mut planner.config.policy else {
            bail!(
                "{}: --low-pass-tau {tau} filters a chunk policy's executed positions, \
                 but this checkpoint plans full plans open-loop",
                ckpt.display()
            );
        };
        spec.low_pass_time_constant = tau;
        spec.check()
            .map_err(|e| HarnessError::Invalid(format!("--low-pass-tau: {e}")))?;
    }
    if let Some(k) = config.spline_control_points {
        planner
            .set_spline_projection(k)
            .map_err(|e| HarnessError::Invalid(format!("--spline-control-points {k}: {e}")))?;
    }
    let queries = eval_queries(env, config)?;
    let (n, dof) = (config.best_of, env.dof());
    let rollout = match planner.config.policy {
        Policy::Chunk(spec) => Some(spec),
        Policy::FullPlan => None,
    };
    let smooth = Smoothness::new(planner.plan_horizon());
    let mut timed = TimedSmoothness::default();
    let per_batch = (PLANS_PER_BATCH / n).max(1);
    let bar = super::progress_bar(
        queries.len(),
        "eval {bar:40} {pos}/{len} queries [{elapsed_precise} < {eta}]",
    );
    // Query-major candidates, each a row-major [L, dof] plan (L = H for full plans).
    let mut all_plans: Vec<Vec<f32>> = Vec::with_capacity(queries.len() * n);
    let mut selected = Vec::new();
    let mut candidates: Vec<(PlanCheck, f64)> = Vec::new();
    let mut chosen: Vec<(PlanCheck, f64)> = Vec::new();
    // Per candidate: whether it was fully checked (all are, unless only the candidates
    // that could win are checked).
    let mut certified: Vec<u8> = Vec::new();
    for (chunk_index, chunk) in queries.chunks(per_batch).enumerate() {
        let starts: Vec<f32> = chunk
            .iter()
            .flat_map(|q| q.start.iter().map(|&v| v as f32))
            .collect();
        let goals: Vec<f32> = chunk
            .iter()
            .flat_map(|q| q.goal.iter().map(|&v| v as f32))
            .collect();
        let seed = derive_seed(config.seed, &[EVAL_SAMPLE_STREAM, chunk_index as u64]);
        let plans: Vec<Vec<f32>> = match rollout {
            Some(_) => planner.rollout(&starts, &goals, n, seed, config.criteria.goal_tolerance)?,
            None => {
                let flat =
                    Vec::<f32>::try_from(planner.sample(&starts, &goals, n, seed)?.flatten(0, -1))?;
                flat.chunks_exact(planner.plan_horizon() * dof)
                    .map(<[f32]>::to_vec)
                    .collect()
            }
        };
        let mut smoothness_of = |plan: &[f32]| match rollout {
            Some(spec) => timed.of_trajectory(plan, dof, spec.dt),
            None => smooth.of_plan(plan, dof),
        };
        if config.check_all_candidates || n == 1 {
            // Checking dominates for the arm (certified segments): best_of_groups checks
            // the candidates in parallel.
            let scored = best_of_groups(
                &plans,
                n,
                |i, plan| env.check_plan(plan, &chunk[i / n], &config.criteria),
                smoothness_of,
            );
            selected.extend(scored.selected.iter().map(|&k| k as i64));
            chosen.extend(scored.picked());
            candidates.extend(scored.checks.iter().copied().zip(scored.smoothness));
        } else {
            for (query, group) in chunk.iter().zip(plans.chunks(n)) {
                let pick = pick_best(
                    group,
                    |plan| env.check_bound(plan, query, &config.criteria),
                    |plan| env.check_plan(plan, query, &config.criteria),
                    &mut smoothness_of,
                    rayon::current_num_threads(),
                );
                selected.push(pick.index as i64);
                chosen.push((pick.check, pick.smoothness));
                for ((full, bound), value) in pick
                    .checks
                    .iter()
                    .zip(&pick.bounds)
                    .zip(&pick.smoothness_of)
                {
                    certified.push(u8::from(full.is_some()));
                    // An uncertified candidate is stored as its lower bound, not a success.
                    let check = full.unwrap_or(PlanCheck {
                        colliding_checks: bound.colliding_checks,
                        max_penetration: bound.max_penetration,
                        start_error: f64::NAN,
                        goal_error: f64::NAN,
                        success: false,
                    });
                    candidates.push((check, *value));
                }
            }
        }
        all_plans.extend(plans);
        bar.inc(chunk.len() as u64);
    }
    bar.finish_and_clear();
    let (cc, cs): (Vec<_>, Vec<_>) = candidates.iter().copied().unzip();
    let (sc, ss): (Vec<_>, Vec<_>) = chosen.iter().copied().unzip();
    let report = EvalReport {
        format: "ambient-eval".into(),
        format_version: 1,
        subject: "checkpoint".into(),
        path: ckpt.to_path_buf(),
        scene: SceneRef::of(env),
        config: config.clone(),
        rollout,
        metrics: summarize(&sc, &ss),
        candidate_metrics: certified.is_empty().then(|| summarize(&cc, &cs)),
        checkpoint_step: Some(meta.step),
        planning_time: None,
        wall_time_s: started.elapsed().as_secs_f64(),
    };
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    write_plans(
        out,
        &queries,
        dof,
        n,
        &all_plans,
        &selected,
        &cc,
        &cs,
        certified_tensor(&certified, queries.len(), n),
    )?;
    let shown: Vec<ShownPlan> = queries
        .iter()
        .zip(&selected)
        .zip(&chosen)
        .enumerate()
        .take(PLOTTED_QUERIES)
        .map(|(qi, ((q, &best), (check, _)))| ShownPlan {
            plan: &all_plans[qi * n + best as usize],
            dt: rollout.map(|s| s.dt),
            query: q,
            success: check.success,
        })
        .collect();
    let title = format!(
        "{} — first {} queries (grey: failed)",
        ckpt.display(),
        shown.len()
    );
    env.plot_plans(&shown, &title, &out.join("plans.svg"))?;
    // eval.json last: its presence marks a complete evaluation folder (and what
    // `cached_or_evaluate` trusts).
    write_report(&report, out)?;
    Ok(report)
}

/// `certified` (`[queries, N]`, 1 where a candidate was fully checked) for
/// `plans.safetensors`, when only some were; nothing when all were.
fn certified_tensor(
    certified: &[u8],
    queries: usize,
    n: usize,
) -> Vec<(&'static str, tch::Tensor)> {
    if certified.is_empty() {
        return Vec::new();
    }
    vec![(
        "certified",
        tch::Tensor::from_slice(certified).reshape([queries as i64, n as i64]),
    )]
}

/// Writes every candidate with its checks, and the `extra` tensors, into
/// `out/plans.safetensors` (atomically).
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_plans(
    out: &Path,
    queries: &[EnvQuery],
    dof: usize,
    n: usize,
    all_plans: &[Vec<f32>],
    selected: &[i64],
    checks: &[PlanCheck],
    smoothness: &[f64],
    extra: Vec<(&str, tch::Tensor)>,
) -> Result<()> {
    let (q, d, n64) = (queries.len() as i64, dof as i64, n as i64);
    let flat = |f: fn(&EnvQuery) -> &Vec<f64>| -> Vec<f32> {
        queries
            .iter()
            .flat_map(|x| f(x).iter().map(|&v| v as f32))
            .collect()
    };
    // Rollouts differ in length: each is padded with its last position.
    let (padded, lengths, longest) = pad_rollouts(all_plans, dof);
    let mut tensors = vec![
        (
            "starts",
            tch::Tensor::from_slice(&flat(|x| &x.start)).reshape([q, d]),
        ),
        (
            "goals",
            tch::Tensor::from_slice(&flat(|x| &x.goal)).reshape([q, d]),
        ),
        (
            "plans",
            tch::Tensor::from_slice(&padded).reshape([q, n64, longest as i64, d]),
        ),
        (
            "lengths",
            tch::Tensor::from_slice(&lengths).reshape([q, n64]),
        ),
        ("selected", tch::Tensor::from_slice(selected)),
        (
            "success",
            tch::Tensor::from_slice(&checks.iter().map(|c| c.success as u8).collect::<Vec<_>>())
                .reshape([q, n64]),
        ),
        (
            "colliding_checks",
            tch::Tensor::from_slice(
                &checks
                    .iter()
                    .map(|c| c.colliding_checks as i64)
                    .collect::<Vec<_>>(),
            )
            .reshape([q, n64]),
        ),
        (
            "max_penetration",
            tch::Tensor::from_slice(&checks.iter().map(|c| c.max_penetration).collect::<Vec<_>>())
                .reshape([q, n64]),
        ),
        (
            "smoothness",
            tch::Tensor::from_slice(smoothness).reshape([q, n64]),
        ),
    ];
    tensors.extend(extra);
    let plans_path = out.join("plans.safetensors");
    ambient_nmp::tensor_file::write_atomic(&tensors, &plans_path)
        .with_context(|| format!("{}: cannot write", plans_path.display()))
}

/// The held-out queries of `config`, or the first ones of `config.queries_from`.
pub fn eval_queries(env: &dyn Environment, config: &EvalConfig) -> Result<Vec<EnvQuery>> {
    let Some(dir) = &config.queries_from else {
        return Ok(env.held_out_queries(config.queries, config.query_seed)?);
    };
    let ds = Dataset::open(dir)?;
    if ds.scene().content_hash() != env.content_hash() {
        bail!(
            "{}: the dataset's scene is not the evaluation scene {} ({})",
            dir.display(),
            env.name(),
            env.content_hash()
        );
    }
    let p = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
    Ok(ds
        .iter()
        .take(config.queries)
        .map(|s| EnvQuery {
            start: p(s.start),
            goal: p(s.goal),
        })
        .collect())
}

/// Checks every plan of a dataset against its own query (no selection), with `criteria`
/// or, when `None`, the environment's defaults. With `rollout`, smoothness is that of
/// the trajectories a chunk policy trains on (each plan resampled at `dt`, in real
/// time), so it compares with that policy's rollouts.
pub fn evaluate_dataset(
    dir: &Path,
    criteria: Option<&SuccessCriteria>,
    rollout: Option<ChunkSpec>,
) -> Result<EvalReport> {
    let started = Instant::now();
    let ds = Dataset::open(dir)?;
    let env = environment_of(ds.scene());
    let criteria = criteria.copied().unwrap_or_else(|| env.default_criteria());
    let dof = ds.dof();
    if dof != env.dof() {
        bail!(
            "{}: plans of dof {dof} on a {} scene of dof {}",
            dir.display(),
            env.kind(),
            env.dof()
        );
    }
    let samples: Vec<_> = ds.iter().collect();
    if samples.is_empty() {
        bail!("{}: the dataset has no plans", dir.display());
    }
    let checks: Vec<PlanCheck> = samples
        .par_iter()
        .map(|s| {
            let p = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
            let query = EnvQuery {
                start: p(s.start),
                goal: p(s.goal),
            };
            env.check_plan(s.plan, &query, &criteria)
        })
        .collect();
    let smooth = Smoothness::new(ds.horizon());
    let mut timed = TimedSmoothness::default();
    let values: Vec<f64> = samples
        .iter()
        .map(|s| match rollout {
            Some(spec) => timed.of_trajectory(
                &resample(s.plan, dof, s.duration as f64, spec.dt),
                dof,
                spec.dt,
            ),
            None => smooth.of_plan(s.plan, dof),
        })
        .collect();
    let metrics = summarize(&checks, &values);
    Ok(EvalReport {
        format: "ambient-eval".into(),
        format_version: 1,
        subject: "dataset".into(),
        path: dir.to_path_buf(),
        scene: SceneRef::of(env.as_ref()),
        config: EvalConfig {
            queries: ds.len(),
            best_of: 1,
            seed: ds.manifest().seed,
            query_seed: ds.manifest().seed,
            sampler: env.query_sampling(),
            queries_from: Some(dir.to_path_buf()),
            inpaint_endpoints: None,
            diffusion_sampler: None,
            low_pass_time_constant: None,
            spline_control_points: None,
            criteria,
            check_all_candidates: true,
        },
        rollout,
        candidate_metrics: Some(metrics.clone()),
        metrics,
        checkpoint_step: None,
        planning_time: None,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

/// Writes `out/eval.json` (atomically).
pub fn write_report(report: &EvalReport, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let path = out.join("eval.json");
    let text = serde_json::to_string_pretty(report)?;
    write_atomic(&path, text.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))
}
