//! The density training draws diffusion steps from, and the loss weight that keeps the
//! training optimum where uniform steps put it.
//!
//! Drawing step t with probability p(t) and weighting its squared error by
//! 1 / (T p(t)) leaves the expected loss — and so the minimiser — exactly that of
//! uniform steps; what changes is how many examples each step's estimate is built
//! from. The low-noise steps decide a plan's smoothness and have the largest per-step
//! loss, yet uniform draws give step 0 one draw in T.
//!
//! ```
//! use ambient_nmp::timesteps::TimestepDensity;
//! let d = TimestepDensity::LowNoise { fraction: 0.5, below: 10 };
//! let total: f64 = (0..100).map(|t| d.probability(t, 100)).sum();
//! assert!((total - 1.0).abs() < 1e-12);
//! // The expected weight is 1 under the density: the optimum does not move.
//! let mean_weight: f64 = (0..100).map(|t| d.probability(t, 100) * d.loss_weight(t, 100)).sum();
//! assert!((mean_weight - 1.0).abs() < 1e-12);
//! ```

use rand::Rng;
use serde::{Deserialize, Serialize};

/// How training draws diffusion steps t ∈ {0, …, T − 1}.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TimestepDensity {
    /// t ~ U{0, …, T − 1}, every weight 1 (the paper's, and older checkpoints').
    #[default]
    Uniform,
    /// A mixture: with probability `fraction`, t ~ U{0, …, below − 1}; otherwise
    /// t ~ U{0, …, T − 1}. Each term is weighted by 1 / (T p(t)), which stays within
    /// [1 / (1 − fraction + fraction T / below), 1 / (1 − fraction)] — bounded, unlike a
    /// density proportional to a measured per-step loss that moves during training.
    /// `fraction = 0.5, below = 10` puts about half the draws at t < 10 (step 0: about
    /// 5.5 % of draws instead of 1 % at T = 100).
    LowNoise { fraction: f64, below: usize },
}

impl TimestepDensity {
    /// Why the density cannot be used on `steps` diffusion steps, if it cannot.
    pub fn check(&self, steps: usize) -> Result<(), String> {
        match *self {
            Self::Uniform => Ok(()),
            Self::LowNoise { fraction, below } => {
                if !(fraction.is_finite() && (0.0..1.0).contains(&fraction)) {
                    return Err(format!(
                        "timesteps.fraction = {fraction}: must lie in [0, 1) (at 1 the steps \
                         at or above `below` are never drawn)"
                    ));
                }
                if !(1..=steps).contains(&below) {
                    return Err(format!(
                        "timesteps.below = {below}: must be 1 to diffusion_steps = {steps}"
                    ));
                }
                Ok(())
            }
        }
    }

    /// One step drawn from the density. Uniform consumes the generator exactly as the
    /// uniform draw always has, so older runs repeat bit for bit.
    pub fn draw(&self, rng: &mut impl Rng, steps: usize) -> usize {
        match *self {
            Self::Uniform => rng.gen_range(0..steps),
            Self::LowNoise { fraction, below } => {
                if rng.gen::<f64>() < fraction {
                    rng.gen_range(0..below)
                } else {
                    rng.gen_range(0..steps)
                }
            }
        }
    }

    /// p(t) on `steps` diffusion steps.
    pub fn probability(&self, t: usize, steps: usize) -> f64 {
        match *self {
            Self::Uniform => 1.0 / steps as f64,
            Self::LowNoise { fraction, below } => {
                let low = if t < below {
                    fraction / below as f64
                } else {
                    0.0
                };
                low + (1.0 - fraction) / steps as f64
            }
        }
    }

    /// The importance weight 1 / (T p(t)) of a term drawn at step `t`.
    pub fn loss_weight(&self, t: usize, steps: usize) -> f64 {
        1.0 / (steps as f64 * self.probability(t, steps))
    }

    /// Every step's loss weight, or `None` when all are 1 (then the loss is computed
    /// exactly as an unweighted mean).
    pub fn weight_table(&self, steps: usize) -> Option<Vec<f32>> {
        match self {
            Self::Uniform => None,
            _ => Some(
                (0..steps)
                    .map(|t| self.loss_weight(t, steps) as f32)
                    .collect(),
            ),
        }
    }
}
