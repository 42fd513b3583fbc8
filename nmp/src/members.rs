//! Training runs of one network shape stepped together as one member-batched network.
//!
//! A sweep trains a dozen planners of the same U-Net, optimiser and budget that differ
//! in recipe, seed and data mix. [`MemberTrainer`] keeps each run's own [`Trainer`]
//! (its data, recipe sampler, normaliser, seed and checkpoint) and replaces the K
//! networks' forward and backward passes by one pass of a [`MemberUnet`]. Each run's
//! batch is built by its own trainer exactly as when it trains alone (recipe draws and
//! libtorch noise both reseeded from the run's (seed, step)); the loss is the sum of the
//! runs' losses, so each member's gradient is its own run's; AdamW and the EMA act
//! element by element, so each member's optimiser state and EMA are its run's too. A
//! member therefore follows its solo run to floating-point tolerance (the grouped
//! kernels sum in another order), which `nmp/tests/members.rs` checks.

use tch::{nn, Kind, Tensor};

use crate::loss::residual_loss;
use crate::member_unet::{trainable_names, MemberUnet};
use crate::train::{ema_update, AdamW};
use crate::trainer::{TrainError, Trainer};

/// K training runs stepped as one network.
///
/// ```
/// use ambient_nmp::members::MemberTrainer;
/// use ambient_nmp::recipe::{Quality, Recipe, Source};
/// use ambient_nmp::trainer::{TrainConfig, TrainSource, Trainer};
/// use ambient_nmp::unet::UnetConfig;
/// let source = || TrainSource {
///     source: Source { name: "lines".into(), len: 8, quality: Quality::P, weight: 1.0, annotation: None },
///     plans: (0..8 * 16 * 2).map(|i| (i % 32) as f32 / 32.0).collect(),
///     durations: vec![1.0; 8],
///     horizon: 16,
///     dof: 2,
/// };
/// let config = |seed| TrainConfig {
///     model: UnetConfig { down_dims: vec![16, 32], step_embed_dim: 16, ..UnetConfig::default() },
///     batch_size: 4,
///     steps: 3,
///     seed,
///     ..TrainConfig::default()
/// };
/// let runs = (0..2)
///     .map(|seed| Trainer::new(config(seed), vec![source()], tch::Device::Cpu))
///     .collect::<Result<Vec<_>, _>>()
///     .unwrap();
/// let mut together = MemberTrainer::new(runs).unwrap();
/// let losses = together.train_step().unwrap();
/// assert_eq!(losses.len(), 2);
/// // Each run, written back, is a trainer at step 1 that checkpoints as usual.
/// let runs = together.into_runs().unwrap();
/// assert!(runs.iter().all(|r| r.step == 1));
/// ```
pub struct MemberTrainer {
    runs: Vec<Trainer>,
    vs: nn::VarStore,
    ema_vs: nn::VarStore,
    net: MemberUnet,
    /// The member network's parameters in the solo networks' trainable order, which is
    /// the order of each run's optimiser state.
    params: Vec<Tensor>,
    opt: AdamW,
    /// Whether each run's own weights, EMA and optimiser state hold the members'.
    synced: bool,
}

/// The first field whose check failed.
fn first_difference<'a>(checks: &[(&'a str, bool)]) -> Option<&'a str> {
    checks
        .iter()
        .find(|(_, same)| !same)
        .map(|(field, _)| *field)
}

/// What must be equal for two runs to train as members of one network.
fn incompatibility(a: &Trainer, b: &Trainer) -> Option<&'static str> {
    let (ca, cb) = (&a.config, &b.config);
    first_difference(&[
        ("model", ca.model == cb.model),
        ("optim", ca.optim == cb.optim),
        ("steps", ca.steps == cb.steps),
        ("batch_size", ca.batch_size == cb.batch_size),
        ("policy", ca.policy == cb.policy),
        ("horizon", a.horizon == b.horizon),
        ("dof", a.dof == b.dof),
        ("step", a.step == b.step),
        ("device", a.device() == b.device()),
    ])
}

fn member_err(e: crate::member_unet::MemberError) -> TrainError {
    TrainError::Data(e.to_string())
}

/// `[K, B]`: each run's per-element values `[B]`, `fill` for a run that has none.
fn stack_or(
    values: Vec<Option<Tensor>>,
    batches: &[(Tensor, Tensor, Tensor, Tensor)],
    fill: f64,
) -> Tensor {
    let rows: Vec<Tensor> = values
        .into_iter()
        .zip(batches)
        .map(|(v, b)| v.unwrap_or_else(|| b.1.ones_like().to_kind(Kind::Float) * fill))
        .collect();
    Tensor::stack(&rows, 0)
}

impl MemberTrainer {
    /// Stacks `runs` (fresh or resumed, all at the same step) into one network. They
    /// must share the network, optimiser, step budget, batch size, policy, plan shape
    /// and device; recipe, loss, prediction, seed and data may differ.
    pub fn new(mut runs: Vec<Trainer>) -> Result<Self, TrainError> {
        let first = runs
            .first()
            .ok_or_else(|| TrainError::Data("no runs to train together".into()))?;
        for (i, r) in runs.iter().enumerate().skip(1) {
            if let Some(field) = incompatibility(first, r) {
                return Err(TrainError::Data(format!(
                    "run {i} cannot train together with run 0: their `{field}` differs"
                )));
            }
        }
        let k = runs.len() as i64;
        let device = first.device();
        let (cfg, cond_dim) = (
            first.config.model.clone(),
            first.config.policy.cond_dim(first.dof) as i64,
        );
        let vs = nn::VarStore::new(device);
        let net = MemberUnet::new(&vs.root(), &cfg, cond_dim, k);
        let mut ema_vs = nn::VarStore::new(device);
        MemberUnet::new(&ema_vs.root(), &cfg, cond_dim, k);
        ema_vs.freeze();
        let names = {
            let (solo, _, _) = runs[0].parts_mut();
            trainable_names(solo)
        };
        let ours = vs.variables();
        let params = names
            .iter()
            .map(|n| {
                ours.get(n).map(Tensor::shallow_clone).ok_or_else(|| {
                    TrainError::Data(format!("parameter `{n}` missing from the member network"))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut opt = AdamW::new(&params);
        {
            let _g = tch::no_grad_guard();
            let (m, v, t) = opt.state_mut();
            for (i, run) in runs.iter_mut().enumerate() {
                let (solo, solo_ema, solo_opt) = run.parts_mut();
                net.load_member(&vs, i, solo).map_err(member_err)?;
                net.load_member(&ema_vs, i, solo_ema).map_err(member_err)?;
                let (sm, sv, st) = solo_opt.state_mut();
                for j in 0..params.len() {
                    m[j].view([k, -1]).get(i as i64).copy_(&sm[j].view([-1]));
                    v[j].view([k, -1]).get(i as i64).copy_(&sv[j].view([-1]));
                }
                // Equal across runs: every run is at the same step.
                *t = *st;
            }
        }
        Ok(Self {
            runs,
            vs,
            ema_vs,
            net,
            params,
            opt,
            synced: true,
        })
    }

    /// The number of runs.
    pub fn len(&self) -> usize {
        self.runs.len()
    }

    /// Whether there are no runs (never: [`MemberTrainer::new`] refuses none).
    pub fn is_empty(&self) -> bool {
        self.runs.is_empty()
    }

    /// Optimiser steps taken (the same for every run).
    pub fn step(&self) -> usize {
        self.runs[0].step
    }

    /// One optimiser step of every run; returns each run's batch loss, in order.
    pub fn train_step(&mut self) -> Result<Vec<f64>, TrainError> {
        let started = std::time::Instant::now();
        let batches: Vec<_> = self.runs.iter().map(Trainer::next_batch).collect();
        let stack = |part: fn(&(Tensor, Tensor, Tensor, Tensor)) -> &Tensor| {
            Tensor::stack(&batches.iter().map(part).collect::<Vec<_>>(), 0)
        };
        let (x_t, t, cond, target) = (
            stack(|b| &b.0),
            stack(|b| &b.1),
            stack(|b| &b.2),
            stack(|b| &b.3),
        );
        for p in &self.params {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
        // Each run's mean squared error over its own batch, as its solo loss (weighted
        // per element by the run's timestep density, and with the run's acceleration
        // term, as solo training has them).
        let per_run_values = |f: fn(&Trainer, &Tensor) -> Option<Tensor>| -> Vec<Option<Tensor>> {
            self.runs
                .iter()
                .zip(&batches)
                .map(|(run, b)| f(run, &b.1))
                .collect()
        };
        let weights = per_run_values(Trainer::loss_weights);
        let acceleration = per_run_values(Trainer::acceleration_weights);
        let error = self.net.forward(&x_t, &t, &cond) - target;
        let per_run =
            if weights.iter().all(Option::is_none) && acceleration.iter().all(Option::is_none) {
                error
                    .square()
                    .mean_dim([1i64, 2, 3].as_slice(), false, Kind::Float)
            } else {
                // [K, B]: each element's squared error plus its run's acceleration term.
                let lambdas = acceleration
                    .iter()
                    .any(Option::is_some)
                    .then(|| stack_or(acceleration, &batches, 0.0));
                let per_element = residual_loss(&error, lambdas.as_ref());
                (per_element * stack_or(weights, &batches, 1.0)).mean_dim(
                    [1i64].as_slice(),
                    false,
                    Kind::Float,
                )
            };
        per_run.sum(Kind::Float).backward();
        let config = &self.runs[0].config;
        let lr = config.optim.lr_at(self.step(), config.steps);
        self.opt.step(&self.params, lr, &config.optim);
        for run in &mut self.runs {
            run.step += 1;
        }
        let decay = self.runs[0].config.optim.ema_decay(self.step());
        ema_update(&self.ema_vs, &self.vs, decay);
        self.synced = false;
        let losses = Vec::<f64>::try_from(per_run.to_kind(Kind::Double))?;
        // Each run's share of the step, so K runs together add up to the step's time.
        let share = started.elapsed().as_secs_f64() / self.runs.len() as f64;
        for run in &mut self.runs {
            run.add_train_time(share);
        }
        Ok(losses)
    }

    /// Writes the members' weights, EMA and optimiser state back into each run's own
    /// trainer (before saving or sampling a run).
    pub fn sync(&mut self) -> Result<(), TrainError> {
        if self.synced {
            return Ok(());
        }
        let _g = tch::no_grad_guard();
        let k = self.runs.len() as i64;
        let (m, v, t) = self.opt.state_mut();
        for (i, run) in self.runs.iter_mut().enumerate() {
            let (solo, solo_ema, solo_opt) = run.parts_mut();
            self.net
                .store_member(&self.vs, i, solo)
                .map_err(member_err)?;
            self.net
                .store_member(&self.ema_vs, i, solo_ema)
                .map_err(member_err)?;
            let (sm, sv, st) = solo_opt.state_mut();
            for j in 0..sm.len() {
                let (mut a, mut b) = (sm[j].shallow_clone(), sv[j].shallow_clone());
                a.copy_(&m[j].view([k, -1]).get(i as i64).view_as(&sm[j]));
                b.copy_(&v[j].view([k, -1]).get(i as i64).view_as(&sv[j]));
            }
            *st = *t;
        }
        self.synced = true;
        Ok(())
    }

    /// Run `i`'s trainer, brought up to date (to save its checkpoint or sample it).
    pub fn run(&mut self, i: usize) -> Result<&Trainer, TrainError> {
        self.sync()?;
        self.runs
            .get(i)
            .ok_or_else(|| TrainError::Data(format!("run {i}: there are {}", self.runs.len())))
    }

    /// The runs' trainers, brought up to date.
    pub fn into_runs(mut self) -> Result<Vec<Trainer>, TrainError> {
        self.sync()?;
        Ok(std::mem::take(&mut self.runs))
    }
}

/// K trained planners of one network shape sampled together: one member-batched
/// network call per denoising step for all K planners' plans.
///
/// Member k's plans equal `planners[k].sample(starts, goals, n, seeds[k])` to
/// floating-point tolerance: each member's start noise is drawn from libtorch's
/// generator reseeded with its own seed, as [`Trainer::sample`] draws it, and its
/// conditions are normalised with its own normaliser. Only a deterministic sampler (DDIM
/// with η = 0, DPM-Solver++) keeps that equality, so stochastic ones are refused.
pub struct MemberSampler<'a> {
    planners: Vec<&'a Trainer>,
    _vs: nn::VarStore,
    net: MemberUnet,
}

impl<'a> MemberSampler<'a> {
    /// Stacks the EMA weights of `planners`, which must share the network, plan shape,
    /// policy (full plans), diffusion, DDIM sampler, endpoint inpainting and device.
    pub fn new(planners: Vec<&'a Trainer>) -> Result<Self, TrainError> {
        let first = *planners
            .first()
            .ok_or_else(|| TrainError::Data("no planners to sample together".into()))?;
        if first.config.sampler.is_stochastic() {
            return Err(TrainError::Data(
                "sampling together needs a deterministic sampler (DDIM with eta = 0 or \
                 DPM-Solver++; DDPM and a stochastic tail draw noise at every step)"
                    .into(),
            ));
        }
        if !matches!(first.config.policy, crate::policy::Policy::FullPlan) {
            return Err(TrainError::Data(
                "sampling together is for full-plan planners".into(),
            ));
        }
        for (i, p) in planners.iter().enumerate().skip(1) {
            let (ca, cb) = (&first.config, &p.config);
            let (da, db) = (first.sampling_parts().1, p.sampling_parts().1);
            let differs = first_difference(&[
                ("model", ca.model == cb.model),
                ("policy", ca.policy == cb.policy),
                ("sampler", ca.sampler == cb.sampler),
                (
                    "inpaint_endpoints",
                    ca.inpaint_endpoints == cb.inpaint_endpoints,
                ),
                ("prediction", da.prediction == db.prediction),
                ("clip_sample", da.clip_sample == db.clip_sample),
                ("diffusion_steps", ca.diffusion_steps == cb.diffusion_steps),
                ("horizon", first.horizon == p.horizon && first.dof == p.dof),
                ("device", first.device() == p.device()),
            ]);
            if let Some(field) = differs {
                return Err(TrainError::Data(format!(
                    "planner {i} cannot sample together with planner 0: their `{field}` differs"
                )));
            }
        }
        let k = planners.len() as i64;
        let vs = nn::VarStore::new(first.device());
        let net = MemberUnet::new(
            &vs.root(),
            &first.config.model,
            first.config.policy.cond_dim(first.dof) as i64,
            k,
        );
        for (i, p) in planners.iter().enumerate() {
            net.load_member(&vs, i, p.sampling_parts().0)
                .map_err(member_err)?;
        }
        Ok(Self {
            planners,
            _vs: vs,
            net,
        })
    }

    /// `n` plans per query from every planner: for planner k, `[Q, n, H, dof]` in data
    /// units, as [`Trainer::sample`] with seed `seeds[k]`.
    pub fn sample(
        &self,
        starts: &[f32],
        goals: &[f32],
        n: usize,
        seeds: &[u64],
    ) -> Result<Vec<Tensor>, TrainError> {
        let k = self.planners.len();
        if seeds.len() != k {
            return Err(TrainError::Data(format!(
                "{} seeds for {k} planners",
                seeds.len()
            )));
        }
        let first = self.planners[0];
        let (d, h) = (first.dof as i64, first.horizon as i64);
        let q = first.check_queries(starts, goals, n)? as i64;
        let b = q * n as i64;
        let device = first.device();
        let mut x_t = Vec::with_capacity(k);
        let mut conds = Vec::with_capacity(k);
        let mut heads = Vec::with_capacity(k);
        let mut tails = Vec::with_capacity(k);
        for (p, &seed) in self.planners.iter().zip(seeds) {
            let norm = |v: &[f32]| {
                p.normalizer
                    .normalize(&Tensor::from_slice(v).reshape([q, d]))
                    .to_device(device)
                    .repeat_interleave_self_int(n as i64, 0, None)
            };
            let (start, goal) = (norm(starts), norm(goals));
            conds.push(Tensor::cat(&[&start, &goal], 1));
            heads.push(start.unsqueeze(2));
            tails.push(goal.unsqueeze(2));
            tch::manual_seed(seed as i64);
            x_t.push(crate::noise::randn(&[b, d, h], Kind::Float, device));
        }
        let cond = Tensor::stack(&conds, 0);
        let (head, tail) = (Tensor::cat(&heads, 0), Tensor::cat(&tails, 0));
        let kk = k as i64;
        let net = &self.net;
        let denoiser = |x: &Tensor, t: &Tensor| {
            net.forward(&x.view([kk, b, d, h]), &t.view([kk, b]), &cond)
                .reshape([kk * b, d, h])
        };
        let known = match first.config.inpaint_endpoints {
            true => crate::diffusion::Known {
                head: Some(&head),
                tail: Some(&tail),
            },
            false => crate::diffusion::Known::default(),
        };
        let (_, diffusion) = first.sampling_parts();
        let x0 =
            diffusion.sample_pinned(&denoiser, Tensor::cat(&x_t, 0), first.config.sampler, known);
        Ok(self
            .planners
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let plans = x0.narrow(0, i as i64 * b, b).permute([0, 2, 1]);
                p.normalizer
                    .denormalize(&plans)
                    .reshape([q, n as i64, h, d])
                    .contiguous()
            })
            .collect())
    }
}
