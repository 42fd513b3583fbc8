//! The grid of a sweep: the runs its config names (one per recipe and parameter value),
//! their results as `results.json` lists them, and which run of each recipe is best.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use ambient_nmp::recipe::{Recipe, Weighting};
use ambient_nmp::schedule::NoiseSchedule;
use ambient_nmp::trainer::TrainConfig;

use super::annotate::SIGMA_FILE;
use super::dataset_rows::DatasetResult;
use super::run::{DataConfig, DqEntry, RunConfig};
use super::sweep_config::SweepConfig;
use crate::Metrics;

/// A training method of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Filter,
    Cotrain,
    Ambient,
    Ablation,
    /// Ambient with per-sample σ_tmin from the t_min classifier; its parameter is the
    /// classifier's σ_tmin for the whole dataset.
    AmbientAnnotated,
}

impl Method {
    /// Every method, in the order of the reports' table.
    pub const ALL: [Method; 5] = [
        Method::Filter,
        Method::Cotrain,
        Method::Ambient,
        Method::Ablation,
        Method::AmbientAnnotated,
    ];

    pub fn title(self) -> &'static str {
        match self {
            Method::Filter => "Data filtering",
            Method::Cotrain => "Co-training",
            Method::Ambient => "Ambient",
            Method::Ablation => "Ablation: D_q only above t_min",
            Method::AmbientAnnotated => "Ambient, per-sample σ_tmin (classifier)",
        }
    }

    /// The grid parameter's symbol (`α`, `σ_tmin`; empty for filtering).
    pub fn parameter(self) -> &'static str {
        match self {
            Method::Filter => "",
            Method::Cotrain => "α",
            Method::Ambient | Method::Ablation => "σ_tmin",
            Method::AmbientAnnotated => "D_q's σ_tmin",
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
    /// Wall-clock seconds the run spent in optimiser steps, over every session that
    /// trained it (its share of the steps it took together with other runs); null when
    /// its checkpoint predates the record.
    pub train_wall_time_s: Option<f64>,
    /// How many runs the last session that trained it trained together as one network
    /// (absent: alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trained_together: Option<usize>,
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

/// The grid's σ values that name the same diffusion step, as `(run, same run as, step)`:
/// σ_tmin converts to a step of the `train.diffusion_steps`-step schedule
/// ([`NoiseSchedule::step_at_sigma`]), so two values nearest one step train identical
/// runs. On the paper's 100-step cosine schedule the lowest step already has σ = 0.0251,
/// so its grid's σ_tmin = 0.0125 and 0.025 are both step 0.
///
/// ```
/// use ambient_eval::harness::{read_config, same_step_runs, SweepConfig};
/// // The arm sweep's grid, σ_tmin ∈ {0.0125, 0.025, 0.05, 0.1, 0.2}, at 100 steps.
/// let cfg: SweepConfig = read_config("../configs/shelf_sweep.toml".as_ref()).unwrap();
/// assert_eq!(
///     same_step_runs(&cfg),
///     [("ambient-sigma-0.025".to_string(), "ambient-sigma-0.0125".to_string(), 0)]
/// );
/// ```
pub fn same_step_runs(cfg: &SweepConfig) -> Vec<(String, String, usize)> {
    let schedule = NoiseSchedule::squaredcos_cap_v2(cfg.train.diffusion_steps);
    // The grid's own runs (names and σ from `runs`); the dataset folders do not matter.
    let specs = runs(cfg, Path::new("dp"), Path::new("dq"));
    let mut seen: Vec<(Method, usize, &str)> = Vec::new();
    let mut out = Vec::new();
    for spec in &specs {
        let (Method::Ambient | Method::Ablation, Some(sigma)) = (spec.method, spec.value) else {
            continue;
        };
        let step = schedule.step_at_sigma(sigma);
        match seen
            .iter()
            .find(|(m, t, _)| *m == spec.method && *t == step)
        {
            Some(&(_, _, first)) => out.push((spec.name.clone(), first.to_string(), step)),
            None => seen.push((spec.method, step, &spec.name)),
        }
    }
    out
}

/// The pairs of [`same_step_runs`] that a sweep restricted to `only` (empty: every run)
/// trains both of: only those are worth a warning, since `--only` may pick one of a pair.
pub(crate) fn same_step_runs_trained(
    cfg: &SweepConfig,
    only: &[String],
) -> Vec<(String, String, usize)> {
    let trained = |name: &str| only.is_empty() || only.iter().any(|o| o == name);
    same_step_runs(cfg)
        .into_iter()
        .filter(|(run, twin, _)| trained(run) && trained(twin))
        .collect()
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
    if cfg.grid.ambient_annotated {
        // The parameter is known once the classifier has run (`sweep` fills it in).
        let mut spec = mk(
            ANNOTATED_RUN.into(),
            Method::AmbientAnnotated,
            None,
            Recipe::Ambient { weighting },
            None,
        );
        for e in &mut spec.run.data.dq {
            e.annotations = Some(annotation_dir(cfg).join(SIGMA_FILE));
        }
        out.push(spec);
    }
    out
}

/// The name of the run of `grid.ambient_annotated`.
pub const ANNOTATED_RUN: &str = "ambient-annotated";

/// Where a sweep keeps the t_min classifier's annotation of its D_q.
pub fn annotation_dir(cfg: &SweepConfig) -> PathBuf {
    cfg.out.join("annotation")
}

/// Per method, the run with the highest success rate; among runs within one percentage
/// point of it, the smoothest (mean over successful plans).
pub fn best_runs(results: &[RunResult]) -> Vec<(Method, String)> {
    let mut best = Vec::new();
    for method in Method::ALL {
        let of: Vec<&RunResult> = results.iter().filter(|r| r.method == method).collect();
        let metrics: Vec<&Metrics> = of.iter().map(|r| &r.metrics).collect();
        if let Some(k) = pick_best(&metrics) {
            best.push((method, of[k].name.clone()));
        }
    }
    best
}

/// Index of the highest success rate; among those within one percentage point of it,
/// the smoothest (mean over successful plans; none counts as roughest).
pub fn pick_best(metrics: &[&Metrics]) -> Option<usize> {
    let top = metrics
        .iter()
        .map(|m| m.success_rate)
        .max_by(f64::total_cmp)?;
    let smooth = |m: &Metrics| m.smoothness.map_or(f64::INFINITY, |s| s.mean);
    (0..metrics.len())
        .filter(|&k| metrics[k].success_rate >= top - 0.01)
        .min_by(|&a, &b| smooth(metrics[a]).total_cmp(&smooth(metrics[b])))
}
