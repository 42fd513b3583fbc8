//! The t_min classifier (the paper's Phase 1): c_φ(A_t, t) ≈ P(A_t came from D_p),
//! trained on noisy plans from balanced D_p / D_q batches with binary cross-entropy.
//!
//! Where D_p and D_q differ only locally, noise hides the difference above some
//! step: E_q[c(A_t, t)] rises towards 0.5. The dataset's t_min is the first step where
//! it reaches 0.5 − τ; a sample's own t_min uses its mean output over several noise
//! draws.

use serde::{Deserialize, Serialize};
use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use crate::diffusion::Diffusion;
use crate::train::{AdamW, OptimConfig};
use crate::unet::{sinusoidal_embedding, ConditionalResidualBlock1D, UnetConfig};

/// Samples per forward pass when evaluating the curve.
const EVAL_CHUNK: i64 = 512;

/// Classifier and annotation settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClassifierConfig {
    /// Channels of the down path (a U-Net encoder).
    pub down_dims: Vec<i64>,
    pub step_embed_dim: i64,
    pub steps: usize,
    /// Batch size; half D_p, half D_q.
    pub batch_size: usize,
    pub lr: f64,
    /// The threshold is 0.5 − τ.
    pub tau: f64,
    /// Noise draws per sample for the per-sample annotation.
    pub draws: usize,
    pub seed: u64,
}

impl Default for ClassifierConfig {
    fn default() -> Self {
        Self {
            down_dims: vec![32, 64],
            step_embed_dim: 32,
            steps: 2000,
            batch_size: 128,
            lr: 1e-3,
            tau: 0.05,
            draws: 4,
            seed: 0,
        }
    }
}

impl ClassifierConfig {
    /// Checks the settings, naming the field and its value: `tau` in [0, 0.5), `steps`
    /// and `draws` at least 1, `batch_size` at least 2 (half D_p, half D_q), `lr`
    /// positive and finite, `down_dims` and `step_embed_dim` positive.
    ///
    /// ```
    /// use ambient_nmp::classifier::ClassifierConfig;
    /// assert!(ClassifierConfig::default().check().is_ok());
    /// let bad = ClassifierConfig { tau: 0.5, ..Default::default() };
    /// assert_eq!(bad.check().unwrap_err(), "tau = 0.5: must lie in [0, 0.5)");
    /// ```
    pub fn check(&self) -> Result<(), String> {
        if !(0.0..0.5).contains(&self.tau) {
            return Err(format!("tau = {}: must lie in [0, 0.5)", self.tau));
        }
        if self.steps == 0 || self.draws == 0 || self.batch_size < 2 {
            return Err(format!(
                "steps = {}, draws = {}, batch_size = {}: steps and draws must be at least 1 and batch_size at least 2",
                self.steps, self.draws, self.batch_size
            ));
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(format!("lr = {}: must be positive", self.lr));
        }
        if self.down_dims.is_empty()
            || self.down_dims.iter().any(|&d| d <= 0)
            || self.step_embed_dim <= 0
        {
            return Err(format!(
                "down_dims = {:?}, step_embed_dim = {}: need at least one level and positive widths",
                self.down_dims, self.step_embed_dim
            ));
        }
        Ok(())
    }
}

/// Encoder → mean over time → logit.
pub struct NoisyClassifier {
    embed_dim: i64,
    step_mlp: [nn::Linear; 2],
    blocks: Vec<(ConditionalResidualBlock1D, Option<nn::Conv1D>)>,
    head: nn::Linear,
}

impl NoisyClassifier {
    pub fn new(p: &nn::Path, dof: i64, cfg: &ClassifierConfig) -> Self {
        let d = cfg.step_embed_dim;
        let unet = UnetConfig {
            dof,
            down_dims: cfg.down_dims.clone(),
            step_embed_dim: d,
            ..UnetConfig::default()
        };
        let mut dims = vec![dof];
        dims.extend(&cfg.down_dims);
        let n = dims.len() - 1;
        let blocks = dims
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                let q = p / "blocks" / i as i64;
                let down = (i + 1 < n).then(|| {
                    let c = nn::ConvConfig {
                        stride: 2,
                        padding: 1,
                        ..Default::default()
                    };
                    nn::conv1d(&q / "down", w[1], w[1], 3, c)
                });
                (
                    ConditionalResidualBlock1D::new(&q / "res", w[0], w[1], d, &unet),
                    down,
                )
            })
            .collect();
        Self {
            embed_dim: d,
            step_mlp: [
                nn::linear(p / "step" / 0, d, 4 * d, Default::default()),
                nn::linear(p / "step" / 1, 4 * d, d, Default::default()),
            ],
            blocks,
            head: nn::linear(
                p / "head",
                *dims.last().expect("levels"),
                1,
                Default::default(),
            ),
        }
    }

    /// Logits `[B]` for noisy plans `x [B, dof, H]` at steps `t [B]`.
    pub fn logits(&self, x: &Tensor, t: &Tensor) -> Tensor {
        let g = sinusoidal_embedding(t, self.embed_dim)
            .apply(&self.step_mlp[0])
            .mish()
            .apply(&self.step_mlp[1]);
        let mut h = x.shallow_clone();
        for (res, down) in &self.blocks {
            h = res.forward(&h, &g);
            if let Some(d) = down {
                h = h.apply(d);
            }
        }
        self.head
            .forward(&h.mean_dim(2, false, Kind::Float))
            .squeeze_dim(1)
    }
}

/// The annotation: the curve, the dataset's σ_tmin and every D_q sample's σ_tmin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Annotation {
    pub tau: f64,
    pub threshold: f64,
    /// E_q[c(A_t, t)] per step.
    pub mean_q: Vec<f64>,
    /// E_p[c(A_t, t)] per step (for reference).
    pub mean_p: Vec<f64>,
    pub t_min: usize,
    pub sigma_tmin: f64,
    /// Per D_q sample.
    pub sample_sigma_tmin: Vec<f64>,
    /// Final training loss (BCE).
    pub final_loss: f64,
}

/// First step at which `curve` reaches `threshold` (the last step if it never does).
pub fn first_crossing(curve: &[f64], threshold: f64) -> usize {
    curve
        .iter()
        .position(|&c| c >= threshold)
        .unwrap_or(curve.len() - 1)
}

/// Trains the classifier on `dp`, `dq` (normalised `[N, dof, H]`) and annotates `dq`.
pub fn annotate(
    dp: &Tensor,
    dq: &Tensor,
    diffusion: &Diffusion,
    cfg: &ClassifierConfig,
    progress: &dyn Fn(usize, f64),
) -> Annotation {
    let dev = dp.device();
    let dof = dp.size()[1];
    tch::manual_seed(cfg.seed as i64);
    let (vs, net) =
        crate::noise::initialised_on(dev, |vs| NoisyClassifier::new(&vs.root(), dof, cfg))
            .expect("the same network on both stores");
    let params = vs.trainable_variables();
    let mut opt = AdamW::new(&params);
    let oc = OptimConfig {
        lr: cfg.lr,
        warmup_steps: cfg.steps / 20,
        ..OptimConfig::default()
    };
    let steps_t = diffusion.schedule.steps() as i64;
    let half = (cfg.batch_size / 2).max(1) as i64;
    let (np, nq) = (dp.size()[0], dq.size()[0]);
    let labels = Tensor::cat(
        &[
            Tensor::ones([half], (Kind::Float, dev)),
            Tensor::zeros([half], (Kind::Float, dev)),
        ],
        0,
    );
    let mut last = f64::NAN;
    for step in 0..cfg.steps {
        let ip = crate::noise::randint(np, &[half], dev);
        let iq = crate::noise::randint(nq, &[half], dev);
        let x0 = Tensor::cat(&[dp.index_select(0, &ip), dq.index_select(0, &iq)], 0);
        let t = crate::noise::randint(steps_t, &[2 * half], dev);
        let x_t = diffusion.add_noise(&x0, &crate::noise::randn_like(&x0), &t);
        let loss = net
            .logits(&x_t, &t)
            .binary_cross_entropy_with_logits::<Tensor>(&labels, None, None, tch::Reduction::Mean);
        for p in &params {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
        loss.backward();
        opt.step(&params, oc.lr_at(step, cfg.steps), &oc);
        last = loss.double_value(&[]);
        progress(step + 1, last);
    }
    let _g = tch::no_grad_guard();
    // [T][N]: mean over draws of c(A_t, t) for every sample, in chunks that keep
    // memory flat whatever N is.
    let mean_output = |data: &Tensor, draws: usize| -> Vec<Vec<f64>> {
        (0..steps_t)
            .map(|t| {
                let mut row = Vec::with_capacity(data.size()[0] as usize);
                for chunk in data.split(EVAL_CHUNK, 0) {
                    let n = chunk.size()[0];
                    let tt = Tensor::full([n], t, (Kind::Int64, dev));
                    let mut acc = Tensor::zeros([n], (Kind::Float, dev));
                    for _ in 0..draws {
                        let x_t =
                            diffusion.add_noise(&chunk, &crate::noise::randn_like(&chunk), &tt);
                        acc += net.logits(&x_t, &tt).sigmoid();
                    }
                    let mean = (acc / draws as f64).to_kind(Kind::Double);
                    row.extend(Vec::<f64>::try_from(mean).expect("1-D tensor"));
                }
                row
            })
            .collect()
    };
    let per_q = mean_output(dq, cfg.draws);
    let per_p = mean_output(dp, 1);
    let mean = |rows: &[Vec<f64>]| -> Vec<f64> {
        rows.iter()
            .map(|r| r.iter().sum::<f64>() / r.len() as f64)
            .collect()
    };
    let (mean_q, mean_p) = (mean(&per_q), mean(&per_p));
    let threshold = 0.5 - cfg.tau;
    let t_min = first_crossing(&mean_q, threshold);
    let sample_sigma_tmin = (0..nq as usize)
        .map(|i| {
            let curve: Vec<f64> = per_q.iter().map(|r| r[i]).collect();
            diffusion.schedule.sigma(first_crossing(&curve, threshold))
        })
        .collect();
    Annotation {
        tau: cfg.tau,
        threshold,
        sigma_tmin: diffusion.schedule.sigma(t_min),
        t_min,
        mean_q,
        mean_p,
        sample_sigma_tmin,
        final_loss: last,
    }
}
