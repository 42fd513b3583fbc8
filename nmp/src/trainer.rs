//! The training loop as one object: build from a config and datasets, step, checkpoint,
//! resume, and sample plans with the EMA weights.
//!
//! Runs are reproducible through libtorch's process-wide generator, reseeded from
//! (seed, step) at every step: run one trainer per process.

use serde::{Deserialize, Serialize};
use std::path::Path;
use tch::{nn, Device, Kind, Tensor};

use crate::diffusion::{Diffusion, Known, Prediction, Sampler};
use crate::distill_config::Distillation;
use crate::loss::{buffered_t_min, LossKind};
use crate::policy::{resample, ChunkBank, Policy};
use crate::recipe::{BatchSampler, Recipe, RecipeError, Source, StepAnnotation};
use crate::schedule::NoiseSchedule;
use crate::timesteps::TimestepDensity;
use crate::train::{
    draws_for_step, ema_update, make_batch, noised_batch, weighted_batch_loss, AdamW, Normalizer,
    OptimConfig, PlanBank, PlanTensors,
};
use crate::unet::{ConditionalUnet1D, UnetConfig};

/// Everything a training run needs besides data; defaults follow the paper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    pub recipe: Recipe,
    /// How training draws diffusion steps (with the loss weight that keeps the optimum
    /// of uniform steps). Absent in older checkpoints: uniform.
    #[serde(default)]
    pub timesteps: TimestepDensity,
    pub loss: LossKind,
    pub prediction: Prediction,
    pub clip_sample: bool,
    /// Diffusion steps T.
    pub diffusion_steps: usize,
    /// Sampler used by [`Trainer::sample`] and [`Trainer::rollout`] (default:
    /// [`Sampler::default`], 10 network calls).
    pub sampler: Sampler,
    /// Pin each sampled plan's first and last waypoints to the query's start and goal
    /// while denoising (inpainting; see [`Diffusion::sample_pinned`]). Off: the
    /// endpoints come from the start/goal condition alone, as in the paper.
    pub inpaint_endpoints: bool,
    /// Full plans (open-loop) or action chunks (closed-loop, the paper's maze policy).
    pub policy: Policy,
    pub model: UnetConfig,
    pub optim: OptimConfig,
    pub batch_size: usize,
    /// Optimiser steps of the whole run (sets the cosine schedule).
    pub steps: usize,
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            recipe: Recipe::Filter,
            timesteps: TimestepDensity::Uniform,
            loss: LossKind::Denoising,
            prediction: Prediction::Epsilon,
            clip_sample: true,
            diffusion_steps: 100,
            sampler: Sampler::default(),
            inpaint_endpoints: false,
            policy: Policy::FullPlan,
            model: UnetConfig::default(),
            optim: OptimConfig::default(),
            batch_size: 256,
            steps: 5000,
            seed: 0,
        }
    }
}

/// Training failures, each naming what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error(transparent)]
    Recipe(#[from] RecipeError),
    #[error("{0}")]
    Data(String),
    #[error("{}: {message}", path.display())]
    Checkpoint {
        path: std::path::PathBuf,
        message: String,
    },
    #[error(transparent)]
    Torch(#[from] tch::TchError),
}

/// One dataset for training: its sampler metadata and its plans in data units.
pub struct TrainSource {
    pub source: Source,
    /// Row-major `[N, H, dof]`.
    pub plans: Vec<f32>,
    /// `[N]`: each plan's duration, s (waypoints equally spaced in time).
    pub durations: Vec<f32>,
    pub horizon: usize,
    pub dof: usize,
}

/// What a checkpoint records beside the weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointMeta {
    pub config: TrainConfig,
    pub normalizer: Normalizer,
    /// The network's horizon: waypoints per plan, or actions per chunk.
    pub horizon: usize,
    pub dof: usize,
    /// Optimiser steps taken.
    pub step: usize,
    /// Wall-clock seconds spent in those steps over every session that trained the run
    /// (its share when it trained together with others; [`Trainer::train_time_s`]).
    /// Absent in checkpoints written before it was recorded, and then unknown for the
    /// run from there on.
    #[serde(default)]
    pub train_time_s: Option<f64>,
    /// Free-form provenance (dataset manifests, hashes) from the caller.
    pub provenance: serde_json::Value,
    /// For a distilled student: its teacher and the distillation's settings
    /// ([`crate::distill`]); absent for a planner trained on data.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distillation: Option<Distillation>,
}

/// A training run.
pub struct Trainer {
    pub config: TrainConfig,
    pub normalizer: Normalizer,
    pub horizon: usize,
    pub dof: usize,
    pub step: usize,
    /// Wall-clock seconds (s) spent in optimiser steps since the run began, carried
    /// across resumes by the checkpoint, so a run trained in several sessions reports
    /// all of it; `None` when resumed from a checkpoint that did not record it. Batch
    /// building, forward, backward, optimiser and EMA update count; data loading and
    /// checkpoint writing do not.
    pub train_time_s: Option<f64>,
    /// Set for a distilled student ([`crate::distill`]); recorded in its checkpoint.
    pub distillation: Option<Distillation>,
    device: Device,
    pub(crate) vs: nn::VarStore,
    pub(crate) ema_vs: nn::VarStore,
    net: ConditionalUnet1D,
    ema_net: ConditionalUnet1D,
    pub(crate) params: Vec<Tensor>,
    pub(crate) opt: AdamW,
    diffusion: Diffusion,
    sampler: Option<BatchSampler>,
    data: Option<Bank>,
}

/// The training samples, in the form the policy learns from.
enum Bank {
    Plans(PlanBank),
    Chunks(ChunkBank),
}

fn build_net(vs: &nn::VarStore, config: &TrainConfig, dof: usize) -> ConditionalUnet1D {
    ConditionalUnet1D::new(
        &vs.root(),
        &config.model,
        config.policy.cond_dim(dof) as i64,
    )
}

/// A freshly initialised network on `device` and its store, the same weights on every
/// device for one seed (seeded by the caller; [`crate::noise::initialised_on`]).
fn initial_net(
    config: &TrainConfig,
    dof: usize,
    device: Device,
) -> Result<(nn::VarStore, ConditionalUnet1D), TrainError> {
    Ok(crate::noise::initialised_on(device, |vs| {
        build_net(vs, config, dof)
    })?)
}

/// Why `config` cannot train or sample, if it cannot.
/// The most diffusion steps a config may ask for (the paper uses 100).
const MAX_DIFFUSION_STEPS: usize = 100_000;
/// The longest horizon a checkpoint may declare (waypoints or chunk actions).
const MAX_HORIZON: usize = 65_536;

fn check_config(config: &TrainConfig) -> Result<(), TrainError> {
    config.model.check().map_err(TrainError::Data)?;
    config.sampler.check().map_err(TrainError::Data)?;
    if !(1..=MAX_DIFFUSION_STEPS).contains(&config.diffusion_steps) {
        return Err(TrainError::Data(format!(
            "diffusion_steps = {}: must be 1 to {MAX_DIFFUSION_STEPS}",
            config.diffusion_steps
        )));
    }
    if let Policy::Chunk(spec) = &config.policy {
        spec.check().map_err(TrainError::Data)?;
        if config.inpaint_endpoints {
            return Err(TrainError::Data(
                "inpaint_endpoints = true pins a full plan's ends; a chunk policy has none \
                 (set it to false)"
                    .into(),
            ));
        }
    }
    Ok(())
}

impl Trainer {
    /// A fresh run on `sources` (normaliser fitted over all of them).
    pub fn new(
        config: TrainConfig,
        sources: Vec<TrainSource>,
        device: Device,
    ) -> Result<Self, TrainError> {
        let first = sources
            .first()
            .ok_or_else(|| TrainError::Data("no datasets".into()))?;
        let (horizon, dof) = (first.horizon, first.dof);
        // A chunk policy reads windows, so its datasets may differ in horizon.
        let chunked = matches!(config.policy, Policy::Chunk(_));
        if let Some(s) = sources
            .iter()
            .find(|s| s.dof != dof || (!chunked && s.horizon != horizon))
        {
            return Err(TrainError::Data(format!(
                "dataset `{}` has plans [{}, {}], `{}` has [{horizon}, {dof}]",
                s.source.name, s.horizon, s.dof, first.source.name
            )));
        }
        let mut lower = vec![f32::INFINITY; dof];
        let mut upper = vec![f32::NEG_INFINITY; dof];
        for s in &sources {
            for w in s.plans.chunks_exact(dof) {
                for k in 0..dof {
                    lower[k] = lower[k].min(w[k]);
                    upper[k] = upper[k].max(w[k]);
                }
            }
        }
        let normalizer = Normalizer { lower, upper };
        Self::with_normalizer(config, sources, normalizer, device)
    }

    fn with_normalizer(
        config: TrainConfig,
        sources: Vec<TrainSource>,
        normalizer: Normalizer,
        device: Device,
    ) -> Result<Self, TrainError> {
        check_config(&config)?;
        let (plan_horizon, dof) = sources
            .first()
            .map(|s| (s.horizon, s.dof))
            .ok_or_else(|| TrainError::Data("no datasets".into()))?;
        let schedule = NoiseSchedule::squaredcos_cap_v2(config.diffusion_steps);
        let mut metas = Vec::new();
        let mut plans = Vec::new();
        let mut trajectories = Vec::new();
        for s in sources {
            let (n, h) = (s.source.len, s.horizon);
            if s.plans.len() != n * h * dof || s.durations.len() != n {
                return Err(TrainError::Data(format!(
                    "dataset `{}`: {} values and {} durations for {n} plans of [{h}, {dof}]",
                    s.source.name,
                    s.plans.len(),
                    s.durations.len()
                )));
            }
            match &config.policy {
                Policy::FullPlan => {
                    plans.push(PlanTensors::new(&s.plans, n, h, dof, &normalizer, device))
                }
                Policy::Chunk(spec) => trajectories.push(
                    s.plans
                        .chunks_exact(h * dof)
                        .zip(&s.durations)
                        .map(|(p, &d)| resample(p, dof, d as f64, spec.dt))
                        .collect::<Vec<_>>(),
                ),
            }
            let mut meta = s.source;
            if let (LossKind::Ambient { buffer }, Some(a)) = (config.loss, &mut meta.annotation) {
                let shift =
                    |t: &mut usize| *t = buffered_t_min(&schedule, config.prediction, *t, buffer);
                match a {
                    StepAnnotation::Dataset { t_min, .. } => shift(t_min),
                    StepAnnotation::PerSample { t_min, .. } => t_min.iter_mut().for_each(shift),
                }
            }
            metas.push(meta);
        }
        let sampler = BatchSampler::new(config.recipe, metas, config.diffusion_steps)?
            .with_timesteps(config.timesteps)?;
        let (horizon, data) = match &config.policy {
            Policy::FullPlan => (plan_horizon, Bank::Plans(PlanBank::new(plans))),
            Policy::Chunk(spec) => (
                spec.action_steps,
                Bank::Chunks(ChunkBank::new(
                    &trajectories,
                    dof,
                    *spec,
                    &normalizer,
                    device,
                )),
            ),
        };
        tch::manual_seed(config.seed as i64);
        let (vs, net) = initial_net(&config, dof, device)?;
        let mut ema_vs = nn::VarStore::new(device);
        let ema_net = build_net(&ema_vs, &config, dof);
        ema_vs.copy(&vs)?;
        ema_vs.freeze();
        let params = vs.trainable_variables();
        let opt = AdamW::new(&params);
        Ok(Self {
            diffusion: Diffusion {
                schedule,
                prediction: config.prediction,
                clip_sample: config.clip_sample,
            },
            config,
            normalizer,
            horizon,
            dof,
            step: 0,
            train_time_s: Some(0.0),
            distillation: None,
            device,
            vs,
            ema_vs,
            net,
            ema_net,
            params,
            opt,
            sampler: Some(sampler),
            data: Some(data),
        })
    }

    /// One optimiser step; returns the batch loss.
    pub fn train_step(&mut self) -> f64 {
        let started = std::time::Instant::now();
        let batch = self.next_batch();
        for p in &self.params {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
        let weights = self.loss_weights(&batch.1);
        let loss = weighted_batch_loss(&self.net, &batch, weights.as_ref());
        loss.backward();
        let lr = self.config.optim.lr_at(self.step, self.config.steps);
        self.opt.step(&self.params, lr, &self.config.optim);
        self.step += 1;
        ema_update(
            &self.ema_vs,
            &self.vs,
            self.config.optim.ema_decay(self.step),
        );
        // Read before the clock stops: it waits for the step's work to finish.
        let loss = loss.double_value(&[]);
        self.add_train_time(started.elapsed().as_secs_f64());
        loss
    }

    /// Each batch element's loss weight for its steps `t [B]` under the run's timestep
    /// density, or `None` when every weight is 1 (uniform steps).
    pub(crate) fn loss_weights(&self, t: &Tensor) -> Option<Tensor> {
        let table = self
            .config
            .timesteps
            .weight_table(self.config.diffusion_steps)?;
        Some(
            Tensor::from_slice(&table)
                .to_device(t.device())
                .index_select(0, t),
        )
    }

    /// Adds `seconds` (s) to the run's training time, when it is known.
    pub(crate) fn add_train_time(&mut self, seconds: f64) {
        if let Some(t) = &mut self.train_time_s {
            *t += seconds;
        }
    }

    /// The batch of the current step, `(x_t, t, cond, target)`: the recipe's draws from
    /// a generator seeded by (seed, step), and the noise from libtorch's generator
    /// reseeded the same way (so it is the same batch however the run is driven).
    pub(crate) fn next_batch(&self) -> (Tensor, Tensor, Tensor, Tensor) {
        let sampler = self.sampler.as_ref().expect("training needs data");
        let draws = draws_for_step(sampler, self.config.seed, self.step, self.config.batch_size);
        tch::manual_seed((self.config.seed as i64) ^ (self.step as i64).wrapping_mul(1_000_003));
        let (diffusion, loss, device) = (&self.diffusion, self.config.loss, self.device);
        match self.data.as_ref().expect("training needs data") {
            Bank::Plans(bank) => make_batch(&draws, bank, diffusion, loss, device),
            Bank::Chunks(bank) => {
                use rand::SeedableRng;
                // Its own stream, so the recipe's draws are those of a full-plan run.
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
                    self.config.seed ^ 0x5749_4e44_4f57 ^ (self.step as u64).rotate_left(17),
                );
                let samples: Vec<_> = draws.iter().map(|d| (d.dataset, d.index)).collect();
                let (x0, cond) = bank.windows(&samples, &mut rng);
                noised_batch(x0, cond, &draws, diffusion, loss, device)
            }
        }
    }

    /// The stores of the weights and of their EMA, and the optimiser (for
    /// [`crate::members::MemberTrainer`], which moves them in and out).
    pub(crate) fn parts_mut(&mut self) -> (&nn::VarStore, &nn::VarStore, &mut AdamW) {
        (&self.vs, &self.ema_vs, &mut self.opt)
    }

    /// The EMA weights' store and the diffusion process (for
    /// [`crate::members::MemberSampler`]).
    pub(crate) fn sampling_parts(&self) -> (&nn::VarStore, &Diffusion) {
        (&self.ema_vs, &self.diffusion)
    }

    /// Trainable parameters of the network.
    pub fn parameter_count(&self) -> i64 {
        self.params.iter().map(|p| p.numel() as i64).sum()
    }

    /// The device the run trains on.
    pub fn device(&self) -> Device {
        self.device
    }

    /// Writes the checkpoint into `dir` (weights, EMA weights, optimiser state, JSON
    /// metadata) as one unit: everything goes into `dir.tmp`, which then replaces `dir`
    /// (the previous checkpoint is kept as `dir.old` until the swap is done), so a kill
    /// at any point leaves a complete checkpoint behind.
    pub fn save(&self, dir: &Path, provenance: serde_json::Value) -> Result<(), TrainError> {
        let tmp = dir.with_extension("tmp");
        let old = dir.with_extension("old");
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| ck(&tmp, e))?;
        }
        std::fs::create_dir_all(&tmp).map_err(|e| ck(&tmp, e))?;
        let vars = |vs: &nn::VarStore| -> Vec<(String, Tensor)> {
            let mut v: Vec<_> = vs.variables().into_iter().collect();
            v.sort_by(|a, b| a.0.cmp(&b.0));
            v
        };
        Tensor::write_safetensors(&vars(&self.vs), tmp.join("model.safetensors"))?;
        Tensor::write_safetensors(&vars(&self.ema_vs), tmp.join("ema.safetensors"))?;
        Tensor::write_safetensors(&self.opt.named(), tmp.join("optimizer.safetensors"))?;
        let meta = CheckpointMeta {
            config: self.config.clone(),
            normalizer: self.normalizer.clone(),
            horizon: self.horizon,
            dof: self.dof,
            step: self.step,
            train_time_s: self.train_time_s,
            provenance,
            distillation: self.distillation.clone(),
        };
        std::fs::write(
            tmp.join("checkpoint.json"),
            serde_json::to_string_pretty(&meta).expect("serialisable"),
        )
        .map_err(|e| ck(&tmp, e))?;
        if dir.exists() {
            if old.exists() {
                std::fs::remove_dir_all(&old).map_err(|e| ck(&old, e))?;
            }
            std::fs::rename(dir, &old).map_err(|e| ck(dir, e))?;
        }
        std::fs::rename(&tmp, dir).map_err(|e| ck(dir, e))?;
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(|e| ck(&old, e))?;
        }
        Ok(())
    }

    /// The complete checkpoint at `dir`, or the previous one a kill mid-swap left at
    /// `dir.old`.
    pub fn locate(dir: &Path) -> std::path::PathBuf {
        let old = dir.with_extension("old");
        if !dir.join("checkpoint.json").exists() && old.join("checkpoint.json").exists() {
            old
        } else {
            dir.to_path_buf()
        }
    }

    /// Reads a checkpoint's metadata.
    pub fn read_meta(dir: &Path) -> Result<CheckpointMeta, TrainError> {
        let path = Self::locate(dir).join("checkpoint.json");
        let text = std::fs::read_to_string(&path).map_err(|e| ck(&path, e))?;
        // The readers' one JSON path: names the field at fault
        // (`config.model.down_dims[1]`), on one line.
        ambient_scenes::io::parse_json(&text).map_err(|m| TrainError::Checkpoint {
            path,
            message: format!("not a valid checkpoint: {m}"),
        })
    }

    /// Continues the run saved in `dir` on the same `sources`.
    pub fn resume(
        dir: &Path,
        sources: Vec<TrainSource>,
        device: Device,
    ) -> Result<Self, TrainError> {
        let dir = &Self::locate(dir);
        let meta = Self::read_meta(dir)?;
        let mut t = Self::with_normalizer(
            meta.config.clone(),
            sources,
            meta.normalizer.clone(),
            device,
        )?;
        t.load_training_state(dir, &meta)?;
        Ok(t)
    }

    /// The training weights, their EMA, the optimiser's moments, the step count and the
    /// training time of the checkpoint in `dir` (whose metadata is `meta`): what a
    /// resumed run needs beyond its data.
    pub(crate) fn load_training_state(
        &mut self,
        dir: &Path,
        meta: &CheckpointMeta,
    ) -> Result<(), TrainError> {
        self.load_weights(dir)?;
        let path = dir.join("optimizer.safetensors");
        if !path.exists() {
            return Err(TrainError::Checkpoint {
                path,
                message: "missing: a checkpoint resumes only with its optimizer state".into(),
            });
        }
        let opt = Tensor::read_safetensors(&path)?;
        self.opt
            .load_named(&opt)
            .map_err(|message| TrainError::Checkpoint { path, message })?;
        self.step = meta.step;
        self.train_time_s = meta.train_time_s;
        self.distillation = meta.distillation.clone();
        Ok(())
    }

    /// A sampling-only planner from a checkpoint (EMA weights).
    pub fn load_for_sampling(dir: &Path, device: Device) -> Result<Self, TrainError> {
        let dir = &Self::locate(dir);
        let meta = Self::read_meta(dir)?;
        check_config(&meta.config).map_err(|e| TrainError::Checkpoint {
            path: dir.join("checkpoint.json"),
            message: e.to_string(),
        })?;
        let bad = |message: String| TrainError::Checkpoint {
            path: dir.join("checkpoint.json"),
            message,
        };
        if !(1..=MAX_HORIZON).contains(&meta.horizon) {
            return Err(bad(format!(
                "horizon = {}: must be 1 to {MAX_HORIZON}",
                meta.horizon
            )));
        }
        if meta.normalizer.lower.len() != meta.dof || meta.normalizer.upper.len() != meta.dof {
            return Err(bad(format!(
                "normalizer: {} lower and {} upper bounds for dof {}",
                meta.normalizer.lower.len(),
                meta.normalizer.upper.len(),
                meta.dof
            )));
        }
        let schedule = NoiseSchedule::squaredcos_cap_v2(meta.config.diffusion_steps);
        let vs = nn::VarStore::new(device);
        let net = build_net(&vs, &meta.config, meta.dof);
        let ema_vs = nn::VarStore::new(device);
        let ema_net = build_net(&ema_vs, &meta.config, meta.dof);
        let params = vs.trainable_variables();
        let mut t = Self {
            diffusion: Diffusion {
                schedule,
                prediction: meta.config.prediction,
                clip_sample: meta.config.clip_sample,
            },
            config: meta.config,
            normalizer: meta.normalizer,
            horizon: meta.horizon,
            dof: meta.dof,
            step: meta.step,
            train_time_s: meta.train_time_s,
            distillation: meta.distillation,
            device,
            opt: AdamW::new(&params),
            params,
            vs,
            ema_vs,
            net,
            ema_net,
            sampler: None,
            data: None,
        };
        t.load_ema_weights(dir)?;
        Ok(t)
    }

    /// This planner with a fresh network of shape `model` (seeded by `seed`; weights
    /// and their EMA equal, optimiser reset), keeping its normaliser, horizon, policy and
    /// sampler: a distilled student narrower than its teacher starts so.
    pub(crate) fn with_fresh_network(
        mut self,
        model: UnetConfig,
        seed: u64,
    ) -> Result<Self, TrainError> {
        self.config.model = model;
        check_config(&self.config)?;
        tch::manual_seed(seed as i64);
        let (vs, net) = initial_net(&self.config, self.dof, self.device)?;
        let mut ema_vs = nn::VarStore::new(self.device);
        let ema_net = build_net(&ema_vs, &self.config, self.dof);
        ema_vs.copy(&vs)?;
        self.params = vs.trainable_variables();
        self.opt = AdamW::new(&self.params);
        (self.vs, self.ema_vs, self.net, self.ema_net) = (vs, ema_vs, net, ema_net);
        Ok(self)
    }

    /// The training weights and their EMA, as [`Trainer::resume`] needs them.
    fn load_weights(&mut self, dir: &Path) -> Result<(), TrainError> {
        Self::load_store(dir, "model.safetensors", &mut self.vs)?;
        self.load_ema_weights(dir)
    }

    /// The EMA weights alone: all a sampling-only planner uses, so a shipped planner
    /// (`models/`: `checkpoint.json` and `ema.safetensors`) needs nothing else.
    fn load_ema_weights(&mut self, dir: &Path) -> Result<(), TrainError> {
        Self::load_store(dir, "ema.safetensors", &mut self.ema_vs)
    }

    fn load_store(dir: &Path, file: &str, vs: &mut nn::VarStore) -> Result<(), TrainError> {
        let path = dir.join(file);
        if !path.exists() {
            return Err(TrainError::Checkpoint {
                path,
                message: "missing (a checkpoint holds checkpoint.json and ema.safetensors, \
                          and model.safetensors and optimizer.safetensors to resume)"
                    .into(),
            });
        }
        vs.load(&path).map_err(|e| {
            // libtorch appends a C++ backtrace: keep its first line, the reason.
            let text = e.to_string();
            let reason = text.lines().next().unwrap_or("").trim();
            TrainError::Checkpoint {
                path: path.clone(),
                message: format!(
                    "cannot load weights: {reason} (the network checkpoint.json's `config.model` describes does not match this file)"
                ),
            }
        })
    }

    /// Rolls a chunk policy out closed-loop, `n` times per query, with the EMA weights:
    /// from each start, sample a chunk from the last `obs_steps` positions and the goal
    /// (its observed part inpainted when it includes it), move through its first
    /// `execute_steps` future positions (through the spec's
    /// [`LowPass`](crate::policy::LowPass) filter, if any), repeat; a rollout ends at the
    /// first position within `goal_tolerance` (m) of its goal or at the time limit.
    /// `starts`/`goals` are `[Q, dof]` in data units; returns `Q n` trajectories
    /// (query-major), each row-major `[L, dof]` at the policy's `dt`, starting at the
    /// start. Errors for a full-plan checkpoint.
    pub fn rollout(
        &self,
        starts: &[f32],
        goals: &[f32],
        n: usize,
        seed: u64,
        goal_tolerance: f64,
    ) -> Result<Vec<Vec<f32>>, TrainError> {
        let Policy::Chunk(spec) = self.config.policy else {
            return Err(TrainError::Data(
                "a full-plan planner has no closed-loop rollout; use `sample`".into(),
            ));
        };
        let (dof, d) = (self.dof, self.dof as i64);
        let total = self.check_queries(starts, goals, n)? * n;
        let goal = |i: usize| &goals[i / n * dof..(i / n + 1) * dof];
        let reached = |p: &[f32], g: &[f32]| {
            let d2: f64 = p.iter().zip(g).map(|(a, b)| ((a - b) as f64).powi(2)).sum();
            d2.sqrt() <= goal_tolerance
        };
        let mut paths: Vec<Vec<f32>> = (0..total)
            .map(|i| starts[i / n * dof..(i / n + 1) * dof].to_vec())
            .collect();
        let mut active: Vec<usize> = (0..total)
            .filter(|&i| !reached(&paths[i], goal(i)))
            .collect();
        let (obs_steps, actions, first) = (spec.obs_steps, spec.action_steps, spec.first_future());
        let filter = spec.low_pass();
        tch::manual_seed(seed as i64);
        let mut elapsed = 0;
        while !active.is_empty() && elapsed < spec.max_steps() {
            let b = active.len() as i64;
            let mut obs = Vec::with_capacity(active.len() * obs_steps * dof);
            let mut goal_rows = Vec::with_capacity(active.len() * dof);
            for &i in &active {
                let len = paths[i].len() / dof;
                for j in 0..obs_steps {
                    let k = (len + j).saturating_sub(obs_steps);
                    obs.extend_from_slice(&paths[i][k * dof..(k + 1) * dof]);
                }
                goal_rows.extend_from_slice(goal(i));
            }
            let norm = |v: &[f32], rows: i64| {
                self.normalizer
                    .normalize(&Tensor::from_slice(v).reshape([b, rows, d]))
                    .reshape([b, rows * d])
            };
            let cond = Tensor::cat(&[norm(&obs, obs_steps as i64), norm(&goal_rows, 1)], 1)
                .to_device(self.device);
            let x_t = crate::noise::randn(&[b, d, actions as i64], Kind::Float, self.device);
            let x0 = self.sample_conditioned(&cond, x_t, self.config.sampler, Weights::Ema);
            let chunk = Vec::<f32>::try_from(
                self.normalizer
                    .denormalize(&x0.permute([0, 2, 1]))
                    .to_device(Device::Cpu)
                    .contiguous()
                    .flatten(0, -1),
            )?;
            let execute = spec.execute_steps.min(spec.max_steps() - elapsed);
            let mut still = Vec::with_capacity(active.len());
            for (row, &i) in active.iter().enumerate() {
                let mut done = false;
                let mut position = paths[i][paths[i].len() - dof..].to_vec();
                for a in first..first + execute {
                    let command = &chunk[(row * actions + a) * dof..(row * actions + a + 1) * dof];
                    filter.step(&mut position, command);
                    paths[i].extend_from_slice(&position);
                    if reached(&position, goal(i)) {
                        done = true;
                        break;
                    }
                }
                if !done {
                    still.push(i);
                }
            }
            active = still;
            elapsed += execute;
        }
        Ok(paths)
    }

    /// Checks the queries given to [`Trainer::sample`] and [`Trainer::rollout`]:
    /// `starts` and `goals` the same length, a whole number (≥ 1) of queries of the
    /// planner's dof, every value finite, and `n ≥ 1` plans each. Returns the number
    /// of queries.
    pub fn check_queries(
        &self,
        starts: &[f32],
        goals: &[f32],
        n: usize,
    ) -> Result<usize, TrainError> {
        let bad = |m: String| Err(TrainError::Data(m));
        if n == 0 {
            return bad("n = 0: sample at least one plan per query".into());
        }
        if starts.len() != goals.len() {
            return bad(format!(
                "{} start values but {} goal values",
                starts.len(),
                goals.len()
            ));
        }
        if starts.is_empty() || !starts.len().is_multiple_of(self.dof) {
            return bad(format!(
                "{} start values: not a whole number (>= 1) of queries of the planner's dof {}",
                starts.len(),
                self.dof
            ));
        }
        for (name, v) in [("start", starts), ("goal", goals)] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return bad(format!(
                    "query {} {name}[{}] = {}: not finite",
                    i / self.dof,
                    i % self.dof,
                    v[i]
                ));
            }
        }
        Ok(starts.len() / self.dof)
    }

    /// Samples `n` plans per query with the EMA weights: `starts`/`goals` are `[Q, dof]`
    /// in data units; returns `[Q, n, H, dof]` in data units. For full-plan policies
    /// (a chunk policy's plans come from [`Trainer::rollout`]). Bad queries are an
    /// error ([`Trainer::check_queries`]).
    pub fn sample(
        &self,
        starts: &[f32],
        goals: &[f32],
        n: usize,
        seed: u64,
    ) -> Result<Tensor, TrainError> {
        let d = self.dof as i64;
        let q = self.check_queries(starts, goals, n)? as i64;
        let norm = |v: &[f32]| {
            self.normalizer
                .normalize(&Tensor::from_slice(v).reshape([q, d]))
        };
        let rep = |t: Tensor| {
            t.to_device(self.device)
                .repeat_interleave_self_int(n as i64, 0, None)
        };
        let (first, last) = (rep(norm(starts)), rep(norm(goals)));
        let cond = Tensor::cat(&[&first, &last], 1);
        tch::manual_seed(seed as i64);
        let x_t = crate::noise::randn(
            &[q * n as i64, d, self.horizon as i64],
            Kind::Float,
            self.device,
        );
        let x0 = self.sample_conditioned(&cond, x_t, self.config.sampler, Weights::Ema);
        let plans = x0.permute([0, 2, 1]);
        Ok(self
            .normalizer
            .denormalize(&plans)
            .reshape([q, n as i64, self.horizon as i64, d])
            .contiguous())
    }

    /// The normalised conditions `[Q, 2 dof]` of full-plan queries (`starts`/`goals`
    /// `[Q, dof]` in data units), on the planner's device: what
    /// [`Trainer::sample_conditioned`] takes.
    pub fn query_conditions(&self, starts: &[f32], goals: &[f32]) -> Result<Tensor, TrainError> {
        if !matches!(self.config.policy, Policy::FullPlan) {
            return Err(TrainError::Data(
                "a chunk policy is conditioned on observations; use `rollout_conditions`".into(),
            ));
        }
        let q = self.check_queries(starts, goals, 1)? as i64;
        let d = self.dof as i64;
        let norm = |v: &[f32]| {
            self.normalizer
                .normalize(&Tensor::from_slice(v).reshape([q, d]))
        };
        Ok(Tensor::cat(&[norm(starts), norm(goals)], 1).to_device(self.device))
    }

    /// The normalised conditions `[N, (obs_steps + 1) dof]` a chunk policy met along
    /// `rollouts` (as [`Trainer::rollout`] returns them, `n` per goal of `goals`
    /// `[Q, dof]` in data units): one at each re-planning point (every `execute_steps`
    /// from the start, before the rollout's last position), exactly as the rollout
    /// formed it.
    pub fn rollout_conditions(
        &self,
        rollouts: &[Vec<f32>],
        goals: &[f32],
        n: usize,
    ) -> Result<Tensor, TrainError> {
        let Policy::Chunk(spec) = self.config.policy else {
            return Err(TrainError::Data(
                "a full-plan planner has no rollouts; use `query_conditions`".into(),
            ));
        };
        let (dof, obs) = (self.dof, spec.obs_steps);
        if n == 0 || rollouts.len() != goals.len() / dof * n {
            return Err(TrainError::Data(format!(
                "{} rollouts for {} goals at {n} each",
                rollouts.len(),
                goals.len() / dof
            )));
        }
        let mut rows: Vec<f32> = Vec::new();
        for (i, path) in rollouts.iter().enumerate() {
            let len = path.len() / dof;
            let goal = &goals[i / n * dof..(i / n + 1) * dof];
            let mut k = 0;
            while k + 1 < len {
                for j in 0..obs {
                    let p = (k + 1 + j).saturating_sub(obs);
                    rows.extend_from_slice(&path[p * dof..(p + 1) * dof]);
                }
                rows.extend_from_slice(goal);
                k += spec.execute_steps;
            }
        }
        let b = (rows.len() / ((obs + 1) * dof)) as i64;
        let d = dof as i64;
        let normalised = self
            .normalizer
            .normalize(&Tensor::from_slice(&rows).reshape([b, obs as i64 + 1, d]))
            .reshape([b, (obs as i64 + 1) * d]);
        Ok(normalised.to_device(self.device))
    }

    /// Samples from noise `x_t [B, dof, H]` under normalised conditions `cond [B, C]`
    /// (the policy's: (start, goal), or the observed positions and the goal) with
    /// `sampler`, pinning what the policy pins (the plan's endpoints when
    /// `inpaint_endpoints`, a chunk's observed positions when it includes them); returns
    /// normalised x₀ `[B, dof, H]`. With [`Weights::Training`] the call is
    /// differentiable in the training weights (distillation backpropagates through it);
    /// with [`Weights::Ema`] it runs without gradients, as planning does.
    pub fn sample_conditioned(
        &self,
        cond: &Tensor,
        x_t: Tensor,
        sampler: Sampler,
        weights: Weights,
    ) -> Tensor {
        let d = self.dof as i64;
        let b = cond.size()[0];
        let (head, tail) = match self.config.policy {
            Policy::FullPlan => (
                cond.narrow(1, 0, d).unsqueeze(2),
                cond.narrow(1, d, d).unsqueeze(2),
            ),
            Policy::Chunk(spec) => {
                let obs = spec.obs_steps as i64;
                (
                    cond.narrow(1, 0, obs * d)
                        .reshape([b, obs, d])
                        .permute([0, 2, 1]),
                    Tensor::new(),
                )
            }
        };
        let known = match self.config.policy {
            Policy::FullPlan if self.config.inpaint_endpoints => Known {
                head: Some(&head),
                tail: Some(&tail),
            },
            Policy::Chunk(spec) if spec.include_observed => Known {
                head: Some(&head),
                tail: None,
            },
            _ => Known::default(),
        };
        match weights {
            Weights::Ema => {
                let net = &self.ema_net;
                let denoiser = |x: &Tensor, t: &Tensor| net.forward(x, t, cond);
                self.diffusion.sample_pinned(&denoiser, x_t, sampler, known)
            }
            Weights::Training => {
                let net = &self.net;
                let denoiser = |x: &Tensor, t: &Tensor| net.forward(x, t, cond);
                self.diffusion
                    .sample_pinned_differentiable(&denoiser, x_t, sampler, known)
            }
        }
    }
}

/// Which of a run's two sets of weights [`Trainer::sample_conditioned`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weights {
    /// The exponential moving average, without gradients: what planning uses.
    Ema,
    /// The weights the optimiser moves, differentiably.
    Training,
}

fn ck(path: &Path, e: std::io::Error) -> TrainError {
    TrainError::Checkpoint {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}
