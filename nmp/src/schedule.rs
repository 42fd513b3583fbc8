//! Variance-preserving noise schedules and σ ↔ step conversion.

use serde::{Deserialize, Serialize};

/// The β schedule family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BetaSchedule {
    /// Nichol & Dhariwal's cosine schedule, as diffusers' `squaredcos_cap_v2`:
    /// ᾱ(s) = cos²((s + 0.008) / 1.008 · π/2), β_t = min(1 − ᾱ((t+1)/T) / ᾱ(t/T), 0.999).
    SquaredcosCapV2,
}

/// A discrete VP diffusion process `x_t = sqrt(ᾱ_t) x_0 + σ_t z`, steps `t = 0..T`.
///
/// ```
/// use ambient_nmp::schedule::NoiseSchedule;
/// let s = NoiseSchedule::squaredcos_cap_v2(100);
/// assert_eq!(s.steps(), 100);
/// assert!(s.sigma(0) < s.sigma(99));
/// assert_eq!(s.step_at_sigma(s.sigma(37)), 37);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSchedule {
    betas: Vec<f64>,
    alphas_cumprod: Vec<f64>,
}

impl NoiseSchedule {
    /// The cosine schedule with `t_steps` steps (the paper uses 100).
    pub fn squaredcos_cap_v2(t_steps: usize) -> Self {
        let abar = |s: f64| {
            ((s + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2)
                .cos()
                .powi(2)
        };
        let betas: Vec<f64> = (0..t_steps)
            .map(|i| {
                let (s0, s1) = (i as f64 / t_steps as f64, (i + 1) as f64 / t_steps as f64);
                (1.0 - abar(s1) / abar(s0)).min(0.999)
            })
            .collect();
        Self::from_betas(betas)
    }

    /// A schedule from explicit β_t.
    pub fn from_betas(betas: Vec<f64>) -> Self {
        let mut acc = 1.0;
        let alphas_cumprod = betas
            .iter()
            .map(|b| {
                acc *= 1.0 - b;
                acc
            })
            .collect();
        Self {
            betas,
            alphas_cumprod,
        }
    }

    /// Number of steps T.
    pub fn steps(&self) -> usize {
        self.betas.len()
    }

    /// β_t.
    pub fn beta(&self, t: usize) -> f64 {
        self.betas[t]
    }

    /// ᾱ_t = Π_{s ≤ t} (1 − β_s).
    pub fn alpha_bar(&self, t: usize) -> f64 {
        self.alphas_cumprod[t]
    }

    /// Noise level σ_t = sqrt(1 − ᾱ_t) ∈ (0, 1), strictly increasing in t.
    pub fn sigma(&self, t: usize) -> f64 {
        (1.0 - self.alphas_cumprod[t]).sqrt()
    }

    /// The step whose σ_t is nearest to `sigma` — the one conversion from the paper's
    /// σ_tmin / σ_tmax ∈ [0, 1] to steps. σ = 0 maps to step 0 and σ = 1 to T − 1;
    /// `step_at_sigma(sigma(t)) == t` for every step.
    pub fn step_at_sigma(&self, sigma: f64) -> usize {
        let k = (0..self.steps())
            .map(|t| (t, (self.sigma(t) - sigma).abs()))
            .fold(
                (0, f64::INFINITY),
                |best, c| if c.1 < best.1 { c } else { best },
            );
        k.0
    }
}
