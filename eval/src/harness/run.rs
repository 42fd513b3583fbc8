//! Training runs: a run file (datasets, recipe, network, budget), trained resumably with
//! its loss curve, checkpoints and snapshots.

use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

use ambient_datasets::Dataset;
use ambient_nmp::members::MemberTrainer;
use ambient_nmp::recipe::{Quality, Source, StepAnnotation};
use ambient_nmp::schedule::NoiseSchedule;
use ambient_nmp::trainer::{TrainConfig, TrainSource, Trainer};

use super::error::{bail, Context, HarnessError, Result};

/// A D_q dataset and its annotation.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DqEntry {
    pub dir: PathBuf,
    #[serde(default = "one")]
    pub weight: f64,
    /// σ above which the dataset is used (Ambient); 1.0 never.
    #[serde(default = "one")]
    pub sigma_tmin: f64,
    /// σ below which the dataset is used; 0.0 never.
    #[serde(default)]
    pub sigma_tmax: f64,
    /// Per-sample annotations (`sigma_tmin [N]`, `sigma_tmax [N]`, e.g. from
    /// `ambient annotate`), replacing the dataset-level sigmas.
    #[serde(default)]
    pub annotations: Option<PathBuf>,
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    pub dp: Vec<PathBuf>,
    #[serde(default)]
    pub dq: Vec<DqEntry>,
}

/// The run file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    pub out: PathBuf,
    #[serde(default = "default_every")]
    pub checkpoint_every: usize,
    /// Keep a copy of the checkpoint every this many steps (and at the last step) in
    /// OUT/snapshots/step-NNNNNN, for evaluating a run at several points of its
    /// training; 0: none. Each snapshot costs the weights' disk space (not the optimiser's).
    #[serde(default)]
    pub snapshot_every: usize,
    pub data: DataConfig,
    #[serde(default)]
    pub train: TrainConfig,
}

fn default_every() -> usize {
    500
}

/// The device named `cpu`, `cuda` (the first CUDA device) or `cuda:N`, if this machine
/// has it: a missing GPU is an error, never a silent fall back to the CPU.
///
/// ```
/// use ambient_eval::harness::device;
/// assert_eq!(device("cpu").unwrap(), tch::Device::Cpu);
/// assert!(device("tpu").unwrap_err().to_string().contains("expected"));
/// if !tch::Cuda::is_available() {
///     assert!(device("cuda:1").unwrap_err().to_string().contains("no CUDA device"));
/// }
/// ```
pub fn device(name: &str) -> Result<tch::Device> {
    let cuda = |k: usize| {
        // libtorch's CUDA backend is loaded on demand (`ambient_nmp::cuda`).
        if let ambient_nmp::cuda::CudaSupport::Unavailable { reason } = ambient_nmp::cuda::load() {
            bail!("device = {name:?}: this torch has no CUDA support here ({reason})")
        }
        let have = ambient_nmp::cuda::device_count();
        if k < have {
            Ok(tch::Device::Cuda(k))
        } else if have == 0 {
            bail!("device = {name:?}: no CUDA device is available (libtorch's CUDA support is loaded, but it sees no GPU)")
        } else {
            bail!(
                "device = {name:?}: there are {have} CUDA devices (cuda:0 to cuda:{})",
                have - 1
            )
        }
    };
    match name {
        "cpu" => Ok(tch::Device::Cpu),
        "cuda" => cuda(0),
        other => match other.strip_prefix("cuda:").and_then(|k| k.parse().ok()) {
            Some(k) => cuda(k),
            None => bail!("device = {other:?}: expected \"cpu\", \"cuda\" or \"cuda:N\""),
        },
    }
}

fn load_sources(
    run: &RunConfig,
    schedule: &NoiseSchedule,
) -> Result<(Vec<TrainSource>, serde_json::Value)> {
    let mut datasets: Vec<(Dataset, Quality, f64, Option<StepAnnotation>)> = Vec::new();
    for d in &run.data.dp {
        datasets.push((Dataset::open(d)?, Quality::P, 1.0, None));
    }
    for e in &run.data.dq {
        let ds = Dataset::open(&e.dir)?;
        let ann = match &e.annotations {
            None => StepAnnotation::from_sigmas(schedule, e.sigma_tmin, e.sigma_tmax),
            Some(path) => {
                let (tmin, tmax) = read_sample_sigmas(path, ds.len())?;
                StepAnnotation::from_sample_sigmas(schedule, &tmin, &tmax)
            }
        }
        .with_context(|| format!("D_q dataset {}", e.dir.display()))?;
        datasets.push((ds, Quality::Q, e.weight, Some(ann)));
    }
    let Some(first) = datasets.first().map(|d| d.0.clone()) else {
        bail!("no datasets: [data] needs at least one dp entry");
    };
    let mut provenance = Vec::new();
    let mut sources = Vec::new();
    for (ds, quality, weight, annotation) in datasets {
        first.check_compatible(&ds)?;
        let m = ds.manifest();
        provenance.push(serde_json::json!({
            "dir": ds.dir(), "name": m.name, "scene_hash": m.scene.hash,
            "shards": m.shards.iter().map(|s| &s.sha256).collect::<Vec<_>>(),
        }));
        sources.push(TrainSource {
            source: Source {
                name: ds.dir().display().to_string(),
                len: ds.len(),
                quality,
                weight,
                annotation,
            },
            plans: ds.plans().to_vec(),
            durations: ds.durations().to_vec(),
            horizon: ds.horizon(),
            dof: ds.dof(),
        });
    }
    Ok((sources, serde_json::json!({ "datasets": provenance })))
}

/// Reads `sigma_tmin [N]` and `sigma_tmax [N]` from a safetensors file.
fn read_sample_sigmas(path: &Path, n: usize) -> Result<(Vec<f64>, Vec<f64>)> {
    let named = tch::Tensor::read_safetensors(path)
        .with_context(|| format!("{}: cannot read annotations", path.display()))?;
    let get = |name: &str| -> Result<Vec<f64>> {
        let t = named
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, t)| t)
            .ok_or_else(|| {
                HarnessError::Invalid(format!("{}: no tensor `{name}`", path.display()))
            })?;
        if t.size() != [n as i64] {
            bail!(
                "{}: tensor `{name}` has shape {:?}, the dataset has {n} samples",
                path.display(),
                t.size()
            );
        }
        Ok(Vec::<f64>::try_from(t.to_kind(tch::Kind::Double))?)
    };
    Ok((get("sigma_tmin")?, get("sigma_tmax")?))
}

/// Trains `run` to its step count (resuming OUT/checkpoint when `resume` and one
/// exists; an explicit `steps` then overrides the checkpoint's) and returns the
/// checkpoint folder.
pub fn train_run(
    run: &RunConfig,
    resume: bool,
    steps: Option<usize>,
    dev: tch::Device,
) -> Result<PathBuf> {
    let (mut trainer, mut book) = RunBook::open(run, resume, steps, dev)?;
    let total = trainer.config.steps;
    let bar = super::progress_bar(
        total,
        "train {bar:40} {pos}/{len} [{elapsed_precise} < {eta}] {msg}",
    );
    bar.set_position(trainer.step as u64);
    let log = super::ProgressLog::new(&bar, trainer.step, total);
    while trainer.step < total {
        let lr = trainer.config.optim.lr_at(trainer.step, total);
        let loss = trainer.train_step();
        book.record(trainer.step, loss, lr)?;
        bar.set_position(trainer.step as u64);
        bar.set_message(format!("loss {loss:.4}"));
        if book.save_due(trainer.step, total) {
            book.save(&trainer, total)?;
            log.checkpoint("train", trainer.step, loss);
        }
    }
    bar.finish_and_clear();
    Ok(book.ckpt)
}

/// Trains `runs` together as the members of one network ([`MemberTrainer`]), each to
/// its own checkpoint, loss log and snapshots exactly as [`train_run`] writes them, and
/// returns their checkpoint folders in order.
///
/// The runs must share the network, optimiser, step budget, batch size and policy (a
/// sweep's runs do); each resumes from its checkpoint when `resume`. Runs found at
/// different steps (a kill between two runs' checkpoints of the same step) are brought
/// level first: those behind train together up to the next run's step, then all go on
/// together. Each member follows its solo run to floating-point tolerance
/// (`nmp/tests/members.rs`).
pub fn train_runs_together(
    runs: &[&RunConfig],
    resume: bool,
    dev: tch::Device,
) -> Result<Vec<PathBuf>> {
    let mut trainers: Vec<Option<Trainer>> = Vec::with_capacity(runs.len());
    let mut books = Vec::with_capacity(runs.len());
    for run in runs {
        let (t, b) = RunBook::open(run, resume, None, dev)?;
        trainers.push(Some(t));
        books.push(b);
    }
    let steps_of = |ts: &[Option<Trainer>]| -> Vec<usize> {
        ts.iter()
            .map(|t| t.as_ref().map_or(0, |t| t.step))
            .collect()
    };
    let Some(first) = trainers.first().and_then(Option::as_ref) else {
        return Ok(Vec::new());
    };
    let (total, optim) = (first.config.steps, first.config.optim.clone());
    let bar = super::progress_bar(
        total,
        "train {bar:40} {pos}/{len} [{elapsed_precise} < {eta}] {msg}",
    );
    loop {
        let steps = steps_of(&trainers);
        let low = *steps.iter().min().expect("at least one run");
        if low >= total {
            break;
        }
        // The runs furthest behind train together up to the next run's step.
        let until = steps
            .iter()
            .copied()
            .filter(|&s| s > low)
            .min()
            .unwrap_or(total);
        let group: Vec<usize> = (0..steps.len()).filter(|&i| steps[i] == low).collect();
        if group.len() < runs.len() {
            tracing::warn!(
                "runs {group:?} are at step {low}, behind the others: training them to step {until} first"
            );
        }
        let mut members = MemberTrainer::new(
            group
                .iter()
                .map(|&i| trainers[i].take().expect("each run once"))
                .collect(),
        )?;
        bar.set_position(members.step() as u64);
        let log = super::ProgressLog::new(&bar, members.step(), total);
        while members.step() < until {
            let lr = optim.lr_at(members.step(), total);
            let losses = members.train_step()?;
            let step = members.step();
            for (k, &i) in group.iter().enumerate() {
                books[i].record(step, losses[k], lr)?;
            }
            bar.set_position(step as u64);
            bar.set_message(format!(
                "{} runs together, first loss {:.4}",
                losses.len(),
                losses[0]
            ));
            let mut saved = false;
            for (k, &i) in group.iter().enumerate() {
                if books[i].save_due(step, total) {
                    books[i].save(members.run(k)?, total)?;
                    saved = true;
                }
            }
            if saved {
                let what = format!("{} runs together (first loss shown)", losses.len());
                log.checkpoint(&what, step, losses[0]);
            }
        }
        for (t, &i) in members.into_runs()?.into_iter().zip(&group) {
            trainers[i] = Some(t);
        }
    }
    bar.finish_and_clear();
    Ok(books.into_iter().map(|b| b.ckpt).collect())
}

/// A run's files while it trains: its loss log, checkpoint and snapshots.
struct RunBook {
    out: PathBuf,
    ckpt: PathBuf,
    csv: PathBuf,
    log: std::fs::File,
    provenance: serde_json::Value,
    checkpoint_every: usize,
    snapshot_every: usize,
}

impl RunBook {
    /// The run's trainer (fresh, or resumed from OUT/checkpoint when `resume` and one
    /// exists; `steps` overrides its budget) and its open loss log, trimmed to the
    /// trainer's step.
    fn open(
        run: &RunConfig,
        resume: bool,
        steps: Option<usize>,
        dev: tch::Device,
    ) -> Result<(Trainer, Self)> {
        let schedule = NoiseSchedule::squaredcos_cap_v2(run.train.diffusion_steps);
        let (sources, provenance) = load_sources(run, &schedule)?;
        let ckpt = run.out.join("checkpoint");
        let trainer = if resume && Trainer::locate(&ckpt).join("checkpoint.json").exists() {
            let mut t = Trainer::resume(&ckpt, sources, dev)?;
            // The checkpoint's config wins, except for an explicit --steps.
            if let Some(s) = steps {
                t.config.steps = s;
            }
            tracing::info!("resuming at step {} of {}", t.step, t.config.steps);
            t
        } else {
            let mut config = run.train.clone();
            if let Some(s) = steps {
                config.steps = s;
            }
            Trainer::new(config, sources, dev)?
        };
        std::fs::create_dir_all(&run.out)
            .with_context(|| format!("{}: cannot create", run.out.display()))?;
        let csv = run.out.join("loss.csv");
        keep_rows_before(&csv, trainer.step)?;
        let mut log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&csv)
            .with_context(|| format!("{}: cannot open", csv.display()))?;
        if trainer.step == 0 {
            writeln!(log, "step,loss,lr")
                .with_context(|| format!("{}: cannot write", csv.display()))?;
        }
        let book = Self {
            out: run.out.clone(),
            ckpt,
            csv,
            log,
            provenance,
            checkpoint_every: run.checkpoint_every,
            snapshot_every: run.snapshot_every,
        };
        Ok((trainer, book))
    }

    /// Appends the loss row of the step that just ended at `step`.
    fn record(&mut self, step: usize, loss: f64, lr: f64) -> Result<()> {
        writeln!(self.log, "{step},{loss},{lr}")
            .with_context(|| format!("{}: cannot write", self.csv.display()))
    }

    fn due(every: usize, step: usize, total: usize) -> bool {
        every > 0 && (step.is_multiple_of(every) || step == total)
    }

    /// Whether a checkpoint (or a snapshot, which copies it) is due at `step`.
    fn save_due(&self, step: usize, total: usize) -> bool {
        Self::due(self.checkpoint_every.max(1), step, total)
            || Self::due(self.snapshot_every, step, total)
    }

    /// Writes the checkpoint of `trainer`, then its snapshot when one is due.
    fn save(&mut self, trainer: &Trainer, total: usize) -> Result<()> {
        self.log
            .flush()
            .with_context(|| format!("{}: cannot write", self.csv.display()))?;
        trainer.save(&self.ckpt, self.provenance.clone())?;
        if Self::due(self.snapshot_every, trainer.step, total) {
            snapshot(&self.ckpt, &snapshot_dir(&self.out, trainer.step))?;
        }
        Ok(())
    }
}

/// Where `train_run` keeps the snapshot of step `step` of the run in `out`.
pub fn snapshot_dir(out: &Path, step: usize) -> PathBuf {
    out.join("snapshots").join(format!("step-{step:06}"))
}

/// The run's snapshots (folders holding a complete checkpoint), by step.
pub fn snapshots(out: &Path) -> Result<Vec<(usize, PathBuf)>> {
    let dir = out.join("snapshots");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Ok(Vec::new());
    };
    let mut found = Vec::new();
    for e in entries {
        let path = e
            .with_context(|| format!("{}: cannot list", dir.display()))?
            .path();
        let step = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("step-"))
            .and_then(|n| n.parse::<usize>().ok());
        if let Some(step) = step {
            if path.join("checkpoint.json").exists() {
                found.push((step, path));
            }
        }
    }
    found.sort();
    Ok(found)
}

/// Copies the sampling part of a checkpoint (weights, EMA weights, metadata; not the
/// optimiser state) to `to`, through a temporary folder so a kill leaves no partial
/// snapshot.
fn snapshot(ckpt: &Path, to: &Path) -> Result<()> {
    let tmp = to.with_extension("tmp");
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp)
            .with_context(|| format!("{}: cannot remove", tmp.display()))?;
    }
    std::fs::create_dir_all(&tmp).with_context(|| format!("{}: cannot create", tmp.display()))?;
    for file in ["model.safetensors", "ema.safetensors", "checkpoint.json"] {
        std::fs::copy(ckpt.join(file), tmp.join(file)).with_context(|| {
            format!(
                "{}: cannot copy to {}",
                ckpt.join(file).display(),
                tmp.display()
            )
        })?;
    }
    if to.exists() {
        std::fs::remove_dir_all(to).with_context(|| format!("{}: cannot replace", to.display()))?;
    }
    std::fs::rename(&tmp, to).with_context(|| format!("{}: cannot write", to.display()))
}

/// Drops loss rows at or after `step` (a resumed run rewrites them identically).
pub(crate) fn keep_rows_before(csv: &Path, step: usize) -> Result<()> {
    let Ok(text) = std::fs::read_to_string(csv) else {
        return Ok(());
    };
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| {
            l.split(',')
                .next()
                .and_then(|s| s.parse::<usize>().ok())
                .is_none_or(|s| s <= step)
        })
        .collect();
    ambient_datasets::atomic::write_atomic(csv, (kept.join("\n") + "\n").as_bytes())
        .with_context(|| format!("{}: cannot rewrite", csv.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ambient_nmp::diffusion::Prediction;
    use ambient_nmp::recipe::Recipe;

    fn shipped(name: &str) -> RunConfig {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../configs")
            .join(name);
        crate::harness::config::read_config(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
    }

    #[test]
    fn the_shipped_shelf_planners_are_the_sweeps_runs_at_the_papers_optima() {
        let ambient = shipped("shelf_ambient.toml");
        let cotrain = shipped("shelf_cotrain.toml");
        let filter = shipped("shelf_filter.toml");
        assert!(matches!(ambient.train.recipe, Recipe::Ambient { .. }));
        assert_eq!(ambient.data.dq[0].sigma_tmin, 0.025);
        assert!(matches!(cotrain.train.recipe, Recipe::Cotrain { alpha } if alpha == 0.091));
        assert_eq!(filter.train.recipe, Recipe::Filter);
        assert!(filter.data.dq.is_empty());
        // The same network, budget and optimiser as the sweep's runs.
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/shelf_sweep.toml");
        let sweep: crate::harness::SweepConfig = crate::harness::read_config(&path).unwrap();
        for run in [&ambient, &cotrain, &filter] {
            let same = TrainConfig {
                recipe: sweep.train.recipe,
                ..run.train.clone()
            };
            assert_eq!(same, sweep.train);
        }
    }

    #[test]
    fn the_shipped_maze_planners_are_one_planner_under_three_recipes() {
        let ambient = shipped("maze_ambient.toml");
        let cotrain = shipped("maze_cotrain.toml");
        let filter = shipped("maze_filter.toml");
        assert!(matches!(ambient.train.recipe, Recipe::Ambient { .. }));
        assert!(matches!(cotrain.train.recipe, Recipe::Cotrain { alpha } if alpha == 0.019));
        assert_eq!(filter.train.recipe, Recipe::Filter);
        assert!(filter.data.dq.is_empty());
        assert_eq!(ambient.data.dq[0].sigma_tmin, 0.074);
        // The recipes are compared on the same network, budget and optimiser: the
        // default chosen in docs/notebook/maze-open-loop.md ("Choosing the maze default").
        for other in [&cotrain, &filter] {
            let same = TrainConfig {
                recipe: ambient.train.recipe,
                ..other.train.clone()
            };
            assert_eq!(same, ambient.train);
        }
        assert_eq!(ambient.train.prediction, Prediction::V);
        assert_eq!(ambient.train.model.down_dims, [16, 32, 64]);
    }
}
