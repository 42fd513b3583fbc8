//! Sweeps: train and evaluate a grid of recipes (data filtering, co-training over α,
//! Ambient over σ_tmin, the "D_q only above t_min" ablation, and Ambient with the t_min
//! classifier's per-sample σ_tmin) on one pair of datasets of any environment,
//! resumably, and write the paper-style table, the Pareto plot and `results.json`.

use std::path::Path;
use std::time::Instant;

use ambient_datasets::atomic::write_atomic;
use ambient_datasets::generate::Runtime;
use ambient_nmp::policy::Policy;
use ambient_nmp::trainer::Trainer;

use super::annotate::{annotate_dq, read_annotation, AnnotationSummary, SIGMA_FILE};
use super::dataset_rows::dataset_row;
pub use super::dataset_rows::{dataset_psd, DatasetResult};
use super::error::{bail, Context, Result};
use super::evaluate::{evaluate_checkpoint, one_line, EvalConfig, EvalReport};
use super::grid::same_step_runs_trained;
pub use super::grid::{
    annotation_dir, best_runs, pick_best, runs, same_step_runs, Method, RunResult, RunSpec,
    SnapshotScore, SweepResults, ANNOTATED_RUN,
};
use super::report::write_reports;
use super::run::{snapshot_dir, snapshots, train_run, train_runs_together, RunConfig};
use super::sweep_config::validate;
pub use super::sweep_config::{Grid, SnapshotSelection, SweepConfig, SweepData, SweepEval};
pub use super::sweep_data::{arm_data_config, generate_data, maze_data_config};
use crate::environment::{environment_of, Environment};

/// The annotation of `dq` against `dp` in [`annotation_dir`]: read back when a finished
/// one was made with the same inputs and settings, made otherwise. One made with other
/// settings is an error rather than replaced, since a run may have trained on it.
fn ensure_annotation(
    cfg: &SweepConfig,
    dp: &Path,
    dq: &Path,
    device: tch::Device,
) -> Result<AnnotationSummary> {
    let dir = annotation_dir(cfg);
    let steps = cfg.train.diffusion_steps;
    if let Some(done) = read_annotation(&dir)? {
        if done.made_with(dp, dq, &cfg.annotate, steps) {
            return Ok(done);
        }
        bail!(
            "{}: this annotation was made with other datasets or classifier settings (seed {}, {} steps, tau {}); remove it or choose another `out`",
            dir.display(),
            done.seed,
            done.classifier_steps,
            done.tau
        );
    }
    tracing::info!(
        "annotating D_q: the t_min classifier, {} steps",
        cfg.annotate.steps
    );
    let bar = super::progress_bar(
        cfg.annotate.steps,
        "classifier {bar:40} {pos}/{len} [{elapsed_precise} < {eta}] {msg}",
    );
    let t0 = Instant::now();
    let summary = annotate_dq(dp, dq, &dir, &cfg.annotate, steps, device, &|s, l| {
        bar.set_position(s as u64);
        bar.set_message(format!("BCE {l:.4}"));
    });
    bar.finish_and_clear();
    let summary = summary?;
    tracing::info!(
        "D_q's sigma_tmin = {:.4} (t_min = {}) in {:.0} s; per-sample sigma in {}",
        summary.sigma_tmin,
        summary.t_min,
        t0.elapsed().as_secs_f64(),
        dir.join(SIGMA_FILE).display()
    );
    Ok(summary)
}

/// How a sweep runs: where its networks train, how datasets are generated, and the
/// command quoted in its report.
#[derive(Debug, Clone)]
pub struct SweepContext {
    pub device: tch::Device,
    /// Worker processes and parallelism for generating the datasets (needed only when
    /// `data.dir` is unset and the datasets are not generated yet).
    pub runtime: Option<Runtime>,
    /// The command line that reproduces the sweep, quoted in `results.md`.
    pub command: String,
    /// Write `results.{json,md}` and the Pareto plot. A distributed sweep's tasks each
    /// run a few runs without them; its driver writes them once over every run.
    pub reports: bool,
}

/// Runs the whole sweep (resuming whatever a previous call finished) and writes the
/// reports into `cfg.out`: generates (or resumes) the datasets unless `cfg.data.dir`
/// names them, trains and evaluates each run of the grid (only those in `only`, if
/// any), and writes `results.{json,md}` and the Pareto plot.
///
/// ```no_run
/// use ambient_eval::harness::{read_config, sweep, SweepConfig, SweepContext};
/// let mut cfg: SweepConfig = read_config("configs/maze_sweep.toml".as_ref()).unwrap();
/// cfg.data.dir = Some("runs/maze-sweep/data".into()); // datasets generated before
/// cfg.train.steps = 200;
/// let ctx = SweepContext { device: tch::Device::Cpu, runtime: None, command: "example".into(), reports: true };
/// let results = sweep(&cfg, &[], &ctx).unwrap();
/// println!("{} runs; best: {:?}", results.runs.len(), results.best);
/// ```
pub fn sweep(cfg: &SweepConfig, only: &[String], ctx: &SweepContext) -> Result<SweepResults> {
    validate(cfg)?;
    for (run, twin, step) in same_step_runs_trained(cfg, only) {
        tracing::warn!(
            "{run} trains the same run as {twin}: both σ_tmin name diffusion step {step} of {}",
            cfg.train.diffusion_steps
        );
    }
    let device = ctx.device;
    let started = Instant::now();
    std::fs::create_dir_all(&cfg.out)
        .with_context(|| format!("{}: cannot create", cfg.out.display()))?;
    let data = match &cfg.data.dir {
        Some(d) => d.clone(),
        None => {
            let out = cfg.out.join("data");
            let Some(rt) = &ctx.runtime else {
                bail!(
                    "{}: the sweep's datasets must be generated, but no runtime was given (set data.dir to existing datasets)",
                    out.display()
                );
            };
            generate_data(&cfg.data, &out, rt)?;
            out
        }
    };
    let (dp, dq) = (data.join("dp"), data.join("dq"));
    let env = environment_of(ambient_datasets::Dataset::open(&dp)?.scene());
    let criteria = cfg.eval.criteria.unwrap_or_else(|| env.default_criteria());
    let rollout = match cfg.train.policy {
        Policy::Chunk(spec) => Some(spec),
        Policy::FullPlan => None,
    };
    // Shared by every labelled evaluation: a label changes how runs are scored, rarely
    // the criteria, and a row of other settings is recomputed in place.
    let rows = cfg.out.join(DATASET_ROWS_DIR);
    let mut datasets = Vec::new();
    for (role, dir, file) in [("D_p", &dp, "dp.json"), ("D_q", &dq, "dq.json")] {
        datasets.push(dataset_row(
            role,
            dir,
            &criteria,
            rollout,
            &rows.join(file),
        )?);
    }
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
    if specs.iter().any(|s| s.method == Method::AmbientAnnotated) {
        let summary = ensure_annotation(cfg, &dp, &dq, device)?;
        for spec in &mut specs {
            if spec.method == Method::AmbientAnnotated {
                spec.value = Some(summary.sigma_tmin);
            }
        }
    }
    for spec in &specs {
        check_run_record(spec)?;
    }
    if cfg.train_together {
        train_pending_together(&specs, device)?;
    }
    let mut results = Vec::new();
    for (k, spec) in specs.iter().enumerate() {
        tracing::info!("run {}/{}: {}", k + 1, specs.len(), spec.name);
        results.push(run_one(cfg, spec, env.as_ref(), device)?);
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
    if ctx.reports {
        write_reports(cfg, env.as_ref(), &out, &ctx.command)?;
    }
    Ok(out)
}

/// The folder (in the sweep's `out`, shared by labelled evaluations) that keeps the
/// datasets' own rows (`dp.json`, `dq.json`; [`dataset_row`]).
pub const DATASET_ROWS_DIR: &str = "dataset-rows";

/// What a run folder records about the run it holds, so a changed config is noticed.
const RUN_FILE: &str = "run.json";

/// Refuses a run folder that holds a run of another config; records the config in a
/// new one.
fn check_run_record(spec: &RunSpec) -> Result<()> {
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
    Ok(())
}

/// Whether the run's checkpoint has reached its step budget.
fn trained(spec: &RunSpec) -> Result<bool> {
    let ckpt = spec.run.out.join("checkpoint");
    Ok(Trainer::locate(&ckpt).join("checkpoint.json").exists()
        && Trainer::read_meta(&ckpt)?.step >= spec.run.train.steps)
}

/// Records a run's training time after a session that trained `together` runs as one
/// network in `session_s` seconds: `wall_time_s` is the run's checkpoint's
/// [`CheckpointMeta::train_time_s`](ambient_nmp::trainer::CheckpointMeta) (every
/// session's, its share of those it trained together in), so a resumed run counts all of
/// it; null when an older checkpoint did not record it.
fn write_train_time(spec: &RunSpec, session_s: f64, together: usize) -> Result<()> {
    let timing = spec.run.out.join(TRAIN_TIME_FILE);
    let total = Trainer::read_meta(&spec.run.out.join("checkpoint"))?.train_time_s;
    let body = serde_json::json!({
        "wall_time_s": total,
        "session_wall_time_s": session_s,
        "trained_together": together,
    });
    write_atomic(&timing, body.to_string().as_bytes())
        .with_context(|| format!("{}: cannot write", timing.display()))
}

/// Where a run records its training time.
const TRAIN_TIME_FILE: &str = "train-time.json";

/// Trains every run of `specs` that has not reached its budget together as one
/// network, when there are at least two.
fn train_pending_together(specs: &[RunSpec], device: tch::Device) -> Result<()> {
    let mut pending = Vec::new();
    for spec in specs {
        if !trained(spec)? {
            pending.push(spec);
        }
    }
    if pending.len() < 2 {
        return Ok(());
    }
    tracing::info!("training {} runs together", pending.len());
    let t0 = Instant::now();
    let runs: Vec<&RunConfig> = pending.iter().map(|s| &s.run).collect();
    train_runs_together(&runs, true, device)?;
    let secs = t0.elapsed().as_secs_f64();
    for spec in pending {
        write_train_time(spec, secs, runs.len())?;
    }
    Ok(())
}

/// Trains (or resumes) and evaluates one run; a run whose `eval/eval.json` exists for
/// the same config is read back instead of redone.
fn run_one(
    cfg: &SweepConfig,
    spec: &RunSpec,
    env: &dyn Environment,
    device: tch::Device,
) -> Result<RunResult> {
    let dir = &spec.run.out;
    let eval_dir = dir.join(cfg.eval.named("eval"));
    let ckpt = dir.join("checkpoint");
    let timing = dir.join(TRAIN_TIME_FILE);
    let config = cfg.eval.config(env, cfg.eval.queries, cfg.eval.seed);
    if !trained(spec)? {
        let t0 = Instant::now();
        train_run(&spec.run, true, None, device)?;
        write_train_time(spec, t0.elapsed().as_secs_f64(), 1)?;
    }
    let (chosen, snapshot_step, snapshots) = match cfg.eval.select_snapshot {
        None => (ckpt.clone(), None, Vec::new()),
        Some(sel) => {
            let (k, scores) = select_snapshot(cfg, sel, dir, env, device)?;
            let step = scores[k].step;
            (snapshot_dir(dir, step), Some(step), scores)
        }
    };
    let report = cached_or_evaluate(&chosen, env, &config, device, &eval_dir)?;
    println!("{}", one_line(&report));
    let timing = std::fs::read_to_string(&timing)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    // The checkpoint's own record, so a run resumed across sessions counts all of them.
    let train_wall_time_s = Trainer::read_meta(&ckpt)?.train_time_s;
    let trained_together = timing
        .as_ref()
        .and_then(|v| v["trained_together"].as_u64())
        .map(|k| k as usize)
        .filter(|&k| k > 1);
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
        trained_together,
        eval_wall_time_s: report.wall_time_s,
    })
}

/// The report in `out` if it evaluated `ckpt` with `config`, else a fresh evaluation.
fn cached_or_evaluate(
    ckpt: &Path,
    env: &dyn Environment,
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
    evaluate_checkpoint(ckpt, env, config, device, out)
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
    env: &dyn Environment,
    device: tch::Device,
) -> Result<(usize, Vec<SnapshotScore>)> {
    let found = snapshots(dir)?;
    if found.is_empty() {
        bail!(
            "{}: no snapshots to select from (the run was trained without snapshot_every; remove the folder to retrain it)",
            dir.join("snapshots").display()
        );
    }
    let config = cfg.eval.config(env, sel.queries, sel.seed);
    let mut rows = Vec::new();
    let mut csv = String::from(
        "step,success_rate,success_ci_lower,success_ci_upper,smoothness,smoothness_se\n",
    );
    for (step, path) in found {
        let out = dir
            .join(cfg.eval.named("validation"))
            .join(format!("step-{step:06}"));
        let m = cached_or_evaluate(&path, env, &config, device, &out)?.metrics;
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
    let Some(k) = pick_best(&rows.iter().map(|r| &r.metrics).collect::<Vec<_>>()) else {
        bail!("{}: no snapshot was evaluated", dir.display());
    };
    tracing::info!(
        "{}: snapshot of step {} selected",
        dir.display(),
        rows[k].step
    );
    Ok((k, rows))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Metrics;
    use ambient_nmp::diffusion::Prediction;
    use ambient_nmp::diffusion::Sampler;
    use ambient_nmp::loss::LossKind;
    use ambient_nmp::trainer::TrainConfig;

    fn shipped(name: &str) -> SweepConfig {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../configs")
            .join(name);
        let cfg: SweepConfig =
            crate::harness::read_config(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        validate(&cfg).unwrap();
        if let Policy::Chunk(spec) = cfg.train.policy {
            spec.check().unwrap();
        }
        cfg
    }

    #[test]
    fn a_same_step_pair_is_warned_of_only_when_both_runs_train() {
        // The arm grid's σ_tmin 0.0125 and 0.025 are both step 0 at T = 100.
        let cfg = shipped("shelf_sweep.toml");
        let only = |names: &[&str]| names.iter().map(|n| n.to_string()).collect::<Vec<_>>();
        let pair = (
            "ambient-sigma-0.025".to_string(),
            "ambient-sigma-0.0125".to_string(),
            0,
        );
        assert_eq!(same_step_runs_trained(&cfg, &[]), vec![pair.clone()]);
        assert_eq!(
            same_step_runs_trained(
                &cfg,
                &only(&["ambient-sigma-0.0125", "ambient-sigma-0.025"])
            ),
            vec![pair]
        );
        for one in [
            &["ambient-sigma-0.025"][..],
            &["ambient-sigma-0.0125", "filter"],
            &["cotrain-alpha-0.01"],
        ] {
            assert!(
                same_step_runs_trained(&cfg, &only(one)).is_empty(),
                "{one:?}"
            );
        }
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
    fn the_shelf_sweeps_share_their_runs_and_bracket_the_papers_optima() {
        let n1 = shipped("shelf_sweep.toml");
        let best = shipped("shelf_sweep_best_of_100.toml");
        // The wide file is the same sweep on a wider network: data, grid and evaluation
        // equal, so its figures compare with the narrow runs' query for query.
        let wide = shipped("shelf_sweep_wide.toml");
        assert_eq!(
            (&wide.data, &wide.grid, &wide.eval),
            (&n1.data, &n1.grid, &n1.eval)
        );
        assert_eq!(wide.train.model.down_dims, [32, 64, 128]);
        assert_ne!(wide.out, n1.out);
        let wide_best = shipped("shelf_sweep_wide_best_of_100.toml");
        assert_eq!(
            SweepConfig {
                eval: wide.eval.clone(),
                ..wide_best.clone()
            },
            wide
        );
        assert_eq!(wide_best.eval, best.eval);
        assert_eq!(n1.data.environment, ambient_datasets::BuiltInScene::Shelf);
        assert_eq!((n1.train.model.dof, n1.train.policy), (7, Policy::FullPlan));
        assert!(n1.grid.cotrain_alpha.contains(&0.091));
        assert!(n1.grid.ambient_sigma_tmin.contains(&0.025));
        // The best-of-100 file differs only in [eval]: it retrains nothing, and its
        // queries are the first ones of the same held-out stream.
        assert_eq!((best.eval.best_of, best.eval.seed), (100, n1.eval.seed));
        // All of the same queries, certifying only the candidates that can still win.
        assert_eq!(best.eval.queries, n1.eval.queries);
        assert!(n1.eval.check_all_candidates && !best.eval.check_all_candidates);
        assert_ne!(best.eval.named("eval"), n1.eval.named("eval"));
        assert_eq!(
            SweepConfig {
                eval: n1.eval.clone(),
                ..best
            },
            n1
        );
        let (dp, dq) = (Path::new("dp"), Path::new("dq"));
        let names: Vec<String> = runs(&n1, dp, dq).into_iter().map(|r| r.name).collect();
        for run in ["filter", "cotrain-alpha-0.091", "ambient-sigma-0.025"] {
            assert!(names.iter().any(|n| n == run), "{run} not in {names:?}");
        }
    }

    #[test]
    fn the_shelf_headline_files_are_the_wide_sweeps_three_runs_on_the_default_sampler() {
        let wide = shipped("shelf_sweep_wide.toml");
        let head = shipped("shelf_headline.toml");
        let best = shipped("shelf_headline_best_of_100.toml");
        // The wide sweep's data, network and budget, only the paper's three runs, the
        // default sampler, snapshots selected on validation queries.
        assert_eq!(head.data, wide.data);
        assert_eq!(
            TrainConfig {
                sampler: wide.train.sampler,
                ..head.train.clone()
            },
            wide.train
        );
        assert_eq!(head.train.sampler, Sampler::default());
        let (dp, dq) = (Path::new("dp"), Path::new("dq"));
        let names: Vec<String> = runs(&head, dp, dq).into_iter().map(|r| r.name).collect();
        assert_eq!(
            names,
            ["filter", "cotrain-alpha-0.091", "ambient-sigma-0.025"]
        );
        let sel = head.eval.select_snapshot.expect("snapshots selected");
        assert_ne!(sel.seed, head.eval.seed);
        assert_eq!(head.train.steps % head.snapshot_every, 0);
        // Best of 100 retrains nothing: only [eval] differs, same held-out stream.
        assert_eq!(
            SweepConfig {
                eval: head.eval.clone(),
                ..best.clone()
            },
            head
        );
        assert_eq!((best.eval.best_of, best.eval.seed), (100, head.eval.seed));
        assert_eq!(best.eval.queries, head.eval.queries);
        assert!(!best.eval.check_all_candidates);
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
        let check = |success: bool| crate::PlanCheck {
            colliding_checks: usize::from(!success),
            max_penetration: 0.0,
            start_error: 0.0,
            goal_error: 0.0,
            success,
        };
        let checks: Vec<_> = (0..1000).map(|k| check(k < successes)).collect();
        crate::summarize(&checks, &vec![smooth; 1000])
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
