//! Training: normalisation, AdamW with cosine warm-up, EMA, the recipe-driven loss, and
//! checkpoints that resume a killed run exactly.
//!
//! Every step draws its batch from a generator seeded by (seed, step) and seeds
//! libtorch's generator the same way, so a resumed run repeats the losses an
//! uninterrupted one would have produced.

use serde::{Deserialize, Serialize};
use tch::{nn, Device, Tensor};

use crate::diffusion::Diffusion;
use crate::loss::{ambient_target_coefficients, residual_loss, LossKind};
use crate::recipe::{BatchSampler, Draw};
use crate::unet::ConditionalUnet1D;

/// Per-coordinate min–max normalisation to [−1, 1] over D_p ∪ D_q.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    pub lower: Vec<f32>,
    pub upper: Vec<f32>,
}

impl Normalizer {
    fn scale_shift(&self, device: Device) -> (Tensor, Tensor) {
        let lo = Tensor::from_slice(&self.lower).to_device(device);
        let hi = Tensor::from_slice(&self.upper).to_device(device);
        let range = (&hi - &lo).clamp_min(1e-6);
        (range, lo)
    }

    /// `x [..., dof]` in data units → [−1, 1].
    pub fn normalize(&self, x: &Tensor) -> Tensor {
        let (range, lo) = self.scale_shift(x.device());
        (x - lo) / range * 2.0 - 1.0
    }

    /// The inverse of [`Normalizer::normalize`].
    pub fn denormalize(&self, x: &Tensor) -> Tensor {
        let (range, lo) = self.scale_shift(x.device());
        (x + 1.0) / 2.0 * range + lo
    }
}

/// One dataset's plans, normalised and on the training device.
pub struct PlanTensors {
    /// `[N, dof, H]` (channels first, as the U-Net takes them).
    pub plans: Tensor,
    /// `[N, 2 dof]`: normalised start and goal.
    pub cond: Tensor,
}

impl PlanTensors {
    /// From row-major `plans [N, H, dof]` in data units.
    pub fn new(
        plans: &[f32],
        n: usize,
        horizon: usize,
        dof: usize,
        norm: &Normalizer,
        device: Device,
    ) -> Self {
        let x = Tensor::from_slice(plans).reshape([n as i64, horizon as i64, dof as i64]);
        let x = norm.normalize(&x).to_device(device);
        let start = x.select(1, 0);
        let goal = x.select(1, horizon as i64 - 1);
        Self {
            cond: Tensor::cat(&[start, goal], 1),
            plans: x.permute([0, 2, 1]).contiguous(),
        }
    }
}

/// Optimiser and schedule settings; defaults are Diffusion Policy's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimConfig {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub weight_decay: f64,
    /// Linear warm-up steps before the cosine decay.
    pub warmup_steps: usize,
    /// EMA decay 1 − (1 + step)^−power, capped at `ema_max_decay`.
    pub ema_power: f64,
    pub ema_max_decay: f64,
}

impl Default for OptimConfig {
    fn default() -> Self {
        Self {
            lr: 1e-4,
            beta1: 0.95,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 1e-6,
            warmup_steps: 500,
            ema_power: 0.75,
            ema_max_decay: 0.9999,
        }
    }
}

impl OptimConfig {
    /// Learning rate at `step` of `total`: linear warm-up, then half-cosine to 0.
    pub fn lr_at(&self, step: usize, total: usize) -> f64 {
        if step < self.warmup_steps {
            return self.lr * step as f64 / self.warmup_steps.max(1) as f64;
        }
        let span = total.saturating_sub(self.warmup_steps).max(1) as f64;
        let progress = ((step - self.warmup_steps) as f64 / span).min(1.0);
        self.lr * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos())
    }

    /// EMA decay after `step` optimiser steps.
    pub fn ema_decay(&self, step: usize) -> f64 {
        (1.0 - (1.0 + step as f64).powf(-self.ema_power)).clamp(0.0, self.ema_max_decay)
    }
}

/// AdamW with PyTorch's update rule; its moments live in a saveable store.
pub struct AdamW {
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    t: i64,
}

impl AdamW {
    pub fn new(params: &[Tensor]) -> Self {
        Self {
            m: params.iter().map(|p| p.zeros_like()).collect(),
            v: params.iter().map(|p| p.zeros_like()).collect(),
            t: 0,
        }
    }

    /// One update of `params` from their gradients.
    pub fn step(&mut self, params: &[Tensor], lr: f64, c: &OptimConfig) {
        let _g = tch::no_grad_guard();
        self.t += 1;
        let bc1 = 1.0 - c.beta1.powi(self.t as i32);
        let bc2 = 1.0 - c.beta2.powi(self.t as i32);
        for ((p, m), v) in params.iter().zip(&mut self.m).zip(&mut self.v) {
            let g = p.grad();
            if !g.defined() {
                continue;
            }
            let mut p = p.shallow_clone();
            let _ = p.g_mul_scalar_(1.0 - lr * c.weight_decay);
            let _ = m.g_mul_scalar_(c.beta1).g_add_(&(&g * (1.0 - c.beta1)));
            let _ = v
                .g_mul_scalar_(c.beta2)
                .g_add_(&(&g * &g * (1.0 - c.beta2)));
            let denom = (&*v / bc2).sqrt() + c.eps;
            let _ = p.g_sub_(&(&*m / bc1 / denom * lr));
        }
    }

    /// The first and second moments (one per parameter, in the parameters' order) and
    /// the step count, to move state between optimisers.
    pub(crate) fn state_mut(&mut self) -> (&mut [Tensor], &mut [Tensor], &mut i64) {
        (&mut self.m, &mut self.v, &mut self.t)
    }

    /// Moments as named tensors (for checkpoints), plus the step count.
    pub fn named(&self) -> Vec<(String, Tensor)> {
        let mut out = vec![("t".to_string(), Tensor::from_slice(&[self.t]))];
        for (i, (m, v)) in self.m.iter().zip(&self.v).enumerate() {
            out.push((format!("m.{i}"), m.shallow_clone()));
            out.push((format!("v.{i}"), v.shallow_clone()));
        }
        out
    }

    /// Restores moments written by [`AdamW::named`].
    pub fn load_named(&mut self, named: &[(String, Tensor)]) -> Result<(), String> {
        let _g = tch::no_grad_guard();
        let find = |k: &str| {
            named
                .iter()
                .find(|(n, _)| n == k)
                .map(|(_, t)| t)
                .ok_or_else(|| format!("optimizer state lacks `{k}`"))
        };
        self.t = find("t")?.int64_value(&[0]);
        for i in 0..self.m.len() {
            self.m[i].copy_(find(&format!("m.{i}"))?);
            self.v[i].copy_(find(&format!("v.{i}"))?);
        }
        Ok(())
    }
}

/// All datasets' plans in one pair of tensors, with each dataset's first row, so a
/// batch is one `index_select` whatever its mix of sources.
pub struct PlanBank {
    pub all: PlanTensors,
    offsets: Vec<i64>,
}

impl PlanBank {
    pub fn new(parts: Vec<PlanTensors>) -> Self {
        let mut offsets = Vec::with_capacity(parts.len());
        let mut next = 0;
        for p in &parts {
            offsets.push(next);
            next += p.plans.size()[0];
        }
        let plans: Vec<&Tensor> = parts.iter().map(|p| &p.plans).collect();
        let cond: Vec<&Tensor> = parts.iter().map(|p| &p.cond).collect();
        Self {
            all: PlanTensors {
                plans: Tensor::cat(&plans, 0),
                cond: Tensor::cat(&cond, 0),
            },
            offsets,
        }
    }

    /// Row of sample `index` of dataset `dataset`.
    pub fn row(&self, dataset: usize, index: usize) -> i64 {
        self.offsets[dataset] + index as i64
    }
}

/// Builds the batch for `draws` and returns (x_t, t, cond, target).
///
/// With the Ambient loss, elements whose draw carries a t_min follow Algorithm
/// "ComputeLoss (VP)": x₀ → x_tmin → x_t, regressed onto c_t x_t + c_m x_tmin; the rest
/// use the plain denoising target.
pub fn make_batch(
    draws: &[Draw],
    bank: &PlanBank,
    diffusion: &Diffusion,
    loss: LossKind,
    device: Device,
) -> (Tensor, Tensor, Tensor, Tensor) {
    let rows: Vec<i64> = draws.iter().map(|d| bank.row(d.dataset, d.index)).collect();
    let rows = Tensor::from_slice(&rows).to_device(device);
    let x0 = bank.all.plans.index_select(0, &rows);
    let cond = bank.all.cond.index_select(0, &rows);
    noised_batch(x0, cond, draws, diffusion, loss, device)
}

/// [`make_batch`] for clean samples `x0 [B, dof, H]` and their conditions already
/// gathered (one per draw, in order).
pub fn noised_batch(
    x0: Tensor,
    cond: Tensor,
    draws: &[Draw],
    diffusion: &Diffusion,
    loss: LossKind,
    device: Device,
) -> (Tensor, Tensor, Tensor, Tensor) {
    let t =
        Tensor::from_slice(&draws.iter().map(|d| d.t as i64).collect::<Vec<_>>()).to_device(device);
    let z = crate::noise::randn_like(&x0);
    let x_t = diffusion.add_noise(&x0, &z, &t);
    let target = diffusion.target(&x0, &z, &t);
    if !matches!(loss, LossKind::Ambient { .. }) || draws.iter().all(|d| d.t_min.is_none()) {
        return (x_t, t, cond, target);
    }
    let s = &diffusion.schedule;
    let col = |v: Vec<f64>| {
        let v: Vec<f32> = v.into_iter().map(|x| x as f32).collect();
        Tensor::from_slice(&v).to_device(device).view([-1, 1, 1])
    };
    // For elements without a t_min the values are placeholders, masked out below.
    let sm_of = |d: &Draw| d.t_min.map_or(0.0, |tm| s.sigma(tm));
    let mask = col(draws
        .iter()
        .map(|d| d.t_min.is_some() as u8 as f64)
        .collect())
    .gt(0.5);
    let sm = col(draws.iter().map(sm_of).collect());
    let st = col(draws.iter().map(|d| s.sigma(d.t)).collect());
    let one_minus_sm2: Tensor = 1.0f64 - &sm * &sm;
    let a_m = one_minus_sm2.sqrt();
    let x_m = &x0 * &a_m + crate::noise::randn_like(&x0) * &sm;
    let one_minus_st2: Tensor = 1.0f64 - &st * &st;
    let a_t = (one_minus_st2 / &one_minus_sm2).sqrt();
    let b_t = ((&st * &st - &sm * &sm) / &one_minus_sm2)
        .clamp_min(0.0)
        .sqrt();
    let xt_amb = &x_m * a_t + crate::noise::randn_like(&x0) * b_t;
    let (ct, cm): (Vec<f64>, Vec<f64>) = draws
        .iter()
        .map(|d| match d.t_min {
            Some(_) => ambient_target_coefficients(diffusion.prediction, s.sigma(d.t), sm_of(d)),
            None => (0.0, 0.0),
        })
        .unzip();
    let (ct, cm) = (col(ct), col(cm));
    let target_amb = &xt_amb * ct + &x_m * cm;
    (
        xt_amb.where_self(&mask, &x_t),
        t,
        cond,
        target_amb.where_self(&mask, &target),
    )
}

/// Mean squared error of the network on one batch.
pub fn batch_loss(net: &ConditionalUnet1D, batch: &(Tensor, Tensor, Tensor, Tensor)) -> Tensor {
    let (x_t, t, cond, target) = batch;
    net.forward(x_t, t, cond)
        .mse_loss(target, tch::Reduction::Mean)
}

/// The training loss of one batch: each element's [`residual_loss`] (squared error plus
/// its λ `acceleration [B]` times its squared second difference along the horizon),
/// weighted by `weights [B]` (the timestep density's importance weights), averaged.
/// With neither it is exactly [`batch_loss`].
pub fn weighted_batch_loss(
    net: &ConditionalUnet1D,
    batch: &(Tensor, Tensor, Tensor, Tensor),
    weights: Option<&Tensor>,
    acceleration: Option<&Tensor>,
) -> Tensor {
    if weights.is_none() && acceleration.is_none() {
        return batch_loss(net, batch);
    }
    let (x_t, t, cond, target) = batch;
    let per_element = residual_loss(&(net.forward(x_t, t, cond) - target), acceleration);
    match weights {
        Some(w) => (per_element * w).mean(tch::Kind::Float),
        None => per_element.mean(tch::Kind::Float),
    }
}

/// EMA update `ema ← d ema + (1 − d) params`.
pub fn ema_update(ema: &nn::VarStore, model: &nn::VarStore, decay: f64) {
    let _g = tch::no_grad_guard();
    let src = model.variables();
    for (name, mut e) in ema.variables() {
        if let Some(p) = src.get(&name) {
            let _ = e.g_mul_scalar_(decay).g_add_(&(p * (1.0 - decay)));
        }
    }
}

/// The sampler's draws for one step, from a generator seeded by (seed, step).
pub fn draws_for_step(sampler: &BatchSampler, seed: u64, step: usize, batch: usize) -> Vec<Draw> {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
        seed ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
    );
    (0..batch).map(|_| sampler.draw(&mut rng)).collect()
}
