//! A sweep's configuration, the file `ambient sweep --config` reads: its datasets,
//! evaluation, snapshot selection and grid, and the checks a config passes before
//! anything trains.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use ambient_datasets::BuiltInScene;
use ambient_nmp::classifier::ClassifierConfig;
use ambient_nmp::diffusion::Sampler;
use ambient_nmp::policy::{ChunkSpec, Policy};
use ambient_nmp::spline_projection::SplineProjection;
use ambient_nmp::trainer::TrainConfig;

use super::error::{bail, HarnessError, Result};
use super::evaluate::EvalConfig;
use crate::environment::Environment;
use crate::SuccessCriteria;

/// The datasets of a sweep: generated into OUT/data unless `dir` names existing ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepData {
    /// A folder holding `dp/` and `dq/` to use as they are.
    pub dir: Option<PathBuf>,
    /// Which environment to generate for: `maze` (GCS D_p, RRT D_q) or `shelf` (the
    /// arm: trajectory-optimised D_p, RRTConnect D_q). Ignored with `dir` (the datasets
    /// say which scene they are on).
    pub environment: BuiltInScene,
    /// Scene file for generation (default: the paper's maze, or the built-in shelf).
    pub scene: Option<PathBuf>,
    /// D_p plans to generate.
    pub dp: usize,
    /// D_q plans to generate.
    pub dq: usize,
    /// D_q planner. Maze: ompl-rrt (default), native-rrt, ompl-rrt-connect,
    /// native-rrt-connect; shelf: native-rrt-connect (default), ompl-rrt-connect.
    pub dq_planner: Option<String>,
    /// Waypoints per generated plan (default: the generator's, 64 for the maze and 100
    /// for the arm). A chunk policy
    /// resamples plans at its control period, so plans up to 16 s at 10 Hz want ≥ 161.
    pub horizon: Option<usize>,
    pub seed: u64,
}

impl Default for SweepData {
    fn default() -> Self {
        Self {
            dir: None,
            environment: BuiltInScene::Maze,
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
    /// Success criteria; `None`: the environment's (the paper's maze or arm values).
    pub criteria: Option<SuccessCriteria>,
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
    /// Overrides every full-plan run's `spline_projection`: `K` control points of the
    /// cubic B-spline each sampled plan is projected onto, 0 for none.
    pub spline_control_points: Option<usize>,
    /// `false`: fully check only the best-of-N candidates that can still win (the same
    /// pick from a fraction of the checking; the candidates' own figures are then not
    /// reported). `true` (the default): check every candidate.
    pub check_all_candidates: bool,
}

impl SweepEval {
    /// `base` for the unlabelled evaluation, else `base-LABEL`.
    pub fn named(&self, base: &str) -> String {
        match &self.label {
            Some(l) => format!("{base}-{l}"),
            None => base.to_string(),
        }
    }

    /// The report `stem.ext` of this evaluation in `out` (`stem-LABEL.ext` if labelled).
    pub fn report(&self, out: &Path, stem: &str, ext: &str) -> PathBuf {
        out.join(format!("{}.{ext}", self.named(stem)))
    }

    /// This evaluation's settings for `queries` queries of `seed` on `env`.
    pub(crate) fn config(&self, env: &dyn Environment, queries: usize, seed: u64) -> EvalConfig {
        let criteria = self.criteria.unwrap_or_else(|| env.default_criteria());
        EvalConfig {
            diffusion_sampler: self.diffusion_sampler,
            low_pass_time_constant: self.low_pass_time_constant,
            spline_control_points: self.spline_control_points,
            check_all_candidates: self.check_all_candidates,
            ..EvalConfig::held_out(env, queries, self.best_of, seed, criteria)
        }
    }
}

impl Default for SweepEval {
    fn default() -> Self {
        Self {
            queries: 1000,
            best_of: 1,
            seed: 1,
            criteria: None,
            select_snapshot: None,
            label: None,
            diffusion_sampler: None,
            low_pass_time_constant: None,
            spline_control_points: None,
            check_all_candidates: true,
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
    /// Add the run `ambient-annotated`: Ambient with every D_q sample's own σ_tmin from
    /// the t_min classifier (`annotate`, as `ambient annotate` makes it), in place of one
    /// swept value. The classifier trains once per sweep, into OUT/annotation.
    pub ambient_annotated: bool,
}

impl Default for Grid {
    fn default() -> Self {
        Self {
            filter: true,
            cotrain_alpha: vec![0.005, 0.01, 0.019, 0.05, 0.1, 0.3],
            ambient_sigma_tmin: vec![0.025, 0.05, 0.074, 0.1, 0.2, 0.4],
            ablation_sigma_tmin: vec![0.074],
            ambient_annotated: false,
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
    /// Train the runs that still need training together, as the members of one
    /// network (`MemberTrainer`: each run's losses, checkpoints and samples follow its
    /// solo training to floating-point tolerance; in the benchmark on 2 cores 14
    /// maze-default runs train 1.9× and 14 closed-loop runs 1.1× faster than one after
    /// another, and the full maze grid ran slower than that, docs/BENCHMARKS.md).
    /// `false`: one run after another.
    #[serde(default = "yes")]
    pub train_together: bool,
    /// The t_min classifier of the `ambient-annotated` run (`grid.ambient_annotated`);
    /// its noise schedule is `train.diffusion_steps`'. More `steps` cost about as much
    /// time each as a training step of the default maze network.
    #[serde(default)]
    pub annotate: ClassifierConfig,
}

fn yes() -> bool {
    true
}

fn default_every() -> usize {
    500
}

/// Checks what serde cannot: values in range, a grid that names at least one run.
pub(crate) fn validate(cfg: &SweepConfig) -> Result<()> {
    let in_unit = |field: &str, v: &[f64]| -> Result<()> {
        match v.iter().find(|x| !(0.0..=1.0).contains(*x)) {
            Some(bad) => bail!("grid.{field} = {bad}: must lie in [0, 1]"),
            None => Ok(()),
        }
    };
    in_unit("cotrain_alpha", &cfg.grid.cotrain_alpha)?;
    in_unit("ambient_sigma_tmin", &cfg.grid.ambient_sigma_tmin)?;
    in_unit("ablation_sigma_tmin", &cfg.grid.ablation_sigma_tmin)?;
    if cfg.grid.ambient_annotated {
        cfg.annotate
            .check()
            .map_err(|e| HarnessError::Invalid(format!("annotate: {e}")))?;
    }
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
        .map_err(|e| HarnessError::Invalid(format!("eval.low_pass_time_constant = {tau}: {e}")))?;
    }
    if let Some(k) = cfg.eval.spline_control_points.filter(|&k| k > 0) {
        if matches!(cfg.train.policy, Policy::Chunk(_)) {
            bail!(
                "eval.spline_control_points = {k}: projects full plans, but train.policy is a chunk policy (its executed positions take eval.low_pass_time_constant)"
            );
        }
        SplineProjection::new(k)
            .check(usize::MAX)
            .map_err(|e| HarnessError::Invalid(format!("eval.spline_{e}")))?;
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
