//! `ambient eval`: success, smoothness and best-of-N of a trained planner on held-out
//! queries, or of a dataset's own plans.

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

use ambient_datasets::atomic::write_atomic;
use ambient_datasets::plot::{plot_panels, Panel, PanelPlan};
use ambient_datasets::Dataset;
use ambient_eval::{
    check_maze_plan, select_best, summarize, Metrics, PlanCheck, Smoothness, SuccessCriteria,
    TimedSmoothness,
};
use ambient_nmp::diffusion::Sampler;
use ambient_nmp::policy::{pad_rollouts, resample, ChunkSpec, Policy};
use ambient_nmp::trainer::{CheckpointMeta, Trainer};
use ambient_scenes::seed::derive_seed;
use ambient_scenes::{Maze, Query, QuerySampler, SamplerConfig};

/// Seed streams of evaluation, distinct from the dataset generator's (which draws its
/// queries from `derive_seed(seed, [QUERY_STREAM = 0x51554552_59, attempt])`), so held-out
/// queries never reuse a
/// training query's random stream.
const EVAL_QUERY_STREAM: u64 = 0x0065_7661_6c51; // "evalQ"
const EVAL_SAMPLE_STREAM: u64 = 0x0065_7661_6c53; // "evalS"

/// At most this many plans are denoised in one batch (memory, not results: every
/// chunk has its own seed, and the split does not depend on it).
const PLANS_PER_BATCH: usize = 2048;

/// Selected plans drawn in `plans.svg`.
const PLOTTED_QUERIES: usize = 16;

#[derive(Args)]
pub struct EvalArgs {
    /// Checkpoint folder (holding checkpoint.json).
    #[arg(long, conflicts_with = "dataset", required_unless_present = "dataset")]
    checkpoint: Option<PathBuf>,
    /// Evaluate a dataset's own plans against their queries instead.
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Scene file the checkpoint must have been trained on (default: the paper's maze).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Held-out queries.
    #[arg(long, default_value_t = 1000)]
    queries: usize,
    /// Plans sampled per query; the best is kept (1: the plain planner).
    #[arg(long, default_value_t = 1)]
    best_of: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Take the queries from this dataset's (start, goal) pairs instead (e.g. the training
    /// set, to separate fitting from generalisation); the first `--queries` are used.
    #[arg(long, conflicts_with = "dataset")]
    queries_from: Option<PathBuf>,
    /// Goal (and start) tolerance, m.
    #[arg(long, default_value_t = 0.15)]
    goal_tolerance: f64,
    /// Pin sampled plans' endpoints to the query (inpainting); default: the checkpoint's
    /// `inpaint_endpoints`.
    #[arg(long)]
    inpaint_endpoints: Option<bool>,
    /// Reverse process used to sample: `ddim:K` (K evenly spaced DDIM steps) or `ddpm`
    /// (all T ancestral steps, T / K times the network calls); default: the
    /// checkpoint's `sampler`.
    #[arg(long, value_parser = parse_sampler)]
    diffusion_sampler: Option<Sampler>,
    /// Execute a chunk policy's positions through a first-order low-pass filter of this
    /// time constant, s (0: as sampled, as the paper's filter is off); default: the
    /// checkpoint's `low_pass_time_constant`.
    #[arg(long, value_name = "SECONDS", conflicts_with = "dataset")]
    low_pass_tau: Option<f64>,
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

/// What `eval.json` records.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvalReport {
    pub format: String,
    pub format_version: u32,
    /// `checkpoint` or `dataset`.
    pub subject: String,
    pub path: PathBuf,
    pub scene: SceneRef,
    pub config: EvalConfig,
    /// For a closed-loop chunk policy (or data evaluated as its training trajectories):
    /// its timing. Plans are then trajectories at `dt` and smoothness is in real time
    /// (m²/s⁴ over each trajectory's own duration); `None`: full plans at normalised
    /// duration 1 s.
    #[serde(default)]
    pub rollout: Option<ChunkSpec>,
    /// Figures over the selected plan of each query (best-of-N; N = 1: every plan).
    pub metrics: Metrics,
    /// Figures over every candidate plan (the N = 1 estimate from the same samples).
    pub candidate_metrics: Metrics,
    /// Training step of the checkpoint, if any.
    pub checkpoint_step: Option<usize>,
    pub wall_time_s: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SceneRef {
    pub name: String,
    pub hash: String,
}

/// Parameters of an evaluation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvalConfig {
    pub queries: usize,
    pub best_of: usize,
    pub seed: u64,
    pub query_seed: u64,
    pub sampler: SamplerConfig,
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
    pub criteria: SuccessCriteria,
}

/// `ddim:K` or `ddpm`, as `--diffusion-sampler` takes it.
fn parse_sampler(text: &str) -> std::result::Result<Sampler, String> {
    match text.split_once(':') {
        None if text == "ddpm" => Ok(Sampler::Ddpm),
        Some(("ddim", k)) => match k.parse::<usize>() {
            Ok(steps) if steps >= 1 => Ok(Sampler::Ddim { steps }),
            _ => Err("K in ddim:K must be a whole number ≥ 1".into()),
        },
        _ => Err("expected ddim:K or ddpm".into()),
    }
}

impl EvalConfig {
    /// `queries` held-out queries from the default sampler on the evaluation stream of
    /// `seed`, `best_of` candidates each, the checkpoint's own sampling settings.
    pub fn held_out(queries: usize, best_of: usize, seed: u64, criteria: SuccessCriteria) -> Self {
        Self {
            queries,
            best_of,
            seed,
            query_seed: derive_seed(seed, &[EVAL_QUERY_STREAM]),
            sampler: SamplerConfig::default(),
            queries_from: None,
            inpaint_endpoints: None,
            diffusion_sampler: None,
            low_pass_time_constant: None,
            criteria,
        }
    }
}

pub fn run(a: EvalArgs) -> Result<()> {
    let criteria = SuccessCriteria {
        start_tolerance: a.goal_tolerance,
        goal_tolerance: a.goal_tolerance,
        ..SuccessCriteria::default()
    };
    let report = if let Some(dir) = &a.dataset {
        let out = a.out.clone().unwrap_or_else(|| dir.join("eval"));
        let report = evaluate_dataset(dir, &criteria, a.rollout.then(ChunkSpec::default))?;
        write_report(&report, &out)?;
        report
    } else {
        let ckpt = a.checkpoint.as_ref().expect("clap requires one of them");
        let out = a.out.clone().unwrap_or_else(|| {
            ckpt.parent()
                .unwrap_or(Path::new("."))
                .join(format!("eval-best-of-{}", a.best_of))
        });
        let maze = super::load_scene(a.scene.as_deref())?;
        let config = EvalConfig {
            queries_from: a.queries_from.clone(),
            inpaint_endpoints: a.inpaint_endpoints,
            diffusion_sampler: a.diffusion_sampler,
            low_pass_time_constant: a.low_pass_tau,
            ..EvalConfig::held_out(a.queries, a.best_of, a.seed, criteria)
        };
        evaluate_checkpoint(ckpt, &maze, &config, super::train::device(&a.device)?, &out)?
    };
    println!("{}", one_line(&report));
    Ok(())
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
pub fn checked_meta(ckpt: &Path, maze: &Maze) -> Result<CheckpointMeta> {
    if !Trainer::locate(ckpt).join("checkpoint.json").exists() {
        bail!(
            "{}: no checkpoint here (checkpoint.json is missing; `ambient train` writes OUT/checkpoint)",
            ckpt.display()
        );
    }
    let meta = Trainer::read_meta(ckpt)?;
    if meta.dof != 2 {
        bail!(
            "{}: the checkpoint plans for dof {} but the maze is 2-D",
            ckpt.display(),
            meta.dof
        );
    }
    let datasets = meta.provenance["datasets"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    for d in &datasets {
        let hash = d["scene_hash"].as_str().unwrap_or("");
        if hash != maze.content_hash() {
            bail!(
                "{}: trained on scene {hash} (dataset {}), but the evaluation scene {} is {}",
                ckpt.display(),
                d["dir"],
                maze.name(),
                maze.content_hash()
            );
        }
    }
    Ok(meta)
}

/// Samples `config.best_of` plans for each of `config.queries` held-out queries, checks
/// them, and writes `eval.json` and `plans.safetensors` into `out`.
pub fn evaluate_checkpoint(
    ckpt: &Path,
    maze: &Maze,
    config: &EvalConfig,
    device: tch::Device,
    out: &Path,
) -> Result<EvalReport> {
    if config.queries == 0 || config.best_of == 0 {
        bail!("--queries and --best-of must be at least 1");
    }
    let started = Instant::now();
    let meta = checked_meta(ckpt, maze)?;
    let mut planner = Trainer::load_for_sampling(ckpt, device)?;
    if let Some(pin) = config.inpaint_endpoints {
        planner.config.inpaint_endpoints = pin;
    }
    if let Some(sampler) = config.diffusion_sampler {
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
            .map_err(|e| anyhow::anyhow!("--low-pass-tau: {e}"))?;
    }
    let queries = eval_queries(maze, config)?;
    let n = config.best_of;
    let rollout = match planner.config.policy {
        Policy::Chunk(spec) => Some(spec),
        Policy::FullPlan => None,
    };
    let smooth = Smoothness::new(planner.horizon);
    let mut timed = TimedSmoothness::default();
    let per_batch = (PLANS_PER_BATCH / n).max(1);
    let bar = ProgressBar::new(queries.len() as u64);
    bar.set_style(ProgressStyle::with_template(
        "eval {bar:40} {pos}/{len} queries [{elapsed_precise} < {eta}]",
    )?);
    // Query-major candidates, each a row-major [L, 2] plan (L = H for full plans).
    let mut all_plans: Vec<Vec<f32>> = Vec::with_capacity(queries.len() * n);
    let mut selected = Vec::new();
    let mut candidates: Vec<(PlanCheck, f64)> = Vec::new();
    let mut chosen: Vec<(PlanCheck, f64)> = Vec::new();
    for (chunk_index, chunk) in queries.chunks(per_batch).enumerate() {
        let starts: Vec<f32> = chunk
            .iter()
            .flat_map(|q| q.start.map(|v| v as f32))
            .collect();
        let goals: Vec<f32> = chunk
            .iter()
            .flat_map(|q| q.goal.map(|v| v as f32))
            .collect();
        let seed = derive_seed(config.seed, &[EVAL_SAMPLE_STREAM, chunk_index as u64]);
        let plans: Vec<Vec<f32>> = match rollout {
            Some(_) => planner.rollout(&starts, &goals, n, seed, config.criteria.goal_tolerance)?,
            None => {
                let flat =
                    Vec::<f32>::try_from(planner.sample(&starts, &goals, n, seed).flatten(0, -1))?;
                flat.chunks_exact(planner.horizon * 2)
                    .map(<[f32]>::to_vec)
                    .collect()
            }
        };
        for (qi, q) in chunk.iter().enumerate() {
            let mut checks = Vec::with_capacity(n);
            let mut values = Vec::with_capacity(n);
            for plan in &plans[qi * n..(qi + 1) * n] {
                checks.push(check_maze_plan(
                    maze,
                    plan,
                    q.start,
                    q.goal,
                    &config.criteria,
                ));
                values.push(match rollout {
                    Some(spec) => timed.of_trajectory(plan, 2, spec.dt),
                    None => smooth.of_plan(plan, 2),
                });
            }
            let best = select_best(&checks, &values);
            selected.push(best as i64);
            chosen.push((checks[best], values[best]));
            candidates.extend(checks.into_iter().zip(values));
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
        scene: SceneRef {
            name: maze.name().into(),
            hash: maze.content_hash().into(),
        },
        config: config.clone(),
        rollout,
        metrics: summarize(&sc, &ss),
        candidate_metrics: summarize(&cc, &cs),
        checkpoint_step: Some(meta.step),
        wall_time_s: started.elapsed().as_secs_f64(),
    };
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let q = queries.len() as i64;
    let flat = |f: fn(&Query) -> [f64; 2]| -> Vec<f32> {
        queries
            .iter()
            .flat_map(|x| f(x).map(|v| v as f32))
            .collect()
    };
    // Rollouts differ in length: each is padded with its last position.
    let (padded, lengths, longest) = pad_rollouts(&all_plans, 2);
    let tensors = [
        (
            "starts",
            tch::Tensor::from_slice(&flat(|x| x.start)).reshape([q, 2]),
        ),
        (
            "goals",
            tch::Tensor::from_slice(&flat(|x| x.goal)).reshape([q, 2]),
        ),
        (
            "plans",
            tch::Tensor::from_slice(&padded).reshape([q, n as i64, longest as i64, 2]),
        ),
        (
            "lengths",
            tch::Tensor::from_slice(&lengths).reshape([q, n as i64]),
        ),
        ("selected", tch::Tensor::from_slice(&selected)),
        (
            "success",
            tch::Tensor::from_slice(&cc.iter().map(|c| c.success as u8).collect::<Vec<_>>())
                .reshape([q, n as i64]),
        ),
        (
            "colliding_checks",
            tch::Tensor::from_slice(
                &cc.iter()
                    .map(|c| c.colliding_checks as i64)
                    .collect::<Vec<_>>(),
            )
            .reshape([q, n as i64]),
        ),
        (
            "smoothness",
            tch::Tensor::from_slice(&cs).reshape([q, n as i64]),
        ),
    ];
    let plans_path = out.join("plans.safetensors");
    let tmp = out.join(".plans.safetensors.tmp");
    tch::Tensor::write_safetensors(&tensors, &tmp)
        .and_then(|_| std::fs::rename(&tmp, &plans_path).map_err(tch::TchError::from))
        .with_context(|| format!("{}: cannot write", plans_path.display()))?;
    write_report(&report, out)?;
    let shown: Vec<PanelPlan> = queries
        .iter()
        .zip(&selected)
        .zip(&chosen)
        .enumerate()
        .take(PLOTTED_QUERIES)
        .map(|(qi, ((q, &best), (check, _)))| PanelPlan {
            points: all_plans[qi * n + best as usize]
                .chunks_exact(2)
                .map(|w| (w[0] as f64, w[1] as f64))
                .collect(),
            start: (q.start[0], q.start[1]),
            goal: (q.goal[0], q.goal[1]),
            success: Some(check.success),
        })
        .collect();
    let title = format!(
        "{} — first {} queries (grey: failed)",
        ckpt.display(),
        shown.len()
    );
    plot_panels(
        maze,
        &[Panel {
            title,
            plans: shown,
        }],
        &out.join("plans.svg"),
    )?;
    Ok(report)
}

/// The held-out queries of `config`, or the first ones of `config.queries_from`.
pub fn eval_queries(maze: &Maze, config: &EvalConfig) -> Result<Vec<Query>> {
    let Some(dir) = &config.queries_from else {
        let sampler = QuerySampler::new(maze, config.sampler.clone());
        return Ok((0..config.queries as u64)
            .map(|i| sampler.query(config.query_seed, i))
            .collect());
    };
    let ds = Dataset::open(dir)?;
    if ds.scene().content_hash() != maze.content_hash() {
        bail!(
            "{}: the dataset's scene is not the evaluation scene",
            dir.display()
        );
    }
    let p = |v: &[f32]| [v[0] as f64, v[1] as f64];
    Ok(ds
        .iter()
        .take(config.queries)
        .map(|s| Query {
            start: p(s.start),
            goal: p(s.goal),
        })
        .collect())
}

/// Checks every plan of a dataset against its own query (no selection). With
/// `rollout`, smoothness is that of the trajectories a chunk policy trains on (each plan
/// resampled at `dt`, in real time), so it compares with that policy's rollouts.
pub fn evaluate_dataset(
    dir: &Path,
    criteria: &SuccessCriteria,
    rollout: Option<ChunkSpec>,
) -> Result<EvalReport> {
    let started = Instant::now();
    let ds = Dataset::open(dir)?;
    let maze = ds.maze()?;
    let smooth = Smoothness::new(ds.horizon());
    let mut timed = TimedSmoothness::default();
    let (checks, values): (Vec<_>, Vec<_>) = ds
        .iter()
        .map(|s| {
            let p = |v: &[f32]| [v[0] as f64, v[1] as f64];
            let value = match rollout {
                Some(spec) => timed.of_trajectory(
                    &resample(s.plan, 2, s.duration as f64, spec.dt),
                    2,
                    spec.dt,
                ),
                None => smooth.of_plan(s.plan, 2),
            };
            (
                check_maze_plan(maze, s.plan, p(s.start), p(s.goal), criteria),
                value,
            )
        })
        .unzip();
    if checks.is_empty() {
        bail!("{}: the dataset has no plans", dir.display());
    }
    let metrics = summarize(&checks, &values);
    Ok(EvalReport {
        format: "ambient-eval".into(),
        format_version: 1,
        subject: "dataset".into(),
        path: dir.to_path_buf(),
        scene: SceneRef {
            name: maze.name().into(),
            hash: maze.content_hash().into(),
        },
        config: EvalConfig {
            queries: ds.len(),
            best_of: 1,
            seed: ds.manifest().seed,
            query_seed: ds.manifest().seed,
            sampler: SamplerConfig::default(),
            queries_from: Some(dir.to_path_buf()),
            inpaint_endpoints: None,
            diffusion_sampler: None,
            low_pass_time_constant: None,
            criteria: *criteria,
        },
        rollout,
        candidate_metrics: metrics.clone(),
        metrics,
        checkpoint_step: None,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

pub fn write_report(report: &EvalReport, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let path = out.join("eval.json");
    let text = serde_json::to_string_pretty(report)?;
    write_atomic(&path, text.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))
}
