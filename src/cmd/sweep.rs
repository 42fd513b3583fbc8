//! `ambient sweep`: train and evaluate a grid of recipes (data filtering, co-training
//! over α, Ambient over σ_tmin, the "D_q only above t_min" ablation) on one pair of
//! datasets, resumably, and write the paper-style table, the Pareto plot and
//! `results.json`.

use anyhow::{bail, Context, Result};
use clap::Args;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

use ambient_datasets::atomic::write_atomic;
use ambient_eval::{plot_pareto, Metrics, ParetoPoint, ParetoSeries, SuccessCriteria};
use ambient_nmp::diffusion::Sampler;
use ambient_nmp::policy::{ChunkSpec, Policy};
use ambient_nmp::recipe::{Recipe, Weighting};
use ambient_nmp::trainer::{TrainConfig, Trainer};

use super::eval::{evaluate_checkpoint, evaluate_dataset, EvalConfig, EvalReport};
use super::generate::{generate, MazeGenArgs};
use super::train::{snapshot_dir, train_run, DataConfig, DqEntry, RunConfig};

#[derive(Args)]
pub struct SweepArgs {
    /// TOML sweep file (see configs/maze_sweep.toml).
    #[arg(long)]
    config: PathBuf,
    /// Replace the config's output folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the training steps of every run.
    #[arg(long)]
    steps: Option<usize>,
    /// Replace the number of evaluation queries.
    #[arg(long)]
    queries: Option<usize>,
    /// Only these runs (comma-separated names such as `filter,cotrain-alpha-0.019,
    /// ambient-sigma-0.074`); the reports then cover just them.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    #[arg(long, default_value = "cpu")]
    device: String,
}

/// The datasets of a sweep: generated into OUT/data unless `dir` names existing ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepData {
    /// A folder holding `dp/` and `dq/` to use as they are.
    pub dir: Option<PathBuf>,
    /// Scene file for generation (default: the paper's maze).
    pub scene: Option<PathBuf>,
    /// D_p (GCS) plans to generate.
    pub dp: usize,
    /// D_q (RRT) plans to generate.
    pub dq: usize,
    /// D_q planner: ompl-rrt (default), native-rrt, ompl-rrt-connect, native-rrt-connect.
    pub dq_planner: Option<String>,
    /// Waypoints per generated plan (default: the generator's 64). A chunk policy
    /// resamples plans at its control period, so plans up to 16 s at 10 Hz want ≥ 161.
    pub horizon: Option<usize>,
    pub seed: u64,
}

impl Default for SweepData {
    fn default() -> Self {
        Self {
            dir: None,
            scene: None,
            dp: 50,
            dq: 5000,
            dq_planner: None,
            horizon: None,
            seed: 0,
        }
    }
}

/// How every run is evaluated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepEval {
    pub queries: usize,
    pub best_of: usize,
    /// Seed of the held-out queries and of sampling (disjoint from the data's streams).
    pub seed: u64,
    pub criteria: SuccessCriteria,
    /// Evaluate the run's snapshot (see `snapshot_every`) that does best on separate
    /// validation queries, instead of its last checkpoint; `None`: the last checkpoint.
    pub select_snapshot: Option<SnapshotSelection>,
    /// Names this evaluation, so that several evaluations share one sweep's trained
    /// runs (a sweep file that differs only in `[eval]` retrains nothing): each run's
    /// figures go to `runs/NAME/eval-LABEL/` (validation: `validation-LABEL/`,
    /// `snapshots-LABEL.csv`) and the reports to `results-LABEL.{md,json}` and
    /// `pareto-LABEL.{svg,png}`. `None`: `eval/`, `results.md`, ….
    pub label: Option<String>,
    /// Overrides every run's diffusion sampler (`{ kind = "ddpm" }` costs T / K times
    /// the network calls of DDIM-K per rollout).
    pub diffusion_sampler: Option<Sampler>,
    /// Overrides a chunk policy's `low_pass_time_constant`, s: its executed positions
    /// pass through a first-order low-pass filter, as the paper's robot's do.
    pub low_pass_time_constant: Option<f64>,
}

impl SweepEval {
    /// `base` for the unlabelled evaluation, else `base-LABEL`.
    fn named(&self, base: &str) -> String {
        match &self.label {
            Some(l) => format!("{base}-{l}"),
            None => base.to_string(),
        }
    }

    /// The report `stem.ext` of this evaluation in `out` (`stem-LABEL.ext` if labelled).
    fn report(&self, out: &Path, stem: &str, ext: &str) -> PathBuf {
        out.join(format!("{}.{ext}", self.named(stem)))
    }

    /// This evaluation's settings for `queries` queries of `seed`.
    fn config(&self, queries: usize, seed: u64) -> EvalConfig {
        EvalConfig {
            diffusion_sampler: self.diffusion_sampler,
            low_pass_time_constant: self.low_pass_time_constant,
            ..EvalConfig::held_out(queries, self.best_of, seed, self.criteria)
        }
    }
}

impl Default for SweepEval {
    fn default() -> Self {
        Self {
            queries: 1000,
            best_of: 1,
            seed: 1,
            criteria: SuccessCriteria::default(),
            select_snapshot: None,
            label: None,
            diffusion_sampler: None,
            low_pass_time_constant: None,
        }
    }
}

/// Checkpoint selection on validation queries, as the paper reports the best of
/// several checkpoints per run, but without choosing on the queries that are reported.
/// Costs one evaluation of `queries` per snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SnapshotSelection {
    /// Validation queries per snapshot.
    pub queries: usize,
    /// Seed of the validation queries and their sampling; must differ from `eval.seed`.
    pub seed: u64,
}

/// The grid; defaults are the paper's sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Grid {
    pub filter: bool,
    pub cotrain_alpha: Vec<f64>,
    pub ambient_sigma_tmin: Vec<f64>,
    /// σ_tmin values of the ablation "D_q only above t_min, D_p only at or below".
    pub ablation_sigma_tmin: Vec<f64>,
}

impl Default for Grid {
    fn default() -> Self {
        Self {
            filter: true,
            cotrain_alpha: vec![0.005, 0.01, 0.019, 0.05, 0.1, 0.3],
            ambient_sigma_tmin: vec![0.025, 0.05, 0.074, 0.1, 0.2, 0.4],
            ablation_sigma_tmin: vec![0.074],
        }
    }
}

/// The sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    pub out: PathBuf,
    #[serde(default)]
    pub data: SweepData,
    /// Settings shared by every run; each run replaces the recipe.
    #[serde(default)]
    pub train: TrainConfig,
    #[serde(default = "default_every")]
    pub checkpoint_every: usize,
    /// Every run keeps a snapshot every this many steps (0: none; see
    /// `eval.select_snapshot`).
    #[serde(default)]
    pub snapshot_every: usize,
    #[serde(default)]
    pub eval: SweepEval,
    #[serde(default)]
    pub grid: Grid,
}

fn default_every() -> usize {
    500
}

/// A training method of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Filter,
    Cotrain,
    Ambient,
    Ablation,
}

impl Method {
    pub fn title(self) -> &'static str {
        match self {
            Method::Filter => "Data filtering",
            Method::Cotrain => "Co-training",
            Method::Ambient => "Ambient",
            Method::Ablation => "Ablation: D_q only above t_min",
        }
    }

    fn parameter(self) -> &'static str {
        match self {
            Method::Filter => "",
            Method::Cotrain => "α",
            Method::Ambient | Method::Ablation => "σ_tmin",
        }
    }
}

/// One run of the grid.
#[derive(Debug, Clone)]
pub struct RunSpec {
    pub name: String,
    pub method: Method,
    pub value: Option<f64>,
    pub run: RunConfig,
}

/// A finished run's figures, as `results.json` lists them.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunResult {
    pub name: String,
    pub method: Method,
    pub parameter: Option<f64>,
    pub metrics: Metrics,
    /// The checkpoint evaluated: the run's last, or the selected snapshot.
    pub checkpoint: PathBuf,
    /// The selected snapshot's training step (`eval.select_snapshot`), if any.
    #[serde(default)]
    pub snapshot_step: Option<usize>,
    /// Every snapshot's figures on the validation queries, by step (empty without
    /// `eval.select_snapshot`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub snapshots: Vec<SnapshotScore>,
    pub eval: PathBuf,
    /// Training wall time (s) of the session that finished the run.
    pub train_wall_time_s: Option<f64>,
    pub eval_wall_time_s: f64,
}

/// A snapshot's figures on the validation queries.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SnapshotScore {
    pub step: usize,
    pub metrics: Metrics,
}

/// `results.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepResults {
    pub format: String,
    pub format_version: u32,
    pub config: SweepConfig,
    /// The datasets' own figures (every plan against its own query).
    pub datasets: Vec<DatasetResult>,
    pub runs: Vec<RunResult>,
    /// Per method, the run the table reports (see [`best_runs`]).
    pub best: Vec<(Method, String)>,
    pub wall_time_s: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DatasetResult {
    pub name: String,
    pub dir: PathBuf,
    pub metrics: Metrics,
    pub psd_slope: f64,
}

/// Expands the grid into runs over the datasets in `dp` and `dq`.
pub fn runs(cfg: &SweepConfig, dp: &Path, dq: &Path) -> Vec<RunSpec> {
    let mut out = Vec::new();
    let mk = |name: String, method, value: Option<f64>, recipe, dq_sigma: Option<f64>| {
        let run = RunConfig {
            out: cfg.out.join("runs").join(&name),
            checkpoint_every: cfg.checkpoint_every,
            snapshot_every: cfg.snapshot_every,
            data: DataConfig {
                dp: vec![dp.to_path_buf()],
                dq: if method == Method::Filter {
                    Vec::new()
                } else {
                    vec![DqEntry {
                        dir: dq.to_path_buf(),
                        weight: 1.0,
                        sigma_tmin: dq_sigma.unwrap_or(1.0),
                        sigma_tmax: 0.0,
                        annotations: None,
                    }]
                },
            },
            train: TrainConfig {
                recipe,
                ..cfg.train.clone()
            },
        };
        RunSpec {
            name,
            method,
            value,
            run,
        }
    };
    if cfg.grid.filter {
        out.push(mk(
            "filter".into(),
            Method::Filter,
            None,
            Recipe::Filter,
            None,
        ));
    }
    for &alpha in &cfg.grid.cotrain_alpha {
        out.push(mk(
            format!("cotrain-alpha-{alpha}"),
            Method::Cotrain,
            Some(alpha),
            Recipe::Cotrain { alpha },
            None,
        ));
    }
    let weighting = match cfg.train.recipe {
        Recipe::Ambient { weighting } => weighting,
        _ => Weighting::Uniform,
    };
    for &s in &cfg.grid.ambient_sigma_tmin {
        out.push(mk(
            format!("ambient-sigma-{s}"),
            Method::Ambient,
            Some(s),
            Recipe::Ambient { weighting },
            Some(s),
        ));
    }
    for &s in &cfg.grid.ablation_sigma_tmin {
        out.push(mk(
            format!("ablation-sigma-{s}"),
            Method::Ablation,
            Some(s),
            Recipe::AblationAboveTmin,
            Some(s),
        ));
    }
    out
}

/// Per method, the run with the highest success rate; among runs within one percentage
/// point of it, the smoothest (mean over successful plans).
pub fn best_runs(results: &[RunResult]) -> Vec<(Method, String)> {
    let mut best = Vec::new();
    for method in [
        Method::Filter,
        Method::Cotrain,
        Method::Ambient,
        Method::Ablation,
    ] {
        let of: Vec<&RunResult> = results.iter().filter(|r| r.method == method).collect();
        let metrics: Vec<&Metrics> = of.iter().map(|r| &r.metrics).collect();
        if let Some(k) = pick_best(&metrics) {
            best.push((method, of[k].name.clone()));
        }
    }
    best
}

pub fn run(a: SweepArgs) -> Result<()> {
    let mut cfg: SweepConfig = super::read_config(&a.config)?;
    if let Some(o) = a.out {
        cfg.out = o;
    }
    if let Some(s) = a.steps {
        cfg.train.steps = s;
    }
    if let Some(q) = a.queries {
        cfg.eval.queries = q;
    }
    let mut command = format!("ambient sweep --config {}", a.config.display());
    if !a.only.is_empty() {
        command.push_str(&format!(" --only {}", a.only.join(",")));
    }
    let results = sweep(&cfg, &a.only, super::train::device(&a.device)?, &command)?;
    println!(
        "sweep: {} runs in {:.0} s; table {}, plot {}",
        results.runs.len(),
        results.wall_time_s,
        cfg.eval.report(&cfg.out, "results", "md").display(),
        cfg.eval.report(&cfg.out, "pareto", "svg").display()
    );
    Ok(())
}

/// Runs the whole sweep (resuming whatever a previous call finished) and writes the
/// reports into `cfg.out`. `command` is quoted in `results.md`.
pub fn sweep(
    cfg: &SweepConfig,
    only: &[String],
    device: tch::Device,
    command: &str,
) -> Result<SweepResults> {
    validate(cfg)?;
    let started = Instant::now();
    std::fs::create_dir_all(&cfg.out)
        .with_context(|| format!("{}: cannot create", cfg.out.display()))?;
    let data = match &cfg.data.dir {
        Some(d) => d.clone(),
        None => {
            let out = cfg.out.join("data");
            generate(&MazeGenArgs {
                out: out.clone(),
                scene: cfg.data.scene.clone(),
                config: None,
                dp: Some(cfg.data.dp),
                dq: Some(cfg.data.dq),
                dq_planner: cfg.data.dq_planner.clone(),
                seed: Some(cfg.data.seed),
                horizon: cfg.data.horizon,
                rrt_range: None,
                shard_size: None,
                workers: None,
            })?;
            out
        }
    };
    let (dp, dq) = (data.join("dp"), data.join("dq"));
    let mut datasets = Vec::new();
    for (name, dir) in [("D_p", &dp), ("D_q", &dq)] {
        let rollout = match cfg.train.policy {
            Policy::Chunk(spec) => Some(spec),
            Policy::FullPlan => None,
        };
        let report = evaluate_dataset(dir, &cfg.eval.criteria, rollout)?;
        datasets.push(DatasetResult {
            name: format!("{name} ({})", dataset_generator(dir)?),
            dir: dir.clone(),
            metrics: report.metrics,
            psd_slope: super::psd::dataset_psd(dir)?.slope,
        });
    }
    let maze = ambient_datasets::Dataset::open(&dp)?.maze()?.clone();
    let mut specs = runs(cfg, &dp, &dq);
    if !only.is_empty() {
        if let Some(bad) = only.iter().find(|n| !specs.iter().any(|s| &s.name == *n)) {
            let names: Vec<&str> = specs.iter().map(|s| s.name.as_str()).collect();
            bail!(
                "--only {bad}: no such run; the grid has {}",
                names.join(", ")
            );
        }
        specs.retain(|s| only.contains(&s.name));
    }
    let mut results = Vec::new();
    for (k, spec) in specs.iter().enumerate() {
        tracing::info!("run {}/{}: {}", k + 1, specs.len(), spec.name);
        results.push(run_one(cfg, spec, &maze, device)?);
    }
    let best = best_runs(&results);
    let out = SweepResults {
        format: "ambient-sweep".into(),
        format_version: 1,
        config: cfg.clone(),
        datasets,
        runs: results,
        best,
        wall_time_s: started.elapsed().as_secs_f64(),
    };
    write_reports(cfg, &out, command)?;
    Ok(out)
}

fn validate(cfg: &SweepConfig) -> Result<()> {
    let in_unit = |field: &str, v: &[f64]| -> Result<()> {
        match v.iter().find(|x| !(0.0..=1.0).contains(*x)) {
            Some(bad) => bail!("grid.{field} = {bad}: must lie in [0, 1]"),
            None => Ok(()),
        }
    };
    in_unit("cotrain_alpha", &cfg.grid.cotrain_alpha)?;
    in_unit("ambient_sigma_tmin", &cfg.grid.ambient_sigma_tmin)?;
    in_unit("ablation_sigma_tmin", &cfg.grid.ablation_sigma_tmin)?;
    if cfg.eval.queries == 0 || cfg.eval.best_of == 0 {
        bail!("eval.queries and eval.best_of must be at least 1");
    }
    if let Some(label) = &cfg.eval.label {
        let plain = |c: char| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-');
        if label.is_empty() || !label.chars().all(plain) {
            bail!(
                "eval.label = {label:?}: must be a non-empty name of letters, digits, '.', '_' or '-' (it names folders and files)"
            );
        }
    }
    if let Some(tau) = cfg.eval.low_pass_time_constant {
        let Policy::Chunk(spec) = cfg.train.policy else {
            bail!(
                "eval.low_pass_time_constant = {tau}: filters a chunk policy's executed positions, but train.policy plans full plans"
            );
        };
        ChunkSpec {
            low_pass_time_constant: tau,
            ..spec
        }
        .check()
        .map_err(|e| anyhow::anyhow!("eval.low_pass_time_constant = {tau}: {e}"))?;
    }
    if let Some(sel) = cfg.eval.select_snapshot {
        if cfg.snapshot_every == 0 {
            bail!(
                "eval.select_snapshot needs snapshot_every > 0 (there is nothing to select from)"
            );
        }
        if sel.queries == 0 {
            bail!("eval.select_snapshot.queries = 0: must be at least 1");
        }
        if sel.seed == cfg.eval.seed {
            bail!(
                "eval.select_snapshot.seed = {}: must differ from eval.seed, or the snapshot is chosen on the reported queries",
                sel.seed
            );
        }
    }
    Ok(())
}

fn dataset_generator(dir: &Path) -> Result<String> {
    let ds = ambient_datasets::Dataset::open(dir)?;
    let g = &ds.manifest().generator;
    Ok(format!("{} {}, {} plans", g.backend, g.name, ds.len()))
}

/// What a run folder records about the run it holds, so a changed config is noticed.
const RUN_FILE: &str = "run.json";

/// Trains (or resumes) and evaluates one run; a run whose `eval/eval.json` exists for
/// the same config is read back instead of redone.
fn run_one(
    cfg: &SweepConfig,
    spec: &RunSpec,
    maze: &ambient_scenes::Maze,
    device: tch::Device,
) -> Result<RunResult> {
    let dir = &spec.run.out;
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let record = serde_json::to_value(&spec.run)?;
    let run_file = dir.join(RUN_FILE);
    if let Ok(text) = std::fs::read_to_string(&run_file) {
        // Parsed, so fields added since with their defaults compare as equal.
        let old: RunConfig = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a run record", run_file.display()))?;
        if serde_json::to_value(&old)? != record {
            bail!(
                "{}: this run folder was trained with another config; remove it or choose another `out`",
                dir.display()
            );
        }
    } else {
        write_atomic(&run_file, serde_json::to_string_pretty(&record)?.as_bytes())
            .with_context(|| format!("{}: cannot write", run_file.display()))?;
    }
    let eval_dir = dir.join(cfg.eval.named("eval"));
    let ckpt = dir.join("checkpoint");
    let timing = dir.join("train-time.json");
    let config = cfg.eval.config(cfg.eval.queries, cfg.eval.seed);
    let done = Trainer::locate(&ckpt).join("checkpoint.json").exists()
        && Trainer::read_meta(&ckpt)?.step >= spec.run.train.steps;
    if !done {
        let t0 = Instant::now();
        train_run(&spec.run, true, None, device)?;
        let secs = t0.elapsed().as_secs_f64();
        write_atomic(
            &timing,
            serde_json::json!({ "wall_time_s": secs })
                .to_string()
                .as_bytes(),
        )?;
    }
    let (chosen, snapshot_step, snapshots) = match cfg.eval.select_snapshot {
        None => (ckpt.clone(), None, Vec::new()),
        Some(sel) => {
            let (k, scores) = select_snapshot(cfg, sel, dir, maze, device)?;
            let step = scores[k].step;
            (snapshot_dir(dir, step), Some(step), scores)
        }
    };
    let report = cached_or_evaluate(&chosen, maze, &config, device, &eval_dir)?;
    println!("{}", super::eval::one_line(&report));
    let train_wall_time_s = std::fs::read_to_string(&timing)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["wall_time_s"].as_f64());
    Ok(RunResult {
        name: spec.name.clone(),
        method: spec.method,
        parameter: spec.value,
        metrics: report.metrics,
        checkpoint: chosen,
        snapshot_step,
        snapshots,
        eval: eval_dir.join("eval.json"),
        train_wall_time_s,
        eval_wall_time_s: report.wall_time_s,
    })
}

/// The report in `out` if it evaluated `ckpt` with `config`, else a fresh evaluation.
fn cached_or_evaluate(
    ckpt: &Path,
    maze: &ambient_scenes::Maze,
    config: &EvalConfig,
    device: tch::Device,
    out: &Path,
) -> Result<EvalReport> {
    let json = out.join("eval.json");
    if let Ok(text) = std::fs::read_to_string(&json) {
        let r: EvalReport = serde_json::from_str(&text)
            .with_context(|| format!("{}: not an eval report", json.display()))?;
        let same_step = r.checkpoint_step == Some(Trainer::read_meta(ckpt)?.step);
        if r.path == ckpt
            && same_step
            && serde_json::to_value(&r.config)? == serde_json::to_value(config)?
        {
            return Ok(r);
        }
    }
    evaluate_checkpoint(ckpt, maze, config, device, out)
}

/// Evaluates every snapshot of the run in `dir` on the validation queries, writes the
/// learning curve to `dir/snapshots.csv` (`snapshots-LABEL.csv` for a labelled
/// evaluation), and returns every snapshot's figures with the
/// index of the one to report: the highest validation success; among those within one
/// point of it, the smoothest.
fn select_snapshot(
    cfg: &SweepConfig,
    sel: SnapshotSelection,
    dir: &Path,
    maze: &ambient_scenes::Maze,
    device: tch::Device,
) -> Result<(usize, Vec<SnapshotScore>)> {
    let found = super::train::snapshots(dir)?;
    if found.is_empty() {
        bail!(
            "{}: no snapshots to select from (the run was trained without snapshot_every; remove the folder to retrain it)",
            dir.join("snapshots").display()
        );
    }
    let config = cfg.eval.config(sel.queries, sel.seed);
    let mut rows = Vec::new();
    let mut csv = String::from(
        "step,success_rate,success_ci_lower,success_ci_upper,smoothness,smoothness_se\n",
    );
    for (step, path) in found {
        let out = dir
            .join(cfg.eval.named("validation"))
            .join(format!("step-{step:06}"));
        let m = cached_or_evaluate(&path, maze, &config, device, &out)?.metrics;
        let (s, se) = m
            .smoothness
            .map_or((f64::NAN, f64::NAN), |s| (s.mean, s.standard_error));
        csv.push_str(&format!(
            "{step},{},{},{},{s},{se}\n",
            m.success_rate, m.success_ci.lower, m.success_ci.upper
        ));
        rows.push(SnapshotScore { step, metrics: m });
    }
    let path = dir.join(cfg.eval.named("snapshots") + ".csv");
    write_atomic(&path, csv.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))?;
    let k = pick_best(&rows.iter().map(|r| &r.metrics).collect::<Vec<_>>())
        .expect("at least one snapshot");
    tracing::info!(
        "{}: snapshot of step {} selected",
        dir.display(),
        rows[k].step
    );
    Ok((k, rows))
}

/// Index of the highest success rate; among those within one percentage point of it,
/// the smoothest (mean over successful plans; none counts as roughest).
fn pick_best(metrics: &[&Metrics]) -> Option<usize> {
    let top = metrics
        .iter()
        .map(|m| m.success_rate)
        .max_by(f64::total_cmp)?;
    let smooth = |m: &Metrics| m.smoothness.map_or(f64::INFINITY, |s| s.mean);
    (0..metrics.len())
        .filter(|&k| metrics[k].success_rate >= top - 0.01)
        .min_by(|&a, &b| smooth(metrics[a]).total_cmp(&smooth(metrics[b])))
}

fn pct(m: &Metrics) -> String {
    format!(
        "{:.1} % [{:.1}, {:.1}]",
        100.0 * m.success_rate,
        100.0 * m.success_ci.lower,
        100.0 * m.success_ci.upper
    )
}

/// Mean ± SE with at least three significant digits for the mean (closed-loop figures
/// are tens of m²/s⁴, open-loop ones tens of thousands).
fn smooth(m: &Option<ambient_eval::MeanSe>) -> String {
    m.map_or("n/a".into(), |s| {
        let digits = if s.mean.abs() < 100.0 { 1 } else { 0 };
        format!("{:.*} ± {:.*}", digits, s.mean, digits, s.standard_error)
    })
}

fn param(r: &RunResult) -> String {
    match r.parameter {
        Some(v) => format!("{} = {v}", r.method.parameter()),
        None => "—".into(),
    }
}

fn write_reports(cfg: &SweepConfig, res: &SweepResults, command: &str) -> Result<()> {
    let file = |stem: &str, ext: &str| cfg.eval.report(&cfg.out, stem, ext);
    let path = file("results", "json");
    write_atomic(&path, serde_json::to_string_pretty(res)?.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))?;

    let mut series = Vec::new();
    // Ambient blue and co-training red, as in the paper's figure.
    for method in [
        Method::Ambient,
        Method::Cotrain,
        Method::Filter,
        Method::Ablation,
    ] {
        let points: Vec<ParetoPoint> = res
            .runs
            .iter()
            .filter(|r| r.method == method)
            .filter_map(|r| {
                let s = r.metrics.smoothness?;
                Some(ParetoPoint {
                    label: r.parameter.map_or(String::new(), |v| format!("{v}")),
                    success: r.metrics.success_rate,
                    success_ci: r.metrics.success_ci,
                    smoothness: s.mean,
                    smoothness_se: s.standard_error,
                })
            })
            .collect();
        if !points.is_empty() {
            series.push(ParetoSeries {
                name: method.title().into(),
                points,
            });
        }
    }
    let references: Vec<(String, f64)> = res
        .datasets
        .iter()
        .filter_map(|d| Some((d.name.clone(), d.metrics.smoothness?.mean)))
        .collect();
    plot_pareto(
        &series,
        &references,
        match cfg.train.policy {
            Policy::Chunk(_) => "smoothness vs success (maze, closed-loop rollouts, real time)",
            Policy::FullPlan => "smoothness vs success (maze, open-loop plans, T = 1 s)",
        },
        &file("pareto", "svg"),
        &file("pareto", "png"),
    )?;

    let mut md = String::new();
    md.push_str("# Maze sweep: smoothness vs success\n\n");
    let (planner, timing) = match cfg.train.policy {
        Policy::Chunk(c) => (
            format!(
                "closed-loop rollouts (chunks of {} positions at {} s{}, {} executed{}, time \
                 limit {} s)",
                c.action_steps,
                c.dt,
                match c.include_observed {
                    true => format!(" starting with the {} observed (inpainted)", c.obs_steps),
                    false => String::new(),
                },
                c.execute_steps,
                match cfg
                    .eval
                    .low_pass_time_constant
                    .unwrap_or(c.low_pass_time_constant)
                {
                    tau if tau > 0.0 => {
                        format!(" through a first-order low-pass filter of time constant {tau} s")
                    }
                    _ => String::new(),
                },
                c.time_limit
            ),
            "through the positions at their real times, over each trajectory's duration \
             (m²/s⁴; the datasets' plans resampled at the same period)",
        ),
        Policy::FullPlan => (
            "open-loop full plans".to_string(),
            "at normalised duration T = 1 s",
        ),
    };
    md.push_str(&format!(
        "Produced by `{command}` in {:.0} s (this invocation; finished runs are read back). \
         {} held-out queries, {planner}, sampled with {}, best of {}, success = collision-free against the \
         unpadded walls (exact segment checks) with both ends within {} m; smoothness = mean \
         squared acceleration of the not-a-knot cubic spline {timing}, over successful plans. \
         Intervals: 95 % Clopper–Pearson; ± is one standard error.\n\n",
        res.wall_time_s,
        cfg.eval.queries,
        match cfg.eval.diffusion_sampler.unwrap_or(cfg.train.sampler) {
            Sampler::Ddim { steps } => format!("DDIM-{steps}"),
            Sampler::Ddpm => format!("DDPM-{}", cfg.train.diffusion_steps),
        },
        cfg.eval.best_of,
        cfg.eval.criteria.goal_tolerance
    ));
    md.push_str("| Training algo. | best hyper-parameter | success rate | smoothness ↓ |\n");
    md.push_str("|---|---|---|---|\n");
    for (method, name) in &res.best {
        if let Some(r) = res.runs.iter().find(|r| &r.name == name) {
            md.push_str(&format!(
                "| {} | {} | {} | {} |\n",
                method.title(),
                param(r),
                pct(&r.metrics),
                smooth(&r.metrics.smoothness)
            ));
        }
    }
    md.push_str(
        "\nBest hyper-parameter: the highest success rate; among runs within one \
         percentage point of it, the smoothest.\n",
    );
    if let Some(sel) = cfg.eval.select_snapshot {
        md.push_str(&format!(
            "\nEach run is evaluated at its snapshot (one every {} steps) that did best, by \
             the same rule, on {} separate validation queries (seed {}); every snapshot's \
             validation figures: `runs/NAME/{}.csv`.\n",
            cfg.snapshot_every,
            sel.queries,
            sel.seed,
            cfg.eval.named("snapshots")
        ));
    }
    md.push_str("\n## Every run\n\n");
    md.push_str("| run | method | parameter | success rate | smoothness (successful) | smoothness (all) | collision-free | train s | evaluated step |\n");
    md.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for r in &res.runs {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.1} % | {} | {} |\n",
            r.name,
            r.method.title(),
            param(r),
            pct(&r.metrics),
            smooth(&r.metrics.smoothness),
            smooth(&r.metrics.smoothness_all),
            100.0 * r.metrics.collision_free_rate,
            r.train_wall_time_s
                .map_or("—".into(), |s| format!("{s:.0}")),
            r.snapshot_step
                .map_or("last".into(), |s| format!("{s} (selected)"))
        ));
    }
    if res.runs.iter().any(|r| !r.snapshots.is_empty()) {
        md.push_str(
            "\n## Snapshots on the validation queries\n\n| run | step | success rate | \
             smoothness (successful) |\n|---|---|---|---|\n",
        );
        for r in &res.runs {
            for sc in &r.snapshots {
                let mark = if Some(sc.step) == r.snapshot_step {
                    " (selected)"
                } else {
                    ""
                };
                md.push_str(&format!(
                    "| {} | {}{mark} | {} | {} |\n",
                    r.name,
                    sc.step,
                    pct(&sc.metrics),
                    smooth(&sc.metrics.smoothness)
                ));
            }
        }
    }
    md.push_str("\n## The datasets themselves\n\n| dataset | plans | success rate | smoothness | PSD slope |\n|---|---|---|---|---|\n");
    for d in &res.datasets {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {:.2} |\n",
            d.name,
            d.metrics.count,
            pct(&d.metrics),
            smooth(&d.metrics.smoothness),
            d.psd_slope
        ));
    }
    md.push_str(&format!(
        "\n![smoothness vs success]({})\n",
        cfg.eval.named("pareto") + ".png"
    ));
    let path = file("results", "md");
    write_atomic(&path, md.as_bytes()).with_context(|| format!("{}: cannot write", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ambient_nmp::diffusion::Prediction;
    use ambient_nmp::loss::LossKind;

    fn shipped(name: &str) -> SweepConfig {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("configs")
            .join(name);
        let text = std::fs::read_to_string(&path).unwrap();
        let cfg: SweepConfig = toml::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        validate(&cfg).unwrap();
        if let Policy::Chunk(spec) = cfg.train.policy {
            spec.check().unwrap();
        }
        cfg
    }

    #[test]
    fn the_shipped_sweeps_parse_and_the_v_sweep_differs_only_in_its_target() {
        shipped("maze_sweep.toml");
        let x0 = shipped("maze_closed_loop.toml");
        let v = shipped("maze_closed_loop_v.toml");
        assert_eq!(
            (x0.train.prediction, v.train.prediction),
            (Prediction::Sample, Prediction::V)
        );
        // Same grid, data, budget and evaluation: the v sweep reads the x0 sweep's data.
        assert_eq!(v.data.dir.as_deref(), Some(x0.out.join("data").as_path()));
        let same = SweepConfig {
            out: x0.out.clone(),
            data: SweepData {
                dir: None,
                ..v.data.clone()
            },
            train: TrainConfig {
                prediction: Prediction::Sample,
                ..v.train.clone()
            },
            ..v
        };
        assert_eq!(same, x0);
    }

    #[test]
    fn the_long_v_sweep_differs_from_the_v_sweep_only_in_budget_snapshots_and_out() {
        let v = shipped("maze_closed_loop_v.toml");
        let long = shipped("maze_closed_loop_v_long.toml");
        assert_eq!(long.train.steps, 3 * v.train.steps);
        assert_eq!(long.train.steps % long.snapshot_every, 0);
        let sel = long
            .eval
            .select_snapshot
            .expect("the long sweep selects snapshots");
        assert_ne!(sel.seed, long.eval.seed);
        let same = SweepConfig {
            out: v.out.clone(),
            snapshot_every: 0,
            eval: SweepEval {
                select_snapshot: None,
                ..long.eval.clone()
            },
            train: TrainConfig {
                steps: v.train.steps,
                ..long.train.clone()
            },
            ..long
        };
        assert_eq!(same, v);
    }

    #[test]
    fn the_low_pass_and_ambient_loss_sweeps_reuse_or_extend_the_long_v_sweep() {
        let long = shipped("maze_closed_loop_v_long.toml");
        let (dp, dq) = (Path::new("dp"), Path::new("dq"));
        let records = |c: &SweepConfig| -> Vec<(String, serde_json::Value)> {
            runs(c, dp, dq)
                .into_iter()
                .map(|r| (r.name, serde_json::to_value(&r.run).unwrap()))
                .collect()
        };
        // The low-pass sweep evaluates the long sweep's runs as they are trained: every
        // run's record (what decides retraining) is identical, and only [eval] differs.
        let low_pass = shipped("maze_closed_loop_v_long_low_pass.toml");
        assert_eq!(records(&low_pass), records(&long));
        assert_eq!(low_pass.eval.low_pass_time_constant, Some(0.1));
        let label = low_pass.eval.label.clone().expect("a labelled evaluation");
        assert_ne!(low_pass.eval.named("eval"), "eval");
        assert_eq!(
            SweepConfig {
                eval: SweepEval {
                    label: None,
                    low_pass_time_constant: None,
                    ..low_pass.eval.clone()
                },
                ..low_pass
            },
            long,
            "{label}"
        );
        // The Ambient-loss sweep trains the same Ambient runs with the other loss only.
        let loss = shipped("maze_closed_loop_v_long_ambient_loss.toml");
        assert!(matches!(loss.train.loss, LossKind::Ambient { .. }));
        assert_eq!(loss.grid.ambient_sigma_tmin, long.grid.ambient_sigma_tmin);
        assert!(!loss.grid.filter && loss.grid.cotrain_alpha.is_empty());
        assert_ne!(loss.out, long.out);
        let same = SweepConfig {
            out: long.out.clone(),
            grid: long.grid.clone(),
            train: TrainConfig {
                loss: long.train.loss,
                ..loss.train.clone()
            },
            ..loss
        };
        assert_eq!(same, long);
    }

    #[test]
    fn snapshot_selection_needs_snapshots_and_its_own_queries() {
        let mut cfg = shipped("maze_closed_loop_v_long.toml");
        cfg.snapshot_every = 0;
        let e = validate(&cfg).unwrap_err().to_string();
        assert!(e.contains("snapshot_every"), "{e}");
        cfg.snapshot_every = 100;
        cfg.eval.select_snapshot = Some(SnapshotSelection {
            queries: 50,
            seed: cfg.eval.seed,
        });
        let e = validate(&cfg).unwrap_err().to_string();
        assert!(e.contains("eval.select_snapshot.seed = 1"), "{e}");
        cfg.eval.select_snapshot = Some(SnapshotSelection {
            queries: 0,
            seed: 7,
        });
        let e = validate(&cfg).unwrap_err().to_string();
        assert!(e.contains("queries = 0"), "{e}");
    }

    #[test]
    fn an_evaluation_label_names_files_and_the_low_pass_needs_a_chunk_policy() {
        let mut cfg = shipped("maze_closed_loop_v_long.toml");
        cfg.eval.label = Some("low pass".into());
        let e = validate(&cfg).unwrap_err().to_string();
        assert!(e.contains("eval.label = \"low pass\""), "{e}");
        cfg.eval.label = Some("lp-0.1".into());
        assert_eq!(cfg.eval.named("results"), "results-lp-0.1");
        cfg.eval.low_pass_time_constant = Some(-1.0);
        let e = validate(&cfg).unwrap_err().to_string();
        assert!(e.contains("eval.low_pass_time_constant = -1"), "{e}");
        cfg.eval.low_pass_time_constant = Some(0.1);
        validate(&cfg).unwrap();
        cfg.train.policy = Policy::FullPlan;
        let e = validate(&cfg).unwrap_err().to_string();
        assert!(e.contains("full plans"), "{e}");
    }

    /// `successes` of 1,000 plans, each successful one of smoothness `smooth`.
    fn metrics(successes: usize, smooth: f64) -> Metrics {
        let check = |success: bool| ambient_eval::PlanCheck {
            colliding_checks: usize::from(!success),
            max_penetration: 0.0,
            start_error: 0.0,
            goal_error: 0.0,
            success,
        };
        let checks: Vec<_> = (0..1000).map(|k| check(k < successes)).collect();
        ambient_eval::summarize(&checks, &vec![smooth; 1000])
    }

    #[test]
    fn pick_best_takes_the_smoothest_within_one_point_of_the_top_success() {
        // 70.0 % is top; 69.1 % is within a point and smoothest; 68.9 % is not within.
        let m = [
            metrics(700, 50.0),
            metrics(691, 40.0),
            metrics(689, 10.0),
            metrics(695, 45.0),
        ];
        assert_eq!(pick_best(&m.iter().collect::<Vec<_>>()), Some(1));
        assert_eq!(pick_best(&m[2..3].iter().collect::<Vec<_>>()), Some(0));
        assert_eq!(pick_best(&[]), None);
    }
}
