//! The training loop as one object: build from a config and datasets, step, checkpoint,
//! resume, and sample plans with the EMA weights.
//!
//! Split by concern: this module builds and steps a run, [`checkpoint`] writes and
//! reads it, [`inference`] plans with it.
//!
//! Runs are reproducible through libtorch's process-wide generator, reseeded from
//! (seed, step) at every step: run one trainer per process.

use serde::{Deserialize, Serialize};

use tch::{nn, Device, Tensor};

use crate::diffusion::{Diffusion, Prediction, Sampler};
use crate::distill_config::Distillation;
use crate::loss::{buffered_t_min, AccelerationTerm, LossKind};
use crate::policy::{resample, ChunkBank, Policy};
use crate::recipe::{BatchSampler, Recipe, RecipeError, Source, StepAnnotation};
use crate::schedule::NoiseSchedule;
use crate::spline_projection::SplineProjection;
use crate::timesteps::TimestepDensity;
use crate::train::{
    draws_for_step, ema_update, make_batch, noised_batch, weighted_batch_loss, AdamW, Normalizer,
    OptimConfig, PlanBank, PlanTensors,
};
use crate::unet::{ConditionalUnet1D, UnetConfig};

pub mod checkpoint;
pub mod inference;

pub use checkpoint::CheckpointMeta;
pub use inference::Weights;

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
    /// An acceleration term added to the squared error at low-noise steps
    /// ([`AccelerationTerm`]; the minimiser is unchanged). `None` (the default, and
    /// absent in older checkpoints, and not written when off): plain squared error.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceleration: Option<AccelerationTerm>,
    pub prediction: Prediction,
    pub clip_sample: bool,
    /// Diffusion steps T.
    pub diffusion_steps: usize,
    /// Sampler used by [`Trainer::sample`] and [`Trainer::rollout`] (default:
    /// [`Sampler::default`], 10 network calls).
    pub sampler: Sampler,
    /// Project each full plan [`Trainer::sample`] returns onto a cubic B-spline with the
    /// same ends ([`SplineProjection`]). `None` (the default, absent in older checkpoints,
    /// and not written when off): plans as the sampler leaves them. Sampling only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spline_projection: Option<SplineProjection>,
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
            acceleration: None,
            prediction: Prediction::Epsilon,
            clip_sample: true,
            diffusion_steps: 100,
            sampler: Sampler::default(),
            spline_projection: None,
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
    if let Some(term) = &config.acceleration {
        term.check().map_err(TrainError::Data)?;
    }
    if let Some(projection) = &config.spline_projection {
        // The horizon is checked when sampling; the least a cubic needs, here.
        projection
            .check(usize::MAX)
            .map_err(|e| TrainError::Data(format!("spline_projection.{e}")))?;
        if matches!(config.policy, Policy::Chunk(_)) {
            return Err(TrainError::Data(
                "spline_projection smooths full plans; a chunk policy's executed positions \
                 go through policy.low_pass_time_constant instead (remove spline_projection)"
                    .into(),
            ));
        }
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
        if config.acceleration.is_some() && horizon < 3 {
            return Err(TrainError::Data(format!(
                "acceleration: a horizon of {horizon} has no second differences"
            )));
        }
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
        let acceleration = self.acceleration_weights(&batch.1);
        let loss = weighted_batch_loss(&self.net, &batch, weights.as_ref(), acceleration.as_ref());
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

    /// Each batch element's acceleration weight λ for its steps `t [B]` (λ below the
    /// term's step, 0 above), or `None` when the run has no acceleration term.
    pub(crate) fn acceleration_weights(&self, t: &Tensor) -> Option<Tensor> {
        let term = self.config.acceleration.as_ref()?;
        let below = term.below.unwrap_or(self.config.diffusion_steps) as i64;
        Some(t.lt(below).to_kind(tch::Kind::Float) * term.weight)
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

    /// Trainable parameters of the network.
    pub fn parameter_count(&self) -> i64 {
        self.params.iter().map(|p| p.numel() as i64).sum()
    }

    /// The device the run trains on.
    pub fn device(&self) -> Device {
        self.device
    }
}
