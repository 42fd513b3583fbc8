//! The temporal U-Net denoiser, as Diffusion Policy's `ConditionalUnet1D`, built from
//! four small blocks: [`Conv1dBlock`], [`ConditionalResidualBlock1D`], down/up-sampling,
//! and the sinusoidal step embedding.
//!
//! Input `x` is a batch of plans `[B, dof, H]` (channels = coordinates), the global
//! condition is the normalised `(start, goal)` `[B, 2 dof]`, the step is `[B]`.
//! Parameter names match the PyTorch module's `state_dict`, so the same safetensors
//! weights load into either.

use serde::{Deserialize, Serialize};
use tch::nn::{self, Module};
use tch::{Kind, Tensor};

/// U-Net hyper-parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UnetConfig {
    /// Coordinates per waypoint (2 for the maze, 7 for the arm).
    pub dof: i64,
    /// Channels at each resolution; each level but the last halves the horizon, so H
    /// must be divisible by 2^(levels − 1).
    pub down_dims: Vec<i64>,
    /// Size of the diffusion-step embedding.
    pub step_embed_dim: i64,
    /// Temporal convolution kernel size (odd).
    pub kernel_size: i64,
    /// GroupNorm groups.
    pub n_groups: i64,
    /// FiLM predicts scale and bias (true) or bias only.
    pub cond_predict_scale: bool,
}

/// The largest channel count a level may have (the paper's widest U-Net uses 1,024).
pub const MAX_CHANNELS: i64 = 2048;
/// The most resolution levels (each halves the horizon).
pub const MAX_LEVELS: usize = 5;
/// The largest temporal kernel.
pub const MAX_KERNEL: i64 = 15;

impl UnetConfig {
    /// Why this network cannot take plans of `horizon` waypoints, if it cannot: each
    /// level but the last halves the horizon and the up path doubles it back, so it must
    /// be divisible by 2^(levels − 1).
    ///
    /// ```
    /// use ambient_nmp::unet::UnetConfig;
    /// let three = UnetConfig { down_dims: vec![32, 64, 128], ..UnetConfig::default() };
    /// assert!(three.check_horizon(100).is_ok() && three.check_horizon(16).is_ok());
    /// assert!(three.check_horizon(18).unwrap_err().contains("divisible by 4"));
    /// ```
    pub fn check_horizon(&self, horizon: usize) -> Result<(), String> {
        let m = 1usize << self.down_dims.len().saturating_sub(1);
        if horizon == 0 || !horizon.is_multiple_of(m) {
            return Err(format!(
                "horizon {horizon}: a U-Net of {} levels needs one divisible by {m}",
                self.down_dims.len()
            ));
        }
        Ok(())
    }

    /// Why the network cannot be built, naming the field: sizes must be positive and
    /// bounded (a corrupt file must not ask for a network of billions of parameters),
    /// the kernel odd, and the GroupNorm groups must divide every level's channels.
    ///
    /// ```
    /// use ambient_nmp::unet::UnetConfig;
    /// assert!(UnetConfig::default().check().is_ok());
    /// let wide = UnetConfig { down_dims: vec![64, 1_000_000], ..UnetConfig::default() };
    /// assert!(wide.check().unwrap_err().contains("model.down_dims[1]"));
    /// ```
    pub fn check(&self) -> Result<(), String> {
        if self.down_dims.is_empty() || self.down_dims.len() > MAX_LEVELS {
            return Err(format!(
                "model.down_dims = {:?}: needs 1 to {MAX_LEVELS} levels",
                self.down_dims
            ));
        }
        for (i, &d) in self.down_dims.iter().enumerate() {
            if !(1..=MAX_CHANNELS).contains(&d) {
                return Err(format!(
                    "model.down_dims[{i}] = {d}: must be 1 to {MAX_CHANNELS}"
                ));
            }
            if self.n_groups < 1 || d % self.n_groups != 0 {
                return Err(format!(
                    "model.n_groups = {}: must divide every level's channels (model.down_dims[{i}] = {d})",
                    self.n_groups
                ));
            }
        }
        if !(1..=MAX_CHANNELS).contains(&self.step_embed_dim) {
            return Err(format!(
                "model.step_embed_dim = {}: must be 1 to {MAX_CHANNELS}",
                self.step_embed_dim
            ));
        }
        if !(1..=MAX_KERNEL).contains(&self.kernel_size) || self.kernel_size % 2 == 0 {
            return Err(format!(
                "model.kernel_size = {}: must be odd, 1 to {MAX_KERNEL}",
                self.kernel_size
            ));
        }
        if !(1..=64).contains(&self.dof) {
            return Err(format!("model.dof = {}: must be 1 to 64", self.dof));
        }
        Ok(())
    }
}

impl UnetConfig {
    /// (input, output) channels of each down level, from the plan's coordinates to the
    /// widest level; the up levels mirror them.
    ///
    /// ```
    /// use ambient_nmp::unet::UnetConfig;
    /// let cfg = UnetConfig { dof: 2, down_dims: vec![16, 32], ..UnetConfig::default() };
    /// assert_eq!(cfg.level_channels(), vec![(2, 16), (16, 32)]);
    /// ```
    pub fn level_channels(&self) -> Vec<(i64, i64)> {
        std::iter::once(self.dof)
            .chain(self.down_dims.iter().copied())
            .collect::<Vec<_>>()
            .windows(2)
            .map(|w| (w[0], w[1]))
            .collect()
    }
}

impl Default for UnetConfig {
    fn default() -> Self {
        Self {
            dof: 2,
            down_dims: vec![64, 128, 256],
            step_embed_dim: 128,
            kernel_size: 5,
            n_groups: 8,
            cond_predict_scale: true,
        }
    }
}

/// Conv1d → GroupNorm → Mish.
#[derive(Debug)]
pub struct Conv1dBlock {
    conv: nn::Conv1D,
    norm: nn::GroupNorm,
}

impl Conv1dBlock {
    pub fn new(p: nn::Path, c_in: i64, c_out: i64, k: i64, groups: i64) -> Self {
        let conv_cfg = nn::ConvConfig {
            padding: k / 2,
            ..Default::default()
        };
        Self {
            conv: nn::conv1d(&p / "block" / 0, c_in, c_out, k, conv_cfg),
            norm: nn::group_norm(&p / "block" / 1, groups, c_out, Default::default()),
        }
    }
}

impl Module for Conv1dBlock {
    fn forward(&self, x: &Tensor) -> Tensor {
        x.apply(&self.conv).apply(&self.norm).mish()
    }
}

/// Two [`Conv1dBlock`]s with FiLM conditioning after the first, and a residual path.
#[derive(Debug)]
pub struct ConditionalResidualBlock1D {
    blocks: [Conv1dBlock; 2],
    cond: nn::Linear,
    residual: Option<nn::Conv1D>,
    out_channels: i64,
    predict_scale: bool,
}

impl ConditionalResidualBlock1D {
    pub fn new(p: nn::Path, c_in: i64, c_out: i64, cond_dim: i64, cfg: &UnetConfig) -> Self {
        let (k, g) = (cfg.kernel_size, cfg.n_groups);
        let film = if cfg.cond_predict_scale {
            2 * c_out
        } else {
            c_out
        };
        Self {
            blocks: [
                Conv1dBlock::new(&p / "blocks" / 0, c_in, c_out, k, g),
                Conv1dBlock::new(&p / "blocks" / 1, c_out, c_out, k, g),
            ],
            cond: nn::linear(&p / "cond_encoder" / 1, cond_dim, film, Default::default()),
            residual: (c_in != c_out)
                .then(|| nn::conv1d(&p / "residual_conv", c_in, c_out, 1, Default::default())),
            out_channels: c_out,
            predict_scale: cfg.cond_predict_scale,
        }
    }

    pub fn forward(&self, x: &Tensor, cond: &Tensor) -> Tensor {
        let out = self.blocks[0].forward(x);
        let embed = cond.mish().apply(&self.cond).unsqueeze(-1);
        let out = if self.predict_scale {
            let parts = embed.reshape([embed.size()[0], 2, self.out_channels, 1]);
            let (scale, bias) = (parts.select(1, 0), parts.select(1, 1));
            out * scale + bias
        } else {
            out + embed
        };
        let out = self.blocks[1].forward(&out);
        match &self.residual {
            Some(r) => out + x.apply(r),
            None => out + x,
        }
    }
}

/// Sinusoidal embedding of the diffusion step, `[B] → [B, dim]` (sin half, cos half).
pub fn sinusoidal_embedding(steps: &Tensor, dim: i64) -> Tensor {
    let half = dim / 2;
    let scale = (10_000f64).ln() / (half - 1) as f64;
    let freqs = (Tensor::arange(half, (Kind::Float, steps.device())) * -scale).exp();
    let args = steps.to_kind(Kind::Float).unsqueeze(-1) * freqs.unsqueeze(0);
    Tensor::cat(&[args.sin(), args.cos()], -1)
}

struct Level {
    res: [ConditionalResidualBlock1D; 2],
    resample: Option<Resample>,
}

enum Resample {
    Down(nn::Conv1D),
    Up(nn::ConvTranspose1D),
}

/// The conditional temporal U-Net.
pub struct ConditionalUnet1D {
    step_embed_dim: i64,
    step_mlp: [nn::Linear; 2],
    down: Vec<Level>,
    mid: [ConditionalResidualBlock1D; 2],
    up: Vec<Level>,
    final_block: Conv1dBlock,
    final_conv: nn::Conv1D,
}

impl ConditionalUnet1D {
    /// Builds the network under `p` for plans of `cfg.dof` coordinates conditioned on
    /// `cond_dim` features.
    pub fn new(p: &nn::Path, cfg: &UnetConfig, cond_dim: i64) -> Self {
        let d = cfg.step_embed_dim;
        let step_mlp = [
            nn::linear(
                p / "diffusion_step_encoder" / 1,
                d,
                4 * d,
                Default::default(),
            ),
            nn::linear(
                p / "diffusion_step_encoder" / 3,
                4 * d,
                d,
                Default::default(),
            ),
        ];
        let cond = d + cond_dim;
        let pairs = cfg.level_channels();
        let n = pairs.len();
        let down = pairs
            .iter()
            .enumerate()
            .map(|(i, &(a, b))| {
                let q = p / "down_modules" / i as i64;
                Level {
                    res: [
                        ConditionalResidualBlock1D::new(&q / 0, a, b, cond, cfg),
                        ConditionalResidualBlock1D::new(&q / 1, b, b, cond, cfg),
                    ],
                    resample: (i + 1 < n).then(|| {
                        let c = nn::ConvConfig {
                            stride: 2,
                            padding: 1,
                            ..Default::default()
                        };
                        Resample::Down(nn::conv1d(&q / 2 / "conv", b, b, 3, c))
                    }),
                }
            })
            .collect();
        let mid_dim = pairs.last().expect("at least one level").1;
        let mid = [
            ConditionalResidualBlock1D::new(p / "mid_modules" / 0, mid_dim, mid_dim, cond, cfg),
            ConditionalResidualBlock1D::new(p / "mid_modules" / 1, mid_dim, mid_dim, cond, cfg),
        ];
        let up = pairs[1..]
            .iter()
            .rev()
            .enumerate()
            .map(|(i, &(a, b))| {
                let q = p / "up_modules" / i as i64;
                Level {
                    res: [
                        ConditionalResidualBlock1D::new(&q / 0, 2 * b, a, cond, cfg),
                        ConditionalResidualBlock1D::new(&q / 1, a, a, cond, cfg),
                    ],
                    // As Diffusion Policy: every up level upsamples (its "is last" test
                    // compares against the number of down levels).
                    resample: (i + 1 < n).then(|| {
                        let c = nn::ConvTransposeConfig {
                            stride: 2,
                            padding: 1,
                            ..Default::default()
                        };
                        Resample::Up(nn::conv_transpose1d(&q / 2 / "conv", a, a, 4, c))
                    }),
                }
            })
            .collect();
        let start = cfg.down_dims[0];
        Self {
            step_embed_dim: d,
            step_mlp,
            down,
            mid,
            up,
            final_block: Conv1dBlock::new(
                p / "final_conv" / 0,
                start,
                start,
                cfg.kernel_size,
                cfg.n_groups,
            ),
            final_conv: nn::conv1d(p / "final_conv" / 1, start, cfg.dof, 1, Default::default()),
        }
    }

    /// Predicts (ε or x₀) for noisy plans `x [B, dof, H]` at `steps [B]` given
    /// `cond [B, cond_dim]`.
    pub fn forward(&self, x: &Tensor, steps: &Tensor, cond: &Tensor) -> Tensor {
        let emb = sinusoidal_embedding(steps, self.step_embed_dim)
            .apply(&self.step_mlp[0])
            .mish()
            .apply(&self.step_mlp[1]);
        let g = Tensor::cat(&[emb, cond.shallow_clone()], -1);
        let mut x = x.shallow_clone();
        let mut skips = Vec::new();
        for level in &self.down {
            x = level.res[0].forward(&x, &g);
            x = level.res[1].forward(&x, &g);
            skips.push(x.shallow_clone());
            if let Some(Resample::Down(c)) = &level.resample {
                x = x.apply(c);
            }
        }
        for m in &self.mid {
            x = m.forward(&x, &g);
        }
        for level in &self.up {
            let skip = skips.pop().expect("one skip per down level");
            x = Tensor::cat(&[x, skip], 1);
            x = level.res[0].forward(&x, &g);
            x = level.res[1].forward(&x, &g);
            if let Some(Resample::Up(c)) = &level.resample {
                x = x.apply(c);
            }
        }
        x.apply(&self.final_block).apply(&self.final_conv)
    }
}
