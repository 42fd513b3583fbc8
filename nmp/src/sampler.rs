//! The reverse process: which diffusion steps a sampler calls the network at (its
//! [`Grid`]), and the solver that walks them ([`Sampler`]): DDIM with an optional
//! stochastic tail (η), DPM-Solver++ (2M), ancestral DDPM, and extra final passes at
//! t = 0.
//!
//! Every grid is a strictly decreasing list of training steps; a solver steps from each
//! grid point to the next and, after the last, to the clean sample (ᾱ = 1, diffusers'
//! `set_alpha_to_one`). The low-noise end decides a plan's smoothness: the residual noise
//! the last calls leave behind is what the smoothness metric measures.
//!
//! ```
//! use ambient_nmp::sampler::{Grid, Sampler};
//! use ambient_nmp::schedule::NoiseSchedule;
//! let s = NoiseSchedule::squaredcos_cap_v2(100);
//! assert_eq!(Grid::Leading.steps(5, &s), vec![80, 60, 40, 20, 0]);
//! assert_eq!(Grid::Trailing.steps(5, &s), vec![99, 79, 59, 39, 19]);
//! assert_eq!(Grid::Linspace.steps(5, &s), vec![99, 74, 50, 25, 0]);
//! assert_eq!(Grid::Karras.steps(5, &s), vec![99, 30, 11, 3, 0]);
//! let k: Sampler = "dpm2m:10,grid=karras,final=2".parse().unwrap();
//! assert_eq!(k.calls(100), 12);
//! ```

use serde::{Deserialize, Serialize};
use tch::Tensor;

use crate::schedule::NoiseSchedule;

/// EDM's ρ (Karras et al. 2022): the larger, the denser the grid at low noise.
pub const KARRAS_RHO: f64 = 7.0;

/// Where a sampler's network calls fall on the schedule's T steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Grid {
    /// DDIM's original spacing (diffusers' `leading`): t = (K − 1) r, …, r, 0 with
    /// r = T / K. Never calls t = T − 1 (for K = 10: 90, 80, …, 0), so it starts from
    /// pure noise at a step whose ᾱ is not 0. Kept to reproduce older figures; the
    /// default of checkpoints that name no grid.
    #[default]
    Leading,
    /// diffusers' `trailing` (Lin et al. 2024): t = T − 1 − i T / K, rounded; starts at
    /// t = T − 1 and ends at T / K − 1 (for K = 10: 99, 89, …, 9), never calling t = 0.
    Trailing,
    /// Evenly spaced from t = T − 1 down to t = 0, both included (rounded).
    Linspace,
    /// Karras et al.'s ρ = 7 spacing over the schedule's σ_t = sqrt(1 − ᾱ_t), from
    /// σ_{T−1} to σ_0, each σ mapped to the nearest step in log σ (for K = 10: 99, 50, 33,
    /// 22, 14, 9, 5, 3, 1, 0): most calls at low noise, where the plan's fine motion is
    /// decided.
    Karras,
}

impl Grid {
    /// The grid's steps for `calls` network calls on `schedule`, strictly decreasing.
    /// More calls than steps call every step once.
    pub fn steps(self, calls: usize, schedule: &NoiseSchedule) -> Vec<usize> {
        let big_t = schedule.steps();
        let k = calls.clamp(1, big_t);
        let raw: Vec<usize> = match self {
            Self::Leading => {
                // Exactly the integer arithmetic of the original DDIM loop.
                let ratio = (big_t / calls.max(1)).max(1);
                return (0..k).map(|i| i * ratio).rev().collect();
            }
            Self::Trailing => {
                let ratio = big_t as f64 / k as f64;
                (0..k)
                    .map(|i| ((big_t as f64 - i as f64 * ratio).round() as usize).saturating_sub(1))
                    .collect()
            }
            Self::Linspace => (0..k)
                .map(|i| {
                    if k == 1 {
                        big_t - 1
                    } else {
                        ((big_t - 1) as f64 * (1.0 - i as f64 / (k - 1) as f64)).round() as usize
                    }
                })
                .collect(),
            Self::Karras => {
                let (hi, lo) = (
                    schedule.sigma(big_t - 1).powf(1.0 / KARRAS_RHO),
                    schedule.sigma(0).powf(1.0 / KARRAS_RHO),
                );
                (0..k)
                    .map(|i| {
                        let f = if k == 1 {
                            0.0
                        } else {
                            i as f64 / (k - 1) as f64
                        };
                        nearest_log_sigma(schedule, (hi + f * (lo - hi)).powf(KARRAS_RHO))
                    })
                    .collect()
            }
        };
        strictly_decreasing(raw, big_t)
    }
}

/// The step whose σ_t is nearest to `sigma` in log σ.
fn nearest_log_sigma(schedule: &NoiseSchedule, sigma: f64) -> usize {
    let target = sigma.ln();
    (0..schedule.steps())
        .min_by(|&a, &b| {
            let da = (schedule.sigma(a).ln() - target).abs();
            let db = (schedule.sigma(b).ln() - target).abs();
            da.total_cmp(&db)
        })
        .unwrap_or(0)
}

/// `raw` (non-increasing, at most T entries, within 0..T) made strictly decreasing with
/// the fewest moves: repeated low steps are pushed up, then any overflow at the top is
/// pushed down, so K calls always name K distinct steps.
fn strictly_decreasing(mut t: Vec<usize>, big_t: usize) -> Vec<usize> {
    let n = t.len();
    for i in (0..n.saturating_sub(1)).rev() {
        t[i] = t[i].max(t[i + 1] + 1);
    }
    if let Some(first) = t.first_mut() {
        *first = (*first).min(big_t - 1);
    }
    for i in 1..n {
        t[i] = t[i].min(t[i - 1] - 1);
    }
    t
}

/// Which reverse process to run, and on which grid.
///
/// In configs (TOML): `sampler = { kind = "ddim", steps = 10, grid = "karras" }`; on the
/// command line `ddim:10,grid=karras` (see [`Sampler::from_str`](std::str::FromStr)).
/// Fields a checkpoint does not name take the values that reproduce older checkpoints:
/// the leading grid, η = 0, no final passes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Sampler {
    /// DDIM (Song et al. 2021) over `steps` grid points: deterministic for η = 0.
    Ddim {
        /// Grid points, one network call each.
        steps: usize,
        #[serde(default)]
        grid: Grid,
        /// DDIM's η on the stochastic transitions: 0 is the deterministic ODE step, 1
        /// DDPM's posterior variance at the grid's spacing.
        #[serde(default)]
        eta: f64,
        /// How many of the last transitions use η (the stochastic tail); absent: all. The
        /// very last one, to the clean sample, adds no noise whatever η is.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        eta_tail: Option<usize>,
        /// Extra calls at t = 0 after the grid, each replacing the plan by the network's
        /// x̂₀ of it (Motion Planning Diffusion runs 5).
        #[serde(default)]
        final_passes: usize,
    },
    /// DPM-Solver++ (2M) (Lu et al. 2022): a second-order multistep solver of the
    /// probability-flow ODE in data prediction, first order on its first step and on the
    /// step to the clean sample (diffusers' `lower_order_final`).
    DpmSolver2m {
        steps: usize,
        #[serde(default)]
        grid: Grid,
        #[serde(default)]
        final_passes: usize,
    },
    /// Ancestral DDPM over all T steps (fixed-small variance).
    Ddpm,
}

impl Default for Sampler {
    /// The default of new training configs, chosen by the sampler table in
    /// docs/RESULTS.md ("The low-noise end of sampling"): DDIM on the Karras grid with
    /// 5 calls, then 5 passes at t = 0 — 10 network calls, the cost of the paper's
    /// DDIM-10, with plans 3–7× smoother than DDIM-10 on the leading grid and no lower
    /// success. Older checkpoints keep the sampler they record.
    fn default() -> Self {
        Self::Ddim {
            steps: 5,
            grid: Grid::Karras,
            eta: 0.0,
            eta_tail: None,
            final_passes: 5,
        }
    }
}

impl Sampler {
    /// Deterministic DDIM with `steps` calls on the leading grid.
    pub fn ddim(steps: usize) -> Self {
        Self::Ddim {
            steps,
            grid: Grid::Leading,
            eta: 0.0,
            eta_tail: None,
            final_passes: 0,
        }
    }

    /// Network calls per sample on a T-step schedule.
    pub fn calls(&self, big_t: usize) -> usize {
        match *self {
            Self::Ddim {
                steps,
                final_passes,
                ..
            }
            | Self::DpmSolver2m {
                steps,
                final_passes,
                ..
            } => steps.clamp(1, big_t) + final_passes,
            Self::Ddpm => big_t,
        }
    }

    /// Whether sampling draws noise after the start (then equal seeds give equal plans
    /// only when every call sees the same batch).
    pub fn is_stochastic(&self) -> bool {
        match *self {
            Self::Ddim { eta, eta_tail, .. } => eta != 0.0 && eta_tail != Some(0),
            Self::DpmSolver2m { .. } => false,
            Self::Ddpm => true,
        }
    }

    /// A short name for reports: `DDIM-10`, `DDIM-10 karras η=1 (last 2) +5 at t=0`,
    /// `DPM++2M-10 karras`, `DDPM-100`.
    pub fn label(&self, big_t: usize) -> String {
        let grid_name = |g: Grid| match g {
            Grid::Leading => String::new(),
            other => format!(" {}", grid_word(other)),
        };
        let passes = |p: usize| {
            if p == 0 {
                String::new()
            } else {
                format!(" +{p} at t=0")
            }
        };
        match *self {
            Self::Ddim {
                steps,
                grid,
                eta,
                eta_tail,
                final_passes,
            } => {
                let eta = if eta == 0.0 {
                    String::new()
                } else {
                    match eta_tail {
                        Some(k) => format!(" η={eta} (last {k})"),
                        None => format!(" η={eta}"),
                    }
                };
                format!(
                    "DDIM-{steps}{}{eta}{}",
                    grid_name(grid),
                    passes(final_passes)
                )
            }
            Self::DpmSolver2m {
                steps,
                grid,
                final_passes,
            } => format!("DPM++2M-{steps}{}{}", grid_name(grid), passes(final_passes)),
            Self::Ddpm => format!("DDPM-{big_t}"),
        }
    }

    /// Why the sampler cannot run, if it cannot (field and value named).
    pub fn check(&self) -> Result<(), String> {
        match *self {
            Self::Ddim { steps, eta, .. } => {
                if steps == 0 {
                    return Err("sampler.steps = 0: must be at least 1".into());
                }
                if !(eta.is_finite() && (0.0..=1.0).contains(&eta)) {
                    return Err(format!("sampler.eta = {eta}: must lie in [0, 1]"));
                }
                Ok(())
            }
            Self::DpmSolver2m { steps: 0, .. } => {
                Err("sampler.steps = 0: must be at least 1".into())
            }
            _ => Ok(()),
        }
    }
}

fn grid_word(g: Grid) -> &'static str {
    match g {
        Grid::Leading => "leading",
        Grid::Trailing => "trailing",
        Grid::Linspace => "linspace",
        Grid::Karras => "karras",
    }
}

impl std::str::FromStr for Sampler {
    type Err = String;

    /// `ddpm`, `ddim:K` or `dpm2m:K`, then optional `,key=value` settings: `grid=`
    /// leading | trailing | linspace | karras, `final=P` (extra calls at t = 0), and for
    /// DDIM `eta=E` and `eta_tail=N`. Example: `ddim:10,grid=karras,eta=1,eta_tail=2`.
    fn from_str(text: &str) -> Result<Self, String> {
        const USAGE: &str = "expected ddpm, ddim:K or dpm2m:K, then optional ,grid=leading|trailing|linspace|karras ,final=P ,eta=E ,eta_tail=N";
        let mut parts = text.split(',');
        let head = parts.next().unwrap_or("");
        if head == "ddpm" {
            return match parts.next() {
                None => Ok(Self::Ddpm),
                Some(p) => Err(format!("`{p}`: ddpm takes no settings")),
            };
        }
        let (kind, k) = head
            .split_once(':')
            .ok_or_else(|| format!("`{text}`: {USAGE}"))?;
        let steps = match k.parse::<usize>() {
            Ok(s) if s >= 1 => s,
            _ => return Err(format!("`{k}`: K must be a whole number ≥ 1")),
        };
        let (mut grid, mut eta, mut eta_tail, mut final_passes) = (Grid::Leading, 0.0, None, 0);
        for p in parts {
            let (key, value) = p
                .split_once('=')
                .ok_or_else(|| format!("`{p}`: expected key=value; {USAGE}"))?;
            let bad = |what: &str| format!("`{p}`: {key} must be {what}");
            match key {
                "grid" => {
                    grid = match value {
                        "leading" => Grid::Leading,
                        "trailing" => Grid::Trailing,
                        "linspace" => Grid::Linspace,
                        "karras" => Grid::Karras,
                        _ => return Err(bad("leading, trailing, linspace or karras")),
                    }
                }
                "final" => final_passes = value.parse().map_err(|_| bad("a whole number"))?,
                "eta" if kind == "ddim" => {
                    eta = value.parse().map_err(|_| bad("a number in [0, 1]"))?
                }
                "eta_tail" if kind == "ddim" => {
                    eta_tail = Some(value.parse().map_err(|_| bad("a whole number"))?)
                }
                _ => return Err(format!("`{p}`: unknown setting for {kind}; {USAGE}")),
            }
        }
        let sampler = match kind {
            "ddim" => Self::Ddim {
                steps,
                grid,
                eta,
                eta_tail,
                final_passes,
            },
            "dpm2m" => Self::DpmSolver2m {
                steps,
                grid,
                final_passes,
            },
            _ => return Err(format!("`{kind}`: {USAGE}")),
        };
        sampler.check()?;
        Ok(sampler)
    }
}

/// One network call's estimate at step `t`: x̂₀ (clipped and pinned as the diffusion
/// asks) and ε̂.
pub(crate) type Estimate<'a> = dyn Fn(&Tensor, usize) -> (Tensor, Tensor) + 'a;

/// Runs `sampler` from `x` (standard normal noise) with `estimate`, on `schedule`.
pub(crate) fn run(
    sampler: Sampler,
    schedule: &NoiseSchedule,
    estimate: &Estimate,
    x: Tensor,
) -> Tensor {
    match sampler {
        Sampler::Ddim {
            steps,
            grid,
            eta,
            eta_tail,
            final_passes,
        } => {
            let ts = grid.steps(steps, schedule);
            let stochastic_from = ts.len() - eta_tail.unwrap_or(ts.len()).min(ts.len());
            let mut x = x;
            for (i, &t) in ts.iter().enumerate() {
                let (x0, eps) = estimate(&x, t);
                let abar_prev = ts.get(i + 1).map_or(1.0, |&p| schedule.alpha_bar(p));
                x = if eta == 0.0 || i < stochastic_from || abar_prev >= 1.0 {
                    x0 * abar_prev.sqrt() + eps * (1.0 - abar_prev).sqrt()
                } else {
                    let abar = schedule.alpha_bar(t);
                    let var =
                        eta * eta * (1.0 - abar_prev) / (1.0 - abar) * (1.0 - abar / abar_prev);
                    let z = crate::noise::randn_like(&x);
                    x0 * abar_prev.sqrt()
                        + eps * (1.0 - abar_prev - var).max(0.0).sqrt()
                        + z * var.sqrt()
                };
            }
            final_t0_passes(estimate, x, final_passes)
        }
        Sampler::DpmSolver2m {
            steps,
            grid,
            final_passes,
        } => {
            let ts = grid.steps(steps, schedule);
            // λ = ln(α / σ), α = sqrt(ᾱ), σ = sqrt(1 − ᾱ).
            let alpha = |t: usize| schedule.alpha_bar(t).sqrt();
            let sigma = |t: usize| schedule.sigma(t);
            let lambda = |t: usize| (alpha(t) / sigma(t)).ln();
            let mut x = x;
            let mut previous: Option<(Tensor, f64)> = None;
            for (i, &t) in ts.iter().enumerate() {
                let (x0, _) = estimate(&x, t);
                let Some(&next) = ts.get(i + 1) else {
                    // First order to σ = 0 (e^{−h} → 0): the estimate itself.
                    x = x0;
                    break;
                };
                let h = lambda(next) - lambda(t);
                let d = match &previous {
                    Some((x0_prev, h_prev)) => {
                        let r = h_prev / h;
                        &x0 * (1.0 + 0.5 / r) - x0_prev * (0.5 / r)
                    }
                    None => x0.shallow_clone(),
                };
                x = &x * (sigma(next) / sigma(t)) - d * (alpha(next) * ((-h).exp() - 1.0));
                previous = Some((x0, h));
            }
            final_t0_passes(estimate, x, final_passes)
        }
        Sampler::Ddpm => {
            let mut x = x;
            for t in (0..schedule.steps()).rev() {
                let (x0, _) = estimate(&x, t);
                let abar = schedule.alpha_bar(t);
                let abar_prev = if t > 0 {
                    schedule.alpha_bar(t - 1)
                } else {
                    1.0
                };
                let beta = schedule.beta(t);
                // The posterior q(x_{t−1} | x_t, x̂₀): its mean and fixed-small variance.
                let c0 = abar_prev.sqrt() * beta / (1.0 - abar);
                let ct = (1.0 - beta).sqrt() * (1.0 - abar_prev) / (1.0 - abar);
                let mean = x0 * c0 + &x * ct;
                x = if t > 0 {
                    let var = ((1.0 - abar_prev) / (1.0 - abar) * beta).max(1e-20);
                    mean + crate::noise::randn_like(&x) * var.sqrt()
                } else {
                    mean
                };
            }
            x
        }
    }
}

/// `passes` extra calls at t = 0, each replacing `x` by its x̂₀.
fn final_t0_passes(estimate: &Estimate, mut x: Tensor, passes: usize) -> Tensor {
    for _ in 0..passes {
        x = estimate(&x, 0).0;
    }
    x
}
