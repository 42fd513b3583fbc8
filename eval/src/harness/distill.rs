//! Distilling a trained planner into a one- or two-call student on an environment's
//! queries ([`distill_run`]): the conditions are drawn here (held-out query streams for
//! a full-plan planner, the teacher's own closed-loop rollouts for a chunk policy), the
//! student is trained by [`ambient_nmp::distill`], and the run resumes after a kill.
//!
//! Files in `out`: `teacher-pairs.safetensors` and `teacher-pairs.json` (the teacher's
//! plans and what they were drawn from; reused on resume), `loss.csv`, and `checkpoint/`
//! (an ordinary checkpoint: `ambient plan`, `eval`, `view` and Python take it).

use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

use ambient_nmp::distill::{DistillConfig, Distillation, Distiller, TeacherPairs};
use ambient_nmp::policy::Policy;
use ambient_nmp::trainer::Trainer;

use super::error::{HarnessError, Result};
use super::evaluate::checked_meta;
use crate::environment::Environment;

/// Conditions sampled by the teacher per batch while the pairs are drawn.
const PAIR_BATCH: usize = 512;
/// Queries rolled out per batch when a chunk policy's conditions are drawn.
const ROLLOUT_BATCH: usize = 256;
/// At most this many held-out queries are rolled out per wanted condition block
/// before giving up (a rollout yields at least one condition unless its start is its
/// goal).
const MAX_ROLLOUT_ROUNDS: usize = 64;

/// One distillation: the teacher, where it goes, and its settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DistillRun {
    /// The teacher's checkpoint folder.
    pub teacher: PathBuf,
    /// The distillation's folder (its student is `out/checkpoint`).
    pub out: PathBuf,
    #[serde(default)]
    pub config: DistillConfig,
    /// Seed of the held-out query stream the conditions are drawn from. Keep it apart
    /// from the evaluation's (tables use 1, snapshot selection 2) so the student is
    /// never trained on the queries it is scored on.
    #[serde(default = "default_query_seed")]
    pub query_seed: u64,
    /// A checkpoint every this many steps (and at the end).
    #[serde(default = "default_every")]
    pub checkpoint_every: usize,
}

fn default_query_seed() -> u64 {
    1000
}

fn default_every() -> usize {
    500
}

/// What the pairs in `out` were drawn from: resuming reuses them only if it matches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct PairsRecord {
    teacher: String,
    teacher_step: usize,
    pairs: usize,
    seed: u64,
    conditions: serde_json::Value,
}

/// Distils `run.teacher` (checked against `env`'s scene) into `run.out/checkpoint`,
/// resuming a distillation found there when `resume`; returns the student's folder.
pub fn distill_run(
    run: &DistillRun,
    env: &dyn Environment,
    resume: bool,
    device: tch::Device,
) -> Result<PathBuf> {
    run.config
        .check()
        .map_err(|m| HarnessError::Invalid(format!("distillation: {m}")))?;
    let meta = checked_meta(&run.teacher, env)?;
    std::fs::create_dir_all(&run.out).map_err(|e| io(&run.out, e))?;
    let teacher = Trainer::load_for_sampling(&run.teacher, device)?;
    let conditions = match teacher.config.policy {
        Policy::FullPlan => serde_json::json!({
            "kind": "held_out_queries", "environment": env.name(), "seed": run.query_seed,
        }),
        Policy::Chunk(_) => serde_json::json!({
            "kind": "teacher_rollouts", "environment": env.name(), "seed": run.query_seed,
            "goal_tolerance": env.default_criteria().goal_tolerance,
        }),
    };
    let record = PairsRecord {
        teacher: run.teacher.display().to_string(),
        teacher_step: meta.step,
        pairs: run.config.pairs,
        seed: run.config.seed,
        conditions: conditions.clone(),
    };
    let pairs = teacher_pairs(&teacher, &record, run, env, device)?;
    let ckpt = run.out.join("checkpoint");
    let resuming = resume && Trainer::locate(&ckpt).join("checkpoint.json").exists();
    let mut distiller = if resuming {
        let d = Distiller::resume(&ckpt, pairs, device)?;
        if d.config() != &run.config {
            return Err(HarnessError::Invalid(format!(
                "{}: distilled with {:?}, asked to resume with {:?} (start a new --out, or \
                 resume with the same settings)",
                ckpt.display(),
                d.config(),
                run.config
            )));
        }
        tracing::info!(
            "resuming the distillation at step {} of {}",
            d.student().step,
            run.config.steps
        );
        d
    } else {
        let distillation = Distillation {
            teacher: record.teacher.clone(),
            teacher_step: meta.step,
            teacher_sampler: meta.config.sampler,
            config: run.config.clone(),
            conditions,
        };
        Distiller::new(teacher, run.config.clone(), pairs, Some(distillation))?
    };
    let mut provenance = meta.provenance.clone();
    provenance["teacher"] = serde_json::json!(record.teacher);
    let csv = run.out.join("loss.csv");
    let step = distiller.student().step;
    super::run::keep_rows_before(&csv, step)?;
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&csv)
        .map_err(|e| io(&csv, e))?;
    if step == 0 {
        writeln!(log, "step,loss,lr").map_err(|e| io(&csv, e))?;
    }
    let total = run.config.steps;
    let bar = super::progress_bar(
        total,
        "distill {bar:40} {pos}/{len} [{elapsed_precise} < {eta}] {msg}",
    );
    bar.set_position(step as u64);
    let progress = super::ProgressLog::new(&bar, step, total);
    while !distiller.finished() {
        let lr = distiller.lr();
        let loss = distiller.step();
        let step = distiller.student().step;
        writeln!(log, "{step},{loss},{lr}").map_err(|e| io(&csv, e))?;
        bar.set_position(step as u64);
        bar.set_message(format!("loss {loss:.5}"));
        if step.is_multiple_of(run.checkpoint_every.max(1)) || step == total {
            log.flush().map_err(|e| io(&csv, e))?;
            distiller.save(&ckpt, provenance.clone())?;
            progress.checkpoint("distill", step, loss);
        }
    }
    bar.finish_and_clear();
    Ok(ckpt)
}

/// The teacher's pairs: read from `out` when they were drawn with the same teacher and
/// settings, else drawn now and written there.
fn teacher_pairs(
    teacher: &Trainer,
    record: &PairsRecord,
    run: &DistillRun,
    env: &dyn Environment,
    device: tch::Device,
) -> Result<TeacherPairs> {
    let (file, json) = (
        run.out.join("teacher-pairs.safetensors"),
        run.out.join("teacher-pairs.json"),
    );
    if file.exists() && json.exists() {
        let text = std::fs::read_to_string(&json).map_err(|e| io(&json, e))?;
        if serde_json::from_str::<PairsRecord>(&text).ok().as_ref() == Some(record) {
            return Ok(TeacherPairs::load(&file, device)?);
        }
        tracing::warn!(
            "{}: drawn for other settings; drawing the teacher's pairs again",
            json.display()
        );
    }
    let cond = conditions(teacher, run, env)?;
    let bar = super::progress_bar(
        run.config.pairs,
        "teacher {bar:40} {pos}/{len} plans [{elapsed_precise} < {eta}]",
    );
    let pairs = TeacherPairs::generate(
        teacher,
        &cond,
        teacher.config.sampler,
        run.config.seed,
        PAIR_BATCH,
        &mut |done| bar.set_position(done as u64),
    )?;
    bar.finish_and_clear();
    pairs.save(&file)?;
    let tmp = json.with_extension("tmp");
    std::fs::write(
        &tmp,
        serde_json::to_string_pretty(record).expect("serialisable"),
    )
    .map_err(|e| io(&tmp, e))?;
    std::fs::rename(&tmp, &json).map_err(|e| io(&json, e))?;
    Ok(pairs)
}

/// `run.config.pairs` normalised conditions for the teacher's policy.
fn conditions(teacher: &Trainer, run: &DistillRun, env: &dyn Environment) -> Result<tch::Tensor> {
    let wanted = run.config.pairs;
    let flat = |queries: &[crate::environment::EnvQuery]| -> (Vec<f32>, Vec<f32>) {
        let pick = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
        (
            queries.iter().flat_map(|q| pick(&q.start)).collect(),
            queries.iter().flat_map(|q| pick(&q.goal)).collect(),
        )
    };
    match teacher.config.policy {
        Policy::FullPlan => {
            let queries = env.held_out_queries(wanted, run.query_seed)?;
            let (starts, goals) = flat(&queries);
            Ok(teacher.query_conditions(&starts, &goals)?)
        }
        Policy::Chunk(_) => {
            // Roll the teacher out on blocks of the query stream until enough
            // re-planning points are met; the first `wanted` are kept.
            let tolerance = env.default_criteria().goal_tolerance;
            let mut parts = Vec::new();
            let mut have = 0i64;
            let mut asked = 0;
            let per_round = ROLLOUT_BATCH.min(wanted);
            // The stream's prefix, regenerated only when a round runs past it, at twice
            // the length each time (a stream is drawn whole from its first query).
            let mut queries = Vec::new();
            for round in 0..MAX_ROLLOUT_ROUNDS {
                if have as usize >= wanted {
                    break;
                }
                asked += per_round;
                if queries.len() < asked {
                    queries = env.held_out_queries(asked.max(2 * queries.len()), run.query_seed)?;
                }
                let block = &queries[asked - per_round..asked];
                let (starts, goals) = flat(block);
                let rollouts = teacher.rollout(
                    &starts,
                    &goals,
                    1,
                    run.config.seed ^ round as u64,
                    tolerance,
                )?;
                let c = teacher.rollout_conditions(&rollouts, &goals, 1)?;
                have += c.size()[0];
                parts.push(c);
            }
            if (have as usize) < wanted {
                return Err(HarnessError::Invalid(format!(
                    "the teacher's rollouts of {asked} queries met {have} re-planning points, \
                     fewer than pairs = {wanted}"
                )));
            }
            Ok(tch::Tensor::cat(&parts, 0).narrow(0, 0, wanted as i64))
        }
    }
}

fn io(path: &Path, e: std::io::Error) -> HarnessError {
    HarnessError::Invalid(format!("{}: {e}", path.display()))
}
